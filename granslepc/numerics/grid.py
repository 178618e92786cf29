"""Mapped grids on [0, z_max]: the two-parameter algebraic map of Malik (1990), paper eq (4.9) (label eq:dil).

z = a (1 + s) / (b - s),  s in [-1, 1],  a = z_h z_max / (z_max - 2 z_h),  b = 1 + 2 a / z_max,
so that s = 0 is z = z_h: half of the points lie in 0 <= z <= z_h.
"""
from __future__ import annotations

import dataclasses
import functools

import numpy as np

from ..errors import InputError

CORE_FLOOR = 1e-8   # z_h: the narrowest cluster core of AdaptedMap.of (1e-6 z_h until 2026-12-25 held the settled
                    # map's cores at 24 and 38 times nu0's e-folding length, 9e-7 and 8e-7 d, at h 21 and 30)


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


@dataclasses.dataclass(frozen=True, eq=False)
class AdaptedMap:
    """z(s) that equidistributes a smooth point density rho on [0, z_max] (integral 1):
    rho = (1 - share) rho_Malik + share mean_k rho_k, rho_Malik the density of MalikMap(z_max, z_h) (the far
    field keeps its points) and rho_k = 1 / (N_k sqrt((z - c_k)^2 + w_k^2)) clusters around the centres c_k
    of core widths w_k (N_k normalises each on [0, z_max]): inside a core the spacing is nearly uniform,
    outside it grows at most linearly with the distance (geometric stretching), so z(s) stays smooth.
    C(z) = integral of rho from 0 (asinh terms), s = 2 C(z) - 1: dz/ds = 1 / (2 rho) and
    d2z/ds2 = -(dz/ds)^2 rho' / rho exactly, z(s) by bracketed Newton iteration on C. Build with :meth:`of`."""

    z_max: float
    z_h: float
    share: float
    centres: np.ndarray
    widths: np.ndarray

    def __post_init__(self):
        MalikMap(self.z_max, self.z_h)
        if not 0 <= self.share < 1:
            raise InputError(f"the adapted map's share of points must be in [0, 1), got {self.share!r}")
        if not (self.centres.shape == self.widths.shape and np.all(self.widths > 0)):
            raise InputError("the adapted map needs one positive width per centre")

    @classmethod
    def of(cls, z_max: float, z_h: float, z, cumulative, share: float = 0.5, count: int = 16) -> "AdaptedMap":
        """`count` clusters at the quantiles of a cumulative monitor (non-decreasing, not constant; e.g. the
        total variation of log profiles), sampled at increasing heights z covering [0, z_max]; each core
        as wide as the spacing of its neighbours, at least CORE_FLOOR z_h (the layers' scale, not z_max's: at
        long waves z_max ~ 15 / k would widen the cores beyond a sharp free surface's e-folding length)."""
        z, cumulative = np.asarray(z, dtype=float), np.asarray(cumulative, dtype=float)
        if not (z.ndim == 1 and z.shape == cumulative.shape and np.all(np.diff(z) > 0) and z[0] <= 0
                and z[-1] >= z_max and np.all(np.isfinite(cumulative)) and np.all(np.diff(cumulative) >= 0)
                and cumulative[-1] > cumulative[0]):
            raise InputError("the adapted map needs a finite, non-decreasing, non-constant cumulative monitor "
                             f"sampled at increasing heights covering [0, z_max = {z_max!r}]")
        if not (isinstance(count, (int, np.integer)) and count >= 2):
            raise InputError(f"the adapted map needs count >= 2 clusters, got {count!r}")
        levels = cumulative[0] + (np.arange(count) + 0.5) / count * (cumulative[-1] - cumulative[0])
        centres = np.clip(np.interp(levels, cumulative, z), 0.0, z_max)
        widths = np.maximum(np.gradient(centres), CORE_FLOOR * z_h)
        return cls(z_max, z_h, share, centres, widths)

    @functools.cached_property
    def _malik(self) -> MalikMap:
        return MalikMap(self.z_max, self.z_h)

    @functools.cached_property
    def _norms(self) -> np.ndarray:
        c, w = self.centres, self.widths
        return np.arcsinh((self.z_max - c) / w) + np.arcsinh(c / w)

    def density(self, z):
        """(C, rho, rho') at heights z in [0, z_max]."""
        z = np.asarray(z, dtype=float)
        a, b = self._malik.a, self._malik.b
        c_m = (b * z - a) / (z + a)
        rho_m = a * (1 + b) / (2 * (z + a) ** 2)
        x = (z.ravel()[:, None] - self.centres) / self.widths
        root = np.sqrt(1 + x * x)
        scale = self.share / (self.centres.size * self._norms)
        cum = (np.arcsinh(x) + np.arcsinh(self.centres / self.widths)) @ scale
        rho = (1 / root) @ (scale / self.widths)
        drho = (-x / root**3) @ (scale / self.widths**2)
        w = 1 - self.share
        return (w * (c_m + 1) / 2 + cum.reshape(z.shape), w * rho_m + rho.reshape(z.shape),
                -2 * w * rho_m / (z + a) + drho.reshape(z.shape))

    @functools.cached_property
    def _table(self):
        z = np.unique(np.concatenate([np.linspace(0.0, self.z_max, 2049), self._malik(np.linspace(-1, 1, 2049))[0],
                                      (self.centres[:, None] + self.widths[:, None] * np.sinh(np.linspace(-12, 12, 97))
                                       ).clip(0.0, self.z_max).ravel()]))
        return self.density(z)[0], z

    def __call__(self, s):
        """(z, dz/ds, d2z/ds2) at s."""
        s = np.asarray(s, dtype=float)
        target = (np.clip(s, -1.0, 1.0) + 1) / 2
        c_tab, z_tab = self._table
        i = np.clip(np.searchsorted(c_tab, target), 1, c_tab.size - 1)
        lo, hi = z_tab[i - 1], z_tab[i]
        z = np.interp(target, c_tab, z_tab)
        for _ in range(60):
            c, rho = self.density(z)[:2]
            lo, hi = np.where(c < target, z, lo), np.where(c < target, hi, z)
            step = z - (c - target) / rho
            z_new = np.where((step >= lo) & (step <= hi), step, (lo + hi) / 2)
            done = np.max(np.abs(z_new - z) * rho, initial=0.0) <= 1e-14   # in C, i.e. in s / 2
            z = z_new
            if done:
                break
        z = np.where(s <= -1, 0.0, np.where(s >= 1, self.z_max, z))
        _, rho, drho = self.density(z)
        dz = 1 / (2 * rho)
        return z, dz, -dz**2 * drho / rho


def chain_rule(D1s, D2s, dz, d2z):
    """d/dz and d2/dz2 from d/ds and d2/ds2 on the mapped grid (works for sparse and dense matrices)."""
    import scipy.sparse as sps

    inv = 1.0 / dz
    diag = sps.diags if sps.issparse(D1s) else np.diag
    D1 = diag(inv) @ D1s
    D2 = diag(inv**2) @ D2s - diag(d2z * inv**3) @ D1s
    return D1, D2
