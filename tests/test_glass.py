"""The relaxed glass: low density noise, no lattice directions, stored and reused."""
import numpy as np
from scipy.spatial import cKDTree

from mpi4py import MPI

from parsph.ics import glass as G
from parsph.prepare.glass import make_glass


def density_noise(store) -> float:
    """rms deviation over mean of the SPH density."""
    return float(np.std(store["rho"]) / np.mean(store["rho"]))


def axis_alignment(pos: np.ndarray) -> float:
    """Mean over particles of max(|n_x|, |n_y|, |n_z|) of the direction to the
    nearest neighbour (periodic unit cube): 1 on a cubic lattice, ~0.78 for
    isotropic directions."""
    tree = cKDTree(pos, boxsize=1.0)
    _, idx = tree.query(pos, k=2)
    d = pos[idx[:, 1]] - pos
    d -= np.round(d)
    n = d / np.linalg.norm(d, axis=1)[:, None]
    return float(np.mean(np.max(np.abs(n), axis=1)))


def test_glass_is_smooth_isotropic_and_stored(tmp_path, monkeypatch, run):
    monkeypatch.setenv("PARSPH_CACHE", str(tmp_path / "cache"))
    make_glass(G.GlassRequest(2000, 50, 3), MPI.COMM_SELF)
    pos = G.glass(2000, n_neigh=50, seed=3)
    path = G.glass_path(2000, 50, 3)
    assert path.exists()
    import h5py

    with h5py.File(path) as f:
        noise, steps = f.attrs["density_noise"], f.attrs["relaxation_steps"]
    # measured: random start 0.27, relaxed below 0.01 in ~100 steps
    assert noise < 0.012, noise
    rng = np.random.default_rng(0)
    iso = axis_alignment(rng.uniform(size=(2000, 3)))
    assert abs(axis_alignment(pos) - iso) < 0.03
    # reused: the same bits, read from the file
    assert np.array_equal(G.glass(2000, n_neigh=50, seed=3), pos)
    # a scene on the glass: density noise far below a random box
    sim = run("box", ["initial=off", "initial.kind=glass", "initial.n=2000", "initial.seed=3",
                      "run.max_steps=1", "run.snapshots=false"])
    rnd = run("box", ["initial=off", "initial.kind=random_box", "initial.n=2000",
                      "run.max_steps=1", "run.snapshots=false"])
    assert density_noise(sim.store) < 0.2 * density_noise(rnd.store)
    print(f"glass: noise {noise:.4f} after {steps} steps; alignment {axis_alignment(pos):.3f} "
          f"(isotropic {iso:.3f})")


def test_polytrope_stretched_from_a_glass(tmp_path, monkeypatch, run):
    """An n = 1.5 polytrope made by stretching a glass ball (not by unequal
    masses) holds its profile over 3 dynamical times as well as the lattice
    one: Lagrangian radii (10, 50, 90%) drift below 5% (1000 particles; measured
    4.2, 3.7, 3.8% from the glass, 4.3, 3.8, 3.2% from the lattice: at this
    size the drift is the relaxation of a 1000-particle star, not the base)."""
    from parsph.analysis.errors import lagrangian_radii

    monkeypatch.setenv("PARSPH_CACHE", str(tmp_path / "cache"))
    sim = run("polytrope", ["initial.n=1000", "initial.base=glass", "initial.relax=0", "run.t_end=3",
                            "run.output_every=0", "run.snapshots=false"])
    m = sim.store["mass"]
    assert np.all(m == m[0])  # equal masses: central condensation by stretching only
    first = initial_positions(sim)
    r0 = lagrangian_radii(first, m)
    r1 = lagrangian_radii(sim.store["pos"], m)
    drift = np.abs(r1 / r0 - 1)
    print(f"glass polytrope: Lagrangian radii drift {np.round(drift, 4)}")
    assert drift.max() < 0.05


def initial_positions(sim):
    from parsph.prepare import simulation

    return simulation(sim.scene, comm=MPI.COMM_SELF, out_dir=sim.output.dir / "ics",
                      quiet=True).store["pos"]


def test_sedov_on_a_glass_is_round(tmp_path, monkeypatch, run):
    """The Sedov blast on a lattice runs ahead along the lattice axes (the
    octagonal blast of docs/images/sedov_slice.png); on a glass it is round:
    the density peak along the axes and along the diagonals agree to 3%
    (20^3: glass 0.318 vs 0.321; lattice 0.356 vs 0.328, 8.5% apart).
    The kinetic-energy radius is -2.3% on the glass, -0.3% on the lattice."""
    monkeypatch.setenv("PARSPH_CACHE", str(tmp_path / "cache"))

    def axis_vs_diagonal(base):
        s = run("sedov", ["initial.n=20", f"initial.base={base}", "run.t_end=0.05",
                          "run.output_every=0", "run.snapshots=false"]).store
        r = np.linalg.norm(s["pos"], axis=1)
        align = np.max(np.abs(s["pos"]), axis=1) / np.maximum(r, 1e-12)
        peak = [r[m][np.argmax(s["rho"][m])] for m in (align > 0.95, align < 0.65)]
        return peak[0] / peak[1] - 1

    assert abs(axis_vs_diagonal("glass")) < 0.03
    assert abs(axis_vs_diagonal("lattice")) > 0.05
