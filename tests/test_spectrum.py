"""Eigenvalues against physics: two discretizations, convergence, domain insensitivity, the paper's cases."""
import numpy as np
import pytest

from conftest import POINT_B, PROPAGATING, STATIONARY, flow
from granslepc import spectrum
from granslepc.operator import StabilityProblem


def nearest(s, sigma):
    m = min(s.modes, key=lambda m: abs(m.sigma - sigma))
    return m, abs(m.sigma - sigma)


def lead(b, k, real, **kw):
    s = spectrum.compute(StabilityProblem(b, k, real=real, farfield=kw.pop("farfield", "exact")), **kw)
    return s, (s.physical[0] if s.physical else None)


@pytest.mark.scalar
def test_point_B_unstable_propagating_and_converged(is_real):
    b = flow(*POINT_B)
    s, m = lead(b, 0.2, is_real, n=400)
    assert m is not None and m.sigma.real > 0.05 and abs(m.sigma.imag) > 0.05
    assert m.error < 1e-8
    _, fine = lead(b, 0.2, is_real, n=800)
    assert abs(fine.sigma - m.sigma) < 1e-8


@pytest.mark.parametrize("k", [0.1, 0.3])
def test_point_B_unstable_band(is_real, k):
    _, m = lead(flow(*POINT_B), k, is_real, n=300)
    assert m is not None and m.sigma.real > 0 and abs(m.sigma.imag) > 1e-3


def test_fd_converges_at_design_order(is_real):
    b = flow(*POINT_B)
    ref = lead(b, 0.2, is_real, n=800, order=8, z_max=75)[1].sigma
    for order in (4, 6):
        errs = [nearest(lead(b, 0.2, is_real, n=n, order=order, z_max=75)[0], ref)[1] for n in (120, 240)]
        observed = np.log2(errs[0] / errs[1])
        assert observed > order - 1.2, (order, errs, observed)


@pytest.mark.scalar
def test_fd_agrees_with_chebyshev(is_real):
    """FD order 8 (SLEPc) and the dense Chebyshev collocation (the paper's method) at converged resolutions."""
    b = flow(*POINT_B)
    fd = lead(b, 0.2, is_real, n=800, z_max=75)[1]
    cheb = lead(b, 0.2, is_real, method="cheb", n=400, z_max=75, near=fd.sigma, nev=1)[1]
    assert cheb is not None and cheb.error < 1e-6 and fd.error < 1e-9, (cheb, fd.error)
    assert abs(cheb.sigma - fd.sigma) < 1e-7, (cheb.sigma, fd.sigma)


def test_insensitive_to_z_max_and_z_h(is_real):
    b = flow(*POINT_B)
    base = lead(b, 0.2, is_real, n=400, z_max=75)[1].sigma
    assert abs(lead(b, 0.2, is_real, n=500, z_max=110)[1].sigma - base) < 1e-7
    assert abs(lead(b, 0.2, is_real, n=400, z_max=75, z_h=8.0)[1].sigma - base) < 1e-7


def test_exact_far_field_converges_faster_in_z_max(is_real):
    b = flow(*POINT_B)
    ref = lead(b, 0.2, is_real, n=500, z_max=120)[1].sigma
    err = {ff: abs(lead(b, 0.2, is_real, n=300, z_max=40, farfield=ff)[1].sigma - ref) for ff in ("exact", "paper")}
    assert err["exact"] < err["paper"], err


def test_crowd_of_near_real_eigenvalues_is_rejected(is_real):
    s = spectrum.compute(StabilityProblem(flow(*POINT_B), 0.2, real=is_real), method="cheb", n=100, z_max=75)
    near_real = [m for m in s.modes if abs(m.sigma.imag) < 1e-8 and -1.0 < m.sigma.real <= 1e-12]
    assert len(near_real) > 20
    assert not any(m.physical for m in near_real if abs(m.sigma.real) < 1e-6)
    assert nearest(s, 0.0589806 + 0.0716661j)[1] < 1e-2  # dense n = 100 is not converged to better


def rightmost_resolved(b, k, is_real, n=120):
    """Largest Re sigma over the dense Chebyshev eigenvalues that the two resolutions reproduce to 10 %
    (moving modes and the crowd near 0 alike); spurious eigenvalues move by O(|sigma|) and are left out.
    A coarse dense resolution can miss a mode of a sharp profile (docs/paper-typos.md), so FD + SLEPc near
    Re sigma = 0.5, where any unstable mode would be nearer than every stable one, must agree."""
    problem = StabilityProblem(b, k, real=is_real)
    s = spectrum.compute(problem, method="cheb", n=n)
    resolved = [m.sigma.real for m in s.modes if m.error <= 0.1 * abs(m.sigma) + 1e-10]
    assert len(resolved) > 10
    fd = [m.sigma.real for m in spectrum.compute(problem, n=200).physical]
    assert (max(fd, default=-1.0) > 1e-8) == (max(resolved) > 1e-8), (fd, max(resolved))
    return max(resolved)


def test_large_k_is_stable(is_real):
    """At point B nothing lies right of the accumulation point sigma = 0 for k >= 1 (the continuous spectrum of
    the dilute far field ends there), while the same criterion sees the unstable mode at k = 0.2."""
    b = flow(*POINT_B)
    assert rightmost_resolved(b, 0.2, is_real) > 0.05
    for k in (1.0, 3.0):
        assert rightmost_resolved(b, k, is_real) < 1e-8, k


@pytest.mark.parametrize("theta, nu_wall", [(20.0, 0.15), (16.0, 0.3)])
def test_thin_flows_are_stable(is_real, theta, nu_wall):
    b = flow(theta, nu_wall)
    assert b.h < 7
    for k in (0.2, 0.5):
        assert rightmost_resolved(b, k, is_real) < 1e-8, (b.h, b.nubar, k)


def test_conjugate_pairs_in_a_fixed_order():
    modes = [spectrum.Mode(s, 0.0, 0.0, True, None) for s in (-1 + 0j, 0.1 - 1j, 0.1 + 1j + 1e-15)]
    assert [m.sigma.imag > 0 for m in spectrum.ordered(modes)] == [True, False, False]


@pytest.mark.scalar
def test_propagating_case_is_only_marginally_unstable(is_real):
    """Paper's figure 9 case (h 10, nubar 0.13, k 0.2): with the corrected equations Re sigma ~ 1e-4."""
    _, m = lead(flow(*PROPAGATING), 0.2, is_real, n=400)
    assert m is not None and 0 < m.sigma.real < 1e-3 and abs(m.sigma.imag) > 0.05
    assert m.error < 1e-7


@pytest.mark.scalar
def test_real_form_equals_complex_form(is_real):
    """Complex build: the v -> i v real formulation (used by the real build) and the complex one agree."""
    if is_real:
        pytest.skip("needs the complex PETSc build (run/tests runs it)")
    b = flow(*POINT_B)
    a = lead(b, 0.2, True, n=300)[1].sigma
    c = lead(b, 0.2, False, n=300)[1].sigma
    assert abs(a - c) < 1e-9
