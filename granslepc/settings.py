"""The settings of a stability computation (how its spectra are discretized and resolved), with every default in
one place: the command line, the job files and the Python API each build one :class:`Settings` (checked once,
when it is built) and pass it down; :data:`DEFAULT` holds the defaults. README, "How the modes are found"."""
from __future__ import annotations

import dataclasses
import math

from . import ranges
from .errors import InputError

N_START = 400             # default first resolution
N_MAX = ranges.N_MAX      # default bound of the resolution (levels 400 ... 4557; ranges' memory estimate uses it)
N_REACH = 16000           # ... which a default-bounded FD run passes, up to this, where every pending mode's error,
                          # falling at its observed rate, reaches the target within stability.refinement.REACH_LEVELS
N_MAX_MDCHEB = 800        # ... for 'mdcheb' (dense: its LU costs n^3; it converges to ~1e-9 by n 300-500)
SIGMA_TOL = 1e-8          # default target on |sigma(n) - sigma(n / GROWTH)| / max(|sigma|, SIGMA_FLOOR)
SIGMA_FLOOR = 0.01        # below this |sigma| the target is absolute (sigma_tol SIGMA_FLOOR): e.g. a stationary
                          # marginal mode, sigma -> 0, is resolved in absolute terms
SCOUT_N = 100             # points of the dense scout that locates the candidates
GRID = "adapted"          # default map s -> z (stability.domain.Setup.mapping)


@dataclasses.dataclass(frozen=True)
class Settings:
    """method: 'fd', 'cheb' or 'mdcheb'; n: first resolution (grid points); order: FD order; n_max: bound of the
    resolution (None: max(N_MAX, n), for mdcheb max(N_MAX_MDCHEB, n)); sigma_tol: target on the relative change of
    sigma between resolutions; scout_n: scout points; grid: 'adapted' or 'malik'; z_max, z_h: the domain's
    height and the Malik map's z_h in d (None: domain.Setup.of's defaults); sigma_floor: the |sigma| below which
    sigma_tol is absolute; direct_solver: the LU of the shift-and-invert (ranges.CHOICES).

    Every field is checked when a Settings is built: an InputError names the field and its valid range."""
    method: str = "fd"
    n: int = N_START
    order: int = 8
    n_max: int | None = None
    sigma_tol: float = SIGMA_TOL
    scout_n: int = SCOUT_N
    grid: str = GRID
    z_max: float | None = None
    z_h: float | None = None
    sigma_floor: float = SIGMA_FLOOR
    direct_solver: str = "auto"

    def __post_init__(self):
        for name in ("method", "order", "grid", "direct_solver"):
            ranges.choice(name, getattr(self, name), ranges.CHOICES[name])
        ranges.resolution(self.method, self.n, self.order)
        for name in ("n", "n_max", "sigma_tol", "scout_n", "z_max", "z_h"):
            if getattr(self, name) is not None:
                ranges.number(name, getattr(self, name), ranges.RANGES[name])
        if not (isinstance(self.sigma_floor, (int, float)) and math.isfinite(self.sigma_floor)
                and self.sigma_floor >= 0):
            raise InputError(f"sigma_floor must be >= 0, got {self.sigma_floor!r}")
        if self.n_max is not None and self.n_max < self.n:
            raise InputError(f"n_max must be >= n = {self.n}, got {self.n_max}")
        if self.z_max is not None and self.z_h is not None and self.z_h >= self.z_max:
            raise InputError(f"z_h must be < z_max = {self.z_max:g}, got {self.z_h!r}")
        ranges.memory("n", self.method, self.n, self.n_max, self.order)

    @property
    def top(self) -> int:
        """The bound of the resolution: n_max, or its default max(N_MAX, n) (max(N_MAX_MDCHEB, n) for mdcheb)."""
        return max(N_MAX_MDCHEB if self.method == "mdcheb" else N_MAX, self.n) if self.n_max is None else self.n_max

    @property
    def reach(self) -> int:
        """The bound a converging mode may pass top to: N_REACH for FD with the default bound, top otherwise (an
        explicit n_max is a hard bound)."""
        return max(N_REACH, self.n) if self.n_max is None and self.method == "fd" else self.top


DEFAULT = Settings()
