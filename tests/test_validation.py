"""One validation for the command line, the job files and the Python API (granslepc.ranges's tables): job-file
keys refused as the options of the same name are, with the key named, before anything is allocated; a sweep
whose every task failed exits 5; the API raises InputError naming the parameter; internal errors under MPI
print once; a signal to one rank of an MPI sweep ends every rank with 128 + signum, and --resume completes it."""
import json
import math
import os
import signal
import subprocess
import sys
import time
import tracemalloc

import numpy as np
import pytest

import granslepc
from conftest import POINT_B, clean_env, mpirun, point_b_job, signal_one_rank
from granslepc import ranges
from granslepc.cli import commands, parser, process
from granslepc.errors import InputError
from granslepc.flows.baseflow import NoSteadyFlow
from granslepc.jobs import runner, spec as job

FLOWS = "[flows]\nh = [10.0]\nnubar = [0.1]\n[modes]\nk = [0.2]\n"


def test_the_command_line_offers_the_library_s_choices():
    sub = next(a for a in parser.build_parser()._actions if a.dest == "command").choices["spectrum"]
    for dest in ("method", "order", "farfield", "grid"):
        assert next(a for a in sub._actions if a.dest == dest).choices == ranges.CHOICES[dest]


@pytest.mark.parametrize("text, message", [
    ("[solver]\norder = 7\n" + FLOWS, "[solver] order must be one of 2, 4, 6, 8, 10, got 7"),
    ("[solver]\norder = \"8\"\n" + FLOWS, "[solver] order must be one of 2, 4, 6, 8, 10, got '8'"),
    ("[solver]\norder = 8.0\n" + FLOWS, "[solver] order must be one of 2, 4, 6, 8, 10, got 8.0"),
    ("[solver]\nmethod = \"spectral\"\n" + FLOWS, "[solver] method must be one of fd, cheb, mdcheb, got 'spectral'"),
    ("[solver]\nfarfield = \"far\"\n" + FLOWS, "[solver] farfield must be one of exact, paper, got 'far'"),
    ("[solver]\ngrid = \"uniform\"\n" + FLOWS, "[solver] grid must be one of malik, adapted, got 'uniform'"),
    ("[solver]\nn = 2000000\n" + FLOWS, "[solver] n must be an integer in [16, 1e+06] (grid points), got 2000000"),
    ("[solver]\nn_max = 800.5\n" + FLOWS, "[solver] n_max must be an integer in [16, 1e+06]"),
    ("[solver]\nscout_n = \"100\"\n" + FLOWS, "[solver] scout_n must be an integer in [40, 2000]"),
    ("[flows]\nh = [10.0]\nnubar = [0.1]\n[modes]\nk = [1e-300]\n",
     "[modes] k must be a number in [0.0001, 100] (wavenumber in 1/d), got 1e-300"),
    ("[flows]\nh = [1e6]\nnubar = [0.1]\n[modes]\nk = [0.2]\n",
     "[flows] h must be a number in [1, 5000) (flow thickness in d), got 1000000.0"),
    ("[flows]\nh = [10.0]\nnubar = [\"0.1\"]\n[modes]\nk = [0.2]\n", "[flows] nubar must be a number in (0, 0.7405)"),
    ("[flows]\ntheta = [95.0]\nnu_wall = [0.1]\n[modes]\nk = [0.2]\n", "[flows] theta must be a number in (0, 90)"),
    ("[flows]\ntheta = [20.0]\nnu_wall = [0.1]\n[modes]\nk = [0.2]\nkx = [0.0, 200.0]\n",
     "[modes] kx must be a number in [-100, 100]"),
    ("[flows]\nh = [10.0]\nnubar = [0.1]\n[modes]\nk = [0.2]\nnev = 51\n", "[modes] nev must be an integer in [1, 50]"),
    ("[flows]\nh = {min = 2, max = 30, n = 1000000000}\nnubar = [0.1]\n[modes]\nk = [0.2]\n",
     "[flows] h.n must be an integer in [1, 100000] (points of the grid), got 1000000000"),
    ("[flows]\nh = {min = 2, max = 30, n = 3.0}\nnubar = [0.1]\n[modes]\nk = [0.2]\n", "[flows] h.n must be an integer"),
    ("[flows]\nh = {min = 0.5, max = 30, n = 3}\nnubar = [0.1]\n[modes]\nk = [0.2]\n",
     "[flows] h.min must be a number in [1, 5000)"),
    ("[flows]\nh = {min = 2, max = 30, n = 400}\nnubar = {min = 0.05, max = 0.3, n = 300}\n[modes]\nk = [0.2]\n",
     "the job has 120000 tasks, more than 100000"),
    ("[material]\nphi = \"0.05\"\n" + FLOWS, "[material] phi must be a number in (0, 1] (specularity coefficient)"),
    ("[material]\nnu_m = 0.8\n" + FLOWS, "[material] nu_m must be a number in (0, 0.7405]"),
    ("[critical]\nh = [8.0]\nnubar_window = [0.1, 0.9]\n", "[critical] nubar_window must be a number in [0, 0.7405]"),
    ("[critical]\nh = [8.0]\nn_scan = 1\n", "[critical] n_scan must be an integer in [2, 200]"),
    ("[marginal]\nstart = [{h = 9.0, nubar = 0.16, k_c = 1e3}]\nh = [8.0]\n",
     "[marginal] start[0].k_c must be a number in [0.0001, 100]"),
    ("[mechanism]\ngravity = \"1\"\n" + FLOWS, "[mechanism] gravity must be a number in [0, 100]"),
])
def test_job_file_values_pass_the_command_line_checks_and_exit_2(tmp_path, capsys, text, message):
    path, out = tmp_path / "job.toml", tmp_path / "out.h5"
    path.write_text(text)
    assert commands.main(["sweep", str(path), "-o", str(out)]) == 2
    err = capsys.readouterr().err
    assert err.startswith(f"granslepc: error: {message}") and err.count("\n") == 1, err
    assert os.listdir(tmp_path) == ["job.toml"]


def test_a_grid_is_checked_before_it_is_allocated():
    text = "[flows]\nh = {min = 2, max = 30, n = 100000000}\nnubar = [0.1]\n[modes]\nk = [0.2]\n"
    tracemalloc.start()
    with pytest.raises(job.JobError, match=r"\[flows\] h.n must be an integer in \[1, 100000\]"):
        job.parse(text)
    peak = tracemalloc.get_traced_memory()[1]
    tracemalloc.stop()
    assert peak < 2 ** 20   # a linspace of 1e8 points is 800 MB


def test_a_job_s_resolution_meets_the_same_memory_limit_as_the_command_line_s(tmp_path, capsys, monkeypatch):
    monkeypatch.setattr(ranges, "machine_memory", lambda: 2.0 ** 30)   # limit: 0.8 GiB
    n = 40000   # FD order 8: 5 x 8 bytes x (10 n unknowns) x (4 x 25 + 1) = 1.505 GiB
    path = tmp_path / "job.toml"
    path.write_text(f"[solver]\nn = {n}\n" + FLOWS)
    assert commands.main(["sweep", str(path), "-o", str(tmp_path / "out.h5")]) == 2
    from_job = capsys.readouterr().err
    assert f"[solver] n {n} (up to n = {n}) with method fd needs about 1.51 GiB, more than the limit of 0.8 GiB" \
        in from_job
    assert commands.main(["spectrum", "--theta", "20", "--nu-wall", "0.1", "--k", "0.2", "--n", str(n)]) == 2
    from_cli = capsys.readouterr().err
    assert f"--n {n} (up to n = {n}) with method fd needs about 1.51 GiB, more than the limit of 0.8 GiB" in from_cli
    path.write_text(f"[solver]\nn = {n // 2}\n" + FLOWS)   # 0.752 GiB: within the limit
    assert job.load(str(path)).settings.n == n // 2


def _two_flow_job(tmp_path):
    path = tmp_path / "job.toml"
    path.write_text(f"[flows]\ntheta = [{POINT_B[0]!r}]\nnu_wall = [0.05, {POINT_B[1]!r}]\n[modes]\nk = [0.2]\n")
    return path


def test_a_sweep_whose_every_task_failed_exits_5_and_says_why(tmp_path, capsys, caplog, monkeypatch):
    def broken(job, task):
        raise RuntimeError(f"broken solver at nu_wall {task.params['nu_wall']:g}")
    monkeypatch.setattr(runner, "_flow_of", broken)
    out = tmp_path / "out.h5"
    assert commands.main(["sweep", str(_two_flow_job(tmp_path)), "-o", str(out), "--quiet"]) == 5
    err = capsys.readouterr().err
    assert "granslepc: error: every task of the sweep failed (2;" in err and str(out) in err
    warning = [r.getMessage() for r in caplog.records if r.levelname == "WARNING"]
    assert warning == ["2 of 2 task(s) failed: RuntimeError: broken solver at nu_wall 0.05 | "
                       "RuntimeError: broken solver at nu_wall 0.06148"], warning
    assert out.exists() and not os.path.exists(str(out) + ".parts")
    assert "5  sweep: every task failed" in parser.build_parser().format_help()


def test_a_sweep_with_some_failures_exits_0_with_a_warning(tmp_path, caplog, monkeypatch):
    def half(job, task):
        if task.params["nu_wall"] == 0.05:
            raise RuntimeError("broken")
        raise NoSteadyFlow("outside")
    monkeypatch.setattr(runner, "_flow_of", half)
    assert commands.main(["sweep", str(_two_flow_job(tmp_path)), "-o", str(tmp_path / "o.h5"), "--quiet"]) == 0
    assert [r.getMessage() for r in caplog.records if r.levelname == "WARNING"] == \
        ["1 of 2 task(s) failed: RuntimeError: broken"]


@pytest.fixture(scope="module")
def point_b():
    return granslepc.flow(theta=POINT_B[0], nu_wall=POINT_B[1])


@pytest.mark.parametrize("kwargs, message", [
    ({"theta": "21", "nu_wall": 0.06}, "theta must be a number in (0, 90) (inclination in degrees), got '21'"),
    ({"theta": 21.0, "nu_wall": math.nan}, "nu_wall must be a number in (0, 0.7405)"),
    ({"h": 12.8, "nubar": [0.13]}, "nubar must be a number in (0, 0.7405) (mean density), got [0.13]"),
    ({"h": 1e6, "nubar": 0.13}, "h must be a number in [1, 5000)"),
    ({"theta": 21.0, "nu_wall": 0.06, "restitution": 0.6}, "unknown material parameter(s) ['restitution']"),
    ({"theta": 21.0, "nu_wall": 0.06, "g0": "vdw"}, "g0 must be one of"),
])
def test_flow_raises_input_error_naming_the_parameter(kwargs, message):
    with pytest.raises(InputError) as info:
        granslepc.flow(**kwargs)
    assert str(info.value).startswith(message), info.value


@pytest.mark.parametrize("kwargs, message", [
    ({"k": 0.2, "target": math.nan}, "target: an eigenvalue must be finite, got nan"),
    ({"k": 0.2, "near": [0.05, "x"]}, "near: an eigenvalue must be a number like -0.03+0.06i, got 'x'"),
    ({"k": 1e6}, "k must be a number in [0.0001, 100] (wavenumber in 1/d), got 1000000.0"),
    ({"k": "0.2"}, "k must be a number in [0.0001, 100]"),
    ({"k": 0.2, "scalar": "quaternion"}, "scalar must be one of real, complex, got 'quaternion'"),
    ({"k": 0.2, "order": 7}, "order must be one of 2, 4, 6, 8, 10, got 7"),
    ({"k": 0.2, "method": "spectral"}, "method must be one of fd, cheb, mdcheb, got 'spectral'"),
    ({"k": 0.2, "farfield": "far"}, "farfield must be one of exact, paper, got 'far'"),
    ({"k": 0.2, "grid": "uniform"}, "grid must be one of malik, adapted, got 'uniform'"),
    ({"k": 0.2, "nev": 0}, "nev must be an integer in [1, 50] (number of modes), got 0"),
    ({"k": 0.2, "n_max": 10 ** 7}, "n_max must be an integer in [16, 1e+06]"),
    ({"k": 0.2, "sigma_tol": 0.0}, "sigma_tol must be a number in [1e-14, 1]"),
    ({"k": 0.2, "gravity": -1.0}, "gravity must be a number in [0, 100]"),
    ({"k": 0.2, "shift": 1.0}, "unknown option(s) ['shift']"),
])
def test_eigenmodes_raises_input_error_naming_the_parameter(point_b, kwargs, message):
    with pytest.raises(InputError) as info:
        granslepc.eigenmodes(point_b, **kwargs)
    assert str(info.value).startswith(message), info.value


def test_eigenmodes_refuses_what_is_not_a_flow():
    with pytest.raises(InputError, match=r"^flow must be a baseflow.BaseFlow \(what granslepc.flow returns\), got dict"):
        granslepc.eigenmodes({"theta": 21.0}, k=0.2)


def test_the_memory_limit_holds_for_the_api_too(point_b, monkeypatch):
    monkeypatch.setattr(ranges, "machine_memory", lambda: 2.0 ** 30)
    with pytest.raises(InputError, match=r"^n 40000 \(up to n = 40000\) with method fd needs about 1.51 GiB"):
        granslepc.eigenmodes(point_b, k=0.2, n=40000)


@pytest.mark.parametrize("args, message", [
    (["--target", "nan"], "--target: an eigenvalue must be finite, got 'nan'"),
    (["-eps_target", "nan"], "--target: an eigenvalue must be finite, got 'nan'"),
    (["--target=-inf"], "--target: an eigenvalue must be finite, got '-inf'"),
    (["--near", "0.05", "1e400"], "--near: an eigenvalue must be finite, got '1e400'"),
    (["--target", "0.1+"], "--target: an eigenvalue must be a number like -0.03+0.06i, got '0.1+'"),
])
def test_every_command_line_message_names_its_option(capsys, args, message):
    assert commands.main(["spectrum", "--theta", "20", "--nu-wall", "0.1", "--k", "0.2", *args]) == 2
    assert capsys.readouterr().err == f"granslepc: error: {message}\n"


def _stderr_of(code):
    env = {k: v for k, v in clean_env().items() if not k.startswith("NUMEXPR_")}
    return subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env, timeout=120).stderr


def test_no_numexpr_note_on_the_command_line_s_log():
    assert "NumExpr defaulting to" in _stderr_of("import logging; logging.basicConfig(level=logging.INFO); "
                                                 "import numexpr")   # the note this silences
    err = _stderr_of("from granslepc.cli import process; process.configure_logging(False); import logging, numexpr; "
                     "logging.getLogger('granslepc').info('ours')")
    assert "NumExpr" not in err and "granslepc[0] INFO granslepc: ours" in err


def test_a_reader_that_goes_away_ends_the_command_quietly_with_141():
    """`granslepc spectrum ... | head`: PETSc's signal handler would take SIGPIPE for a crash (its banner, then
    MPI_ABORT 59); Python's is kept, and the closed output ends the command silently with 128 + SIGPIPE."""
    proc = subprocess.Popen([sys.executable, "-m", "granslepc", "spectrum", "--h", "10", "--nubar", "0.15", "--k",
                             "0.25", "--nev", "1", "--n", "100", "--n-max", "100", "--sigma-tol", "1"],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, env=clean_env(), text=True)
    proc.stdout.close()   # before anything is printed
    err = proc.stderr.read()
    assert proc.wait(timeout=120) == 128 + signal.SIGPIPE == 141 and process.EXIT_CODES[141]
    assert "PETSC ERROR" not in err and "Traceback" not in err and "BrokenPipe" not in err, err


FAIL = ("import sys; from mpi4py import MPI; from granslepc.cli import commands as cli; comm = MPI.COMM_WORLD; "
        "cli.COMMANDS['info'] = lambda a, p: 1 / 0 if comm.Get_rank() in {ranks} else comm.Barrier(); "
        "sys.exit(cli.main(['info']))")


@pytest.mark.slow
@pytest.mark.parametrize("ranks", [(0, 1), (1,)])
def test_an_internal_error_under_mpi_prints_once_and_ends_every_rank(ranks):
    start = time.time()
    r = subprocess.run(mpirun("-c", FAIL.format(ranks=set(ranks))), capture_output=True, text=True,
                       env=clean_env(), timeout=120)
    lines = [line for line in r.stderr.splitlines() if "internal error" in line]
    assert r.returncode == 1 and time.time() - start < 30, r.stderr
    assert lines == [f"granslepc: internal error on rank {ranks[0]}: ZeroDivisionError: division by zero "
                     "(--debug shows the traceback)"], r.stderr


SIGNAL_JOB = point_b_job([21.0, POINT_B[0]])


def _journaled(out, tasks):
    """ready() for signal_one_rank: OUT's journal exists and holds at least `tasks` records."""
    parts = str(out) + ".parts"
    return lambda: os.path.isdir(parts) and sum(n.startswith("task-") for n in os.listdir(parts)) >= tasks


@pytest.mark.slow
def test_sigterm_to_one_rank_ends_the_mpi_sweep_and_resume_completes_it(tmp_path):
    import xarray as xr
    (tmp_path / "job.toml").write_text(SIGNAL_JOB)
    out, whole = tmp_path / "out.h5", tmp_path / "whole.h5"
    code, seconds, err = signal_one_rank(tmp_path / "job.toml", out, signal.SIGTERM, _journaled(out, 1))
    assert code == 143 and seconds is not None and seconds < 30, (code, seconds, err)
    assert "granslepc: rank 1 terminated by SIGTERM: aborting every rank" in err
    parts = str(out) + ".parts"
    records = [n for n in os.listdir(parts) if n.startswith("task-") and n.endswith(".json")]
    assert 1 <= len(records) < 4 and not out.exists()
    for name in records:   # whole, readable records
        with open(os.path.join(parts, name)) as fh:
            assert json.load(fh)["status"] == "done"
    resumed = subprocess.run(mpirun("-m", "granslepc", "sweep", str(tmp_path / "job.toml"), "-o", str(out),
                                     "--resume"), capture_output=True, text=True, env=clean_env(), timeout=600)
    assert resumed.returncode == 0, resumed.stderr
    assert f"{4 - len(records)} task(s) of 4 to run" in resumed.stderr
    assert commands.main(["sweep", str(tmp_path / "job.toml"), "-o", str(whole), "--quiet"]) == 0
    a, b = (xr.open_dataset(p, engine="h5netcdf") for p in (out, whole))
    assert (a.status.values == 0).all() and (b.status.values == 0).all()
    np.testing.assert_allclose(a.sigma.values, b.sigma.values, rtol=1e-9)


@pytest.mark.slow
@pytest.mark.parametrize("signum, code", [(signal.SIGINT, 130), (signal.SIGHUP, 129), (signal.SIGQUIT, 131)])
def test_int_hup_quit_to_one_rank_end_the_mpi_sweep_with_128_plus_signum(tmp_path, signum, code):
    (tmp_path / "job.toml").write_text(SIGNAL_JOB)
    out = tmp_path / "out.h5"
    got, seconds, err = signal_one_rank(tmp_path / "job.toml", out, signum, _journaled(out, 0))
    assert got == code and seconds is not None and seconds < 30, (got, seconds, err)
    assert f"rank 1 terminated by {signal.Signals(signum).name}" in err


def test_the_readme_s_exit_code_table_is_the_command_line_s():
    readme = open(os.path.join(os.path.dirname(os.path.dirname(os.path.abspath(__file__))), "README.md")).read()
    table = readme[readme.index("| code | meaning |"):].split("\n\n", 1)[0]
    codes = [int(line.split("|")[1]) for line in table.splitlines()[2:]]
    assert codes == sorted(process.EXIT_CODES), codes
