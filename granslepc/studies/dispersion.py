"""Dispersion relations sigma(k) of one base flow and its most dangerous mode (paper section 5.1, figure 5).

Along the wavenumbers the rightmost isolated modes are followed by continuation: each k refines the previous
k's modes, extrapolated linearly in k (spectrum.compute with ``near``), together with the scout's candidates
right of them (``rescout``: a branch that overtakes the continued ones, e.g. a short-wave branch crossing a
long-wave one, is caught at the first grid k where it leads); the first k, and any k where the continuation
keeps fewer than `nev` modes, is scouted afresh. The most dangerous mode is the maximum over k of
Re sigma of the rightmost *physical* mode (:func:`leading`: an unresolved eigenvalue gives no growth rate),
located by a bounded 1-D optimisation in log k between the neighbours of the best grid point, to K_RTOL
relative in k (not read off the grid).
"""
from __future__ import annotations

import dataclasses
import logging
import math

import numpy as np
from scipy.optimize import minimize_scalar

from ..errors import InputError
from ..flows.baseflow import BaseFlow
from ..settings import DEFAULT, Settings
from ..stability import levels, spectrum
from ..stability.problem import StabilityProblem

log = logging.getLogger(__name__)

K_RTOL = 1e-4           # relative accuracy of the most dangerous k
K_GRID = (0.02, 1.0, 25)   # the default wavenumbers (command line, Python API): linspace(k_min, k_max, nk)
KIND_CODES = {kind: i for i, kind in enumerate(spectrum.KINDS)}   # kind -> integer flag of the result files
NO_MODE = "none"        # kind where fewer than nev modes were found (flag -1 in files)
EXCLUDED = 1e3          # what the optimisers minimise where no physical mode gives -Re sigma: finite (Brent does
                        # arithmetic on the values: an infinity makes NaN) and above any decay rate met


@dataclasses.dataclass(frozen=True)
class Problem:
    """How the stability problem of a flow at a wavenumber is posed: far field, PETSc scalar type, mechanism
    scales (problem.StabilityProblem)."""

    farfield: str = "exact"
    real: bool = True
    gravity: float = 1.0
    dissipation: float = 1.0
    kx: float = 0.0           # streamwise wavenumber (oblique modes need real=False)

    def at(self, flow: BaseFlow, k: float) -> StabilityProblem:
        return StabilityProblem(flow, k, kx=self.kx, farfield=self.farfield, real=self.real, gravity=self.gravity,
                                dissipation=self.dissipation)


@dataclasses.dataclass
class Dispersion:
    """sigma (nk, nev) complex (NaN where no mode), error, kind (strings, spectrum.KINDS or NO_MODE), n and limit
    (why a mode is unresolved: refinement.LIMITS, '' otherwise) of the rightmost isolated modes at each k, rightmost
    first; most_dangerous: {k, re, im, error, kind, at_edge}."""

    k: np.ndarray
    sigma: np.ndarray
    error: np.ndarray
    kind: np.ndarray
    n: np.ndarray
    limit: np.ndarray
    most_dangerous: dict
    info: dict
    best_modes: list        # the modes at the most dangerous k (continuation of later searches)


def _rows(modes, nev):
    sigma = np.full(nev, np.nan + 1j * np.nan)
    error = np.full(nev, np.nan)
    kind = np.full(nev, NO_MODE, dtype=object)
    n = np.zeros(nev, dtype=np.int32)
    limit = np.full(nev, "", dtype=object)
    for i, m in enumerate(modes[:nev]):
        sigma[i], error[i], kind[i], n[i], limit[i] = m.sigma, m.error, m.kind, m.n, m.limit
    return sigma, error, kind, n, limit


def codes(kind) -> np.ndarray:
    """The int8 flags of kind strings as result files store them (KIND_CODES; -1 for NO_MODE)."""
    return np.vectorize(lambda name: KIND_CODES.get(name, -1), otypes=[np.int8])(np.asarray(kind, dtype=object))


def leading(modes):
    """The rightmost physical mode of `modes` (rightmost first), or None: only a physical mode gives a growth
    rate."""
    return next((m for m in modes if m.physical), None)


def growth(modes) -> float:
    """Re sigma of the leading physical mode, -inf where there is none."""
    m = leading(modes)
    return m.sigma.real if m is not None else -math.inf


def leading_sigma(sigma, kind) -> np.ndarray:
    """leading over result arrays (sigma and kinds, the last axis the modes, rightmost first): sigma of the
    leading physical mode at each point, NaN where there is none."""
    physical = np.asarray(kind, dtype=object) == "physical"
    first = np.take_along_axis(np.asarray(sigma), np.argmax(physical, axis=-1)[..., None], axis=-1)[..., 0]
    return np.where(physical.any(axis=-1), first, np.nan + 1j * np.nan)


def unresolved(result) -> str:
    """Why a relation (a Dispersion, or an oblique.ObliqueMap: its rows over kx) is not converged: each
    unresolved mode and why (refinement.LIMITS), e.g. "k = 0.3: leading mode unresolved, error 2.0e-03 at n 3038
    (stalled)"; '' where there is none."""
    kxs = getattr(result, "kx", None)
    out = []
    for where in np.argwhere(np.asarray(result.kind, dtype=object) == "unresolved"):
        *row, j = where
        at = f"k = {result.k[row[-1]]:.4g}" if kxs is None or np.ndim(kxs) == 0 else \
            f"kx = {kxs[row[0]]:.4g}, k = {result.k[row[-1]]:.4g}"
        which = "leading mode" if j == 0 else f"mode {j}"
        why = result.limit[tuple(where)]
        out.append(f"{at}: {which} unresolved, error {result.error[tuple(where)]:.1e} at n {result.n[tuple(where)]}"
                   + (f" ({why})" if why else ""))
    return "; ".join(out)


def _extrapolate(history, k):
    """Targets at k from the modes at the last two wavenumbers (linear in k, matched by nearest value)."""
    (k1, modes1) = history[-1]
    if len(history) < 2:
        return [m.sigma for m in modes1]
    k0, modes0 = history[-2]
    targets = []
    for m in modes1:
        if not modes0:
            targets.append(m.sigma)
            continue
        before = min(modes0, key=lambda p: abs(p.sigma - m.sigma)).sigma
        targets.append(m.sigma + (m.sigma - before) * (k - k1) / (k1 - k0))
    return targets


def modes_at(flow: BaseFlow, k: float, problem: Problem, nev: int, near=None, min_kept: int | None = None,
             rescout: bool = False, settings: Settings = DEFAULT, comm=None) -> list:
    """The nev rightmost isolated modes at k: refined from `near` where given (with the scout's candidates right
    of them where rescout) and at least min_kept (default nev) of them survive, scouted otherwise. Only the
    modes are kept: spurious candidates are not followed into the continuum (spectrum.compute walk_spurious)."""
    p = problem.at(flow, k)
    if near:
        result = spectrum.compute(p, len(near), settings, near=near, rescout=rescout, comm=comm, walk_spurious=False)
        kept = _distinct(result.modes)
        if len(kept) >= min(min_kept or nev, len(near)):
            return kept[:nev]
        log.debug("continuation kept %d of %d modes at k = %g: scouting", len(kept), len(near), k)
    return spectrum.compute(p, nev, settings, comm=comm, walk_spurious=False).modes


def _distinct(modes):
    out = []
    for m in sorted(modes, key=lambda m: -m.sigma.real):
        if not any(abs(m.sigma - o.sigma) <= levels.SAME * max(abs(o.sigma), 1e-3) for o in out):
            out.append(m)
    return out


def compute(flow: BaseFlow, ks, nev: int = 2, problem: Problem = Problem(), near=None,
            optimise: bool = True, xatol: float = K_RTOL, min_kept: int | None = None, scout_at: int = 0,
            settings: Settings = DEFAULT, comm=None) -> Dispersion:
    """sigma(k) over the wavenumbers `ks` (increasing) by continuation from ks[scout_at] (scouted) up to the
    last k and down to the first, and the most dangerous mode.

    near: approximate eigenvalues at each k (one list per k, e.g. a neighbouring flow's sigma rows) instead of
    the continuation along k; settings, comm: those of every spectrum.compute; xatol: accuracy of the most
    dangerous k (relative); min_kept: modes that must survive a continuation step (default nev) before a fresh
    scout is paid for.
    """
    ks = np.asarray(ks, dtype=float)
    if ks.ndim != 1 or ks.size < 1 or not np.all(np.isfinite(ks)) or ks.min() <= 0 or np.any(np.diff(ks) <= 0):
        raise InputError(f"k must be increasing wavenumbers > 0, got {ks.tolist()!r}")
    if not (isinstance(nev, (int, np.integer)) and nev >= 1):
        raise InputError(f"nev must be an integer >= 1, got {nev!r}")
    if near is not None and len(near) != ks.size:
        raise InputError(f"near must hold one list of eigenvalues per k ({ks.size}), got {len(near)}")
    if not 0 <= scout_at < ks.size:
        raise InputError(f"scout_at must index the {ks.size} wavenumbers, got {scout_at!r}")
    found = {}
    for path in (range(scout_at, ks.size), range(scout_at - 1, -1, -1)):
        trail = [(ks[scout_at], found[scout_at])] if scout_at in found else []
        for i in path:
            if i in found:
                continue
            k = ks[i]
            targets = list(near[i]) if near is not None and len(near[i]) else (
                _extrapolate(trail, k) if trail else None)
            found[i] = modes_at(flow, k, problem, nev, near=targets, min_kept=min_kept, rescout=True,
                                settings=settings, comm=comm)
            trail.append((k, found[i]))
    history = [(k, found[i]) for i, k in enumerate(ks)]
    rows = [_rows(modes, nev) for _, modes in history]
    sigma, error, kind, n, limit = (np.array([r[j] for r in rows]) for j in range(5))
    best, best_modes = (most_dangerous(flow, ks, history, problem, xatol, min_kept, settings, comm) if optimise
                        else _grid_best(ks, history))
    return Dispersion(ks, sigma, error, kind, n, limit, best, {"nev": nev, "farfield": problem.farfield,
                                                                "gravity": problem.gravity,
                                                                "dissipation": problem.dissipation, "kx": problem.kx},
                      best_modes)


def _record(k, mode, at_edge):
    if mode is None:
        return {"k": float(k), "re": math.nan, "im": math.nan, "error": math.nan, "kind": "none",
                "at_edge": at_edge}
    return {"k": float(k), "re": mode.sigma.real, "im": mode.sigma.imag, "error": mode.error,
            "kind": mode.kind, "at_edge": at_edge}


def _grid_best(ks, history):
    rates = [growth(modes) for _, modes in history]
    i = int(np.argmax(rates))
    return _record(ks[i], leading(history[i][1]), i in (0, len(ks) - 1)), history[i][1]


def most_dangerous(flow: BaseFlow, ks, history, problem: Problem, xatol: float = K_RTOL, min_kept: int | None = None,
                   settings: Settings = DEFAULT, comm=None) -> tuple:
    """(record, modes) of max_k Re sigma of the leading physical mode: bounded Brent in log k between the
    neighbours of the best grid point to xatol in log k, each evaluation continued from the nearest grid point's
    modes (min_kept: as in compute). at_edge where the best grid point is the first or last k (then the value
    there: the maximum may lie outside the grid); record kind "none" (re NaN) where no k has a physical mode."""
    rates = [growth(modes) for _, modes in history]
    i = int(np.argmax(rates))
    if not math.isfinite(rates[i]) or i in (0, len(ks) - 1) or len(ks) < 3:
        return _grid_best(ks, history)
    known = {math.log(k): modes for k, modes in history}
    nev = max(max(len(modes) for _, modes in history), 1)
    log_k, modes = maximise(flow, (math.log(ks[i - 1]), math.log(ks[i + 1])), known, problem, nev, xatol, min_kept,
                            settings=settings, comm=comm)
    if growth(modes) < rates[i]:   # the optimiser can only improve on the grid
        return _grid_best(ks, history)
    return _record(math.exp(log_k), leading(modes), False), modes


def _rate(flow: BaseFlow, known: dict, problem: Problem, nev: int, min_kept, settings: Settings, comm):
    """(rate, evaluated): rate(log k) = Re sigma of the leading physical mode at this flow (-inf where none),
    each evaluation refining the modes of the nearest log k of `known` ({log k: modes}, e.g. of a
    neighbouring flow) or of `evaluated` ({log k: modes} at this flow, which every evaluation joins), starting
    at the resolution they ended at (dense flows need n ~ 1000: no climb through the levels each time)."""
    evaluated = {}

    def rate(log_k):
        if log_k not in evaluated:
            seeds = {**known, **evaluated}
            evaluated[log_k] = continued(flow, math.exp(log_k), seeds[min(seeds, key=lambda x: abs(x - log_k))],
                                         problem, nev, min_kept, settings, comm)
        return growth(evaluated[log_k])
    return rate, evaluated


def continued(flow: BaseFlow, k: float, modes: list, problem: Problem, nev: int, min_kept: int | None = None,
              settings: Settings = DEFAULT, comm=None) -> list:
    """modes_at k refining `modes` (of a nearby k or flow), starting at the resolution they ended at (dense flows
    need n ~ 1000: no climb through the levels each time)."""
    n = min(max([settings.n] + [m.n for m in modes]), settings.top)
    return modes_at(flow, k, problem, nev, near=[m.sigma for m in modes] or None, min_kept=min_kept,
                    settings=dataclasses.replace(settings, n=n), comm=comm)


def maximise(flow: BaseFlow, bounds, known: dict, problem: Problem, nev: int, xatol: float,
             min_kept: int | None = None, settings: Settings = DEFAULT, comm=None) -> tuple:
    """(log k, modes) of the maximum of Re sigma of the leading physical mode over log k in `bounds`, by
    bounded Brent to xatol (EXCLUDED where there is none); each evaluation refines the modes of the nearest
    log k already evaluated or of `known` ({log k: modes}, e.g. a neighbouring flow's)."""
    rate, evaluated = _rate(flow, known, problem, nev, min_kept, settings, comm)

    def objective(x):
        g = rate(x)
        return -g if math.isfinite(g) else EXCLUDED
    log_k = float(minimize_scalar(objective, bounds=bounds, method="bounded", options={"xatol": xatol}).x)
    rate(log_k)
    return log_k, evaluated[log_k]


def climb(flow: BaseFlow, log_k: float, step: float, known: dict, problem: Problem, nev: int,
          max_shifts: int = 8, min_kept: int | None = None, settings: Settings = DEFAULT, comm=None) -> tuple | None:
    """(log k, modes) of a local maximum of Re sigma of the leading physical mode near log_k, where a good guess is
    known (continuation): Re sigma at log_k and log_k +- step; the triple shifted by `step` towards its larger
    end until its middle is the largest (at most max_shifts times), then the vertex of the parabola through
    it, evaluated (3-4 solves where the guess is within a step; the vertex is within O(step^2) of the
    maximum). Evaluations are continued as in maximise. None where the shifts run out or a physical mode is
    missing."""
    rate, evaluated = _rate(flow, known, problem, nev, min_kept, settings, comm)
    x = np.array([log_k - step, log_k, log_k + step])
    g = np.array([rate(v) for v in x])
    for shifts in range(max_shifts + 1):
        if not np.all(np.isfinite(g)):
            return None
        if g[1] >= g[0] and g[1] >= g[2]:
            break
        if shifts == max_shifts:
            return None
        side = 1 if g[2] > g[0] else -1
        x = x + side * step
        g = np.roll(g, -side)
        g[1 + side] = rate(x[1 + side])
    curvature = g[0] - 2 * g[1] + g[2]
    vertex = float(x[1] + (0.5 * step * (g[0] - g[2]) / curvature if curvature < 0 else 0.0))
    rate(vertex)
    best = max(evaluated, key=rate)
    return best, evaluated[best]
