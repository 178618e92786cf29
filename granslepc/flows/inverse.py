"""Inverse map (h, nubar) -> (theta, nu0(0)) of steady uniform flows (paper section 3.2: the map is univocal).

A damped quasi-Newton iteration on r(theta, log nu0(0)) = (log h - log h*, nubar - nubar*): a
finite-difference Jacobian updated by Broyden's rank-one formula (recomputed when a step fails), and step
halving whenever a trial point has no steady flow or does not reduce |r|. Converged when |h - h*| <= tol h* and |nubar - nubar*| <= tol nubar*.
The iteration tracks log u0(0) beside r, with its own Broyden row: each trial flow's shooting starts from the
slip velocity predicted for it (the bracket's width sets most of a base flow's cost).
"""
from __future__ import annotations

import dataclasses
import functools
import hashlib
import io
import logging
import math
import os
import time
import zipfile

import numpy as np

from .. import parallel
from ..errors import InputError
from ..physics import codegen
from ..physics.model import Material
from . import atlas, baseflow
from .atlas import Grid
from .baseflow import BaseFlow, NoSteadyFlow

log = logging.getLogger(__name__)

def check_target(h: float, nubar: float, material: Material) -> None:
    if not (isinstance(h, (int, float)) and 1.0 <= h < baseflow.Z_LIMIT):
        raise InputError(f"h must be in [1, {baseflow.Z_LIMIT:g}) grain diameters, got {h!r}")
    if not (isinstance(nubar, (int, float)) and 0.0 < nubar < material.nu_m):
        raise InputError(f"nubar must be in (0, nu_m = {material.nu_m}), got {nubar!r}")


def check_guess(guess, material: Material) -> tuple:
    """(theta, nu_wall) of a starting point: two real numbers, theta in (0, 90) degrees, nu_wall in (0, nu_m)."""
    try:
        theta, nu_wall = (float(v) for v in guess)
    except (TypeError, ValueError):
        raise InputError(f"guess must be (theta, nu_wall), two numbers, got {guess!r}") from None
    if not (0.0 < theta < 90.0 and 0.0 < nu_wall < material.nu_m):
        raise InputError(f"guess must have theta in (0, 90) degrees and nu_wall in (0, nu_m = {material.nu_m}), "
                         f"got {guess!r}")
    return theta, nu_wall


def _state(flow: BaseFlow) -> np.ndarray:
    """(log h, nubar, log u0(0)): the residual's quantities and the slip velocity that Newton tracks."""
    return np.array([math.log(flow.h), flow.nubar, math.log(flow.u_slip)])


def _misfit(state: np.ndarray, target: np.ndarray) -> float:
    return float(np.linalg.norm(state[:2] - target))


def _flow(material, x, u_guess=None):
    theta, log_nu = x
    nu_wall = math.exp(log_nu)
    if not (0.0 < theta < 90.0 and nu_wall < material.nu_m):
        raise NoSteadyFlow("outside the control-parameter range")
    return baseflow.solve(material, float(theta), nu_wall, u_guess=u_guess)


# finite-difference steps in (theta, log nu0(0)) of the Jacobian (where a step fails, or none is known)
STEPS = (1e-4, 1e-5)


def _jacobian(material, x, flow, state):
    """Finite-difference Jacobian d(log h, nubar, log u0(0))/d(theta, log nu0(0)) at x (one-sided, backwards
    where forwards has no flow)."""
    J = np.empty((3, 2))
    for j in range(2):
        dx = np.zeros(2)
        dx[j] = STEPS[j]
        try:
            J[:, j] = (_state(_flow(material, x + dx, flow.u_slip)) - state) / STEPS[j]
        except NoSteadyFlow:
            J[:, j] = (state - _state(_flow(material, x - dx, flow.u_slip))) / STEPS[j]
    return J


def _line_search(material, target, x, state, J, step, lam_min):
    """(lam, trial flow, its state) for the first lam = 1, 1/2, ... >= lam_min that reduces the misfit, or
    None; each trial shoots from the slip velocity that J predicts for it."""
    lam = 1.0
    while lam >= lam_min:
        try:
            trial = _flow(material, x + lam * step, math.exp(state[2] + J[2] @ (lam * step)))
            state_trial = _state(trial)
            if _misfit(state_trial, target) < _misfit(state, target):
                return lam, trial, state_trial
        except NoSteadyFlow:
            pass
        lam /= 2
    return None


def _newton(material, h, nubar, x, flow, tol, max_iter, J=None):
    """Damped quasi-Newton from x (whose flow is given): a finite-difference Jacobian (unless J is given),
    then Broyden updates, recomputed by differences when a step fails. Returns (x, flow, converged, J)."""
    target = np.array([math.log(h), nubar])
    state = _state(flow)
    fresh = J is None
    for _ in range(max_iter):
        if abs(flow.h - h) <= tol * h and abs(flow.nubar - nubar) <= tol * nubar:
            return x, flow, True, J
        if J is None:
            J, fresh = _jacobian(material, x, flow, state), True
        step = -np.linalg.solve(J[:2], state[:2] - target)
        step *= min(1.0, 2.0 / max(abs(step[0]), 1e-300), 0.5 / max(abs(step[1]), 1e-300))  # trust region
        # a Broyden step that needs more than three halvings is not worth following: difference again
        found = _line_search(material, target, x, state, J, step, 1e-3 if fresh else 0.125)
        if found is None:
            if fresh:
                return x, flow, False, J
            J = None
            continue
        lam, flow, state_new = found
        dx = lam * step
        J = J + np.outer(state_new - state - J @ dx, dx) / (dx @ dx)   # Broyden's update
        x, state, fresh = x + dx, state_new, False
    return x, flow, False, J


def solve(material: Material, h: float, nubar: float, tol: float = 1e-8, guess=None,
          max_iter: int = 40) -> BaseFlow:
    """The steady flow of thickness h and mean density nubar; NoSteadyFlow if Newton cannot reach it.
    Without a guess, Newton starts from the guess table (:func:`guess_table`), and where that fails from the
    refined guess (:func:`refined_guess`)."""
    check_target(h, nubar, material)
    if not 1e-12 <= tol <= 1e-2:
        raise InputError(f"tol must be in [1e-12, 1e-2], got {tol!r}")
    if guess is not None:
        return continued(material, h, nubar, guess, tol, max_iter)[0]
    table = guess_table(material)
    check_envelope(table, h, nubar)
    theta, nu_wall, u_slip, jacobian = _locate(table, h, nubar)
    try:
        return continued(material, h, nubar, (theta, nu_wall), tol, max_iter, u_slip, jacobian)[0]
    except NoSteadyFlow:
        return continued(material, h, nubar, refined_guess(material, h, nubar), tol, max_iter)[0]


# the quick refusal: the thickest steady flow of density nubar is taken to be at most ENVELOPE_FACTOR times the
# thickest flow of the guess table with a mean density >= nubar - ENVELOPE_BAND (the table's nodes miss part of the
# domain: its thick dense sliver, the top of the range). For the paper's material the known flows are at most 1.25x
# that envelope: the inverse map's (h 30, nubar 0.3), (25, 0.35) and (20, 0.4) (docs/inverse-map.md) 1.25x, 1.20x,
# 0.96x; the flows of three finer atlases (20.5-21.3, 21.8-22.6 and 22.8-23.4 deg, where the domain ends) at most
# 1.02x, at the packing edge (nu0 -> nu_m at h 15.4, nubar 0.50); (h 40, nubar 0.45) is 2.65x.
ENVELOPE_FACTOR = 2.0
ENVELOPE_BAND = 0.1


def check_envelope(table: GuessTable, h: float, nubar: float) -> None:
    """NoSteadyFlow where (h, nubar) is clearly outside the steady-flow domain that the guess table samples: denser
    than all its flows (reason 'collapse'), or thicker than its envelope allows (ENVELOPE_FACTOR)."""
    material, ok = table.material, table.status == 0
    dense = ok & (table.table["nubar"] >= nubar - ENVELOPE_BAND)
    where = f"h = {h}, nubar = {nubar} for e = {material.e}, phi = {material.phi}"
    if not dense.any():
        raise NoSteadyFlow(f"no steady flow with {where}: denser than every flow of its guess table (nubar <= "
                           f"{np.max(table.table['nubar'][ok], initial=0.0):.4g})", "collapse")
    h_max = float(np.max(table.table["h"][dense]))
    if h > ENVELOPE_FACTOR * h_max:
        raise NoSteadyFlow(f"no steady flow with {where}: the thickest flow of its guess table with nubar >= "
                           f"{nubar - ENVELOPE_BAND:.4g} has h = {h_max:.4g}, and steady flows are at most "
                           f"{ENVELOPE_FACTOR:g} times thicker than the table's (docs/inverse-map.md)")


def continued(material: Material, h: float, nubar: float, guess, tol: float = 1e-8, max_iter: int = 40,
              u_guess: float | None = None, jacobian=None) -> tuple:
    """(flow, Jacobian) from a guess (theta, nu_wall), a slip velocity and the Jacobian
    d(log h, nubar, log u0(0))/d(theta, log nu_wall) (3 x 2) of a neighbouring solution (continuation along a
    line of the (h, nubar) plane: no finite-difference Jacobian, and few shots per flow). The guess may be that
    neighbouring flow itself (a BaseFlow of `material`: it is not shot again, and u_guess is its own)."""
    if isinstance(guess, BaseFlow):
        if guess.material != material:
            raise InputError(f"the guess flow is of another material ({guess.material}, not {material})")
        flow, x = guess, np.array([guess.theta_deg, math.log(guess.nu_wall)])
    else:
        theta0, nu0 = check_guess(guess, material)
        x = np.array([theta0, math.log(nu0)])
        try:
            flow = _flow(material, x, u_guess)
        except NoSteadyFlow as exc:
            raise NoSteadyFlow(f"the initial guess theta = {theta0}, nu_wall = {nu0} has no steady flow ({exc})")
    J = None if jacobian is None else np.array(jacobian, dtype=float).reshape(3, 2)
    x, flow, converged, J = _newton(material, h, nubar, x, flow, tol, max_iter, J)
    if converged:
        return flow, J
    raise NoSteadyFlow(f"no steady flow found with h = {h}, nubar = {nubar} (Newton stopped at theta = "
                       f"{x[0]:.6g} deg, nu_wall = {math.exp(x[1]):.6g}: h = {flow.h:.6g}, nubar = {flow.nubar:.6g}); "
                       f"(h, nubar) is probably outside the steady-flow domain for e = {material.e}, "
                       f"phi = {material.phi}")


GUESS_GRID_DEFINITION = ((8.0, 40.0), 17, (0.002, 0.58), 10)   # theta range (deg), rows, nu0(0) range, columns
GUESS_GRID = Grid.spaced(*GUESS_GRID_DEFINITION)
GUESS_FINE = (0.25, 32)     # second guess atlas over the rows holding flows: row spacing (deg), columns
GUESS_REFINE = ((2.0, 2.5), (0.5, 1.3))   # local grids: half-widths in theta (deg) and factors in nu0(0)


GUESS_TABLE_VERSION = 4   # stored in the table ('version'): bump when the table layout or its computation change
GUESS_QUANTITIES = ("h", "nubar", "u_slip")
PACKAGE_TABLES = os.path.join(os.path.dirname(os.path.abspath(__file__)), "data")
# the up-front estimate: base flows of a table (the paper's: 170 + 49 x 32) and their cost on one core of the 2-core
# development machine (2026-12-17: e 0.7, 1738 flows in 171 s)
TYPICAL_FLOWS = 1740
SECONDS_PER_FLOW = 0.1


@dataclasses.dataclass(frozen=True, eq=False)
class GuessTable:
    """Where the steady flows of a material lie: status, h, nubar and u0(0) over a (theta, nu0(0)) grid."""

    material: Material
    grid: Grid
    status: np.ndarray
    table: dict


def _canonical(value) -> str:
    """Text of a parameter set that is the same on every CPU and Python: floats to 12 significant digits
    (1 and 1.0 alike), tuples element by element, anything else by repr."""
    if isinstance(value, (tuple, list)):
        return "(" + ", ".join(_canonical(v) for v in value) + ")"
    if isinstance(value, (int, float)) and not isinstance(value, bool):
        return f"{float(value):.12g}"
    return repr(value)


def _definition(material: Material) -> str:
    """What defines a table: the material's parameters and the two atlases' definitions (not their nodes)."""
    return _canonical((dataclasses.astuple(material), GUESS_GRID_DEFINITION, GUESS_FINE))


def _table_files(material: Material) -> list:
    """The shipped table's path, then the cache's (None without a usable cache folder)."""
    name = f"guess-{hashlib.sha256(_definition(material).encode()).hexdigest()[:16]}.npz"
    return [os.path.join(PACKAGE_TABLES, name), codegen.cache_path(name)]


def _atlas_table(material: Material, comm=None) -> GuessTable:
    """GUESS_GRID, then a finer atlas over its rows that hold flows (one coarse row spacing either side): the
    steady-flow domain is narrow in theta near its top (thick, dense flows), which coarse rows miss. Progress
    lines (done/total, ETA) on logging, an estimate up front. comm (mpi4py): the atlases' rows dealt over its
    ranks (collective; every rank gets the whole table)."""
    step, n_nu = GUESS_FINE
    coarse_flows = GUESS_GRID.shape[0] * GUESS_GRID.shape[1]
    log.info("building the guess table of %s (once; cached for later runs): a %d x %d atlas, then one of %g deg x "
             "%d over the angles that hold flows (about %d base flows, %.0f s on one core at %.2f s a flow)",
             material, *GUESS_GRID.shape, step, n_nu, TYPICAL_FLOWS, TYPICAL_FLOWS * SECONDS_PER_FLOW,
             SECONDS_PER_FLOW)
    if comm is not None and comm.Get_size() > 1:
        log.info("guess table: the atlases' rows dealt over %d ranks", comm.Get_size())
    start = time.perf_counter()
    coarse = atlas.compute(material, GUESS_GRID, h_max=math.inf, rtol=1e-6, roots=False,
                           mapper=_progress("coarse", comm))
    rows = np.asarray(GUESS_GRID.theta_deg)[(coarse.status == 0).any(axis=1)]
    result = coarse
    if rows.size:
        spacing = GUESS_GRID.theta_deg[1] - GUESS_GRID.theta_deg[0]
        lo, hi = max(rows.min() - spacing, 0.5), min(rows.max() + spacing, 89.5)
        fine = Grid.spaced((lo, hi), int(round((hi - lo) / step)) + 1,
                           (GUESS_GRID.nu_wall[0], GUESS_GRID.nu_wall[-1]), n_nu)
        per_flow = (time.perf_counter() - start) / coarse_flows
        log.info("guess table: the fine atlas, %d x %d flows, about %.0f s (%.2f s a flow so far)", *fine.shape,
                 per_flow * fine.shape[0] * fine.shape[1], per_flow)
        result = atlas.compute(material, fine, h_max=math.inf, rtol=1e-6, roots=False, mapper=_progress("fine", comm))
    log.info("guess table of %s built in %.0f s", material, time.perf_counter() - start)
    return GuessTable(material, result.grid, result.status, {q: result.table[q] for q in GUESS_QUANTITIES})


def _progress(stage: str, comm=None):
    """The atlas's mapper, rows dealt over the ranks of `comm` (serial without), with a progress line per row
    (sweep.run's: done/total, ETA; rank 0 only)."""
    def map_rows(func, tasks, label=""):
        return parallel.run(func, tasks, comm=comm, label=f"guess table, {stage} {label}")
    return map_rows


@functools.lru_cache(maxsize=8)
def guess_table(material: Material) -> GuessTable:
    """The guess table of `material`: shipped in the package for the paper's materials, else cached under the
    user's cache directory (codegen.cache_dir), else computed (minutes: two atlases) and cached. A table only gives
    Newton's starting point; the flow found is the material's own, whatever version computed the table."""
    table = stored_table(material)
    if table is not None:
        return table
    table = _atlas_table(material)
    write_guess_table(table, _table_files(material)[1])
    return table


def share_table(material: Material, comm=None) -> None:
    """Collective over the ranks of `comm` (mpi4py): where `material` has no shipped or cached guess table, they
    build it together (_atlas_table's rows dealt over them) and rank 0 caches it, so that each later
    guess_table(material), on any rank, reads it instead of building it again on one core. Serial, or without a
    usable cache folder (the table could not be handed on), nothing is done: guess_table builds it itself."""
    if comm is None or comm.Get_size() == 1 or _table_files(material)[1] is None:
        return
    if parallel.on_root(lambda: stored_table(material) is not None, comm):
        return
    table = _atlas_table(material, comm)
    if comm.Get_rank() == 0:
        write_guess_table(table, _table_files(material)[1])
    comm.Barrier()


def stored_table(material: Material) -> GuessTable | None:
    """The guess table of `material` where one is shipped or cached, else None (nothing is computed). A file that
    cannot be read, is damaged or holds another version or definition is skipped with a warning naming it."""
    for path in _table_files(material):
        if path is None:
            continue
        try:
            stat = os.stat(path)
        except FileNotFoundError:
            continue
        except OSError as exc:
            codegen.warn_once(f"ignoring the guess table {path} ({exc.strerror or exc})")
            continue
        try:
            return _read_table(material, path, stat.st_mtime_ns, stat.st_size)
        except (OSError, ValueError, KeyError, EOFError, zipfile.BadZipFile) as exc:
            codegen.warn_once(f"ignoring the guess table {path} ({exc})")
    return None


@functools.lru_cache(maxsize=8)
def _read_table(material: Material, path: str, mtime_ns: int, size: int) -> GuessTable:
    """A table file, read once per process and version of the file; ValueError where its content is not the
    table of `material` under this GUESS_TABLE_VERSION and definition."""
    with np.load(path) as data:
        if int(data["version"]) != GUESS_TABLE_VERSION:
            raise ValueError(f"table version {int(data['version'])}, not {GUESS_TABLE_VERSION}")
        if str(data["definition"]) != _definition(material):
            raise ValueError(f"a table of {data['definition']}")
        grid = Grid(tuple(data["theta_deg"]), tuple(data["nu_wall"]))
        return GuessTable(material, grid, data["status"], {q: data[q] for q in GUESS_QUANTITIES})


def slip_guess(material: Material, theta_deg: float, nu_wall: float) -> float | None:
    """u0(0) of the flow at (theta, nu_wall) interpolated over the stored guess table (log u0(0) linear in theta
    and log nu0(0) over the half cell holding the point, where its three corners are flows: the domain's edge
    cuts cells), for baseflow.solve's u_guess: the shooting then brackets from there (about 12 shots instead of
    30). None where no table is stored or a corner has no flow."""
    table = stored_table(material)
    if table is None:
        return None
    theta, log_nu = np.asarray(table.grid.theta_deg), np.log(table.grid.nu_wall)
    i, j = np.searchsorted(theta, theta_deg) - 1, np.searchsorted(log_nu, math.log(nu_wall)) - 1
    if not (0 <= i < theta.size - 1 and 0 <= j < log_nu.size - 1):
        return None
    a = (theta_deg - theta[i]) / (theta[i + 1] - theta[i])
    b = (math.log(nu_wall) - log_nu[j]) / (log_nu[j + 1] - log_nu[j])
    if a + b > 1:   # the upper half cell, seen from its corner (i + 1, j + 1)
        a, b, corner, across = 1 - a, 1 - b, (i + 1, j + 1), (-1, -1)
    else:
        corner, across = (i, j), (1, 1)
    points = [corner, (corner[0] + across[0], corner[1]), (corner[0], corner[1] + across[1])]
    if not all(table.status[p] == 0 for p in points):
        return None
    u0, u1, u2 = (math.log(table.table["u_slip"][p]) for p in points)
    return float(math.exp(u0 + a * (u1 - u0) + b * (u2 - u0)))


def write_guess_table(table: GuessTable, path: str | None) -> None:
    buffer = io.BytesIO()
    np.savez(buffer, version=GUESS_TABLE_VERSION, definition=_definition(table.material),
             theta_deg=np.asarray(table.grid.theta_deg), nu_wall=np.asarray(table.grid.nu_wall),
             status=table.status, **{q: table.table[q] for q in GUESS_QUANTITIES})
    codegen.write_cached(path, buffer.getvalue(), "guess table")


def refined_guess(material: Material, h: float, nubar: float) -> tuple:
    """(theta, nu_wall) for the inverse map: located on the guess table, then on two local 5 x 5 atlases around
    that point (GUESS_REFINE), each by interpolation over the triangle holding the target."""
    theta, nu, _, _ = _locate(guess_table(material), h, nubar)
    for half_width, factor in GUESS_REFINE:
        grid = Grid.spaced((max(theta - half_width, 0.5), min(theta + half_width, 89.5)), 5,
                           (nu / factor, min(nu * factor, 0.999 * material.nu_m)), 5)
        theta, nu, _, _ = _locate(atlas.compute(material, grid, h_max=math.inf, rtol=1e-6, roots=False), h, nubar)
    return theta, nu


def _locate(table, h: float, nubar: float) -> tuple:
    """(theta, nu0(0), u0(0), J): linear interpolation of (theta, log nu0(0), log u0(0)) over the atlas triangle
    (half a grid cell, all three corners flows) whose image in (log h, nubar) holds the target, with J the
    triangle's Jacobian d(log h, nubar, log u0(0))/d(theta, log nu0(0)) (Newton's first one); else the atlas
    flow nearest to it and J None."""
    material = table.material
    ok = table.status == 0
    if not ok.any():
        raise NoSteadyFlow(f"no steady flow on the atlas grid for e = {material.e}, phi = {material.phi}")
    X = np.log(table.table["h"])
    Y = table.table["nubar"]
    U = np.log(table.table["u_slip"])
    T, N = np.meshgrid(table.grid.theta_deg, np.log(table.grid.nu_wall), indexing="ij")
    target = np.array([math.log(h), nubar])
    for i in range(ok.shape[0] - 1):
        for j in range(ok.shape[1] - 1):
            for tri in (((i, j), (i + 1, j), (i, j + 1)), ((i + 1, j + 1), (i, j + 1), (i + 1, j))):
                if not all(ok[p] for p in tri):
                    continue
                P = np.array([[X[p], Y[p]] for p in tri])
                M = np.column_stack([P[1] - P[0], P[2] - P[0]])
                if abs(np.linalg.det(M)) < 1e-300:
                    continue
                w1, w2 = np.linalg.solve(M, target - P[0])
                if w1 >= 0 and w2 >= 0 and w1 + w2 <= 1:
                    w = np.array([1 - w1 - w2, w1, w2])
                    Q = np.array([[T[p] for p in tri], [N[p] for p in tri]])
                    u = np.array([U[p] for p in tri])
                    J = np.vstack([M, u[1:] - u[0]]) @ np.linalg.inv(Q[:, 1:] - Q[:, :1])
                    return float(w @ Q[0]), float(math.exp(w @ Q[1])), float(math.exp(w @ u)), J
    scale = np.array([np.nanstd(X[ok]), np.nanstd(Y[ok])])
    d = np.where(ok, np.hypot((X - target[0]) / scale[0], (Y - target[1]) / scale[1]), np.inf)
    i, j = np.unravel_index(np.argmin(d), d.shape)
    return float(T[i, j]), float(math.exp(N[i, j])), float(math.exp(U[i, j])), None

