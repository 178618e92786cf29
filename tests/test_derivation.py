"""Symbolically generated equations (granslepc.physics.linearization) against the paper's, typos corrected."""
import numpy as np
import pytest

import paper_appendix
from granslepc.physics import linearization as lin, model
from granslepc.physics.model import Material

rng = np.random.default_rng(7)
STATES = [(rng.uniform(0.02, 0.5), rng.uniform(0.1, 50), rng.uniform(0.1, 20), rng.uniform(-2, 2),
           np.radians(rng.uniform(14, 30)), rng.uniform(0.05, 1.0)) for _ in range(5)]


PRINTED = [(), ("eq0:T0",), ("table2:gamma1",), ("eq1:nu",), tuple(model.PAPER_TYPOS)]


@pytest.mark.parametrize("printed", [(), ("eq0:T0",)])
@pytest.mark.parametrize("nu, u, T, Tp, theta, k", STATES)
def test_base_flow_odes_match_paper(nu, u, T, Tp, theta, k, printed):
    """Derived ODEs == the corrected print; with paper_typos, == the print itself."""
    m = Material(e=0.7, phi=0.08, e_w=0.5)
    f = model.constitutive(m, np.array(nu))
    got = lin.evaluate_base_flow_rhs((nu, u, T, Tp), f, (theta, m.e, m.e_w, m.phi), printed)
    np.testing.assert_allclose([got["dnu"], got["du"], got["d2T"]],
                               paper_appendix.base_flow_rhs(nu, T, Tp, theta, m.e, f, printed), rtol=1e-12)


def test_wall_values_match_paper():
    import sympy as sp
    m = Material(e=0.7, phi=0.08, e_w=0.5)
    nu, u, theta = 0.2, 3.0, np.radians(20)
    f = model.constitutive(m, np.array(nu))
    subs = {sp.Symbol(f"{n}_0"): float(f[n][0]) for n in ("f1", "f3", "f6", "f7")}
    subs.update({lin.U_SLIP: u, lin.g.theta: theta, lin.g.e_w: m.e_w, lin.g.phi: m.phi})
    wall = lin.base_flow_wall_values()
    got = [float(lin.to_symbols(wall[key]).subs(subs)) for key in ("T0", "dT0")]
    np.testing.assert_allclose(got, paper_appendix.wall_values(nu, u, theta, m.e_w, m.phi, f), rtol=1e-12)


@pytest.mark.parametrize("printed", PRINTED)
@pytest.mark.parametrize("nu, u, T, Tp, theta, k", STATES)
def test_generated_operator_matches_appendix(nu, u, T, Tp, theta, k, printed):
    """Generated operator == the corrected appendix; with paper_typos, == the appendix with those typos."""
    m = Material(e=0.7, phi=0.08, e_w=0.5)
    f = model.constitutive(m, np.array([nu]))
    c = lin.evaluate_operator(tuple(np.array([v]) for v in (nu, u, T, Tp)), f,
                              (theta, m.e, m.e_w, m.phi, k, 0.0, 1.0, 1.0), real=False, typos=printed)
    sigma = 0.3 - 0.2j
    f0 = {name: v[:, 0] for name, v in f.items()}
    L, M, N, Q, R = paper_appendix.appendix_matrices(nu, u, T, Tp, theta, m.e, m.e_w, m.phi, k, sigma, f0,
                                                     printed)
    N_gen = c["NA"][0] + sigma * c["NB"][0]
    for name, got, want in (("L", c["L"][0], L), ("M", c["M"][0], M), ("N", N_gen, N), ("Q", c["Q"][0], Q),
                            ("R", c["R"][0], R)):
        np.testing.assert_allclose(got, want, rtol=1e-10, atol=1e-10 * np.abs(want).max(), err_msg=name)


def test_real_formulation_is_the_complex_one_after_v_to_iv():
    """kx = 0: v^ = i v~ and the y-rows times -i make every coefficient real; eigenvalues are unchanged."""
    m = Material()
    st = tuple(np.array([v]) for v in (0.2, 5.0, 3.0, -0.4))
    f = model.constitutive(m, st[0])
    p = (np.radians(21), m.e, m.e_w, m.phi, 0.3, 0.0, 1.0, 1.0)
    cr = lin.evaluate_operator(st, f, p, real=True)
    cc = lin.evaluate_operator(st, f, p, real=False)
    col = np.diag([1, 1, 1j, 1, 1])
    for name in ("L", "M", "NA", "NB", "Q", "R"):
        rows = np.diag([1, 1, -1j, 1, 1][: cc[name].shape[1]])
        np.testing.assert_allclose(rows @ cc[name][0] @ col, cr[name][0], atol=1e-12, err_msg=name)


def test_mechanism_scales_change_only_the_gravity_and_dissipation_terms():
    """Section 6.1 switches, against the hand-linearised terms: nu1 g in the x- and z-momentum rows and
    gamma_1 = (1 - e^2) (f5' T0^3/2 nu1 + 3/2 f5 T0^1/2 T1) in the energy row; nothing else moves."""
    m = Material(e=0.7, phi=0.08)
    st = tuple(np.array([v]) for v in (0.2, 5.0, 3.0, -0.4))
    f = model.constitutive(m, st[0])
    theta = np.radians(21)

    def operator(gravity, dissipation):
        return lin.evaluate_operator(st, f, (theta, m.e, m.e_w, m.phi, 0.3, 0.0, gravity, dissipation))

    base, heavy, cold = operator(1.0, 1.0), operator(3.0, 1.0), operator(1.0, 0.0)
    T0 = st[2][0]
    expected_gravity = np.zeros((5, 5))
    expected_gravity[1, 0], expected_gravity[3, 0] = 2 * np.sin(theta), -2 * np.cos(theta)
    expected_gamma = np.zeros((5, 5))
    expected_gamma[4, 0] = (1 - m.e ** 2) * f["f5"][1][0] * T0 ** 1.5
    expected_gamma[4, 4] = (1 - m.e ** 2) * 1.5 * f["f5"][0][0] * T0 ** 0.5
    for name in ("L", "M", "NA", "NB", "Q", "R"):
        want_heavy = expected_gravity if name == "NA" else 0.0
        want_cold = expected_gamma if name == "NA" else 0.0
        np.testing.assert_allclose(heavy[name][0] - base[name][0], want_heavy, atol=1e-12, err_msg=name)
        np.testing.assert_allclose(cold[name][0] - base[name][0], want_cold, atol=1e-12, err_msg=name)
