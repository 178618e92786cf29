"""A first run on a fresh machine: the shipped guess tables are found on any CPU, tables of new materials are
built with progress, flows far outside the domain are refused at once, cache faults and bad thread variables
never stop a run (issue 22, item 6)."""
import json
import logging
import math
import os
import subprocess
import sys

import numpy as np
import pytest
import sympy as sp

import granslepc
from granslepc.errors import InputError
from granslepc.flows import atlas, baseflow, guesses, inverse
from granslepc.flows.baseflow import NoSteadyFlow
from granslepc.numerics import threads
from granslepc.physics import codegen
from granslepc.physics.model import Material

from conftest import POINT_B, clean_env

PAPER_MATERIALS = [Material(), Material(e=0.8, phi=0.12)]
SMALL = atlas.Grid.spaced((19.0, 21.0), 3, (0.05, 0.2), 3)   # a table of 9 flows for the cache tests
X = sp.Symbol("x")


@pytest.fixture
def empty_cache(tmp_path, monkeypatch):
    """GRANSLEPC_CACHE_DIR and XDG_CACHE_HOME at fresh folders; the in-process caches cleared."""
    cache = tmp_path / "cache"
    monkeypatch.setenv("GRANSLEPC_CACHE_DIR", str(cache))
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "xdg"))
    _clear()
    yield cache
    _clear()


def _clear():
    guesses.guess_table.cache_clear()
    guesses._read_table.cache_clear()
    codegen.warn_once.cache_clear()


def _no_build(monkeypatch):
    monkeypatch.setattr(guesses, "_atlas_table", lambda m: pytest.fail(f"a guess table was built for {m}"))


def _small_builder(monkeypatch):
    """_atlas_table replaced by a 3 x 3 atlas; returns the list of the materials it was called for."""
    calls = []

    def build(m):
        calls.append(m)
        a = atlas.compute(m, SMALL, roots=False, rtol=1e-6)
        return guesses.GuessTable(m, SMALL, a.status, {q: a.table[q] for q in guesses.GUESS_QUANTITIES})
    monkeypatch.setattr(guesses, "_atlas_table", build)
    return calls


def _warnings(caplog):
    return [r.getMessage() for r in caplog.records if r.levelno == logging.WARNING]


# 1. shipped tables keyed by the definition ------------------------------------------------------------------

@pytest.mark.parametrize("material", PAPER_MATERIALS)
def test_shipped_table_found_with_an_empty_cache(empty_cache, monkeypatch, material):
    _no_build(monkeypatch)
    table = guesses.guess_table(material)
    assert os.path.dirname(guesses._table_files(material)[0]) == guesses.PACKAGE_TABLES
    assert table.grid.shape[1] == guesses.GUESS_FINE[1] and (table.status == 0).sum() > 300
    assert not empty_cache.exists()


def test_paper_point_b_inverted_from_the_shipped_table(empty_cache, monkeypatch):
    """(h 12.8, nubar 0.13) with an empty cache: no table is built and the flow is point B."""
    _no_build(monkeypatch)
    flow = granslepc.flow(h=12.8, nubar=0.13)
    assert (flow.theta_deg, flow.nu_wall) == pytest.approx(POINT_B, rel=1e-7)


def test_table_name_is_the_definition_not_the_float_nodes(monkeypatch):
    """One ulp in a parameter or in the computed grid nodes (what differed between CPUs) is the same table; an
    int is its float; another material is another table."""
    name = guesses._table_files(Material())[0]
    assert guesses._table_files(Material(e=float(np.nextafter(0.6, 1.0))))[0] == name
    assert guesses._table_files(Material(e=1))[0] == guesses._table_files(Material(e=1.0))[0]
    monkeypatch.setattr(guesses, "GUESS_GRID", atlas.Grid(tuple(np.nextafter(guesses.GUESS_GRID.theta_deg, 90.0)),
                                                          tuple(np.nextafter(guesses.GUESS_GRID.nu_wall, 1.0))))
    assert guesses._table_files(Material())[0] == name
    assert guesses._table_files(Material(e=0.7))[0] != name


@pytest.mark.parametrize("stale", ["version", "definition"])
def test_stale_cached_table_is_rebuilt(empty_cache, monkeypatch, caplog, stale):
    """The version and the definition are checked on the content: a cached table of another version (or of
    another material under this name) is reported, rebuilt and replaced."""
    material = Material(e=0.7)
    calls = _small_builder(monkeypatch)
    path = guesses._table_files(material)[1]
    written = guesses.guess_table(Material(e=0.75) if stale == "definition" else material)
    with pytest.MonkeyPatch.context() as mp:
        if stale == "version":
            mp.setattr(guesses, "GUESS_TABLE_VERSION", guesses.GUESS_TABLE_VERSION - 1)
        guesses.write_guess_table(written, path)
    _clear()
    calls.clear()
    with caplog.at_level(logging.WARNING, logger="granslepc"):
        assert guesses.stored_table(material) is None
        guesses.guess_table(material)
    assert calls == [material] and len(_warnings(caplog)) == 1 and path in _warnings(caplog)[0]
    _clear()
    assert guesses.stored_table(material) is not None   # the rebuilt table replaced it


# 3. progress of a new material's table ----------------------------------------------------------------------

def test_new_table_built_with_an_estimate_and_progress(empty_cache, monkeypatch, caplog):
    coarse_grid = atlas.Grid.spaced((16.0, 20.0), 3, (0.05, 0.2), 2)
    monkeypatch.setattr(guesses, "GUESS_GRID", coarse_grid)
    monkeypatch.setattr(guesses, "GUESS_FINE", (1.0, 2))
    with caplog.at_level(logging.INFO, logger="granslepc"):
        table = guesses.guess_table(Material(e=0.7))
    lines = [r.getMessage() for r in caplog.records]
    assert any("building the guess table" in m and "base flows" in m and " s on one core" in m for m in lines)
    coarse = [m.split(":")[1].split()[0] for m in lines if m.startswith("guess table, coarse atlas rows")]
    fine = [m for m in lines if m.startswith("guess table, fine atlas rows")]
    assert coarse == ["1/3", "2/3", "3/3"] and all("to go" in m for m in fine)
    assert [m.split(":")[1].split()[0] for m in fine] == [f"{i}/{table.grid.shape[0]}" for i in range(1, len(fine) + 1)]
    assert any(m.startswith("guess table: the fine atlas") and "about" in m for m in lines)
    rows = np.asarray(coarse_grid.theta_deg)[(atlas.compute(Material(e=0.7), coarse_grid, roots=False,
                                                            rtol=1e-6).status == 0).any(axis=1)]
    assert table.grid.theta_deg[0] == rows.min() - 2.0 and table.grid.theta_deg[-1] == rows.max() + 2.0


# 4. granslepc.flow(..., guess=) ------------------------------------------------------------------------------

def test_flow_from_a_guess_needs_no_table(empty_cache, monkeypatch):
    _no_build(monkeypatch)
    monkeypatch.setattr(guesses, "locate", lambda *a: pytest.fail("the guess table was consulted"))
    flow = granslepc.flow(h=12.8, nubar=0.13, guess=(21.2, 0.06))
    assert (flow.theta_deg, flow.nu_wall) == pytest.approx(POINT_B, rel=1e-7)
    assert abs(flow.h - 12.8) <= 1e-8 * 12.8 and abs(flow.nubar - 0.13) <= 1e-8 * 0.13


@pytest.mark.parametrize("guess", [(95.0, 0.06), (21.0, 0.6), (21.0, 0.0), (21.0, math.nan), (21.0,), "ab"])
def test_bad_guess_refused(guess):
    with pytest.raises(InputError, match="guess must"):
        granslepc.flow(h=12.8, nubar=0.13, guess=guess)


def test_guess_refused_for_a_direct_flow():
    with pytest.raises(InputError, match="guess is for h and nubar"):
        granslepc.flow(theta=21.0, nu_wall=0.06, guess=(21.0, 0.06))


# 5. far outside the domain: refused from the table ----------------------------------------------------------

def test_thick_dense_flow_refused_without_shooting(empty_cache, monkeypatch):
    """(h 40, nubar 0.45) of the paper's material: the table's flows of nubar >= 0.35 are at most 15.1 thick, and
    its densest flows pack at h 15.6-17.7 (nubar 0.50-0.53): refused before any base flow is shot."""
    _no_build(monkeypatch)
    monkeypatch.setattr(baseflow, "solve", lambda *a, **k: pytest.fail("a base flow was shot"))
    with pytest.raises(NoSteadyFlow, match=r"h = 40(\.0)?, nubar = 0.45 .* thickest flow of its guess table"):
        inverse.solve(Material(), 40.0, 0.45)


@pytest.mark.parametrize("theta, nu_wall", [(20.75, 0.11200109324017783),    # packing edge: h 15.4, nubar 0.50
                                            (22.5, 0.02155228855539861),     # h 24.0, nubar 0.22
                                            (22.6, 0.016685104410268253),    # h 26.0, nubar 0.14
                                            (22.95, 0.009068351198229695)])  # top of the range: h 42.7, nubar 0.16
def test_flows_near_the_envelope_are_not_refused(theta, nu_wall):
    """Flows at the edges of the domain that the table's nodes miss (from finer atlases) pass the quick refusal."""
    flow = baseflow.solve(Material(), theta, nu_wall, rtol=1e-6)
    inverse.check_envelope(guesses.stored_table(Material()), flow.h, flow.nubar)


def test_denser_than_every_table_flow_refused():
    grid = atlas.Grid((20.0, 21.0), (0.1, 0.2))
    table = guesses.GuessTable(Material(), grid, np.array([[0, 0], [0, 3]]),
                               {"h": np.array([[5.0, 6.0], [7.0, np.nan]]),
                                "nubar": np.array([[0.2, 0.3], [0.25, np.nan]]), "u_slip": np.ones((2, 2))})
    inverse.check_envelope(table, 13.9, 0.3)
    with pytest.raises(NoSteadyFlow, match="thickest flow of its guess table with nubar >= 0.2 has h = 7"):
        inverse.check_envelope(table, 14.5, 0.3)
    with pytest.raises(NoSteadyFlow, match=r"denser than every flow of its guess table \(nubar <= 0.3\)") as exc:
        inverse.check_envelope(table, 2.0, 0.41)
    assert exc.value.reason == "collapse"


# 6. cache faults ---------------------------------------------------------------------------------------------

def _probe(counter):
    def build():
        counter.append(1)
        return (X,), [sp.sqrt(X) + 1], {"n": 1}
    return codegen.compiled("probe", ("v",), build)[0]


@pytest.mark.parametrize("variable", ["GRANSLEPC_CACHE_DIR", "XDG_CACHE_HOME"])
def test_cache_folder_that_is_a_file(tmp_path, monkeypatch, caplog, variable):
    """Code and tables computed uncached, one warning naming the path, the file untouched."""
    blocker = tmp_path / "a-file"
    blocker.write_text("not a folder")
    monkeypatch.delenv("GRANSLEPC_CACHE_DIR", raising=False)
    monkeypatch.setenv(variable, str(blocker))
    _clear()
    calls = _small_builder(monkeypatch)
    derived = []
    with caplog.at_level(logging.WARNING, logger="granslepc"):
        assert _probe(derived)(4.0) == [3.0]
        assert _probe(derived)(9.0) == [4.0]
        assert (guesses.guess_table(Material(e=0.7)).status == 0).any()
    _clear()
    warnings = _warnings(caplog)
    assert len(warnings) == 1 and str(blocker) in warnings[0] and "uncached" in warnings[0]
    assert len(derived) == 2 and calls == [Material(e=0.7)] and blocker.read_text() == "not a folder"


def _damage(path, fault):
    data = path.read_bytes()
    if fault == "folder":
        path.unlink()
        path.mkdir()
    elif fault == "truncated":
        path.write_bytes(data[:len(data) // 2])
    else:   # garbled: the same length, other bytes in the middle
        middle = len(data) // 2
        path.write_bytes(data[:middle] + bytes(b ^ 0x5A for b in data[middle:middle + 64]) + data[middle + 64:])


@pytest.mark.parametrize("fault", ["truncated", "garbled", "folder"])
def test_damaged_generated_code_cache(empty_cache, caplog, fault):
    derived = []
    _probe(derived)
    path, = empty_cache.glob("probe-*.py")
    _damage(path, fault)
    with caplog.at_level(logging.WARNING, logger="granslepc"):
        assert _probe(derived)(16.0) == [5.0]
    warnings = _warnings(caplog)
    assert len(warnings) == 1 and str(path) in warnings[0] and len(derived) == 2
    assert _probe(derived)(1.0) == [2.0] and len(derived) == (3 if fault == "folder" else 2)   # replaced


@pytest.mark.slow
@pytest.mark.parametrize("fault", ["truncated", "garbled", "folder"])
def test_damaged_guess_table_cache(empty_cache, monkeypatch, caplog, fault):
    material = Material(e=0.7)
    calls = _small_builder(monkeypatch)
    first = guesses.guess_table(material)
    path = empty_cache / os.path.basename(guesses._table_files(material)[1])
    _damage(path, fault)
    _clear()
    with caplog.at_level(logging.WARNING, logger="granslepc"):
        table = guesses.guess_table(material)
    warnings = _warnings(caplog)
    assert len(warnings) == 1 and str(path) in warnings[0] and len(calls) == 2
    np.testing.assert_array_equal(table.status, first.status)
    _clear()
    assert (guesses.stored_table(material) is None) == (fault == "folder")   # replaced unless a folder


@pytest.mark.slow
def test_cli_runs_with_the_cache_home_a_file(tmp_path):
    """The command line with XDG_CACHE_HOME set to a file: the flow, exit 0, one warning."""
    blocker = tmp_path / "cache-file"
    blocker.write_text("")
    env = {k: v for k, v in clean_env().items() if k != "GRANSLEPC_CACHE_DIR"}
    env["XDG_CACHE_HOME"] = str(blocker)
    out = subprocess.run([sys.executable, "-m", "granslepc", "baseflow", "--theta", str(POINT_B[0]), "--nu-wall",
                          str(POINT_B[1]), "--json"], cwd=tmp_path, env=env, capture_output=True, text=True,
                         timeout=120)
    assert out.returncode == 0, out.stderr
    assert json.loads(out.stdout)["h"] == pytest.approx(12.8, rel=1e-8)
    warnings = [line for line in out.stderr.splitlines() if "WARNING" in line]
    assert len(warnings) == 1 and str(blocker) in warnings[0], out.stderr


# 7. thread variables -------------------------------------------------------------------------------------------

@pytest.mark.parametrize("environ, expected", [({"OMP_NUM_THREADS": "abc"}, 1), ({"OPENBLAS_NUM_THREADS": "0"}, 1),
                                               ({"OPENBLAS_NUM_THREADS": "-2"}, 1),
                                               ({"OPENBLAS_NUM_THREADS": "2", "OMP_NUM_THREADS": "2.5"}, 2)])
def test_bad_thread_variable_warned_and_ignored(caplog, environ, expected):
    pytest.importorskip("threadpoolctl")
    bad = [name for name, value in environ.items() if not value.isdigit() or value == "0"]
    try:
        threads.limit(3)
        with caplog.at_level(logging.WARNING, logger="granslepc"):
            set_ = threads.for_cli(None, environ)
        warnings = _warnings(caplog)
        assert len(warnings) == len(bad) and all(name in w for name, w in zip(bad, warnings))
        assert set_ and all(n == expected for lib, n in set_.items() if lib != "openmp")
    finally:
        threads.limit(1)
