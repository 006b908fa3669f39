#!/bin/bash
#PBS -N parsph
#PBS -l select=2:ncpus=32:mpiprocs=32
#PBS -l walltime=24:00:00
#PBS -j oe
#PBS -V
# Submit from any folder:  qsub -v SCENE=evrard,OUT=runs/evrard [options] /path/to/parsph/jobs/pbs.sh
trap 'early_warning=1' USR1 TERM   # chain.sh sets the real trap; nothing is lost before it
early_warning=0
cd "${PBS_O_WORKDIR:-.}"
JOB_ID=${PBS_JOBID:-local-$$}
# Under PBS $0 is a spooled copy: the submitted path is the last word of Submit_arguments.
submit_args=""
if [ -n "${PBS_JOBID:-}" ] && command -v qstat >/dev/null; then
  submit_args=$(qstat -f "$PBS_JOBID" 2>/dev/null | sed -n 's/^ *Submit_arguments = //p')
fi
submitted=${submit_args##* }
JOBS_DIR=${PARSPH_JOBS_DIR:-$(cd "$(dirname "${submitted:-$0}")" 2>/dev/null && pwd)}
[ -f "$JOBS_DIR/chain.sh" ] || { echo "[job $JOB_ID] cannot find chain.sh in '$JOBS_DIR': set PARSPH_JOBS_DIR to the checkout's jobs folder" >&2; exit 2; }
NP=$(wc -l < "${PBS_NODEFILE:-/dev/null}" 2>/dev/null || echo 2)
[ "$NP" -gt 0 ] || NP=2
LAUNCH=${PARSPH_LAUNCH:-mpirun -n $NP}
# the next job repeats this job's own qsub arguments, from the folder it was submitted in
resubmit_pbs() {
  local unset=()
  [ "$own_cache" = 0 ] || unset+=(-u NUMBA_CACHE_DIR)
  say "qsub $submit_args"
  (cd "${PBS_O_WORKDIR:-.}" && eval "env ${unset[*]} qsub $submit_args")
}
if [ -n "$submit_args" ] && command -v qsub >/dev/null; then RESUBMIT=resubmit_pbs; else RESUBMIT=""; fi
source "$JOBS_DIR/chain.sh"
