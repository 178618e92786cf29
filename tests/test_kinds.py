"""The kinds of modes mean the same everywhere: no isolated mode missed by the scout, images of the continuum
recognised by their walk into it, errors judged in absolute terms near sigma = 0, and growth rates (dispersion,
sweeps, critical) from physical modes only, with no NaN reaching an optimiser."""
import math
import types
import warnings

import numpy as np
import pytest

import granslepc
from conftest import synthetic_line
from granslepc import settings
from granslepc.flows import inverse
from granslepc.io import results
from granslepc.jobs import runner
from granslepc.numerics import eigensolvers
from granslepc.physics.model import Material
from granslepc.stability import continuum, levels, refinement, spectrum
from granslepc.stability.domain import Setup
from granslepc.stability.problem import StabilityProblem
from granslepc.studies import critical, dispersion, marginal_curve


def _level(sigmas, n):
    """A synthetic _Level: the same smooth eigenfunction for every eigenvalue, on n points."""
    z = np.linspace(0.0, 10.0, n)
    field = np.exp(-z)[None, :] * np.arange(1, 6)[:, None]
    return levels.Level(types.SimpleNamespace(z=z, n=n), list(sigmas), [field] * len(sigmas),
                           [0.0] * len(sigmas), [True] * len(sigmas), [])


def test_a_small_absolute_error_near_zero_is_physical():
    """Near sigma = 0 the target is sigma_tol max(|sigma|, 0.01) by default: an error of 5e-11 at sigma 0.002
    (2.5e-8 relative) is physical, and unresolved with a purely relative target (sigma_floor 0); an error of
    2e-10 at 0.003 exceeds the absolute target 1e-10 either way."""
    segment = np.array([-4.0 + 0j, 0j])
    fine, coarse = _level([0.002, 0.003], 400), _level([0.002 + 5e-11, 0.003 + 2e-10], 267)
    for s, e in zip(coarse.sigma, (5e-11, 2e-10)):   # off the segment by far more than ISOLATION times the error
        assert continuum.distance_to_continuum(s, segment) > 1e3 * e
    assert settings.DEFAULT.sigma_floor == settings.SIGMA_FLOOR == 0.01
    default = levels.classify(fine, coarse, segment, 1e-8, settings.SIGMA_FLOOR)
    relative = levels.classify(fine, coarse, segment, 1e-8, 0.0)
    assert [k for k, _ in default] == ["physical", "unresolved"]
    assert [k for k, _ in relative] == ["unresolved", "unresolved"]
    assert default[0][1] == pytest.approx(5e-11, rel=1e-3)


def test_a_walk_into_the_segment_is_told_from_a_converging_mode(monkeypatch):
    """refinement.walks on synthetic refinements: an image whose distance to the segment falls at each step (0.0819,
    0.0053, 0.0013: the issue's sequence) walks, with its (n, sigma) as evidence; a converging mode (errors
    1e-7, 1e-9, towards the segment) and an image that moves away again do not."""
    sequences = {0.0819: [0.0053, 0.00125], 0.05513: [0.05513 - 1e-7, 0.05513 - 1e-7 - 1e-9],
                 -0.3 + 0.09j: [-0.31 + 0.06j, -0.32 + 0.08j]}
    steps = {600: 0, 900: 1}

    def solve(setup, n, targets, per_target, options):
        found = {}
        for t, target in enumerate(targets):
            start = min(sequences, key=lambda s: min(abs(v - target) for v in [s] + sequences[s][:steps[n]]))
            found[t] = complex(sequences[start][steps[n]])
        return types.SimpleNamespace(by_target=found)

    monkeypatch.setattr(refinement, "solve_level", solve)
    fine = _level(list(sequences), 400)
    walks = refinement.walks(None, fine, [0, 1, 2], np.array([-4.0 + 0j, 0j]), {})
    assert list(walks) == [0]
    assert [n for n, _ in walks[0]] == [400, 600, 900]
    assert [s.real for _, s in walks[0]] == pytest.approx([0.0819, 0.0053, 0.00125])


@pytest.mark.slow
def test_both_real_unstable_modes_of_a_dense_flow_are_found_and_physical(is_real):
    """h 12.8, nubar 0.224, k 0.27 (issue 21): the stationary mode ~0.05513 and a second real unstable mode
    ~0.01499, which the scout at n 100 misses (its candidates near 0.05 both refine to the first) and the
    raised scout finds; both resolved to the absolute-or-relative target."""
    flow = inverse.solve(Material(), 12.8, 0.224)
    s = spectrum.compute(StabilityProblem(flow, 0.27, real=is_real))
    assert s.info["scout_n"][:2] == [100, 150]
    for value in (0.05513, 0.01499):
        m = min(s.modes, key=lambda m: abs(m.sigma - value))
        assert abs(m.sigma - value) < 1e-5 and abs(m.sigma.imag) < 1e-9, (value, m.sigma)
        assert m.physical and m.error <= settings.SIGMA_TOL * max(abs(m.sigma), settings.SIGMA_FLOOR), m
    assert [m.sigma.real > 0 for m in s.modes[:2]] == [True, True]


@pytest.mark.slow
def test_an_image_of_the_continuum_walks_into_it(is_real):
    """h 8.5, nubar 0.3, k 0.35: no unstable mode, every reported one physical (the Malik grid left
    -1.9406 + 0.0196i unresolved); the candidate nearest 0 (within 0.02 of it: where the images lie depends on
    the grid, -0.0163 + 0.0045i at n 400 on the adapted one, -0.0014 + 0.0010i on the Malik one) is an image of
    the continuum's accumulation at 0: kind continuum, its distance to the segment falling at each of the three
    resolutions of its evidence, by WALK in all."""
    flow = inverse.solve(Material(), 8.5, 0.3)
    problem = StabilityProblem(flow, 0.35, real=is_real)
    s = spectrum.compute(problem)
    assert all(m.physical and m.sigma.real < 0 for m in s.modes), [(m.sigma, m.kind) for m in s.modes]
    image = min(s.rejected + s.modes, key=lambda m: abs(m.sigma))
    assert abs(image.sigma) < 0.02 and image.kind == "continuum", image
    ns = [n for n, _ in image.evidence]
    gaps = [continuum.distance_to_continuum(v, s.continuum) for _, v in image.evidence]
    assert len(ns) == 3 and ns == sorted(ns) and ns[0] == image.n
    assert gaps[2] < gaps[1] < gaps[0] and gaps[2] <= refinement.WALK * gaps[0], gaps


@pytest.mark.slow
def test_unwalked_spurious_candidates_leave_the_modes_unchanged(is_real, monkeypatch):
    """h 12.8, nubar 0.2288, k 0.625, n 300 (~15 s): spurious candidates right of the modes, walked, turn out
    images of the continuum; walk_spurious=False (dispersion.modes_at) leaves them spurious, unwalked, with
    fewer shift-and-invert solves (each is solved once more, as a suspect, and its distance to the continuum falls
    by WALK there: dropped) and the same modes (values, errors, kinds) and other rejections."""
    problem = StabilityProblem(inverse.solve(Material(), 12.8, 0.2288), 0.625, real=is_real)
    solve, runs = eigensolvers.solve_sparse, []

    def counted(*args, **kwargs):
        runs[-1] += 1
        return solve(*args, **kwargs)
    monkeypatch.setattr(eigensolvers, "solve_sparse", counted)
    results = []
    for walk in (True, False):
        runs.append(0)
        results.append(spectrum.compute(problem, 4, settings.Settings(n=300, sigma_tol=1e-4), walk_spurious=walk))
    walked, unwalked = results
    assert [(m.sigma, m.error, m.kind) for m in walked.modes] == [(m.sigma, m.error, m.kind) for m in unwalked.modes]
    changed = [(a.sigma, b.kind, b.evidence) for a, b in zip(walked.rejected, unwalked.rejected)
               if (a.kind, len(a.evidence)) != (b.kind, len(b.evidence))]
    assert [r.sigma for r in walked.rejected] == [r.sigma for r in unwalked.rejected]
    assert changed and all(kind == "spurious" and not evidence for _, kind, evidence in changed)
    assert all(m.kind == "continuum" and len(m.evidence) == 3 for m in walked.rejected if m.sigma in
               [c[0] for c in changed])
    assert runs[1] <= runs[0] - len(changed)   # a walk costs two refinements, a suspect one


def _mode(sigma, kind, error=1e-12, n=400, limit=""):
    return spectrum.Mode(complex(sigma), error, 1e-9, kind, None, n, limit=limit)


def _fake_relation(monkeypatch, unresolved_at=0.3):
    """spectrum.compute replaced by a synthetic relation: a physical mode with growth 0.02 - (log k - log 0.2)^2
    and, at k = unresolved_at, an unresolved mode far right of it (growth 0.5, error 2e-3 at n 3038, stalled); no
    physical mode at all for k > 0.6 (there the unresolved mode stopped at the bound)."""
    def compute(k, nev=2, *_, **__):
        modes = [] if k > 0.6 else [_mode(0.02 - math.log(k / 0.2) ** 2 + 0.05j, "physical")]
        if abs(k - unresolved_at) < 1e-12 or k > 0.6:
            modes.insert(0, _mode(0.5, "unresolved", 2e-3, 3038, "bound" if k > 0.6 else "stalled"))
        return types.SimpleNamespace(modes=modes)
    monkeypatch.setattr(spectrum, "compute", compute)
    monkeypatch.setattr(dispersion.Problem, "at", lambda self, flow, k: k)


def test_growth_rates_and_the_sweep_status_ignore_unresolved_modes(monkeypatch):
    """A relation whose leading mode is unresolved at k 0.3 (and the only one beyond k 0.6): the most
    dangerous mode is the physical maximum (k 0.2, growth 0.02), never the unresolved 0.5; the sweep record is
    'not converged' with a message naming each unresolved mode and why; no RuntimeWarning on the way."""
    _fake_relation(monkeypatch)
    ks = [0.1, 0.15, 0.2, 0.3, 0.7]
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        d = dispersion.compute(None, ks, nev=2)
    best = d.most_dangerous
    assert best["kind"] == "physical" and best["re"] == pytest.approx(0.02, abs=1e-7)
    assert best["k"] == pytest.approx(0.2, rel=1e-3)
    assert dispersion.unresolved(d) == ("k = 0.3: leading mode unresolved, error 2.0e-03 at n 3038 (stalled); "
                                        "k = 0.7: leading mode unresolved, error 2.0e-03 at n 3038 (bound)")

    job = types.SimpleNamespace(kx=None, k=ks, nev=2, problem=dispersion.Problem(), settings=settings.DEFAULT)
    task = types.SimpleNamespace(index=0, kind="flow", params={"h": 10.0, "nubar": 0.2})
    monkeypatch.setattr(runner, "_flow_of", lambda job, task: types.SimpleNamespace(summary=lambda: {}))
    record = runner.execute(job, task, None)
    assert record["status"] == "not converged" and record["message"] == dispersion.unresolved(d)
    assert record["most_dangerous"]["re"] == pytest.approx(0.02, abs=1e-7)


def test_no_physical_mode_anywhere_gives_no_growth_rate(monkeypatch):
    """Only unresolved modes: no most dangerous mode (kind none, NaN growth), not the unresolved value."""
    _fake_relation(monkeypatch)
    d = dispersion.compute(None, [0.7, 0.8, 0.9], nev=1)
    assert d.most_dangerous["kind"] == "none" and math.isnan(d.most_dangerous["re"])


def test_maximise_over_a_gap_without_physical_modes_sees_no_nan(monkeypatch):
    """Bounded Brent in log k over a range whose upper part (k > 0.6) has no physical mode: no RuntimeWarning
    (the objective is finite there), and the maximum found is the physical one at k 0.2."""
    _fake_relation(monkeypatch, unresolved_at=-1.0)
    known = {math.log(0.15): [_mode(0.0, "physical")]}
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        log_k, modes = dispersion.maximise(None, (math.log(0.1), math.log(0.9)), known, dispersion.Problem(), 1,
                                           1e-5)
    assert math.exp(log_k) == pytest.approx(0.2, rel=1e-3) and dispersion.leading(modes).physical


def test_critical_counts_margins_from_physical_modes_only(monkeypatch):
    """The root finding on a synthetic G(nubar) = 0.5 (nubar - 0.1), where no physical mode exists for nubar
    within 0.005 of 0.1 and at the scanned nubar near 0.21: the scanned flow without G is left out of the
    sign changes, the crossing is a jump with its reason (not a margin), and no RuntimeWarning."""
    def growth(nubar):
        return -math.inf if abs(nubar - 0.1) < 0.005 or abs(nubar - 0.21) < 0.01 else 0.5 * (nubar - 0.1)

    synthetic_line(monkeypatch, growth, local=False)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        c = critical.along_thickness(Material(), 10.0, n_scan=5)
    assert not c.marginal and c.verdict == "jump" and len(c.jumps) == 1
    assert abs(c.jumps[0]["nubar"] - 0.1) < 0.005 and "no physical mode" in c.jumps[0]["reason"]
    assert any(math.isinf(p.growth) for p in c.points)   # the scanned flow near 0.21, left out


def test_plot_draws_only_physical_values_on_the_curves(tmp_path, monkeypatch):
    """A sweep's dispersion figure: the curve through a flow's rightmost mode holds its physical values only;
    the unresolved one (k 0.3, Re 0.5) is a hollow marker apart; a spurious value is not drawn."""
    import xarray as xr

    from granslepc.io import plot
    ks = [0.1, 0.2, 0.3, 0.4]
    sigma = np.array([0.01, 0.02, 0.5, 0.7]) + 0.05j
    kind = np.array([spectrum.KINDS.index(k) for k in ("physical", "physical", "unresolved", "spurious")], np.int8)
    ds = xr.Dataset({"sigma": (("h", "nubar", "k", "mode"), sigma.reshape(1, 1, 4, 1)),
                     "kind": (("h", "nubar", "k", "mode"), kind.reshape(1, 1, 4, 1))},
                    coords={"h": [10.0], "nubar": [0.2], "k": ks},
                    attrs={"e": 0.6, "phi": 0.05, "gravity": 1.0, "dissipation": 1.0})
    path = tmp_path / "sweep.h5"
    ds.to_netcdf(path, engine="h5netcdf", invalid_netcdf=True)
    figures = []
    monkeypatch.setattr(plot, "_save", lambda fig, stem: figures.append(fig) or [stem])
    plot.plot_sweep(str(path), str(tmp_path / "fig"))
    re_ax = figures[0].axes[0]
    curves = [line for line in re_ax.lines if line.get_linestyle() == "-" and len(line.get_xdata()) == 4]
    apart = [line for line in re_ax.lines if line.get_linestyle() in ("None", "none")]
    assert len(curves) == 1
    np.testing.assert_array_equal(curves[0].get_ydata(), [0.01, 0.02, np.nan, np.nan])
    assert len(apart) == 1 and list(apart[0].get_xdata()) == [0.3] and list(apart[0].get_ydata()) == [0.5]
    assert apart[0].get_markerfacecolor() == "none"


def test_only_a_physical_mode_overtakes_a_margin(monkeypatch):
    """marginal_curve._overtaken (the follower's check for another unstable mode): an unstable but unresolved mode
    overtakes nothing; a physical one is reported with its k."""
    ks = np.array([0.1, 0.2, 0.3])
    for kinds, expected in ((["physical", "unresolved", "physical"], None), (["physical"] * 3, 0.2)):
        relation = types.SimpleNamespace(k=ks, sigma=np.array([[-0.1 + 0j], [0.05 + 0.01j], [-0.2 + 0j]]),
                                         kind=np.array(kinds, dtype=object)[:, None])
        monkeypatch.setattr(critical, "relation", lambda flow, problem, nev, settings, comm, **options: relation)
        found = marginal_curve._overtaken(types.SimpleNamespace(h=10.0, nubar=0.1), dispersion.Problem(),
                                          settings.DEFAULT, None)
        assert (found and found["k"]) == expected


def test_a_pending_mode_whose_error_rises_to_its_distance_has_stalled_and_is_kept():
    """refinement.probed, as grown judges a suspect: a pending mode (-1 + 0.1i, error 0.008: isolated from the
    real segment within ten times its error) whose counterpart at the raised n is -1 + 0.09i (error 0.01: no
    longer isolated, but not walking into the segment) has stalled; one at -1 + 0.07i walks (its distance fell
    by more than WALK) and is dropped; one at -1 + 0.098i has improved."""
    segment = np.array([-6.0 + 0j, 0j])
    fine = _level([-1 + 0.1j], 300)
    kinds = [("unresolved", 0.008)]
    verdicts = {s: refinement.probed(_level([s], 450), fine, [0], kinds, segment, 1e-8, 0.0)[0]
                for s in (-1 + 0.09j, -1 + 0.07j, -1 + 0.098j)}
    assert verdicts == {-1 + 0.09j: "stalled", -1 + 0.07j: "spurious", -1 + 0.098j: "improved"}, verdicts


def test_an_unresolved_modes_limit_says_whether_raising_n_lowers_its_error():
    """refinement.limit and steps over a synthetic history at n 400, 600, 900 (the mode at -1 + 0.1i at n 1350,
    its value at each level the error above it away; another mode's entry at -2 + 0.5i beside it): errors 1e-3,
    1e-5, 8e-6 and 7e-6 at n 1350 failed to halve at two successive steps ('stalled'); 1e-3, 1e-4, 1e-5, 1e-6 still
    fall ('bound'); one failed step and the probe's failure make two; a physical mode has no limit. steps lists
    the mode's own errors only."""
    sigma, other = -1 + 0.1j, -2 + 0.5j

    def history(*errors):
        """[(value, error)] at each lower level for the errors at n 400 ... and at the final n: each value lies
        the error of the level above it from that level's value."""
        values = [sigma]
        for e in reversed(errors[1:]):
            values.insert(0, values[0] + e * 1j)
        return [[(v, e), (other, 1e-9)] for v, e in zip(values[:-1], errors[:-1])]

    stalled = history(1e-3, 1e-5, 8e-6, 7e-6)
    assert refinement.limit(sigma, ("unresolved", 7e-6), stalled, False) == "stalled"
    assert refinement.limit(sigma, ("unresolved", 1e-6), history(1e-3, 1e-4, 1e-5, 1e-6), False) == "bound"
    assert refinement.limit(sigma, ("unresolved", 7e-6), history(1e-3, 1e-4, 8e-6, 7e-6), False) == "bound"
    assert refinement.limit(sigma, ("unresolved", 7e-6), history(1e-3, 1e-4, 8e-6, 7e-6), True) == "stalled"
    assert refinement.limit(sigma, ("physical", 1e-12), stalled, False) == ""
    assert refinement.steps(sigma, 7e-6, stalled, [400, 600, 900, 1350]) == [(400, 1e-3), (600, 1e-5),
                                                                             (900, 8e-6), (1350, 7e-6)]
    assert refinement.steps(sigma, 7e-6, [[(other, 1e-9)]], [400, 600]) == [(600, 7e-6)]


def test_a_mode_unresolved_at_the_bound_says_so_with_its_errors(tmp_path):
    """h 12.8, nubar 0.25, k 0.3 with n_max 600: both modes converge (errors 4.5e-7 at n 400, 1.9e-8 at 600 for
    the real one) but not to sigma_tol 1e-8 max(|sigma|, 0.01): unresolved, limit 'bound', steps the errors at
    n 400 and 600 (the last the reported error), in the JSON summary and the spectrum file (a CF flag) too."""
    problem = StabilityProblem(inverse.solve(Material(), 12.8, 0.25), 0.3)
    s = spectrum.compute(problem, 2, settings.Settings(n_max=600))
    for m in s.modes:
        assert m.kind == "unresolved" and m.limit == "bound", m
        assert [n for n, _ in m.steps] == [400, 600] and m.steps[-1][1] == m.error and m.steps[0][1] > 10 * m.error
    assert s.summary()["eigenvalues"][0]["limit"] == "bound"
    path = str(tmp_path / "spectrum.h5")
    results.write_spectrum(path, s, {})
    ds = granslepc.open_dataset(path)
    meanings = ds["limit"].attrs["flag_meanings"].split()
    assert [meanings[v] for v in ds["limit"].values] == ["bound", "bound"] and list(ds["n"].values) == [600, 600]


@pytest.mark.slow
def test_an_ill_conditioned_mode_whose_error_stops_falling_is_unresolved_and_stalled():
    """h 21, nubar 0.25, k 1, sigma_tol 1e-6 (the stationary-boundary sweep's one `not converged` flow): the
    leading eigenvalue near -2.5573 + 0.093i converges to n 2025 (error below 1e-5) and then jumps (3.2e-4 at
    n 3038): unresolved, limit 'stalled', its steps showing both; the isolated mode behind it is physical."""
    problem = StabilityProblem(inverse.solve(Material(), 21.0, 0.25), 1.0)
    lead, second = spectrum.compute(problem, 2, settings.Settings(sigma_tol=1e-6)).modes
    assert abs(lead.sigma - (-2.5573 + 0.0935j)) < 1e-3 and lead.kind == "unresolved", lead
    assert lead.limit == "stalled", (lead.limit, lead.steps)
    errors = [e for _, e in lead.steps]
    assert min(errors) < 1e-5 and errors[-1] > 10 * min(errors) and errors[-1] == lead.error, lead.steps
    assert second.physical and second.limit == "", second


def test_an_image_that_takes_a_walked_images_place_is_not_reported():
    """h 10, nubar 0.3, k 0.01585, nev 2, sigma_tol 1e-6 (the stationary-boundary sweep's h 10 rows, issue 21): at
    n 600 the second reported place is an image of the continuum (-0.0232 + 0.0064i) and, once it has gone, a
    second one (-0.0717 + 0.0191i, Im 0.0191, 0.0139 at n 600, 900), which was reported `unresolved` (error 8e-3)
    and left the flow `not converged`. Now it is rejected as continuum (walked, or, followed to n 900 since
    refinement.STALLED_FROM, no longer isolated from the segment by its error), and the second mode is the
    isolated one beyond the images, physical."""
    problem = StabilityProblem(inverse.solve(Material(), 10.0, 0.3), 0.01585)
    s = spectrum.compute(problem, 2, settings.Settings(sigma_tol=1e-6))
    assert [m.physical for m in s.modes] == [True, True], [(m.sigma, m.kind, m.error) for m in s.modes]
    assert abs(s.modes[1].sigma - (-0.0871 + 0.5534j)) < 1e-3, s.modes
    images = [m for m in s.rejected if m.kind == "continuum" and -0.08 < m.sigma.real < -0.07]
    assert len(images) == 1 and images[0].sigma.imag < 0.015, s.rejected
    gap = continuum.distance_to_continuum(images[0].sigma, s.continuum)
    assert images[0].evidence or gap <= continuum.ISOLATION * images[0].error, images[0]


@pytest.mark.slow
def test_a_mode_that_stalls_twice_at_small_n_is_followed_until_it_converges():
    """h 30, nubar 0.3, k 0.1585 continued from k 0.1 (the stationary-boundary sweep): the leading mode's error
    stalls twice up to n 900 (3.7e-3 there), where it was given up and left the flow `not converged`; below
    refinement.STALLED_FROM it is followed, and it converges to the mode that the scouted run finds, physical
    (to their errors); a crowd's shadow at h 30, nubar 0.15, k 1 (-2.2239 + 0.0382i, stalled at n 600) followed
    the same way is not reported."""
    problem = StabilityProblem(inverse.solve(Material(), 30.0, 0.3), 0.1585)
    tol = settings.Settings(sigma_tol=1e-6)
    continued = spectrum.compute(problem, 1, tol, near=[-0.1180886 + 0.1197226j], rescout=True,
                                 walk_spurious=False).modes[0]
    scouted = spectrum.compute(problem, 1, tol).modes[0]
    assert continued.physical and scouted.physical, (continued, scouted)
    assert abs(continued.sigma - scouted.sigma) <= 2 * max(continued.error, scouted.error), (continued, scouted)
    assert continued.n > 900, continued
    dense = StabilityProblem(inverse.solve(Material(), 30.0, 0.15), 1.0)
    modes = spectrum.compute(dense, 2, tol, near=[-0.7267 + 0.2284j, -1.1546 - 0.3627j], rescout=True,
                             walk_spurious=False).modes
    assert [m.physical for m in modes] == [True, True], modes
    assert all(abs(m.sigma - (-2.2239 + 0.0382j)) > 0.05 for m in modes), modes


@pytest.mark.slow
def test_a_mode_whose_error_rises_once_is_followed_until_it_converges():
    """h 10, nubar 0.4, k 0.2512, sigma_tol 1e-6 (the stationary-boundary sweep, issue 21): the leading mode's
    error does not halve from n 400 to 600 (pre-asymptotic) and falls 17-fold from 600 to 900; it is followed
    there and is physical, equal to a run that starts at n 900."""
    problem = StabilityProblem(inverse.solve(Material(), 10.0, 0.4), 0.2512)
    s = spectrum.compute(problem, 2, settings.Settings(sigma_tol=1e-6))
    lead = s.modes[0]
    assert lead.physical and lead.n >= 900, (lead.sigma, lead.kind, lead.error, lead.n)
    start = spectrum.compute(problem, 1, settings.Settings(sigma_tol=1e-6, n=900), near=[lead.sigma]).modes[0]
    assert start.physical and abs(lead.sigma - start.sigma) <= 2 * max(lead.error, start.error), (lead, start)


@pytest.mark.slow
def test_a_thick_dense_flows_rightmost_modes_are_found_where_n_400_does_not_resolve_them():
    """h 21, nubar 0.35, k 0.1585 (issue 21 item 3): at n 400 every candidate's eigenfunction disagrees with
    n 267's, so the finder reported only a mode far left (-2.030 + 1.854i) or none; the spurious candidates
    right of the modes that lie well off the continuum are followed in n, and the two rightmost modes are
    physical, the same that a run starting at n 2025 finds and mdcheb's refinement of them (to their errors). The
    first, -0.09395 + 0.18566i, only the mdcheb scout holds (2026-12-25; the FD scout's rightmost was the second,
    -0.18607 + 0.14093i)."""
    problem = StabilityProblem(inverse.solve(Material(), 21.0, 0.35), 0.1585)
    s = spectrum.compute(problem, 2, settings.Settings(sigma_tol=1e-6))
    start = spectrum.compute(problem, 2, settings.Settings(sigma_tol=1e-6, n=2025))
    cheb = spectrum.compute(problem, 2, settings.Settings(method="mdcheb", n=400, sigma_tol=1e-6),
                            near=[m.sigma for m in s.modes])
    assert [m.physical for m in s.modes] == [True, True] == [m.physical for m in start.modes] == \
        [m.physical for m in cheb.modes], (s.modes, start.modes, cheb.modes)
    for a, b, c in zip(s.modes, start.modes, cheb.modes):
        assert abs(a.sigma - b.sigma) <= 2 * max(a.error, b.error) + 1e-10, (a.sigma, b.sigma)
        assert abs(a.sigma - c.sigma) <= 2 * max(a.error, c.error) + 1e-10, (a.sigma, c.sigma)
    assert -0.1 < s.modes[0].sigma.real < -0.09 and -0.2 < s.modes[1].sigma.real < -0.17, s.modes


@pytest.mark.slow
def test_a_thick_flows_long_wave_mode_that_the_fd_scout_does_not_hold_is_found():
    """h 30, nubar 0.25, k 0.0579 (issue 21 item 3): the second mode -0.04403 + 0.18776i has no eigenvalue of the
    FD scout near it at n 100 to 225 (nearest -0.075 + 1.161i at 225: its points thin out over the dilute layer
    up to z_max 259); the mdcheb scout holds it from n 160 on, and the finder reports it, physical, equal to
    mdcheb's refinement of it (the second discretization) to their errors (mdcheb's: 1.8e-7)."""
    problem = StabilityProblem(inverse.solve(Material(), 30.0, 0.25), 0.0579)
    s = spectrum.compute(problem, 2, settings.Settings(sigma_tol=1e-6))
    assert [m.physical for m in s.modes] == [True, True], s.modes
    second = s.modes[1]
    cheb = spectrum.compute(problem, 1, settings.Settings(method="mdcheb", n=400, sigma_tol=1e-6),
                            near=[second.sigma]).modes[0]
    assert cheb.physical and abs(second.sigma - cheb.sigma) <= 2 * max(second.error, cheb.error), (second, cheb)
    assert abs(second.sigma - (-0.04403 + 0.18776j)) < 1e-4 and -0.004 < s.modes[0].sigma.real < -0.003, s.modes


@pytest.mark.slow
def test_a_raised_scouts_candidate_that_n_400_does_not_hold_is_looked_for_again():
    """h 21, nubar 0.40, k 0.01 (the stationary boundary's maximum there): the candidates -0.0224 + 0.0257i and
    -0.0328 + 0.4046i come from the raised scout (mdcheb, n 150); n 400 holds nothing near them (the nearest
    eigenvalues, -0.0175 + 0.0038i and -0.0458 + 0.1970i, lie far nearer the continuum), n 600 does. The raised scout's
    candidates were not among those looked for again (refinement.lost saw the first scout's only), and the finder
    reported -2.3919 + 3.8208i as the rightmost mode; then the second one was missed, because the first scout's
    images that the raised one no longer holds (0.0091 + 0.6423i, 7e-4, 1e-4 at mdcheb n 122) took the lost
    candidates' places. Now both modes are found, physical, and mdcheb aimed at each (n 600 to 900) agrees to
    the errors (measured 1.0e-9 for the first at n 900)."""
    problem = StabilityProblem(inverse.solve(Material(), 21.0, 0.40), 0.01)
    modes = spectrum.compute(problem, 2, settings.Settings(sigma_tol=1e-6)).modes
    for mode, expected in zip(modes, (-0.02142 + 0.02924j, -0.03316 + 0.40392j)):
        aimed = spectrum.compute(problem, 1, settings.Settings(method="mdcheb", n=600, n_max=900, sigma_tol=1e-6),
                                 near=[mode.sigma]).modes[0]
        assert mode.physical and aimed.physical, (mode, aimed)
        assert abs(mode.sigma - aimed.sigma) <= 2 * max(mode.error, aimed.error) + 1e-10, (mode.sigma, aimed.sigma)
        assert abs(mode.sigma - expected) < 1e-4, mode


@pytest.mark.slow
def test_a_scout_candidate_that_n_400_does_not_hold_is_looked_for_again():
    """h 30, nubar 0.24683, k 0.059011 (figure 4's dense margin at h 30, issue 21 item 6): the scout's candidate
    -0.0096 + 0.0695i has no eigenvalue near it at n 400 (its refinement falls into the continuum, -0.0162 +
    0.0160i), and the finder reported -0.3256 + 0.0742i as the rightmost mode; looked for again at n 600 it is
    found and followed: the flow is unstable, the same mode as a run starting at n 2025 finds (to the errors)."""
    problem = StabilityProblem(inverse.solve(Material(), 30.0, 0.24683), 0.059011)
    s = spectrum.compute(problem, 2, settings.Settings(sigma_tol=1e-6))
    start = spectrum.compute(problem, 2, settings.Settings(sigma_tol=1e-6, n=2025))
    lead, other = s.modes[0], start.modes[0]
    assert lead.physical and other.physical, (s.modes, start.modes)
    assert abs(lead.sigma - other.sigma) <= 2 * max(lead.error, other.error) + 1e-10, (lead.sigma, other.sigma)
    assert lead.sigma.real > 100 * lead.error and abs(lead.sigma.imag - 0.098) < 0.002, lead


@pytest.mark.slow
def test_a_near_point_that_no_first_resolution_holds_keeps_its_tries_when_nothing_else_is_pending():
    """h 30, nubar 0.3, k 0.0603 (the stationary boundary's maximum there): aimed at from n 400 (spectrum --near),
    the mode -0.0176 + 0.1812i has no eigenvalue near it at n 400 or 600 (their nearest, -0.0506 + 0.0738i and
    -0.0378 + 0.0526i, fall into the continuum), so it is lost (refinement.lost); with nothing else pending the
    search stopped after one of its refinement.LOST_LEVELS tries and reported nothing. Now n 900 finds it and
    the finder follows it: physical, the mode of the run from the scout (to their errors)."""
    problem = StabilityProblem(inverse.solve(Material(), 30.0, 0.3), 0.0603)
    tol = settings.Settings(sigma_tol=2e-6)
    near = spectrum.compute(problem, 1, tol, near=[-0.017606 + 0.181243j])
    scouted = spectrum.compute(problem, 1, tol)
    assert near.info["n_levels"][:3] == [400, 600, 900], near.info
    a, b = near.modes[0], scouted.modes[0]
    assert a.physical and b.physical and abs(a.sigma - b.sigma) <= 2 * max(a.error, b.error) + 1e-10, (a, b)
    assert abs(a.sigma - (-0.017606 + 0.181243j)) < 1e-5, a


def test_the_default_bound_is_passed_only_where_the_errors_rate_predicts_the_target():
    """refinement.bound (issue 21 item 5): with the default n_max a pending mode whose error fell by its observed
    rate reaches past N_MAX (to Settings.reach) when two more steps at that rate meet its target (h 16, nubar 0.4,
    k 0.02, sigma_tol 1e-6, on the grid before its cores' floor scaled with z_h: 7.6e-8 at n 4557 against a target
    6.3e-8, physical at 6836); not when the rate is too slow, when one mode would not make it, or with an explicit
    n_max."""
    sigma = -0.0173 + 0.0607j
    fine = types.SimpleNamespace(sigma=[sigma, -0.0547 + 0.4769j])
    tol = settings.Settings(sigma_tol=1e-6)
    target = 1e-6 * abs(sigma)
    history = [[(sigma, 4 * target), (-0.0547 + 0.4769j, 1.0)]]
    fast = {0: ("unresolved", 1.2 * target), 1: ("unresolved", 0.1)}
    assert refinement.bound(tol, fine, [0], fast, history) == tol.reach == settings.N_REACH
    assert refinement.bound(tol, fine, [0, 1], fast, history) == tol.top        # the second would not make it
    slow = {0: ("unresolved", 3 * target)}                                     # rate 1.33: stalled
    assert refinement.bound(tol, fine, [0], slow, history) == tol.top
    explicit = settings.Settings(sigma_tol=1e-6, n_max=4557)
    assert refinement.bound(explicit, fine, [0], fast, history) == explicit.reach == 4557
    assert refinement.bound(tol, fine, [0], fast, []) == tol.top                 # no rate yet at the first level


def test_a_value_that_moves_with_the_target_is_no_eigenvalue(monkeypatch):
    """refinement.moves_with_target on a synthetic pencil with one eigenvalue, -2.0023 + 0.1349i, and a region
    where the shift-and-invert returns the target itself (displaced by 1e-5: the rounding-singular crowd): the
    eigenvalue is found again from the second target, the value in the region is not, with [(n, sigma),
    (n, found)] as evidence; a target that converges to nothing is no evidence."""
    eigenvalue = -2.0023 + 0.1349j

    def solve(setup, n, targets, per_target, options):
        found = {t: eigenvalue if abs(target - eigenvalue) < 0.05 else target + 1e-5 for t, target in
                 enumerate(targets) if abs(target + 5) > 1}
        return types.SimpleNamespace(by_target=found)

    monkeypatch.setattr(refinement, "solve_level", solve)
    fine = _level([eigenvalue, -2.2354 + 0.0421j, -5.1 + 0.1j], 400)
    moved = refinement.moves_with_target(None, fine, [0, 1, 2], {})
    assert list(moved) == [1]
    (n0, s0), (n1, s1) = moved[1]
    assert n0 == n1 == 400 and s0 == fine.sigma[1]
    assert abs(s1 - s0) == pytest.approx(refinement.SHIFT_TEST * abs(s0), rel=1e-2)


@pytest.mark.slow
def test_a_dense_flow_at_k_1_reports_its_isolated_modes_not_the_crowds_shadows(is_real):
    """h 8.5, nubar 0.4, k 1, sigma_tol 1e-6 (issue 21 items 3, 6; ~20 s): the FD value -2.2354 + 0.0421i, where
    the pencil is singular to rounding (inside the continuum's crowd of images), followed the target of each
    refinement and was reported second, unresolved, its error stalled at ~2.4e-4 (the real build; the complex
    one meets such a value at -2.2185 + 0.0325i); it moves with the target (spurious, with the shift test as its
    evidence), and the two reported modes are physical and agree with the dense Chebyshev collocation on
    subdomains ('mdcheb', an independent discretization) to 1e-6 relative; mdcheb's value near the shadow moves
    with its target too (the crowd's shadow, in both discretizations)."""
    problem = StabilityProblem(inverse.solve(Material(), 8.5, 0.40), 1.0, real=is_real)
    s = spectrum.compute(problem, 2, settings.Settings(sigma_tol=1e-6))
    assert [m.kind for m in s.modes] == ["physical", "physical"], [(m.sigma, m.kind, m.error) for m in s.modes]
    shadows = [m for m in s.rejected if m.kind == "spurious" and len(m.evidence) == 2]   # the shift test's
    assert all(abs(m.evidence[1][1] - m.sigma) > refinement.FOLLOWS * refinement.SHIFT_TEST * abs(m.sigma)
               and m.evidence[0] == (m.n, m.sigma) for m in shadows), shadows
    shadow = max(shadows, key=lambda m: m.sigma.real)   # where it lies depends on the targets and the build
    assert s.modes[1].sigma.real < shadow.sigma.real < -2.1 and 0 < shadow.sigma.imag < 0.06, shadow   # reported
    md = spectrum.compute(problem, 2, settings.Settings(method="mdcheb", sigma_tol=1e-6),
                          near=[m.sigma for m in s.modes])
    assert all(m.physical for m in md.modes)
    for m in s.modes:
        other = min(md.modes, key=lambda o: abs(o.sigma - m.sigma))
        assert abs(other.sigma - m.sigma) < 1e-6 * abs(m.sigma), (m.sigma, other.sigma)
    setup = Setup.of(problem, "mdcheb", 8, None, None)   # its pencil is singular to rounding there too
    level = levels.solve_level(setup, 400, [shadow.sigma], 1, {})
    assert abs(level.sigma[0] - shadow.sigma) < 2e-3 and list(refinement.moves_with_target(setup, level, [0], {}))
