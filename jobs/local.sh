#!/bin/bash
# A run on this machine with NP ranks, restarting from its newest checkpoint if
# there is one. Send it SIGUSR1 (or SIGTERM) to stop it cleanly with a checkpoint.
# Use:  SCENE=evrard NP=2 bash jobs/local.sh
JOB_ID=local-$$
LAUNCH="mpirun --oversubscribe -n ${NP:-2}"
RESUBMIT=""
MAX_RESTARTS=${MAX_RESTARTS:-0}
source "$(dirname "$0")/chain.sh"
