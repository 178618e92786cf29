"""The refinement rules of stability.spectrum (its steps 2-3): which eigenpairs of one resolution are followed to
the next, which walk into the continuous spectrum, which candidates the first resolution lost, where the
default bound n_max may be passed. Each rule takes the levels (stability.levels) and returns plain values;
spectrum.compute applies them."""
from __future__ import annotations

import functools
import math

from ..settings import Settings
from .continuum import distance_to_continuum
from .domain import Setup
from .levels import GROWTH, Level, classify, known, nearest, offset, solve_level, subset

WALK = 0.8                # a refinement whose distance to the segment falls at each of two steps in n, by this
                          # factor in all, walks into it: an image of the continuum (kind continuum, with the walk)
CONVERGING = 0.5          # an error that falls by less than this factor at a step in n has stalled there
STALLS = 2                # a mode whose error stalled at this many successive steps is not followed further ...
STALLED_FROM = 2025       # ... once n reaches this: h 30, nubar 0.3, k 0.1585's -0.1158 + 0.1395i stalls twice
                          # up to n 900 (error 3.7e-3) and converges later; h 30, nubar 0.15, k 1's -2.2239 +
                          # 0.0382i, stalled at 600, is no eigenvalue (moves_with_target, at n 2025)
REACH_LEVELS = 2          # the default bound n_max is passed (up to Settings.reach) where every pending mode's error,
                          # falling at its rate of the last step, meets the target within this many more steps
SUSPECT = 1.0             # a spurious candidate right of the kept modes whose error is below this fraction of its
                          # distance to the continuum may be a mode n does not yet resolve: it is followed in n too
SPARE = 2                 # modes followed through the resolutions beyond nev (one may turn out spurious)
LOST_LEVELS = 2           # tries, each where n is raised, for a candidate that the first resolution holds nothing near
LIMITS = {"stalled": "its error failed to fall by CONVERGING at STALLS successive steps in n: a floor (rounding, an "
                      "ill-conditioned eigenvalue), which raising n does not lower",
          "bound": "its error was still falling where n reached the bound (n_max, or the reach of the default bound)"}
SHIFT_TEST = 1e-3         # the second target of moves_with_target lies this fraction of |sigma| from sigma
FOLLOWS = 0.1             # ... and a value found again farther than this fraction of that from sigma moved with
                          # the target


def walks(setup: Setup, fine: Level, which, segment, options: dict) -> dict:
    """{i: evidence} of the eigenpairs `which` of `fine` that walk into the continuous spectrum: refined at
    GROWTH n and GROWTH^2 n (each from the previous value; the second only where the first came nearer), their
    distance to the segment falls at each step, by WALK in all; evidence: [(n, sigma)] at the three
    resolutions. (An isolated mode moves by its error, a small fraction of its distance to the segment; an image
    of the continuum moves into it as n grows, e.g. 0.0819, 0.0053, 0.0013 at n 400, 600, 900.)"""
    gap = functools.partial(distance_to_continuum, curve=segment)
    walks = {i: [(int(fine.disc.n), fine.sigma[i])] for i in which}
    for _ in range(2):
        if not walks:
            break
        n = int(round(GROWTH * next(iter(walks.values()))[-1][0]))
        found = solve_level(setup, n, offset([w[-1][1] for w in walks.values()]), 1, options).by_target
        for t, (i, walk) in enumerate(list(walks.items())):
            if t not in found or gap(found[t]) >= gap(walk[-1][1]):
                del walks[i]
            else:
                walk.append((n, found[t]))
    return {i: walk for i, walk in walks.items() if gap(walk[-1][1]) <= WALK * gap(walk[0][1])}


def moves_with_target(setup: Setup, fine: Level, which, options: dict) -> dict:
    """{i: evidence} of the eigenpairs `which` of `fine` that are no eigenvalues of the pencil: solved again at the
    same n from a target SHIFT_TEST |sigma| away (opposite to levels.offset), the value found lies farther than
    FOLLOWS times that from sigma; evidence: [(n, sigma), (n, the value found)]. An eigenvalue is found again
    from anywhere near it; inside the crowd of the continuum's images of a dense flow at large k the pencil is
    singular to rounding (sigma_min(A - zB) / ||A|| < 1e-16 up to Im z 0.08 at Re z -2.3, n 400) and the
    shift-and-invert returns a value near whatever target it is given (h 8.5, nubar 0.4, k 1: -2.2354 + 0.0421i,
    found 5e-5 to 8e-4 from each of 8 targets up to 0.03 away; its error, the offset of levels.offset, stalls at
    ~2.5e-4 in n). A target that converges to nothing is no evidence: that eigenpair is not returned."""
    if not which:
        return {}
    n = int(fine.disc.n)
    shifts = [-SHIFT_TEST * max(abs(fine.sigma[i]), 1e-2) * (1 + 1j) / math.sqrt(2) for i in which]
    found = solve_level(setup, n, [fine.sigma[i] + d for i, d in zip(which, shifts)], 1, options).by_target
    return {i: [(n, fine.sigma[i]), (n, found[t])] for t, (i, d) in enumerate(zip(which, shifts))
            if t in found and abs(found[t] - fine.sigma[i]) > FOLLOWS * abs(d)}


def suspects(fine: Level, kinds, kept, nev: int, segment, history, exclude) -> list:
    """The spurious eigenpairs of `fine` right of the nev-th kept mode (of all, where fewer are kept), and those
    that their error does not yet isolate from the segment (kind continuum with an error), whose error is below
    SUSPECT times their distance to the continuum and has not stalled (not in `exclude`), rightmost first,
    nev + SPARE at most: perhaps modes that n does not yet resolve (the rightmost of h 21, nubar 0.35, k 0.1585
    disagree in eigenfunction between n 267 and 400 and are physical at n 4557), followed in n like unresolved
    ones."""
    floor = fine.sigma[kept[nev - 1]].real if len(kept) >= nev else -math.inf
    out = [i for i, (kind, error) in enumerate(kinds) if kind in ("spurious", "continuum") and i not in exclude
           and fine.sigma[i].real > floor and math.isfinite(error)
           and error < SUSPECT * distance_to_continuum(fine.sigma[i], segment)
           and stalls(fine.sigma[i], error, history) < STALLS]
    return sorted(out, key=lambda i: -fine.sigma[i].real)[:nev + SPARE]


def lost(fine: Level, candidates, right: float, segment, nev: int) -> list:
    """[(candidate, levels left)]: the candidates (the highest scout's and the near points) right of `right` (the
    nev-th reported mode: a candidate right of it would take a place) whose nearest eigenvalue at this resolution
    lies WALK times nearer the continuum than they do (their refinement fell into it: the resolution holds no
    eigenvalue near them), rightmost first, nev + SPARE at most."""
    gap = functools.partial(distance_to_continuum, curve=segment)
    out = [c for c in candidates if c.real > right and fine.sigma
           and gap(fine.sigma[nearest(fine.sigma, c)]) < WALK * gap(c)]
    return [(c, LOST_LEVELS) for c in sorted(out, key=lambda c: -c.real)[:nev + SPARE]]


def located(setup: Setup, lost, n: int, below: int, segment, options: dict) -> tuple:
    """(found, partners, still lost): the lost candidates solved at n; one whose eigenvalue lies within its distance
    to the continuum of it and no nearer the continuum than WALK times that is found (a Level at n, and its
    partners: the eigenpairs at `below` nearest them, for the error); the others keep one level fewer."""
    gap = functools.partial(distance_to_continuum, curve=segment)
    level = solve_level(setup, n, [c for c, _ in lost], 1, options)
    located = {t: s for t, s in level.by_target.items()
               if abs(s - lost[t][0]) <= gap(lost[t][0]) and gap(s) >= WALK * gap(lost[t][0])}
    found = subset(level, [i for i, s in enumerate(level.sigma) if known(s, located.values())])
    partners = solve_level(setup, below, offset(found.sigma), 1, options) if found.sigma else None
    return found if found.sigma else [], partners, [(c, left - 1) for t, (c, left) in enumerate(lost)
                                                   if t not in located and left > 1]


def grown(probe: Level, fine: Level, suspects, kinds, segment, sigma_tol, sigma_floor, history) -> dict:
    """Each suspect i of `fine` against its counterpart in the probe at the raised n: True where it does not walk
    into the continuum (its distance to the segment falling by WALK in this one step, as an image of the
    continuum's does: h 12.8, nubar 0.2288, k 0.625, -0.29955 + 0.05534i at n 300, -0.30054 + 0.03976i at 450) and
    the two now agree in eigenfunction (a mode, even one that its error does not yet isolate from the segment: h 21,
    nubar 0.35, k 0.1585 on the settled map, -0.7595 + 0.1238i at n 400, -0.7480 + 0.1100i at 600, error 0.018
    against a distance 0.110, physical at n 3038) or its error has not stalled at STALLS successive steps."""
    if not (probe.sigma and suspects):
        return {i: False for i in suspects}
    judged = classify(probe, subset(fine, suspects), segment, sigma_tol, sigma_floor)
    out = {}
    for i in suspects:
        j = nearest(probe.sigma, fine.sigma[i])
        kind, error = judged[j]
        walking = _walks_in_one_step(fine.sigma[i], probe.sigma[j], segment)
        out[i] = not walking and (kind in ("physical", "unresolved") or kind == "continuum" and math.isfinite(error)
                                  or kind == "spurious" and (
            error <= CONVERGING * kinds[i][1] or stalls(fine.sigma[i], kinds[i][1], history) + 1 < STALLS))
    return out


def probed(probe: Level, fine: Level, pending, kinds, segment, sigma_tol, sigma_floor) -> dict:
    """Each pending mode i of `fine` against its counterpart in the probe at the raised n: 'spurious' (the
    two resolutions disagree, as classify judges, or the counterpart lies on the segment or walks into it as in
    grown), 'improved' (moved by at most CONVERGING times its error: raising pays) or 'stalled'. A counterpart
    whose error no longer isolates it from the segment, but which does not walk into it, has stalled (its error
    rose, as it can once before the asymptotic rate), as grown follows such a one; it is not dropped."""
    if not probe.sigma:
        return {i: "spurious" for i in pending}
    judged = classify(probe, subset(fine, pending), segment, sigma_tol, sigma_floor)
    out = {}
    for i in pending:
        j = nearest(probe.sigma, fine.sigma[i])
        kind, error = judged[j]
        walking = _walks_in_one_step(fine.sigma[i], probe.sigma[j], segment)
        out[i] = ("spurious" if kind == "spurious" or kind == "continuum" and (walking or not math.isfinite(error))
                  else "improved" if error <= CONVERGING * kinds[i][1] else "stalled")
    return out


def _walks_in_one_step(before: complex, after: complex, segment) -> bool:
    """Whether the distance to the segment fell by WALK from `before` (at n) to `after` (at the raised n), as an
    image of the continuum's does in one step (grown, probed)."""
    return distance_to_continuum(after, segment) <= WALK * distance_to_continuum(before, segment)


def bound(settings: Settings, fine: Level, pending, kinds, history) -> int:
    """settings.top, or settings.reach where there are pending modes and each one's error, falling at its rate of
    the last step (history), meets its target sigma_tol max(|sigma|, sigma_floor) within REACH_LEVELS steps."""
    if not (pending and history) or settings.reach == settings.top:
        return settings.top
    for i in pending:
        error = kinds[i][1]
        rate = min(history[-1], key=lambda p: abs(p[0] - fine.sigma[i]))[1] / error
        target = settings.sigma_tol * max(abs(fine.sigma[i]), settings.sigma_floor)
        if not (math.isfinite(rate) and rate >= 1 / CONVERGING and error / rate ** REACH_LEVELS <= target):
            return settings.top
    return settings.reach


def given_up(sigma: complex, error: float, history, n: int, stalled: int = 0) -> bool:
    """Whether the pending mode at sigma is followed no further: its error stalled at STALLS successive steps
    (`stalled` more: the probe's), at n >= STALLED_FROM."""
    return n >= STALLED_FROM and stalls(sigma, error, history) + stalled >= STALLS


def stalls(sigma: complex, error: float, history) -> int:
    """At how many successive steps in n, the last included, the error of the mode at sigma failed to fall by
    CONVERGING (history: [(sigma, error)] at each lower resolution, lowest first; 0 where there is none)."""
    count = 0
    for level in reversed(history):
        before = min(level, key=lambda p: abs(p[0] - sigma))[1]
        if error <= CONVERGING * before:
            break
        count, error = count + 1, before
    return count


def steps(sigma: complex, error: float, history, levels) -> list:
    """[(n, error)] of the mode at sigma at each resolution it was followed through (history at levels[:-1]), its
    error at the last; lowest n first. Followed back from sigma: each lower level's value lies within the error
    of the one above it (twice, for the offset targets); the chain stops where no entry does."""
    out, value = [(levels[-1], error)], sigma
    for n, level in zip(reversed(levels[:-1]), reversed(history)):
        before, below = min(level, key=lambda p: abs(p[0] - value), default=(value, math.inf))
        if not (math.isfinite(below) and abs(before - value) <= 2 * error):
            break
        out.insert(0, (n, below))
        value, error = before, below
    return out


def limit(sigma: complex, kind_error, history, stalled_at_probe: bool) -> str:
    """Why a reported mode is unresolved (a key of LIMITS; '' where it is not): 'stalled' where its error failed
    to fall by CONVERGING at STALLS successive steps, the probe at the raised n counted (stalled_at_probe),
    'bound' otherwise."""
    kind, error = kind_error
    if kind != "unresolved":
        return ""
    return "stalled" if stalls(sigma, error, history) + stalled_at_probe >= STALLS else "bound"
