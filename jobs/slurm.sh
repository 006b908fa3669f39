#!/bin/bash
#SBATCH --job-name=parsph
#SBATCH --ntasks=64
#SBATCH --time=24:00:00
#SBATCH --signal=B:USR1@300
#SBATCH --output=parsph-%j.log
#SBATCH --open-mode=append
# Submit:  SCENE=evrard OUT=runs/evrard sbatch jobs/slurm.sh   (see jobs/README.md)
JOB_ID=${SLURM_JOB_ID:-local}
if command -v srun >/dev/null; then
  LAUNCH="srun"
else  # the same body under plain bash (tests, a workstation): mpirun with SLURM_NTASKS ranks
  LAUNCH="mpirun --oversubscribe -n ${SLURM_NTASKS:-2}"
fi
if command -v sbatch >/dev/null; then RESUBMIT="sbatch --export=ALL $0"; else RESUBMIT=""; fi
source "${SLURM_SUBMIT_DIR:-$(dirname "$0")/..}/jobs/chain.sh"
