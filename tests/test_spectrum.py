"""Eigenvalues against physics: the rightmost isolated modes of stable and unstable flows, two discretizations,
convergence, domain insensitivity, the continuous spectrum, the paper's cases."""
import warnings

import numpy as np
import pytest
import scipy.linalg

from conftest import POINT_B, PROPAGATING, STATIONARY, flow
from granslepc.errors import InputError
from granslepc.numerics import eigensolvers
from granslepc.settings import Settings
from granslepc.stability import confirmation, domain, eigenfunctions, levels, scout, spectrum
from granslepc.stability.problem import StabilityProblem

THIN = (18.613039587195143, 0.21857469557225992)   # h 5, nubar 0.2 (inverse map from the guess 18.6, 0.21)


def nearest(s, sigma):
    m = min(s.modes, key=lambda m: abs(m.sigma - sigma))
    return m, abs(m.sigma - sigma)


def lead(b, k, real, **kw):
    s = spectrum.compute(StabilityProblem(b, k, real=real, farfield=kw.pop("farfield", "exact")), **kw)
    return s, (s.physical[0] if s.physical else None)


def dense_check(problem, reported, n=120):
    """Independent check that nothing isolated lies right of the reported rightmost mode: every eigenvalue of
    the dense Chebyshev discretization that n and n/1.5 reproduce (to 10 %, off the continuum) is left of it,
    or is it. On the Malik map, whatever grid the run used: on the adapted one at point B, k 5, two images of the
    continuum near its left end agree between n 120 and 80 by chance (-3.1116 + 0.0561i, 0.2 %; at n 180, FD
    400 and 900 they walk into the segment: Im 0.048, 0.037, 0.027)."""
    rightmost = max(m.sigma.real for m in reported)
    resolved = [m.sigma for m in spectrum.dense(problem, "cheb", n=n, grid="malik")
                if m.kind in ("physical", "unresolved") and m.error <= 0.1 * abs(m.sigma)]
    assert resolved, "the dense check resolved nothing"
    assert max(s.real for s in resolved) <= rightmost + 1e-3 * max(1.0, abs(rightmost)), (resolved[:3], rightmost)


@pytest.mark.scalar
@pytest.mark.slow
def test_point_B_pinned_against_chebyshev(is_real):
    """Point B, k 0.2: FD order 8 (SLEPc, resolution by error) and the dense Chebyshev collocation (the paper's
    method, n 400 vs 267) agree to 1e-7; the mode is unstable and propagating."""
    b = flow(*POINT_B)
    s, fd = lead(b, 0.2, is_real, settings=Settings(z_max=75))
    assert fd is not None and fd.sigma.real > 0.05 and fd.sigma.imag > 0.05
    assert fd.error < 1e-8 * abs(fd.sigma) and s.modes[0] is fd
    cheb = lead(b, 0.2, is_real, near=[fd.sigma],
                settings=Settings(method="cheb", n=400, z_max=75, sigma_tol=1e-5, n_max=400))[1]
    assert cheb is not None and abs(cheb.sigma - fd.sigma) < 1e-7, (cheb.sigma, fd.sigma)


@pytest.mark.slow
def test_stationary_case_least_stable_mode(is_real):
    """The paper's 'stationary' case (h 8, nubar 0.23, k 0.4) is stable with the corrected equations; the
    default run finds its least-stable isolated mode (about -0.0351 +- 0.0616 i, propagating), insensitive to
    z_max, FD and Chebyshev agreeing to 1e-6, and the dense check finds nothing isolated right of it.
    The free surface is sharp (nu0 falls by 1e-7 between z = 8 and 11), which Chebyshev points, sparse in the
    middle of the mapped domain, resolve slowly: n 700 on z_max 20 (error 1.5e-3 at n 300, z_max 40)."""
    b = flow(*STATIONARY)
    problem = StabilityProblem(b, 0.4, real=is_real)
    s = spectrum.compute(problem)
    m = s.modes[0]
    assert m.physical and m.error < 1e-8 * abs(m.sigma)
    assert abs(m.sigma - (-0.03509 + 0.06158j)) < 1e-4, m.sigma
    short = spectrum.compute(problem, near=[m.sigma], nev=1, settings=Settings(z_max=20.0)).modes[0]
    assert abs(short.sigma - m.sigma) < 1e-9
    cheb = Settings(method="cheb", n=700, z_max=20.0, z_h=8.0, sigma_tol=1e-4, n_max=700)
    cheb = spectrum.compute(problem, near=[m.sigma], settings=cheb).modes[0]
    assert abs(cheb.sigma - m.sigma) < 1e-6, (cheb.sigma, cheb.error)
    dense_check(problem, s.modes)


def test_the_scouts_eigenvalues_by_the_shifted_and_inverted_pencil_are_those_of_qz(is_real):
    """The scout's dense eigenvalues (eigensolvers.pencil_values: (A - B)^-1 B by LU and Hessenberg QR) against
    QZ on the same pencil (point B, k 0.2, n 150, order 6): the same number of finite eigenvalues, each within
    1e-9 of one of QZ's relative to max(|sigma|, 0.01) (both to rounding: measured 2e-11, complex build 2e-10)."""
    problem = StabilityProblem(flow(*POINT_B), 0.2, real=is_real)
    settings = Settings()
    setup = domain.Setup.of(problem, "fd", settings.order, settings.z_max, settings.z_h, settings.grid)
    _, A, B, _ = setup.matrices(150, "fd", scout.SCOUT_ORDER)
    A, B = A.toarray(), B.toarray()
    finite = [w[np.isfinite(w) & (np.abs(w) < eigensolvers.MAX_ABS)]
              for w in (eigensolvers.pencil_values(A, B), scipy.linalg.eigvals(A, B))]
    assert len(finite[0]) == len(finite[1]) > 300
    for ours, theirs in (finite, finite[::-1]):
        worst = max(np.min(np.abs(theirs - s)) / max(abs(s), 1e-2) for s in ours)
        assert worst < 1e-9, worst


def test_the_pencil_s_infinite_eigenvalues_come_out_without_a_warning():
    """A nearly singular B (mu ~ 1e-320 in (A - shift B)^-1 B) gives an infinite sigma, not an overflow warning in
    a job's log; the finite eigenvalue is the pencil's, 2, to rounding."""
    A, B = np.diag([2.0, 1.0]), np.diag([1.0, 1e-320])
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        sigma = eigensolvers.pencil_values(A, B)
    finite = sigma[np.abs(sigma) < eigensolvers.MAX_ABS]
    assert len(finite) == 1 and abs(finite[0] - 2.0) < 1e-14 and not np.all(np.isfinite(sigma))


def test_a_setup_keeps_its_last_matrices_only_and_reassembles_the_same():
    """domain.Setup.matrices: a repeated call returns the kept objects; after ASSEMBLED_KEPT other levels the
    first is gone (memory at confirmation n) and comes back equal to the entry."""
    problem = StabilityProblem(flow(*POINT_B), 0.2)
    settings = Settings()
    setup = domain.Setup.of(problem, "fd", settings.order, settings.z_max, settings.z_h, settings.grid)
    first = setup.matrices(60)
    assert setup.matrices(60) is first
    for n in range(61, 61 + domain.ASSEMBLED_KEPT):
        setup.matrices(n)
    again = setup.matrices(60)
    assert again is not first
    assert all((a != b).nnz == 0 for a, b in zip(first[1:3], again[1:3]))
    assert np.array_equal(first[0].z, again[0].z) and np.array_equal(first[3], again[3])


def test_an_eigenvalue_found_twice_within_its_error_is_one_mode():
    """levels.distinct: two eigenpairs within the larger of their errors with one eigenfunction are one mode
    (the first kept); the same values with a different eigenfunction, or with errors below their distance, are
    two."""
    problem = StabilityProblem(flow(*POINT_B), 0.2)
    settings = Settings()
    setup = domain.Setup.of(problem, "fd", settings.order, settings.z_max, settings.z_h, settings.grid)
    disc = setup.matrices(60)[0]
    rng = np.random.default_rng(0)
    one, other = (rng.normal(size=(5, 60)) + 1j * rng.normal(size=(5, 60)) for _ in range(2))
    sigma = -0.0949511 + 0.0486367j
    level = levels.Level(disc, [sigma, sigma + 3e-8, sigma + 3e-8], [one, 1.001j * one, other], [0.0] * 3,
                         [True] * 3, [])
    assert levels.distinct(level, [("unresolved", 8e-7)] * 3, [0, 1, 2]) == [0, 2]
    assert levels.distinct(level, [("physical", 1e-8)] * 3, [0, 1, 2]) == [0, 1, 2]
    assert levels.distinct(level, [("unresolved", 8e-7)] * 3, [1, 0]) == [1]


def test_eigenfunction_correlation_across_and_on_one_grid():
    """eigenfunctions.correlation: a smooth field and its samples on a coarser grid correlate to 1 (the spline's
    error), a field against one orthogonal to it to 0; on one grid it is |<a, b>| / (|a| |b|) of the values."""
    fine, coarse = np.linspace(0.0, 2 * np.pi, 801), np.linspace(0.0, 2 * np.pi, 203)   # not nested
    shape = lambda z: np.array([np.exp(-z) * (1 + 1j), np.sin(z), np.cos(3 * z) * 1j])   # noqa: E731
    assert eigenfunctions.correlation(fine, shape(fine), coarse, shape(coarse)) == pytest.approx(1.0, abs=1e-12)
    odd = lambda z: np.array([0 * z, np.sin(2 * z), 0 * z])   # noqa: E731  (orthogonal on the uniform grid)
    assert eigenfunctions.correlation(fine, odd(fine), coarse, shape(coarse)) < 1e-9
    rng = np.random.default_rng(1)
    a, b = (rng.normal(size=(5, 40)) + 1j * rng.normal(size=(5, 40)) for _ in range(2))
    z = np.sort(rng.uniform(0.0, 1.0, 40))
    assert eigenfunctions.correlation(z, a, z, b) == pytest.approx(
        abs(np.vdot(a, b)) / (np.linalg.norm(a) * np.linalg.norm(b)), rel=1e-14)


@pytest.mark.parametrize("k", [1.0, 5.0])
@pytest.mark.slow
def test_large_k_is_stable_with_its_decay_rate(is_real, k):
    """Point B: the instability is a long-wave one; at k 1 and 5 every isolated mode decays, with its rate
    reported, and the dense check finds nothing isolated right of it."""
    problem = StabilityProblem(flow(*POINT_B), k, real=is_real)
    s = spectrum.compute(problem, nev=2)
    assert s.physical and all(m.sigma.real < -0.1 for m in s.modes), [m.sigma for m in s.modes]
    dense_check(problem, s.modes)


@pytest.mark.slow
def test_thin_flow_is_stable(is_real):
    """h 5, nubar 0.2 (thinner than any unstable flow of the paper's figure 5): stable at k 0.2 and 0.5."""
    b = flow(*THIN)
    assert abs(b.h - 5.0) < 1e-6 and abs(b.nubar - 0.2) < 1e-6
    for k in (0.2, 0.5):
        problem = StabilityProblem(b, k, real=is_real)
        s = spectrum.compute(problem, nev=2)
        assert s.physical and s.modes[0].sigma.real < 0, (k, [m.sigma for m in s.modes])
        dense_check(problem, s.modes)


@pytest.mark.slow
def test_continuum_segment_bounds_the_crowd(is_real):
    """Every nearly real eigenvalue of the dense discretization that is not isolated lies in [sigma_c, 0]
    (the continuous spectrum computed from the base flow), and the crowd fills it (some within 10 % of each end:
    at n 225 on the adapted grid, 0.908 sigma_c; at n 150 it reaches 0.892 sigma_c, the Malik map's 0.915);
    left of sigma_c lie isolated real modes that the two resolutions reproduce."""
    problem = StabilityProblem(flow(*POINT_B), 0.2, real=is_real)
    modes = spectrum.dense(problem, "fd", n=225, order=6)
    lo, hi = (c.real for c in problem.continuum_curve(domain.default_z_max(12.8, 0.2)))
    assert lo < -1 and hi == 0
    crowd = [m.sigma.real for m in modes if abs(m.sigma.imag) < 1e-9 and m.kind == "continuum" and abs(m.sigma) > 1e-8
             and abs(m.sigma) < 10 * abs(lo)]   # far left: isolated real modes and spurious ones
    assert len(crowd) > 20
    assert min(crowd) >= lo * (1 + 1e-6) and max(crowd) <= 1e-10
    assert min(crowd) < 0.9 * lo and max(crowd) > 0.05 * lo
    isolated = [m for m in modes if abs(m.sigma.imag) < 1e-9 and 1.02 * lo > m.sigma.real > 2 * lo]
    assert isolated and all(m.kind == "physical" for m in isolated), [(m.sigma, m.kind) for m in isolated]


def test_continuum_formula_is_the_principal_part(is_real):
    """sigma_loc(z) from the operator's coefficients equals the hand-derived -nu0 f1'(nu0) T0^1/2 / (f0 + 4/3 f2)."""
    from granslepc.physics import model
    b = flow(*POINT_B)
    z = np.linspace(0.0, 3 * b.h, 50)
    nu0, _, T0, _ = b.state(z)
    f = model.constitutive(b.material, nu0)
    hand = -nu0 * f["f1"][1] * np.sqrt(T0) / (f["f0"][0] + 4.0 / 3.0 * f["f2"][0])
    np.testing.assert_allclose(StabilityProblem(b, 0.2, real=is_real).continuum(z), hand, rtol=1e-12)


@pytest.mark.slow
def test_resolution_is_raised_until_the_error_target(is_real):
    """A tight sigma_tol raises n above its start; the reported error meets it; a loose one does not raise n."""
    b = flow(*POINT_B)
    tight = spectrum.compute(StabilityProblem(b, 0.2, real=is_real), nev=1, settings=Settings(n=120, sigma_tol=1e-9))
    assert tight.info["n"] > 120 and tight.info["n_levels"][0] == 120
    assert tight.modes[0].error <= 1e-9 * abs(tight.modes[0].sigma)
    loose = spectrum.compute(StabilityProblem(b, 0.2, real=is_real), nev=1, settings=Settings(n=120, sigma_tol=1e-3))
    assert loose.info["n"] < tight.info["n"] and loose.modes[0].physical
    assert abs(loose.modes[0].sigma - tight.modes[0].sigma) <= 1e-3 * abs(tight.modes[0].sigma)
    bounded = spectrum.compute(StabilityProblem(b, 0.2, real=is_real), nev=1,
                               settings=Settings(n=60, sigma_tol=1e-14, n_max=90))
    assert bounded.info["n"] <= 90 and bounded.modes[0].kind == "unresolved"


def test_fd_converges_at_design_order(is_real):
    b = flow(*POINT_B)
    ref = lead(b, 0.2, is_real, nev=1, settings=Settings(n=800, order=8, z_max=75))[1].sigma
    for order in (4, 6):
        errs = [abs(lead(b, 0.2, is_real, near=[ref],
                         settings=Settings(n=n, order=order, z_max=75, sigma_tol=1, n_max=n))[0].modes[0].sigma
                    - ref) for n in (120, 240)]
        observed = np.log2(errs[0] / errs[1])
        assert observed > order - 1.2, (order, errs, observed)


def test_insensitive_to_z_max_and_z_h(is_real):
    b = flow(*POINT_B)
    base = lead(b, 0.2, is_real, nev=1, settings=Settings(z_max=75))[1].sigma
    assert abs(lead(b, 0.2, is_real, near=[base], settings=Settings(z_max=110))[1].sigma - base) < 1e-7
    assert abs(lead(b, 0.2, is_real, near=[base], settings=Settings(z_max=75, z_h=8.0))[1].sigma - base) < 1e-7


def test_exact_far_field_converges_faster_in_z_max(is_real):
    b = flow(*POINT_B)
    ref = lead(b, 0.2, is_real, nev=1, settings=Settings(z_max=120))[1].sigma
    err = {ff: abs(lead(b, 0.2, is_real, farfield=ff, near=[ref],
                        settings=Settings(n=300, z_max=40, sigma_tol=1e-6))[0].modes[0].sigma
                   - ref) for ff in ("exact", "paper")}
    assert err["exact"] < err["paper"], err


@pytest.mark.scalar
@pytest.mark.parametrize("other", ["superlu_dist", "petsc"])
def test_direct_solvers_agree_with_mumps(is_real, other):
    problem = StabilityProblem(flow(*POINT_B), 0.2, real=is_real)
    mumps = spectrum.compute(problem, nev=2, near=[0.059 + 0.072j, -0.075 + 0.419j],
                             settings=Settings(n=200, direct_solver="mumps"))
    found = spectrum.compute(problem, nev=2, near=[0.059 + 0.072j, -0.075 + 0.419j],
                             settings=Settings(n=200, direct_solver=other))
    assert f"lu {other})" in found.info["solver"] and "lu mumps)" in mumps.info["solver"]
    assert len(mumps.modes) == len(found.modes) == 2
    for a, b in zip(mumps.modes, found.modes):
        assert abs(a.sigma - b.sigma) < 1e-10, (a.sigma, b.sigma)


@pytest.mark.scalar
@pytest.mark.parametrize("target", [0.1, 0.1 + 0.01j, 0.0])
def test_petsc_lu_pattern_and_fallback(is_real, target, caplog):
    """PETSc's own LU (the one-rank default) on a matrix without stored diagonal: right eigenvalues (the
    pattern is completed before SLEPc shifts it), and a zero pivot (target 0) falls back to MUMPS."""
    import scipy.sparse as sps
    A = sps.csr_matrix(np.array([[0.0, 1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 2.0]]))
    pairs = eigensolvers.solve_sparse(A, sps.identity(3, format="csr"), 1, target, nev=3)
    assert np.allclose(sorted(pairs.values.real), [-1.0, 1.0, 2.0], atol=1e-12), pairs.values
    assert np.all(pairs.residuals < 1e-12)
    assert ("lu mumps)" if target == 0.0 else "lu petsc)") in pairs.info["solver"]
    assert ("solving with MUMPS" in caplog.text) == (target == 0.0)


@pytest.mark.scalar
def test_the_residual_is_relative_to_the_eigenvalue_even_from_a_target_next_to_it():
    """A refinement aims 1e-4 |sigma| off the previous value: the residual reported is ||A x - sigma B x|| /
    (|sigma| ||x||) in both builds, not relative to sigma - target (the real build's real equivalent form solves
    for sigma - target: 1e4 times more)."""
    import scipy.sparse as sps
    A = sps.csr_matrix(np.array([[0.0, -1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 2.0]]))
    B = sps.identity(3, format="csr")
    pairs = eigensolvers.solve_sparse(A, B, 1, 1j + 1e-9 * (1 + 1j), nev=1)
    x, sigma = pairs.vectors[:, 0], pairs.values[0]
    assert abs(sigma - 1j) < 1e-12, sigma
    assert pairs.residuals[0] < 1e-14, pairs.residuals
    assert np.linalg.norm(A @ x - sigma * (B @ x)) / (abs(sigma) * np.linalg.norm(x)) < 1e-14


@pytest.mark.scalar
def test_a_mumps_relaxation_reaches_the_factor_and_leaves_the_options_as_they_were(is_real):
    """eigensolvers._solved with ICNTL(14) = MUMPS_RELAXATIONS[0], as a factorisation short of working space is
    redone (the complex channel at n_y 12, n_z 100 on 2 ranks: test_mpi's W-sweep): this solve's factor holds it
    (under the ST's options prefix), the options database holds nothing of it afterwards, and the eigenvalue is
    the pencil's."""
    import scipy.sparse as sps

    from granslepc.numerics import petsc as petsc_env
    PETSc, SLEPc = petsc_env.import_petsc()
    A = sps.csr_matrix(np.array([[1.0, 0.5, 0.0], [0.0, 2.0, 0.0], [0.0, 0.0, 3.0]]))
    Ap, Bp = (eigensolvers._petsc_matrix(PETSc, M, PETSc.COMM_SELF, (0, 3)) for M in (A, sps.identity(3, format="csr")))
    relaxation = eigensolvers.MUMPS_RELAXATIONS[0]
    eps = eigensolvers._solved(SLEPc, PETSc, Ap, Bp, PETSc.COMM_SELF, 1, None, 1.1, 1e-12, 100, "mumps", relaxation)
    ksp = eps.getST().getKSP()
    assert ksp.getPC().getFactorMatrix().getMumpsIcntl(14) == relaxation > 20
    assert not PETSc.Options().hasName(f"{ksp.getOptionsPrefix() or ''}mat_mumps_icntl_14")
    assert abs(eps.getEigenvalue(0) - 1.0) < 1e-12


@pytest.mark.scalar
def test_propagating_case_is_only_marginally_unstable(is_real):
    """Paper's figure 9 case (h 10, nubar 0.13, k 0.2): with the corrected equations Re sigma ~ 1e-4."""
    _, m = lead(flow(*PROPAGATING), 0.2, is_real, nev=1)
    assert m is not None and 0 < m.sigma.real < 1e-3 and abs(m.sigma.imag) > 0.05
    assert m.error < 1e-8 * abs(m.sigma)


@pytest.mark.scalar
def test_real_form_equals_complex_form(is_real):
    """Complex build: the v -> i v real formulation (used by the real build) and the complex one agree, and
    the mirror image of a mode has the conjugate eigenvalue."""
    if is_real:
        pytest.skip("needs the complex PETSc build (run/tests runs it)")
    b = flow(*POINT_B)
    a = lead(b, 0.2, True, nev=1, settings=Settings(n=300))[1]
    c = lead(b, 0.2, False, nev=1, settings=Settings(n=300))[1]
    assert abs(a.sigma - c.sigma) < 1e-9
    np.testing.assert_allclose(np.abs(a.fields), np.abs(c.fields), atol=1e-7)
    mirror = spectrum.compute(StabilityProblem(b, 0.2, real=False), target=a.sigma.conjugate(), nev=1,
                              settings=Settings(n=300))
    assert abs(mirror.modes[0].sigma - a.sigma) < 1e-9  # found at -i, reported as its Im > 0 member


SIGMA_B = 0.0589805999862 + 0.0716660664632j   # point B, k 0.2: FD order 8 at n 1200, error 1.3e-12


def test_confirmation_at_a_larger_n_reproduces_the_resolved_mode(is_real):
    """confirmation.confirm re-solves each physical mode at one larger n: point B's mode again to its round-off
    level (FD order 8: differences grow from 1e-11 at n 3000 to 1e-9 at 50000, run/bench/largen)."""
    result = spectrum.compute(StabilityProblem(flow(*POINT_B), 0.2, real=is_real), nev=1,
                              near=[SIGMA_B * (1 + 1e-4)])
    assert result.physical
    (c,) = confirmation.confirm(result, 3000)
    assert c.n == 3000 and c.sigma == result.physical[0].sigma and c.seconds > 0
    assert c.difference < 1e-10 and abs(c.confirmed - SIGMA_B) < 1e-10, c
    assert len(c.memory["peak_rss_mib"]) == 1


def test_confirmation_is_refused_beyond_the_memory_limit():
    result = spectrum.compute(StabilityProblem(flow(*POINT_B), 0.2), nev=1, near=[SIGMA_B],
                              settings=Settings(n=200, n_max=200))
    with pytest.raises(InputError, match="^n 200000 .* more than the limit of 0.5 GiB"):
        confirmation.confirm(result, 200000, max_memory=0.5)
    with pytest.raises(InputError, match="^n must be an integer in \\[40"):
        confirmation.confirm(result, 20)
