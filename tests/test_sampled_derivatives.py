"""granslepc.checks.sampled_derivatives: the operator with the base-flow derivatives as inputs (eqs 4.3-4.4) against
the package's, Chebyshev-differentiated base-flow derivatives against the exact ones, and the verdict on the
hypothesis that the paper's stationary modes came from them (docs/n50-hypothesis.md)."""
import numpy as np
import pytest

from conftest import STATIONARY, flow
from granslepc.checks import sampled_derivatives as sd
from granslepc.physics import linearization as lin, model
from granslepc.stability.problem import StabilityProblem


@pytest.mark.parametrize("real", [True, False])
def test_exact_derivatives_reproduce_the_package_coefficients(real):
    """With the derivatives from the ODE right-hand sides, every coefficient of L, M, NA, NB, Q, R equals
    lin.evaluate_operator's (which eliminates them symbolically) to 1e-10 of the matrix's largest entry, at the
    wall, in the layer, across the free surface and in the far field beyond the base flow's cut."""
    b = flow(*STATIONARY)
    problem = StabilityProblem(b, 0.4, real=real)
    z = np.array([0.0, 0.3, 2.0, 5.0, 8.0, 9.5, b.z_cut - 0.01, b.z_cut + 1.0, 30.0])
    values = sd.exact_derivatives(b, z, sd.required_derivatives(real))
    got = sd.evaluate(values, model.constitutive(b.material, values["nu0"]), problem._params(), real)
    want = lin.evaluate_operator(b.state(z), model.constitutive(b.material, b.state(z)[0]), problem._params(), real)
    assert set(got) == set(want) == {"L", "M", "NA", "NB", "Q", "R"}
    for name in want:
        np.testing.assert_allclose(got[name], want[name], rtol=0, atol=1e-10 * np.abs(want[name]).max(), err_msg=name)


def test_required_derivatives_are_first_and_second_only():
    """The linearised equations hold nu0', u0', u0'', T0', T0'' and nothing higher (no nu0'')."""
    assert sd.required_derivatives() == ("d1_T0", "d1_nu0", "d1_u0", "d2_T0", "d2_u0")


def test_exact_problem_has_the_package_wall_rows():
    """SampledProblem with exact derivatives has StabilityProblem's boundary rows (wall eq 4.4, far field 4.5)."""
    b = flow(*STATIONARY)
    problem = StabilityProblem(b, 0.4, farfield="paper")
    ours = sd.sampled_problem(b, 0.4, 24.0, derivatives="exact").boundary_rows()
    for mine, theirs in zip(ours, problem.boundary_rows(), strict=True):
        assert (mine.end, mine.equation) == (theirs.end, theirs.equation)
        np.testing.assert_allclose(mine.Q, theirs.Q, atol=1e-12 * max(1.0, np.abs(theirs.Q).max()))
        np.testing.assert_allclose(mine.R, theirs.R, atol=1e-12 * max(1.0, np.abs(theirs.R).max()))


# measured max relative error in z <= h (relative to max |exact| there), z_max = 3 h, z_h = min(h, z_max / 4):
# N 50: d1_T0 1.1e-4, d1_nu0 0.13, d1_u0 1.0e-2, d2_T0 1.5e-2, d2_u0 5.7; N 100: 9.5e-6, 9.1e-3, 1.1e-3,
# 2.3e-2, 1.3; N 200: 1.4e-7, 1.1e-4, 9.2e-6, 5.7e-4, 1.1e-2; N 300: 1.0e-9, 1.0e-6, 3.2e-8, 1.1e-5, 5.9e-4
AT_50 = {"d1_T0": 5e-5, "d1_nu0": 0.05, "d1_u0": 5e-3, "d2_T0": 5e-3, "d2_u0": 2.0}      # errors are above
AT_300 = {"d1_T0": 3e-9, "d1_nu0": 3e-6, "d1_u0": 1e-7, "d2_T0": 3e-5, "d2_u0": 2e-3}    # errors are below


def _dense_errors(b, N, z_max):
    names = sd.required_derivatives()
    disc = sd.paper_discretization(N, z_max, min(b.h, z_max / 4))
    got, exact = sd.sampled_derivatives(b, disc, names), sd.exact_derivatives(b, disc.z, names)
    dense = disc.z <= b.h
    return {n: np.abs(got[n] - exact[n])[dense].max() / np.abs(exact[n][dense]).max() for n in names}


def test_chebyshev_derivatives_converge_geometrically_in_the_layer():
    """h 8, nubar 0.23 on the paper-like domain z_max = 3 h: the differentiated samples converge to the exact
    derivatives in the layer z <= h, monotonically over N = 100, 200, 300 and by more than 1e3 from N 100 to
    300 (geometric: the profile is analytic, but its free surface at z ~ 8-11 needs many points); at the
    paper's N = 50 they are far off (nu0' by 13 %, u0'' by 570 %)."""
    b = flow(*STATIONARY)
    errors = {N: _dense_errors(b, N, 3 * b.h) for N in (50, 100, 200, 300)}
    for name in AT_50:
        assert errors[50][name] > AT_50[name], (name, errors[50][name])
        assert errors[300][name] < AT_300[name], (name, errors[300][name])
        assert errors[100][name] > errors[200][name] > errors[300][name], (name, [e[name] for e in errors.values()])
        assert errors[300][name] < 1e-3 * errors[100][name], (name, errors[100][name], errors[300][name])


def test_sampled_coefficients_converge_to_the_package_ones_in_the_layer():
    """The coefficients from differentiated samples (z_max = 3 h) against the package's in z <= h, relative to
    each matrix's largest entry there: L, NB, Q hold no base-flow derivative (exact); M, NA, R do, off by
    2.9e-3, 6.4e-2, 1.2e-2 at N = 50 and 1.2e-8, 6.8e-6, 3.3e-8 at N = 300."""
    b = flow(*STATIONARY)
    problem = StabilityProblem(b, 0.4)
    for N, bounds in ((50, {"M": 1e-3, "NA": 3e-2, "R": 5e-3}), (300, {"M": 3e-8, "NA": 2e-5, "R": 1e-7})):
        z, got = sd.sampled_coefficients(b, 0.4, 3 * b.h, N)
        want = lin.evaluate_operator(b.state(z), model.constitutive(b.material, b.state(z)[0]), problem._params())
        dense = z <= b.h
        error = {name: np.abs(got[name] - want[name])[dense].max() / np.abs(want[name][dense]).max() for name in want}
        assert error["L"] == error["NB"] == error["Q"] == 0.0, error
        for name, bound in bounds.items():
            assert (error[name] > bound) if N == 50 else (error[name] < bound), (N, name, error[name])


def test_sampled_density_gradient_oscillates_in_the_dilute_tail():
    """At N = 50 (z_max 3 h) the differentiated nu0 has Gibbs oscillations above the layer: nu0' alternates in
    sign node to node, +0.016 at z = 8.56 where the true nu0' is -7.7e-4 (nu0 1.3e-4), and keeps a size of
    3.3e-4 or more at z > 15 where nu0 < 1e-20: a locally inverted density gradient where there is no mass."""
    b = flow(*STATIONARY)
    disc = sd.paper_discretization(50, 3 * b.h, b.h * 0.75)
    got = sd.sampled_derivatives(b, disc, ("d1_nu0",))["d1_nu0"]
    tail = disc.z > b.h
    signs = np.sign(got[tail])
    assert np.all(signs[:-2] * signs[1:-1] < 0)
    assert got[tail].max() > 0.01
    assert np.abs(got[tail & (disc.z > 15)]).min() > 3e-4
    assert b.state(np.array([15.0]))[0][0] < 1e-20


@pytest.mark.slow
def test_verdict_h8_k04_paper_far_field():
    """The hypothesis at (h 8, nubar 0.23, k 0.4), paper far field (eq 4.5), z_max = 3 h: at N = 50 the
    sampled-derivative spectrum does have a real positive rightmost eigenvalue, 0.10764 (and 10 more real
    positive ones down to 0.0049), but none survives refinement: none has a real positive eigenvalue within
    10 % with the same eigenfunction at every one of N = 40, 60, 80, 100 (the least drift is 0.65). The exact
    derivatives on the same N = 50 grid give a real positive 0.08412 too, which does not survive either (stable
    at N = 60 and 100): N = 50 does not resolve this profile, whatever the derivatives."""
    b = flow(*STATIONARY)
    spectra = {d: {N: sd.sampled_problem(b, 0.4, 3 * b.h, N, derivatives=d) for N in (40, 50, 60, 80, 100)}
               for d in ("sampled", "exact")}
    for d, rightmost, count in (("sampled", 0.10764, 11), ("exact", 0.08412, 1)):
        pairs = {N: (*sd.eigenpairs(problem, vectors=True), problem.disc.z) for N, problem in spectra[d].items()}
        values, fields, z = pairs[50]
        assert abs(values[0] - rightmost) < 1e-4, (d, values[0])
        stationary = np.flatnonzero(np.isin(values, sd.real_positive(values)))
        assert stationary.size == count, (d, values[stationary])
        others = [p for N, p in pairs.items() if N != 50]
        persistence = [sd.persistence(values[i], fields[:, :, i], z, others) for i in stationary]
        assert not any(sd.survives(*p) for p in persistence), (d, persistence)
        assert min(drift for drift, _ in persistence) > 0.5, (d, persistence)
        if d == "exact":
            assert sd.real_positive(pairs[60][0]).size == sd.real_positive(pairs[100][0]).size == 0
