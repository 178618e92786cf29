"""[onset.materials]: onsets over a grid of materials in sweep jobs (issue 24, items 3-4): the grid's checks, its
tasks, the file's dimensions, resumption, the figure theta_onset against e (on synthetic lines whose onset is known
in closed form for each material), and the computed onsets of a two-closure job against one job per closure (the
same under mpirun -n 2: tests/test_mpi.py)."""
import json
import logging
import math
import os
import types

import numpy as np
import pytest

from granslepc.cli import commands
from granslepc.flows import guesses
from granslepc.jobs import runner, spec
from granslepc.physics.closures import CLOSURES
from granslepc.physics.model import Material
from granslepc.studies import critical, jump

GRID = "[onset]\nh = [9.0, 10.0]\n[onset.materials]\ne = [0.5, 0.6, 0.8]\nclosure = [\"lun-table1\", \"lun\"]\n"


def onset_of(e):
    """The synthetic line's onset for restitution e (its dilute margin at nubar 0.13, unstable up to 0.29 for
    e < 0.7, stable for e >= 0.7): theta there, 20.3 deg at e 0.6, 10 deg lower per unit of e."""
    return 20.3 + 10.0 * (0.6 - e) if e < 0.7 else math.nan


def synthetic(monkeypatch):
    """test_onset's synthetic line with theta and G depending on the material's e: theta(nubar) = 21.2 - 40 (nubar -
    0.28)^2 + 10 (0.6 - e); G = (nubar - 0.13) (0.29 - nubar) below e 0.7, else -0.1 (stable)."""
    def growth(nubar, e):
        return (nubar - 0.13) * (0.29 - nubar) if e < 0.7 else -0.1

    def fake_flow(material, nubar):
        return types.SimpleNamespace(theta_deg=21.2 - 40 * (nubar - 0.28) ** 2 + 10.0 * (0.6 - material.e),
                                     nu_wall=0.1, u_slip=1.0, h=10.0, nubar=nubar, e=material.e)

    def relation(flow, *args, **kw):
        return 0.2, complex(growth(flow.nubar, flow.e), 0.05), "physical"
    monkeypatch.setattr(critical, "domain", lambda material, h, window: (max(0.02, window[0]), float(window[1])))
    monkeypatch.setattr(critical.inverse, "from_table", lambda material, h, nubar: (fake_flow(material, nubar), None))
    monkeypatch.setattr(critical.inverse, "continued",
                        lambda material, h, nubar, guess, jacobian=None: (fake_flow(material, nubar), None))
    monkeypatch.setattr(jump, "followed", lambda flow, k, sigma, problem, settings, comm:
                        {"nubar": flow.nubar, "kind": "none"})
    monkeypatch.setattr(critical, "_scan", lambda flow, *a: (*relation(flow), False, []))
    monkeypatch.setattr(critical, "_local", lambda flow, *a, **kw: (*relation(flow), [], True))
    step = critical.REPRODUCE_STEP
    monkeypatch.setattr(critical, "reproduced", lambda material, h, nubar, flow, k, sigma, problem, nev, settings,
                        comm: (growth(nubar - step, material.e), growth(nubar + step, material.e)))
    monkeypatch.setattr(guesses, "share_table", lambda material, comm: None)


def test_the_grid_is_the_product_of_its_lists_over_material_one_task_per_material_and_h():
    job = spec.parse("[material]\nphi = 0.12\ne_w = 0.9\n" + GRID)
    assert job.onset_grid == (("e", (0.5, 0.6, 0.8)), ("closure", ("lun-table1", "lun")))
    tasks = job.tasks
    assert len(tasks) == 12 and [t.params["at"] for t in tasks[:3]] == [(0, 0, 0), (0, 0, 1), (0, 1, 0)]
    assert tasks[2].params == {"h": 9.0, "material": {"e": 0.5, "closure": "lun"}, "at": (0, 1, 0)}
    for t in tasks:   # each its own material: [material]'s fields (e_w given: kept) with the varied ones replaced
        m = job.material_of(t)
        assert (m.e, m.closure) == (t.params["material"]["e"], t.params["material"]["closure"])
        assert (m.phi, m.e_w) == (0.12, 0.9)
    assert job.material_of(tasks[-1]) == Material(e=0.8, phi=0.12, e_w=0.9, closure="lun")
    # e_w follows e where [material] does not give it (as Material's default)
    assert spec.parse(GRID).material_of(tasks[0]).e_w == 0.5
    plain = spec.parse("[onset]\nh = [9.0, 10.0]\n")   # without the grid: the tasks as before, [material]'s
    assert plain.onset_grid == () and [t.params for t in plain.tasks] == [{"h": 9.0, "at": (0,)},
                                                                          {"h": 10.0, "at": (1,)}]
    assert plain.material_of(plain.tasks[0]) is plain.material


@pytest.mark.parametrize("grid, says", [
    ("foo = [1.0]", "unknown key(s) ['foo'] in [onset.materials]; valid: ['closure', 'e', 'e_w', 'ekt_c', 'fric_fr',"),
    ("paper_typos = [[\"eq0:T0\"]]", "unknown key(s) ['paper_typos'] in [onset.materials]"),
    ("e = [0.5, 1.2]", "[onset.materials] e must be a number in (0, 1] (restitution coefficient), got 1.2"),
    ("phi = [0.0]", "[onset.materials] phi must be a number in (0, 1]"),
    ("e = []", "[onset.materials] e must be a list of 1 to 100000 numbers"),
    ("closure = []", f"[onset.materials] closure must be a list of 1 to {len(CLOSURES)} distinct names of lun-table1, lun,"),
    ("e = [0.6, 0.5]", "[onset.materials] e must be increasing without repeats"),
    ("closure = [\"lun\", \"lun\"]", f"[onset.materials] closure must be a list of 1 to {len(CLOSURES)} distinct names"),
    ("closure = [\"lun-table2\"]", "[onset.materials] closure must be among lun-table1, lun, extended, garzo-dufty, "
                                   "frictional, got 'lun-table2'"),
    ("wall = [\"richman\"]", "[onset.materials] wall must be among johnson-jackson, got 'richman'"),
    ("g0 = [3]", "[onset.materials] g0 must be among lun-savage, carnahan-starling, torquato, got 3"),
    ("ekt_c = [0.3, 0.5]", "[onset.materials] ekt_c = 0.3: ekt_c is a parameter of closure(s) ['extended'], not "
                           "of 'lun-table1'"),
    ("closure = [\"extended\", \"lun-table1\"]\nekt_c = [0.5, 0.7]",
     "[onset.materials] closure = 'lun-table1', ekt_c = 0.7: ekt_c is a parameter of closure(s) ['extended']"),
    ("e = {min = 0.1, max = 1.0, n = 20000}\nphi = [0.05, 0.1, 0.2, 0.3, 0.4]",
     "the job has 200000 tasks, more than 100000: split it"),
    ("", "[onset.materials] must be a table of material fields"),
])
def test_bad_material_grids_are_refused_naming_the_key_and_range(grid, says):
    with pytest.raises(spec.JobError) as err:
        spec.parse(f"[onset]\nh = [10.0, 12.0]\n[onset.materials]\n{grid}\n")
    assert says in str(err.value)


def test_a_grid_closure_that_disagrees_with_material_s_bulk_viscosity_is_refused():
    with pytest.raises(spec.JobError, match=r"\[onset.materials\] closure = 'garzo-dufty': closure 'garzo-dufty' "
                                            r"and bulk_viscosity 'lun' disagree"):
        spec.parse("[material]\nbulk_viscosity = \"lun\"\n[onset]\nh = [10.0]\n[onset.materials]\n"
                   "closure = [\"lun\", \"garzo-dufty\"]\n")
    with pytest.raises(spec.JobError, match=r"\[onset.materials\] must be a table"):
        spec.parse("[onset]\nh = [10.0]\nmaterials = 3\n")


def test_a_grid_job_s_file_holds_each_material_s_onset_over_named_dimensions(monkeypatch, tmp_path):
    import xarray as xr
    synthetic(monkeypatch)
    out = str(tmp_path / "grid.h5")
    assert runner.run(spec.parse(GRID), out)["done"] == 12
    ds = xr.open_dataset(out, engine="h5netcdf")
    assert ds.onset_theta_deg.dims == ("e", "closure", "h_onset") and ds.attrs["varied_material_fields"] == "e closure"
    assert ds.e.values.tolist() == [0.5, 0.6, 0.8] and ds.closure.values.tolist() == ["lun-table1", "lun"]
    for e in (0.5, 0.6, 0.8):
        for closure in ("lun-table1", "lun"):
            for h in (9.0, 10.0):
                at = dict(e=e, closure=closure, h_onset=h)
                assert ds.onset_theta_deg.sel(**at).item() == pytest.approx(onset_of(e), abs=1e-3, nan_ok=True)
                assert ds.onset_verdict.sel(**at).item() == ("marginal" if e < 0.7 else "stable")
                assert ds.onset_status.sel(**at).item() == 0 and ds.onset_message.sel(**at).item() == ""
                assert ds.onset_kind.sel(**at).item() == (0 if e < 0.7 else -1)
    search = json.loads(str(ds.onset_search.values))
    assert len(search) == 12 and search["e = 0.6, closure = lun, h = 10.0"]["domain"] == [0.02, 0.4]
    sampled = [21.2 - 40 * (x - 0.28) ** 2 - 2.0 for x in np.linspace(0.0238, 0.3962, 13)]   # e 0.8's line
    assert search["e = 0.8, closure = lun-table1, h = 9.0"]["steady_theta_deg"] == pytest.approx(
        [min(sampled), max(sampled)], abs=1e-12)
    # a job without [onset.materials]: the onsets over h_onset alone, no varied fields
    plain = str(tmp_path / "plain.h5")
    runner.run(spec.parse("[onset]\nh = [9.0, 10.0]\n"), plain)
    one = xr.open_dataset(plain, engine="h5netcdf")
    assert one.onset_theta_deg.dims == ("h_onset",) and "varied_material_fields" not in one.attrs
    assert set(one.dims) == {"h_onset"} and list(json.loads(str(one.onset_search.values))) == ["9.0", "10.0"]
    assert one.onset_theta_deg.values.tolist() == ds.onset_theta_deg.sel(e=0.6, closure="lun-table1").values.tolist()
    # the figure: theta_onset against e, one curve per closure and h, each with its steady flows' inclinations
    from granslepc.io import onset_figure
    ax = onset_figure.theta_onset_figure(ds).axes[0]
    labels = ax.get_legend_handles_labels()[1]
    assert labels[1:3] == ["closure = lun-table1, h = 9", "closure = lun-table1, h = 9: steady flows"]
    assert len(labels) == 9 and [t.get_text() for t in ax.texts].count("stable") == 4
    line = ax.get_lines()[0]   # lun-table1 at h 9: the onsets of e 0.5 and 0.6 (e 0.8: none)
    assert line.get_xdata().tolist() == [0.5, 0.6, 0.8] and line.get_ydata()[:2] == pytest.approx(
        [onset_of(0.5), onset_of(0.6)], abs=1e-3)
    assert commands.main(["plot", out, "-o", str(tmp_path / "fig"), "--quiet"]) == 0
    for name in ("fig-onset.png", "fig-onset.pdf"):
        assert (tmp_path / name).stat().st_size > 10000


def test_an_interrupted_grid_job_resumes_to_the_uninterrupted_file_and_never_takes_another_material_s_record(
        monkeypatch, tmp_path, caplog):
    import xarray as xr
    synthetic(monkeypatch)
    whole, cut = str(tmp_path / "whole.h5"), str(tmp_path / "cut.h5")
    job = spec.parse(GRID)
    runner.run(job, whole)
    execute, calls = runner.execute, []

    def interrupted(job, task, comm):   # the run stops (a signal) at its sixth task
        calls.append(task.index)
        if len(calls) % 6 == 0:
            raise KeyboardInterrupt
        return execute(job, task, comm)
    monkeypatch.setattr(runner, "execute", interrupted)
    with pytest.raises(KeyboardInterrupt):
        runner.run(job, cut)
    assert len([n for n in os.listdir(cut + ".parts") if n.startswith("task-")]) == 5 and not os.path.exists(cut)
    monkeypatch.setattr(runner, "execute", execute)
    assert runner.run(job, cut, resume=True)["done"] == 12
    a, b = (xr.open_dataset(p, engine="h5netcdf") for p in (cut, whole))
    assert a.equals(b) and len(json.loads(a.attrs["runs"])) == 2
    # a journal (its job.toml lost) resumed with a job of other materials: each record names its material, so
    # none is taken for the other job's task of the same index (rejected, recomputed)
    monkeypatch.setattr(runner, "execute", interrupted)
    with pytest.raises(KeyboardInterrupt):
        runner.run(job, cut + "2")
    os.unlink(os.path.join(cut + "2.parts", "job.toml"))
    monkeypatch.setattr(runner, "execute", execute)
    other = spec.parse(GRID.replace("e = [0.5, 0.6, 0.8]", "e = [0.55, 0.6, 0.8]"))
    with caplog.at_level(logging.WARNING, logger="granslepc"):
        assert runner.run(other, cut + "2", resume=True)["done"] == 12
    warned = [r.getMessage() for r in caplog.records if "moved to" in r.getMessage()]
    assert len(warned) == 5 and all("is foreign" in w for w in warned)
    assert sum("'material': {'e': 0.5, 'closure'" in w for w in warned) == sum(i < 4 for i in calls[6:11]) > 0
    c = xr.open_dataset(cut + "2", engine="h5netcdf")
    assert c.onset_theta_deg.sel(e=0.55).values == pytest.approx(onset_of(0.55), abs=1e-3)
    assert c.onset_theta_deg.sel(e=0.6).values.tolist() == b.onset_theta_deg.sel(e=0.6).values.tolist()


def test_theta_onset_against_e_from_plain_arrays(tmp_path):
    from granslepc.io import onset_figure
    e = np.array([0.5, 0.6, 0.7, 0.8])
    curves = {"lun-table1": np.array([22.19, 20.51, 18.47, np.nan]), "garzo-dufty": np.full(4, np.nan)}
    windows = {"lun-table1": (np.array([19.96, 19.0, 16.56, 13.98]), np.array([23.01, 22.0, 18.74, 15.40]))}
    fig = onset_figure.onset_against_e(e, curves, windows=windows, title="h = 10 d")
    ax = fig.axes[0]
    texts = [t.get_text() for t in ax.texts]
    assert texts.count("stable") == 5 and ax.get_ylim()[1] >= onset_figure.BAND[1]
    assert ax.get_ylim()[0] < 13.98   # the window's bottom and the stable markers below it shown
    labels = ax.get_legend_handles_labels()[1]
    assert labels[0].startswith("experiments (35-41 deg") and labels[1:] == ["lun-table1", "lun-table1: steady flows",
                                                                                   "garzo-dufty"]
    fig.savefig(tmp_path / "onset.png")
    assert (tmp_path / "onset.png").stat().st_size > 10000


@pytest.mark.slow
def test_a_two_closure_job_equals_one_job_per_closure(lun_borrows_the_table, tmp_path):
    """The computed onsets at h 10 (a narrow window about the dilute margin, as tests/test_mpi.py's onset sweep)
    of closures lun-table1 and lun in one job equal, bit for bit, those of one job each; the two closures' flows
    are the same (the bulk viscosity does not act on them: the borrowed table is theirs) and their onsets differ
    (a record confused between them would show). lun-table1's is issue 24's 20.51 deg."""
    import xarray as xr

    from granslepc.flows import inverse
    a, b = (inverse.solve(Material(closure=c), 10.0, 0.13) for c in ("lun-table1", "lun"))
    assert a.theta_deg == b.theta_deg and a.nu_wall == b.nu_wall
    settings = "nubar_window = [0.125, 0.135]\nn_scan = 2\nnev = 1\n[solver]\nn = 150\nsigma_tol = 1e-3\n"
    both = str(tmp_path / "both.h5")
    runner.run(spec.parse(f"[onset]\nh = [10.0]\n{settings}".replace(
        "[solver]", "[onset.materials]\nclosure = [\"lun-table1\", \"lun\"]\n[solver]")), both)
    grid = xr.open_dataset(both, engine="h5netcdf")
    for closure in ("lun-table1", "lun"):
        alone = str(tmp_path / f"{closure}.h5")
        runner.run(spec.parse(f"[material]\nclosure = \"{closure}\"\n[onset]\nh = [10.0]\n{settings}"), alone)
        one = xr.open_dataset(alone, engine="h5netcdf")
        for name in [v for v in one.data_vars if v.startswith("onset_") and v != "onset_search"]:
            np.testing.assert_array_equal(grid[name].sel(closure=closure).values, one[name].values, err_msg=name)
        assert json.loads(str(one.onset_search.values))["10.0"] == \
            json.loads(str(grid.onset_search.values))[f"closure = {closure}, h = 10.0"]
    table1, lun = (grid.onset_theta_deg.sel(closure=c, h_onset=10.0).item() for c in ("lun-table1", "lun"))
    assert table1 == pytest.approx(20.51, abs=0.01) and grid.onset_verdict.sel(closure="lun-table1").item() == \
        "marginal"
    assert not np.array_equal(grid.onset_k_c.sel(closure="lun").values, grid.onset_k_c.sel(closure="lun-table1").values)


def test_the_ready_onset_against_e_job_is_the_issue_s_grid():
    job = spec.load(os.path.join(os.path.dirname(__file__), "..", "run", "paper", "sweeps", "onset-e.toml"))
    assert job.onset_grid == (("e", (0.5, 0.6, 0.7, 0.8)), ("closure", ("lun-table1", "garzo-dufty", "extended")))
    assert job.onset[0] == (10.0,) and len(job.tasks) == 12 and job.material == Material(phi=0.05)
