"""The scout of stability.spectrum (its step 1): candidate eigenvalues from every eigenvalue of two small dense
discretizations (FD and mdcheb), off the continuous spectrum, and the scout raised while its new candidates
change the reported modes."""
from __future__ import annotations

import dataclasses
import math

import numpy as np

from ..numerics import eigensolvers, multidomain
from ..settings import SCOUT_N
from .continuum import distance_to_continuum, in_continuum
from .domain import Setup
from .levels import GROWTH, LOCATED, Level, classify, coarser, known, merged, offset, solve_level

SCOUT_ORDER = 6
SCOUT_EXTRA = 6           # candidates beyond 2 nev
SCOUT_LEVELS = 3          # scout resolutions at most: scout_n GROWTH^j, raised while the reported modes change
REPRODUCED = 0.1          # a scouted eigenvalue that n / GROWTH reproduces to this fraction of its distance to the
                          # segment is isolated (the crowd's images move by more): a candidate beyond the count
RESCOUT_SAME = 0.05       # a scout candidate closer than this (relative) to a near point is that point's mode


def candidates(setup: Setup, segment, count: int, n: int = SCOUT_N, order: int = SCOUT_ORDER,
          right_of: float = -math.inf, isolated: int = 0, cache: dict | None = None) -> list[complex]:
    """Candidate eigenvalues: those of the FD scout (_scouted) at n, then those of the 'mdcheb' scout at n that
    are not known to RESCOUT_SAME among them (its subdomains follow the free surface: at thick dense flows it
    holds long-wave modes of the dilute layer that FD needs twice n for; h 30, nubar 0.25, k 0.0579:
    -0.044 + 0.188i, nearest FD eigenvalue at n 225 -0.075 + 1.161i, mdcheb at n 160 -0.041 + 0.201i). Transverse
    problems are scouted in the real formulation (the same eigenvalues; real QZ is about 4x cheaper). cache:
    {(method, n): eigenvalues} shared by the scouts of one run."""
    fold = setup.problem.mirror_symmetric     # the conjugate pairs: one of each
    if fold and not setup.problem.real:
        setup = dataclasses.replace(setup, problem=dataclasses.replace(setup.problem, real=True))
    cache = {} if cache is None else cache
    found = _scouted(setup, "fd", order, segment, count, n, right_of, isolated, fold, cache)
    cheb = setup if setup.method == "mdcheb" else Setup.of(setup.problem, "mdcheb", order, setup.z_max, None)
    least = int(math.ceil(GROWTH * multidomain.minimum_points(len(cheb.interfaces) + 1)))  # its n / GROWTH too
    more = _scouted(cheb, "mdcheb", None, segment, count, max(n, least), right_of, isolated, fold, cache)
    return found + [s for s in more if not known(s, found, RESCOUT_SAME)]


def _scouted(setup: Setup, method: str, order, segment, count, n, right_of, isolated, fold, cache) -> list:
    """The `count` rightmost eigenvalues (with Re > right_of) of a dense discretization (QZ at n, no
    eigenvectors) that are off the continuum segment and not motionless (sigma = 0),
    one of each conjugate pair (Im >= 0). On the stable side (Re < 0) a candidate must also be reproduced at
    n / GROWTH (computed only then) to better than its distance to the segment: the crowd's images wander at
    this resolution, isolated modes do not. Everything right of 0 is a candidate. Beyond them, the `isolated`
    rightmost eigenvalues that n / GROWTH reproduces to REPRODUCED times their distance to the segment (an
    isolated mode far left of a crowd of images that fills the count). Spurious candidates are sorted out by
    the refinement."""
    def eigenvalues(size):
        if (method, size) not in cache:
            _, A, B, _ = setup.matrices(size, method, order)
            cache[method, size] = np.array([complex(s.real, abs(s.imag) if fold else s.imag)
                                            for s in eigensolvers.solve_dense(A, B, vectors=False).values
                                            if abs(s) > 1e-8])
        return cache[method, size]

    candidates, extra = [], []
    for s in sorted(eigenvalues(n), key=lambda s: -s.real):
        if s.real <= right_of or (len(candidates) == count and len(extra) == isolated):
            break
        if in_continuum(s, segment) or known(s, candidates + extra, 1e-6):
            continue
        gap = distance_to_continuum(s, segment)
        miss = np.min(np.abs(eigenvalues(coarser(n)) - s)) if s.real < 0 or len(candidates) == count else 0.0
        if len(candidates) < count:
            if miss <= gap:
                candidates.append(s)
        elif miss <= REPRODUCED * gap:
            extra.append(s)
    return candidates + extra


def reported(fine: Level, coarse: Level, segment, nev: int, tolerance) -> list:
    """The eigenvalues that the report would hold at these two levels: the nev rightmost physical or
    unresolved ones located to LOCATED times their distance to the segment (not an image of it, which moves by
    about that distance)."""
    kinds = classify(fine, coarse, segment, *tolerance)
    return sorted((fine.sigma[i] for i, (kind, error) in enumerate(kinds) if kind in ("physical", "unresolved")
                   and error <= LOCATED * distance_to_continuum(fine.sigma[i], segment)), key=lambda s: -s.real)[:nev]


def further(setup: Setup, segment, fine: Level, coarse: Level, targets, scouted, nev: int, scout_n: int,
            tolerance, cache: dict, options: dict) -> tuple:
    """(fine, coarse, scout resolutions, targets, scouted): the scout raised by GROWTH (SCOUT_LEVELS resolutions at
    most) while its new candidates right of the nev-th reported mode (anywhere while fewer are reported), refined at
    both resolutions, change the reported modes; targets: the given ones and the new candidates; scouted: the
    candidates of the highest scout (the given ones, scout_n's, where it was not raised): a lower scout's that it
    no longer holds are its images, not modes (h 21, nubar 0.40, k 0.01: mdcheb at n 122 holds 0.0091 + 0.6423i,
    7e-4 and 1e-4, which n 150 does not)."""
    scouts, targets, n = [scout_n], list(targets), fine.disc.n
    while len(scouts) < SCOUT_LEVELS:
        before = reported(fine, coarse, segment, nev, tolerance)
        scouts.append(int(round(GROWTH * scouts[-1])))
        right = before[-1].real if len(before) == nev else -math.inf
        scouted = candidates(setup, segment, 2 * nev + SCOUT_EXTRA, n=scouts[-1], right_of=right, isolated=nev,
                             cache=cache)
        new = [c for c in scouted if not known(c, targets + fine.sigma, RESCOUT_SAME)]
        if not new:
            break
        targets += new
        count = len(fine.sigma)
        fine = merged(fine, solve_level(setup, n, new, 1, options))
        if len(fine.sigma) == count:   # the new candidates refined to known eigenvalues
            break
        coarse = merged(coarse, solve_level(setup, coarser(n), offset(fine.sigma[count:]), 1, options))
        if reported(fine, coarse, segment, nev, tolerance) == before:
            break
    return fine, coarse, scouts, targets, scouted
