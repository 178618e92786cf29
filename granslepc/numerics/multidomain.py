"""Multi-domain (piecewise) Chebyshev collocation on [0, z_max].

Subdomains [0, z_1], [z_1, z_2], ..., [z_{m-1}, z_max] split at the caller's interfaces, each with its own
Chebyshev-Gauss-Lobatto points (chebyshev.derivative_matrices) mapped affinely, the last one through Malik's
algebraic map (grid.MalikMap, half of its points within z_h of its start) to reach z_max. The points are
shared out in proportion to the caller's weights (equally without); :func:`degree` measures how many a sampled
function needs on a subdomain (its Chebyshev coefficients). Neighbouring subdomains share their interface node,
so every field is continuous there by construction.

The differentiation matrices are block diagonal; at a shared node they hold the mean of the two one-sided rows
(the equations kept there see a consistent derivative), and `jumps` holds the one-sided difference (right minus
left row of d/dz) at each interface node. :func:`interface_conditions` turns these into the rows that make the
collocated system square and well posed: at an interface node, the equation rows that hold a second derivative
are replaced by the continuity of the first derivative of the fields that appear with one; the other rows
(first-order equations, e.g. a mass balance) are kept. A field without a second derivative is then only
continuous, as its equation asks. Physics-free, like discretization.
"""
from __future__ import annotations

import dataclasses

import numpy as np
import scipy.fft
import scipy.sparse as sps

from ..errors import InputError
from . import chebyshev
from .grid import MalikMap, chain_rule

MIN_POINTS = 6  # Chebyshev points of one subdomain, its two ends included


def minimum_points(subdomains: int) -> int:
    """The fewest nodes of that many subdomains: MIN_POINTS each, the interface nodes shared."""
    return subdomains * (MIN_POINTS - 1) + 1


@dataclasses.dataclass(frozen=True)
class Subdomains:
    """[0, z_max] split at `interfaces` (increasing, inside (0, z_max)); z_h: the map of the last subdomain;
    weights: the subdomains' shares of the points (positive, one each; empty: equal shares)."""

    z_max: float
    z_h: float
    interfaces: tuple
    weights: tuple = ()

    def __post_init__(self):
        edges = np.array(self.edges, dtype=float)
        if not (np.all(np.isfinite(edges)) and np.all(np.diff(edges) > 0)):
            raise InputError(f"interfaces must increase strictly inside (0, z_max = {self.z_max!r}), "
                             f"got {self.interfaces!r}")
        top = self.z_max - edges[-2]
        if not 0 < self.z_h < top / 2:
            raise InputError(f"z_h must be in (0, {top / 2:.6g}) (half the last subdomain, {edges[-2]:.6g} to "
                             f"z_max = {self.z_max:.6g}), got {self.z_h!r}")
        weights = np.asarray(self.weights, dtype=float)
        if weights.size and not (weights.shape == (edges.size - 1,) and np.all(np.isfinite(weights))
                                 and np.all(weights > 0)):
            raise InputError(f"weights must be {edges.size - 1} positive numbers (one per subdomain) or none, "
                             f"got {self.weights!r}")

    @property
    def edges(self) -> tuple:
        return (0.0, *map(float, self.interfaces), float(self.z_max))

    def last_map(self) -> MalikMap:
        return MalikMap(self.z_max - self.edges[-2], self.z_h)

    def sizes(self, n: int) -> list[int]:
        """Points of each subdomain (the shared interface nodes counted in both) for n nodes in all: the n - 1
        intervals in proportion to the weights (largest remainders), MIN_POINTS - 1 at least."""
        m = len(self.edges) - 1
        if not isinstance(n, (int, np.integer)) or n < minimum_points(m):
            raise InputError(f"n must be an integer >= {minimum_points(m)} for {m} subdomains "
                             f"({MIN_POINTS} points each), got {n!r}")
        spare = n - 1 - m * (MIN_POINTS - 1)
        weights = np.asarray(self.weights or np.ones(m), dtype=float)
        share = np.maximum(weights / weights.sum() * (n - 1) - (MIN_POINTS - 1), 0.0)
        share *= spare / share.sum() if share.sum() else 0.0
        extra = np.floor(share).astype(int)
        extra[np.argsort(extra - share, kind="stable")[:spare - extra.sum()]] += 1
        return [int(e) + MIN_POINTS for e in extra]

    def nodes(self, size: int) -> list:
        """The heights of `size` Chebyshev points on each subdomain (as derivative_matrices maps them)."""
        return [self.mapped(p, chebyshev.points(size))[0] for p in range(len(self.edges) - 1)]

    def mapped(self, p: int, s):
        """(z, dz/ds, d2z/ds2) of subdomain p at s in [-1, 1]: affine, the last through last_map."""
        edges = self.edges
        if p == len(edges) - 2:
            z, dz, d2z = self.last_map()(s)
            return z + edges[p], dz, d2z
        half = 0.5 * (edges[p + 1] - edges[p])
        return edges[p] + half * (1 + s), np.full(s.size, half), np.zeros(s.size)


def derivative_matrices(n: int, grid: Subdomains):
    """(z, D1, D2, nodes, jumps): n increasing nodes, sparse block-diagonal d/dz and d2/dz2 (mean of the two
    one-sided rows at an interface), the interface nodes' indices and the (m - 1, n) rows right minus left of
    d/dz there."""
    edges = grid.edges
    sizes = grid.sizes(n)
    blocks = []
    for p, size in enumerate(sizes):
        s, D1s, D2s = chebyshev.derivative_matrices(size)
        z, dz, d2z = grid.mapped(p, s)
        blocks.append((z, *chain_rule(D1s, D2s, dz, d2z)))
    starts = np.cumsum([0] + [size - 1 for size in sizes])  # first node of each subdomain
    nodes = starts[1:-1]
    z = np.concatenate([blocks[0][0]] + [b[0][1:] for b in blocks[1:]])
    z[nodes] = edges[1:-1]
    D1, D2 = (_stacked([b[i] for b in blocks], starts, n) for i in (1, 2))
    jumps = sps.lil_matrix((nodes.size, n))
    for i, node in enumerate(nodes):
        jumps[i, node:starts[i + 2] + 1] = blocks[i + 1][1][0]
        jumps[i, starts[i]:node + 1] -= blocks[i][1][-1]
    return z, D1, D2, nodes, sps.csr_matrix(jumps)


def degree(values, tol: float) -> int:
    """The degree that resolves `values` ((q, m) samples at the m increasing Chebyshev points of nodes(m)) to
    tol: that of their last Chebyshev coefficient above tol (0 if none), by the DCT-I."""
    values = np.atleast_2d(np.asarray(values, dtype=float))
    coefficients = np.abs(scipy.fft.dct(values, type=1, axis=1)) / (values.shape[1] - 1)
    above = np.flatnonzero(np.any(coefficients > tol, axis=0))
    return int(above[-1]) if above.size else 0


def _stacked(blocks, starts, n):
    """The blocks placed at (starts[p], starts[p]) of an (n, n) matrix, rows of two blocks at a shared node
    averaged."""
    rows, cols, vals = [], [], []
    weight = np.ones(n)
    weight[starts[1:-1]] = 0.5
    for block, start in zip(blocks, starts):
        r, c = (i.ravel() for i in np.indices(block.shape))
        rows.append(r + start)
        cols.append(c + start)
        vals.append(block[r, c] * weight[r + start])
    return sps.csr_matrix((np.concatenate(vals), (np.concatenate(rows), np.concatenate(cols))), shape=(n, n))


def interface_conditions(nodes, jumps, L) -> list:
    """(node, equation, d1, Q, R) for each condition Q.(d1 X) + R.X(node) = 0 that replaces an equation row at
    an interface node: the rows that hold a second derivative (L's rows non-zero at some node), in order, by
    the continuity of the first derivative (d1: a row of `jumps`) of the fields that appear with one (L's
    columns non-zero). L: (nodes, f, f)."""
    equations = np.flatnonzero(np.any(L != 0, axis=(0, 2)))
    fields = np.flatnonzero(np.any(L != 0, axis=(0, 1)))
    if equations.size != fields.size:
        raise ValueError(f"{equations.size} equations hold a second derivative of {fields.size} fields: "
                         "the interface conditions would not make a square system")
    eye, zero = np.eye(L.shape[1]), np.zeros(L.shape[1])
    return [(node, eq, jumps[i], eye[f], zero) for i, node in enumerate(nodes) for eq, f in zip(equations, fields)]
