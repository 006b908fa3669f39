"""Cached kernels are dropped when any parsph source changes (numba alone would
keep a kernel whose inlined helpers in another module were edited)."""
from parsph import numba_cache


def test_stale_kernels_are_dropped_once(tmp_path, monkeypatch):
    monkeypatch.setenv("NUMBA_CACHE_DIR", str(tmp_path))
    dirs = numba_cache.cache_dirs()
    physics = next(d for d in dirs if d.name.startswith("physics_"))
    physics.mkdir(parents=True)
    stale = [physics / "hydro.hydro_force-26.py311.nbi",
             physics / "hydro.hydro_force-26.py311.1.nbc"]
    other = physics / "notes.txt"
    for f in stale + [other]:
        f.write_text("x")
    (tmp_path / numba_cache.STAMP).write_text("a digest of other sources")
    assert numba_cache.refresh() is True
    assert not any(f.exists() for f in stale) and other.exists()
    assert (tmp_path / numba_cache.STAMP).read_text() == numba_cache.source_digest()
    stale[0].write_text("x")  # compiled again from the current sources: kept
    assert numba_cache.refresh() is False and stale[0].exists()
