"""Inverse map (h, nubar) -> (theta, nu0(0)) of steady uniform flows (paper section 3.2: the map is univocal).

A damped quasi-Newton iteration on r(theta, log nu0(0)) = (log h - log h*, nubar - nubar*): a
finite-difference Jacobian updated by Broyden's rank-one formula (recomputed when a step fails), and step
halving whenever a trial point has no steady flow or does not reduce |r|. Converged when |h - h*| <= tol h* and |nubar - nubar*| <= tol nubar*.
"""
from __future__ import annotations

import math

import numpy as np

from . import atlas, baseflow
from .baseflow import BaseFlow, NoSteadyFlow
from .model import Material

def check_target(h: float, nubar: float, material: Material) -> None:
    if not (isinstance(h, (int, float)) and 1.0 <= h < baseflow.Z_LIMIT):
        raise ValueError(f"h must be in [1, {baseflow.Z_LIMIT:g}) grain diameters, got {h!r}")
    if not (isinstance(nubar, (int, float)) and 0.0 < nubar < material.nu_m):
        raise ValueError(f"nubar must be in (0, nu_m = {material.nu_m}), got {nubar!r}")


def _residual(flow: BaseFlow, h: float, nubar: float) -> np.ndarray:
    return np.array([math.log(flow.h / h), flow.nubar - nubar])


def _flow(material, x, u_guess=None, rtol=baseflow.RTOL):
    theta, log_nu = x
    nu_wall = math.exp(log_nu)
    if not (0.0 < theta < 90.0 and nu_wall < material.nu_m):
        raise NoSteadyFlow("outside the control-parameter range")
    return baseflow.solve(material, float(theta), nu_wall, u_guess=u_guess, rtol=rtol)


# (ODE rtol, tolerance on (h, nubar), finite-difference steps in (theta, log nu0(0))): a cheap approach, then
# the polish at the base flow's default accuracy
STAGES = ((1e-7, 1e-5, (1e-3, 1e-3)), (baseflow.RTOL, None, (1e-4, 1e-5)))


def _jacobian(material, h, nubar, x, flow, r, steps, rtol):
    """Finite-difference Jacobian of the residual at x (one-sided, backwards where forwards has no flow)."""
    J = np.empty((2, 2))
    for j in range(2):
        dx = np.zeros(2)
        dx[j] = steps[j]
        try:
            J[:, j] = (_residual(_flow(material, x + dx, flow.u_slip, rtol), h, nubar) - r) / steps[j]
        except NoSteadyFlow:
            J[:, j] = (r - _residual(_flow(material, x - dx, flow.u_slip, rtol), h, nubar)) / steps[j]
    return J


def _line_search(material, h, nubar, x, flow, r, step, rtol, lam_min):
    """(lam, trial flow, its residual) for the first lam = 1, 1/2, ... >= lam_min that reduces |r|, or None."""
    lam = 1.0
    while lam >= lam_min:
        try:
            trial = _flow(material, x + lam * step, flow.u_slip, rtol)
            r_trial = _residual(trial, h, nubar)
            if np.linalg.norm(r_trial) < np.linalg.norm(r):
                return lam, trial, r_trial
        except NoSteadyFlow:
            pass
        lam /= 2
    return None


def _newton(material, h, nubar, x, flow, tol, rtol, steps, max_iter, J=None):
    """Damped quasi-Newton from x (whose flow is given): a finite-difference Jacobian, then Broyden updates,
    recomputed by differences when a step fails. Returns (x, flow, converged, J)."""
    r = _residual(flow, h, nubar)
    fresh = J is None
    for _ in range(max_iter):
        if abs(flow.h - h) <= tol * h and abs(flow.nubar - nubar) <= tol * nubar:
            return x, flow, True, J
        if J is None:
            J, fresh = _jacobian(material, h, nubar, x, flow, r, steps, rtol), True
        step = -np.linalg.solve(J, r)
        step *= min(1.0, 2.0 / max(abs(step[0]), 1e-300), 0.5 / max(abs(step[1]), 1e-300))  # trust region
        # a Broyden step that needs more than three halvings is not worth following: difference again
        found = _line_search(material, h, nubar, x, flow, r, step, rtol, 1e-3 if fresh else 0.125)
        if found is None:
            if fresh:
                return x, flow, False, J
            J = None
            continue
        lam, flow, r_new = found
        dx = lam * step
        J = J + np.outer(r_new - r - J @ dx, dx) / (dx @ dx)   # Broyden's update
        x, r, fresh = x + dx, r_new, False
    return x, flow, False, J


def solve(material: Material, h: float, nubar: float, tol: float = 1e-8, guess=None,
          max_iter: int = 40) -> BaseFlow:
    """The steady flow of thickness h and mean density nubar; NoSteadyFlow if Newton cannot reach it.
    Without a guess, it starts from the guess atlas (atlas.guess)."""
    check_target(h, nubar, material)
    if not 1e-12 <= tol <= 1e-2:
        raise ValueError(f"tol must be in [1e-12, 1e-2], got {tol!r}")
    theta0, nu0 = guess or atlas.guess(material, h, nubar)
    x = np.array([theta0, math.log(nu0)])
    try:
        flow = _flow(material, x, rtol=STAGES[0][0])
    except NoSteadyFlow as exc:
        raise NoSteadyFlow(f"the initial guess theta = {theta0}, nu_wall = {nu0} has no steady flow ({exc})")
    J = None
    for rtol, stage_tol, steps in STAGES:
        if rtol != STAGES[0][0]:
            flow = _flow(material, x, flow.u_slip, rtol)
        x, flow, converged, J = _newton(material, h, nubar, x, flow, max(tol, stage_tol or tol), rtol, steps,
                                        max_iter, J)
        if not converged:
            break
    else:
        return flow
    raise NoSteadyFlow(f"no steady flow found with h = {h}, nubar = {nubar} (Newton stopped at theta = "
                       f"{x[0]:.6g} deg, nu_wall = {math.exp(x[1]):.6g}: h = {flow.h:.6g}, nubar = {flow.nubar:.6g}); "
                       f"(h, nubar) is probably outside the steady-flow domain for e = {material.e}, "
                       f"phi = {material.phi}")
