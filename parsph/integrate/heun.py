"""Embedded improved Euler (Heun) with error control, the thesis's integrator.

Predictor (Euler):   y* = y_n + dt f(y_n)
Corrector (Heun):    y_{n+1} = y_n + dt/2 (f(y_n) + f(y*))
The difference y_{n+1} - y* estimates the local error of the Euler step; the
step is accepted when err = max_i max(|dx_i|/h_i, |dv_i| dt/h_i, |du_i|/u_i)
<= tolerance, and the next step is dt (tolerance/err)^(1/2) * 0.9, at most
twice the last and never above the stability (Courant, force) limits.
A rejected step restores every field the predictor's evaluation overwrote (the
Courant limit of the retry reads cs and mu_max, the relative opening criterion
|a_grav|) and retries with a shorter dt, as if the predictor had not been taken.
``step(run, dt)`` receives the run's :class:`parsph.engine.views.Stepping` face.
"""
from __future__ import annotations

import numpy as np


class Heun:
    name = "heun"
    block = False  # one step for every particle
    fields = ("vpred", "upred")
    evaluations_per_step = 2

    def __init__(self, scene) -> None:
        self.scene = scene
        self.energy = scene.energy_equation
        self.tol = scene.integrator.tolerance

    def step(self, run, dt: float) -> tuple[bool, float]:
        s = run.store
        # all but this step's own scratch: the evaluation writes most fields
        saved = {k: s[k].copy() for k in s.names if k not in self.fields}
        x0, v0, a0 = saved["pos"], saved["vel"], saved["acc"]
        with run.timers("integrate"):
            s["pos"] = x0 + dt * v0
            run.wrap_periodic(s["pos"])
            s["vpred"] = v0 + dt * a0
            if self.energy:
                s["upred"] = saved["u"] + dt * saved["du"]
        run.evaluate(s["vpred"], s["upred"] if self.energy else None)
        with run.timers("integrate"):
            x_star_unwrapped = x0 + dt * v0
            x1 = x0 + 0.5 * dt * (v0 + s["vpred"])
            v1 = v0 + 0.5 * dt * (a0 + s["acc"])
            h = saved["h"]
            own = run.domain.owned
            err = max(_rel(x1 - x_star_unwrapped, h, own), _rel((v1 - s["vpred"]) * dt, h, own))
            if self.energy:
                u1 = saved["u"] + 0.5 * dt * (saved["du"] + s["du"])
                err = max(err, float(np.max(np.abs(u1 - s["upred"])[own] / np.abs(u1[own]),
                                            initial=0.0)))
            err = run.domain.max(err)
            factor = 0.9 * np.sqrt(self.tol / err) if err > 0 else 2.0
        if err > self.tol:
            for k, arr in saved.items():
                s[k] = arr
            return False, dt * max(0.2, min(factor, 0.9))
        with run.timers("integrate"):
            s["pos"] = x1
            run.wrap_periodic(s["pos"])
            s["vel"] = v1
            if self.energy:
                s["u"] = u1
        run.evaluate(s["vel"], s["u"] if self.energy else None)
        return True, dt * min(2.0, factor)


def _rel(dx: np.ndarray, h: np.ndarray, own: slice) -> float:
    d = np.sqrt(np.einsum("ij,ij->i", dx[own], dx[own]))
    return float(np.max(d / h[own], initial=0.0))
