"""The user contract under bad input (issue "user contract", item 8): for each category, the exit code, a
message that names the parameter, no file left behind, no traceback; serially, and a few under mpirun -n 2
(one message, the same code on every rank). Signals during a write leave no temporary file."""
import os
import signal
import subprocess
import sys
import textwrap

import pytest

from conftest import POINT_B, clean_env, mpirun
from test_cli import GRANSLEPC, run

FLOW = ["--theta", str(POINT_B[0]), "--nu-wall", str(POINT_B[1])]
SPEC = ["spectrum", *FLOW, "--k", "0.2"]
MODE = ["mode", *FLOW, "--k", "0.2"]
# (arguments, exit code, words the message must contain); "{tmp}" is the test's folder
CASES = [
    (["atlas", "--theta-range", "nan", "20", "-o", "out.h5"], 2, "--theta-range"),
    (["atlas", "--nu-wall-range", "0.1", "nan", "-o", "out.h5"], 2, "--nu-wall-range"),
    (["atlas", "--nu-wall-range", "0", "0.5", "-o", "out.h5"], 2, "--nu-wall-range"),
    (["atlas", "--theta-range", "30", "20"], 2, "MIN < MAX"),
    (["atlas", "--n-theta", "0"], 2, "--n-theta"),
    ([*SPEC, "-o", ""], 2, "--output must be a path"),
    ([*SPEC, "-o", "adir"], 2, "is a folder"),
    ([*SPEC, "-o", "nosuchdir/out.h5"], 2, "does not exist"),
    ([*SPEC, "--nev", "100000"], 2, "--nev"),
    ([*SPEC, "--n", "1000000000"], 2, "--n "),
    ([*SPEC, "--method", "cheb", "--n", "100000"], 2, "GiB"),
    ([*SPEC, "--n", "20000", "--max-memory", "0.01"], 2, "--max-memory"),
    ([*SPEC, "--confirm-n", "10"], 2, "--confirm-n"),
    ([*SPEC, "--confirm-n", "100000", "--max-memory", "0.2"], 2, "--confirm-n 100000"),
    ([*SPEC, "--target", "nan"], 2, "eigenvalue must be finite"),
    ([*SPEC, "--target", "inf"], 2, "eigenvalue must be"),
    ([*SPEC, "--target", "0.1", "--near", "0.2"], 2, "not both"),
    ([*SPEC, "--z-max", "inf"], 2, "--z-max"),
    ([*SPEC, "--z-max", "50", "--z-h", "60"], 2, "--z-h"),
    (["spectrum", *FLOW, "--k", "1e-300"], 2, "--k"),
    (["spectrum", *FLOW, "--k", "-1"], 2, "--k"),
    (["baseflow", "--theta", "21", "--nu-wall", "0.06", "--phi", "1e308"], 2, "--phi"),
    (["baseflow", "--theta", "21", "--nu-wall", "0.06", "--e", "1.5"], 2, "--e "),
    (["baseflow", "--theta", "21", "--nu-wall", "0.06", "--nu-m", "0.9"], 2, "--nu-m"),
    (["baseflow", "--theta", "21", "--nu-wall", "0.7"], 2, "nu_wall"),
    (["baseflow", "--theta", "95", "--nu-wall", "0.06"], 2, "--theta"),
    (["baseflow", "--h", "12.8"], 2, "--nubar"),
    (["baseflow", "--h", "12.8", "--nubar", "0.13", "--guess", "21.27", "-0.06"], 2, "--guess"),
    (["baseflow", "--h", "-3", "--nubar", "0.1"], 2, "--h"),
    (["baseflow", "--theta", "89", "--nu-wall", "0.06"], 3, "no steady flow"),
    ([*SPEC, "-eps_nev", "abc"], 2, "-eps_nev"),
    ([*SPEC, "--n", "100", "-st_type", "nosuch"], 2, "-st_type nosuch"),
    ([*SPEC, "--order", "7"], 2, "order"),
    ([*SPEC, "--n", "10"], 2, "--n "),
    ([*SPEC, "--sigma-tol", "0"], 2, "--sigma-tol"),
    ([*SPEC, "--n-max", "100"], 2, "--n-max"),
    ([*SPEC, "--gravity", "-1"], 2, "--gravity"),
    ([*SPEC, "--dissipation", "nan"], 2, "--dissipation"),
    ([*SPEC, "--scout-n", "5"], 2, "--scout-n"),
    ([*SPEC, "--method", "spline"], 2, "--method"),
    ([*SPEC, "--paper-typo", "eq9"], 2, "--paper-typo"),
    (["dispersion", *FLOW, "--k-min", "0.5", "--k-max", "0.1"], 2, "--k-min"),
    (["dispersion", *FLOW, "--nk", "0"], 2, "--nk"),
    (["critical", "--h", "0"], 2, "--h"),
    (["critical", "--h", "12.8", "--nubar-window", "0.3", "0.1"], 2, "--nubar-window"),
    (["critical", "--h", "12.8", "--n-scan", "1"], 2, "--n-scan"),
    (["sweep", "nosuch.toml", "-o", "out.h5"], 2, "nosuch.toml"),
    (["sweep", "text.txt", "-o", "out.h5"], 2, "job file"),
    ([*MODE, "--which", "-1"], 2, "--which"),
    ([*MODE, "--n-y", "1"], 2, "--n-y"),
    ([*MODE, "--wavelengths", "0"], 2, "--wavelengths"),
    (["plot", "text.txt"], 2, "not an HDF5 file"),
    (["plot", "empty.h5"], 2, "not an HDF5 file"),
    (["plot", "adir"], 2, "is a folder"),
    (["plot", "nosuch.h5"], 2, "does not exist"),
    (["demo", "-o", "text.txt"], 2, "is a file"),
    (["demo", "-o", "text.txt/out/demo"], 2, "lies under the file"),
    (["nosuchcommand"], 2, "invalid choice"),
]
FIXTURES = ("adir", "text.txt", "empty.h5")


def _prepare(folder):
    (folder / "adir").mkdir()
    (folder / "text.txt").write_text("hello\n")
    (folder / "empty.h5").write_bytes(b"")


def _check(r, code, words, folder):
    assert r.returncode == code, (r.returncode, r.stderr)
    assert words in r.stderr, r.stderr
    assert "Traceback" not in r.stderr + r.stdout
    assert sorted(os.listdir(folder)) == sorted(FIXTURES)            # nothing written, no temporary file
    assert os.listdir(folder / "adir") == []


@pytest.mark.slow
@pytest.mark.parametrize("args, code, words", CASES, ids=[" ".join(c[0])[:60] for c in CASES])
def test_bad_input(tmp_path, args, code, words):
    _prepare(tmp_path)
    _check(run(args, tmp_path), code, words, tmp_path)


@pytest.mark.slow
@pytest.mark.parametrize("index", [0, 8, 27, 29])
def test_bad_input_under_mpirun(tmp_path, index):
    """Under mpirun -n 2: the same code, and the message printed once."""
    args, code, words = CASES[index]
    _prepare(tmp_path)
    r = subprocess.run(mpirun(*GRANSLEPC[1:], *args), cwd=tmp_path, capture_output=True, text=True, timeout=600,
                       env=clean_env())
    _check(r, code, words, tmp_path)
    assert r.stderr.count("granslepc: ") == 1, r.stderr


@pytest.mark.parametrize("signum, code", [(signal.SIGTERM, 143), (signal.SIGINT, 130), (signal.SIGHUP, 129),
                                          (signal.SIGQUIT, 131)])
def test_a_signal_during_a_write_leaves_no_file(tmp_path, signum, code):
    """The command line's handler (cli.process.SIGNALS: exit 128 + signum; SIGINT as Ctrl-C) unwinds an atomic write
    in progress: neither the target nor the temporary file remains."""
    script = textwrap.dedent(f"""
        import os, signal, sys, time
        from granslepc.cli import process
        from granslepc.files import atomic_path
        signal.signal({int(signum)}, process.signalled)
        try:
            with atomic_path("out.h5") as tmp:
                with open(tmp, "wb") as fh:
                    fh.write(b"x" * 100000)
                os.kill(os.getpid(), {int(signum)})
                time.sleep(30)
        except KeyboardInterrupt:
            sys.exit(130)
    """)
    r = subprocess.run([sys.executable, "-c", script], cwd=tmp_path, capture_output=True, text=True, timeout=60)
    assert r.returncode == code, r.stderr
    assert os.listdir(tmp_path) == []


def test_internal_error_is_one_line_with_exit_1_and_a_traceback_with_debug(tmp_path, monkeypatch):
    """An internal failure is not bad input: exit 1, one line; --debug shows the traceback."""
    from granslepc.cli import commands

    def broken(a, petsc_argv):
        raise ZeroDivisionError("a bug")
    monkeypatch.setitem(commands.COMMANDS, "baseflow", broken)
    assert commands.main(["baseflow", "--theta", "21", "--nu-wall", "0.06"]) == 1
    with pytest.raises(ZeroDivisionError):
        commands.main(["--debug", "baseflow", "--theta", "21", "--nu-wall", "0.06"])
