"""The communication model behind ``parsph bench CASE --volume``: laws fitted to
the bytes and messages measured per rank and step, projected to large runs,
and the particles per rank that keep communication a small part of a step.

Per rank and step, with n = N / P particles on each of P ranks:

* point-to-point bytes (ghost rows, imported subtrees, migration) follow a
  domain's surface, a n^(2/3);
* collective bytes (the halo summaries, the top-leaf records, the count
  exchanges) grow with the number of ranks, not with N: b P + c;
* messages, m = k P^s (a power law over the measured ranks; a domain's
  neighbours stop growing once P is large, so this bounds them from above);
* time: bytes / LINK_BYTES_PER_S + messages x LATENCY_S, against a compute
  time n x (seconds per particle update measured on one rank, which leaves out
  the ghosts' and imported nodes' own work).
"""
from __future__ import annotations

import math

import numpy as np

#: the projection grid
PROJECT_RANKS = (64, 256, 1024)
PROJECT_PARTICLES = (10**7, 10**8, 10**9)
#: assumed interconnect (InfiniBand EDR/HDR-class): bandwidth and per-message latency
LINK_BYTES_PER_S = 10e9
LATENCY_S = 2e-6
#: the laws are fitted on rank counts from here up: at 2 ranks the one cut is a
#: single face, so the surface law holds only once domains have several neighbours
FIT_MIN_RANKS = 4
#: communication at most this fraction of the compute time (the threshold's target)
COMM_FRACTION = 0.1


def _fit_rows(measured: dict) -> list[int]:
    """The rank counts the laws are fitted on (past one rank there is no exchange)."""
    multi = sorted(p for p in measured if p > 1)
    big = [p for p in multi if p >= FIT_MIN_RANKS]
    return big or multi


def _columns(measured: dict, ranks: list[int], *keys: str) -> list[np.ndarray]:
    return [np.array([float(measured[p][k]) for p in ranks]) for k in keys]


def surface_law(n_per_rank: np.ndarray, y: np.ndarray) -> tuple[float, float]:
    """(a, max relative deviation) of y = a n^(2/3), a the geometric mean of
    y / n^(2/3) (every rank count weighs the same in relative terms)."""
    x = n_per_rank ** (2.0 / 3.0)
    a = float(np.exp(np.mean(np.log(y / x))))
    return a, float(np.max(np.abs(a * x / y - 1.0)))


def free_power(n_per_rank: np.ndarray, y: np.ndarray) -> float:
    """The exponent q of y ~ n^q fitted freely (nan when n hardly varies, as in a
    weak-scaling series)."""
    ln = np.log(n_per_rank)
    if ln.size < 2 or np.ptp(ln) < 0.1:
        return float("nan")
    return float(np.polyfit(ln, np.log(y), 1)[0])


def slope_in_ranks(P: np.ndarray, n_per_rank: np.ndarray, y: np.ndarray) -> float:
    """The exponent s of y ~ P^s where the particles per rank stay put (a weak series,
    where the surface law predicts s = 0: more neighbours around a domain, or gravity
    reaching more remote domains, show as s > 0; nan in a strong series)."""
    if P.size < 2 or np.ptp(np.log(n_per_rank)) >= 0.1:
        return float("nan")
    return float(np.polyfit(np.log(P), np.log(y), 1)[0])


def linear_in_ranks(P: np.ndarray, y: np.ndarray) -> tuple[float, float, float]:
    """(b, c, max relative deviation) of y = b P + c by least squares."""
    (b, c), *_ = np.linalg.lstsq(np.column_stack([P, np.ones_like(P)]), y, rcond=None)
    return float(b), float(c), float(np.max(np.abs((b * P + c) / y - 1.0)))


def collective_growth_with_n(series: list[dict]) -> list[dict]:
    """Whether the collectives grow with N after all, from several measured series
    ({ranks: {"particles", "collective_MB"}}: strong at two N, a weak one): at each
    rank count measured at two or more N, the exponent e of collective ~ N^e between
    the smallest and the largest N (0 when they depend on P alone). One series cannot
    tell: in a strong one N is fixed, in a weak one N grows with P."""
    rows = []
    for p in sorted({p for m in series for p in m if p > 1}):
        pts = sorted({(int(m[p]["particles"]), float(m[p]["collective_MB"]))
                      for m in series if p in m})
        (n0, c0), (n1, c1) = pts[0], pts[-1]
        if n1 > n0:
            rows.append({"ranks": p, "particles": [n0, n1], "collective_MB": [c0, c1],
                         "exponent": float(np.log(c1 / c0) / np.log(n1 / n0))})
    return rows


def message_law(P: np.ndarray, m: np.ndarray) -> tuple[float, float]:
    """(k, s) of m = k P^s (s = 0, k the mean, from a single rank count)."""
    if P.size < 2:
        return float(np.mean(m)), 0.0
    s, lnk = np.polyfit(np.log(P), np.log(m), 1)
    return float(np.exp(lnk)), float(s)


def fit_volume(measured: dict) -> dict:
    """The laws' constants from ``measured`` ({ranks: {"particles", "p2p_MB",
    "collective_MB", "messages"[, "ghosts"]}}, per rank and step)."""
    ranks = _fit_rows(measured)
    P = np.array(ranks, float)
    N, p2p, coll, msgs = _columns(measured, ranks, "particles", "p2p_MB", "collective_MB",
                                  "messages")
    n = N / P
    a, a_dev = surface_law(n, p2p * 1e6)
    b, c, bc_dev = linear_in_ranks(P, coll * 1e6)
    k, s = message_law(P, msgs)
    fit = {"fit_ranks": ranks, "p2p_a": a, "p2p_max_rel_dev": a_dev,
           "p2p_q_free": free_power(n, p2p), "p2p_s_weak": slope_in_ranks(P, n, p2p),
           "collective_b": b, "collective_c": c,
           "collective_max_rel_dev": bc_dev,
           "messages_k": k, "messages_s": s}
    if all("ghosts" in measured[p] for p in ranks):
        fit["ghosts_g"], _ = surface_law(n, _columns(measured, ranks, "ghosts")[0])
    return fit


def step_cost(fit: dict, n_per_rank: float, ranks: int, us_per_particle: float) -> dict:
    """Bytes, messages and seconds of one step on each rank at ``n_per_rank``
    particles per rank and ``ranks`` ranks."""
    p2p = fit["p2p_a"] * n_per_rank ** (2.0 / 3.0)
    coll = fit["collective_b"] * ranks + fit["collective_c"]
    msgs = fit["messages_k"] * ranks ** fit["messages_s"]
    comm = (p2p + coll) / LINK_BYTES_PER_S + msgs * LATENCY_S
    compute = n_per_rank * us_per_particle * 1e-6
    return {"p2p_MB": p2p / 1e6, "collective_MB": coll / 1e6, "messages": msgs,
            "comm_seconds": comm, "compute_seconds": compute, "comm_fraction": comm / compute}


def particles_per_rank_threshold(fit: dict, ranks: int, us_per_particle: float,
                                 fraction: float = COMM_FRACTION) -> float:
    """The fewest particles per rank for which communication takes at most
    ``fraction`` of the compute time at ``ranks`` ranks. The fixed costs (collectives,
    latencies) and the surface bytes shrink against the compute as n grows, so
    comm / compute falls monotonically once past its small-n start: bisect in log n."""
    def over(n: float) -> bool:
        return step_cost(fit, n, ranks, us_per_particle)["comm_fraction"] > fraction

    lo, hi = 1.0, 1e15
    if not over(lo):
        return lo
    for _ in range(200):
        mid = math.sqrt(lo * hi)
        lo, hi = (mid, hi) if over(mid) else (lo, mid)
        if hi / lo < 1 + 1e-12:
            break
    return hi


def volume_model(measured: dict, us_per_particle: float) -> dict:
    """Fit (:func:`fit_volume`), the projection to PROJECT_PARTICLES x PROJECT_RANKS
    and the particles per rank below which communication passes COMM_FRACTION of
    the compute time, at each projected rank count."""
    fit = fit_volume(measured)
    rows = [{"particles": N, "ranks": P, **step_cost(fit, N / P, P, us_per_particle)}
            for N in PROJECT_PARTICLES for P in PROJECT_RANKS]
    # messages as measured at the largest rank count, not growing further: the bound
    # from below, if a domain's partners stop growing past the ranks measured here
    top = max(fit["fit_ranks"])
    flat = {**fit, "messages_k": fit["messages_k"] * top ** fit["messages_s"], "messages_s": 0.0}
    return {"fit": fit, "compute_us_per_particle_one_rank": us_per_particle,
            "link_bytes_per_s": LINK_BYTES_PER_S, "latency_s": LATENCY_S,
            "comm_fraction": COMM_FRACTION, "projection": rows,
            "particles_per_rank_threshold": _thresholds(fit, us_per_particle),
            "particles_per_rank_threshold_messages_saturated": _thresholds(flat, us_per_particle)}


def _thresholds(fit: dict, us_per_particle: float) -> dict[str, float]:
    return {str(P): particles_per_rank_threshold(fit, P, us_per_particle) for P in PROJECT_RANKS}
