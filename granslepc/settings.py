"""The settings of a stability computation (how its spectra are discretized and resolved), with every default in
one place: the command line, the job files and the Python API take their defaults from :data:`DEFAULT`.
README, "How the modes are found"."""
from __future__ import annotations

import dataclasses

N_START = 400             # default first resolution
N_MAX = 5000              # default bound of the resolution (levels 400 ... 4557)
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
    sigma between resolutions; scout_n: scout points; grid: 'adapted' or 'malik'."""
    method: str = "fd"
    n: int = N_START
    order: int = 8
    n_max: int | None = None
    sigma_tol: float = SIGMA_TOL
    scout_n: int = SCOUT_N
    grid: str = GRID


DEFAULT = Settings()
