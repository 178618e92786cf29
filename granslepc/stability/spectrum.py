"""The rightmost isolated modes of a stability problem, each with its error and kind (paper section 4.2).

The dilute far field gives a continuous spectrum: the real segment [sigma_c, 0] of
:meth:`StabilityProblem.continuum`, imaged by any discretization as a crowd of nearly real eigenvalues that
accumulates at 0. A shift-and-invert aimed at the real axis near 0 drowns in it, so :func:`compute`
works in three steps:

1. scout: every eigenvalue of two small dense discretizations (FD of order SCOUT_ORDER on the grid of the
   refinement, and mdcheb, at SCOUT_N points, QZ); those off the continuum segment, rightmost first, are the
   candidates (or the caller's `near` points,
   e.g. the previous solution of a sweep, or one explicit `target`); the scout is raised by GROWTH (up to
   SCOUT_LEVELS resolutions) while its new candidates change the reported modes;
2. refine: SLEPc shift-and-invert at each candidate (a complex target: the isolated mode is nearer than any
   point of the segment) at n and at n / GROWTH; error = |sigma(n) - sigma(n / GROWTH)|;
3. resolve: while a kept mode's eigenfunction is consistent between the two resolutions (correlation >=
   EIGENFUNCTION_MATCH) but its error is above sigma_tol max(|sigma|, sigma_floor), n grows by GROWTH, up to
   n_max (sigma_floor: a scale below which the error is absolute, e.g. near a stationary marginal mode).
   The modes above target are solved first at the raised n (a probe): one the probe finds spurious is
   dropped and the kept modes are chosen again; the other kept modes are solved at the raised n too unless
   every pending mode's error has now failed to fall by CONVERGING at STALLS successive steps at n >=
   refinement.STALLED_FROM (an error can rise once before the asymptotic rate: 1.2e-6 at n 600 after less at
   400, then 7e-8 at 900; or stall twice below n 900 and converge later), when the level stays. Spurious
   candidates right of the kept modes whose error is below their distance to the continuum (refinement.suspects:
   a dense flow's modes that n does not yet resolve) are probed at the raised n with them,
   and followed while they neither stall twice nor walk into the continuum (refinement.grown). A candidate (a near
   point, or the highest scout's: scout.further) right of the nev-th reported mode (anywhere while fewer are
   reported) that the first n holds no eigenvalue near (refinement.lost: its refinement fell into the continuum;
   h 30, nubar 0.24683, k 0.059; h 21, nubar 0.40, k 0.01) is solved again where n is raised
   (refinement.LOST_LEVELS tries) and, found, followed with its counterpart one level lower (refinement.located).
   With the default bound, n passes n_max (to Settings.reach) where the pending modes' errors predict the target
   within refinement.REACH_LEVELS steps (refinement.bound: long waves at thick dense flows).

Kinds: physical (error within target, whatever n it needed), unresolved (consistent eigenfunction, error above
target at n_max; Mode.limit says why, refinement.LIMITS: its error stalled, or n reached the bound; Mode.steps,
the error at each n, is the evidence), spurious (the two resolutions disagree, or the value moves with the target:
no eigenvalue, refinement.moves_with_target, tested for the unresolved modes of the first level, those that stall
and those left unresolved), continuum (on the segment, a motionless density perturbation, or an image of the
segment that walks into it as n grows: Mode.evidence holds the walk).
For kx = 0 the spectrum is symmetric under complex conjugation (the mirror y -> -y): each conjugate pair is
reported once, with Im sigma >= 0. For oblique modes (kx != 0) it is not, every eigenvalue is reported, and the
continuous spectrum is the curve sigma_loc(z) - i kx u0(z) (problem.StabilityProblem.continuum_curve).

:func:`dense` is the other entry point: every eigenvalue of a dense discretization at two resolutions
(confirmation.confirm re-solves the physical modes of a result at one much larger n)."""
from __future__ import annotations

import dataclasses
import math

import numpy as np

from .. import ranges
from ..numerics import discretization, eigensolvers
from ..settings import DEFAULT, GRID, Settings
from . import refinement, scout
from .domain import Setup
from .eigenfunctions import fields_of, moving
from .levels import (GROWTH, Level, classify, coarser, distinct, known, merged, nearest, offset, solve_level,
                     subset)
from .problem import StabilityProblem

KINDS = ("physical", "unresolved", "spurious", "continuum")
FIELD_NAMES = ("nu", "u", "v", "w", "T")


@dataclasses.dataclass
class Mode:
    sigma: complex
    error: float          # |sigma(n) - sigma(n / GROWTH)|
    residual: float       # relative residual of the fine eigenpair
    kind: str             # one of KINDS
    fields: np.ndarray | None  # (5, n) complex: nu^, u^, v^, w^, T^ on the grid, max |velocity| = 1
    n: int = 0            # resolution it was computed at
    evidence: list = dataclasses.field(default_factory=list)  # [(n, sigma), ...] of a continuum image's walk, or
    # of a spurious value's two solves from two targets (refinement.moves_with_target)
    steps: list = dataclasses.field(default_factory=list)     # [(n, error), ...] of a reported mode, lowest n first
    limit: str = ""       # why a reported mode is unresolved: refinement.LIMITS ('' where physical)

    @property
    def physical(self) -> bool:
        return self.kind == "physical"


@dataclasses.dataclass
class Spectrum:
    problem: StabilityProblem
    disc: discretization.Discretization
    modes: list[Mode]        # physical and unresolved modes at the final resolution, rightmost first
    rejected: list[Mode]     # spurious and continuum eigenvalues met on the way (no fields)
    continuum: np.ndarray    # the continuous spectrum as a polyline (problem.StabilityProblem.continuum_curve)
    info: dict
    settings: Settings = DEFAULT   # how it was discretized and resolved (re-solves of its modes use them)

    @property
    def physical(self) -> list[Mode]:
        return [m for m in self.modes if m.physical]

    def summary(self) -> dict:
        """Plain values (JSON): the reported modes, the rejected eigenvalues with their evidence, the solver's info."""
        return {"eigenvalues": [{"re": m.sigma.real, "im": m.sigma.imag, "error": m.error, "kind": m.kind,
                                 "physical": m.physical, "residual": m.residual, "n": m.n, "limit": m.limit,
                                 "steps": [[n, e] for n, e in m.steps]} for m in self.modes],
                "rejected": [{"re": m.sigma.real, "im": m.sigma.imag, "error": m.error, "kind": m.kind, "n": m.n,
                              "evidence": [[n, s.real, s.imag] for n, s in m.evidence]} for m in self.rejected],
                **self.info}


def compute(problem: StabilityProblem, nev: int = 4, settings: Settings = DEFAULT, *, near=None,
            target: complex | None = None, rescout: bool = False, comm=None, scalar: str | None = None,
            walk_spurious: bool = True) -> Spectrum:
    """The `nev` rightmost isolated modes (see the module docstring), whatever the sign of Re sigma, discretized
    and resolved as `settings` says.

    near: points to refine instead of the scout's candidates (continuation); rescout: with near, the scout's
    candidates right of every near point are refined too (a branch that overtakes the continued ones, e.g.
    along a dispersion relation, is not missed); target: one point, the `nev`
    eigenvalues nearest it (no scout); settings.n: first resolution, raised by GROWTH up to settings.top until
    every kept mode's error is below sigma_tol max(|sigma|, sigma_floor); settings.grid: the map s -> z of every
    resolution and of the scout (GRIDS, Setup.mapping; not used by 'mdcheb', whose subdomains follow the free
    surface); walk_spurious: False leaves spurious candidates right of the modes unwalked (_walks: only their
    kind changes; for callers of the modes).
    """
    ranges.number("nev", nev, ranges.RANGES["nev"])
    method, order, grid, scout_n = settings.method, settings.order, settings.grid, settings.scout_n
    n, n_max, sigma_tol, sigma_floor = settings.n, settings.top, settings.sigma_tol, settings.sigma_floor
    target = None if target is None else ranges.eigenvalue("target", target)
    near = [] if near is None or target is not None else [ranges.eigenvalue("near", s)
                                                  for s in np.atleast_1d(near)]
    setup = Setup.of(problem, method, order, settings.z_max, settings.z_h, grid)
    segment = problem.continuum_curve(setup.z_max)
    options = {"scalar": scalar, "comm": comm, "direct_solver": settings.direct_solver}
    cache = {}   # the scouts' eigenvalues by n
    count, tolerance = 2 * nev + scout.SCOUT_EXTRA, (sigma_tol, sigma_floor)
    scouted = []   # the scout's candidates
    if target is not None:
        targets, per_target, source = [complex(target)], nev, "target"
    elif near:
        targets, per_target, source = list(near), 1, "near"
        if rescout:
            right = max(t.real for t in targets)
            scouted = scout.candidates(setup, segment, count, n=scout_n, right_of=right, cache=cache)
            targets += [c for c in scouted if not known(c, targets, scout.RESCOUT_SAME)]
            source = "near+scout"
    else:
        scouted = scout.candidates(setup, segment, count, n=scout_n, isolated=nev, cache=cache)
        targets, per_target, source = list(scouted), 1, "scout"
    rejected = []
    fine = solve_level(setup, n, targets, per_target, options)
    coarse = solve_level(setup, coarser(n), offset(fine.sigma), 1, options)
    scouts = [scout_n] if "scout" in source else []
    if "scout" in source:   # the scout raised (with near: the rescout)
        fine, coarse, scouts, targets, scouted = scout.further(setup, segment, fine, coarse, targets, scouted, nev,
                                                               scout_n, tolerance, cache, options)
    kinds = classify(fine, coarse, segment, sigma_tol, sigma_floor)
    reported = scout.reported(fine, coarse, segment, nev, tolerance)
    right = max((s.real for s in reported), default=-math.inf)
    place = reported[-1].real if len(reported) == nev else -math.inf   # a candidate right of it takes a place
    walked = refinement.walks(setup, fine, [i for i, (kind, _) in enumerate(kinds) if fine.sigma[i].real > right and (
        kind == "unresolved" or walk_spurious and kind == "spurious")], segment, options)   # would lead the report
    lost = refinement.lost(fine, near + scouted, place, segment, nev)
    levels, history, demoted = [n], [], set()   # history: [(sigma, error)] of the followed ones at each lower level
    stalled = set()   # pending modes whose error failed to fall at the probe where the resolution stopped
    shifted, tested = {}, set()   # this level's eigenpairs that moved with the target, and those tested
    while True:
        kinds = classify(fine, coarse, segment, sigma_tol, sigma_floor)
        for i in demoted:   # a probe at the raised n (or the shift test) found these spurious
            kinds[i] = ("spurious", kinds[i][1])
        for i in walked:
            kinds[i] = ("continuum", kinds[i][1])
        kept = distinct(fine, kinds, sorted((i for i, (kind, _) in enumerate(kinds) if kind in (
            "physical", "unresolved")), key=lambda i: -fine.sigma[i].real))[:nev + refinement.SPARE]
        pending = [i for i in kept[:nev] if kinds[i][0] == "unresolved"
                   and not refinement.given_up(fine.sigma[i], kinds[i][1], history, n)]
        shaky = [i for i in kept[:nev] if kinds[i][0] == "unresolved" and i not in tested and (
            len(levels) == 1 or refinement.stalls(fine.sigma[i], kinds[i][1], history))]   # first level, or stalled
        tested |= set(shaky)
        moved = refinement.moves_with_target(setup, fine, shaky, options)
        if moved:   # no eigenvalues: the kept modes chosen again at this level without them
            shifted.update(moved)
            demoted |= set(moved)
            continue
        suspects = refinement.suspects(fine, kinds, kept[:nev], nev, segment, history, demoted | set(walked))
        bound = refinement.bound(settings, fine, pending, kinds, history)
        if not (pending or suspects or lost) or round(GROWTH * n) > bound:
            break
        raised = int(round(GROWTH * n))
        probe = solve_level(setup, raised, offset([fine.sigma[i] for i in pending + suspects]), 1, options)
        verdicts = refinement.probed(probe, fine, pending, kinds, segment, sigma_tol, sigma_floor)
        if "spurious" in verdicts.values():
            demoted |= {i for i, v in verdicts.items() if v == "spurious"}
            continue   # the kept modes chosen again at this level without them
        found, partners, lost = refinement.located(setup, lost, raised, n, segment, options) if lost else ([], None, [])
        grown = refinement.grown(probe, fine, suspects, kinds, segment, sigma_tol, sigma_floor, history)
        if not any(v == "improved" or not refinement.given_up(fine.sigma[i], kinds[i][1], history, raised, 1)
                   for i, v in verdicts.items()) and not any(grown.values()) and not found and not lost:
            stalled = {i for i, v in verdicts.items() if v == "stalled"}
            break   # neither the pending modes' errors nor the suspects' fall, no lost candidate has a try left
        followed = kept + [i for i in suspects if grown[i]]
        demoted = set()
        history.append([(fine.sigma[i], kinds[i][1]) for i in followed] + [(s, math.inf) for s in
                                                                             (found.sigma if found else ())])
        rejected += _rejected(fine, kinds, n, {**walked, **shifted})
        walked, shifted, tested = {}, {}, set()
        n = raised
        rest = [fine.sigma[i] for i in kept if i not in pending]
        coarse = subset(fine, followed)
        probe = subset(probe, [j for j, s in enumerate(probe.sigma) if not any(
            nearest(probe.sigma, fine.sigma[i]) == j for i in suspects if not grown[i])])
        fine = merged(probe, solve_level(setup, n, offset(rest), 1, options))
        if found:
            fine, coarse = merged(fine, found), merged(coarse, partners)
        levels.append(n)
    moved = refinement.moves_with_target(setup, fine, [i for i in kept if kinds[i][0] == "unresolved"
                                                      and i not in tested], options)
    for i in moved:
        kinds[i] = ("spurious", kinds[i][1])
    shifted.update(moved)
    kept = [i for i in kept if i not in moved]
    last, checked = {}, set()   # the unresolved modes that walk into the continuum, until none takes a reported place
    while unchecked := [i for i in [j for j in kept if j not in last][:nev] if kinds[i][0] == "unresolved"
                        and i not in checked]:
        checked |= set(unchecked)
        last.update(refinement.walks(setup, fine, unchecked, segment, options))
    for i in last:
        kinds[i] = ("continuum", kinds[i][1])
    walked.update(last)
    modes = [_mode(fine, i, kinds[i], n, steps=refinement.steps(fine.sigma[i], kinds[i][1], history, levels),
                   limit=refinement.limit(fine.sigma[i], kinds[i], history, i in stalled))
             for i in kept if i not in last][:nev]
    rejected += _rejected(fine, kinds, n, {**walked, **shifted})
    reports = fine.reports
    info = {"solver": reports[0]["solver"] if reports else "none", "source": source, "targets": len(targets),
            "requested": sum(r["requested"] for r in reports), "converged": sum(r["converged"] for r in reports),
            "all_converged": all(r["all_converged"] for r in reports), "sigma_floor": sigma_floor,
            "iterations_max": max((r.get("iterations", 0) for r in reports), default=0),
            "n": n, "n_coarse": int(coarse.disc.n), "n_levels": levels, "n_max": n_max,
            "n_reach": settings.reach, "sigma_tol": sigma_tol,
            "method": method, "order": order if method == "fd" else -1, "z_max": setup.z_max, "z_h": setup.z_h,
            "grid": grid, "nev": nev, "continuum": [float(segment.real.min()), float(segment.real.max())],
            "continuum_imag": [float(segment.imag.min()), float(segment.imag.max())], "kx": problem.kx,
            "found": len(modes), "resolved": sum(m.physical for m in modes), "scout_n": scouts,
            "walks": sum(m.kind == "continuum" and bool(m.evidence) for m in rejected),
            "moved": sum(m.kind == "spurious" and bool(m.evidence) for m in rejected)}
    info.update({key: reports[0][key] for key in ("ncv", "max_it", "tolerance", "ranks", "real_equivalent_form")
                 if reports and key in reports[0]})
    if reports and "memory" in reports[-1]:
        info["memory"] = reports[-1]["memory"]   # the last solve at the final n: the peak so far
    if target is not None:
        info["target"] = [complex(target).real, complex(target).imag]
    return Spectrum(problem, fine.disc, modes, rejected, segment, info, settings)


def _rejected(level: Level, kinds, n: int, walked: dict) -> list[Mode]:
    return [_mode(level, i, kind, n, fields=False, evidence=walked.get(i, [])) for i, kind in enumerate(kinds)
            if kind[0] in ("spurious", "continuum")]


def _mode(level: Level, i: int, kind_error, n: int, fields: bool = True, evidence=(), steps=(), limit="") -> Mode:
    kind, error = kind_error
    return Mode(level.sigma[i], error, level.residual[i], kind, level.fields[i] if fields else None, n,
                list(evidence), list(steps), limit)


def dense(problem: StabilityProblem, method: str = "cheb", n: int = 120, order: int = 8,
          z_max: float | None = None, z_h: float | None = None, match: float = 0.1, grid: str = GRID) -> list[Mode]:
    """Every finite eigenvalue of a dense discretization at n (QZ), each compared with the nearest one at
    n / GROWTH: kind physical where they agree to `match` |sigma| with a consistent eigenfunction (a loose
    criterion: this entry point gives the picture of the whole spectrum, not converged digits), continuum on
    the segment, spurious otherwise. Rightmost first."""
    ranges.resolution(method, n, order)
    setup = Setup.of(problem, method, order, z_max, z_h, grid)
    segment = problem.continuum_curve(setup.z_max)
    levels = []
    for size in (n, coarser(n)):
        disc, A, B, col_scale = setup.matrices(size)
        pairs = eigensolvers.solve_dense(A, B)
        levels.append(Level(disc, list(pairs.values), [fields_of(problem, v, col_scale) for v in pairs.vectors.T],
                             list(pairs.residuals), [moving(v) for v in pairs.vectors.T], [pairs.info]))
    modes = [_mode(levels[0], i, kind, n) for i, kind in enumerate(classify(levels[0], levels[1], segment, match))]
    return sorted(modes, key=lambda m: -m.sigma.real)
