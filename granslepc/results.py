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
    """Modes (eigenvalue, error, kind, eigenfunctions), the rejected eigenvalues, the continuous spectrum, base-flow
    profiles on the grid, parameters and provenance. z and mode are dimension scales."""
    from .spectrum import FIELD_NAMES, KINDS
    flow = spectrum.problem.baseflow
    z = spectrum.disc.z
    modes = spectrum.modes
    with _atomic(path) as fh:
        _attrs(fh, provenance({**params, **dataclasses.asdict(flow.material), **flow.summary(),
                               **{f"solver_{k}": v for k, v in spectrum.info.items()}}))
        zs = fh.create_dataset("z", data=z)
        zs.attrs.update({"units": "d (grain diameters)", "long_name": "height above the plane"})
        zs.make_scale("z")
        ms = fh.create_dataset("mode", data=np.arange(len(modes)))
        ms.attrs["long_name"] = "mode index, rightmost first"
        ms.make_scale("mode")
        per_mode = {"eigenvalues": (np.array([m.sigma for m in modes], dtype=complex), "sigma, Im >= 0 (its "
                                    "conjugate is the mirror mode)", "sqrt(g/d)"),
                    "eigenvalue_error": (np.array([m.error for m in modes]), "|sigma(n) - sigma(n/1.5)|", "sqrt(g/d)"),
                    "residual": (np.array([m.residual for m in modes]), "relative residual", "1"),
                    "kind": (np.array([KINDS.index(m.kind) for m in modes], dtype=np.int8), "mode kind", "1"),
                    "physical": (np.array([m.physical for m in modes], dtype=bool), "kind == physical", "1")}
        for name, (data, long_name, units) in per_mode.items():
            ds = fh.create_dataset(name, data=data)
            ds.attrs.update({"long_name": long_name, "units": units})
            ds.dims[0].attach_scale(ms)
        fh["kind"].attrs.update({"flag_values": np.arange(len(KINDS), dtype=np.int8), "flag_meanings": " ".join(KINDS)})
        ef = fh.create_group("eigenfunctions")
        for i, name in enumerate(FIELD_NAMES):
            ds = ef.create_dataset(name, data=np.array([m.fields[i] for m in modes], dtype=complex).reshape(len(modes), z.size))
            ds.attrs.update({"long_name": f"{name}^(z), normalised to max |velocity| = 1", "units": "1"})
            ds.dims[0].attach_scale(ms)
            ds.dims[1].attach_scale(zs)
        rejected = fh.create_group("rejected")
        rejected["sigma"] = np.array([m.sigma for m in spectrum.rejected], dtype=complex)
        rejected["error"] = np.array([m.error for m in spectrum.rejected])
        rejected["kind"] = np.array([KINDS.index(m.kind) for m in spectrum.rejected], dtype=np.int8)
        rejected["kind"].attrs.update({"flag_values": np.arange(len(KINDS), dtype=np.int8),
                                       "flag_meanings": " ".join(KINDS)})
        rejected["n"] = np.array([m.n for m in spectrum.rejected], dtype=np.int64)
        fh.attrs["continuum_segment"] = np.array([c.real for c in spectrum.continuum])
        base = fh.create_group("baseflow")
        for key, value in flow.profiles(z).items():
            if key != "z":
                base[key] = value
                base[key].dims[0].attach_scale(zs)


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
