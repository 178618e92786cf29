import json
import os
import subprocess
import sys

import pytest

from conftest import POINT_B

pytestmark = pytest.mark.scalar

GRANSLEPC = [sys.executable, "-m", "granslepc"]


def run(args, cwd):
    return subprocess.run(GRANSLEPC + args, cwd=cwd, capture_output=True, text=True, timeout=600)


def test_version_and_info(tmp_path):
    r = run(["--version"], tmp_path)
    assert r.returncode == 0 and "granslepc" in r.stdout
    r = run(["info"], tmp_path)
    assert r.returncode == 0, r.stderr
    for key in ("petsc", "slepc", "petsc4py", "mpi4py", "h5py", "scalar_type", "direct_solvers"):
        assert key in r.stdout
    assert "mumps" in r.stdout


def test_baseflow_json(tmp_path):
    r = run(["baseflow", "--theta", str(POINT_B[0]), "--nu-wall", str(POINT_B[1]), "--json"], tmp_path)
    assert r.returncode == 0, r.stderr
    out = json.loads(r.stdout)
    assert set(out) == {"theta_deg", "nu_wall", "u_slip", "T_wall", "h", "nubar", "inverted"}
    assert abs(out["h"] - 12.8) < 1e-6 and abs(out["nubar"] - 0.13) < 1e-7 and out["inverted"]


def test_spectrum_json_and_hdf5(tmp_path):
    import h5py
    out = tmp_path / "s.h5"
    r = run(["spectrum", "--theta", str(POINT_B[0]), "--nu-wall", str(POINT_B[1]), "--k", "0.2", "--n", "200",
             "--json", "-o", str(out), "-eps_tol", "1e-11"], tmp_path)
    assert r.returncode == 0, r.stderr
    res = json.loads(r.stdout)
    lead = res["eigenvalues"][0]
    assert set(lead) >= {"re", "im", "error"} and lead["physical"]
    assert lead["re"] > 0.05 and abs(lead["im"]) > 0.05
    assert res["n"] == 200 and res["method"] == "fd"
    with h5py.File(out) as fh:
        assert fh["eigenvalues"][0].real == pytest.approx(lead["re"], rel=1e-12)
        assert fh["eigenfunctions/w"].shape == (len(res["eigenvalues"]), 200)
        assert fh["baseflow/nu0"].shape == (200,)
        for key in ("granslepc_version", "petsc_version", "slepc_version", "command_line", "e", "phi", "k", "n",
                    "method", "theta_deg", "nu_wall"):
            assert key in fh.attrs, key


BAD = [(["--e", "1.5"], "e must be in"), (["--e", "0"], "e must be in"), (["--phi", "0"], "phi must be"),
       (["--nu-wall", "0.7"], "nu_wall"), (["--nu-wall", "0"], "nu_wall"), (["--theta", "95"], "theta must be"),
       (["--theta", "0"], "theta must be"), (["--k", "-0.1"], "k must be"), (["--n", "10"], "n must be"),
       (["--method", "spline"], "method must be")]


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
