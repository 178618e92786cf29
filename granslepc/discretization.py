"""Collocation of a system of second-order ODEs  L X'' + M X' + (N_A + sigma N_B) X = 0  on a mapped grid,
with some equation rows at the two ends replaced by boundary conditions  Q X' + R X = 0.

Physics-free: it knows fields, nodes, coefficient arrays and boundary rows, nothing of granular flows.
Unknowns are interleaved node by node (index = n_fields * node + field) so that each MPI rank owns a
contiguous slab in z with all fields, and finite-difference matrices stay banded.
The result is the generalised problem A x = sigma B x with A = L D2 + M D1 + N_A and B = -N_B.
"""
from __future__ import annotations

import dataclasses

import numpy as np
import scipy.sparse as sps

from . import chebyshev, finite_difference
from .grid import MalikMap, chain_rule

METHODS = ("fd", "cheb")


@dataclasses.dataclass(frozen=True)
class BoundaryRow:
    """Replace equation `equation` at the first (end=0) or last (end=-1) node by Q.X' + R.X = 0."""

    end: int
    equation: int
    Q: np.ndarray
    R: np.ndarray


@dataclasses.dataclass(frozen=True, eq=False)
class Discretization:
    method: str
    order: int | None
    grid: MalikMap
    z: np.ndarray
    D1: sps.csr_matrix
    D2: sps.csr_matrix

    @property
    def n(self) -> int:
        return self.z.size

    def describe(self) -> dict:
        return {"method": self.method, "order": self.order if self.order is not None else -1, "n": self.n,
                "z_max": self.grid.z_max, "z_h": self.grid.z_h}


def discretize(method: str, n: int, z_max: float, z_h: float, order: int = 8) -> Discretization:
    """Nodes and d/dz, d2/dz2 for 'fd' (sparse, given order) or 'cheb' (dense Chebyshev collocation)."""
    if method not in METHODS:
        raise ValueError(f"method must be one of {METHODS}, got {method!r}")
    if not isinstance(n, (int, np.integer)):
        raise ValueError(f"n must be an integer, got {n!r}")
    grid = MalikMap(z_max, z_h)
    if method == "fd":
        s, D1s, D2s = finite_difference.derivative_matrices(n, order)
    else:
        s, D1s, D2s = chebyshev.derivative_matrices(n)
        order = None
    z, dz, d2z = grid(s)
    D1, D2 = chain_rule(sps.csr_matrix(D1s), sps.csr_matrix(D2s), dz, d2z)
    return Discretization(method, order, grid, z, sps.csr_matrix(D1), sps.csr_matrix(D2))


def assemble(disc: Discretization, coeffs: dict, rows: list[BoundaryRow], row_scale=None, col_scale=None):
    """Sparse CSR (A, B) of the collocated problem; coeffs holds L, M, NA, NB of shape (n, f, f).

    Optional positive (n, f) arrays give the diagonal equivalence A -> S_r A S_c, B -> S_r B S_c (unknowns
    x = S_c y): the eigenvalues are unchanged, the conditioning of the pencil is not.
    """
    L, M, NA, NB = (coeffs[name] for name in ("L", "M", "NA", "NB"))
    n, nf, _ = L.shape
    dtype = np.result_type(L, M, NA, NB, *(r.Q for r in rows), *(r.R for r in rows))
    pattern = (abs(disc.D1) + abs(disc.D2) + sps.identity(n, format="csr")).tocoo()
    a, b = pattern.row, pattern.col
    d1 = np.asarray(disc.D1[a, b]).ravel()
    d2 = np.asarray(disc.D2[a, b]).ravel()
    eye = (a == b).astype(float)
    # block (i, j) entry at (node a, node b): L_ij(a) D2[a,b] + M_ij(a) D1[a,b] + NA_ij(a) delta_ab
    vals = L[a] * d2[:, None, None] + M[a] * d1[:, None, None] + NA[a] * eye[:, None, None]
    fi = np.arange(nf)
    r = (nf * a[:, None, None] + fi[None, :, None]) + 0 * fi[None, None, :]
    c = (nf * b[:, None, None] + fi[None, None, :]) + 0 * fi[None, :, None]
    replaced = np.zeros(n * nf, dtype=bool)
    bc_r, bc_c, bc_v = [], [], []
    for row in rows:
        node = 0 if row.end == 0 else n - 1
        target = nf * node + row.equation
        replaced[target] = True
        cols = disc.D1[node].indices
        w = disc.D1[node].data
        bc_r.append(np.full(cols.size * nf + nf, target))
        bc_c.append(np.concatenate([(nf * cols[:, None] + fi[None, :]).ravel(), nf * node + fi]))
        bc_v.append(np.concatenate([(w[:, None] * row.Q[None, :]).ravel(), row.R]))
    keep = ~replaced[r]
    A = _csr(np.concatenate([r[keep], *bc_r]), np.concatenate([c[keep], *bc_c]),
             np.concatenate([vals[keep].astype(dtype), *(v.astype(dtype) for v in bc_v)]), n * nf)
    nodes = np.arange(n)
    rb = (nf * nodes[:, None, None] + fi[None, :, None]) + 0 * fi[None, None, :]
    cb = (nf * nodes[:, None, None] + fi[None, None, :]) + 0 * fi[None, :, None]
    keep_b = ~replaced[rb]
    B = _csr(rb[keep_b], cb[keep_b], -NB[keep_b].astype(dtype), n * nf)
    if row_scale is not None:
        Sr = sps.diags(np.where(replaced, 1.0, np.ravel(row_scale)))
        Sc = sps.diags(np.ravel(col_scale))
        A, B = (sps.csr_matrix(Sr @ m @ Sc) for m in (A, B))
    return A, B


def _csr(rows, cols, vals, size):
    nz = vals != 0
    m = sps.csr_matrix((vals[nz], (rows[nz], cols[nz])), shape=(size, size))
    m.sum_duplicates()
    m.sort_indices()
    return m
