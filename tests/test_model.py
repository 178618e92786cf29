import numpy as np
import pytest

from granslepc.physics import model
from granslepc.physics.model import Material


@pytest.mark.parametrize("g0", model.RADIAL_DISTRIBUTIONS)
def test_derivatives_match_finite_differences(g0):
    m = Material(g0=g0)
    nu = np.linspace(0.02, 0.5, 7)
    h = 1e-5
    f = model.constitutive(m, nu)
    fp, fm = model.constitutive(m, nu + h), model.constitutive(m, nu - h)
    for name in model.FUNCTIONS:
        for order in range(model.MAX_ORDER):
            fd = (fp[name][order] - fm[name][order]) / (2 * h)
            np.testing.assert_allclose(f[name][order + 1], fd, rtol=1e-6, atol=1e-8, err_msg=f"{name}^({order + 1})")


def test_table1_values_at_a_point():
    # independent evaluation of Table 1 at nu = 0.3, e = 0.6 (eta = 0.8), Lun-Savage g0 with nu_m = 0.6
    nu, eta = 0.3, 0.8
    g0 = (1 - nu / 0.6) ** (-1.5)
    f = model.constitutive(Material(), np.array(nu))
    assert np.isclose(f["f1"][0], nu + 4 * eta * nu**2 * g0)
    assert np.isclose(f["f5"][0], 12 / np.sqrt(np.pi) * nu**2 * g0)
    assert np.isclose(f["f0"][0], 8 * np.sqrt(np.pi) / 3 * eta * nu**2 * g0)
    lun = model.constitutive(Material(bulk_viscosity="lun"), np.array(nu))
    assert np.isclose(f["f0"][0] / lun["f0"][0], np.pi)


@pytest.mark.parametrize("kwargs, name", [({"e": 0.0}, "e"), ({"e": 1.2}, "e"), ({"phi": 0.0}, "phi"),
                                          ({"phi": -1.0}, "phi"), ({"e_w": 2.0}, "e_w"), ({"nu_m": 1.5}, "nu_m"),
                                          ({"g0": "x"}, "g0"), ({"bulk_viscosity": "x"}, "bulk_viscosity"),
                                          ({"paper_typos": ("eq0:T0", "x")}, "paper_typos")])
def test_invalid_material(kwargs, name):
    with pytest.raises(ValueError, match=name):
        Material(**kwargs)

