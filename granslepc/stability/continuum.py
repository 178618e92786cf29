"""The continuous spectrum of the dilute far field (section 4.1; problem.StabilityProblem.continuum_curve): the
distance of an eigenvalue to it, and whether an eigenvalue lies on it."""
from __future__ import annotations

import numpy as np

BAND_TOL = 1e-6           # |Im sigma| and distance to the segment (relative to max(1, |sigma_c|)) of the continuum
ISOLATION = 10.0          # a mode nearer the segment than ISOLATION times its error is not isolated from it


def distance_to_continuum(sigma: complex, curve) -> float:
    """Distance from sigma to the polyline `curve` (problem.StabilityProblem.continuum_curve)."""
    a, b = np.asarray(curve[:-1]), np.asarray(curve[1:])
    if a.size == 0:
        return abs(sigma - curve[0])
    d = b - a
    t = np.clip(((sigma - a) * d.conj()).real / np.maximum(np.abs(d) ** 2, 1e-300), 0.0, 1.0)
    return float(np.min(np.abs(sigma - (a + t * d))))


def in_continuum(sigma: complex, curve, error: float = 0.0) -> bool:
    """On the continuous spectrum (to BAND_TOL relative to max(1, its extent)), or nearer to it than
    ISOLATION times the error of sigma."""
    tol = BAND_TOL * max(1.0, float(np.max(np.abs(np.asarray(curve).real))))
    return distance_to_continuum(sigma, curve) <= max(tol, ISOLATION * error)
