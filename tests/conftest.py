import functools
import os
import shutil
import signal
import subprocess
import sys
import time

import pytest

from granslepc.flows import baseflow
from granslepc.numerics import petsc as petsc_env, threads
from granslepc.physics.model import Material

threads.limit(1)   # as the CLI does (granslepc.numerics.threads): one BLAS thread per process, MPI ranks included

# (theta, nu0(0)) of the paper's points, from the (h, nubar) inversion (tests/test_baseflow.py checks them)
POINT_B = (21.27094330197979, 0.06148000864613681)        # h 12.8, nubar 0.13
PROPAGATING = (20.522976576492443, 0.0952415015212075)    # h 10, nubar 0.13
STATIONARY = (20.477163411318703, 0.10839567821185052)    # h 8, nubar 0.23


def clean_env():
    """The environment without the MPI singleton's variables of this (pytest) process: a child mpirun that
    inherits them takes itself for a rank of this process's job (and fails silently)."""
    return {k: v for k, v in os.environ.items() if not k.startswith(("OMPI_", "PMIX_", "PMI_"))}


def mpirun(*args):
    """The command line `mpirun -n 2 python ARGS` (as root too); the test is skipped without mpirun."""
    launcher = shutil.which("mpirun")
    if launcher is None:
        pytest.skip("needs mpirun")
    cmd = [launcher, "-n", "2"] + (["--allow-run-as-root"] if os.geteuid() == 0 else [])
    return cmd + ["--oversubscribe", sys.executable, *args]


def ranks_of(pid):
    """rank -> pid of the processes mpirun `pid` started (its children, by their OMPI_COMM_WORLD_RANK)."""
    ranks = {}
    for entry in os.listdir("/proc"):
        try:
            with open(f"/proc/{entry}/stat") as fh:
                parent = int(fh.read().rsplit(")", 1)[1].split()[1])
            if parent != pid:
                continue
            with open(f"/proc/{entry}/environ", "rb") as fh:
                env = dict(item.split(b"=", 1) for item in fh.read().split(b"\0") if b"=" in item)
        except (OSError, ValueError):
            continue
        if b"OMPI_COMM_WORLD_RANK" in env:
            ranks[int(env[b"OMPI_COMM_WORLD_RANK"])] = int(entry)
    return ranks


def gone(group, timeout=10.0) -> bool:
    """Whether every process of the process group `group` has ended within `timeout` seconds."""
    deadline = time.time() + timeout
    while time.time() < deadline:
        try:
            os.killpg(group, 0)
        except ProcessLookupError:
            return True
        time.sleep(0.05)
    return False


def signal_one_rank(job, out, signum, ready, rank=1, timeout=60.0):
    """Run `granslepc sweep job -o out` on 2 ranks and send `signum` to `rank` once ready() holds (and both
    ranks run); (exit code, seconds from the signal to the end of every rank or None where the sweep ended
    before the signal, stderr). A job still running `timeout` s after the signal is killed and fails the test."""
    proc = subprocess.Popen(mpirun("-m", "granslepc", "sweep", str(job), "-o", str(out)), start_new_session=True,
                            env=clean_env(), stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    deadline = time.time() + 300
    while time.time() < deadline and proc.poll() is None and not (ready() and len(ranks_of(proc.pid)) == 2):
        time.sleep(0.02)
    victim = ranks_of(proc.pid).get(rank)
    if proc.poll() is not None or victim is None:
        _, err = proc.communicate()
        return proc.returncode, None, err
    os.kill(victim, signum)
    start = time.time()
    try:
        _, err = proc.communicate(timeout=timeout)
    except subprocess.TimeoutExpired:
        os.killpg(proc.pid, signal.SIGKILL)
        pytest.fail(f"mpirun did not end within {timeout:g} s of {signal.Signals(signum).name} to rank {rank}: hangs")
    if not gone(proc.pid):
        os.killpg(proc.pid, signal.SIGKILL)
        pytest.fail(f"a rank outlived mpirun after {signal.Signals(signum).name} to rank {rank}")
    return proc.returncode, time.time() - start, err


@functools.lru_cache(maxsize=None)
def flow(theta, nu_wall, **material):
    return baseflow.solve(Material(**material), theta, nu_wall)


@pytest.fixture(scope="session")
def petsc():
    PETSc, SLEPc = petsc_env.import_petsc()
    return PETSc


@pytest.fixture(scope="session")
def is_real(petsc):
    return petsc.ScalarType().dtype.kind != "c"


@pytest.fixture
def complex_build(is_real):
    if is_real:
        pytest.skip("oblique modes (kx != 0) need the complex PETSc build (run/tests' complex pass)")


def assert_conventions(path, groups=(None,)):
    """A result file that netCDF/CF readers take as it is: granslepc.io.results.open and xarray with the netCDF4
    engine (where installed) open every group without phony dimensions; every variable has a long name and,
    unless it is text, units; complex variables come with their _real and _imag parts (netCDF-C does not see complex types); the
    provenance holds the creation time."""
    import importlib.util

    import numpy as np

    from granslepc.io import results
    engines = ["h5netcdf"] + (["netcdf4"] if importlib.util.find_spec("netCDF4") else [])
    for group in groups:
        for engine in engines:
            with (results.open(path, group=group) if engine == "h5netcdf" else
                  __import__("xarray").open_dataset(path, engine=engine, group=group)) as ds:
                assert not [d for d in ds.dims if str(d).startswith("phony_dim")], (group, engine, ds.dims)
                for name, var in ds.variables.items():
                    assert "long_name" in var.attrs, (group, engine, name)
                    assert "units" in var.attrs or var.dtype.kind in "OSU", (group, engine, name)   # text: no units
                    if np.iscomplexobj(var.values):
                        assert f"{name}_real" in ds and f"{name}_imag" in ds, name
                        assert np.array_equal(ds[f"{name}_imag"].values, var.values.imag, equal_nan=True)
                if group is None:
                    assert "created" in ds.attrs and ds.attrs["granslepc_version"]


def point_b_job(thetas) -> str:
    """A small job file: flows of the inclinations `thetas` (degrees) and nu_wall 0.05 or point B's, k 0.15 to
    0.25 (3), nev 2, sigma_tol 1e-7."""
    return f"""
[flows]
theta = [{', '.join(repr(float(t)) for t in thetas)}]
nu_wall = [0.05, {POINT_B[1]!r}]
[modes]
k = {{min = 0.15, max = 0.25, n = 3}}
nev = 2
[solver]
sigma_tol = 1e-7
"""


def synthetic_line(monkeypatch, growth, local=True):
    """critical.along_thickness on a synthetic G(nubar) = growth(nubar) over the domain (0.02, 0.4): flows are
    namespaces, every scanned relation has its maximum at k 0.2 with Im sigma 0.05, the local k-maximisations
    return the same, inside their windows (None where local is False: no physical mode, the whole relation
    instead); a jumping mode followed through a jump is gone (jump.followed)."""
    import types

    from granslepc.studies import critical, jump

    def fake_flow(nubar):
        return types.SimpleNamespace(theta_deg=20.0, nu_wall=0.1, u_slip=1.0, h=10.0, nubar=nubar)

    monkeypatch.setattr(critical, "domain", lambda material, h, window: (0.02, 0.4))
    monkeypatch.setattr(critical.inverse, "from_table", lambda material, h, nubar: (fake_flow(nubar), None))
    monkeypatch.setattr(critical.inverse, "continued",
                        lambda material, h, nubar, guess, jacobian=None: (fake_flow(nubar), None))
    monkeypatch.setattr(jump, "followed", lambda flow, k, sigma, problem, settings, comm:
                        {"nubar": flow.nubar, "kind": "none"})   # a jumping mode is lost beyond the jump
    monkeypatch.setattr(critical, "_scan", lambda flow, problem, nev, settings, comm:
                        (0.2, complex(growth(flow.nubar), 0.05), "physical", False, []))
    monkeypatch.setattr(critical, "_local", lambda flow, start, problem, nev, settings, comm, xatol:
                        (0.2, complex(growth(flow.nubar), 0.05), "physical", [], True) if local else None)


def drifting_line(monkeypatch):
    """synthetic_line with two smooth zeros of G, at nubar 0.1 and 0.28, whose result would betray the path of
    the root finder: each local k-maximisation ends at 1.01 times its start's k (k records how many
    continuations led to a point, and from where), and every scanned flow but the first has its maximum at the
    end of the k range (no start), so that a sign change's first evaluations start from far away. The margins'
    fresh spectra reproduce G at nubar_c -+ REPRODUCE_STEP."""
    from granslepc.studies import critical

    def growth(nubar):
        return (nubar - 0.1) * (0.28 - nubar)

    synthetic_line(monkeypatch, growth)
    monkeypatch.setattr(critical, "_scan", lambda flow, problem, nev, settings, comm:
                        (0.2, complex(growth(flow.nubar), 0.05), "physical", flow.nubar > 0.05, []))
    monkeypatch.setattr(critical, "_local", lambda flow, start, problem, nev, settings, comm, xatol:
                        (1.01 * start[0], complex(growth(flow.nubar), 0.05), "physical", [], True))
    step = critical.REPRODUCE_STEP
    monkeypatch.setattr(critical, "reproduced", lambda material, h, nubar, flow, k, sigma, problem, nev, settings,
                        comm: (growth(nubar - step), growth(nubar + step)))


@pytest.fixture
def lun_borrows_the_table(monkeypatch):
    """The guess table of Material(closure="lun") is lun-table1's (shipped): the two closures differ in the bulk
    viscosity only, which the steady uniform flows (div u = 0) do not see, so their flows are the same and the table
    (Newton's and the shooting's starting points only) is the right one; no 4-minute atlas for a second closure in
    the suite (tests/test_onset_grid.py checks the flows equal)."""
    from granslepc.flows import guesses
    original, lun = guesses.stored_table, Material(closure="lun")
    monkeypatch.setattr(guesses, "stored_table", lambda material: original(
        Material() if material == lun else material))
    guesses.guess_table.cache_clear()
    yield
    guesses.guess_table.cache_clear()
