"""The onset of the instability at a thickness (studies.onset, `granslepc onset`, [onset] jobs): the smallest
inclination of an unstable steady flow, on synthetic lines whose onset is known in closed form (the computed onset
at h 10 against the issue's 20.51 deg, serial against two ranks: tests/test_mpi.py)."""
import json
import math
import re
import types

import numpy as np
import pytest

from conftest import synthetic_line
from granslepc.cli import commands
from granslepc.flows import guesses
from granslepc.jobs import spec
from granslepc.physics.model import Material
from granslepc.studies import critical, onset



def synthetic(monkeypatch, growth, theta):
    """critical's synthetic line (conftest.synthetic_line, its domain from 0.02 clipped to the window) whose flows
    have theta(nubar); the windows of the critical searches are appended to the list returned."""
    synthetic_line(monkeypatch, growth)
    monkeypatch.setattr(critical, "domain", lambda material, h, window: (max(0.02, window[0]), float(window[1])))

    def fake_flow(nubar):
        return types.SimpleNamespace(theta_deg=theta(nubar), nu_wall=0.1, u_slip=1.0, h=10.0, nubar=nubar)
    monkeypatch.setattr(critical.inverse, "from_table", lambda material, h, nubar: (fake_flow(nubar), None))
    monkeypatch.setattr(critical.inverse, "continued",
                        lambda material, h, nubar, guess, jacobian=None: (fake_flow(nubar), None))
    step = critical.REPRODUCE_STEP
    monkeypatch.setattr(critical, "reproduced", lambda material, h, nubar, flow, k, sigma, problem, nev, settings,
                        comm: (growth(nubar - step), growth(nubar + step)))
    searched = []
    original = critical.along_thickness
    monkeypatch.setattr(critical, "along_thickness", lambda *args, **kw: searched.append(kw["window"]) or
                        original(*args, **kw))
    return searched


def band(nubar):   # unstable between 0.13 and 0.29, as the flows of h 10
    return (nubar - 0.13) * (0.29 - nubar)


def test_the_onset_is_the_dilute_margin_and_the_dense_side_above_it_is_not_searched(monkeypatch):
    """theta rises to 21.2 deg at nubar 0.28 and falls beyond (as at h 10): the onset is the margin at 0.13, theta
    there; the dense piece (theta >= 20.62 deg > 20.3) is skipped, its margin at 0.29 never searched."""
    theta = lambda nubar: 21.2 - 40 * (nubar - 0.28) ** 2   # noqa: E731
    searched = synthetic(monkeypatch, band, theta)
    o = onset.onset(Material(), 10.0, n_scan=8)
    assert o.verdict == "marginal" and o.nubar == pytest.approx(0.13, abs=critical.NUBAR_TOL)
    assert o.theta_deg == theta(o.margins[0].nubar) and o.theta_deg == pytest.approx(20.3, abs=1e-3)
    assert [m.nubar for m in o.margins] == [pytest.approx(0.13, abs=critical.NUBAR_TOL)]
    assert len(searched) == len(o.searched) == 1 and len(o.skipped) == 1 and o.skipped[0][0][1] > 0.38
    assert o.skipped[0][1] == pytest.approx(theta(o.skipped[0][0][1]), abs=1e-12) and o.skipped[0][1] > o.theta_deg
    assert (o.k_c, o.lambda_c, o.lambda_c_over_h, o.sigma_im, o.kind) == (0.2, 2 * math.pi / 0.2,
                                                                        2 * math.pi / 0.2 / 10.0, 0.05, "propagating")
    assert json.loads(json.dumps(o.to_dict()))["margins"][0]["kind"] == "propagating"


def test_a_lower_unstable_dense_end_is_the_onset_when_theta_falls_below_the_margin(monkeypatch):
    """theta falls to 19.3 deg at the dense end and the flows are unstable above 0.33: the dense piece, searched
    first (its theta is the lowest), gives the onset at the end of the domain, unstable; the dilute piece (theta
    >= 20.1 deg) is skipped."""
    theta = lambda nubar: 21.2 - 100 * (nubar - 0.26) ** 2 if nubar > 0.26 else 20.0 + 1.2 * nubar / 0.26  # noqa
    synthetic(monkeypatch, lambda nubar: band(nubar) if nubar < 0.31 else nubar - 0.33, theta)
    o = onset.onset(Material(), 10.0, n_scan=8)
    end = o.domain[1] - 0.01 * (o.domain[1] - o.domain[0])
    assert o.verdict == "unstable at the end" and o.nubar == pytest.approx(end, abs=1e-12)
    assert o.theta_deg == pytest.approx(theta(end), abs=1e-12) and o.growth > 0
    assert len(o.searched) == len(o.skipped) == 1 and o.skipped[0][0][0] == pytest.approx(0.0238, abs=1e-12)


def test_an_interior_minimum_of_theta_inside_the_band_is_the_onset(monkeypatch):
    """theta = 20 + 30 (nubar - 0.2)^2, unstable between 0.13 and 0.29: the onset is theta's minimum, 20 deg at 0.2."""
    synthetic(monkeypatch, band, lambda nubar: 20.0 + 30.0 * (nubar - 0.2) ** 2)
    o = onset.onset(Material(), 10.0, n_scan=8)
    assert o.verdict == "interior minimum" and o.nubar == pytest.approx(0.2, abs=onset.VALLEY_TOL)
    assert o.theta_deg == pytest.approx(20.0, abs=30 * onset.VALLEY_TOL ** 2 + 1e-12) and o.growth > 0


def test_a_line_without_unstable_flows_has_no_onset(monkeypatch):
    synthetic(monkeypatch, lambda nubar: -0.1, lambda nubar: 20.0 + nubar)
    o = onset.onset(Material(), 10.0, n_scan=4)
    assert o.verdict == "stable" and math.isnan(o.theta_deg) and o.kind is None and not o.margins
    assert json.loads(json.dumps(o.to_dict()).replace("NaN", "null"))["theta_deg"] is None


def test_bad_input_is_refused():
    with pytest.raises(ValueError, match="n_scan must be an integer >= 2"):
        onset.onset(Material(), 10.0, n_scan=1)


def test_the_onset_command_prints_the_onset_as_json_and_text(monkeypatch, capsys):
    synthetic(monkeypatch, band, lambda nubar: 21.2 - 40 * (nubar - 0.28) ** 2)
    monkeypatch.setattr(guesses, "share_table", lambda material, comm: None)
    assert commands.main(["onset", "--h", "10", "--n-scan", "8", "--json", "--quiet"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["verdict"] == "marginal" and out["theta_deg"] == pytest.approx(20.3, abs=1e-3)
    assert out["lambda_c_over_h"] == pytest.approx(2 * math.pi / 0.2 / 10.0, rel=1e-12) and len(out["margins"]) == 1
    assert commands.main(["onset", "--h", "10", "--n-scan", "8", "--quiet"]) == 0
    assert f"onset theta = {out['theta_deg']:.6f} deg at nubar = {out['nubar']:.6f}" in capsys.readouterr().out


@pytest.mark.parametrize("args, option", [(["--h", "0.5"], "--h"), (["--h", "10", "--n-scan", "1"], "--n-scan"),
                                          (["--h", "10", "--nubar-window", "0.3", "0.1"], "--nubar-window"),
                                          (["--h", "10", "--nubar-window", "0.1", "0.9"], "--nubar-window")])
def test_bad_onset_arguments_exit_2_naming_the_option(args, option, capsys):
    assert commands.main(["onset", *args, "--quiet"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and option in err[0]


@pytest.mark.parametrize("text, says", [
    ("[onset]\nn_scan = 4\n", "[onset] needs h"),
    ("[onset]\nh = [10.0, 9.0]\n", "[onset] h must be increasing"),
    ("[onset]\nh = [10.0]\nnubar_window = [0.3]\n", "[onset] nubar_window must be a list of 2"),
    ("[onset]\nh = [10.0]\nn_scan = 1\n", "[onset] n_scan must be an integer in [2, 200]"),
    ("[onset]\nh = [10.0]\nwindow = [0.1, 0.3]\n", "unknown key(s) ['window'] in [onset]"),
])
def test_onset_job_sections_are_checked(text, says):
    with pytest.raises(spec.JobError) as err:
        spec.parse(text)
    assert says in str(err.value)


def test_an_onset_job_has_one_task_per_thickness_with_its_settings():
    job = spec.parse("[onset]\nh = [8.0, 10.0]\nnubar_window = [0.1, 0.32]\nn_scan = 3\nnev = 1\n")
    assert [(t.kind, t.params["h"]) for t in job.tasks] == [("onset", 8.0), ("onset", 10.0)]
    assert job.onset == ((8.0, 10.0), (0.1, 0.32), 3, 1) and job.critical_h == ()


def test_an_onset_sweep_file_holds_each_thickness_s_onset(monkeypatch, tmp_path):
    import xarray as xr

    from granslepc.jobs import runner
    theta = lambda nubar: 21.2 - 40 * (nubar - 0.28) ** 2   # noqa: E731
    synthetic(monkeypatch, band, theta)
    monkeypatch.setattr(guesses, "share_table", lambda material, comm: None)
    job = spec.parse("[onset]\nh = [9.0, 10.0]\n")
    out = str(tmp_path / "onset.h5")
    assert runner.run(job, out)["done"] == 2
    ds = xr.open_dataset(out, engine="h5netcdf")
    assert list(ds.h_onset.values) == [9.0, 10.0] and list(ds.onset_verdict.values) == ["marginal"] * 2
    assert ds.onset_theta_deg.values == pytest.approx([20.3, 20.3], abs=1e-3)
    assert list(ds.onset_kind.values) == [0, 0] and list(ds.onset_status.values) == [0, 0]
    assert json.loads(str(ds.onset_search.values))["10.0"]["skipped"][0]["theta_min_deg"] > 20.6


def test_a_valley_above_the_onset_is_refined_between_the_samples_and_skipped(monkeypatch):
    """Two valleys of theta, 20 deg at nubar 0.12 and 20.3 deg at 0.33, every flow unstable: the onset is the first
    valley's minimum; the second piece is skipped on its valley refined between the samples (20.3 deg, below every
    sample of it)."""
    theta = lambda nubar: 20.0 + min(30 * (nubar - 0.12) ** 2, 0.3 + 30 * (nubar - 0.33) ** 2)   # noqa: E731
    searched = synthetic(monkeypatch, lambda nubar: 0.1, theta)
    o = onset.onset(Material(), 10.0, n_scan=8)
    assert o.verdict == "interior minimum" and o.nubar == pytest.approx(0.12, abs=onset.VALLEY_TOL)
    assert len(searched) == 1 and len(o.skipped) == 1
    (lo, hi), floor = o.skipped[0]
    assert floor == pytest.approx(20.3, abs=1e-6) and lo < 0.33 < hi
    assert floor < min(theta(x) for x in np.linspace(0.0238, 0.3962, onset.N_LINE) if lo <= x <= hi)


def unrated_where(growth, cut):
    """growth with no physical mode (G = -inf, as critical._scan gives) where cut(nubar)."""
    return lambda nubar: -math.inf if cut(nubar) else growth(nubar)


def test_flows_without_a_physical_mode_below_the_lowest_unstable_theta_leave_the_onset_unresolved(monkeypatch):
    """theta rises with nubar and the flows below nubar 0.1 have no physical mode: the margin at 0.13 only bounds
    the onset from above (a lower unstable flow could hide among them: the scan's first rated flow, 0.1302, is
    unstable, so the margin at 0.13 is not even seen, and the lowest candidate is the unrated end of the domain)."""
    synthetic(monkeypatch, unrated_where(band, lambda nubar: nubar < 0.1), lambda nubar: 20.0 + nubar)
    o = onset.onset(Material(), 10.0, n_scan=8)
    assert o.verdict == "unresolved" and o.nubar == o.unrated[0][0]   # the dense margin at 0.29 above it
    assert o.unrated and all(nubar < 0.1 and theta == pytest.approx(20.0 + nubar, abs=1e-12)
                             for nubar, theta in o.unrated), o.unrated
    assert min(theta for _, theta in o.unrated) <= o.theta_deg
    assert json.loads(json.dumps(o.to_dict()))["unrated"][0]["nubar"] == o.unrated[0][0]


def test_flows_without_a_physical_mode_above_the_onset_leave_it_standing(monkeypatch):
    """The same line with the unrated flows above nubar 0.25 (the dense margin at 0.29 unseen): the onset, the
    margin at 0.13, stands; the flows are listed, and critical's summary names them."""
    growth = unrated_where(band, lambda nubar: nubar > 0.25)
    synthetic(monkeypatch, growth, lambda nubar: 20.0 + nubar)
    o = onset.onset(Material(), 10.0, n_scan=8)
    assert o.verdict == "marginal" and o.nubar == pytest.approx(0.13, abs=critical.NUBAR_TOL)
    assert o.unrated and all(nubar > 0.25 for nubar, _ in o.unrated)
    c = critical.along_thickness(Material(), 10.0, n_scan=8, window=critical.NUBAR_WINDOW)
    assert c.verdict == "marginal" and len(c.marginal) == 1 and c.unrated == c.summary()["unrated"]
    assert c.unrated == [p.nubar for p in c.points if p.nubar > 0.25]


def test_a_stable_line_with_unrated_flows_is_unresolved_not_stable(monkeypatch):
    synthetic(monkeypatch, unrated_where(lambda nubar: -0.1, lambda nubar: nubar > 0.3), lambda nubar: 20.0 + nubar)
    o = onset.onset(Material(), 10.0, n_scan=4)
    assert o.verdict == "unresolved" and math.isnan(o.theta_deg) and o.unrated


def test_a_sweep_files_unresolved_onsets_and_unrated_critical_lines_as_not_converged(monkeypatch, tmp_path):
    import xarray as xr

    from granslepc.jobs import runner
    synthetic(monkeypatch, unrated_where(band, lambda nubar: nubar < 0.1), lambda nubar: 20.0 + nubar)
    monkeypatch.setattr(guesses, "share_table", lambda material, comm: None)
    out = str(tmp_path / "onset.h5")
    runner.run(spec.parse("[onset]\nh = [10.0]\n[critical]\nh = [10.0]\n"), out)
    ds = xr.open_dataset(out, engine="h5netcdf")
    assert list(ds.onset_verdict.values) == ["unresolved"]
    assert spec.STATUS[int(ds.onset_status.values[0])] == "not converged"
    assert str(ds.onset_message.values[0]).startswith("no physical mode at nubar ")
    assert "the onset is not established" in str(ds.onset_message.values[0])
    named = re.findall(r"([0-9.]+) \(theta ([0-9.]+) deg\)", str(ds.onset_message.values[0]))   # each with its theta
    assert named and all(float(n) < 0.1 and float(t) == pytest.approx(20.0 + float(n), abs=1e-4) for n, t in named)
    assert spec.STATUS[int(ds.critical_status.values[0])] == "not converged"
    message = str(ds.critical_message.values[0])
    assert "a margin beside them may be missed" in message
    listed = message.split(":")[0].removeprefix("no physical mode at nubar ").split(", ")
    assert listed and all(float(n) < 0.1 for n in listed), message
