#!/bin/bash
#PBS -N parsph
#PBS -l select=2:ncpus=32:mpiprocs=32
#PBS -l walltime=24:00:00
#PBS -j oe
#PBS -V
# Submit:  qsub -v SCENE=evrard,OUT=runs/evrard jobs/pbs.sh   (see jobs/README.md)
cd "${PBS_O_WORKDIR:-$(dirname "$0")/..}"
JOB_ID=${PBS_JOBID:-local}
NP=$(wc -l < "${PBS_NODEFILE:-/dev/null}" 2>/dev/null || echo 2)
[ "$NP" -gt 0 ] || NP=2
LAUNCH="mpirun -n $NP"
if command -v qsub >/dev/null; then RESUBMIT="qsub -V $0"; else RESUBMIT=""; fi
source jobs/chain.sh
