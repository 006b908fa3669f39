"""HDF5 snapshots in the GADGET/SWIFT layout (DESIGN section 7).

/Header, /Units, /Parameters and /PartType0/<dataset> with the fields of the
active effects. Written collectively: every rank opens the file with
``driver="mpio"``, creates each dataset at its global shape and writes its own
slab at the offset given by an exclusive scan of the owned counts. Where h5py
lacks MPI support the owned slices are gathered to rank 0, which writes alone
(a warning says so once).

Every file is written under a temporary name, flushed to disk (fsync) and
then renamed: a crash at any moment leaves the previous files intact and
never a truncated file under a final name.
"""
from __future__ import annotations

import json
import os
import warnings
from contextlib import contextmanager
from pathlib import Path

import h5py
import numpy as np

from parsph.particles import FIELDS

PARALLEL_HDF5 = bool(h5py.get_config().mpi)
_warned = False


def snapshot_fields(store_names) -> list[tuple[str, str]]:
    """(store field, dataset name) pairs written for a store with these fields."""
    return [(n, FIELDS[n].dataset) for n in store_names if FIELDS[n].dataset]


@contextmanager
def collective_file(path: Path, domain):
    """An HDF5 file open for writing on every rank, renamed into place on success.

    Yields (file, parallel): ``parallel`` False means only rank 0 holds a file
    (no MPI in h5py) and the caller must gather. On any failure the temporary
    file is removed and the previous file under ``path`` is untouched."""
    global _warned
    tmp = path.with_name(f".{path.name}.tmp")
    parallel = PARALLEL_HDF5
    if not parallel and domain.size > 1 and not _warned and domain.is_root:
        warnings.warn("h5py has no MPI support: snapshots are gathered to rank 0 and written "
                      "serially", RuntimeWarning, stacklevel=2)
        _warned = True
    f = None
    ok = False
    try:
        if parallel:
            f = h5py.File(tmp, "w", driver="mpio", comm=domain.comm)
        elif domain.is_root:
            f = h5py.File(tmp, "w")
        yield f, parallel
        ok = True
    finally:
        if f is not None:
            f.close()
        ok = domain.all(ok)
        if domain.is_root:
            if ok:
                _fsync(tmp)
                os.replace(tmp, path)
                _fsync_dir(path.parent)
            elif tmp.exists():
                tmp.unlink()
        domain.barrier()


def _fsync(path: Path) -> None:
    fd = os.open(path, os.O_RDONLY)
    try:
        os.fsync(fd)
    finally:
        os.close(fd)


def _fsync_dir(folder: Path) -> None:
    try:
        _fsync(folder)
    except OSError:  # some file systems do not sync directories
        pass


def write_slabs(f, parallel: bool, domain, group: str, arrays: dict[str, np.ndarray],
                attrs_of=None) -> None:
    """Write owned slices of full-length arrays as global datasets ``group/name``."""
    offset = domain.owned_offset()
    n_total = domain.n_total()
    for name, arr in arrays.items():
        mine = arr[domain.owned]
        if parallel:
            d = f.create_dataset(f"{group}/{name}", shape=(n_total,) + arr.shape[1:],
                                 dtype=arr.dtype)
            if mine.shape[0]:
                d[offset:offset + mine.shape[0]] = mine
        else:
            full = domain.gather_owned(arr)
            if domain.is_root:
                d = f.create_dataset(f"{group}/{name}", data=full)
        if attrs_of is not None and (parallel or domain.is_root):
            for k, v in attrs_of(name).items():
                d.attrs[k] = v


def write_snapshot(path: Path, run, group_extra=None) -> None:
    """Collective call: every rank writes its slab of every active field of ``run``
    (a :class:`parsph.engine.views.RunView`)."""
    s, units = run.store, run.units
    arrays = {ds: s[name] for name, ds in snapshot_fields(s.names)}
    with collective_file(path, run.domain) as (f, parallel):
        if f is not None:
            _header(f, run, run.domain.n_total(), units)
        write_slabs(f, parallel, run.domain, "PartType0", arrays,
                    lambda ds: _dataset_attrs(ds, units))
        if group_extra is not None:
            group_extra(f, parallel)


def _dataset_attrs(ds: str, units) -> dict:
    """EAGLE-style attributes: pynbody reads the unit tokens U_L, U_M, U_T from
    VarDescription and checks them against CGSConversionFactor."""
    spec = next(v for v in FIELDS.values() if v.dataset == ds)
    L, M, T = spec.dims
    doc = spec.doc
    tokens = " ".join(f"{u}^{e}" if e != 1 else u
                      for u, e in (("U_M", M), ("U_L", L), ("U_T", T)) if e != 0)
    return {"CGSConversionFactor": units.cgs_factor(spec.dims),
            "aexp-scale-exponent": 0.0, "h-scale-exponent": 0.0,
            "VarDescription": f"{doc} [{tokens}]" if tokens else doc}


def _header(f: h5py.File, run, n: int, units) -> None:
    h = f.create_group("Header").attrs
    d = run.scene.domain
    box = max((d.box_hi[k] - d.box_lo[k]) for k in range(3)) if any(d.periodic) else 0.0
    h["NumPart_ThisFile"] = np.array([n, 0, 0, 0, 0, 0], dtype=np.uint32)
    h["NumPart_Total"] = np.array([n & 0xFFFFFFFF, 0, 0, 0, 0, 0], dtype=np.uint32)
    h["NumPart_Total_HighWord"] = np.array([n >> 32, 0, 0, 0, 0, 0], dtype=np.uint32)
    h["MassTable"] = np.zeros(6)
    h["Time"] = float(run.t)
    h["Redshift"] = 0.0
    h["BoxSize"] = float(box)
    h["NumFilesPerSnapshot"] = 1
    h["Omega0"] = 0.0
    h["OmegaLambda"] = 0.0
    h["HubbleParam"] = 1.0
    h["Dimension"] = int(d.dim)
    h["Step"] = int(run.step_count)
    for flag in ("Flag_Sfr", "Flag_Cooling", "Flag_StellarAge", "Flag_Metals", "Flag_Feedback"):
        h[flag] = 0
    h["Flag_DoublePrecision"] = 1
    u = f.create_group("Units").attrs
    for k, v in units.gadget_attributes().items():
        u[k] = v
    p = f.create_group("Parameters")
    for k, v in units.gadget_attributes().items():
        p.attrs[k] = v
    p.attrs["scene_json"] = json.dumps(run.scene.source, sort_keys=True)
    for table, values in sorted(run.scene.source.items()):
        if isinstance(values, dict):
            g = p.create_group(table)
            for key, val in sorted(values.items()):
                g.attrs[key] = val if not isinstance(val, list) else np.array(val)


def read_snapshot(path: str | Path) -> dict[str, np.ndarray]:
    """All /PartType0 datasets of a snapshot, plus 'Time' (serial read)."""
    with h5py.File(path, "r") as f:
        out = {k: f["PartType0"][k][...] for k in f["PartType0"]}
        out["Time"] = float(f["Header"].attrs["Time"])
    return out


def yt_unit_base(path: str | Path) -> dict[str, float]:
    """The ``unit_base`` for ``yt.load(path, unit_base=...)``: yt's GADGET-HDF5
    reader does not read /Units (it assumes kpc and 1e10 Msun otherwise)."""
    with h5py.File(path, "r") as f:
        u = f["Units"].attrs
        return {k: float(u[k]) for k in ("UnitLength_in_cm", "UnitMass_in_g",
                                         "UnitVelocity_in_cm_per_s")}
