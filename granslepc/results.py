"""HDF5 result files with full provenance, written atomically (temporary file, then rename) by rank 0."""
from __future__ import annotations

import dataclasses
import json
import os
import sys

import numpy as np

from . import __version__


def provenance(extra: dict | None = None) -> dict:
    """granslepc/PETSc/SLEPc versions, scalar type and the command line."""
    out = {"granslepc_version": __version__, "command_line": " ".join(sys.argv), "python": sys.version.split()[0]}
    petsc = sys.modules.get("petsc4py.PETSc")
    slepc = sys.modules.get("slepc4py.SLEPc")
    if petsc is not None:
        out["petsc_version"] = ".".join(map(str, petsc.Sys.getVersion()))
        out["scalar_type"] = np.dtype(petsc.ScalarType).name
    if slepc is not None:
        out["slepc_version"] = ".".join(map(str, slepc.Sys.getVersion()))
    out.update(extra or {})
    return out


def _attrs(group, values: dict):
    for key, value in values.items():
        group.attrs[key] = json.dumps(value) if isinstance(value, (dict, list, tuple)) or value is None else value


class _atomic:
    """An h5py.File on a temporary name, renamed to `path` only when the block completes without error."""

    def __init__(self, path: str):
        self.path, self.tmp = path, f"{path}.tmp-{os.getpid()}"

    def __enter__(self):
        import h5py
        self.fh = h5py.File(self.tmp, "w")
        return self.fh

    def __exit__(self, kind, value, tb):
        self.fh.close()
        if kind is None:
            os.replace(self.tmp, self.path)
        elif os.path.exists(self.tmp):
            os.remove(self.tmp)
        return False


def write_spectrum(path: str, spectrum, params: dict) -> None:
    """Eigenvalues, eigenfunctions, base-flow profiles on the grid, parameters and provenance."""
    flow = spectrum.problem.baseflow
    z = spectrum.disc.z
    with _atomic(path) as fh:
        _attrs(fh, provenance({**params, **dataclasses.asdict(flow.material), **flow.summary(),
                               **{f"solver_{k}": v for k, v in spectrum.info.items()}}))
        fh["z"] = z
        modes = spectrum.modes
        fh["eigenvalues"] = np.array([m.sigma for m in modes], dtype=complex)
        fh["eigenvalue_error"] = np.array([m.error for m in modes])
        fh["residual"] = np.array([m.residual for m in modes])
        fh["physical"] = np.array([m.physical for m in modes], dtype=bool)
        ef = fh.create_group("eigenfunctions")
        for i, name in enumerate(("nu", "u", "v", "w", "T")):
            ef[name] = np.array([m.fields[i] for m in modes], dtype=complex).reshape(len(modes), z.size)
        base = fh.create_group("baseflow")
        for key, value in flow.profiles(z).items():
            if key != "z":
                base[key] = value


def write_atlas(path: str, atlas, profiles: dict | None, params: dict) -> None:
    """One dataset per quantity over the (theta, nu0(0)) grid with dimension scales; the existence range,
    the inverted boundary and the figure-3 profiles; parameters and provenance as attributes."""
    from .atlas import STATUS
    with _atomic(path) as fh:
        _attrs(fh, provenance({**params, **dataclasses.asdict(atlas.material), "rtol": atlas.rtol, "status_codes": list(STATUS),
                               **{k: v for k, v in atlas.summary().items() if k != "inverted_boundary"}}))
        theta = fh.create_dataset("theta_deg", data=np.asarray(atlas.grid.theta_deg))
        nu = fh.create_dataset("nu_wall", data=np.asarray(atlas.grid.nu_wall))
        theta.make_scale("theta_deg")
        nu.make_scale("nu_wall")
        data = {"status": atlas.status.astype(np.int8), "inverted": atlas.inverted, **atlas.table}
        for name, value in data.items():
            ds = fh.create_dataset(name, data=value)
            ds.dims[0].attach_scale(theta)
            ds.dims[1].attach_scale(nu)
        fh["status"].attrs["codes"] = json.dumps(list(STATUS))
        fh["inverted_boundary"] = np.array(atlas.boundary or [], float).reshape(-1, 4)
        fh["inverted_boundary"].attrs["columns"] = json.dumps(["theta_deg", "nu_wall", "h", "nubar"])
        fh["failures"] = json.dumps(atlas.failures)
        if profiles is not None:
            g = fh.create_group("profiles")
            g.attrs["theta_deg"] = profiles["theta_deg"]
            for key in ("z", "nu_wall", "h", "nubar", "nu0", "u0", "T0"):
                g[key] = profiles[key]
