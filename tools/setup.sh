#!/usr/bin/env bash
# parsph set-up: system MPI + parallel HDF5, a venv, mpi4py and h5py built
# from source against that MPI, then parsph itself (editable, test extras).
# Idempotent: every step checks first and is skipped when already done.
#
# Variables a cluster user may set (defaults are Debian's OpenMPI):
#   PARSPH_PYTHON         python used to create the venv        (python3)
#   PARSPH_VENV           venv folder                           (.venv)
#   PARSPH_MPICC          MPI C compiler wrapper                (mpicc.openmpi, else mpicc)
#   PARSPH_HDF5_PKGCONFIG pkg-config name of parallel HDF5      (hdf5-openmpi)
#   PARSPH_HDF5_DIR       HDF5 install prefix (instead of pkg-config)
#   PARSPH_SKIP_APT=1     never call apt-get (modules provide MPI/HDF5)
set -euo pipefail
cd "$(dirname "$0")/.."

PY=${PARSPH_PYTHON:-python3}
VENV=${PARSPH_VENV:-.venv}
HDF5_PC=${PARSPH_HDF5_PKGCONFIG:-hdf5-openmpi}
APT_PKGS="openmpi-bin libopenmpi-dev libhdf5-openmpi-dev pkg-config"
say() { printf '[setup] %s\n' "$*"; }

# 1. System packages (Debian), unless the user brings their own MPI/HDF5.
if [ "${PARSPH_SKIP_APT:-0}" != 1 ] && command -v dpkg >/dev/null; then
  missing=""
  for p in $APT_PKGS; do
    dpkg -s "$p" >/dev/null 2>&1 || missing="$missing $p"
  done
  if [ -n "$missing" ]; then
    SUDO=""; [ "$(id -u)" = 0 ] || SUDO="sudo"
    say "installing Debian packages:$missing"
    $SUDO apt-get update -qq
    DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -qq --no-install-recommends $missing
  fi
fi

if [ -n "${PARSPH_MPICC:-}" ]; then MPICC=$PARSPH_MPICC
elif command -v mpicc.openmpi >/dev/null; then MPICC=mpicc.openmpi
else MPICC=mpicc; fi
command -v "$MPICC" >/dev/null || { echo "setup: MPI compiler '$MPICC' not found (set PARSPH_MPICC)" >&2; exit 1; }

# 2. The venv.
if [ ! -x "$VENV/bin/python" ]; then
  say "creating $VENV"
  "$PY" -m venv "$VENV"
  "$VENV/bin/python" -m pip install -q --upgrade pip
fi
VPY="$VENV/bin/python"
# pip's wheel cache does not know which MPI a wheel was built against: keep one per MPI.
export PIP_CACHE_DIR="${XDG_CACHE_HOME:-$HOME/.cache}/parsph-pip/$(basename "$MPICC")"
export CFLAGS="${CFLAGS:--O1 -g0}"
PIP="$VPY -m pip install -q"

# 3. mpi4py from source, first (h5py must see the same MPI).
if ! "$VPY" -c "import mpi4py" 2>/dev/null; then
  say "building mpi4py against $MPICC (about 2 minutes)"
  t0=$SECONDS
  MPICC=$MPICC $PIP --no-binary=mpi4py "mpi4py>=3.1.4"
  say "mpi4py built in $((SECONDS - t0)) s"
fi

# 4. h5py from source with parallel HDF5.
if ! "$VPY" -c "import h5py, sys; sys.exit(0 if h5py.get_config().mpi else 1)" 2>/dev/null; then
  say "building h5py with parallel HDF5 (about 2 minutes)"
  t0=$SECONDS
  $PIP --upgrade "numpy>=1.24" "Cython>=3.0" pkgconfig "setuptools>=77" wheel
  "$VPY" -m pip uninstall -q -y h5py 2>/dev/null || true
  if [ -n "${PARSPH_HDF5_DIR:-}" ]; then export HDF5_DIR=$PARSPH_HDF5_DIR
  else export HDF5_PKGCONFIG_NAME=$HDF5_PC; fi
  HDF5_MPI=ON CC=$MPICC $PIP --no-build-isolation --no-binary=h5py "h5py>=3.9"
  "$VPY" -c "import h5py, sys; sys.exit(0 if h5py.get_config().mpi else 1)" \
    || { echo "setup: h5py was built without MPI support" >&2; exit 1; }
  say "h5py built in $((SECONDS - t0)) s"
fi

# 5. parsph itself, re-installed only when pyproject.toml changes.
stamp="$VENV/.parsph-installed"
sum=$(sha256sum pyproject.toml | cut -c1-16)
if [ ! -f "$stamp" ] || [ "$(cat "$stamp")" != "$sum" ]; then
  say "installing parsph (editable) with test extras"
  # pin the MPI builds, so that no dependency can swap them for serial wheels
  pins="$VENV/.mpi-pins.txt"
  "$VPY" -c "import h5py, mpi4py; print(f'h5py=={h5py.__version__}'); print(f'mpi4py=={mpi4py.__version__}')" > "$pins"
  $PIP -c "$pins" -e ".[test]"
  "$VPY" -c "import h5py, sys; sys.exit(0 if h5py.get_config().mpi else 1)" \
    || { echo "setup: installing parsph replaced the MPI build of h5py" >&2; exit 1; }
  echo "$sum" > "$stamp"
fi
say "ready: $("$VPY" - <<'PYEOF'
import h5py
from mpi4py import MPI
print(MPI.Get_library_version().split(",")[0].strip(), "| h5py", h5py.__version__, "parallel:", h5py.get_config().mpi)
PYEOF
)"
