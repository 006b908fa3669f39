# parsph job body, sourced by slurm.sh, pbs.sh and local.sh (not run on its own).
#
# Runs SCENE into OUT, or continues from OUT's newest checkpoint; passes the
# batch system's warning signal on to parsph, which then writes a checkpoint
# and exits 0; then submits the next job (RESUBMIT) or, without a batch
# system, continues in place, until run_status.json says the run reached its end.
#
# A warning may come at any moment: during the numba warm-up, between two
# runs, during the resubmission. The trap is set before anything else, and a
# warning outside a parsph run means "stop here and let the next job go on".
#
# Expects: LAUNCH (e.g. "srun --mpi=pmix" or "mpirun -n 4"), RESUBMIT (a
# shell function name, or empty), JOB_ID, JOBS_DIR. Reads: SCENE, OUT,
# PARSPH, EXTRA, MAX_RESTARTS, NUMBA_CACHE_DIR.
set -euo pipefail
child=""          # the process a warning is passed on to
child_kind=""     # "run" (gets SIGUSR1: checkpoint) or "prep" (gets SIGTERM: not needed now)
warned_at=""      # epoch seconds of the first warning
say() { echo "[job $JOB_ID $(date +%H:%M:%S)] $*"; }
on_warning() {
  if [ -z "$warned_at" ]; then warned_at=$(date +%s); fi
  say "warning signal ($1)${child_kind:+ during the $child_kind}: stopping at a checkpoint"
  if [ -n "$child" ]; then
    if [ "$child_kind" = run ]; then kill -USR1 "$child" 2>/dev/null || true
    else kill -TERM "$child" 2>/dev/null || true; fi
  fi
}
trap 'on_warning USR1' USR1
trap 'on_warning TERM' TERM
[ "${early_warning:-0}" = 0 ] || on_warning "before the body"

: "${SCENE:?set SCENE to a catalogue name or a scene file}"
OUT=${OUT:-runs/$(basename "${SCENE%.toml}")}
PARSPH=${PARSPH:-$(cd "$JOBS_DIR/.." && pwd)/.venv/bin/parsph}
PY=$(dirname "$PARSPH")/python
MAX_RESTARTS=${MAX_RESTARTS:-100}
[ -x "$PARSPH" ] || { say "no parsph at $PARSPH (run 'make setup' in the checkout, or set PARSPH)" >&2; exit 2; }

# The numba cache: the user's (a shared, pre-warmed one), or one per job on
# node-local disk, made here and removed at the end. Never the previous job's:
# the next job is submitted without it.
USER_NUMBA_CACHE_DIR=${NUMBA_CACHE_DIR:-}
if [ -n "$USER_NUMBA_CACHE_DIR" ]; then
  own_cache=0
else
  own_cache=1
  export NUMBA_CACHE_DIR=${TMPDIR:-/tmp}/numba-parsph-$JOB_ID
fi
export OMPI_ALLOW_RUN_AS_ROOT=1 OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1
remove_cache() {
  if [ "$own_cache" = 1 ]; then
    if [ -n "${EACH_NODE:-}" ]; then $EACH_NODE rm -rf "$NUMBA_CACHE_DIR" 2>/dev/null || true; fi
    rm -rf "$NUMBA_CACHE_DIR"
  fi
}
trap remove_cache EXIT

# Runs "$@" in the background and waits for it, so that a warning reaches the
# trap at once (bash runs traps only between commands); returns its status.
watched() {
  child_kind=$1; shift
  "$@" &
  child=$!
  local rc=0
  wait "$child" || rc=$?
  # a trap interrupts wait with 128+signal while the child goes on: wait again
  while [ "$rc" -gt 128 ] && kill -0 "$child" 2>/dev/null; do rc=0; wait "$child" || rc=$?; done
  child=""; child_kind=""
  return "$rc"
}

status_of() {  # "end", "signal" or "none"
  [ -f "$OUT/run_status.json" ] || { echo none; return; }
  "$PY" -c 'import json, sys; print(json.load(open(sys.argv[1]))["stopped"])' "$OUT/run_status.json"
}

next_job() {  # a warning came: the next job goes on from the newest checkpoint
  if [ -n "${RESUBMIT:-}" ]; then
    say "submitting the next job"
    "$RESUBMIT"
  else
    local newest
    newest=$(ls -1 "$OUT"/checkpoint_*.h5 2>/dev/null | tail -n 1 || true)
    say "stopped (newest checkpoint: ${newest:-none yet}); run the job again to continue"
  fi
  exit 0
}

say "numba cache $NUMBA_CACHE_DIR; warming it (first use compiles, about a minute)"
t0=$SECONDS
warm_rc=0
if [ "$own_cache" = 1 ] && [ -n "${EACH_NODE:-}" ]; then
  watched "warm-up" $EACH_NODE "$PARSPH" warmup || warm_rc=$?   # node-local: warm every node
else
  watched "warm-up" "$PARSPH" warmup || warm_rc=$?
fi
[ -z "$warned_at" ] || next_job
[ "$warm_rc" = 0 ] || { say "parsph warmup failed with status $warm_rc" >&2; exit "$warm_rc"; }
say "warm-up took $((SECONDS - t0)) s"

for ((cycle = 0; cycle <= MAX_RESTARTS; cycle++)); do
  if [ "$(status_of)" = end ]; then
    say "$OUT has reached its end"
    exit 0
  fi
  [ -z "$warned_at" ] || next_job
  ckpt=$(ls -1 "$OUT"/checkpoint_*.h5 2>/dev/null | tail -n 1 || true)
  if [ -n "$ckpt" ]; then
    say "restarting from $ckpt"
    args=(run --restart "$ckpt")
  else
    say "starting $SCENE into $OUT"
    # shellcheck disable=SC2206
    args=(run "$SCENE" --out "$OUT" --overwrite ${EXTRA:-})
  fi
  rc=0
  # shellcheck disable=SC2086
  watched run $LAUNCH "$PARSPH" "${args[@]}" || rc=$?
  if [ "$rc" -ne 0 ]; then
    say "parsph failed with status $rc" >&2
    exit "$rc"
  fi
  if [ "$(status_of)" = signal ]; then
    [ -n "$warned_at" ] || warned_at=$(date +%s)  # the signal went to parsph alone (no B:)
    next_job
  fi
done
if [ "$(status_of)" = end ]; then
  say "$OUT has reached its end"
  exit 0
fi
say "gave up after $MAX_RESTARTS restarts" >&2
exit 1
