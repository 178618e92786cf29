"""The discretized domain of a stability problem (section 4.2): its height z_max, the map of the points (Malik's,
eq 4.9, or adapted to the base flow's layers), the subdomains of 'mdcheb' at the free surface and their shares
of the points, and the matrices of one resolution (Setup)."""
from __future__ import annotations

import collections
import dataclasses
import functools
import logging
import math

import numpy as np
import scipy.optimize

from .. import ranges
from ..numerics import discretization, eigensolvers, grid, multidomain
from ..settings import GRID
from .problem import StabilityProblem

log = logging.getLogger(__name__)

SURFACE_LEVELS = (0.99, 0.9, 0.5, 1e-2, 1e-4)  # nu0 / max nu0 at the 'mdcheb' interfaces of the surface layer
BULK_LENGTH = 4.0         # d: the longest 'mdcheb' subdomain below the surface layer
GRADING = 4.0             # below the surface layer each 'mdcheb' subdomain at most this times longer than the next
PROFILE_POINTS = 257      # Chebyshev points per subdomain on which the profiles' degree is measured
PROFILE_TOL = 1e-7        # ... to this (on flow_variation's O(1) quantities)
PROFILE_FLOOR = 0.5       # the share every subdomain has besides that degree, in mean degrees
GRIDS = ranges.CHOICES["grid"]
ADAPTED_SHARE = 0.5       # share of the points that follow the base flow on the adapted grid
ADAPTED_DILUTE = 1e-3     # nu0 / max nu0 below which the monitor no longer follows the density's fall
ADAPTED_CLUSTERS = 16     # the clusters they form
ADAPTED_SETTLED = 1e-2    # a map is settled when resampling moves no centre by more than this share of its width
ADAPTED_TRIES = 12        # resamplings of the profiles after which an unsettled adapted map is used as it is
ASSEMBLED_KEPT = 3        # matrices a Setup keeps (a refinement's fine and coarse levels and one before)


def default_z_max(h: float, k: float) -> float:
    """Far enough that e^{-k z} and the base flow have decayed: max(5 h, 15 / k)."""
    return max(5.0 * h, 15.0 / k)


def flow_variation(flow, z) -> np.ndarray:
    """Where the base flow needs points: the cumulative variation from the plane to the heights z of
    log(nu0 + ADAPTED_DILUTE max nu0), log T0 and u0' / max |u0'| (the integral of the inverse lengths of the
    profiles; exact between samples where the profiles are monotone, however sharp; the density counts where
    there is mass, not where it decays exponentially in the far field)."""
    return np.concatenate([[0.0], np.cumsum(sum(np.abs(np.diff(q)) for q in monitored(flow, z)))])


def monitored(flow, z) -> np.ndarray:
    """(3, z.size): log(nu0 + ADAPTED_DILUTE max nu0), log T0 and u0' / max |u0'| (the max over z) at heights z."""
    p = flow.profiles(z)
    return np.array([np.log(p["nu0"] + ADAPTED_DILUTE * flow.nu_max), np.log(p["T0"]),
                     p["du0"] / max(float(np.max(np.abs(p["du0"]))), 1e-300)])


def adapted_map(flow, z_max: float, z_h: float) -> grid.AdaptedMap:
    """The map of `flow` on [0, z_max]: ADAPTED_SHARE of the points in ADAPTED_CLUSTERS clusters along
    flow_variation, the rest at the Malik map's density (z_h). The variation is sampled on uniform and Malik
    points, then also on each map's points (they resolve the layers that it found), until a map after the
    first is settled: the next one moves no centre by more than ADAPTED_SETTLED of its core's width (the second
    map where the layers are smooth; the third to fifth at free surfaces where nu0 e-folds in 1e-6 to 5e-5 d;
    the last of ADAPTED_TRIES otherwise)."""
    s = np.linspace(-1.0, 1.0, 4001)
    z = np.union1d(z_max * (s + 1) / 2, grid.MalikMap(z_max, z_h)(s)[0])
    maps = []
    for _ in range(ADAPTED_TRIES):
        maps.append(grid.AdaptedMap.of(z_max, z_h, z, flow_variation(flow, z), ADAPTED_SHARE, ADAPTED_CLUSTERS))
        if len(maps) > 2 and np.all(np.abs(maps[-1].centres - maps[-2].centres) <= ADAPTED_SETTLED * maps[-2].widths):
            return maps[-2]
        z = np.union1d(z, maps[-1](s)[0])
    log.warning("the adapted grid of the flow h = %g, nubar = %g did not settle in %d resamplings of its profiles: "
                "the last one is used (refinement still measures each eigenvalue's error)", flow.h, flow.nubar,
                ADAPTED_TRIES)
    return maps[-1]


@dataclasses.dataclass(frozen=True)
class Setup:
    """What fixes a discretized problem apart from n."""

    problem: StabilityProblem
    method: str
    order: int
    z_max: float
    z_h: float
    grid: str = GRID
    interfaces: tuple = ()  # 'mdcheb' only
    weights: tuple = ()     # 'mdcheb' only

    @classmethod
    def of(cls, problem: StabilityProblem, method: str, order: int, z_max: float | None, z_h: float | None,
           grid: str = GRID):
        """With the default domain: z_max = default_z_max(h, k), z_h = min(h, z_max / 4); for 'mdcheb' the
        interfaces of surface_interfaces and kink_heights, z_h = min(h, a quarter of the last subdomain) and the
        weights of profile_weights."""
        ranges.choice("grid", grid, GRIDS)
        flow = problem.baseflow
        z_max = z_max or default_z_max(flow.h, problem.k)
        if method != "mdcheb":
            return cls(problem, method, order, z_max, z_h or min(flow.h, z_max / 4), grid)
        interfaces = tuple(sorted({*surface_interfaces(flow, z_max), *kink_heights(flow, z_max)}))
        top = z_max - (interfaces[-1] if interfaces else 0.0)
        z_h = z_h or min(flow.h, top / 4)
        weights = profile_weights(flow, multidomain.Subdomains(z_max, z_h, interfaces))
        return cls(problem, method, order, z_max, z_h, grid, interfaces, weights)

    @functools.cached_property
    def mapping(self):
        """The map s -> z of every resolution: grid.MalikMap, or adapted_map of the base flow."""
        if self.grid == "malik":
            return grid.MalikMap(self.z_max, self.z_h)
        return adapted_map(self.problem.baseflow, self.z_max, self.z_h)

    @functools.cached_property
    def _assembled(self) -> collections.OrderedDict:
        """The ASSEMBLED_KEPT matrices last used, by the arguments of `matrices` (one spectrum's walks and shift
        tests solve at its fine and coarse levels many times; the levels passed are not used again)."""
        return collections.OrderedDict()

    def matrices(self, n: int, method: str | None = None, order: int | None = None, part=(0, 1),
                 permute: bool = True):
        """(disc, A, B, col_scale), kept for the next calls with the same arguments (the callers only read them);
        part = (rank, size): only that rank's rows of solver.node_partition; permute: see discretization.assemble."""
        key = (n, method or self.method, order or self.order, tuple(part), permute)
        if key not in self._assembled:
            self._assembled[key] = self._assemble(*key)
            while len(self._assembled) > ASSEMBLED_KEPT:
                self._assembled.popitem(last=False)
        self._assembled.move_to_end(key)
        return self._assembled[key]

    def _assemble(self, n: int, method: str, order: int, part: tuple, permute: bool):
        disc = discretization.discretize(method, n, self.z_max, self.z_h, order,
                                         mapping=self.mapping, interfaces=self.interfaces,
                                         weights=self.weights)
        lo, hi = (i // 5 for i in eigensolvers.node_partition(n, 5, part[1], part[0]))
        row_scale, col_scale = self.problem.scaling(disc.z)
        A, B = discretization.assemble(disc, self.problem.coefficients(disc.z[lo:hi]), self.problem.boundary_rows(),
                                       row_scale[lo:hi], col_scale, nodes=(lo, hi), permute=permute)
        return disc, A, B, col_scale


def surface_interfaces(flow, z_max: float) -> tuple:
    """The interfaces of 'mdcheb': where nu0 falls to SURFACE_LEVELS of its maximum above the maximum (the free
    surface, where the profiles bend), the base flow's far-field cut (its derivatives are not continuous
    there), below them pieces GRADING times longer than the one above (a geometric mesh: the profiles' scales
    grow with the distance from the surface) while shorter than BULK_LENGTH, and below those equal pieces of at
    most BULK_LENGTH; those below z_max / 2."""
    levels = [level for level in SURFACE_LEVELS if level * flow.nu_max > flow.state([flow.z_cut])[0][0]]
    surface = sorted({*(flow.thickness(level)[0] for level in levels), flow.z_cut})
    graded = surface[:1]
    length = surface[1] - surface[0] if len(surface) > 1 else BULK_LENGTH
    while (length := GRADING * length) < BULK_LENGTH and graded[0] - length > 0:
        graded.insert(0, graded[0] - length)
    pieces = math.ceil(graded[0] / BULK_LENGTH)
    points = [graded[0] * i / pieces for i in range(1, pieces)] + graded[:-1] + surface
    return tuple(float(z) for z in points if 0 < z < z_max / 2)


def kink_heights(flow, z_max: float, samples: int = 4001) -> tuple:
    """The heights below z_max / 2 where nu0 crosses one of the material's kink densities (Material.kinks:
    Torquato's nu_f, extended's threshold, frictional's fric_nu_min): the operator's coefficients jump there
    (g0'', f5', P_f''), so 'mdcheb' puts interfaces there (() where nu0 crosses none)."""
    z = np.linspace(0.0, min(flow.z_cut, z_max / 2), samples)
    nu0 = flow.state(z)[0]
    heights = []
    for kink in flow.material.kinks:
        above = nu0 > kink
        heights += [float(scipy.optimize.brentq(lambda x: flow.state([x])[0][0] - kink, z[i], z[i + 1], xtol=1e-12))
                    for i in np.flatnonzero(above[1:] != above[:-1])]
    return tuple(sorted(heights))


def profile_weights(flow, subdomains: multidomain.Subdomains) -> tuple:
    """The subdomains' shares of the points: the Chebyshev degree that resolves flow_variation's quantities
    (monitored) there to PROFILE_TOL (measured on PROFILE_POINTS each; the far-field subdomain's at least the
    others' mean), plus PROFILE_FLOOR times that mean."""
    nodes = subdomains.nodes(PROFILE_POINTS)
    values = np.split(monitored(flow, np.concatenate(nodes)), len(nodes), axis=1)
    degrees = np.array([multidomain.degree(v, PROFILE_TOL) for v in values], dtype=float)
    mean = np.mean(degrees[:-1]) if degrees.size > 1 else 1.0
    degrees[-1] = max(degrees[-1], mean)
    return tuple(float(w) for w in degrees + PROFILE_FLOOR * mean)
