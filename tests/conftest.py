import functools
import os

import pytest

from granslepc import baseflow, petsc_env, threads
from granslepc.model import Material

threads.limit(1)   # as the CLI does (granslepc.threads): one BLAS thread per process, MPI ranks included

# (theta, nu0(0)) of the paper's points, from the (h, nubar) inversion (tests/test_baseflow.py checks them)
POINT_B = (21.27094330197979, 0.06148000864613681)        # h 12.8, nubar 0.13
PROPAGATING = (20.522976576492443, 0.0952415015212075)    # h 10, nubar 0.13
STATIONARY = (20.477163411318703, 0.10839567821185052)    # h 8, nubar 0.23


def clean_env():
    """The environment without the MPI singleton's variables of this (pytest) process: a child mpirun that
    inherits them takes itself for a rank of this process's job (and fails silently)."""
    return {k: v for k, v in os.environ.items() if not k.startswith(("OMPI_", "PMIX_", "PMI_"))}


@functools.lru_cache(maxsize=None)
def flow(theta, nu_wall, **material):
    return baseflow.solve(Material(**material), theta, nu_wall)


@pytest.fixture(scope="session")
def petsc():
    PETSc, SLEPc = petsc_env.import_petsc()
    return PETSc


@pytest.fixture(scope="session")
def is_real(petsc):
    return petsc.ScalarType().dtype.kind != "c"


def assert_conventions(path, groups=(None,)):
    """A result file that netCDF/CF readers take as it is: granslepc.results.open and xarray with the netCDF4
    engine (where installed) open every group without phony dimensions; every variable has a long name and,
    unless it is text, units; complex variables come with their _real and _imag parts (netCDF-C does not see complex types); the
    provenance holds the creation time."""
    import importlib.util

    import numpy as np

    from granslepc import results
    engines = ["h5netcdf"] + (["netcdf4"] if importlib.util.find_spec("netCDF4") else [])
    for group in groups:
        for engine in engines:
            with (results.open(path, group=group) if engine == "h5netcdf" else
                  __import__("xarray").open_dataset(path, engine=engine, group=group)) as ds:
                assert not [d for d in ds.dims if str(d).startswith("phony_dim")], (group, engine, ds.dims)
                for name, var in ds.variables.items():
                    assert "long_name" in var.attrs, (group, engine, name)
                    assert "units" in var.attrs or var.dtype.kind in "OSU", (group, engine, name)   # text: no units
                    if np.iscomplexobj(var.values):
                        assert f"{name}_real" in ds and f"{name}_imag" in ds, name
                        assert np.array_equal(ds[f"{name}_imag"].values, var.values.imag, equal_nan=True)
                if group is None:
                    assert "created" in ds.attrs and ds.attrs["granslepc_version"]
