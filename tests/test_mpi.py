"""Run under `mpirun -n 2`: the distributed SLEPc solve gives the serial result (COMM_SELF) on every rank."""
import numpy as np
import pytest

from conftest import POINT_B, drifting_line, flow, synthetic_line
from granslepc.settings import Settings
from granslepc.stability import confirmation, spectrum
from granslepc.stability.problem import StabilityProblem


@pytest.fixture
def world(petsc):
    """PETSc's world communicator of a run under mpirun -n 2 or more."""
    if petsc.COMM_WORLD.getSize() < 2:
        pytest.skip("needs mpirun -n 2 (run/tests does it)")
    return petsc.COMM_WORLD


@pytest.fixture
def point_b(is_real):
    return StabilityProblem(flow(*POINT_B), 0.2, real=is_real)


@pytest.mark.mpi
def test_two_ranks_equal_serial(petsc, world, point_b):
    problem = point_b
    par = spectrum.compute(problem, nev=2, comm=world, settings=Settings(n=200))
    ser = spectrum.compute(problem, nev=2, comm=petsc.COMM_SELF, settings=Settings(n=200))
    assert par.info["ranks"] == world.getSize() and ser.info["ranks"] == 1
    assert par.info["n_levels"] == ser.info["n_levels"] and len(par.modes) == len(ser.modes) >= 1
    for a, b in zip(par.modes, ser.modes):
        assert a.kind == b.kind and a.sigma == pytest.approx(b.sigma, abs=1e-10)
        assert np.allclose(np.abs(a.fields), np.abs(b.fields), atol=1e-7)
    # memory per rank: each rank's own peak resident size, and the MUMPS factors' of the distributed solve
    import resource
    own = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0
    memory = par.info["memory"]
    assert len(memory["peak_rss_mib"]) == world.getSize() and len(ser.info["memory"]["peak_rss_mib"]) == 1
    assert 10 < memory["peak_rss_mib"][world.getRank()] <= own
    assert 0 <= memory["mumps_factor_mib_max_rank"] <= memory["mumps_factor_mib_total"]
    assert "mumps_factor_mib_total" not in ser.info["memory"]   # one rank: PETSc's own LU


@pytest.mark.mpi
def test_slip_channel_two_ranks_equal_serial(petsc, world):
    """The 2-D channel pencil (5 n_y n_z rows, each rank its z slab) solved over both ranks gives the serial
    eigenvalues and eigenfunctions."""
    import math
    from granslepc.stability import channel
    problem = channel.ChannelProblem(flow(*POINT_B), 5 * math.pi)
    zsetup = channel.setup(problem, Settings(n=80))
    (par, par_fields, par_info), (ser, ser_fields, _) = (
        channel.eigenpairs(problem, zsetup, 10, 80, 0.0589806 + 0.0716661j, 2, comm=c)
        for c in (world, petsc.COMM_SELF))
    assert par_info["ranks"] == world.getSize() and par_info["nnz"] == channel.matrices(problem, zsetup, 10, 80)[0].nnz
    assert par.size == ser.size == 2 and np.abs(par - ser).max() < 1e-8
    # the eigenfunctions too, up to the sign of their normalisation (max |velocity| at either sidewall), to the
    # Krylov-Schur vectors' accuracy (1.8e-7 of max |velocity| = 1 measured: two modes 0.03 apart)
    assert np.abs(np.abs(par_fields) - np.abs(ser_fields)).max() < 1e-6


@pytest.mark.mpi
def test_confirmation_two_ranks_equal_serial(petsc, world, point_b):
    """confirmation.confirm at n 4000: the rows assembled and factorised (MUMPS) over both ranks, as serial, within
    the memory estimate."""
    result = spectrum.compute(point_b, nev=1, near=[0.0589806 + 0.0716661j], comm=petsc.COMM_SELF,
                              settings=Settings(n=300))
    (par,), (ser,) = (confirmation.confirm(result, 4000, comm=c) for c in (world, petsc.COMM_SELF))
    assert par.confirmed == pytest.approx(ser.confirmed, abs=1e-10) and par.difference < 1e-9
    assert len(par.memory["peak_rss_mib"]) == world.getSize() and par.memory["mumps_factor_mib_max_rank"] > 0
    # the memory check's estimate bounds MUMPS's factors on all ranks (measured 118 of 193 MiB at n 5000)
    from granslepc import ranges
    assert par.memory["mumps_factor_mib_total"] < ranges.memory_needed("fd", 4000) / 2 ** 20


@pytest.mark.mpi
def test_oblique_modes_two_ranks_equal_serial(petsc, world, is_real):
    if is_real:
        pytest.skip("oblique modes need the complex build: the complex pass checks them")
    problem = StabilityProblem(flow(*POINT_B), 0.2, kx=0.05, real=False)
    par, ser = (spectrum.compute(problem, nev=1, comm=c, settings=Settings(n=200)) for c in (world, petsc.COMM_SELF))
    assert par.modes[0].sigma == pytest.approx(ser.modes[0].sigma, abs=1e-10) and par.modes[0].kind == "physical"


@pytest.mark.mpi
def test_mechanism_split_two_ranks_equal_serial(petsc, world, point_b):
    from granslepc.stability import mechanisms
    problem = point_b
    sigma = 0.0589806 + 0.0716661j
    par = mechanisms.split(problem, sigma, 300, comm=world)
    ser = mechanisms.split(problem, sigma, 300, comm=petsc.COMM_SELF)
    assert par.sigma == pytest.approx(ser.sigma, abs=1e-11)
    for term, share in ser.shares.items():
        assert par.shares[term] == pytest.approx(share, abs=1e-10), term


@pytest.mark.mpi
def test_atlas_two_ranks_equal_serial(is_real):
    from mpi4py import MPI

    from granslepc.flows import atlas
    from granslepc import parallel
    from granslepc.physics.model import Material
    comm = MPI.COMM_WORLD
    if comm.Get_size() < 2:
        pytest.skip("needs mpirun -n 2 (run/tests does it)")
    if not is_real:
        pytest.skip("the atlas does not use PETSc: the real-build pass checks it")
    grid = atlas.Grid.spaced((19.0, 21.0), 3, (0.03, 0.2), 3)
    par = atlas.compute(Material(), grid, mapper=parallel.mapper(comm, progress=False))
    ser = atlas.compute(Material(), grid)
    assert (par.status == ser.status).all() and (ser.status == 0).any()
    for name in atlas.QUANTITIES:
        assert np.array_equal(par.table[name], ser.table[name], equal_nan=True), name
    assert par.existence == ser.existence and par.boundary == ser.boundary


@pytest.mark.mpi
def test_oblique_map_rows_over_two_ranks_equal_serial(petsc, world, is_real):
    """The (kx, k) map's rows dealt over the ranks (each solved on its own rank), as `granslepc dispersion
    --kx-max` does under mpirun, equal the serial map exactly, on every rank."""
    from mpi4py import MPI

    from granslepc.studies import oblique
    from granslepc import parallel
    from granslepc.studies.dispersion import Problem
    if is_real:
        pytest.skip("oblique modes need the complex build: the complex pass checks them")
    b, kxs, ks = flow(*POINT_B), [0.0, 0.03, 0.06], [0.15, 0.25]
    options = dict(nev=1, optimise=False, settings=Settings(n=200, sigma_tol=1e-6), comm=petsc.COMM_SELF)
    par = oblique.compute(b, kxs, ks, Problem(real=False), mapper=parallel.mapper(MPI.COMM_WORLD, progress=False),
                          **options)
    ser = oblique.compute(b, kxs, ks, Problem(real=False), **options)
    assert np.array_equal(par.sigma, ser.sigma, equal_nan=True) and np.all(np.isfinite(ser.sigma))
    assert par.most_dangerous == ser.most_dangerous


@pytest.mark.mpi
def test_a_two_rank_sweep_runs_under_rank_0s_lock(world, tmp_path, monkeypatch):
    """Rank 0 takes OUT.lock before the tasks and holds it until the file is written; every rank's tasks run
    under it."""
    import json
    import os

    from granslepc.jobs import runner, spec
    comm = world.tompi4py()
    out = os.path.join(comm.bcast(str(tmp_path), root=0), "out.h5")
    holder = comm.bcast(os.getpid(), root=0)
    seen = []

    def observe(work, task, group):
        with open(runner.lock_path(out)) as fh:
            seen.append(json.load(fh)["pid"])
        return {"index": task.index, "kind": task.kind, "params": task.params, "status": "failed",
                "message": "observed", "seconds": 0.0}
    monkeypatch.setattr(runner, "execute", observe)
    work = spec.parse("[flows]\ntheta = [5.0, 6.0, 7.0, 8.0]\nnu_wall = [0.1]\n[modes]\nk = [0.2]\n")
    counts = runner.run(work, out, comm=comm)
    assert seen and set(seen) == {holder} and sum(comm.allgather(len(seen))) == 4
    if comm.Get_rank() == 0:
        assert counts["failed"] == 4 and os.path.exists(out) and not os.path.exists(runner.lock_path(out))


@pytest.mark.mpi
def test_a_new_material_s_guess_table_is_built_by_both_ranks_as_one_would_build_it(world, tmp_path, monkeypatch):
    """guesses.share_table deals the atlases' rows over the ranks; rank 0 caches the table, which every rank's
    guess_table then reads (not built again); it equals the table one rank builds alone."""
    from granslepc.flows import atlas
    from granslepc.flows import guesses
    from granslepc.physics.model import Material
    comm = world.tompi4py()
    monkeypatch.setenv("GRANSLEPC_CACHE_DIR", comm.bcast(str(tmp_path / "cache"), root=0))
    monkeypatch.setattr(guesses, "GUESS_GRID", atlas.Grid.spaced((16.0, 20.0), 3, (0.05, 0.2), 2))
    monkeypatch.setattr(guesses, "GUESS_FINE", (1.0, 2))
    built = []
    original = guesses._atlas_table
    monkeypatch.setattr(guesses, "_atlas_table", lambda material, comm=None: built.append(comm) or
                        original(material, comm))
    material = Material(e=0.7)
    guesses.guess_table.cache_clear()
    try:
        guesses.share_table(material, comm)
        shared = guesses.guess_table(material)
        assert len(built) == 1 and built[0] is comm
        alone = original(material)
        assert shared.grid == alone.grid and np.array_equal(shared.status, alone.status)
        for name, values in alone.table.items():
            assert np.array_equal(shared.table[name], values, equal_nan=True), name
    finally:
        guesses.guess_table.cache_clear()


@pytest.mark.mpi
def test_a_task_failing_on_one_rank_fails_on_every_rank(world):
    from granslepc import parallel

    def task(i):
        if i == 1:   # rank 1's task
            raise ValueError("task 1 failed")
        return i
    with pytest.raises(ValueError, match="task 1 failed"):
        parallel.run(task, [0, 1, 2, 3], world.tompi4py(), progress=False)
    with pytest.raises(ValueError, match="task 1 failed"):   # handed to whichever rank is free: on that one
        parallel.handed(task, [0, 1, 2, 3], world.tompi4py())


@pytest.mark.mpi
def test_critical_dealt_over_the_ranks_equals_serial_on_a_synthetic_line(petsc, world, monkeypatch):
    """critical.along_thickness on a synthetic G(nubar) (a smooth zero at 0.1, a jump at 0.3, no steady flow above
    0.37): on two ranks the scanned flows and the two sign changes are dealt over them, each rank's solves on
    COMM_SELF, every flow evaluated (scanned or by Brent's method) once on one rank, and every rank holds the
    serial result; so does a sweep's critical task on a sub-communicator of two ranks (jobs.runner.execute)."""
    from granslepc.flows.baseflow import NoSteadyFlow
    from granslepc.physics.model import Material
    from granslepc.studies import critical
    synthetic_line(monkeypatch, lambda nubar: 0.5 * (nubar - 0.1) if nubar < 0.3 else -0.5)
    fake = critical.inverse.continued

    def continued(material, h, nubar, guess, jacobian=None):
        if nubar > 0.37:
            raise NoSteadyFlow(f"none at {nubar}")
        return fake(material, h, nubar, guess, jacobian)
    monkeypatch.setattr(critical.inverse, "continued", continued)
    monkeypatch.setattr(critical.inverse, "from_table", lambda material, h, nubar: continued(material, h, nubar, None))
    step = critical.REPRODUCE_STEP
    monkeypatch.setattr(critical, "reproduced", lambda material, h, nubar, flow, k, sigma, problem, nev, settings,
                        comm: (0.5 * (nubar - step - 0.1), 0.5 * (nubar + step - 0.1)))
    solved = []   # (nubar, size of the solves' communicator) of each scanned relation and local k-maximisation
    for name, at in (("_scan", 3), ("_local", 4)):   # where the communicator is among the arguments after flow
        monkeypatch.setattr(critical, name, lambda flow, *args, solve=getattr(critical, name), at=at:
                            solved.append((flow.nubar, args[at].getSize())) or solve(flow, *args))
    dealt = critical.along_thickness(Material(), 10.0, n_scan=6, comm=world)
    mine = list(solved)
    serial = critical.along_thickness(Material(), 10.0, n_scan=6, comm=petsc.COMM_SELF)
    assert {size for _, size in mine} == {1}
    everyone = [nubar for part in world.tompi4py().allgather(mine) for nubar, _ in part]
    assert sorted(everyone) == sorted(nubar for nubar, _ in solved[len(mine):])   # each flow on one rank only
    assert serial.verdict == dealt.verdict == "marginal" and serial.skipped == dealt.skipped == [pytest.approx(0.3962)]
    assert [m.summary() for m in dealt.marginal] == [m.summary() for m in serial.marginal]
    assert dealt.jumps == serial.jumps and len(dealt.jumps) == 1
    assert [(p.nubar, p.sigma) for p in dealt.points] == [(p.nubar, p.sigma) for p in serial.points]
    # a sweep's critical task on a group of --ranks-per-task 2 ranks (the runner's sub-communicator) likewise
    from granslepc.jobs import runner, spec
    from granslepc.numerics import petsc as petsc_env
    job = spec.parse("[critical]\nh = [10.0]\nn_scan = 6\n")
    group = world.tompi4py().Split(0, world.getRank())
    record = runner.execute(job, job.tasks[0], petsc_env.communicator(group))
    group.Free()
    assert record["status"] == "done" and record["marginal"] == [m.summary() for m in serial.marginal]
    assert record["jumps"] == serial.jumps and record["skipped"] == serial.skipped


@pytest.mark.mpi
def test_critical_dealt_by_cost_equals_serial_on_a_line_that_betrays_its_path(petsc, world, monkeypatch):
    """On a line whose k-maximisations drift from their starts (conftest.drifting_line: k_c records the path
    of the root finder), the two sign changes handed to the free ranks by estimated cost (the costlier, here
    the dense one, first) give every rank the serial result, k_c and every Point's k included; parallel.handed
    returns every task's result in task order."""
    from granslepc import parallel
    from granslepc.physics.model import Material
    from granslepc.studies import critical
    ran = parallel.handed(lambda i: (i, world.getRank()), list(range(5)), world.tompi4py(), costs=[1, 3, 2, 0, 4])
    assert [i for i, _ in ran] == list(range(5))   # each task once, in task order (on either rank: as they free)
    drifting_line(monkeypatch)
    monkeypatch.setattr(critical, "_cost", lambda a, b: a.nubar)
    dealt = critical.along_thickness(Material(), 10.0, n_scan=5, comm=world)
    serial = critical.along_thickness(Material(), 10.0, n_scan=5, comm=petsc.COMM_SELF)
    assert len(serial.marginal) == 2
    assert [m.summary() for m in dealt.marginal] == [m.summary() for m in serial.marginal]
    assert [(p.nubar, p.k, p.sigma) for p in dealt.points] == [(p.nubar, p.k, p.sigma) for p in serial.points]


@pytest.mark.mpi
@pytest.mark.slow
def test_critical_dealt_over_two_ranks_finds_the_serial_margin(petsc, world, is_real, monkeypatch):
    """h 12.8 around its dilute margin (nubar 0.0842, k_c 0.155; three k per scanned relation, k h 1-4, to keep
    it cheap; 1 min at load 5): the two scanned relations solved by whichever rank is free, their flows
    continued in nubar order on both, the root on one rank: on every rank the margin (nubar, k_c, sigma, the
    fresh spectra's Re sigma at nubar_c -+ REPRODUCE_STEP) and every Point are the serial ones (computed on
    rank 0 alone), to the last bit (before the flows were continued per rank: k_c differed by 3.3e-5)."""
    if not is_real:
        pytest.skip("the computed search runs in the real build (the suite's time); the synthetic line checks the "
                    "dealing in both builds")
    from granslepc import parallel
    from granslepc.physics.model import Material
    from granslepc.studies import critical, dispersion
    monkeypatch.setattr(critical, "K_H_GRID", np.geomspace(1.0, 4.0, 3))

    def search(comm):
        return critical.along_thickness(Material(), 12.8, dispersion.Problem(real=is_real), nev=1, n_scan=2,
                                        window=(0.082, 0.087), settings=Settings(n=200, sigma_tol=1e-3), comm=comm)
    dealt = search(world)
    serial = parallel.on_root(lambda: search(petsc.COMM_SELF), world.tompi4py())
    (m,), (s,) = dealt.marginal, serial.marginal
    assert 0.083 < s.nubar < 0.086 and s.kind == "propagating" and s.growth_below < 0 < s.growth_above
    assert m.summary() == s.summary()
    assert [(p.nubar, p.k, p.sigma) for p in dealt.points] == [(p.nubar, p.k, p.sigma) for p in serial.points]


def onset_sweep(world, tmp_path, is_real, onset):
    """(mpi4py world, a folder common to the ranks, the job of [onset] `onset` (its h and anything after) in the
    narrow window about h 10's dilute margin, at a coarse resolution); skipped in the complex build."""
    if not is_real:
        pytest.skip("the onset sweep runs in the real build (the suite's time)")
    from granslepc.jobs import spec
    comm = world.tompi4py()
    text = "[solver]\nn = 150\nsigma_tol = 1e-3\n[onset]\nnubar_window = [0.125, 0.135]\nn_scan = 2\nnev = 1\n"
    return comm, comm.bcast(str(tmp_path), root=0), spec.parse(text + onset)


@pytest.mark.mpi
@pytest.mark.slow
def test_an_onset_sweep_over_two_ranks_equals_the_serial_one(world, tmp_path, is_real):
    """[onset] at h 5 (stable) and h 10 (its dilute margin, a narrow window around it): each task solved on one
    rank alone (--ranks-per-task 1: serial solves, one task per rank) equals each solved by both ranks together
    (--ranks-per-task 2: distributed solves), variable by variable (to the solvers' rounding; k_c to
    the accuracy of its k-maximisation). A serial run on rank
    0 alone cannot sit beside: its solves default to PETSc's world communicator. Issue 24: the onset at h 10 is
    theta 20.51 deg, the flow of its nubar solved afresh has its theta. In the real build only (the suite's time;
    the onset's search is the critical search's, whose dealing both builds check)."""
    import os

    import xarray as xr

    from granslepc.jobs import runner
    comm, folder, work = onset_sweep(world, tmp_path, is_real, "h = [5.0, 10.0]\n")
    for ranks in (1, 2):
        runner.run(work, os.path.join(folder, f"per{ranks}.h5"), comm=comm, ranks_per_task=ranks)
    if comm.Get_rank() != 0:
        return
    ser, par = (xr.open_dataset(os.path.join(folder, f"per{r}.h5"), engine="h5netcdf") for r in (1, 2))
    assert list(ser.onset_verdict.values) == ["stable", "marginal"] and ser.onset_kind.values.tolist() == [-1, 0]
    assert ser.onset_theta_deg.values[1] == pytest.approx(20.51, abs=0.01)
    import granslepc
    assert granslepc.flow(h=10.0, nubar=float(ser.onset_nubar.values[1])).theta_deg == pytest.approx(
        float(ser.onset_theta_deg.values[1]), abs=1e-6)
    from granslepc.studies.dispersion import K_RTOL
    for name in [v for v in ser.data_vars if v.startswith("onset_") and v != "onset_search"]:
        if ser[name].dtype.kind == "f":   # k_c (and lambda_c, Im sigma with it) is polished to K_RTOL only
            rtol = K_RTOL if name in ("onset_k_c", "onset_lambda_c", "onset_lambda_c_over_h", "onset_sigma_im") \
                else 1e-7
            assert np.allclose(par[name].values, ser[name].values, rtol=rtol, atol=1e-10, equal_nan=True), name
        else:
            assert np.array_equal(par[name].values, ser[name].values), name


@pytest.mark.mpi
@pytest.mark.slow
def test_an_onset_grid_over_two_ranks_equals_the_serial_one(petsc, world, tmp_path, is_real, lun_borrows_the_table):
    """[onset.materials] closure lun-table1 and lun at h 10 (the window of the onset sweep above): the job's two
    tasks dealt over the two ranks (--ranks-per-task 1: one material to a rank) give the file of each task computed
    on rank 0 alone (COMM_SELF) and written by the same writer, variable by variable and bit for bit; each closure
    its own onset (they differ), lun-table1's issue 24's 20.51 deg. In the real build only (the suite's time)."""
    import json
    import os

    import xarray as xr

    from granslepc import parallel
    from granslepc.jobs import output, runner
    comm, folder, work = onset_sweep(world, tmp_path, is_real,
                                     "h = [10.0]\n[onset.materials]\nclosure = [\"lun-table1\", \"lun\"]\n")
    runner.run(work, os.path.join(folder, "dealt.h5"), comm=comm, ranks_per_task=1)

    def serial():
        records = {t.index: runner._plain(runner.execute(work, t, petsc.COMM_SELF)) for t in work.tasks}
        output.write_sweep(os.path.join(folder, "serial.h5"), work, records, {})
    parallel.on_root(serial, comm)
    if comm.Get_rank() != 0:
        return
    dealt, alone = (xr.open_dataset(os.path.join(folder, f"{name}.h5"), engine="h5netcdf")
                    for name in ("dealt", "serial"))
    assert dealt.onset_theta_deg.dims == ("closure", "h_onset") and (dealt.onset_status.values == 0).all()
    assert dealt.equals(alone) and dealt.onset_search.item() == alone.onset_search.item()
    assert dealt.onset_theta_deg.sel(closure="lun-table1").item() == pytest.approx(20.51, abs=0.01)
    assert dealt.onset_k_c.sel(closure="lun").item() != dealt.onset_k_c.sel(closure="lun-table1").item()
    assert [r["ranks"] for r in json.loads(dealt.attrs["runs"])] == [2]


@pytest.mark.mpi
def test_a_channel_w_sweep_over_two_ranks_equals_the_serial_one(world, tmp_path):
    """[channel] at point B, W = 5 pi and 10 pi (the plane's mode of k 0.2 as m = 1 and m = 2): a task per rank
    (--ranks-per-task 1: serial solves) against each task's solve distributed over both ranks (MUMPS): the same
    statuses and kinds, the eigenvalues to 1e-10 and their errors (each a difference of two eigenvalues) to 1e-11
    (measured 2e-12 and 7e-13). In the complex build MUMPS runs out of working space at n_y 12, n_z 100 on 2 ranks
    (INFOG(1) -8) and the factorisation is redone with more (eigensolvers.MUMPS_RELAXATIONS)."""
    import os

    import xarray as xr

    from granslepc.jobs import runner, spec
    comm = world.tompi4py()
    folder = comm.bcast(str(tmp_path), root=0)
    work = spec.parse(f'[flows]\ntheta = [{POINT_B[0]!r}]\nnu_wall = [{POINT_B[1]!r}]\n[channel]\n'
                      f'width = [{5 * np.pi!r}, {10 * np.pi!r}]\nnear = "0.0589806+0.0716661i"\nnev = 1\n'
                      'n_y = 12\nn_z = 100\nsigma_tol = 1e-3\n')
    for ranks in (1, 2):
        runner.run(work, os.path.join(folder, f"per{ranks}.h5"), comm=comm, ranks_per_task=ranks)
    if comm.Get_rank() != 0:
        return
    ser, par = (xr.open_dataset(os.path.join(folder, f"per{r}.h5"), engine="h5netcdf") for r in (1, 2))
    assert (ser.channel_status.values == 0).all() and (ser.channel_kind.values == 0).all()
    for name in ("channel_status", "channel_kind"):
        assert np.array_equal(par[name].values, ser[name].values), name
    assert np.abs(par.channel_sigma.values - ser.channel_sigma.values).max() < 1e-10
    assert np.abs(par.channel_error.values - ser.channel_error.values).max() < 1e-11
    assert abs(ser.channel_sigma.values[0, 0, 0, 0] - (0.0589806 + 0.0716661j)) < 1e-6
