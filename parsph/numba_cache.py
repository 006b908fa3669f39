"""Keep numba's on-disk kernel cache in step with the sources.

numba keys a cached kernel on the file that defines it, but a kernel inlines
functions from other modules (hydro_force inlines the viscosity and kernel
laws, the tree walks the box distances): after an edit of only such a module
numba would load stale machine code. On import, parsph hashes all its
sources; when the hash differs from the one recorded with the cache, it
deletes parsph's cached kernels (they compile anew on first use) and records
the new hash. Concurrent imports (MPI ranks) at worst delete twice.
"""
from __future__ import annotations

import hashlib
import os
from pathlib import Path

PACKAGE = Path(__file__).resolve().parent
STAMP = "parsph-sources.sha1"


def sources() -> list[Path]:
    """parsph's own source files (not what is generated into a __pycache__)."""
    return sorted(p for p in PACKAGE.rglob("*.py") if "__pycache__" not in p.parts)


def source_digest() -> str:
    h = hashlib.sha1()
    for path in sources():
        h.update(str(path.relative_to(PACKAGE)).encode())
        h.update(path.read_bytes())
    return h.hexdigest()


def cache_dirs() -> list[Path]:
    """Where numba keeps parsph's kernels: the __pycache__ beside each source
    folder, or the folders numba derives from them under NUMBA_CACHE_DIR."""
    folders = sorted({p.parent for p in sources()})
    root = os.environ.get("NUMBA_CACHE_DIR")
    if not root:
        return [f / "__pycache__" for f in folders]
    # numba's _CacheLocator.get_suitable_cache_subpath: <folder name>_<sha1 of its path>
    return [Path(root) / f"{f.name}_{hashlib.sha1(str(f).encode()).hexdigest()}"
            for f in folders]


def refresh() -> bool:
    """Delete parsph's cached kernels if the sources changed; True if it did."""
    dirs = cache_dirs()
    stamp = (Path(os.environ["NUMBA_CACHE_DIR"]) if os.environ.get("NUMBA_CACHE_DIR")
             else PACKAGE / "__pycache__") / STAMP
    digest = source_digest()
    try:
        if stamp.read_text() == digest:
            return False
    except OSError:
        pass
    for d in dirs:
        for f in list(d.glob("*.nbi")) + list(d.glob("*.nbc")):
            try:
                f.unlink()
            except OSError:
                pass  # another rank got there first
    try:
        stamp.parent.mkdir(parents=True, exist_ok=True)
        tmp = stamp.with_name(f"{STAMP}.{os.getpid()}")
        tmp.write_text(digest)
        tmp.replace(stamp)
    except OSError:
        pass  # a read-only install: the cache then stays as numba keeps it
    return True
