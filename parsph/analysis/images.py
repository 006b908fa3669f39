"""Images of snapshots, shared by ``parsph plot`` and ``parsph movie``: one window
for many snapshots, the picture of one (column density, a slice, the gas's
temperature or molecular fraction, or any field's mass-weighted mean along the
line of sight), one colour scale for all, and labels in the scene's units.

A scene with physical units shows lengths in its own length unit ("x [au]")
and densities in cgs (column density in g cm^-2); a dimensionless scene says
"code length", "code mass".
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from parsph.api.snapshot import DATASET_DIMS, Snapshot
from parsph.errors import ParsphError

#: the kinds of image: what render draws, and the gas quantity it averages (None: density)
IMAGE_KINDS = {"column": ("column", None), "slice": ("slice", None),
               "temperature": ("column", "temperature"), "molecular": ("column", "molecular")}
#: the molecular fraction's colour scale: 1e-4 .. 1 (less shows as 1e-4; no gas stays grey)
MOLECULAR_DECADES_SHOWN = -4.0
#: colour maps of the scales
CMAPS = {"density": "inferno", "molecular": "viridis", "log": "magma", "linear": "viridis"}


@dataclass
class Picture:
    """One image: values in the unit of ``label`` on ``extent`` (code length)."""
    img: np.ndarray
    extent: tuple[float, float, float, float]
    axis: int       # the line of sight
    label: str      # the colour bar's, unit included
    scale: str      # a key of CMAPS: how colour_scale maps it


def unit_label(dims: tuple[int, int, int], snap: Snapshot) -> str:
    """The unit of (length, mass, time) exponents: cgs for a physical scene, code
    units otherwise ("" for a pure number)."""
    names = ("cm", "g", "s") if snap.units.physical else \
        ("code length", "code mass", "code time")
    order = sorted(range(3), key=lambda k: -dims[k])  # positive powers first
    return " ".join(names[k] if dims[k] == 1 else f"{names[k]}$^{{{dims[k]}}}$"
                    for k in order if dims[k] != 0)


def length_label(snap: Snapshot) -> str:
    """The unit of positions: the scene's length unit by name, else its size in cm."""
    if not snap.units.physical:
        return "code length"
    name = (snap.source or {}).get("units", {}).get("length")
    return name if isinstance(name, str) else f"{snap.units.length_cm:.6g} cm"


def time_label(snap: Snapshot) -> str:
    """``t = ...`` in code time (as t_end and output_every), with years beside it for
    a physical scene."""
    if snap.units.physical:
        return f"t = {snap.time.v:.4g} ({snap.time.to('yr').v:.3g} yr)"
    return f"t = {snap.time.v:.4g}"


def window(snaps: list[Snapshot], axis: int, extent=None) -> tuple[float, ...]:
    """``extent``, or the union of the snapshots' default windows."""
    if extent is not None:
        x0, x1, y0, y1 = extent
        if not (x0 < x1 and y0 < y1):
            raise ParsphError(f"--extent {x0:g} {x1:g} {y0:g} {y1:g}: expected X0 < X1 and "
                              "Y0 < Y1")
        return tuple(extent)
    from parsph.analysis.render import default_extent

    look = 2 if snaps[0].dim == 2 else axis
    boxes = np.array([default_extent(s["Coordinates"].v, look) for s in snaps])
    return (boxes[:, 0].min(), boxes[:, 1].max(), boxes[:, 2].min(), boxes[:, 3].max())


def picture(snap: Snapshot, kind: str, axis: int, at: float, npix: int, extent) -> Picture:
    """The image of ``kind`` (an IMAGE_KINDS key, or a field name) of a snapshot."""
    from parsph.analysis.render import render

    if "SmoothingLength" not in snap:
        raise ParsphError(f"'{snap.path}' has no SmoothingLength: nothing to interpolate with")
    if snap.dim == 1:
        raise ParsphError("a 1D snapshot has no image; use 'parsph plot profile'")
    mode, values, dims, what, scale = _quantity(snap, kind)
    if snap.dim == 2:
        mode, axis = "map2d", 2
    img, ext = render(snap["Coordinates"].v, snap["Masses"].v, snap["SmoothingLength"].v,
                      mode, axis, at, npix, extent=tuple(extent), values=values)
    if values is None:  # a density: mass per area (column, 2D map) or per volume (slice)
        dims = (-3, 1, 0) if mode == "slice" else (-2, 1, 0)
        names = "xyz"
        what = {"column": "column density", "map2d": "surface density",
                "slice": f"density at {names[axis]} = {at:g}"}[mode]
    unit = unit_label(dims, snap) if dims is not None else "K"
    label = ("log10 " if scale != "linear" else "") + what + (f" [{unit}]" if unit else "")
    factor = snap.units.cgs_factor(dims) if dims is not None else 1.0
    return Picture(img * factor, ext, axis, label, scale)


def _quantity(snap: Snapshot, kind: str):
    """(render mode, values to average or None, their unit's exponents (None: kelvin),
    their name, the colour scale) of an image kind or a field."""
    if kind in IMAGE_KINDS:
        mode, quantity = IMAGE_KINDS[kind]
        if quantity is None:
            return mode, None, (0, 0, 0), "", "density"
        from parsph.analysis.gas import gas_state

        if "InternalEnergy" not in snap or "Density" not in snap:
            raise ParsphError(f"a {kind} image needs Density and InternalEnergy in the "
                              f"snapshot '{snap.path}'")
        values = gas_state(snap["Density"].v, snap["InternalEnergy"].v, snap.source or {},
                           snap["ParticleIDs"].v if "ParticleIDs" in snap else None)[quantity]
        if quantity == "temperature":
            return mode, values, None, "T (mass-weighted)", "log"
        return mode, values, (0, 0, 0), "fraction of H in H$_2$ (mass-weighted)", "molecular"
    if kind not in snap:
        from parsph.scene.validate import nearest

        known = list(IMAGE_KINDS) + list(snap.fields)
        raise ParsphError(f"'{kind}' is neither an image ({', '.join(IMAGE_KINDS)}) nor a "
                          f"field of '{snap.path}': {nearest(kind, known)}")
    ds = snap.dataset(kind)
    values = snap[ds].v.astype(float)
    if values.ndim > 1:  # a vector: its length
        values = np.linalg.norm(values.reshape(values.shape[0], -1), axis=1)
    positive = bool(np.all(values[np.isfinite(values)] > 0.0))
    return "column", values, DATASET_DIMS.get(ds, (0, 0, 0)), f"{ds} (mass-weighted)", \
        "log" if positive else "linear"


def colour_scale(pictures: list[Picture], clim=None) -> tuple[list[np.ndarray], float, float,
                                                              str]:
    """The images as drawn (log10 but on the linear scale), one pair of limits for
    all (``clim`` if given, in the drawn scale) and the colour map. Density scales
    span at most six decades: isolated particles (huge h, tiny column) would
    stretch them."""
    scale = pictures[0].scale
    images = [p.img for p in pictures]
    if scale == "molecular":  # four decades: a rim of molecular gas shows against none
        floor = 10.0 ** MOLECULAR_DECADES_SHOWN
        shown = [np.log10(np.clip(img, floor, None)) for img in images]
        lo, hi = MOLECULAR_DECADES_SHOWN, 0.0
    elif scale == "density":
        values = np.concatenate([img[img > 0] for img in images] + [np.ones(0)])
        values = values if values.size else np.ones(1)
        vmax = float(values.max())
        vmin = max(float(np.percentile(values, 1)), vmax * 1e-6)
        shown = [np.log10(np.clip(img, vmin, None)) for img in images]
        lo, hi = np.log10(vmin), np.log10(vmax)
    else:
        with np.errstate(divide="ignore", invalid="ignore"):
            shown = [np.log10(img) if scale == "log" else img for img in images]
        values = np.concatenate([x[np.isfinite(x)] for x in shown] + [np.zeros(0)])
        values = values if values.size else np.zeros(1)
        lo, hi = float(values.min()), float(values.max())
    if clim is not None:
        lo, hi = clim
        if not lo < hi:
            raise ParsphError(f"--clim {lo:g} {hi:g}: expected LO < HI")
    return shown, float(lo), float(hi), CMAPS[scale]


def draw(ax, shown: np.ndarray, ext, vmin: float, vmax: float, cmap: str):
    """imshow of one drawn image (no gas: dark grey)."""
    import matplotlib

    colours = matplotlib.colormaps[cmap].with_extremes(bad="0.2")
    return ax.imshow(shown, origin="lower", extent=ext, cmap=colours, vmin=vmin, vmax=vmax)


def label_axes(ax, snap: Snapshot, axis: int) -> None:
    """The two image axes with the scene's length unit: "x [au]"."""
    a, b = ["xyz"[k] for k in range(3) if k != axis]
    unit = length_label(snap)
    ax.set_xlabel(f"{a} [{unit}]")
    ax.set_ylabel(f"{b} [{unit}]")


def figure():
    """matplotlib's pyplot without a display."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt
