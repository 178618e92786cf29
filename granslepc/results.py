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


def write_spectrum(path: str, spectrum, params: dict) -> None:
    """Eigenvalues, eigenfunctions, base-flow profiles on the grid, parameters and provenance."""
    import h5py

    flow = spectrum.problem.baseflow
    z = spectrum.disc.z
    tmp = f"{path}.tmp-{os.getpid()}"
    try:
        with h5py.File(tmp, "w") as fh:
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
        os.replace(tmp, path)
    finally:
        if os.path.exists(tmp):
            os.remove(tmp)
