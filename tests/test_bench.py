"""The benchmarks' Python parts still run against the package (their numbers are measured by run/bench, not
here): one small solve of run/bench/spectrum.py."""
import os
import re
import subprocess
import sys

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def test_spectrum_benchmark_runs_a_small_solve():
    r = subprocess.run([sys.executable, os.path.join(ROOT, "run", "bench", "spectrum.py"), "solve", "100"],
                       capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr
    found = re.search(r"solve n +100 .*sigma \(?([-+0-9.e]+)([-+][0-9.e]+)j", r.stdout)
    assert found, r.stdout
    assert abs(complex(float(found[1]), float(found[2])) - (0.05898 + 0.07167j)) < 1e-3   # point B, n 100
