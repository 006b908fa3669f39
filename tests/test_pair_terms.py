"""Pair terms of the fused force loop (parsph.physics.pairloop): one from outside the
package (tests/pair_drag.py) changes the forces exactly as its formula says, and
without it the loop and the run are the ones of a scene that never heard of it."""
import numpy as np
import pytest
from mpi4py import MPI
from pair_drag import DragTerm, PairDrag

from parsph.effects import register_effect, unregister_effect
from parsph.engine import Simulation
from parsph.kernels import kernel_dw
from parsph.physics import pairloop, pairloop_files
from parsph.scene import load_scene

NOH = ["initial.n=600", "viscosity=off", "conductivity=off", "run.snapshots=false"]


@pytest.fixture
def drag():
    register_effect(PairDrag)
    yield
    unregister_effect("pair_drag")


def first_evaluation(sets, tmp, base=NOH):
    sim = Simulation(load_scene("noh", base + sets), comm=MPI.COMM_SELF, out_dir=tmp, quiet=True)
    sim.initialise()
    return sim


def direct_sum(sim, k):
    """acc and du of the pressure force plus the drag, summed over the neighbour lists
    in numpy (the cold infall: every pair approaches, so the drag acts on all)."""
    s, ctx = sim.store, sim.ctx
    assert not ctx.period.any()
    i = np.repeat(ctx.targets, np.diff(ctx.nbr_off))
    j = ctx.nbr_idx
    i, j = i[i != j], j[i != j]
    x = s["pos"][i] - s["pos"][j]
    v = s["vel"][i] - s["vel"][j]
    r2 = (x * x).sum(1)
    r = np.sqrt(r2)
    hij = 0.5 * (s["h"][i] + s["h"][j])
    gw = np.array([kernel_dw(a, b, 3, ctx.norm, ctx.kernel) for a, b in zip(r, hij)]) / r
    vdotr = (v * x).sum(1)
    drag = -k * hij * vdotr / (r2 + 0.01 * hij * hij)
    prho2, m = s["prho2"], s["mass"][j]
    f = m * (prho2[i] + prho2[j] + drag) * gw
    acc = np.zeros_like(s["acc"])
    np.add.at(acc, i, -f[:, None] * x)
    du = np.zeros_like(s["du"])
    np.add.at(du, i, m * (prho2[i] + 0.5 * drag) * gw * vdotr)
    return acc, du


def test_drag_follows_its_formula(drag, tmp_path):
    sim = first_evaluation(["pair_drag.k=0.7"], tmp_path)
    assert "drag.pair" in sim.pipeline()["effects"]
    assert list(sim.ctx.pair_terms) == ["pressure", "pair_drag"]
    acc, du = direct_sum(sim, 0.7)
    scale = np.abs(acc).max()
    assert scale > 0 and np.abs(sim.store["acc"] - acc).max() < 1e-12 * scale
    assert np.abs(sim.store["du"] - du).max() < 1e-12 * np.abs(du).max()
    # the pair forces are antisymmetric: the total momentum does not change
    m = sim.store["mass"][:, None]
    assert np.abs((m * sim.store["acc"]).sum(0)).max() < 1e-13 * (m * np.abs(acc)).sum()
    # and it is a drag: the kinetic energy it removes is the heat it makes
    off = first_evaluation([], tmp_path / "off")
    m = sim.store["mass"]
    work = (m[:, None] * sim.store["vel"] * (sim.store["acc"] - off.store["acc"])).sum()
    heat = (m * (sim.store["du"] - off.store["du"])).sum()
    assert work < 0 and abs(work + heat) < 1e-12 * abs(work)


def test_without_the_term_the_loop_is_the_old_one(drag, tmp_path):
    """Registered but not asked for, the toy changes no bit and no line of the loop."""
    with_drag = first_evaluation(["pair_drag.k=0.7"], tmp_path / "drag")
    unused = first_evaluation([], tmp_path / "unused")
    terms = pairloop.ordered(with_drag.ctx.pair_terms.values())
    loop = pairloop.fused_loop(terms)
    without = pairloop.fused_loop([t for t in terms if not isinstance(t, DragTerm)])
    unregister_effect("pair_drag")
    never = first_evaluation([], tmp_path / "never")
    base = pairloop.fused_loop(never.ctx.pair_terms.values())
    assert pairloop.fused_loop(unused.ctx.pair_terms.values()).key == base.key
    assert without.key == base.key and without.source == base.source
    assert loop.key != base.key and "drag_ij" in loop.source and "drag" not in base.source
    for f in ("acc", "du", "h", "rho"):
        assert np.array_equal(unused.store[f], never.store[f]), f
        assert np.array_equal(with_drag.store[f], never.store[f]) == (f in ("h", "rho")), f


def test_terms_order_and_declared_reads(drag, tmp_path):
    sim = first_evaluation(["pair_drag.k=0.7"], tmp_path, base=NOH[:1])
    names = [t.name for t in pairloop.ordered(sim.ctx.pair_terms.values())]
    assert names == ["pressure", "viscosity", "conductivity", "pair_drag"]
    for e in sim.effects:  # what a term reads of j its effect declares (the ghosts bring it)
        if getattr(e, "term", None) is not None:
            assert e.term is sim.ctx.pair_terms[e.term.name]
            assert set(e.term.neighbour_reads) <= set(e.neighbour_reads) <= set(e.reads)
    terms = pairloop.ordered(sim.ctx.pair_terms.values())
    assert pairloop.fused_loop(terms).source == pairloop.fused_loop(terms[::-1]).source


def test_generated_loop_is_written_once_per_sources(tmp_path, monkeypatch):
    """The cache file is named by the loop text and the sources it inlines: another
    term module (here: the drag's, changed) gives another file, never stale code."""
    text, _ = pairloop.loop_source([DragTerm(1.0)])
    a = pairloop.sources_digest([DragTerm(1.0)])
    monkeypatch.setattr(pairloop_files.inspect, "getsourcefile", lambda cls: str(tmp_path / "x.py"))
    (tmp_path / "x.py").write_text("one")
    b = pairloop.sources_digest([DragTerm(1.0)])
    (tmp_path / "x.py").write_text("two")
    assert len({a, b, pairloop.sources_digest([DragTerm(1.0)])}) == 3
    path = tmp_path / "loop.py"
    pairloop._write_once(path, text)
    stamp = path.stat().st_mtime_ns
    pairloop._write_once(path, "other")
    assert path.read_text() == text and path.stat().st_mtime_ns == stamp
