"""Spectrum of a stability problem with spurious modes rejected by comparing two resolutions (section 4.2).

The problem is discretized at n and at a coarser n_c = round(COARSE_RATIO n); an eigenvalue of the fine
problem is physical when the coarse one has an eigenvalue within match_tol |sigma| + ABS_MATCH whose
eigenfunction agrees (correlation >= EIGENFUNCTION_MATCH after interpolation). Its error estimate is
|sigma_n - sigma_nc|. Spurious modes and the crowd of nearly real eigenvalues that images the continuous
spectrum move with the grid and fail the test.
"""
from __future__ import annotations

import dataclasses
import functools
import math

import numpy as np
from scipy.interpolate import CubicSpline

from . import discretization, solver
from .operator import StabilityProblem, V

COARSE_RATIO = 0.75
EIGENFUNCTION_MATCH = 0.99
MOTION_FRACTION = 1e-6
ABS_MATCH = 1e-10
FIELD_NAMES = ("nu", "u", "v", "w", "T")


@dataclasses.dataclass
class Mode:
    sigma: complex
    error: float          # |sigma(n) - sigma(n_coarse)|
    residual: float       # relative residual of the fine eigenpair
    physical: bool
    fields: np.ndarray    # (5, n) complex: nu^, u^, v^, w^, T^ on the fine grid, max |velocity| = 1


@dataclasses.dataclass
class Spectrum:
    problem: StabilityProblem
    disc: discretization.Discretization
    modes: list[Mode]
    info: dict

    @property
    def physical(self) -> list[Mode]:
        return [m for m in self.modes if m.physical]


def default_z_max(h: float, k: float) -> float:
    """Far enough that e^{-k z} and the base flow have decayed: max(5 h, 15 / k)."""
    return max(5.0 * h, 15.0 / k)


def check_resolution(method: str, n: int, order: int) -> None:
    if method not in discretization.METHODS:
        raise ValueError(f"method must be one of {discretization.METHODS}, got {method!r}")
    minimum = 16 if method == "cheb" else max(40, order + 3)
    if not isinstance(n, (int, np.integer)) or n < minimum:
        raise ValueError(f"n must be an integer >= {minimum} for method {method!r}, got {n!r}")


def _solve_one(problem, method, n, order, z_max, z_h, nev, target, near, scalar, comm):
    disc = discretization.discretize(method, n, z_max, z_h, order)
    row_scale, col_scale = problem.scaling(disc.z)
    A, B = discretization.assemble(disc, problem.coefficients(disc.z), problem.boundary_rows(), row_scale,
                                   col_scale)
    if method == "cheb":
        pairs = solver.dense_eigenpairs(A, B, near=near, nev=nev)
    else:
        pairs = solver.slepc_eigenpairs(A, B, 5, nev=nev, target=target, scalar=scalar, comm=comm)
    fields = [_fields(problem, pairs.vectors[:, i], col_scale) for i in range(pairs.values.size)]
    moving = [_moving(pairs.vectors[:, i]) for i in range(pairs.values.size)]
    return disc, pairs, fields, moving


def _moving(vector) -> bool:
    """False for the exactly-zero eigenvalues of density perturbations where there is no mass (no motion)."""
    y = np.abs(vector.reshape(-1, 5))
    return bool(y[:, 1:].max() > MOTION_FRACTION * y.max())


def _fields(problem, vector, col_scale):
    X = (vector.reshape(-1, 5) * col_scale).T.astype(complex)
    if problem.real:
        X[V] *= 1j  # v^ = i v~ in the real formulation
    velocity = X[1:4]
    i = np.unravel_index(np.argmax(np.abs(velocity)), velocity.shape)
    return X / velocity[i]


def _correlation(fine_z, fine, coarse_z, coarse):
    """|<a, b>| / (|a| |b|) of two eigenfunctions on the coarse grid."""
    a = np.concatenate([CubicSpline(fine_z, f.real)(coarse_z) + 1j * CubicSpline(fine_z, f.imag)(coarse_z)
                        for f in fine])
    b = coarse.ravel()
    return abs(np.vdot(a, b)) / max(np.linalg.norm(a) * np.linalg.norm(b), 1e-300)


def ordered(modes: list[Mode]) -> list[Mode]:
    """Physical modes first, then by decreasing Re sigma; the two members of a complex-conjugate pair (equal
    Re sigma to rounding) adjacent, Im sigma > 0 first, so that the order does not depend on rounding."""
    modes = sorted(modes, key=lambda m: (-m.physical, -m.sigma.real))
    for i in range(len(modes) - 1):
        a, b = modes[i], modes[i + 1]
        pair = a.physical == b.physical and abs(a.sigma - b.sigma.conjugate()) <= 1e-8 * max(abs(a.sigma), 1.0)
        if pair and a.sigma.imag < b.sigma.imag:
            modes[i], modes[i + 1] = b, a
    return modes


def compute(problem: StabilityProblem, method: str = "fd", n: int = 400, order: int = 8,
            z_max: float | None = None, z_h: float | None = None, nev: int = 4, target: float = 0.5,
            match_tol: float = 1e-4, near: complex | None = None, scalar: str | None = None,
            comm=None) -> Spectrum:
    """Eigenvalues, rightmost first, each with its two-resolution error and physical/spurious flag.

    fd: the `nev` eigenvalues whose real part is nearest `target` (SLEPc). cheb: all of them (QZ), or with
    `near` the `nev` nearest that complex point (dense shift-and-invert, for large n).
    """
    check_resolution(method, n, order)
    flow = problem.baseflow
    z_max = z_max or default_z_max(flow.h, problem.k)
    z_h = z_h or min(flow.h, z_max / 4)
    n_coarse = int(round(COARSE_RATIO * n))
    solve = functools.partial(_solve_one, problem, method, order=order, z_max=z_max, z_h=z_h, nev=nev,
                              target=target, near=near, scalar=scalar, comm=comm)
    disc, fine, fine_fields, moving = solve(n)
    disc_c, coarse, coarse_fields, _ = solve(n_coarse)
    modes = []
    for i, sigma in enumerate(fine.values):
        error, physical = math.inf, False
        if coarse.values.size:
            j = int(np.argmin(np.abs(coarse.values - sigma)))
            error = float(abs(coarse.values[j] - sigma))
            if moving[i] and error <= match_tol * abs(sigma) + ABS_MATCH:
                physical = bool(_correlation(disc.z, fine_fields[i], disc_c.z, coarse_fields[j]) >= EIGENFUNCTION_MATCH)
        modes.append(Mode(complex(sigma), error, float(fine.residuals[i]), physical, fine_fields[i]))
    modes = ordered(modes)
    info = {**fine.info, "n": n, "n_coarse": n_coarse, "method": method, "order": order if method == "fd" else -1,
            "z_max": z_max, "z_h": z_h, "coarse_converged": coarse.info["converged"], "match_tol": match_tol}
    return Spectrum(problem, disc, modes, info)
