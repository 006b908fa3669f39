#!/bin/bash
#SBATCH --job-name=parsph
#SBATCH --ntasks=64
#SBATCH --time=24:00:00
#SBATCH --signal=B:USR1@300
#SBATCH --output=parsph-%j.log
#SBATCH --open-mode=append
# Submit from any folder:  SCENE=evrard OUT=runs/evrard sbatch [options] /path/to/parsph/jobs/slurm.sh
# Options on the sbatch line override the header and are kept by every later job (jobs/README.md).
trap 'early_warning=1' USR1 TERM   # chain.sh sets the real trap; nothing is lost before it
early_warning=0
JOB_ID=${SLURM_JOB_ID:-local-$$}
if [ -n "${SLURM_JOB_ID:-}" ]; then
  # Under Slurm $0 is a spooled copy of this script: Slurm knows the path that was submitted.
  submitted=$(scontrol show job -o "$SLURM_JOB_ID" 2>/dev/null | sed -n 's/.* Command=\(.*\) WorkDir=.*/\1/p')
  JOBS_DIR=${PARSPH_JOBS_DIR:-$(dirname "${submitted:-$0}")}
  # OpenMPI is started through PMIx; a site whose MPI differs sets PARSPH_SRUN_MPI (pmi2, ...)
  LAUNCH=${PARSPH_LAUNCH:-srun --mpi=${PARSPH_SRUN_MPI:-pmix}}
  if [ "${SLURM_JOB_NUM_NODES:-1}" -gt 1 ]; then  # commands run once on every node
    EACH_NODE="srun --mpi=none --ntasks-per-node=1 -N $SLURM_JOB_NUM_NODES -n $SLURM_JOB_NUM_NODES"
  fi
  RESUBMIT=resubmit_slurm
else  # the same body under plain bash (a workstation): mpirun with SLURM_NTASKS ranks
  JOBS_DIR=$(cd "$(dirname "$0")" && pwd)
  LAUNCH=${PARSPH_LAUNCH:-mpirun --oversubscribe -n ${SLURM_NTASKS:-2}}
  RESUBMIT=""
fi
[ -f "$JOBS_DIR/chain.sh" ] || { echo "[job $JOB_ID] cannot find chain.sh in '$JOBS_DIR': set PARSPH_JOBS_DIR to the checkout's jobs folder" >&2; exit 2; }

# The next job asks for what this one holds (tasks, nodes, time, partition,
# account, QOS, memory, logs...), read back from Slurm; never for this job's
# numba cache or SLURM_* variables.
resubmit_slurm() {
  local next
  next=$(scontrol show job -o "$SLURM_JOB_ID" | "$PY" -m parsph.jobs slurm-next --shell \
           --job-id "$SLURM_JOB_ID" ${warned_at:+--warned-at "$warned_at"} \
           ${PARSPH_SIGNAL_LEAD:+--lead "$PARSPH_SIGNAL_LEAD"}) || return 1
  local unset=()
  for v in $(compgen -e | grep '^SLURM_' | grep -v '^SLURM_CONF$'); do unset+=(-u "$v"); done
  [ "$own_cache" = 0 ] || unset+=(-u NUMBA_CACHE_DIR)
  say "sbatch $next"
  eval "env ${unset[*]} sbatch $next"
}

source "$JOBS_DIR/chain.sh"
