"""Atlas of steady uniform flows (paper section 3.2, figures 2 and 3): the map (theta, nu0(0)) -> (h, nubar, ...)
over a grid, the existence range of theta, and the boundary between inverted and non-inverted profiles.

Each grid row (one theta) is solved by continuation in nu0(0): the slip velocity of the previous flow starts
the bracketing of the next. A point without a steady flow is recorded with the reason (baseflow.REASONS), a
point where the solver itself fails as "failed": the atlas never aborts on one point.

Existence range: theta_min and theta_max are the extreme angles of flows with 1 <= h <= h_max (a flow thinner
than a grain is no flow, see baseflow). By default h_max is infinite, the paper's definition ("for angles
above 23 degrees the thickness diverges"): the top of the range is reached by dilute, very thick flows;
h_max = 30 gives the range within the window of figure 2 instead; that end is a lower bound, since near the top
of the domain h is not monotone in theta along a column (docs/paper-typos.md). On the grid
columns that reach the extreme grid row, the end of the range is located by bisection in theta; where the
best column lies inside the grid, the end is then maximised (minimised) continuously over nu0(0) between its
neighbours by bounded Brent, each value again by bisection. Where it lies on the first or last column, the
extreme may lie beyond the explored nu0(0) and the summary says so (theta_max_at_grid_edge). Inverted
boundary: along each row, where dnu0/dz at the plane changes sign between two neighbouring flows, Brent's
method in log nu0(0) locates the flow with dnu0/dz(0) = 0; its (h, nubar) is a point of the boundary.

Independent tasks (rows, bisections, boundary crossings) go through `mapper(func, tasks, label)`, a serial
map by default; the sweep layer passes an MPI one.
"""
from __future__ import annotations

import dataclasses
import functools
import math

import numpy as np
from scipy.optimize import brentq, minimize_scalar

from ..errors import InputError
from ..physics.model import Material
from . import baseflow
from .baseflow import NoSteadyFlow

STATUS = ("flow",) + baseflow.REASONS + ("failed",)
QUANTITIES = ("h", "nubar", "u_slip", "T_wall", "nu_max", "z_nu_max", "dnu_wall")
RTOL = 1e-8            # ODE tolerance of the atlas: h, nubar to ~1e-8
H_MAX = math.inf


def serial_map(func, tasks, label=""):
    return [func(t) for t in tasks]


@dataclasses.dataclass(frozen=True)
class Grid:
    """Angles (degrees, increasing) by wall densities nu0(0) (increasing)."""

    theta_deg: tuple
    nu_wall: tuple

    def __post_init__(self):
        t, n = np.asarray(self.theta_deg, float), np.asarray(self.nu_wall, float)
        if t.ndim != 1 or t.size < 2 or np.any(np.diff(t) <= 0) or t[0] <= 0 or t[-1] >= 90:
            raise InputError(f"theta grid must hold >= 2 increasing angles in (0, 90) degrees, got {self.theta_deg}")
        if n.ndim != 1 or n.size < 2 or np.any(np.diff(n) <= 0) or n[0] <= 0:
            raise InputError(f"nu_wall grid must hold >= 2 increasing densities > 0, got {self.nu_wall}")

    @classmethod
    def spaced(cls, theta_range, n_theta: int, nu_range, n_nu: int, log_nu: bool = True) -> "Grid":
        for name, n in (("n_theta", n_theta), ("n_nu_wall", n_nu)):
            if not (isinstance(n, int) and 2 <= n <= 10000):
                raise InputError(f"{name} must be an integer in [2, 10000], got {n!r}")
        nu = np.geomspace(*nu_range, n_nu) if log_nu else np.linspace(*nu_range, n_nu)
        return cls(tuple(np.linspace(*theta_range, n_theta)), tuple(nu))

    @property
    def shape(self):
        return len(self.theta_deg), len(self.nu_wall)


@dataclasses.dataclass
class Atlas:
    material: Material
    grid: Grid
    status: np.ndarray                # (n_theta, n_nu) index into STATUS
    table: dict                       # QUANTITIES -> (n_theta, n_nu) arrays, NaN where no flow
    failures: list                    # (theta, nu_wall, message) of points where the solver failed
    existence: dict = None            # theta_min_deg, theta_max_deg, where and whether bracketed
    boundary: list = None             # inverted/non-inverted boundary flows: (theta, nu_wall, h, nubar)
    h_max: float = H_MAX
    rtol: float = RTOL

    @property
    def inverted(self) -> np.ndarray:
        return (self.status == 0) & (self.table["z_nu_max"] > 0)

    def summary(self) -> dict:
        out = {"e": self.material.e, "phi": self.material.phi, "points": int(self.status.size),
               "flows": int(np.sum(self.status == 0)), "failed": len(self.failures),
               "inverted_exists": bool(self.inverted.any())}
        out.update(self.existence or {})
        if self.boundary is not None:
            out["inverted_boundary"] = [{"h": b[2], "nubar": b[3], "theta_deg": b[0], "nu_wall": b[1]}
                                        for b in self.boundary]
        return out


def _solve(material, theta, nu_wall, u_guess, rtol):
    """(status index, flow or None, failure message or None)."""
    try:
        return 0, baseflow.solve(material, float(theta), float(nu_wall), u_guess=u_guess, rtol=rtol), None
    except NoSteadyFlow as exc:
        return STATUS.index(exc.reason), None, None
    except (ArithmeticError, RuntimeError, ValueError) as exc:
        return STATUS.index("failed"), None, f"{type(exc).__name__}: {exc}"


def _values(flow) -> list:
    return [flow.h, flow.nubar, flow.u_slip, flow.T_wall, flow.nu_max, flow.z_nu_max, flow.dnu_wall]


def _continuation(material, theta, nu_walls, rtol):
    """[_solve(...) for each nu0(0) of one row], the slip velocity of the last flow starting the next."""
    out, guess = [], None
    for nu in nu_walls:
        out.append(_solve(material, theta, nu, guess, rtol))
        if out[-1][1] is not None:
            guess = out[-1][1].u_slip
    return out


def row(material: Material, theta: float, nu_walls, rtol: float = RTOL) -> dict:
    """One grid row by continuation in nu0(0): status, QUANTITIES and failures."""
    status = np.zeros(len(nu_walls), int)
    values = np.full((len(QUANTITIES), len(nu_walls)), np.nan)
    failures = []
    for j, (nu, (status[j], flow, failure)) in enumerate(zip(nu_walls, _continuation(material, theta, nu_walls,
                                                                                      rtol))):
        if flow is not None:
            values[:, j] = _values(flow)
        if failure:
            failures.append((float(theta), float(nu), failure))
    return {"status": status, "values": values, "failures": failures}


def _inside(material, theta, nu_wall, u_guess, rtol, h_max) -> tuple:
    status, flow, _ = _solve(material, theta, nu_wall, u_guess, rtol)
    ok = flow is not None and flow.h <= h_max
    return ok, (flow.u_slip if ok else u_guess)


def _range_end(material, task, rtol, h_max, tol):
    """Bisection in theta between an inside point (theta_in) and an outside one (theta_out) of one column."""
    theta_in, theta_out, nu_wall, u_guess = task
    while abs(theta_out - theta_in) > tol:
        mid = 0.5 * (theta_in + theta_out)
        ok, u = _inside(material, mid, nu_wall, u_guess, rtol, h_max)
        if ok:
            theta_in, u_guess = mid, u
        else:
            theta_out = mid
    return theta_in


def _refined_end(material, task, rtol, h_max, tol):
    """(theta, nu0(0)) of the range end optimised over log nu0(0) in (nu_lo, nu_hi) by bounded Brent; each
    value is the bisection of _range_end, or theta_in where theta_in itself has no flow."""
    end, theta_in, theta_out, nu_lo, nu_hi, u_guess = task
    sign = -1.0 if end == "max" else 1.0

    def objective(log_nu):
        ok, u = _inside(material, theta_in, math.exp(log_nu), u_guess, rtol, h_max)
        return sign * (_range_end(material, (theta_in, theta_out, math.exp(log_nu), u), rtol, h_max, tol)
                       if ok else theta_in)

    best = minimize_scalar(objective, bounds=(math.log(nu_lo), math.log(nu_hi)), method="bounded",
                           options={"xatol": 0.02})
    return sign * float(best.fun), math.exp(best.x)


def existence_range(material, grid, status, table, h_max=H_MAX, rtol=RTOL, tol=0.01, mapper=serial_map) -> dict:
    """theta_min_deg, theta_max_deg of flows with h <= h_max, located by bisection in theta and optimisation
    in nu0(0) (module docstring)."""
    inside = (status == 0) & (table["h"] <= h_max)
    out = {"h_max": h_max if math.isfinite(h_max) else None}
    if not inside.any():
        return {**out, "theta_min_deg": None, "theta_max_deg": None, "bracketed": False}
    theta, nu = np.asarray(grid.theta_deg), np.asarray(grid.nu_wall)
    rows = np.nonzero(inside.any(axis=1))[0]
    tasks, ends = [], []
    for end, i, step in (("max", rows[-1], 1), ("min", rows[0], -1)):
        bracketed = 0 <= i + step < len(theta)
        out[f"theta_{end}_bracketed"] = bool(bracketed)
        outside = theta[i + step] if bracketed else theta[i]  # unbracketed: the grid's edge is reported
        for j in np.nonzero(inside[i])[0]:
            tasks.append((theta[i], outside, nu[j], table["u_slip"][i, j]))
            ends.append((end, nu[j]))
    found = mapper(functools.partial(_range_end, material, rtol=rtol, h_max=h_max, tol=tol), tasks,
                   "existence range")
    refine = []
    for end, pick in (("max", max), ("min", min)):
        theta_end, nu_end, task = pick((t, n, task) for t, (e, n), task in zip(found, ends, tasks) if e == end)
        out[f"theta_{end}_deg"], out[f"theta_{end}_nu_wall"] = float(theta_end), float(nu_end)
        j = int(np.searchsorted(nu, nu_end))
        out[f"theta_{end}_at_grid_edge"] = j in (0, len(nu) - 1)
        if not out[f"theta_{end}_at_grid_edge"]:
            refine.append((end, task[0], task[1], nu[j - 1], nu[j + 1], task[3]))
    refined = mapper(functools.partial(_refined_end, material, rtol=rtol, h_max=h_max, tol=tol), refine,
                     "existence range in nu_wall")
    for task, (theta_end, nu_end) in zip(refine, refined):
        end = task[0]
        if (theta_end - out[f"theta_{end}_deg"]) * (1 if end == "max" else -1) > 0:
            out[f"theta_{end}_deg"], out[f"theta_{end}_nu_wall"] = theta_end, nu_end
    out["bracketed"] = out["theta_max_bracketed"] and out["theta_min_bracketed"]
    return out


def _crossing(material, task, rtol):
    """The flow with dnu0/dz(0) = 0 between two neighbours of a row (Brent in log nu0(0))."""
    theta, nu_a, nu_b, u_guess = task

    flows = {}

    def slope(log_nu):
        status, flows[log_nu], _ = _solve(material, theta, math.exp(log_nu), u_guess, rtol)
        if flows[log_nu] is None:
            raise NoSteadyFlow("no flow inside the bracket", STATUS[status])
        return flows[log_nu].dnu_wall

    try:
        log_nu = brentq(slope, math.log(nu_a), math.log(nu_b), xtol=1e-7)
    except NoSteadyFlow:
        return None
    flow = flows.get(log_nu) or _solve(material, theta, math.exp(log_nu), u_guess, rtol)[1]
    return float(theta), float(flow.nu_wall), float(flow.h), float(flow.nubar)


def inverted_boundary(material, grid, status, table, rtol=RTOL, mapper=serial_map) -> list:
    """(theta, nu_wall, h, nubar) of the flows on the inverted/non-inverted boundary, one per sign change."""
    slope = np.where(status == 0, table["dnu_wall"], np.nan)
    tasks = []
    for i, theta in enumerate(grid.theta_deg):
        for j in range(len(grid.nu_wall) - 1):
            a, b = slope[i, j], slope[i, j + 1]
            if np.isfinite(a) and np.isfinite(b) and a * b < 0:
                tasks.append((theta, grid.nu_wall[j], grid.nu_wall[j + 1], table["u_slip"][i, j]))
    found = mapper(functools.partial(_crossing, material, rtol=rtol), tasks, "inverted boundary")
    return sorted(b for b in found if b is not None)


def compute(material: Material, grid: Grid, h_max: float = H_MAX, rtol: float = RTOL, roots: bool = True,
            mapper=serial_map) -> Atlas:
    """The atlas over `grid`; with roots, also the existence range and the inverted boundary."""
    if not (isinstance(h_max, (int, float)) and h_max > 1):
        raise InputError(f"h_max must be > 1, got {h_max!r}")
    rows = mapper(functools.partial(row, material, nu_walls=grid.nu_wall, rtol=rtol), list(grid.theta_deg),
                  "atlas rows")
    status = np.array([r["status"] for r in rows])
    values = np.array([r["values"] for r in rows])
    table = {name: values[:, q] for q, name in enumerate(QUANTITIES)}
    atlas = Atlas(material, grid, status, table, [f for r in rows for f in r["failures"]], h_max=h_max, rtol=rtol)
    if roots:
        atlas.existence = existence_range(material, grid, status, table, h_max, rtol, mapper=mapper)
        atlas.boundary = inverted_boundary(material, grid, status, table, rtol, mapper=mapper)
    return atlas


def profiles(material: Material, theta: float, nu_walls, n_profiles: int, h_window: float = math.inf,
             rtol: float = RTOL, n_z: int = 400) -> dict:
    """nu0, u0, T0 of up to n_profiles flows of one row (figure 3), evenly picked among those with
    h <= h_window, on z in [0, 1.5 max h], with their nu_wall, h, nubar. The row is solved once, by
    continuation."""
    flows = [flow for _, flow, _ in _continuation(material, theta, nu_walls, rtol)
             if flow is not None and flow.h <= h_window]
    if flows:
        picks = np.unique(np.linspace(0, len(flows) - 1, min(n_profiles, len(flows))).round().astype(int))
        flows = [flows[i] for i in picks]
    z = np.linspace(0.0, 1.5 * max((f.h for f in flows), default=10.0), n_z)
    fields = [f.profiles(z) for f in flows]
    return {"theta_deg": float(theta), "z": z, "nu_wall": np.array([f.nu_wall for f in flows]),
            "h": np.array([f.h for f in flows]), "nubar": np.array([f.nubar for f in flows]),
            **{key: np.array([p[key] for p in fields]).reshape(len(flows), n_z) for key in ("nu0", "u0", "T0")}}
