"""Mapped grids on [0, z_max]: the two-parameter algebraic map of Malik (1990), paper eq (4.9) (label eq:dil).

z = a (1 + s) / (b - s),  s in [-1, 1],  a = z_h z_max / (z_max - 2 z_h),  b = 1 + 2 a / z_max,
so that s = 0 is z = z_h: half of the points lie in 0 <= z <= z_h.
"""
from __future__ import annotations

import dataclasses

import numpy as np

from .errors import InputError


@dataclasses.dataclass(frozen=True)
class MalikMap:
    z_max: float
    z_h: float

    def __post_init__(self):
        if not (self.z_max > 0 and 0 < self.z_h < self.z_max / 2):
            raise InputError(f"the grid map needs 0 < z_h < z_max / 2, got z_h = {self.z_h!r}, "
                             f"z_max = {self.z_max!r}")

    @property
    def a(self) -> float:
        return self.z_h * self.z_max / (self.z_max - 2 * self.z_h)

    @property
    def b(self) -> float:
        return 1 + 2 * self.a / self.z_max

    def __call__(self, s):
        """(z, dz/ds, d2z/ds2) at s."""
        s = np.asarray(s, dtype=float)
        a, b = self.a, self.b
        z = a * (1 + s) / (b - s)
        dz = a * (1 + b) / (b - s) ** 2
        return np.where(s == -1, 0.0, z), dz, 2 * dz / (b - s)


def chain_rule(D1s, D2s, dz, d2z):
    """d/dz and d2/dz2 from d/ds and d2/ds2 on the mapped grid (works for sparse and dense matrices)."""
    import scipy.sparse as sps

    inv = 1.0 / dz
    diag = sps.diags if sps.issparse(D1s) else np.diag
    D1 = diag(inv) @ D1s
    D2 = diag(inv**2) @ D2s - diag(d2z * inv**3) @ D1s
    return D1, D2
