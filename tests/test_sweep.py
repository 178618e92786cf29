"""Batch sweeps: job files refused with the key named; results equal the single-flow dispersion relation;
xarray opens the file; a 2-rank job killed with SIGKILL and resumed equals an uninterrupted serial run."""
import glob
import json
import os
import signal
import subprocess
import sys
import time

import numpy as np
import pytest

from conftest import POINT_B, assert_conventions, clean_env, flow, gone, mpirun, point_b_job
from granslepc import settings
from granslepc.cli import commands
from granslepc.jobs import output, spec
from granslepc.settings import Settings
from granslepc.stability import spectrum
from granslepc.stability.problem import StabilityProblem
from granslepc.studies import dispersion

JOB = point_b_job([POINT_B[0]])


@pytest.mark.parametrize("text, message", [
    ("[flows]\nh = [10.0]\nnubar = [0.1]\n", r"\[flows\] and \[modes\] go together"),
    ("[flowz]\nh = 1\n", r"unknown section \[flowz\]"),
    ("[flows]\nh = [10.0]\nnubar = [0.1]\n[modes]\nk = [0.2, 0.1]\n", r"\[modes\] k must be increasing"),
    ("[flows]\nh = [10.0]\nnubar = [0.7]\n[modes]\nk = [0.2]\n", r"\[flows\] nubar must be < nu_m = 0.6"),
    ("[flows]\nh = [10.0]\nnubar = [0.1]\n[modes]\nk = [0.2]\nnev = 0\n", r"\[modes\] nev must be an integer in \[1, 50\] \(number of modes\), got 0"),
    ("[flows]\nh = [10.0]\ntheta = [20.0]\n[modes]\nk = [0.2]\n", r"\[flows\] needs h and nubar, or theta and nu_wall"),
    ("[critical]\nh = [0.5]\n", r"\[critical\] h must be a number in \[1, 5000\) \(flow thickness in d\), got 0.5"),
    ("[solver]\nn = 10\n[critical]\nh = [8.0]\n", r"\[solver\] n must be an integer >= 40"),
    ("[mechanism]\ngravity = -1\n[critical]\nh = [8.0]\n", r"\[mechanism\] gravity"),
    ("[material]\ne = 2.0\n[critical]\nh = [8.0]\n", r"\[material\] e must be a number in \(0, 1\] \(restitution coefficient\), got 2.0"),
    ("[modes]\nk = [0.1]\nextra = 1\n", r"unknown key\(s\) \['extra'\] in \[modes\]"),
    ("x = [", r"not valid TOML"),
    ("[solver]\nsigma_tol = 0\n[critical]\nh = [8.0]\n", r"\[solver\] sigma_tol must be a number in \[1e-14, 1\]"),
    ("[flows]\nh = [10.0]\nnubar = [0.1]\n[modes]\nk = [0.2]\nkx = [0.1, 0.2]\n", r"\[modes\] kx must start at 0"),
    ("[marginal]\nh = [8.0]\n", r"\[marginal\] needs start"),
    ("[marginal]\nstart = []\nh = [8.0]\n", r"\[marginal\] start must be a non-empty list"),
    ("[marginal]\nstart = [{h = 9.0, nubar = 0.16}]\nh = [8.0]\n", r"\[marginal\] start\[0\] must be a table of"),
    ("[marginal]\nstart = [{h = 9.0, nubar = 0.7, k_c = 0.2}]\nh = [8.0]\n", r"\[marginal\] start\[0\].nubar must be < nu_m = 0.6"),
    ("[marginal]\nstart = [{h = 9.0, nubar = 0.16, k_c = 0.2}]\nh = [0.5, 8.0]\n", r"\[marginal\] h must be a number in \[1, 5000\)"),
    ('[channel]\nwidth = [30.0]\nnear = "0.05"\n', r"\[channel\] needs \[flows\]"),
    ("[flows]\nh = [10.0]\nnubar = [0.1]\n[channel]\nwidth = [30.0]\n", r"\[channel\] needs .* and near"),
    ('[flows]\nh = [10.0]\nnubar = [0.1]\n[channel]\nwidth = [0.5]\nnear = "0.05"\n',
     r"\[channel\] width must be a number in \[1, 100000\] \(channel width in d\), got 0.5"),
    ('[flows]\nh = [10.0]\nnubar = [0.1]\n[channel]\nwidth = [30.0]\nnear = "x"\n',
     r"\[channel\] near: an eigenvalue must be a number"),
    ('[flows]\nh = [10.0]\nnubar = [0.1]\n[channel]\nwidth = [30.0]\nnear = "0.05"\nn_y = 4\n',
     r"\[channel\] n_y must be an integer >= 6"),
    ('[flows]\nh = [10.0]\nnubar = [0.1]\n[channel]\nwidth = [30.0]\nnear = "0.05"\nsidewalls = "rough"\n',
     r"\[channel\] sidewalls must be one of"),
    ('[flows]\nh = [10.0]\nnubar = [0.1]\n[channel]\nwidth = [30.0]\nnear = "0.05"\nn_y = 400\nn_z = 100000\n',
     r"n_y 400 x n_z 100000 needs about [0-9.e+]+ GiB for the LU, more than the limit of [0-9.]+ GiB \(\[channel\] n_y, n_z\)"),
])
def test_bad_job_files_are_refused_naming_the_key(text, message):
    with pytest.raises(spec.JobError, match=message):
        spec.parse(text)


READY = sorted(glob.glob(os.path.join(os.path.dirname(__file__), "..", "run", "paper", "sweeps", "*.toml")))


@pytest.mark.parametrize("path", READY, ids=os.path.basename)
def test_every_ready_job_file_is_a_valid_job(path):
    """run/paper/sweeps: each job parses (every key checked) and has tasks."""
    assert len(READY) >= 10 and spec.load(path).tasks


def test_bad_job_exits_2_and_writes_nothing(tmp_path, capsys):
    path = tmp_path / "bad.toml"
    path.write_text("[modes]\nk = [0.1]\n")
    out = tmp_path / "out.h5"
    assert commands.main(["sweep", str(path), "-o", str(out)]) == 2
    assert "[flows] and [modes] go together" in capsys.readouterr().err
    assert not out.exists() and not os.path.exists(str(out) + ".parts")


def test_the_solver_grid_of_a_job_reaches_the_solves_and_the_file(tmp_path):
    """[solver] grid: the default settings.GRID, or the one named, in the settings every task's solves get and in
    the sweep file's attributes."""
    import xarray as xr
    assert spec.parse(JOB).settings.grid == settings.GRID == "adapted"
    work = spec.parse(JOB + 'grid = "malik"\n')
    assert work.settings.grid == "malik"
    output.write_sweep(str(tmp_path / "out.h5"), work, {}, {})
    assert xr.open_dataset(tmp_path / "out.h5", engine="h5netcdf").attrs["grid"] == "malik"


def test_tasks_cover_the_grid_and_the_thicknesses():
    work = spec.parse(JOB + "[critical]\nh = [6.0, 8.0]\n")
    kinds = [t.kind for t in work.tasks]
    assert kinds == ["flow", "flow", "critical", "critical"] and work.k.tolist() == [0.15, 0.2, 0.25]
    assert [t.params["at"] for t in work.tasks] == [(0, 0), (0, 1), (0,), (1,)]


CHANNEL_B = f"""
[flows]
theta = [{POINT_B[0]!r}]
nu_wall = [{POINT_B[1]!r}]
[channel]
width = [{5 * np.pi!r}, {10 * np.pi!r}]
near = "0.0589806+0.0716661i"
n_y = 12
n_z = 100
sigma_tol = 1e-3
"""


def test_a_channel_job_has_one_task_per_flow_and_width_after_the_flow_s_relation():
    work = spec.parse(CHANNEL_B)
    assert [(t.kind, t.params["at"], t.params["width"]) for t in work.tasks] == \
        [("channel", (0, 0, 0), 5 * np.pi), ("channel", (0, 0, 1), 10 * np.pi)]
    assert work.k is None and work.channel.n_y == 12 and work.channel.nev == 2 and not work.complex_modes
    assert [t.kind for t in spec.parse(CHANNEL_B + "[modes]\nk = [0.2]\n").tasks] == ["flow", "channel", "channel"]
    assert spec.parse(CHANNEL_B.replace("n_y = 12", "n_y = 12\nkx = 0.05")).complex_modes


@pytest.mark.slow
def test_a_channel_w_sweep_holds_the_plane_mode_at_k_m_pi_over_w(tmp_path):
    """Slip sidewalls at point B (~30 s): the channels of W = 5 pi and 10 pi both hold the plane's mode of k 0.2
    (m = 1 and m = 2 of cos(m pi y / W)), nearest the target, against the same job's [modes] relation at k 0.2 (the
    adapted FD grid with the exact far field, resolved to 1e-7): measured 4e-7 (m = 1) and 1.6e-6 (m = 2, fewer
    points a wavelength across at n_y 12); the modes' errors and kinds, the statuses, the flow and the sizes."""
    import xarray as xr
    path = tmp_path / "job.toml"
    path.write_text(CHANNEL_B + "[modes]\nk = [0.2]\nnev = 1\n[solver]\nsigma_tol = 1e-7\n")
    out = tmp_path / "out.h5"
    assert commands.main(["sweep", str(path), "-o", str(out), "--quiet"]) == 0
    ds = xr.open_dataset(out, engine="h5netcdf")
    assert ds.channel_sigma.dims == ("theta", "nu_wall", "width", "channel_mode") and ds.theta_deg.size == 1
    plane = complex(ds.sigma.values[0, 0, 0, 0])
    nearest = ds.channel_sigma.values[0, 0, :, 0]
    assert abs(nearest[0] - plane) < 1e-6 and abs(nearest[1] - plane) < 3e-6, (nearest, plane)
    error, kind = ds.channel_error.values[0, 0, :, 0], ds.channel_kind.values[0, 0, :, 0]
    assert (error < 1e-3 * abs(plane)).all() and (error > abs(nearest - plane)).all() and (kind == 0).all()
    status = ds.channel_status.values[0, 0]
    for w in range(2):   # done, or not converged naming the unresolved second mode
        unresolved = ds.channel_kind.values[0, 0, w, 1] == 1
        assert status[w] == (2 if unresolved else 0)
        assert ("1 of 2 mode(s) unresolved at n_y 12, n_z 100" in str(ds.channel_message.values[0, 0, w])) == unresolved
    sizes = json.loads(str(ds.channel_resolutions.values))
    assert [[r["unknowns"] for r in v] for v in sizes.values()] == [[5 * 12 * 100, 5 * 8 * 67]] * 2
    assert commands.main(["plot", str(out), "-o", str(tmp_path / "fig")]) == 0
    assert (tmp_path / "fig-channel.png").stat().st_size > 10000 and (tmp_path / "fig-channel.pdf").exists()


def test_the_w_sweep_figure_joins_the_largest_physical_growth_at_each_width():
    """io.channel_figure: the markers at W / h, filled for physical modes and open for unresolved ones; the line
    through the largest physical Re sigma at each width (an unresolved mode's larger one left out)."""
    from granslepc.io import channel_figure
    sigma = np.array([[[0.05 + 0.07j, 0.02 + 0.1j], [0.04 + 0.07j, 0.06 + 0.01j]]])
    fig = channel_figure.growth_against_width([10.0, 20.0], sigma, np.array([[[0, 0], [0, 1]]]), [10.0], ["B"])
    physical, unresolved, best = fig.axes[0].lines[:3]
    assert sorted(physical.get_ydata()) == [0.02, 0.04, 0.05] and physical.get_markerfacecolor() != "none"
    assert list(unresolved.get_ydata()) == [0.06] and unresolved.get_markerfacecolor() == "none"
    assert list(best.get_xdata()) == [1.0, 2.0] and list(best.get_ydata()) == [0.05, 0.04]
    assert sorted(fig.axes[1].lines[0].get_ydata()) == [0.07, 0.07, 0.1]


@pytest.mark.slow
def test_sweep_file_equals_the_dispersion_relation_and_opens_in_xarray(tmp_path, is_real):
    import xarray as xr
    path = tmp_path / "job.toml"
    path.write_text(JOB)
    out = tmp_path / "out.h5"
    assert commands.main(["sweep", str(path), "-o", str(out), "--quiet"]) == 0
    assert not os.path.exists(str(out) + ".parts")
    ds = xr.open_dataset(out, engine="h5netcdf")
    assert ds.sigma.dims == ("theta", "nu_wall", "k", "mode") and ds.sigma.dtype == complex
    assert ds.sigma.attrs["units"] == "sqrt(g/d)" and ds.k.attrs["units"] == "1/d"
    assert (ds.status.values == 0).all() and ds.attrs["job_toml"] == JOB
    want = dispersion.compute(flow(*POINT_B), [0.15, 0.2, 0.25], nev=2,
                              problem=dispersion.Problem(real=is_real), settings=Settings(sigma_tol=1e-7))
    np.testing.assert_allclose(ds.sigma.values[0, 1], want.sigma, rtol=1e-12)
    assert ds.k_max.values[0, 1] == pytest.approx(want.most_dangerous["k"], rel=1e-12)
    md = want.most_dangerous   # its error, kind and edge flag too
    assert ds.error_max.values[0, 1] == pytest.approx(md["error"], abs=1e-11)
    assert spectrum.KINDS[ds.kind_max.values[0, 1]] == md["kind"] and ds.at_edge_max.values[0, 1] == md["at_edge"]
    grouped = tmp_path / "grouped.h5"   # one group of 2 ranks sharing each task's distributed solves
    run = subprocess.run(mpirun("-m", "granslepc", "sweep", str(path), "-o", str(grouped), "--ranks-per-task", "2"),
                         capture_output=True, text=True, env=clean_env())
    assert run.returncode == 0, run.stderr
    together = xr.open_dataset(grouped, engine="h5netcdf")
    np.testing.assert_allclose(together.sigma.values, ds.sigma.values, rtol=1e-9)
    assert commands.main(["plot", str(out), "-o", str(tmp_path / "fig")]) == 0
    assert (tmp_path / "fig-dispersion.png").stat().st_size > 10000 and (tmp_path / "fig-dispersion.pdf").exists()


@pytest.mark.slow
def test_killed_two_rank_sweep_resumes_to_the_uninterrupted_result(tmp_path):
    import xarray as xr
    text = JOB.replace(f"theta = [{POINT_B[0]!r}]", f"theta = [21.0, {POINT_B[0]!r}]")
    path = tmp_path / "job.toml"
    path.write_text(text)
    killed, whole = tmp_path / "killed.h5", tmp_path / "whole.h5"
    parts = str(killed) + ".parts"
    proc = subprocess.Popen(mpirun("-m", "granslepc", "sweep", str(path), "-o", str(killed)), start_new_session=True,
                            env=clean_env(), stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    deadline = time.time() + 300
    while time.time() < deadline and proc.poll() is None:
        if os.path.isdir(parts) and any(n.startswith("task-") for n in os.listdir(parts)):
            break
        time.sleep(0.2)
    assert proc.poll() is None, f"the sweep ended before it could be killed: {proc.stderr.read()}"
    os.killpg(proc.pid, signal.SIGKILL)
    proc.wait()
    assert gone(proc.pid)   # every process of the job, the ranks too
    done, stable_since = None, time.time()
    while time.time() - stable_since < 3.0:   # a rank outside the group may still finish its task: settle
        now = sorted(n for n in os.listdir(parts) if n.startswith("task-"))
        if now != done:
            done, stable_since = now, time.time()
        time.sleep(0.2)
    assert 1 <= len(done) < 4 and not killed.exists()
    again = subprocess.run(mpirun("-m", "granslepc", "sweep", str(path), "-o", str(killed)), capture_output=True,
                           env=clean_env())
    assert again.returncode == 2
    resumed = subprocess.run(mpirun("-m", "granslepc", "sweep", str(path), "-o", str(killed), "--resume"),
                             capture_output=True, text=True,
                             env=clean_env())
    assert resumed.returncode == 0, resumed.stderr
    assert f"{4 - len(done)} task(s) of 4 to run" in resumed.stderr
    assert commands.main(["sweep", str(path), "-o", str(whole), "--quiet"]) == 0
    a, b = (xr.open_dataset(p, engine="h5netcdf") for p in (killed, whole))
    assert (a.status.values == 0).all() and (b.status.values == 0).all()
    np.testing.assert_allclose(a.sigma.values, b.sigma.values, rtol=1e-9)
    np.testing.assert_allclose(a.k_max.values, b.k_max.values, rtol=1e-7)


MARGINAL = "[marginal]\nstart = [{h = 12.8, nubar = 0.0842, k_c = 0.1554}]\nh = [12.0, 13.5]\nnev = 1\n" \
           "[solver]\nsigma_tol = 1e-4\n"


def test_marginal_branches_start_at_their_start_and_go_both_ways():
    work = spec.parse(MARGINAL.replace("h = [12.0, 13.5]", "h = [11.0, 12.0, 13.5, 16.0]"))
    follow = [t.params for t in work.tasks]
    assert [(p["direction"], p["h"], p["at"]) for p in follow] == [("up", [12.8, 13.5, 16.0], (0, 0)),
                                                                   ("down", [12.8, 12.0, 11.0], (0, 1))]
    below = spec.parse(MARGINAL.replace("h = [12.0, 13.5]", "h = [13.5]"))   # nothing below: no down task
    assert [t.params["direction"] for t in below.tasks] == ["up"]


@pytest.mark.slow
def test_marginal_job_equals_the_follower_and_opens_in_xarray(tmp_path):
    """A [marginal] job (one start, a branch each way) holds on (margin, h_curve) what marginal_curve.follow gives
    called directly, and its figures are drawn."""
    import xarray as xr

    from granslepc.studies import marginal_curve
    from granslepc.physics.model import Material
    path = tmp_path / "job.toml"
    path.write_text(MARGINAL)
    out = tmp_path / "curve.h5"
    assert commands.main(["sweep", str(path), "-o", str(out), "--quiet"]) == 0
    ds = xr.open_dataset(out, engine="h5netcdf")
    start = {"h": 12.8, "nubar": 0.0842, "k_c": 0.1554}
    direct = marginal_curve.follow(Material(), start, [12.8, 13.5], nev=1, settings=Settings(sigma_tol=1e-4))
    for r in direct:
        at = {"margin": 0, "h_curve": r["h"]}
        assert float(ds.curve_nubar.sel(at)) == r["nubar"] and float(ds.curve_k_c.sel(at)) == r["k_c"]
    assert ds.curve_status.values.tolist() == [[0, 0]] and ds.curve_start_nubar.values.tolist() == [0.0842]
    assert ds.curve_lambda_c.attrs["units"] == "d" and (ds.curve_stationary.values[0] >= 0).sum() >= 3
    down = ds.curve_nubar.sel(margin=0, h_curve=12.0)
    assert down > float(ds.curve_nubar.sel(margin=0, h_curve=12.8))   # thinner flows go unstable denser
    assert commands.main(["plot", str(out), "-o", str(tmp_path / "c")]) == 0
    assert (tmp_path / "c-marginal.png").exists() and (tmp_path / "c-lambda.pdf").exists()


def test_critical_records_written_with_missing_tasks_marked_and_plotted(tmp_path):
    """The file layout of critical searches: one task done with two crossings, one never run (status -1,
    message), and the marginal-curve and lambda_c / h figures drawn from it."""
    import xarray as xr

    work = spec.parse("[critical]\nh = [8.0, 12.8]\n")
    marginal = [{"nubar": 0.0842, "theta_deg": 20.7, "nu_wall": 0.0797, "k_c": 0.155, "lambda_c": 40.5,
                 "sigma_im": 0.0775, "kind": "propagating", "stable_side": "below"},
                {"nubar": 0.25, "theta_deg": 21.7, "nu_wall": 0.05, "k_c": 0.2, "lambda_c": 31.4,
                 "sigma_im": 0.0, "kind": "stationary", "stable_side": "above"},
                {"nubar": 0.2764, "theta_deg": 21.8, "nu_wall": 0.04, "k_c": 0.25, "lambda_c": 25.1,
                 "sigma_im": 0.0, "kind": "continuum", "stable_side": "above",
                 "through": [{"nubar": 0.2756, "re": 0.0017, "im": 0.0, "kind": "physical", "error": 1e-9, "n": 1350,
                              "outside": 0.003}, {"nubar": 0.2766, "kind": "none"}]}]
    records = {1: {"index": 1, "kind": "critical", "status": "done", "verdict": "marginal", "marginal": marginal,
                   "scan": [], "seconds": 1.0}}
    out = tmp_path / "crit.h5"
    output.write_sweep(str(out), work, records, {})
    ds = xr.open_dataset(out, engine="h5netcdf")
    assert ds.critical_status.values.tolist() == [-1, 0] and ds.critical_message.values[0] == "missing: not run"
    assert ds.verdict.values.tolist() == ["missing", "marginal"]
    np.testing.assert_array_equal(ds.marginal_nubar.values[1], [0.0842, 0.25, 0.2764])
    assert ds.marginal_stationary.values[1].tolist() == [0, 1, 2] and np.isnan(ds.marginal_nubar.values[0]).all()
    assert ds.marginal_stable_below.values[1].tolist() == [1, 0, 0]
    assert json.loads(str(ds.critical_through.values))["12.8"] == [None, None, marginal[2]["through"]]
    assert ds.marginal_lambda_c.attrs["units"] == "d"
    written = commands.main(["plot", str(out), "-o", str(tmp_path / "c")])
    assert written == 0 and (tmp_path / "c-marginal.png").exists() and (tmp_path / "c-lambda.pdf").exists()


def test_a_task_without_steady_flow_is_recorded_and_the_job_goes_on(tmp_path):
    import xarray as xr
    path = tmp_path / "job.toml"
    path.write_text("[flows]\ntheta = [5.0]\nnu_wall = [0.1]\n[modes]\nk = [0.2]\n")
    out = tmp_path / "out.h5"
    assert commands.main(["sweep", str(path), "-o", str(out), "--quiet"]) == 0
    ds = xr.open_dataset(out, engine="h5netcdf")
    assert ds.status.values.tolist() == [[1]] and "no steady flow at theta = 5" in str(ds.message.values[0, 0])
    assert np.isnan(ds.sigma.values).all() and (ds.kind.values == -1).all()
    assert_conventions(out)


@pytest.mark.slow
def test_sigterm_stops_a_sweep_cleanly_and_resume_completes_it(tmp_path):
    """SIGTERM (a batch system's first signal): exit 143, no temporary file left, the journal intact."""
    path = tmp_path / "job.toml"
    path.write_text(JOB)
    out = tmp_path / "out.h5"
    cmd = [sys.executable, "-m", "granslepc", "sweep", str(path), "-o", str(out)]
    proc = subprocess.Popen(cmd, env=clean_env(), stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    parts = str(out) + ".parts"
    deadline = time.time() + 300
    while time.time() < deadline and proc.poll() is None:
        if os.path.isdir(parts) and any(n.startswith("task-") for n in os.listdir(parts)):
            break
        time.sleep(0.2)
    assert proc.poll() is None, "the sweep ended before the signal"
    proc.send_signal(signal.SIGTERM)
    _, err = proc.communicate(timeout=120)
    assert proc.returncode == 143 and "terminated by SIGTERM" in err
    leftovers = [n for n in os.listdir(tmp_path) + os.listdir(parts) if ".tmp-" in n]
    assert leftovers == [] and not out.exists()
    assert commands.main(["sweep", str(path), "-o", str(out), "--resume", "--quiet"]) == 0 and out.exists()


@pytest.mark.slow
def test_an_oblique_job_has_a_kx_axis_and_the_most_dangerous_mode_over_kx_and_k(tmp_path):
    """[modes] kx: sigma over (theta, nu_wall, kx, k, mode) in the complex build (chosen by itself), the kx = 0
    row the transverse modes, the kx row the oblique ones of `granslepc spectrum --kx`, and kx_max, k_max of
    the 2-D optimum (granslepc.studies.oblique) inside the map at point B."""
    import json

    import xarray as xr
    path = tmp_path / "job.toml"
    path.write_text(f"[flows]\ntheta = [{POINT_B[0]!r}]\nnu_wall = [{POINT_B[1]!r}]\n[modes]\n"
                    "k = [0.16, 0.2, 0.24]\nkx = [0.0, 0.04]\nnev = 1\n[solver]\nn = 300\nsigma_tol = 1e-6\n")
    out = tmp_path / "out.h5"
    r = subprocess.run([sys.executable, "-m", "granslepc", "sweep", str(path), "-o", str(out), "--quiet"],
                       capture_output=True, text=True, timeout=900)
    assert r.returncode == 0, r.stderr
    with xr.open_dataset(out, engine="h5netcdf") as ds:
        assert ds.sigma.dims == ("theta", "nu_wall", "kx", "k", "mode") and ds.kx.attrs["units"] == "1/d"
        sigma = ds.sigma.values[0, 0, :, :, 0]
        assert 0 < float(ds.kx_max.values[0, 0]) < 0.04 + 1e-12 and 0.16 <= float(ds.k_max.values[0, 0]) <= 0.24
        assert float(ds.growth_max.values[0, 0]) >= np.nanmax(sigma.real)
        transverse_max = float(ds.growth_max_transverse.values[0, 0])   # the kx = 0 row's own optimum in k
        assert np.nanmax(sigma[0].real) - 1e-9 <= transverse_max < float(ds.growth_max.values[0, 0])
        assert 0.16 <= float(ds.k_max_transverse.values[0, 0]) <= 0.24 and ds.k_max_transverse.attrs["units"] == "1/d"
    transverse = spectrum.compute(StabilityProblem(flow(*POINT_B), 0.2), nev=1,
                                  settings=Settings(n=300, sigma_tol=1e-6)).modes[0]
    assert abs(sigma[0, 1] - transverse.sigma) < 1e-6
    r = subprocess.run([sys.executable, "-m", "granslepc", "spectrum", "--theta", str(POINT_B[0]), "--nu-wall",
                        str(POINT_B[1]), "--k", "0.2", "--kx", "0.04", "--n", "300", "--sigma-tol", "1e-6", "--nev", "1",
                        "--json"], capture_output=True, text=True, timeout=600)
    lead = json.loads(r.stdout)["eigenvalues"][0]
    assert abs(sigma[1, 1] - complex(lead["re"], lead["im"])) < 1e-6
    assert commands.main(["plot", str(out), "-o", str(tmp_path / "fig"), "--quiet"]) == 0
    assert (tmp_path / "fig-oblique-0-0.png").stat().st_size > 10000


def test_oblique_overview_figure_of_a_multi_flow_sweep(tmp_path):
    """The overview over the flows of an oblique sweep: the most dangerous growth over (kx, k) and at kx = 0,
    and the tilt; drawn from the file's variables (here a small synthetic sweep), PNG and PDF."""
    import xarray as xr
    from PIL import Image

    from granslepc.io import plot
    h, nubar, kx, k = [9.0, 12.8], [0.1, 0.16, 0.22], [0.0, 0.04], [0.1, 0.2]
    rng = np.random.default_rng(0)
    sigma = rng.normal(size=(2, 3, 2, 2, 1)) * 0.05 + 1j * rng.normal(size=(2, 3, 2, 2, 1))
    ds = xr.Dataset({"sigma": (("h", "nubar", "kx", "k", "mode"), sigma),
                     "kind": (("h", "nubar", "kx", "k", "mode"), np.zeros(sigma.shape, dtype=np.int8)),   # physical
                     "growth_max": (("h", "nubar"), sigma.real.max(axis=(2, 3, 4))),
                     "kx_max": (("h", "nubar"), np.full((2, 3), 0.03)), "k_max": (("h", "nubar"), np.full((2, 3), 0.15))},
                    coords={"h": h, "nubar": nubar, "kx": kx, "k": k})
    written = plot._oblique_overview(ds, plot._pyplot(), "synthetic", str(tmp_path / "s"))
    assert sorted(os.path.basename(p) for p in written) == ["s-oblique-overview.pdf", "s-oblique-overview.png"]
    image = np.asarray(Image.open(tmp_path / "s-oblique-overview.png").convert("L"))
    assert image.shape[0] > 300 and image.shape[1] > 400 and image.std() > 10
