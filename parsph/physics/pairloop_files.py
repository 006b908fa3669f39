"""The files of the generated force loops (parsph.physics.pairloop): where they live,
the digest that names them, and their import."""
from __future__ import annotations

import hashlib
import importlib.util
import inspect
import os
import sys
from pathlib import Path

_DIGEST: list[str] = []


def cache_folder() -> Path:
    """Where generated loops live: beside numba's own cache (``$NUMBA_CACHE_DIR``, or
    parsph's ``__pycache__``), else ``~/.cache/parsph``."""
    root = os.environ.get("NUMBA_CACHE_DIR")
    if root:
        return Path(root) / "parsph_pairloops"
    here = Path(__file__).resolve().parents[1] / "__pycache__"
    if os.access(here if here.exists() else here.parent, os.W_OK):
        return here / "pairloops"
    return Path.home() / ".cache" / "parsph" / "pairloops"


def sources_digest(terms) -> str:
    """A digest of what a generated loop inlines: parsph's sources (computed once) and
    the module of each term (which may live outside the package)."""
    from parsph.numba_cache import source_digest

    if not _DIGEST:
        _DIGEST.append(source_digest())
    h = hashlib.sha1(_DIGEST[0].encode())
    for term in terms:
        path = inspect.getsourcefile(type(term))
        if path and not Path(path).resolve().is_relative_to(Path(__file__).resolve().parents[1]):
            h.update(Path(path).read_bytes())
    return h.hexdigest()[:16]


def _write_once(path: Path, text: str) -> None:
    """Create ``path`` with ``text`` unless it exists: ranks racing here leave one file
    whose time stamp never changes (numba's cache index checks it)."""
    if path.exists():
        return
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(f".{path.name}.{os.getpid()}")
    tmp.write_text(text)
    try:
        os.link(tmp, path)
    except FileExistsError:
        pass
    finally:
        tmp.unlink()


def _drop_stale(folder: Path, digest: str) -> None:
    """Delete generated loops of other sources, and numba's files for them."""
    numba_dirs = [folder / "__pycache__"]
    if os.environ.get("NUMBA_CACHE_DIR"):
        name = f"{folder.name}_{hashlib.sha1(str(folder).encode()).hexdigest()}"
        numba_dirs.append(Path(os.environ["NUMBA_CACHE_DIR"]) / name)
    for f in folder.glob("pairloop_*.py"):
        if not f.name.startswith(f"pairloop_{digest}_"):
            for stale in [f] + [p for d in numba_dirs for p in d.glob(f"{f.stem}.*")]:
                try:
                    stale.unlink()
                except OSError:
                    pass  # another process got there first


def _import(path: Path, name: str):
    # registered before it runs: numba's cached code finds its module by this name
    spec = importlib.util.spec_from_file_location(name, path)
    module = importlib.util.module_from_spec(spec)
    sys.modules[name] = module
    spec.loader.exec_module(module)
    return module
