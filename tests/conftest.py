import functools

import pytest

from granslepc import baseflow, petsc_env
from granslepc.model import Material

# (theta, nu0(0)) of the paper's points, from the (h, nubar) inversion (tests/test_baseflow.py checks them)
POINT_B = (21.27094330197979, 0.06148000864613681)        # h 12.8, nubar 0.13
PROPAGATING = (20.522976576492443, 0.0952415015212075)    # h 10, nubar 0.13
STATIONARY = (20.477163411318703, 0.10839567821185052)    # h 8, nubar 0.23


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
