"""Damaged, cut-short and misshapen files end a command with one line naming the
file, never a traceback: checkpoints (metadata, and particle data through the
checksum), snapshots read by the plots and as initial conditions, badly shaped
initial files, and a cached glass (made again)."""
import shutil

import h5py
import numpy as np
import pytest

from parsph.cli import main
from parsph.errors import RunError

BOX = ["run", "box", "--set", "initial.n=6", "--set", "run.max_steps=4", "--set",
       "checkpoint.every_steps=4", "--quiet"]
#: a tiny glass: relaxed in a few seconds
GLASS = ["box", "--set", "initial=off", "--set", 'initial.kind="glass"', "--set",
         "initial.n=64", "--set", "initial.n_neigh=20", "--set", "run.max_steps=1",
         "--set", "run.snapshots=false"]


def damage(src, dst, offset: int, data: bytes) -> None:
    """A copy of src (or src itself) with ``data`` written over it at ``offset``."""
    if dst != src:
        shutil.copy(src, dst)
    with open(dst, "r+b") as f:
        f.seek(offset)
        f.write(data)


def junk(n: int) -> bytes:
    return np.random.default_rng(0).bytes(n)


def one_line(capsys, expect: str) -> str:
    """The command's stderr, after checking that it is one line holding ``expect``."""
    err = capsys.readouterr().err
    assert "Traceback" not in err, err
    assert err.count("\n") == 1 and expect in err, err
    return err


@pytest.fixture(scope="module")
def box(tmp_path_factory):
    """A finished tiny run: its folder holds snap_0000/0001.h5 and a checkpoint."""
    out = tmp_path_factory.mktemp("box")
    assert main(BOX + ["--out", str(out)]) == 0
    return out


@pytest.fixture
def checkpoint(box):
    return box / "checkpoint_00000004.h5"


# ---- checkpoints -----------------------------------------------------------------

@pytest.mark.parametrize("offset", [400, 800, 1200, 1600])
def test_damaged_checkpoint_metadata_is_one_line(tmp_path, capsys, checkpoint, offset):
    bad = tmp_path / "m.h5"
    damage(checkpoint, bad, offset, junk(800))
    assert main(["run", "--restart", str(bad), "--quiet"]) == RunError.exit_code
    one_line(capsys, f"parsph: error: cannot read checkpoint '{bad}': the file is damaged (")


def test_restart_from_no_checkpoint_is_one_line(tmp_path, capsys, box):
    snap = box / "snap_0001.h5"
    damaged = tmp_path / "s.h5"
    damage(snap, damaged, 1000, junk(3000))
    cut = tmp_path / "cut.h5"
    cut.write_bytes((box / "checkpoint_00000004.h5").read_bytes()[:50000])
    (tmp_path / "junk.h5").write_bytes(junk(5000))
    for path, expect in ((snap, f"'{snap}' is a snapshot, not a checkpoint"),
                         (damaged, f"cannot read checkpoint '{damaged}': the file is damaged"),
                         (box, f"'{box}' is a folder, not a checkpoint file: its newest "
                               f"checkpoint is {box / 'checkpoint_00000004.h5'}"),
                         (tmp_path / "none.h5", "none.h5': no such file"),
                         (cut, "cut.h5': Unable to open file (truncated file"),
                         (tmp_path / "junk.h5", "junk.h5': Unable to open file (file signature")):
        assert main(["run", "--restart", str(path), "--quiet"]) == RunError.exit_code, path
        one_line(capsys, expect)


def test_damaged_checkpoint_data_fails_its_checksum(tmp_path, capsys, checkpoint):
    """Twelve zero bytes in the positions (HDF5 checks no data) are found."""
    from parsph.io.checkpoint import read_checkpoint

    with h5py.File(checkpoint, "r") as f:
        d = f["Checkpoint/fields/pos"]
        where = d.id.get_offset() + d.dtype.itemsize * 3 * (d.shape[0] - 7)  # a late row
        assert d.attrs["checksum"].shape == (2,)
    bad = tmp_path / "d.h5"
    damage(checkpoint, bad, where + 4, bytes(12))
    read_checkpoint(checkpoint)  # the intact file passes
    with pytest.raises(RunError, match=r"checksum mismatch in field pos\)$"):
        read_checkpoint(bad)
    assert main(["run", "--restart", str(bad), "--quiet"]) == RunError.exit_code
    one_line(capsys, f"cannot read checkpoint '{bad}': the file is damaged (checksum "
                     "mismatch in field pos)")


def test_checksum_adds_over_slabs():
    """Each rank sums its own rows (written and read on any rank count): the parts
    of any split add to the whole; one changed word, or two swapped rows, differ."""
    from parsph.io.checkpoint import MOD, field_sums

    rng = np.random.default_rng(1)
    for arr in (rng.normal(size=(101, 3)), rng.integers(0, 9, 57), rng.random(40) < 0.5,
                rng.random((0, 3))):
        whole = field_sums(arr, 0)
        for cut in (0, 1, len(arr) // 3, len(arr)):
            a, b = field_sums(arr[:cut], 0), field_sums(arr[cut:], cut)
            assert ((a[0] + b[0]) % MOD, (a[1] + b[1]) % MOD) == whole
    arr = rng.normal(size=(50, 3))
    changed, swapped = arr.copy(), arr.copy()
    changed[7, 1] = 0.0
    swapped[[3, 4]] = arr[[4, 3]]
    assert field_sums(changed, 0)[0] != field_sums(arr, 0)[0]
    assert field_sums(swapped, 0)[0] == field_sums(arr, 0)[0]
    assert field_sums(swapped, 0)[1] != field_sums(arr, 0)[1]


# ---- snapshots ---------------------------------------------------------------

@pytest.mark.parametrize("kind", ["column", "slice", "temperature", "molecular", "profile"])
def test_damaged_snapshot_header_is_one_line_in_plots(tmp_path, capsys, box, kind):
    bad = tmp_path / "s.h5"
    damage(box / "snap_0001.h5", bad, 1000, junk(3000))
    assert main(["plot", kind, str(bad), "--out", str(tmp_path / "p.png")]) == 1
    one_line(capsys, f"'{bad}' is not a readable parsph snapshot (")


def test_snapshot_damaged_after_loading_is_one_line(tmp_path, box):
    import parsph
    from parsph.errors import ParsphError

    path = tmp_path / "s.h5"
    shutil.copy(box / "snap_0001.h5", path)
    snap = parsph.load(path)
    damage(box / "snap_0001.h5", path, 0, junk(path.stat().st_size))
    with pytest.raises(ParsphError, match=r"is not a readable parsph snapshot \(/PartType0/"):
        snap["Density"]


def run_from_file(tmp_path, path) -> int:
    return main(["run", "evrard", "--set", "initial=off", "--set", 'initial.kind="file"',
                 "--set", f'initial.file="{path}"', "--set", "run.max_steps=2",
                 "--out", str(tmp_path / "out"), "--quiet"])


def test_damaged_initial_file_is_one_line(tmp_path, capsys, box):
    bad = tmp_path / "s.h5"
    damage(box / "snap_0001.h5", bad, 1000, junk(3000))
    assert run_from_file(tmp_path, bad) == 2
    one_line(capsys, f"initial.file = '{bad}': the file is damaged (")


@pytest.mark.parametrize("coords,expect", [
    (np.zeros((0, 3)), "/PartType0/Coordinates holds no particles"),
    (1.0, "/PartType0/Coordinates must be an (N, 3) array, not of shape ()"),
    (np.zeros((4, 3, 1)), "/PartType0/Coordinates must be an (N, 3) array, not of shape "
                          "(4, 3, 1)"),
])
def test_badly_shaped_initial_file_is_one_line(tmp_path, capsys, coords, expect):
    path = tmp_path / "f.h5"
    n = np.shape(coords)[0] if np.ndim(coords) else 0
    with h5py.File(path, "w") as f:
        g = f.create_group("PartType0")
        g["Coordinates"] = coords
        g["Velocities"] = np.zeros((n, 3))
        g["Masses"] = np.ones(n)
        g["InternalEnergy"] = np.ones(n)
    assert run_from_file(tmp_path, path) == 2
    one_line(capsys, f"{path}: {expect}")


def test_scalar_masses_are_one_line(tmp_path, capsys):
    path = tmp_path / "f.h5"
    with h5py.File(path, "w") as f:
        g = f.create_group("PartType0")
        g["Coordinates"] = np.zeros((4, 3))
        g["Velocities"] = np.zeros((4, 3))
        g["Masses"] = 1.0
    assert run_from_file(tmp_path, path) == 2
    one_line(capsys, f"{path}: /PartType0/Masses has shape (), expected (n)")


# ---- the cached glass --------------------------------------------------------------

def stored_glass(tmp_path, monkeypatch, how: str):
    """The path of the tiny glass in a cache under tmp_path, stored and then damaged."""
    from parsph.ics import glass as G

    monkeypatch.setenv("PARSPH_CACHE", str(tmp_path / "cache"))
    monkeypatch.setattr(G, "_said_unreadable", set())
    path = G.glass_path(64, 20, 1)
    G.write_glass(path, np.random.default_rng(0).random((64, 3)), [0.3, 0.1])
    size = path.stat().st_size
    if how == "empty":
        path.write_bytes(b"")
    elif how == "cut short":
        path.write_bytes(path.read_bytes()[:size // 2])
    else:  # the metadata after the superblock
        damage(path, path, 200, junk(600))
    return path


@pytest.mark.parametrize("how", ["empty", "cut short", "damaged"])
def test_unreadable_glass_counts_as_missing(tmp_path, monkeypatch, capsys, how):
    from parsph.ics.glass import GlassRequest, unreadable

    path = stored_glass(tmp_path, monkeypatch, how)
    req = GlassRequest(64, 20, 1)
    assert req.path == path and unreadable(path) is not None
    assert not req.stored() and not req.stored()  # said once
    err = capsys.readouterr().err
    assert err == f"parsph: the cached glass {path} is unreadable ({unreadable(path)}); " \
                  "making it again\n"


def test_unreadable_glass_without_preparing_is_one_line(tmp_path, monkeypatch, capsys):
    path = stored_glass(tmp_path, monkeypatch, "cut short")
    assert main(["run", *GLASS, "--out", str(tmp_path / "out"), "--no-prepare"]) == 2
    err = one_line(capsys, f"the cached glass {path} is unreadable (Unable to open file "
                           "(truncated file")
    assert err.endswith("delete it, and 'parsph run' or 'parsph prepare SCENE' makes it again\n")


def test_unreadable_glass_is_made_again(tmp_path, monkeypatch, capsys):
    from parsph.ics.glass import glass, unreadable

    path = stored_glass(tmp_path, monkeypatch, "damaged")
    assert main(["prepare", *GLASS]) == 0
    err = capsys.readouterr().err
    assert "Traceback" not in err
    assert err.startswith(f"parsph: the cached glass {path} is unreadable ("), err
    assert unreadable(path) is None and glass(64, 20, 1).shape == (64, 3)
    with h5py.File(path, "r") as f:  # relaxed anew (the damaged file said 1 step)
        assert f.attrs["relaxation_steps"] > 1
    assert not list(path.parent.glob("*.tmp"))
