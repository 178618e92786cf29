"""Eigenvectors as eigenfunctions (section 4): the five fields from the solver's scaled unknowns (v^ = i v~ in the
real form), normalised by the largest velocity component; the mirror mode y -> -y; motionless vectors; the
correlation of two eigenfunctions on different grids."""
from __future__ import annotations

import numpy as np
from scipy.interpolate import CubicSpline

from .problem import V

MOTION_FRACTION = 1e-6
MIRROR = np.array([1.0, 1.0, -1.0, 1.0, 1.0])  # y -> -y: (sigma, X) -> (conj sigma, MIRROR conj X) for kx = 0


def moving(vector) -> bool:
    """False for the exactly-zero eigenvalues of density perturbations where there is no mass (no motion)."""
    y = np.abs(vector.reshape(-1, 5))
    return bool(y[:, 1:].max() > MOTION_FRACTION * y.max())


def fields_of(problem, vector, col_scale):
    X = (vector.reshape(-1, 5) * col_scale).T.astype(complex)
    if problem.real:
        X[V] *= 1j  # v^ = i v~ in the real formulation
    return normalised(X)


def normalised(X):
    """Divided by the velocity component of largest modulus."""
    velocity = X[1:4]
    i = np.unravel_index(np.argmax(np.abs(velocity)), velocity.shape)
    return X / velocity[i]


def correlation(fine_z, fine, coarse_z, coarse):
    """|<a, b>| / (|a| |b|) of two eigenfunctions on the coarse grid (fine interpolated to it unless the grids
    are one)."""
    if np.array_equal(fine_z, coarse_z):
        a = fine.ravel()
    else:
        parts = CubicSpline(fine_z, np.concatenate([fine.real, fine.imag]), axis=1)(coarse_z)   # one spline, all fields
        a = (parts[:len(fine)] + 1j * parts[len(fine):]).ravel()
    b = coarse.ravel()
    return abs(np.vdot(a, b)) / max(np.linalg.norm(a) * np.linalg.norm(b), 1e-300)
