"""The force loop that computes each pair once (parsph.physics.pair_mirror) gives the
bits of the loop that visits every pair from both sides: for every term that
mirrors, with all rows as targets, a block-step subset among inactive rows, ghost
rows, several thread runs, coincident particles and targets out of row order."""
import numpy as np
import pytest

from parsph.kernels import KERNEL_CODES, kernel_norm
from parsph.physics import pairloop
from parsph.physics.conductivity import ConductivityTerm
from parsph.physics.hydro import PressureTerm
from parsph.physics.pair_mirror import MIRROR_ARGS, mirrored
from parsph.physics.softening_terms import SofteningTerm
from parsph.physics.viscosity import ViscosityTerm
from parsph.tree.neighbour_lists import compact_lists

N = 400


def both_sides(term):
    """The same term, visiting every pair from both sides (the loop before mirrors)."""
    plain = type(f"Plain{type(term).__name__}", (type(term),), {"mirrors": False})
    copy = plain.__new__(plain)
    copy.__dict__.update(term.__dict__)
    return copy


def particles(seed=3, period=(1.0, 0.0, 0.0)):
    rng = np.random.default_rng(seed)
    pos = rng.random((N, 3))
    pos[7] = pos[8]  # a coincident pair
    h = 0.09 * (1.0 + 0.4 * rng.random(N))
    env = {"pos": pos, "h": h, "vel": rng.normal(size=(N, 3)), "mass": 1.0 + rng.random(N),
           "period": np.array(period), "dim": 3, "kernel": KERNEL_CODES["cubic"],
           "norm": kernel_norm(KERNEL_CODES["cubic"], 3)}
    for name in ("prho2", "cs", "rho", "balsara", "omega", "zeta", "u", "P"):
        env[name] = 0.5 + rng.random(N)
    env["gradv"] = rng.normal(size=(N, 3, 3))
    env.update(visc_alpha=1.0, visc_beta=2.0, visc_eta2=0.01, eta_crit=1.2, cond=0.7)
    # symmetric lists in row order, self included: r_ij < 2 h_ij (minimum image on x)
    d = pos[:, None, :] - pos[None, :, :]
    d[..., 0] -= np.round(d[..., 0])
    r = np.sqrt((d * d).sum(-1))
    near = r < (h[:, None] + h[None, :])
    env["off"] = np.concatenate(([0], np.cumsum(near.sum(1)))).astype(np.int64)
    env["idx"] = np.nonzero(near)[1].astype(np.int64)
    return env


TERMS = {
    "pressure, viscosity with Balsara, conductivity": [
        PressureTerm(True), ViscosityTerm(1.0, 2.0, 0.01, True, None), ConductivityTerm(0.7)],
    "grad-h pressure, softening, reconstructed viscosity": [
        PressureTerm(True, gradh=True), SofteningTerm(),
        ViscosityTerm(1.0, 2.0, 0.01, False, 1.2)],
    "pressure alone, no energy equation": [PressureTerm(False)],
}


def run(terms, env, targets, chunks=0):
    """The outputs (acc, du, mumax) of the loop of ``terms`` over ``targets``."""
    loop = pairloop.fused_loop(terms)
    off, idx = compact_lists(env["off"], env["idx"], targets)
    out = {"acc": np.zeros((targets.size, 3)), "du": np.full(targets.size, np.nan),
           "mumax": np.full(targets.size, np.nan)}
    given = {**env, **out, "targets": targets, "off": off, "idx": idx}
    args = [given[name] for name in loop.names if name not in MIRROR_ARGS]
    args += loop.mirror_arguments(targets, env["pos"].shape[0])
    if chunks:
        loop.threaded(chunks, *args)
    else:
        loop.serial(*args)
    return out


def same_bits(a, b):
    return all(np.array_equal(a[k], b[k], equal_nan=True) for k in a)


@pytest.mark.parametrize("name", TERMS)
def test_each_pair_once_gives_the_bits_of_both_sides(name):
    terms = TERMS[name]
    assert pairloop.fused_loop(terms).mirror_sums is not None
    plain = [both_sides(t) for t in terms]
    assert pairloop.fused_loop(plain).mirror_sums is None
    env = particles()
    rng = np.random.default_rng(5)
    every = np.arange(N)
    subset = np.sort(rng.choice(N, N // 3, replace=False))  # inactive rows, ghosts between
    for targets in (every, subset, every[20:300]):
        ref = run(plain, env, targets)
        assert np.abs(ref["acc"]).max() > 0
        assert same_bits(run(terms, env, targets), ref)
    # out of row order no pair is mirrored, and the sums are still those of each target
    backwards = every[::-1].copy()
    assert same_bits(run(terms, env, backwards), run(plain, env, backwards))


def test_thread_runs_give_the_same_bits():
    terms = TERMS["pressure, viscosity with Balsara, conductivity"]
    env = particles(seed=11, period=(1.0, 1.0, 1.0))
    ref = run([both_sides(t) for t in terms], env, np.arange(N))
    for chunks in (1, 3, 7):
        assert same_bits(run(terms, env, np.arange(N), chunks), ref)


def test_the_mirror_exchanges_the_roles():
    code = "f = mass[j] * (poi * gwi + zeta[j] * gwj)\nax -= f * dx\nmmax = max(mmax, mu)"
    assert mirrored(code, ["ax", "mmax"], ["f", "poi"]).splitlines() == [
        "f_m = mass[i] * (poi_m * gwj + zeta[i] * gwi)",
        "msum[tj, 0] -= f_m * (-dx)",
        "msum[tj, 1] = max(msum[tj, 1], mu)"]


@pytest.mark.parametrize("scene,sets", [
    ("sedov", ["initial.n=10", "integrator.block_levels=3"]),  # a lattice: pairs at the edge
    ("evrard", ["initial.n=500"]),
])
def test_runs_hand_the_loop_reciprocal_lists(scene, sets, monkeypatch, tmp_path):
    """Every list the force loop gets is in row order and reciprocal among its targets
    (a pair at the exact edge of the test is in both lists or in neither)."""
    from parsph.prepare import simulation
    from parsph.scene import load_scene

    seen = []
    run_loop = pairloop.FusedLoop.run

    def checked(self, ctx, common, terms):
        targets, off, idx = common[0], common[1], common[2]
        rows = np.repeat(targets, np.diff(off))
        assert np.all(np.diff(targets) > 0)
        assert np.all(np.diff(idx)[np.diff(rows) == 0] > 0)
        target = np.zeros(common[3].shape[0], bool)
        target[targets] = True
        both = target[idx] & (rows != idx)
        pairs = set(zip(rows[both].tolist(), idx[both].tolist()))
        seen.append(all((j, i) in pairs for i, j in pairs))
        return run_loop(self, ctx, common, terms)

    monkeypatch.setattr(pairloop.FusedLoop, "run", checked)
    sim = simulation(load_scene(scene, sets + ["run.snapshots=false", "run.t_end=1e9"]),
                     out_dir=str(tmp_path), quiet=True)
    sim.initialise()
    for _ in range(4):
        sim.step()
    assert len(seen) >= 5 and all(seen)
