"""Dense Chebyshev collocation (Gauss-Lobatto points), the paper's method (section 4.2, eq 4.8)."""
from __future__ import annotations

import numpy as np

from ..errors import InputError


def points(n: int) -> np.ndarray:
    """The n Chebyshev-Gauss-Lobatto points s_j = -cos(pi j / (n - 1)) on [-1, 1], increasing."""
    return -np.cos(np.pi * np.arange(n) / (n - 1))


def derivative_matrices(n: int):
    """(s, D1, D2): the n Chebyshev points (points) and dense d/ds, d2/ds2."""
    if n < 4:
        raise InputError(f"n must be at least 4 Chebyshev points, got {n}")
    s = points(n)
    c = np.ones(n)
    c[[0, -1]] = 2.0
    c *= (-1.0) ** np.arange(n)
    dS = s[:, None] - s[None, :]
    D = np.outer(c, 1.0 / c) / (dS + np.eye(n))
    D -= np.diag(D.sum(axis=1))  # negative-sum trick for the diagonal
    return s, D, D @ D
