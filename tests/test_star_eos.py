"""Stars of any EOS in scenes: a polytrope, an encounter and an embedded star with
the tabulated h2_he gas or a barotrope are built from the hydrostatic model of
their EOS (solved and stored by preparation), relax with their own EOS under
a cache name of their own, and run."""
import numpy as np
import pytest
from mpi4py import MPI

from parsph.analysis.lane_emden import solve
from parsph.errors import SceneError
from parsph.ics import GENERATORS, requirements
from parsph.ics.relax import RelaxedStarRequest
from parsph.ics.star_model import StarModelRequest, model_temperature, read_model, star_request
from parsph.prepare import prepare, simulation
from parsph.scene import load_scene
from parsph.units import MJUP, MSUN

#: msun/au code units; the barotrope of the cloud_collapse scene (gamma 7/5 above rho_1)
PHYSICAL = ["units.mass=msun", "units.length=au"]
BAROTROPE = PHYSICAL + ["eos.kind=barotropic", "eos.cs=6.2509e-3", "eos.rho_1=1.6837e-9",
                        "eos.rho_2=9.5972e-4", "eos.rho_3=16.837"]
MASS = 10 * MJUP / MSUN
PROTOPLANET = PHYSICAL + ["eos.kind=h2_he", f"initial.mass={MASS!r}", "initial.radius=0.1"]
SMALL = ["initial.n=400", "initial.base=lattice", "initial.relax=0", "run.snapshots=false"]


@pytest.fixture(scope="module")
def cache(tmp_path_factory):
    """One cache for the module: the protoplanet's model is solved once (~15 s)."""
    path = tmp_path_factory.mktemp("cache")
    with pytest.MonkeyPatch.context() as mp:
        mp.setenv("PARSPH_CACHE", str(path))
        yield path


def generated(scene) -> dict:
    prepare(scene, MPI.COMM_SELF)
    return GENERATORS[scene.initial_kind].generate(scene.initial, scene)


def run(scene, steps: int, tmp_path):
    sim = simulation(scene, comm=MPI.COMM_SELF, out_dir=tmp_path / "run", quiet=True)
    sim.run()
    assert sim.step_count == steps
    for k in ("pos", "vel", "rho", "P", "acc"):
        assert np.all(np.isfinite(sim.store[k])), k
    return sim


def stretched_radii(model, n: int) -> np.ndarray:
    """Where the k-th of n particles of the stretched ball lands: M(<r) / M = (k + 1/2) / n."""
    return model.radius_of_fraction((np.arange(n) + 0.5) / n)


def test_h2_he_protoplanet_is_its_model_and_runs(cache, tmp_path):
    """10 Jupiter masses of h2_he gas within 0.1 au: the ball stretched to the model's
    M(<r), u on the model's adiabat at the model's density (not the ideal-gas u of
    a Lane-Emden polytrope), and a few steps."""
    scene = load_scene("polytrope", PROTOPLANET + SMALL + ["run.max_steps=3"])
    req = star_request(scene, MASS, 0.1)
    assert requirements(scene) == [req]
    out = generated(scene)
    model = read_model(req)
    assert model.mass == pytest.approx(MASS, rel=1e-6)
    assert model.radius == pytest.approx(0.1, rel=1e-6)
    r = np.linalg.norm(out["pos"], axis=1)
    assert np.allclose(r, stretched_radii(model, 400), rtol=1e-13, atol=0.0)
    assert np.array_equal(out["u"], model.u_of_rho(model.rho_at(r)))
    assert np.sum(out["mass"]) == pytest.approx(MASS, rel=1e-14)
    # the Lane-Emden star of the same M and R with an ideal gas of mu = 2.35 would be
    # far from this one: the model's centre is 216 times denser than its mean, not 6
    alpha, rho_c, K = solve(1.5).scaled(MASS, 0.1, 1.0)
    assert model.rho_c / rho_c > 30.0
    T = model_temperature(req)
    assert 1.5e4 < T[0] < 2.2e4 and T[-1] < 1.0  # hot centre, cold surface
    run(scene, 3, tmp_path)


def test_barotropic_star_is_bounded_and_runs(cache, tmp_path):
    """0.05 Msun within 10 au with the collapse scene's barotrope: the least condensed
    sphere of that mass inside R (the isothermal envelope has no surface), no u."""
    scene = load_scene("polytrope", BAROTROPE + SMALL + ["initial.mass=0.05",
                                                         "initial.radius=10.0",
                                                         "run.max_steps=3"])
    out = generated(scene)
    model = read_model(star_request(scene, 0.05, 10.0))
    assert model.radius == 10.0 and model.mass == pytest.approx(0.05, rel=1e-9)
    assert model.rho[-1] > 0.0  # the boundary is not a surface
    assert np.allclose(np.linalg.norm(out["pos"], axis=1), stretched_radii(model, 400),
                       rtol=1e-13, atol=0.0)
    assert "u" not in out
    run(scene, 3, tmp_path)


def test_relaxation_uses_the_scenes_eos_and_its_own_file(cache):
    """A polytrope relaxes with P = K rho^gamma of its Lane-Emden K (the cache names
    of before); a star of another EOS with that EOS, so that stars of different
    EOS never share a file."""
    relaxed = ["initial.relax=1", "initial.n=400", "initial.base=lattice"]
    ideal = requirements(load_scene("polytrope", PHYSICAL + relaxed + [f"initial.mass={MASS!r}",
                                                                       "initial.radius=0.1"]))
    h2_he = requirements(load_scene("polytrope", PROTOPLANET + relaxed))
    baro = requirements(load_scene("polytrope", BAROTROPE + relaxed + [f"initial.mass={MASS!r}",
                                                                       "initial.radius=0.1"]))
    assert [type(r) for r in ideal] == [RelaxedStarRequest]
    assert [type(r) for r in h2_he] == [StarModelRequest, RelaxedStarRequest]
    assert [type(r) for r in baro] == [StarModelRequest, RelaxedStarRequest]
    K = solve(1.5).scaled(MASS, 0.1, 1.0)[2]
    assert ideal[0].raw["eos"] == {"kind": "polytropic", "K": K, "gamma": 1.0 + 1.0 / 1.5}
    assert h2_he[1].raw["eos"]["kind"] == "h2_he"
    assert baro[1].raw["eos"]["kind"] == "barotropic"
    names = {ideal[0].path.name, h2_he[1].path.name, baro[1].path.name}
    assert len(names) == 3
    assert h2_he[1].path.name.startswith("star_h2_he_400_")
    assert ideal[0].path.name.startswith("polytrope_400_")
    # the relaxation scene's own star is the same model
    from parsph.scene import build_scene

    assert requirements(build_scene(h2_he[1].raw))[0] == h2_he[0]


def test_central_temperature(cache):
    """At a central temperature the radius follows from the model: the relaxation,
    which lasts dynamical times of that radius, is named once the model is stored."""
    scene = load_scene("polytrope", PROTOPLANET + ["initial.relax=1", "initial.n=400",
                                                   "initial.base=lattice",
                                                   "initial.central_temperature=17954.0"])
    first = requirements(scene)
    assert [type(r) for r in first] == [StarModelRequest] and first[0].radius == 0.0
    assert first[0].central_temperature == 17954.0
    for bad in (PHYSICAL, BAROTROPE):
        scene = load_scene("polytrope", bad + ["initial.central_temperature=1e4"])
        with pytest.raises(SceneError, match=r"initial.central_temperature needs a gas with a "
                                             r"temperature \(eos.kind = 'h2_he'\)"):
            requirements(scene)


def test_encounter_and_embedded_stars_of_a_barotrope(cache):
    """Both bodies of an encounter, and an embedded star, come from their models; an
    embedded medium without energy equation carries no u."""
    scene = load_scene("capture", BAROTROPE + ["initial.relax=0", "initial.base=lattice",
                                               "initial.n_1=300", "initial.n_2=100",
                                               "initial.mass_1=0.05", "initial.radius_1=10.0",
                                               "initial.mass_2=0.01", "initial.radius_2=3.0",
                                               "initial.pericentre=20.0",
                                               "initial.separation=60.0"])
    reqs = requirements(scene)
    assert reqs == [star_request(scene, 0.05, 10.0), star_request(scene, 0.01, 3.0)]
    out = generated(scene)
    assert out["pos"].shape == (400, 3) and "u" not in out
    assert np.sum(out["mass"][:300]) == pytest.approx(0.05, rel=1e-14)
    scene = load_scene("embedded_polytrope", BAROTROPE + [
        "initial.relax=0", "initial.base=lattice", "initial.n=300", "initial.n_medium=200",
        "initial.mass=0.05", "initial.radius=10.0"])
    out = generated(scene)
    assert out["pos"].shape == (500, 3) and "u" not in out
    from parsph.ics.embedded import _star_params
    from parsph.ics.gravitating import polytrope_body

    body = polytrope_body(_star_params(scene.initial), scene)
    assert np.array_equal(out["pos"][:300], body["pos"] - body["pos"].mean(axis=0))
    assert np.allclose(np.linalg.norm(body["pos"], axis=1),
                       stretched_radii(read_model(star_request(scene, 0.05, 10.0)), 300),
                       rtol=1e-13, atol=0.0)


def test_no_hydrostatic_star_is_one_clear_error(cache):
    """The whole collapsing cloud of the collapse scene has no hydrostatic sphere:
    at 10 K, 1 Msun within 3342 au holds only 0.33 Msun."""
    scene = load_scene("polytrope", BAROTROPE + SMALL + ["initial.mass=1.0",
                                                         "initial.radius=3342.29"])
    with pytest.raises(SceneError, match=r"no hydrostatic sphere of mass 1 within radius "
                                         r"3342.29: the most this EOS holds there is 0.32"
                                         r".*: change initial.mass or initial.radius"):
        prepare(scene, MPI.COMM_SELF)
