"""Oblique modes exp(sigma t + i kx x + i k y): the growth-rate map over (kx, k) and the most dangerous mode by
2-D optimisation (the paper's open question: Squire's theorem does not hold for granular flows).

sigma(-kx, k) = conj sigma(kx, k) (the mirror x -> -x, tested), so kx >= 0 covers the plane. Each row of the
map is a dispersion relation over k at fixed kx (dispersion.compute, by continuation along k); rows are
scouted afresh (the advection -i kx u0 moves the modes far from the previous row's). The most dangerous
mode maximises Re sigma of the rightmost physical mode (dispersion.leading: an unresolved eigenvalue gives no
growth rate) over (kx, log k) by Nelder-Mead from the best grid point, each evaluation refined from the nearest
point known.
"""
from __future__ import annotations

import dataclasses
import functools
import math

import numpy as np
from scipy.optimize import minimize

from ..errors import InputError
from ..flows.baseflow import BaseFlow
from ..settings import DEFAULT, Settings
from . import dispersion
from .dispersion import Problem

XATOL = 1e-4             # accuracy of the optimum in kx and log k


@dataclasses.dataclass
class ObliqueMap:
    kx: np.ndarray
    k: np.ndarray
    sigma: np.ndarray        # (nkx, nk, nev) complex, NaN where no mode
    error: np.ndarray        # (nkx, nk, nev)
    kind: np.ndarray         # (nkx, nk, nev) strings, as dispersion.Dispersion.kind
    n: np.ndarray            # (nkx, nk, nev) resolution of each mode
    limit: np.ndarray        # (nkx, nk, nev) why a mode is unresolved, as dispersion.Dispersion.limit
    most_dangerous: dict     # {kx, k, re, im, error, kind, at_edge}
    transverse: dict         # the most dangerous transverse mode (kx = 0 row), dispersion.most_dangerous


def compute(flow: BaseFlow, kxs, ks, problem: Problem, nev: int = 2, optimise: bool = True, mapper=map,
            settings: Settings = DEFAULT, comm=None) -> ObliqueMap:
    """The map over kxs (>= 0, increasing, the first 0 for the transverse reference) x ks and the most
    dangerous mode; problem.real must be False (the complex formulation). mapper(func, rows) computes the
    rows (one dispersion relation per kx): the builtin map, or sweep.mapper(comm) to deal them over MPI ranks
    (then `comm` must be each rank's own communicator); the optimisation runs on every rank alike."""
    kxs = np.asarray(kxs, dtype=float)
    if kxs.ndim != 1 or kxs.size < 1 or kxs[0] != 0 or np.any(np.diff(kxs) <= 0) or not np.all(np.isfinite(kxs)):
        raise InputError(f"kx must be increasing streamwise wavenumbers starting at 0, got {kxs.tolist()!r}")
    if problem.real:
        raise InputError("oblique modes need the complex formulation (Problem(real=False), complex PETSc build)")
    rows = list(mapper(functools.partial(_row, flow, ks, problem, nev, optimise, settings, comm), list(kxs)))
    sigma, error, kind, n, limit = (np.array([getattr(d, name) for d in rows])
                                    for name in ("sigma", "error", "kind", "n", "limit"))
    best = _grid_best(kxs, np.asarray(ks, dtype=float), sigma, kind)
    if optimise and best["kind"] != "none":
        best = _optimise(flow, problem, kxs, np.asarray(ks, dtype=float), sigma, best, nev, settings, comm)
    return ObliqueMap(kxs, np.asarray(ks, dtype=float), sigma, error, kind, n, limit, best, rows[0].most_dangerous)


def _row(flow, ks, problem, nev, optimise, settings, comm, kx):
    """The dispersion relation at one kx (the transverse row kx = 0 with its own maximum in k)."""
    return dispersion.compute(flow, ks, nev=nev, problem=dataclasses.replace(problem, kx=float(kx)),
                              optimise=kx == 0 and optimise, settings=settings, comm=comm)


def _grid_best(kxs, ks, sigma, kind) -> dict:
    """The map's point of largest Re sigma of the leading physical mode (dispersion.leading_sigma); kind "none"
    (re NaN) where no point has one."""
    lead = dispersion.leading_sigma(sigma, kind)
    growth = np.where(np.isfinite(lead.real), lead.real, -np.inf)
    i, j = np.unravel_index(int(np.argmax(growth)), growth.shape)
    s = lead[i, j]
    return {"kx": float(kxs[i]), "k": float(ks[j]), "re": float(s.real), "im": float(s.imag), "error": math.nan,
            "kind": "grid" if np.isfinite(s) else "none",
            "at_edge": bool(i == kxs.size - 1 or j in (0, ks.size - 1))}


def _optimise(flow, problem, kxs, ks, sigma, best, nev, settings, comm) -> dict:
    """Nelder-Mead over (kx, log k) from the best grid point, within the map's box."""
    known = {(float(kx), math.log(k)): [s for s in sigma[i, j] if np.isfinite(s)]
             for i, kx in enumerate(kxs) for j, k in enumerate(ks)}
    box = ((0.0, float(kxs[-1])), (math.log(ks[0]), math.log(ks[-1])))
    found = {}

    def minus_growth(x):
        kx, log_k = float(np.clip(x[0], *box[0])), float(np.clip(x[1], *box[1]))
        near = known[min(known, key=lambda p: (p[0] - kx) ** 2 + (p[1] - log_k) ** 2)]
        modes = dispersion.modes_at(flow, math.exp(log_k), dataclasses.replace(problem, kx=kx), nev,
                                    near=near or None, min_kept=1, settings=settings, comm=comm)
        known[(kx, log_k)] = [m.sigma for m in modes]
        found[(kx, log_k)] = dispersion.leading(modes)
        return -dispersion.growth(modes)

    start = np.array([best["kx"], math.log(best["k"])])
    step = np.array([max(kxs[1] - kxs[0], 1e-3) if kxs.size > 1 else 0.05, 0.2])
    result = minimize(minus_growth, start, method="Nelder-Mead",
                      options={"xatol": XATOL, "fatol": 1e-10, "initial_simplex": [start, start + [step[0], 0],
                                                                                    start + [0, step[1]]]})
    kx, log_k = float(np.clip(result.x[0], *box[0])), float(np.clip(result.x[1], *box[1]))
    mode = found.get((kx, log_k))
    if mode is None or mode.sigma.real < best["re"]:
        return best
    at_edge = bool(kx >= box[0][1] - XATOL or not box[1][0] + XATOL < log_k < box[1][1] - XATOL)
    k = float(np.clip(math.exp(log_k), ks[0], ks[-1]))   # at the box's edge its k exactly (exp(log 0.16) < 0.16)
    return {"kx": kx, "k": k, "re": mode.sigma.real, "im": mode.sigma.imag, "error": mode.error, "kind": mode.kind,
            "at_edge": at_edge}
