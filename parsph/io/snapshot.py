"""HDF5 snapshots in the GADGET/SWIFT layout (DESIGN section 7).

/Header, /Units, /Parameters and /PartType0/<dataset> with the fields of the
active effects. This writer gathers the owned slices to rank 0, which writes
the file under a temporary name, fsyncs it and renames it into place, so a
crash never leaves a truncated file under the final name.
"""
from __future__ import annotations

import json
import os
from pathlib import Path

import h5py
import numpy as np

from parsph.particles import FIELDS

#: cgs conversion factors and a/h exponents for pynbody (EAGLE-style attributes)
_UNIT_DIMS = {  # (length, mass, time) exponents of each dataset
    "Coordinates": (1, 0, 0), "Velocities": (1, 0, -1), "Masses": (0, 1, 0),
    "ParticleIDs": (0, 0, 0), "Accelerations": (1, 0, -2), "SmoothingLength": (1, 0, 0),
    "Density": (-3, 1, 0), "Pressure": (-1, 1, -2), "SoundSpeed": (1, 0, -1),
    "InternalEnergy": (2, 0, -2), "InternalEnergyRate": (2, 0, -3),
    "VelocityDivergence": (0, 0, -1), "VelocityCurl": (0, 0, -1), "BalsaraSwitch": (0, 0, 0),
}


def snapshot_fields(store_names) -> list[tuple[str, str]]:
    """(store field, dataset name) pairs written for a store with these fields."""
    return [(n, FIELDS[n].dataset) for n in store_names if FIELDS[n].dataset]


def write_snapshot(path: Path, sim) -> None:
    """Collective call: every rank passes its data; rank 0 writes the file."""
    dom, s = sim.domain, sim.store
    data = {ds: dom.gather_owned(s[name]) for name, ds in snapshot_fields(s.names)}
    if not dom.is_root:
        return
    tmp = path.with_name(path.name + ".tmp")
    units = sim.units
    with h5py.File(tmp, "w") as f:
        _header(f, sim, s.n, units)
        for ds, arr in data.items():
            d = f.create_dataset(f"PartType0/{ds}", data=arr)
            L, M, T = _UNIT_DIMS.get(ds, (0, 0, 0))
            d.attrs["CGSConversionFactor"] = (units.length_cm ** L * units.mass_g ** M
                                              * units.time_s ** T)
            d.attrs["aexp-scale-exponent"] = 0.0
            d.attrs["h-scale-exponent"] = 0.0
            d.attrs["VarDescription"] = FIELDS[[k for k, v in FIELDS.items() if v.dataset == ds][0]].doc
        f.flush()
        os.fsync(f.id.get_vfd_handle())
    os.replace(tmp, path)


def _header(f: h5py.File, sim, n: int, units) -> None:
    h = f.create_group("Header").attrs
    d = sim.scene.domain
    box = max((d.box_hi[k] - d.box_lo[k]) for k in range(3)) if any(d.periodic) else 0.0
    h["NumPart_ThisFile"] = np.array([n, 0, 0, 0, 0, 0], dtype=np.uint32)
    h["NumPart_Total"] = np.array([n, 0, 0, 0, 0, 0], dtype=np.uint32)
    h["NumPart_Total_HighWord"] = np.array([n >> 32, 0, 0, 0, 0, 0], dtype=np.uint32)
    h["MassTable"] = np.zeros(6)
    h["Time"] = float(sim.t)
    h["Redshift"] = 0.0
    h["BoxSize"] = float(box)
    h["NumFilesPerSnapshot"] = 1
    h["Omega0"] = 0.0
    h["OmegaLambda"] = 0.0
    h["HubbleParam"] = 1.0
    h["Dimension"] = int(d.dim)
    h["Step"] = int(sim.step_count)
    for flag in ("Flag_Sfr", "Flag_Cooling", "Flag_StellarAge", "Flag_Metals", "Flag_Feedback"):
        h[flag] = 0
    h["Flag_DoublePrecision"] = 1
    u = f.create_group("Units").attrs
    for k, v in units.gadget_attributes().items():
        u[k] = v
    p = f.create_group("Parameters")
    for k, v in units.gadget_attributes().items():
        p.attrs[k] = v
    p.attrs["scene_json"] = json.dumps(sim.scene.source, sort_keys=True)
    for table, values in sim.scene.source.items():
        if isinstance(values, dict):
            g = p.create_group(table)
            for key, val in values.items():
                g.attrs[key] = val if not isinstance(val, list) else np.array(val)


def read_snapshot(path: str | Path) -> dict[str, np.ndarray]:
    """All /PartType0 datasets of a snapshot, plus 'Time' (serial read)."""
    with h5py.File(path, "r") as f:
        out = {k: f["PartType0"][k][...] for k in f["PartType0"]}
        out["Time"] = float(f["Header"].attrs["Time"])
    return out
