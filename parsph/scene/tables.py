"""The parameter dataclasses of the built-in scene tables, and the table registry.

Each ``[table]`` of a scene file maps onto one dataclass here; :data:`TABLES`
is the registry the validator reads (effects registered from outside the
package add their tables to it at import time).
"""
from __future__ import annotations

from dataclasses import dataclass

from parsph.params import param
from parsph.scene.validate import MAX_NAME_BYTES, check_file_name


@dataclass(frozen=True)
class RunParams:
    name: str = param("run", "name of the run and of its output folder in runs/: a plain "
                      "folder name (no slash, backslash or control character; not '.' or "
                      f"'..'), at most {MAX_NAME_BYTES} bytes")
    t_end: float = param(1.0, "end time of the run", unit="time", min=0.0, min_exclusive=True)
    max_steps: int = param(0, "stop after this many steps (0: no limit)", min=0)
    stop_density: float = param(0.0, "stop once the peak density reaches this, e.g. when a "
                                "collapse has formed its core (0: no limit)", unit="density",
                                min=0.0)
    output_every: float = param(0.0, "snapshot interval in time (0: only the first and last)",
                                unit="time", min=0.0)
    output_every_steps: int = param(0, "snapshot interval in steps (0: off)", min=0)
    log_every: int = param(10, "print a step line every this many steps (every step goes "
                           "to timing.csv)", min=1)
    snapshots: bool = param(True, "write HDF5 snapshots")
    threads: int = param(1, "numba threads per rank for the neighbour search, density, force "
                         "and gravity loops (the same bits for any number)", min=1)

    def __post_init__(self) -> None:
        # here, not in the validator: a Python-API scene and a restart build RunParams too
        check_file_name("run.name", self.name)


@dataclass(frozen=True)
class DomainParams:
    dim: int = param(3, "number of spatial dimensions", choices=(1, 2, 3))
    periodic: tuple[bool, bool, bool] = param((False, False, False), "periodic boundary per axis")
    box_lo: tuple[float, float, float] = param((0.0, 0.0, 0.0), "lower corner of the periodic box",
                                               unit="length")
    box_hi: tuple[float, float, float] = param((1.0, 1.0, 1.0), "upper corner of the periodic box",
                                               unit="length")
    rebalance: float = param(1.05, "redraw the rank domains when the max/mean of the measured "
                             "cost per rank would exceed this", min=1.0)


@dataclass(frozen=True)
class HydroParams:
    kernel: str = param("cubic", "smoothing kernel: M4 cubic spline or truncated Gaussian",
                        choices=("cubic", "gaussian"))
    n_neigh: int = param(0, "neighbour number N_N (0: 5, 20, 50 in 1, 2, 3D)", min=0)
    h_method: str = param("exact", "exact k-th-neighbour h, or the iterative update "
                          "(formulation = 'thesis')", choices=("exact", "iterative"))
    formulation: str = param("thesis", "thesis: h from the N_N-th neighbour, pair-mean kernel "
                             "h_ij, no dh terms; gradh: h = eta (m/rho)^(1/d) solved with the "
                             "density, Omega terms in the force and the matching gravitational "
                             "softening terms (energy conserved without bookkeeping)",
                             choices=("thesis", "gradh"))
    h_tolerance: float = param(1e-6, "gradh: relative tolerance of the h-rho iteration",
                               min=0.0, max=0.01, min_exclusive=True)
    h_min: float = param(0.0, "floor on the smoothing length", unit="length", min=0.0)
    leaf_size: int = param(8, "particles per tree leaf", min=1)


@dataclass(frozen=True)
class UnitsParams:
    mass: str | float = param("none", "mass unit: a name ('g', 'kg', 'mearth', 'mjup', 'msun'), "
                              "grams as a number, or 'none' (dimensionless)")
    length: str | float = param("none", "length unit: a name ('cm', 'm', 'km', 'rsun', 'au', "
                                "'pc'), centimetres as a number, or 'none' (dimensionless); "
                                "the time unit follows from G = 1")


@dataclass(frozen=True)
class EosParams:
    kind: str = param("ideal", "equation of state",
                      choices=("ideal", "isothermal", "polytropic", "barotropic", "h2_he"))
    gamma: float = param(5.0 / 3.0, "ratio of specific heats (ideal, polytropic)", min=1.0)
    cs: float = param(1.0, "sound speed (isothermal), isothermal sound speed c0 below rho_1 "
                      "(barotropic)", unit="velocity", min=0.0, min_exclusive=True)
    K: float = param(1.0, "polytropic constant of P = K rho^gamma", min=0.0, min_exclusive=True)
    rho_1: float = param(1.0, "barotropic: density where gamma 1 -> 7/5 (Bate 1998: "
                         "1e-13 g/cm^3; the default makes it the density unit)", unit="density",
                         min=0.0, min_exclusive=True)
    rho_2: float = param(5.7e5, "barotropic: density where gamma 7/5 -> 1.1 (Bate 1998 ratio "
                         "rho_2 / rho_1 = 5.7e5)", unit="density", min=0.0, min_exclusive=True)
    rho_3: float = param(1e10, "barotropic: density where gamma 1.1 -> 5/3 (Bate 1998 ratio "
                         "rho_3 / rho_1 = 1e10)", unit="density", min=0.0, min_exclusive=True)
    X: float = param(0.7, "h2_he: hydrogen mass fraction", min=0.0, max=1.0)
    Y: float = param(0.28, "h2_he: helium mass fraction (metals, 1 - X - Y, carry mass only)",
                     min=0.0, max=1.0)
    T_diss: float = param(2000.0, "h2_he: H2 dissociation crossover temperature, where "
                          "4.48 eV per molecule is absorbed", unit="K", min=0.0,
                          min_exclusive=True)


@dataclass(frozen=True)
class ViscosityParams:
    kind: str = param("monaghan_gingold", "artificial viscosity", choices=("monaghan_gingold",))
    alpha: float = param(1.0, "linear viscosity coefficient", min=0.0)
    beta: float = param(2.0, "quadratic viscosity coefficient", min=0.0)
    eta2: float = param(0.01, "eta^2 / h_ij^2 in mu_ij", min=0.0, min_exclusive=True)
    balsara: bool = param(False, "Balsara shear switch")
    reconstruct: bool = param(False, "v_ij in mu_ij from the velocities linearly reconstructed "
                              "to the pair midpoint, van Leer limited (Frontiere et al. 2017, "
                              "Rosswog 2020): no viscosity in a smooth (linear) compression")


@dataclass(frozen=True)
class ConductivityParams:
    kind: str = param("price", "artificial conductivity (thermal diffusion of u)",
                      choices=("price",))
    alpha_u: float = param(1.0, "coefficient alpha_u of the conductivity term", min=0.0)


@dataclass(frozen=True)
class IntegratorParams:
    kind: str = param("leapfrog", "time integrator: kick-drift-kick leapfrog, or embedded "
                      "improved Euler (Heun) with error control", choices=("leapfrog", "heun"))
    courant: float = param(0.3, "Courant factor on h / (c + 1.2 (alpha c + beta mu_max))",
                           min=0.0, max=1.0, min_exclusive=True)
    force_factor: float = param(0.3, "factor of the force criterion sqrt(h / |a|)", min=0.0,
                                min_exclusive=True)
    energy_factor: float = param(0.3, "factor of the cooling criterion u / |du/dt| (du < 0)",
                                 min=0.0, min_exclusive=True)
    tolerance: float = param(1e-3, "Heun: error tolerance per step (|dx|/h, |dv| dt/h, |du|/u)",
                             min=0.0, min_exclusive=True)
    dt_max: float = param(0.0, "largest time step (0: no limit)", unit="time", min=0.0)
    block_levels: int = param(0, "leapfrog with block time steps: each particle steps at "
                              "dt_max / 2^k with up to this many levels k below the longest "
                              "(0: one global step)", min=0, max=30)
    block_ratio: int = param(4, "block time steps: neighbours' steps differ by at most this "
                             "factor (Saitoh-Makino limiter; 2 costs more and conserves "
                             "energy better in shocks)", choices=(2, 4, 8))
    block_contrast: float = param(3.0, "block time steps: a neighbour whose criterion is "
                                  "below 1/block_contrast of a particle's own sets its step "
                                  "(2 costs more and conserves energy better; 0: off)",
                                  min=0.0)
    dt_min: float = param(1e-12, "time-step floor: the run stops with a diagnosis below it",
                          unit="time", min=0.0)


@dataclass(frozen=True)
class GravityParams:
    G: float = param(1.0, "gravitational constant in code units", min=0.0, min_exclusive=True)
    method: str = param("tree", "Barnes-Hut tree, or direct summation (reference, small N)",
                        choices=("tree", "direct"))
    softening: str = param("kernel", "kernel: a sphere of the hydro kernel's mass "
                           "profile (width h_ij; M4, or the Gaussian's erf law); plummer: "
                           "epsilon; none: point masses", choices=("kernel", "plummer", "none"))
    epsilon: float = param(0.01, "Plummer softening length", unit="length", min=0.0,
                           min_exclusive=True)
    h_grav: str = param("hydro", "gravitational h: the hydro h (floored by h_floor), the "
                        "constant h_const, or (no [hydro]) gradh: h = eta (m/rho)^(1/3) of the "
                        "kernel's density with the softening's grad-h terms (Price & Monaghan "
                        "2007), which conserve energy", choices=("hydro", "constant", "gradh"))
    h_const: float = param(0.05, "constant gravitational h (h_grav = 'constant')", unit="length",
                           min=0.0, min_exclusive=True)
    h_floor: float = param(0.0, "floor on the gravitational h", unit="length", min=0.0)
    n_neigh: int = param(50, "neighbour number of the k-th-neighbour h when there is no [hydro]",
                         min=1)
    theta: float = param(0.5, "opening angle of the geometric criterion (size / d < theta)",
                         min=0.0, max=2.0, min_exclusive=True)
    criterion: str = param("geometric", "node opening: geometric, or relative (GADGET: "
                           "G M l^2 / d^4 < alpha |a_old|)", choices=("geometric", "relative"))
    alpha: float = param(0.0025, "tolerance of the relative criterion", min=0.0,
                         min_exclusive=True)
    quadrupole: bool = param(True, "add node quadrupoles to the monopoles")
    leaf_size: int = param(16, "particles per tree leaf when there is no [hydro] (with it, "
                           "hydro.leaf_size)", min=1)


@dataclass(frozen=True)
class RadiationParams:
    kind: str = param("pseudo_cloud", "radiative transfer: pseudo_cloud: cooling at the rate "
                      "of an optical depth estimated from density and potential, updated "
                      "implicitly toward equilibrium (Stamatellos et al. 2007; needs [gravity]); "
                      "fld: flux-limited diffusion between neighbours, implicit (Whitehouse & "
                      "Bate 2004); hybrid: fld between optically thick neighbours, then "
                      "pseudo_cloud cooling of every particle (Forgan et al. 2009; needs "
                      "[gravity])", choices=("pseudo_cloud", "fld", "hybrid"))
    T_bg: float = param(10.0, "background (irradiation) temperature that pseudo_cloud gas "
                        "relaxes to (at most 1e7 K: within the H2/He tables)", unit="K",
                        min=0.0, max=1e7, min_exclusive=True)
    opacity: str = param("bell_lin", "Rosseland mean opacity: the Bell & Lin (1994) power "
                         "laws in rho and T, or the constant kappa_const",
                         choices=("bell_lin", "constant"))
    kappa_const: float = param(1.0, "opacity of opacity = 'constant'", unit="cm^2/g", min=0.0,
                               min_exclusive=True)
    kappa_scale: float = param(1.0, "factor on the Rosseland (and Planck) opacity, e.g. for "
                               "a dust-to-gas ratio", min=0.0, min_exclusive=True)
    planck_ratio: float = param(1.0, "Planck over Rosseland mean opacity, kappa_P / kappa_R",
                                min=0.0, min_exclusive=True)
    update: str = param("stamatellos", "pseudo_cloud: the implicit update over a step: "
                        "stamatellos (Stamatellos et al.'s exponential relaxation toward the "
                        "equilibrium u, first order) or rosenbrock (exponential Rosenbrock-Euler "
                        "with the rate's slope, second order, kept between u and the "
                        "equilibrium; the exponential where the step exceeds the rate's "
                        "time)", choices=("stamatellos", "rosenbrock"))
    zeta: float = param(0.368, "pseudo_cloud: Sigma = zeta (-psi rho / (4 pi G))^(1/2), the "
                        "mass-weighted column density of the polytropic pseudo-cloud", min=0.0,
                        min_exclusive=True)
    column: str = param("potential", "pseudo_cloud, hybrid: the pseudo-cloud's column "
                        "density: potential (Stamatellos et al. 2007, zeta (-psi rho / (4 pi "
                        "G))^(1/2)), or pressure (Lombardi et al. 2015, zeta_p P / |a_hydro|: "
                        "the column above a point of a hydrostatic atmosphere, for stars and "
                        "planets; a uniform cloud has no pressure gradient to measure it by)",
                        choices=("potential", "pressure"))
    zeta_p: float = param(1.014, "column = 'pressure': Sigma = zeta_p P / |a_hydro|",
                          min=0.0, min_exclusive=True)
    limiter: str = param("levermore_pomraning", "fld: flux limiter lambda(R), "
                         "Levermore & Pomraning (2 + R) / (6 + 3 R + R^2), or eddington "
                         "(lambda = 1/3, plain diffusion)",
                         choices=("levermore_pomraning", "eddington"))
    tolerance: float = param(1e-8, "fld: the implicit step's iterations stop when no "
                             "temperature changes by more than this fraction", min=0.0,
                             max=0.01, min_exclusive=True)
    max_iterations: int = param(500, "fld: most iterations of one implicit step",
                                min=1)
    fld_tau_min: float = param(1.0, "hybrid: diffusion only between neighbours whose "
                               "optical depth over a smoothing length, kappa_R rho h, is at "
                               "least this (thinner gas radiates by pseudo_cloud cooling "
                               "alone)", min=0.0)
    solver: str = param("chebyshev", "fld: the implicit step's iteration: Jacobi, or Jacobi "
                        "with Chebyshev acceleration (about the square root of the "
                        "iterations; the same bits on any number of ranks either way)",
                        choices=("chebyshev", "jacobi"))


@dataclass(frozen=True)
class CheckpointParams:
    every_steps: int = param(0, "write a checkpoint every this many steps (0: off)", min=0)
    every_minutes: float = param(0.0, "write a checkpoint every this many minutes of wall "
                                 "clock (0: off)", unit="minutes", min=0.0)
    keep: int = param(2, "how many of the newest checkpoints to keep", min=1)


#: scene tables that map directly onto one parameter dataclass
TABLES: dict[str, type] = {
    "run": RunParams,
    "units": UnitsParams,
    "domain": DomainParams,
    "hydro": HydroParams,
    "eos": EosParams,
    "viscosity": ViscosityParams,
    "conductivity": ConductivityParams,
    "integrator": IntegratorParams,
    "gravity": GravityParams,
    "radiation": RadiationParams,
    "checkpoint": CheckpointParams,
}
BUILTIN_TABLES = tuple(TABLES)
ALL_TABLES = BUILTIN_TABLES + ("initial",)
