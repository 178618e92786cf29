"""Sparse finite-difference differentiation matrices of selectable even order on a uniform grid of [-1, 1].

Interior rows use centred (order + 1)-point stencils; the order/2 rows next to each end use one-sided
stencils (order + 1 points for d/ds, order + 2 for d2/ds2) so every row is of the design order.
Weights come from Fornberg's recursion (Fornberg 1988), computed once per distinct stencil shape.
"""
from __future__ import annotations

import numpy as np
import scipy.sparse as sps

from .. import ranges
from ..errors import InputError

ORDERS = ranges.CHOICES["order"]


def fornberg_weights(offsets, derivative: int) -> np.ndarray:
    """Weights w with f^(derivative)(0) ~ sum_j w_j f(offsets_j) (unit spacing)."""
    x = np.asarray(offsets, dtype=float)
    n = len(x)
    c = np.zeros((n, derivative + 1))
    c[0, 0] = 1.0
    c1, c4 = 1.0, x[0]
    for i in range(1, n):
        mn = min(i, derivative)
        c2, c5, c4 = 1.0, c4, x[i]
        for j in range(i):
            c3 = x[i] - x[j]
            c2 *= c3
            if j == i - 1:
                for m in range(mn, 0, -1):
                    c[i, m] = c1 * (m * c[i - 1, m - 1] - c5 * c[i - 1, m]) / c2
                c[i, 0] = -c1 * c5 * c[i - 1, 0] / c2
            for m in range(mn, 0, -1):
                c[j, m] = (c4 * c[j, m] - m * c[j, m - 1]) / c3
            c[j, 0] = c4 * c[j, 0] / c3
        c1 = c2
    return c[:, derivative]


def _matrix(n: int, order: int, derivative: int) -> sps.csr_matrix:
    half = order // 2
    edge_width = order + derivative  # one-sided stencils keep the design order
    rows, cols, vals = [], [], []
    i = np.arange(n)
    interior = (i >= half) & (i < n - half)
    w = fornberg_weights(np.arange(-half, half + 1), derivative)
    ii = i[interior]
    rows.append(np.repeat(ii, w.size))
    cols.append((ii[:, None] + np.arange(-half, half + 1)).ravel())
    vals.append(np.tile(w, ii.size))
    for r in np.concatenate([i[:half], i[n - half:]]):
        start = 0 if r < half else n - edge_width
        stencil = np.arange(start, start + edge_width)
        rows.append(np.full(edge_width, r))
        cols.append(stencil)
        vals.append(fornberg_weights(stencil - r, derivative))
    h = 2.0 / (n - 1)
    data = np.concatenate(vals) / h**derivative
    return sps.csr_matrix((data, (np.concatenate(rows), np.concatenate(cols))), shape=(n, n))


def derivative_matrices(n: int, order: int):
    """(s, D1, D2): n uniform points on [-1, 1] and sparse d/ds, d2/ds2 of the given order."""
    if order not in ORDERS:
        raise InputError(f"finite-difference order must be one of {ORDERS}, got {order!r}")
    if n < order + 3:
        raise InputError(f"n must be at least order + 3 = {order + 3} points, got {n}")
    return np.linspace(-1.0, 1.0, n), _matrix(n, order, 1), _matrix(n, order, 2)
