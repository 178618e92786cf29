"""Marginal points along a thickness, against the paper's statements (section 5.1) and checked independently:
the growth rate max_k Re sigma, computed afresh on either side of the reported root, changes sign there."""
import json
import math

import pytest

from conftest import drifting_line, synthetic_line
from granslepc.cli import commands
from granslepc.flows import guesses, inverse
from granslepc.physics.model import Material
from granslepc.settings import Settings
from granslepc.studies import critical, dispersion, jump, marginal_curve
from granslepc.studies.margin import STATIONARY

SETTINGS = Settings(n=300, sigma_tol=1e-4)   # relative to max(|sigma|, 0.01): 1e-6 absolute at least


@pytest.fixture(scope="module")
def thickness_12_8(is_real):
    return critical.along_thickness(Material(), 12.8, dispersion.Problem(real=is_real), n_scan=2,
                                    window=(0.06, 0.12), settings=SETTINGS)


@pytest.mark.slow
def test_marginal_point_at_h_12_8_lies_between_the_paper_points_a_and_b(thickness_12_8):
    """The paper (figures 4 and 5): at h 12.8, nubar 0.08 (A) is stable and 0.13 (B) unstable."""
    c = thickness_12_8
    assert c.verdict == "marginal" and len(c.marginal) == 1
    m = c.marginal[0]
    assert 0.08 < m.nubar < 0.13 and m.stable_side == "below"
    assert m.growth_below < 0 < m.growth_above   # reproduced by fresh spectra at nubar_c -+ 1e-3, k_c
    assert m.kind == "propagating" and m.sigma_im > 0.05
    assert m.lambda_c == pytest.approx(2 * math.pi / m.k_c, rel=1e-12)
    flow = inverse.solve(Material(), 12.8, m.nubar)
    assert flow.theta_deg == pytest.approx(m.theta_deg, abs=1e-3)


@pytest.mark.slow
def test_growth_rate_changes_sign_across_the_reported_root(thickness_12_8, is_real):
    m = thickness_12_8.marginal[0]
    signs = []
    for nubar in (m.nubar - 2e-3, m.nubar + 2e-3):
        flow = inverse.solve(Material(), 12.8, nubar)
        d = dispersion.compute(flow, [0.8 * m.k_c, m.k_c, 1.25 * m.k_c], nev=1,
                               problem=dispersion.Problem(real=is_real), settings=SETTINGS)
        signs.append(d.most_dangerous["re"])
    assert signs[0] < 0 < signs[1], signs
    # linear in nubar across the root: the root is where the interpolant vanishes, to the search's accuracy
    assert abs(m.nubar - (m.nubar - 2e-3 + 4e-3 * -signs[0] / (signs[1] - signs[0]))) < 2e-4


@pytest.mark.slow
def test_followed_marginal_curve_meets_the_search_and_an_independent_check(thickness_12_8, is_real):
    """marginal_curve.follow from the search's margin at h 12.8: back at h 12.8 it finds the same nubar, and at h 13.5
    its nubar is where independently computed dispersion relations change sign."""
    m = thickness_12_8.marginal[0]
    problem = dispersion.Problem(real=is_real)
    records = marginal_curve.follow(Material(), {"h": 12.8, "nubar": m.nubar, "k_c": m.k_c}, [12.8, 13.5], problem,
                                    nev=1, check=True, settings=SETTINGS)
    assert [r["h"] for r in records] == [12.8, 13.5] and not any("lost" in r for r in records)
    assert [r["overtaken"] for r in records] == [None, None]   # no other mode unstable at these margins
    assert records[0]["nubar"] == pytest.approx(m.nubar, abs=2 * critical.NUBAR_TOL)
    assert records[0]["k_c"] == pytest.approx(m.k_c, rel=1e-3)
    r = records[1]
    assert r["nubar"] < m.nubar and r["kind"] == "propagating"   # thicker flows go unstable at lower density
    signs = []
    for nubar in (r["nubar"] - 2e-3, r["nubar"] + 2e-3):
        flow = inverse.solve(Material(), 13.5, nubar)
        d = dispersion.compute(flow, [0.8 * r["k_c"], r["k_c"], 1.25 * r["k_c"]], nev=1, problem=problem,
                               settings=SETTINGS)
        signs.append(d.most_dangerous["re"])
    assert signs[0] < 0 < signs[1], signs
    assert abs(r["nubar"] - (r["nubar"] - 2e-3 + 4e-3 * -signs[0] / (signs[1] - signs[0]))) < 2e-4


@pytest.mark.slow
def test_a_longer_wave_is_unstable_at_the_followed_margin_of_h_30(is_real):
    """At h 30 the margin that the follower continues from h 27.5 (nubar 0.02494, k_c 0.0131: G = 0 there)
    is not the flow's margin: the check's scouted dispersion relation finds a longer wave unstable at that
    flow (the follower itself, started at nubar 0.0248, climbs to a maximum at k 0.0086 with G = +0.0026)."""
    flow = inverse.solve(Material(), 30.0, 0.02494)
    found = marginal_curve._overtaken(flow, dispersion.Problem(real=is_real), SETTINGS, None)
    assert found is not None and found["k"] < 0.012 and found["re"] > 1e-3, found


def _growth(h, nubar, k, problem):
    """max_k Re sigma near k (dispersion.climb from a fresh scout at k) of the flow of thickness h, mean
    density nubar."""
    flow = inverse.solve(Material(), h, nubar)
    modes = dispersion.modes_at(flow, k, problem, 1, settings=SETTINGS)
    found = dispersion.climb(flow, math.log(k), 0.05, {math.log(k): modes}, problem, 1, settings=SETTINGS)
    return found[1][0].sigma.real


@pytest.mark.slow
def test_the_nose_of_the_unstable_region_lies_between_h_8_375_and_8_5(is_real):
    """The paper: stable for every nubar below h 7. The corrected equations (docs/marginal-stability.md): the
    followed margins meet between h 8.4375 and 8.5; at h 8.5 the band nubar 0.206-0.237 is unstable, at
    h 8.375 the flow where the follower's secants found the largest growth rate is stable."""
    problem = dispersion.Problem(real=is_real)
    assert _growth(8.5, 0.22, 0.25, problem) > 1e-4
    assert _growth(8.375, 0.227, 0.25, problem) < -1e-4


@pytest.mark.slow
def test_without_dissipation_the_critical_wave_is_about_twenty_thicknesses(is_real):
    """The paper (figures 6, 12): with gamma = 0 in the perturbation energy balance lambda_c ~ 2 h. The
    corrected equations: at h 9 the margin (followed from an approximate start) has lambda_c ~ 21 h, and
    independently computed growth rates change sign across it."""
    problem = dispersion.Problem(real=is_real, dissipation=0.0)
    r, = marginal_curve.follow(Material(), {"h": 9.0, "nubar": 0.0712, "k_c": 0.0332}, [9.0], problem, nev=1,
                               settings=SETTINGS)
    assert 15 < r["lambda_c"] / 9.0 < 30 and r["kind"] == "propagating"
    below, above = (_growth(9.0, r["nubar"] + d, r["k_c"], problem) for d in (-2e-3, 2e-3))
    assert below < 0 < above, (below, above)


def test_bad_scan_is_refused():
    with pytest.raises(ValueError, match="n_scan must be an integer >= 2"):
        critical.along_thickness(Material(), 12.8, n_scan=1)


def test_domain_at_a_thickness_starts_at_its_most_dilute_flow():
    """Figure 2 / docs/inverse-map.md: at h 12.8 the flows reach nubar 0.003 (and above 0.3); at h 3 too
    (a flow of h 3, nubar 0.0025 exists: 18.255 deg, nu0(0) 0.0114; the guess table's domain starts at its
    resolution below that)."""
    assert critical.domain(Material(), 12.8, window=(0.0, 0.4)) == (pytest.approx(0.002, abs=0.0015), 0.4)
    lo, hi = critical.domain(Material(), 3.0, window=(0.0, 0.4))
    assert 0.001 < lo < 0.0025 and hi == 0.4
    assert inverse.solve(Material(), 3.0, 0.0025).theta_deg == pytest.approx(18.255, abs=1e-3)
    assert critical.domain(Material(), 3.0, window=(0.05, 0.3)) == (0.05, 0.3)


@pytest.mark.slow
def test_thin_flows_are_stable_over_their_whole_domain(is_real):
    """The paper: stable for every nubar when h < 7. At h 5, the growth rate is negative at every scanned
    flow, and its maximum over k sits at the long-wave end (decaying ever more slowly as k -> 0)."""
    c = critical.along_thickness(Material(), 5.0, dispersion.Problem(real=is_real), n_scan=4,
                                 window=(0.02, 0.4), settings=SETTINGS)
    assert c.verdict == "stable" and not c.marginal and len(c.points) == 4
    assert all(p.growth < 0 for p in c.points)


def test_a_smooth_crossing_is_marginal_and_a_jump_between_branches_is_not(monkeypatch):
    """The root finding on a synthetic G(nubar): a smooth zero at 0.1 (a marginal point, to NUBAR_TOL) and a
    jump from +0.01 to -0.5 at 0.3 (the rightmost mode changing branch: reported as a jump, not a root)."""
    def growth(nubar):
        return 0.5 * (nubar - 0.1) if nubar < 0.3 else -0.5

    synthetic_line(monkeypatch, growth)
    step = critical.REPRODUCE_STEP
    monkeypatch.setattr(critical, "reproduced", lambda material, h, nubar, flow, k, sigma, problem, nev, settings,
                        comm: (growth(nubar - step), growth(nubar + step)))
    c = critical.along_thickness(Material(), 10.0, n_scan=5)
    assert c.verdict == "marginal" and len(c.marginal) == 1 and len(c.jumps) == 1
    assert c.marginal[0].growth_below == pytest.approx(-0.5 * step, abs=1e-5)
    assert c.marginal[0].growth_above == pytest.approx(0.5 * step, abs=1e-5)
    assert c.marginal[0].nubar == pytest.approx(0.1, abs=critical.NUBAR_TOL)
    assert c.marginal[0].stable_side == "below" and c.marginal[0].kind == "propagating"
    assert c.jumps[0]["nubar"] == pytest.approx(0.3, abs=critical.NUBAR_TOL) and c.jumps[0]["above"] == -0.5


def test_the_margins_do_not_depend_on_the_order_in_which_the_sign_changes_are_settled(monkeypatch):
    """On a line whose k-maximisations drift from their starts (conftest.drifting_line), the two sign changes
    settled in either order (their estimated costs reversed) give the same margins, k_c included, and the same
    points: each root finder starts from the scanned flows and its own evaluations only, and the polish of k_c
    changes no scanned Point that the other sign change starts from."""
    drifting_line(monkeypatch)
    results = []
    for order in (1.0, -1.0):
        monkeypatch.setattr(critical, "_cost", lambda a, b, order=order: order * a.nubar)
        results.append(critical.along_thickness(Material(), 10.0, n_scan=5))
    first, second = results
    assert [m.nubar for m in first.marginal] == [pytest.approx(0.1, abs=critical.NUBAR_TOL),
                                                 pytest.approx(0.28, abs=critical.NUBAR_TOL)]
    assert [m.summary() for m in first.marginal] == [m.summary() for m in second.marginal]
    assert [(p.nubar, p.k, p.sigma) for p in first.points] == [(p.nubar, p.k, p.sigma) for p in second.points]
    assert [p.k for p in first.points if p.at_edge] == [0.2] * 4   # the scanned Points as scanned


def test_beside_a_flow_whose_maximum_is_at_the_end_of_the_k_range_the_root_finder_pays_no_whole_relation(
        monkeypatch):
    """A smooth zero of G at 0.1 whose stable side has its maximum at the end of the k range (k 0.02, as the
    dilute margins' long waves) and whose local k-maximisations end on their bounds: each evaluation of the root
    finder is rated at the k of its neighbour at the end (critical._edge, one continued spectrum, here G itself),
    flagged at the end, and no relation is computed beyond the scanned flows; the margin lies at the zero. Where no
    neighbour's maximum lies at an end, the evaluations take whole relations as before."""
    def growth(nubar):
        return 0.5 * (nubar - 0.1) + 3.0 * (nubar - 0.1) ** 2

    for stable_at_edge in (True, False):
        synthetic_line(monkeypatch, growth, local=False)
        relations, ends = [], []

        def scan(flow, problem, nev, settings, comm, at_edge=stable_at_edge):
            relations.append(flow.nubar)
            edge = at_edge and flow.nubar < 0.1
            return 0.02 if edge else 0.2, complex(growth(flow.nubar), 0.05), "physical", edge, []

        def edge(flow, start, problem, nev, settings, comm):
            ends.append((flow.nubar, start[0]))
            return start[0], complex(growth(flow.nubar), 0.05), "physical", []
        monkeypatch.setattr(critical, "_scan", scan)
        monkeypatch.setattr(critical, "_edge", edge)
        step = critical.REPRODUCE_STEP
        monkeypatch.setattr(critical, "reproduced", lambda *args: (growth(args[2] - step), growth(args[2] + step)))
        c = critical.along_thickness(Material(), 10.0, n_scan=5)
        assert len(c.marginal) == 1 and c.marginal[0].nubar == pytest.approx(0.1, abs=critical.NUBAR_TOL)
        evaluated = [p for p in c.points if p.nubar not in relations[:5]]   # the root finder's flows
        assert len(evaluated) >= 3
        if stable_at_edge:
            assert len(relations) == 5 and {nubar for nubar, _ in ends} == {p.nubar for p in evaluated}
            assert all(k == 0.02 for _, k in ends) and all(p.at_edge and p.k == 0.02 for p in evaluated)
        else:
            assert len(relations) == 5 + len(evaluated) and not ends


def test_where_the_searches_rise_to_their_bounds_above_the_long_wave_end_the_whole_relation_rates_the_flow(
        monkeypatch):
    """As at h 16 near the dilute margin (0.0604, k_c 0.071): below a smooth zero of G at 0.1 the relation's
    maximum lies at the long-wave end (k 0.02, Re sigma -0.001), above it at an interior k; the root finder's
    bounded k-searches from the unstable side's k end on their bounds with Re sigma just below the interior
    maximum. Where that is above the long-wave end's value the flow is rated by its whole relation (not at the
    end, which would put G at -0.001 on both sides of the zero: a jump), and the margin lies at the zero;
    where it is below, at the end (one continued spectrum)."""
    def interior(nubar):
        return 0.5 * (nubar - 0.1)

    synthetic_line(monkeypatch, interior)
    relations, ends = [], []

    def scan(flow, problem, nev, settings, comm):
        relations.append(flow.nubar)
        edge = interior(flow.nubar) < -0.001
        return (0.02, complex(-0.001, 0.01), "physical", True, []) if edge else \
            (0.2, complex(interior(flow.nubar), 0.05), "physical", False, [])

    def edge(flow, start, problem, nev, settings, comm):
        ends.append(flow.nubar)
        return start[0], complex(-0.001, 0.01), "physical", []
    monkeypatch.setattr(critical, "_scan", scan)
    monkeypatch.setattr(critical, "_edge", edge)
    monkeypatch.setattr(critical, "_local", lambda flow, start, problem, nev, settings, comm, xatol: (
        start[0] * math.exp(-critical.K_WINDOW), complex(interior(flow.nubar) - 1e-4, 0.05), "physical", [], False))
    step = critical.REPRODUCE_STEP
    monkeypatch.setattr(critical, "reproduced", lambda *args: (interior(args[2] - step), interior(args[2] + step)))
    c = critical.along_thickness(Material(), 10.0, n_scan=5)
    assert not c.jumps and len(c.marginal) == 1, (c.jumps, c.marginal)
    assert c.marginal[0].nubar == pytest.approx(0.1, abs=critical.NUBAR_TOL) and c.marginal[0].k_c == 0.2
    evaluated = [p for p in c.points if p.nubar not in relations[:5]]   # the root finder's flows
    assert evaluated and all((p.nubar in relations[5:]) == (interior(p.nubar) - 1e-4 > -0.001) for p in evaluated)
    assert any(p.at_edge and p.nubar in ends for p in evaluated)   # rated at the end where the searches reach less


def test_the_critical_command_reports_each_margin(monkeypatch, capsys):
    """`granslepc critical` on a synthetic G(nubar) with a smooth zero at 0.1 (k 0.2, Im sigma 0.05): --json
    holds the margin's summary, its keys in order; the text report gives the same margin."""
    synthetic_line(monkeypatch, lambda nubar: 0.5 * (nubar - 0.1))
    step = critical.REPRODUCE_STEP
    monkeypatch.setattr(critical, "reproduced", lambda *args: (-0.5 * step, 0.5 * step))
    monkeypatch.setattr(guesses, "share_table", lambda material, comm: None)
    assert commands.main(["critical", "--h", "10", "--n-scan", "5", "--json", "--quiet"]) == 0
    m, = json.loads(capsys.readouterr().out)["marginal"]
    assert list(m) == ["nubar", "theta_deg", "nu_wall", "k_c", "lambda_c", "sigma_im", "kind", "stable_side",
                       "growth_below", "growth_above"]
    assert m["nubar"] == pytest.approx(0.1, abs=critical.NUBAR_TOL) and (m["theta_deg"], m["nu_wall"]) == (20.0, 0.1)
    assert m["k_c"] == 0.2 and m["lambda_c"] == 2 * math.pi / 0.2 and m["sigma_im"] == 0.05
    assert (m["kind"], m["stable_side"], m["growth_below"], m["growth_above"]) == (
        "propagating", "below", -0.5 * step, 0.5 * step)
    assert commands.main(["critical", "--h", "10", "--n-scan", "5", "--quiet"]) == 0
    assert (f"marginal nubar = {m['nubar']:.6f} (theta = 20.000000 deg, nu_wall = 0.1): k_c = 0.2, lambda_c = 31.416 "
            "(3.14 h), Im sigma = 0.05, propagating, stable below") in capsys.readouterr().out


def test_a_margin_that_fresh_spectra_do_not_reproduce_is_not_reported(monkeypatch):
    """A smooth zero of the searched G at 0.1 whose mode the fresh spectra at nubar_c -+ REPRODUCE_STEP do not
    show crossing (here: the same sign on both sides, as where the search's continuation followed an image of
    the continuum) is a jump with its reason, not a margin; a mode missing on one side (NaN) likewise."""
    synthetic_line(monkeypatch, lambda nubar: 0.5 * (nubar - 0.1))
    for fresh in ((1e-4, 2e-4), (math.nan, 2e-4)):
        monkeypatch.setattr(critical, "reproduced", lambda *args, fresh=fresh: fresh)
        c = critical.along_thickness(Material(), 10.0, n_scan=5)
        assert not c.marginal and c.verdict == "jump" and len(c.jumps) == 1
        assert c.jumps[0]["nubar"] == pytest.approx(0.1, abs=critical.NUBAR_TOL)
        assert "not reproduced by fresh spectra" in c.jumps[0]["reason"]


def _through(monkeypatch, followed, im=0.0):
    """A synthetic line whose G jumps at nubar 0.3 from a small positive growth (the jumping mode, 0.004) to
    -0.5, with the jumping mode followed through it as followed(nubar) = (kind, Re sigma), Im sigma = im."""
    synthetic_line(monkeypatch, lambda nubar: 0.004 if nubar < 0.3 else -0.5)

    def point(flow, k, sigma, problem, settings, comm):
        kind, re = followed(flow.nubar)
        return {"nubar": flow.nubar, "re": re, "im": im, "kind": kind, "error": 1e-9, "n": 900, "outside": 0.1}
    monkeypatch.setattr(jump, "followed", point)
    return critical.along_thickness(Material(), 10.0, n_scan=5)


def test_a_jumping_mode_that_merges_into_the_continuum_is_a_margin_of_kind_continuum(monkeypatch):
    """The mode beside the jump, followed at its k, is physical up to the jump and an image of the continuum
    beyond: a margin of kind continuum at the jump, with the followed points as evidence; where it stays
    physical and does not cross (or is far from sigma = 0) the jump stands."""
    c = _through(monkeypatch, lambda nubar: ("physical", 0.004) if nubar <= 0.3 else ("continuum", -1e-4))
    assert c.verdict == "marginal" and not c.jumps and len(c.marginal) == 1
    m = c.marginal[0]
    assert m.kind == "continuum" and m.stable_side == "above" and m.sigma_im == 0.0
    assert 0.3 - critical.NUBAR_TOL <= m.nubar <= m.through[-1]["nubar"] and m.k_c == 0.2
    assert [p["kind"] for p in m.through] == ["physical", "physical", "continuum"]
    assert m.growth_below == 0.004 and m.growth_above == -1e-4
    assert m.through[-1]["nubar"] - m.nubar == pytest.approx(jump.THROUGH[2], abs=critical.NUBAR_TOL)
    for stays, im in ((lambda nubar: ("physical", 0.004), 0.0),
                      (lambda nubar: ("physical", 0.004) if nubar <= 0.3 else ("continuum", -1e-4), 0.05)):
        c = _through(monkeypatch, stays, im)   # physical throughout; or |sigma| = 0.05 >= MERGE: not at 0
        assert not c.marginal and c.verdict == "jump" and len(c.jumps) == 1


def test_a_jumping_mode_that_crosses_zero_isolated_is_an_ordinary_margin(monkeypatch):
    """Followed through the jump, the mode stays physical and its Re sigma changes sign between two followed
    flows: a margin of the usual kind at the zero interpolated between them."""
    c = _through(monkeypatch, lambda nubar: ("physical", 0.004 - 10.0 * (nubar - 0.3)), im=0.05)
    assert c.verdict == "marginal" and len(c.marginal) == 1
    m = c.marginal[0]
    assert m.kind == "propagating" and m.sigma_im == 0.05
    assert m.nubar == pytest.approx(0.3004, abs=2 * critical.NUBAR_TOL)
    assert m.growth_below > 0 > m.growth_above


@pytest.mark.slow
def test_the_stationary_mode_of_h_12_8_ends_in_the_continuum_near_nubar_0_2764(is_real):
    """h 12.8, k 0.25 (~4 min): the stationary mode that leads the search's G up to its jump near 0.2756 is
    physical (real) at nubar 0.2746-0.2757 with Re sigma falling to 0, and beyond it only an image of the
    continuum is found: a margin of kind continuum, where Re sigma extrapolates to 0, within the followed flows."""
    settings, problem = Settings(sigma_tol=1e-6), dispersion.Problem(real=is_real)
    flow = inverse.solve(Material(), 12.8, 0.2756)
    start = jump.followed(flow, 0.25, 0.0017, problem, settings, None)
    assert start["kind"] == "physical" and 0 < start["re"] < jump.MERGE and start["im"] < STATIONARY
    end = critical.Point(0.2756, flow, None, 0.25, complex(start["re"], 0.0), "physical", False, [])
    m = jump.through(Material(), 12.8, 0.2756, end, 1.0, False, problem, settings, None)
    kinds = [p["kind"] for p in m.through]
    assert m.kind == "continuum" and kinds == ["physical"] * 3 + ["continuum"]
    growth = [p["re"] for p in m.through[:3]]
    assert growth[0] > growth[1] > growth[2] > 0
    assert m.through[2]["nubar"] < m.nubar < m.through[3]["nubar"] and m.stable_side == "above"
