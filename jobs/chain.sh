# parsph job body, sourced by slurm.sh, pbs.sh and local.sh (not run on its own).
#
# Runs SCENE into OUT, or continues from OUT's newest checkpoint; forwards the
# batch system's warning signal to parsph, which then writes a checkpoint and
# exits 0; then resubmits the job (RESUBMIT) or, without a batch system,
# continues in place, until run_status.json says the run reached its end.
#
# Expects: LAUNCH (e.g. "srun" or "mpirun -n 4"), RESUBMIT (a command, or
# empty), JOB_ID. Reads: SCENE, OUT, PARSPH, EXTRA, MAX_RESTARTS.
set -euo pipefail
: "${SCENE:?set SCENE to a catalogue name or a scene file}"
OUT=${OUT:-runs/$(basename "${SCENE%.toml}")}
PARSPH=${PARSPH:-$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)/.venv/bin/parsph}
PY=$(dirname "$PARSPH")/python
MAX_RESTARTS=${MAX_RESTARTS:-100}
# one numba cache per job: warmed by one process, read by all ranks
export NUMBA_CACHE_DIR=${NUMBA_CACHE_DIR:-${TMPDIR:-/tmp}/numba-parsph-$JOB_ID}
export OMPI_ALLOW_RUN_AS_ROOT=1 OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1

status_of() {  # "end", "signal" or "none"
  [ -f "$OUT/run_status.json" ] || { echo none; return; }
  "$PY" -c 'import json, sys; print(json.load(open(sys.argv[1]))["stopped"])' "$OUT/run_status.json"
}

echo "[job $JOB_ID] warming the numba cache in $NUMBA_CACHE_DIR"
"$PARSPH" warmup

for ((cycle = 0; cycle <= MAX_RESTARTS; cycle++)); do
  if [ "$(status_of)" = end ]; then
    echo "[job $JOB_ID] $OUT has reached its end"
    exit 0
  fi
  ckpt=$(ls -1 "$OUT"/checkpoint_*.h5 2>/dev/null | tail -n 1 || true)
  if [ -n "$ckpt" ]; then
    echo "[job $JOB_ID] restarting from $ckpt"
    args=(run --restart "$ckpt")
  else
    echo "[job $JOB_ID] starting $SCENE into $OUT"
    # shellcheck disable=SC2206
    args=(run "$SCENE" --out "$OUT" --overwrite ${EXTRA:-})
  fi
  # run in the background, so that this shell can pass the warning signal on
  $LAUNCH "$PARSPH" "${args[@]}" &
  pid=$!
  trap 'echo "[job $JOB_ID] warning signal: asking parsph for a checkpoint"; kill -USR1 $pid 2>/dev/null || true' USR1 TERM
  set +e
  wait "$pid"; rc=$?
  while [ "$rc" -gt 128 ] && kill -0 "$pid" 2>/dev/null; do wait "$pid"; rc=$?; done
  set -e
  trap - USR1 TERM
  if [ "$rc" -ne 0 ]; then
    echo "[job $JOB_ID] parsph failed with status $rc" >&2
    exit "$rc"
  fi
  if [ "$(status_of)" = signal ] && [ -n "${RESUBMIT:-}" ]; then
    echo "[job $JOB_ID] checkpoint written; submitting the next job"
    $RESUBMIT
    exit 0
  fi
done
if [ "$(status_of)" = signal ]; then
  echo "[job $JOB_ID] stopped at a checkpoint; run the job again to continue"
  exit 0
fi
echo "[job $JOB_ID] gave up after $MAX_RESTARTS restarts" >&2
exit 1
