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


def test_warmup_parts_cover_every_variant_once(monkeypatch):
    """The two compiling processes run every variant once; a rank under an MPI
    launcher runs them itself."""
    from parsph import warmup

    assert sorted(i for part in warmup.PARTS for i in part) == list(range(len(warmup.VARIANTS)))
    for name in warmup.LAUNCHER_MARKS:
        monkeypatch.delenv(name, raising=False)
    assert not warmup.under_launcher()
    monkeypatch.setenv("OMPI_COMM_WORLD_SIZE", "2")
    assert warmup.under_launcher()


def test_warmup_jobs_must_be_positive(capsys):
    import pytest

    from parsph.cli import main

    for bad in ("0", "-1", "two"):
        with pytest.raises(SystemExit) as exc:
            main(["warmup", "--jobs", bad])
        assert exc.value.code == 2
        assert "--jobs" in capsys.readouterr().err
