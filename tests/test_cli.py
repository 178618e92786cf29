import json
import os
import subprocess
import sys

import pytest

from conftest import POINT_B, assert_conventions
from granslepc.numerics import threads

GRANSLEPC = [sys.executable, "-m", "granslepc"]


def run(args, cwd):
    return subprocess.run(GRANSLEPC + args, cwd=cwd, capture_output=True, text=True, timeout=600)


@pytest.mark.scalar
def test_version_and_info(tmp_path):
    r = run(["--version"], tmp_path)
    assert r.returncode == 0 and "granslepc" in r.stdout
    r = run(["info"], tmp_path)
    assert r.returncode == 0, r.stderr
    for key in ("petsc", "slepc", "petsc4py", "mpi4py", "h5py", "scalar_type", "direct_solvers"):
        assert key in r.stdout
    assert "mumps" in r.stdout


def test_blas_threads_default_one_and_option(tmp_path):
    """One BLAS thread per process unless --threads says otherwise (granslepc.numerics.threads; the environment's
    setting: test_threads); a bad count is refused."""
    pytest.importorskip("threadpoolctl")
    bare = {k: v for k, v in os.environ.items() if k not in threads.ENVIRONMENT}
    for args, want in (([], "1"), (["--threads", "2"], "2")):
        r = subprocess.run(GRANSLEPC + args + ["info"], cwd=tmp_path, capture_output=True, text=True, env=bare)
        assert r.returncode == 0, r.stderr
        line = next(line for line in r.stdout.splitlines() if line.startswith("threads"))
        assert line.split()[2].rstrip(",") == want, line   # numpy's BLAS, the first library loaded
    r = run(["--threads", "0", "info"], tmp_path)
    assert r.returncode == 2 and "--threads must be an integer in [1, 1024]" in r.stderr


def test_baseflow_json(tmp_path):
    r = run(["baseflow", "--theta", str(POINT_B[0]), "--nu-wall", str(POINT_B[1]), "--json"], tmp_path)
    assert r.returncode == 0, r.stderr
    out = json.loads(r.stdout)
    assert set(out) == {"theta_deg", "nu_wall", "u_slip", "T_wall", "h", "nubar", "inverted"}
    assert abs(out["h"] - 12.8) < 1e-6 and abs(out["nubar"] - 0.13) < 1e-7 and out["inverted"]


@pytest.mark.scalar
def test_spectrum_json_and_hdf5(tmp_path):
    import h5py
    out = tmp_path / "s.h5"
    r = run(["spectrum", "--theta", str(POINT_B[0]), "--nu-wall", str(POINT_B[1]), "--k", "0.2", "--n", "200",
             "--nev", "2", "--json", "-o", str(out), "-eps_tol", "1e-11"], tmp_path)
    assert r.returncode == 0, r.stderr
    res = json.loads(r.stdout, parse_constant=lambda name: pytest.fail(f"bare {name} in the JSON"))
    lead = res["eigenvalues"][0]
    assert set(lead) >= {"re", "im", "error", "kind", "n"} and lead["kind"] == "physical"
    assert lead["re"] > 0.05 and lead["im"] > 0.05 and lead["error"] < 1e-8 * abs(complex(lead["re"], lead["im"]))
    assert res["n_levels"][0] == 200 and res["n"] == lead["n"] and res["method"] == "fd"
    assert res["tolerance"] == 1e-11 and res["all_converged"] and res["continuum"][0] < -1
    with h5py.File(out) as fh:
        assert fh["eigenvalues"][0].real == pytest.approx(lead["re"], rel=1e-12)
        assert fh["eigenfunctions/w"].shape == (len(res["eigenvalues"]), res["n"])
        assert fh["baseflow/nu0"].shape == (res["n"],) and fh["eigenfunctions/w"].dims[1][0].name == "/z"
        assert fh["kind"].attrs["flag_meanings"].split()[fh["kind"][0]] == "physical"
        for key in ("granslepc_version", "petsc_version", "slepc_version", "command_line", "e", "phi", "k",
                    "solver_n", "method", "theta_deg", "nu_wall", "paper_typos", "continuum_segment"):
            assert key in fh.attrs, key
        assert json.loads(fh.attrs["paper_typos"]) == []
    assert_conventions(out, (None, "eigenfunctions", "baseflow", "rejected"))


def test_spectrum_confirm_n_json_text_and_hdf5(tmp_path, capsys):
    """--confirm-n: each physical mode re-solved at that n, in the JSON, the text report and the file."""
    import h5py

    from granslepc.cli import commands
    args = ["spectrum", "--theta", str(POINT_B[0]), "--nu-wall", str(POINT_B[1]), "--k", "0.2", "--nev", "1",
            "--near", "0.05898060+0.07166607i", "--confirm-n", "2500"]
    assert commands.main([*args, "--json", "-o", str(tmp_path / "s.h5")]) == 0
    res = json.loads(capsys.readouterr().out, parse_constant=lambda name: pytest.fail(f"bare {name} in the JSON"))
    (c,) = res["confirmation"]
    lead = res["eigenvalues"][0]
    assert (c["re"], c["im"], c["n"]) == (lead["re"], lead["im"], 2500) and c["seconds"] > 0
    assert c["difference"] < 1e-10 and abs(complex(c["confirmed_re"], c["confirmed_im"]) - complex(
        lead["re"], lead["im"])) == pytest.approx(c["difference"], rel=1e-6)
    assert len(c["memory"]["peak_rss_mib"]) == 1
    with h5py.File(tmp_path / "s.h5") as fh:
        assert json.loads(fh.attrs["solver_confirmation"])[0]["n"] == 2500
    assert commands.main(args) == 0
    out = capsys.readouterr().out
    assert f"confirmed at n 2500: {lead['re']:.10f}" in out and "|difference|" in out


@pytest.mark.slow
@pytest.mark.scalar
@pytest.mark.parametrize("target", ["-0.03+0.06i", "-0.1"])
def test_petsc_options_override_and_are_reported(tmp_path, target):
    """-eps_target (negative, complex), -eps_nev and -eps_ncv are used and shown; an unused option is reported
    (in the JSON and as a warning); aimed into the continuum, no physical mode: exit 4 unless --allow-partial."""
    from conftest import STATIONARY
    r = run(["spectrum", "--theta", str(STATIONARY[0]), "--nu-wall", str(STATIONARY[1]), "--k", "0.4", "--n", "200",
             "--json", "-eps_target", target, "-eps_nev", "1", "-eps_ncv", "24", "-eps_foo", "3", "--allow-partial"],
            tmp_path)
    assert r.returncode == 0, r.stderr
    assert "warning: PETSc options that nothing used (misspelt?): -eps_foo 3" in r.stderr
    res = json.loads(r.stdout)
    assert res["source"] == "target" and res["nev"] == 1 and res["ncv"] == 24
    assert res["petsc_options_unused"] == ["-eps_foo 3"]
    if target == "-0.03+0.06i":   # the least-stable mode of this stable flow
        lead = res["eigenvalues"][0]
        assert abs(complex(lead["re"], lead["im"]) - (-0.03509 + 0.06158j)) < 1e-4 and lead["kind"] == "physical"
    else:   # aimed at the real axis inside the continuum: what it finds is the continuum
        assert all(e["kind"] != "physical" or abs(e["im"]) > 1e-3 for e in res["eigenvalues"])
        strict = run(["spectrum", "--theta", str(STATIONARY[0]), "--nu-wall", str(STATIONARY[1]), "--k", "0.4",
                      "--n", "200", "-eps_target", target, "-eps_nev", "1"], tmp_path)
        assert (strict.returncode == 4) == (not any(e["kind"] == "physical" for e in res["eigenvalues"]))
    bad = run(["spectrum", "--theta", str(STATIONARY[0]), "--nu-wall", str(STATIONARY[1]), "--k", "0.4",
               "--n", "100", "-st_type", "nosuch"], tmp_path)
    assert bad.returncode == 2 and "PETSc rejected" in bad.stderr and "-st_type nosuch" in bad.stderr


BAD = [(["--e", "1.5"], "--e must be a number in (0, 1]"), (["--e", "0"], "--e must be"), (["--phi", "0"], "phi must be"),
       (["--nu-wall", "0.7"], "nu_wall"), (["--nu-wall", "0"], "--nu-wall must be"), (["--theta", "95"], "theta must be"),
       (["--theta", "0"], "theta must be"), (["--k", "-0.1"], "k must be"), (["--n", "10"], "n must be"),
       (["--method", "spline"], "--method: invalid choice"), (["--paper-typo", "eq9"], "--paper-typo: invalid choice")]


@pytest.mark.parametrize("change, message", BAD)
def test_bad_input_exits_2_and_writes_nothing(tmp_path, change, message):
    args = {"--e": "0.6", "--phi": "0.05", "--theta": "21.27", "--nu-wall": "0.0615", "--k": "0.2", "--n": "100",
            "--method": "fd"}
    args.update(dict(zip(change[::2], change[1::2])))
    out = tmp_path / "bad.h5"
    r = run(["spectrum", *sum(args.items(), ()), "-o", str(out)], tmp_path)
    assert r.returncode == 2, (r.stdout, r.stderr)
    assert message in r.stderr
    assert not os.listdir(tmp_path)


@pytest.mark.slow
def test_atlas_hdf5_and_figures(tmp_path):
    import h5py
    out = tmp_path / "atlas.h5"
    r = run(["atlas", "--theta-range", "18", "21", "--n-theta", "3", "--nu-wall-range", "0.02", "0.3",
             "--n-nu-wall", "4", "--n-profiles", "2", "-o", str(out), "--json"], tmp_path)
    assert r.returncode == 0, r.stderr
    summary = json.loads(r.stdout)
    assert {"theta_min_deg", "theta_max_deg", "inverted_exists", "inverted_boundary"} <= set(summary)
    assert "atlas rows" in r.stderr  # progress on rank 0
    with h5py.File(out) as fh:
        assert fh["h"].shape == (3, 4) and fh["h"].dims[0][0].name == "/theta_deg"
        assert fh["nubar"].dims[1][0].name == "/nu_wall" and fh["profiles/nu0"].shape[0] >= 1
        assert fh.attrs["granslepc_version"] and fh.attrs["e"] == 0.6
        assert fh["status"].attrs["flag_meanings"].split()[0] == "flow"
    assert_conventions(out, (None, "profiles"))
    r = run(["plot", str(out), "-o", str(tmp_path / "fig")], tmp_path)
    assert r.returncode == 0, r.stderr
    for name in ("fig-fig2.png", "fig-fig2.pdf", "fig-fig3.png", "fig-fig3.pdf"):
        assert (tmp_path / name).stat().st_size > 1000


@pytest.mark.parametrize("args, message", [
    (["--n-theta", "1"], "n_theta"),
    (["--nu-wall-range", "0.1", "0.7"], "nu-wall-range"),
    (["--theta-range", "30", "20"], "--theta-range must satisfy MIN < MAX"),
    (["--phi", "-1"], "phi")])
def test_atlas_bad_input_exits_2_and_writes_nothing(tmp_path, args, message):
    out = tmp_path / "atlas.h5"
    r = run(["atlas", *args, "-o", str(out)], tmp_path)
    assert r.returncode == 2 and message in r.stderr and not list(tmp_path.iterdir()), r.stderr


@pytest.mark.slow
def test_demo_writes_its_files(tmp_path):
    """The demo builds its run from the spectrum command's own options (point B at a small n)."""
    r = run(["demo", "-o", str(tmp_path / "out" / "demo"), "--n", "200"], tmp_path)   # as run/demo: out/ made too
    assert r.returncode == 0, r.stderr
    assert sorted(os.listdir(tmp_path / "out" / "demo")) == ["demo.h5", "demo.png"]
    assert "physical" in r.stdout


def _options(parser):
    import argparse
    for action in parser._actions:
        if isinstance(action, argparse._SubParsersAction):
            for name, sub in action.choices.items():
                yield from ((name, a) for a in sub._actions)


def test_every_option_shows_its_units_or_choices_and_default():
    """--help of every command: a numeric option gives its range and units (from the validation table), a
    text option its choices or what it is (a path, a complex sigma), and each gives its default."""
    from granslepc.cli import parser
    problems = []
    for command, action in _options(parser.build_parser()):
        if action.nargs == 0 or action.dest == "help":
            continue
        text = action.help or ""
        if action.type in (int, float) and action.choices is None:
            ok = text.endswith("]") and "; " in text.rsplit("[", 1)[-1]
        else:
            ok = action.choices is not None or any(word in text for word in ("path", "sqrt(g/d)"))
        has_default = (action.default in (None, [], False) or action.required or "default" in text)
        if not (ok and has_default):
            problems.append(f"{command} {action.option_strings or action.dest}: {text!r}")
    assert not problems, "\n".join(problems)


def test_help_lists_the_exit_codes(tmp_path):
    r = run(["--help"], tmp_path)
    assert r.returncode == 0 and "exit codes:" in r.stdout
    for code in (0, 1, 2, 3, 4, 130, 143):
        assert f"  {code:3d}  " in r.stdout
