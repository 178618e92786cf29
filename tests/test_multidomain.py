"""Multi-domain Chebyshev collocation ('mdcheb'): a manufactured problem with known eigenvalues, then the
stability problem against finite differences at point B and at a dense flow."""
import dataclasses
import math

import numpy as np
import pytest
from conftest import POINT_B, flow
from test_grid import H16, H30

from granslepc.errors import InputError
from granslepc.flows import inverse
from granslepc.numerics import discretization, eigensolvers, multidomain
from granslepc.physics.model import Material
from granslepc.settings import Settings
from granslepc.stability import confirmation, spectrum
from granslepc.stability.domain import Setup
from granslepc.stability.levels import solve_level
from granslepc.stability.problem import BoundaryRow, StabilityProblem

# (theta, nu0(0)) of the dense flow h 12.8, nubar 0.224 (from the (h, nubar) inversion; the test checks them)
DENSE = (21.699015603046195, 0.048986394602951386)

# the manufactured problem: d2y/dzeta2 = -lambda y, y = 0 at both ends, in the steep coordinate
# zeta(z) = z + STEP tanh((z - Z0) / WIDTH) on [0, Z_MAX], written as a system of y (second order) and
# q = dy/dzeta (first order only, like the density): lambda_j = (j pi / (zeta(Z_MAX) - zeta(0)))^2
Z_MAX, Z0, STEP, WIDTH = 6.0, 2.0, 1.5, 0.1
ALPHA = 0.5    # eq 0 is ALPHA (y'/zeta')' + (1 - ALPHA) q' + lambda zeta' y = 0: q' is used as well as y''


def _zeta(z):
    t = np.tanh((z - Z0) / WIDTH)
    return z + STEP * t, 1 + STEP * (1 - t**2) / WIDTH, -2 * STEP * t * (1 - t**2) / WIDTH**2


def _manufactured_coefficients(z):
    _, d1, d2 = _zeta(z)
    L, M, NA, NB = (np.zeros((z.size, 2, 2)) for _ in range(4))
    L[:, 0, 0] = ALPHA / d1
    M[:, 0, 0] = -ALPHA * d2 / d1**2
    M[:, 0, 1] = 1 - ALPHA
    M[:, 1, 0] = -1 / d1           # eq 1: q - y'/zeta' = 0
    NA[:, 1, 1] = 1.0
    NB[:, 0, 0] = d1
    return {"L": L, "M": M, "NA": NA, "NB": NB}


def _manufactured_eigenvalues(method, n, interfaces=(), count=4):
    disc = discretization.discretize(method, n, Z_MAX, 1.0, interfaces=interfaces)
    dirichlet = [BoundaryRow(end, 0, np.zeros(2), np.array([1.0, 0.0])) for end in (0, -1)]
    A, B = discretization.assemble(disc, _manufactured_coefficients(disc.z), dirichlet)
    lam = eigensolvers.solve_dense(A, B, vectors=False).values   # sigma = lambda (NB multiplies lambda)
    return np.sort(lam.real[(lam.real > 0) & (abs(lam.imag) < 1e-6)])[:count]


def test_manufactured_eigenvalues_converge_spectrally_across_a_steep_layer():
    length = _zeta(np.array([Z_MAX]))[0][0] - _zeta(np.array([0.0]))[0][0]
    exact = (np.arange(1, 5) * math.pi / length) ** 2
    interfaces = (Z0 - 4 * WIDTH, Z0 - WIDTH, Z0 + WIDTH, Z0 + 4 * WIDTH)
    errors = [np.max(np.abs(_manufactured_eigenvalues("mdcheb", n, interfaces) / exact - 1)) for n in (41, 81, 121)]
    # measured 3.4e-3, 1.6e-6, 3.3e-10: three decades or more per 40 points
    assert errors[0] > 1e-3 and errors[1] < 1e-5 and errors[2] < 1e-9, errors
    # one domain (Malik's map) with as many points barely resolves the layer (measured 1e-2)
    assert np.max(np.abs(_manufactured_eigenvalues("cheb", 121) / exact - 1)) > 1e-3


def test_interface_rows_make_the_system_square_and_keep_the_first_order_equation():
    disc = discretization.discretize("mdcheb", 61, Z_MAX, 1.0, interfaces=(1.0, 3.0))
    assert disc.z.size == 61 and np.all(np.diff(disc.z) > 0) and list(disc.z[disc.interfaces]) == [1.0, 3.0]
    # the jump rows annihilate a smooth function's derivative and see a kink
    assert np.max(np.abs(disc.jumps @ np.sin(disc.z))) < 1e-10
    assert disc.jumps[0] @ np.abs(disc.z - 1.0) == pytest.approx(2.0, abs=1e-10)
    conds = multidomain.interface_conditions(disc.interfaces, disc.jumps, _manufactured_coefficients(disc.z)["L"])
    assert [(node, eq, list(Q)) for node, eq, _, Q, _ in conds] == [(i, 0, [1.0, 0.0]) for i in disc.interfaces]


def test_points_are_shared_by_weight_and_a_degree_is_that_of_the_last_coefficient():
    grid = multidomain.Subdomains(10.0, 1.0, (2.0, 5.0), (1.0, 3.0, 2.0))
    sizes = grid.sizes(121)
    assert sum(sizes) - 2 == 121 and min(sizes) >= multidomain.MIN_POINTS
    assert np.allclose(np.array(sizes) - 1, np.array([1, 3, 2]) * 20, atol=1)   # 120 intervals as 1 : 3 : 2
    assert multidomain.Subdomains(10.0, 1.0, (2.0, 5.0)).sizes(121) == [41, 41, 41]
    z = grid.nodes(33)
    x = (z[1] - 3.5) / 1.5                                  # the second subdomain's [2, 5] as [-1, 1]
    assert multidomain.degree(np.cos(7 * np.arccos(x)), 1e-12) == 7            # T_7
    assert multidomain.degree([x**5 - x, 2 + 0 * x], 1e-12) == 5
    # exp: coefficients 2 I_k(1), below 1e-10 from k 11 (I_11(1) = 1.4e-11, I_10(1) = 2.8e-10)
    assert multidomain.degree(np.exp(x), 1e-10) == 10


def test_subdomain_inputs_are_checked():
    with pytest.raises(InputError, match="interfaces"):
        discretization.discretize("mdcheb", 40, 10.0, 1.0, interfaces=(3.0, 2.0))
    with pytest.raises(InputError, match="z_h"):
        discretization.discretize("mdcheb", 40, 10.0, 4.0, interfaces=(3.0,))
    with pytest.raises(InputError, match="n must be an integer >= 11"):
        discretization.discretize("mdcheb", 10, 10.0, 1.0, interfaces=(3.0,))
    with pytest.raises(InputError, match="weights must be 2 positive numbers"):
        discretization.discretize("mdcheb", 40, 10.0, 1.0, interfaces=(3.0,), weights=(1.0, 0.0))


def test_point_B_to_1e_8(is_real):
    """Point B (h 12.8, nubar 0.13, k 0.2): FD order 8 at n 1200 gives 0.0589805999862 + 0.0716660664632i
    (error 1.3e-12)."""
    problem = StabilityProblem(flow(*POINT_B), 0.2, real=is_real)
    mode = spectrum.compute(problem, nev=1, near=[0.05898 + 0.07167j],
                            settings=Settings(method="mdcheb", n=200, sigma_tol=1e-9)).modes[0]
    assert mode.kind == "physical" and abs(mode.sigma - (0.0589805999862 + 0.0716660664632j)) < 1e-8, mode


def test_dense_flow_two_real_modes_agree_with_fd(is_real):
    """h 12.8, nubar 0.224, k 0.27: the sharp free surface (nu0 falls from 0.38 to 2e-4 within one d) takes FD
    order 8 to n 1600-3200; mdcheb agrees at 320 points."""
    base = flow(*DENSE)
    assert (base.h, base.nubar) == pytest.approx((12.8, 0.224), abs=1e-7)
    problem = StabilityProblem(base, 0.27, real=is_real)
    near = [0.055135, 0.014991]
    fd = spectrum.compute(problem, nev=2, near=near, settings=Settings(n=1600, n_max=1600, sigma_tol=1e-7)).modes
    md = spectrum.compute(problem, nev=2, near=near,
                          settings=Settings(method="mdcheb", n=320, n_max=320, sigma_tol=1e-7)).modes
    assert [m.kind for m in md] == ["physical"] * 2
    for a, b in zip(md, fd):
        assert abs(a.sigma.imag) < 1e-10 and abs(a.sigma - b.sigma) < 1e-6, (a.sigma, b.sigma)


@pytest.mark.slow
@pytest.mark.parametrize("theta_nu, near, md_tol, agree", [
    (H16, [-0.0506416 + 0.0901202j, -0.1295042 + 0.3021657j], 1e-8, 1e-9),    # measured 1.7e-10, 1.4e-11
    (H30, [0.1150327 + 0.0348378j, -0.0546239 + 0.4219378j], 2e-7, 1e-9)],    # measured 4.6e-11, 2.8e-11
    ids=["h16-nubar0.3", "h30-nubar0.1"])
def test_thick_and_dense_flows_rightmost_modes_by_both_discretizations(theta_nu, near, md_tol, agree, is_real):
    """k 0.2: the two rightmost modes of the default run (run/bench/dense) resolved by FD order 8 on the
    adapted grid (n 2025 at h 16, 600 at h 30, error <= 1e-8 |sigma|) and by mdcheb at n 450 (its own error
    against n 300: 4e-10 and 2e-9 at h 16, 7e-11 and 3e-8 at h 30), the two agreeing to 1e-9; the mdcheb
    result confirmed by FD at n 3000 (confirmation.confirm after another method) to 1e-9 too."""
    problem = StabilityProblem(flow(*theta_nu), 0.2, real=is_real)
    fd = spectrum.compute(problem, nev=2, near=near).modes
    result = spectrum.compute(problem, nev=2, near=near,
                              settings=Settings(method="mdcheb", n=450, n_max=450, sigma_tol=md_tol))
    md = result.modes
    assert [m.kind for m in fd] == [m.kind for m in md] == ["physical"] * 2, (fd, md)
    for a, b in zip(fd, md):
        assert abs(a.sigma - b.sigma) < agree, (a.sigma, b.sigma)
    # the mdcheb modes confirmed by FD order 8 at n 3000 (confirmation.confirm), as the FD resolution found them
    assert all(c.difference < agree for c in confirmation.confirm(result, 3000))


def _fd_order_8(problem, guess) -> list:
    """The eigenvalue nearest `guess` by FD order 8 (adapted grid) at n 4557 and 6836: a thick flow's reference."""
    setup = Setup.of(problem, "fd", 8, None, None)
    return [solve_level(setup, n, [guess], 1, {}).sigma[0] for n in (4557, 6836)]


@pytest.mark.slow
def test_thick_dense_margin_mode_by_both_discretizations(is_real):
    """Figure 4's dense margin at h 30 (nubar 0.24683, k 0.059011, issue 21 item 6): nu0 falls from 0.5 to 2e-4
    of its maximum within 2e-4 d at the surface, and nu^ peaks there. FD order 8 (adapted grid) at n 4557 and
    6836 agree to 3e-9 (measured 2.3e-11); mdcheb, aimed at it from n 400, resolves it as physical (at n 600)
    and agrees with FD to 2e-9 (measured 2.2e-10; 1.1e-8 before its dense solves were equilibrated, when its
    values moved by 1e-8 with the shift). Its points shared equally among the same subdomains (no profile
    weights) leave it off by 2e-4 at n 450 (the old layout: 5e-5 at n 800)."""
    problem = StabilityProblem(inverse.solve(Material(), 30.0, 0.24683), 0.059011, real=is_real)
    guess = 0.001523 + 0.09797j
    fd = _fd_order_8(problem, guess)
    assert abs(fd[1] - fd[0]) < 3e-9, fd
    md = spectrum.compute(problem, nev=1, near=[guess], settings=Settings(method="mdcheb", sigma_tol=1e-6)).modes[0]
    assert md.kind == "physical" and abs(md.sigma - fd[1]) < 2e-9, (md, fd)
    equal = dataclasses.replace(Setup.of(problem, "mdcheb", 8, None, None), weights=())
    assert abs(solve_level(equal, 450, [guess], 1, {}).sigma[0] - fd[1]) > 1e-5


@pytest.mark.slow
def test_a_thick_dense_flows_long_wave_mode_by_both_discretizations():
    """h 30, nubar 0.3, k 0.0603 (the stationary boundary's maximum there, issue 21 item 6): nu0 e-folds in 8e-7 d
    at the free surface. FD order 8 at n 4557 and 6836 agree to 1e-8 (measured 5.9e-9). mdcheb, aimed at the mode
    from n 600, resolves it at n 900 (its error 5.1e-9) and agrees with FD to 1e-8 (measured 2.9e-9). Its dense
    shift-and-invert at n 600 gives one value from two targets to 1e-9 (measured 1.0e-10 whatever was solved
    before, from its fixed start vector; 1.4e-5 on the pencil as assembled, before the equilibration), and
    SLEPc's sparse one on the same matrices to 1e-6 (measured 6.8e-8; 1.9e-4
    with the density unknown nu^ / nu0, whose size at the surface, 1 / (8e-7 d) times the velocities', held
    the Krylov vectors' norm: problem.StabilityProblem.scaling)."""
    problem = StabilityProblem(inverse.solve(Material(), 30.0, 0.3), 0.0603, real=True)
    guess = -0.017606 + 0.181243j
    fd = _fd_order_8(problem, guess)
    assert abs(fd[1] - fd[0]) < 1e-8, fd
    md = spectrum.compute(problem, nev=1, near=[guess],
                          settings=Settings(method="mdcheb", n=600, n_max=900, sigma_tol=5e-8)).modes[0]
    assert md.kind == "physical" and md.n == 900 and abs(md.sigma - fd[1]) < 1e-8, (md, fd)
    _, A, B, _ = Setup.of(problem, "mdcheb", 8, None, None).matrices(600)
    targets = [guess * (1 + 1e-4j), guess * (1 + 1e-3 + 1e-3j)]
    for solve, agree in ((lambda t: eigensolvers.solve_dense(A, B, near=t, nev=1), 1e-9),
                         (lambda t: eigensolvers.solve_sparse(A, B, 5, target=t, nev=1), 1e-6)):
        values = [min(solve(t).values, key=lambda s: abs(s - guess)) for t in targets]
        assert abs(values[1] - values[0]) < agree and abs(values[0] - fd[1]) < 1e-6, values
