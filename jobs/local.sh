#!/bin/bash
# A run on this machine with NP ranks, restarting from its newest checkpoint if
# there is one. Send it SIGUSR1 (or SIGTERM) to stop it cleanly with a checkpoint.
# Use:  SCENE=evrard NP=2 bash jobs/local.sh
trap 'early_warning=1' USR1 TERM
early_warning=0
JOB_ID=local-$$
JOBS_DIR=$(cd "$(dirname "$0")" && pwd)
LAUNCH=${PARSPH_LAUNCH:-mpirun --oversubscribe -n ${NP:-2}}
RESUBMIT=""
MAX_RESTARTS=${MAX_RESTARTS:-0}
source "$JOBS_DIR/chain.sh"
