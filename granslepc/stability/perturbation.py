"""The perturbed flow of one normal mode (paper section 5, figures 7-10), from plain arrays: the normalised
eigenfunctions, the fields Re[X^(z) exp(sigma t + i k y)] on a (t, y, z) grid, the depth-integrated density
mu, the free surface, and the physical statements of section 5 as numbers (:func:`statements`).

Normalisation (:func:`normalise`): max |w^| = 1 with w^ real and positive where |w^| is largest, so that
phases compare between runs; the perturbation amplitude eps of the fields is such that max |eps nu1| =
AMPLITUDE max nu0 (a visible but linear deformation). Times: one period 2 pi / |Im sigma| of a propagating
mode, or one e-folding time 1 / |Re sigma| of a stationary one, sampled at n_t points.
"""
from __future__ import annotations

import math

import numpy as np

NU, U, V, W, T = range(5)
SURFACE_LEVEL = 0.01     # the free surface: nu0 + eps nu1 = SURFACE_LEVEL max nu0
AMPLITUDE = 0.1          # max |eps nu1| / max nu0
STATIONARY = 1e-6        # |Im sigma| / max(|sigma|, 1e-12) below which a mode does not propagate


def normalise(X: np.ndarray) -> np.ndarray:
    """X (5, nz) divided by w^ at the maximum of |w^| (then max |w^| = 1, real positive there)."""
    return X / X[W, int(np.argmax(np.abs(X[W])))]


def propagating(sigma: complex) -> bool:
    """|Im sigma| above STATIONARY |sigma|: the pattern moves."""
    return abs(sigma.imag) > STATIONARY * max(abs(sigma), 1e-12)


def times(sigma: complex, n_t: int) -> np.ndarray:
    """n_t times over one period (propagating) or one e-folding time (stationary), endpoint excluded."""
    span = 2 * math.pi / abs(sigma.imag) if propagating(sigma) else 1.0 / max(abs(sigma.real), 1e-12)
    return np.arange(n_t) * span / n_t


def transverse(k: float, wavelengths: float, n_y: int) -> np.ndarray:
    """n_y points over `wavelengths` wavelengths 2 pi / k, both ends included."""
    return np.linspace(0.0, wavelengths * 2 * math.pi / k, n_y)


def fields(X: np.ndarray, sigma: complex, k: float, y: np.ndarray, t: np.ndarray) -> np.ndarray:
    """Re[X^(z) exp(sigma t + i k y)]: (5, n_t, n_y, n_z)."""
    phase = np.exp(sigma * t[:, None] + 1j * k * y[None, :])
    return (X[:, None, None, :] * phase[None, :, :, None]).real


def depth_integral(f: np.ndarray, z: np.ndarray) -> np.ndarray:
    """The integral over z (last axis) by the trapezoidal rule on the grid."""
    return np.trapz(f, z, axis=-1)


def amplitude(X: np.ndarray, nu0: np.ndarray) -> float:
    """eps with max |eps nu^| = AMPLITUDE max nu0."""
    return AMPLITUDE * nu0.max() / np.abs(X[NU]).max()


def free_surface(nu: np.ndarray, z: np.ndarray, level: float) -> np.ndarray:
    """The highest z where nu (..., n_z) falls through `level`, linearly interpolated: (...)."""
    above = nu >= level
    top = nu.shape[-1] - 1 - np.argmax(above[..., ::-1], axis=-1)      # last index with nu >= level
    top = np.minimum(top, nu.shape[-1] - 2)
    a = np.take_along_axis(nu, top[..., None], -1)[..., 0]
    b = np.take_along_axis(nu, top[..., None] + 1, -1)[..., 0]
    s = np.clip((a - level) / np.where(a != b, a - b, 1.0), 0.0, 1.0)
    return z[top] + s * (z[top + 1] - z[top])


def _phase(a: complex, b: complex) -> float:
    """arg(a / b) in degrees, in (-180, 180]."""
    return float(np.degrees(np.angle(a / b)))


def decay_rate(f: np.ndarray, z: np.ndarray, window) -> float:
    """-d ln|f| / dz fitted by least squares over z in window = (z_lo, z_hi)."""
    inside = (z >= window[0]) & (z <= window[1])
    return float(-np.polyfit(z[inside], np.log(np.abs(f[inside])), 1)[0])


def double_root_misfit(f: np.ndarray, z: np.ndarray, k: float, window) -> float:
    """Relative least-squares misfit of f(z) = (a + b z) e^{-k z} over the window: the far-field (v, w)
    system has the double root -k (operator module), so v^ and w^ decay so, not as a pure exponential."""
    inside = (z >= window[0]) & (z <= window[1])
    g = f[inside] * np.exp(k * z[inside])
    basis = np.stack([np.ones(g.size), z[inside]], axis=1)
    coef, *_ = np.linalg.lstsq(basis.astype(complex), g, rcond=None)
    return float(np.linalg.norm(basis @ coef - g) / np.linalg.norm(g))


def statements(X: np.ndarray, z: np.ndarray, sigma: complex, k: float, h: float) -> dict:
    """Section 5's statements as numbers, for a normalised X (normalise):

    cells_in_depth: 1 + the sign changes of Re w^ over 0 < z <= h (1: one pair of counter-rotating vortices
    per wavelength, not cells stacked in depth); the phases of the depth-integrated density mu^ and of the
    depth-integrated and surface u^ relative to the down-flow -w^(h) (0 degrees: denser and faster where the
    flow goes down); over z in [3 h, z_max - 5 / k] (appendix B): the decay rates of u^ and T^ (k for each),
    the misfit of v^, w^ to (a + b z) e^{-k z}, and the density left there relative to its maximum; the drift
    velocity -Im sigma / k of the pattern in y."""
    top = int(np.argmin(np.abs(z - h)))
    layer = (z > 0) & (z <= h)
    signs = np.sign(X[W].real[layer])
    down = -X[W, top]
    far = (3 * h, z[-1] - 5.0 / k)
    return {"cells_in_depth": 1 + int(np.count_nonzero(np.diff(signs[signs != 0]))),
            "density_phase_deg": _phase(complex(depth_integral(X[NU], z)), down),
            "velocity_phase_deg": _phase(complex(depth_integral(X[U], z)), down),
            "surface_velocity_phase_deg": _phase(X[U, top], down),
            "decay_rates": {"u": decay_rate(X[U], z, far), "T": decay_rate(X[T], z, far)},
            "double_root_misfit": {"v": double_root_misfit(X[V], z, k, far), "w": double_root_misfit(X[W], z, k, far)},
            "far_density": float(np.abs(X[NU][z >= far[0]]).max() / np.abs(X[NU]).max()),
            "far_window": list(far),
            "drift_velocity": -sigma.imag / k,
            "propagating": propagating(sigma)}
