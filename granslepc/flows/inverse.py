"""Inverse map (h, nubar) -> (theta, nu0(0)) of steady uniform flows (paper section 3.2: the map is univocal).

A damped quasi-Newton iteration on r(theta, log nu0(0)) = (log h - log h*, nubar - nubar*): a
finite-difference Jacobian updated by Broyden's rank-one formula (recomputed when a step fails), and step
halving whenever a trial point has no steady flow or does not reduce |r|. Converged when |h - h*| <= tol h* and |nubar - nubar*| <= tol nubar*.
The iteration tracks log u0(0) beside r, with its own Broyden row: each trial flow's shooting starts from the
slip velocity predicted for it (the bracket's width sets most of a base flow's cost).
"""
from __future__ import annotations

import logging
import math

import numpy as np

from ..errors import InputError
from ..physics.model import Material
from . import baseflow
from .baseflow import BaseFlow, NoSteadyFlow
from .guesses import GuessTable, guess_table, locate, refined_guess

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
    return from_table(material, h, nubar, tol, max_iter)[0]


def from_table(material: Material, h: float, nubar: float, tol: float = 1e-8, max_iter: int = 40) -> tuple:
    """(flow, Jacobian) at (h, nubar) by Newton from the guess table, and where that fails from the refined
    guess (:func:`solve`'s path without a guess)."""
    table = guess_table(material)
    check_envelope(table, h, nubar)
    theta, nu_wall, u_slip, jacobian = locate(table, h, nubar)
    try:
        return continued(material, h, nubar, (theta, nu_wall), tol, max_iter, u_slip, jacobian)
    except NoSteadyFlow:
        return continued(material, h, nubar, refined_guess(material, h, nubar), tol, max_iter)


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


def from_neighbour(material: Material, h: float, nubar: float, neighbour: BaseFlow | None = None,
                   jacobian=None) -> tuple:
    """(flow, Jacobian) at (h, nubar): continued from a neighbouring flow of the line (:func:`continued`, with its
    Jacobian) where one is given, else, or where Newton from it fails (a distant neighbour), solved from the guess
    table (:func:`from_table`)."""
    if neighbour is not None:
        try:
            return continued(material, h, nubar, neighbour, jacobian=jacobian)
        except NoSteadyFlow:
            pass
    check_target(h, nubar, material)
    return from_table(material, h, nubar)


def found(material: Material, h: float, nubar: float, neighbour: BaseFlow | None = None, jacobian=None):
    """:func:`from_neighbour`'s (flow, Jacobian), or None (logged) where there is no steady flow."""
    try:
        return from_neighbour(material, h, nubar, neighbour, jacobian)
    except NoSteadyFlow as exc:
        log.info("h = %g, nubar = %.4f: no steady flow (%s)", h, nubar, exc)
        return None


def line(material: Material, h: float, nubars) -> list:
    """[(nubar, flow, Jacobian)] of the steady flows of thickness h at `nubars`, each continued from the last
    one found with its Jacobian (:func:`from_neighbour`: the guess table's start where that fails); those
    without a steady flow are left out."""
    out = []
    for nubar in nubars:
        solved = found(material, h, float(nubar), *(out[-1][1:] if out else (None, None)))
        if solved is not None:
            out.append((float(nubar), *solved))
    return out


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
    raise NoSteadyFlow(f"no steady flow found with h = {h:.10g}, nubar = {nubar:.10g} (Newton stopped at theta = "
                       f"{x[0]:.6g} deg, nu_wall = {math.exp(x[1]):.6g}: h = {flow.h:.6g}, nubar = {flow.nubar:.6g}); "
                       f"(h, nubar) is probably outside the steady-flow domain for e = {material.e}, "
                       f"phi = {material.phi}")


# the up-front estimate: base flows of a table (the paper's: 170 + 49 x 32) and their cost on one core of the 2-core
# development machine (2026-12-17: e 0.7, 1738 flows in 171 s)


