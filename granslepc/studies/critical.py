"""Marginal stability along a flow thickness (paper section 5.1, figures 4, 6, 11 and 12).

At thickness h the steady flows form a line nubar -> (theta, nu0(0)) of the (h, nubar) plane. Along it,
G(nubar) = max_k Re sigma of the rightmost physical mode (dispersion.most_dangerous) is scanned on
`n_scan` mean densities spanning the steady-flow domain at h (from the guess table, clipped to the caller's
window), and every sign change of G is refined by Brent's method in nubar to NUBAR_TOL. Each scanned flow is
solved from the guess table on the rank that computes its relation; each evaluation of the root finder is
continued from the nearest one already done: the inverse map from its (theta, nu0(0)), slip velocity and
Jacobian. Scanned flows get their whole dispersion relation over K_H_GRID / h (scouted afresh, so that a
mode born between two flows is not missed); the root finder's flows get bounded searches in log k within
K_WINDOW of the k of the nearest point on either side among the scanned flows and the root finder's own
evaluations of that sign change (the larger maximum counts). Where both searches end on their bounds, the flow
is rated at the k of the nearest point on either side whose maximum lies at an end of the k range (the stable
side of a dilute margin, whose maximum lies at the long-wave end: one spectrum continued from it, where a whole
relation cost ~270 solves and ~30 scouts) if Re sigma there is at least what the searches reached on their
bounds, and by its whole relation otherwise (the maximum then lies beyond a search's window but not at the
end: at h 16 near the dilute margin 0.0604 the searches from k 0.18 rose to their bound at k 0.12 while the
long-wave end, k 0.0125, was stable) or where there is no such point. No
result depends on the order in which the sign changes are settled or on the ranks.
Only physical modes count: a flow where none is found has no G (a scanned one is left out of the sign changes;
where the root finder meets one, the crossing is recorded among the jumps with the reason, not as a marginal
point). Under MPI the scanned relations and the sign changes (each
independent of the others) are dealt over the ranks, each rank solving alone (along_thickness).

:func:`follow` continues one marginal point along a list of thicknesses instead (a secant in nubar per h,
each growth rate a climb in k from the nearest evaluation): the whole marginal curve in minutes.
"""
from __future__ import annotations

import dataclasses
import logging
import math

import numpy as np
from scipy.optimize import brentq

from .. import parallel
from ..errors import InputError
from ..flows import inverse
from ..flows import guesses
from ..flows.baseflow import BaseFlow, NoSteadyFlow
from ..numerics import petsc
from ..physics.model import Material
from ..settings import DEFAULT, Settings
from . import dispersion
from .dispersion import Problem
from . import jump
from .margin import Margin, same_mode

log = logging.getLogger(__name__)

K_H_GRID = np.geomspace(0.2, 8.0, 9)   # k h of the fresh dispersion relations (lambda / h from 0.8 to 31)
K_H_SCOUT = 2.5                        # ... scouted at the grid k nearest this k h (the paper: lambda_c ~ 2.5 h)
K_WINDOW = 0.35                        # half-width in log k of the continued k-maximisation
K_SCAN_TOL = 1e-2                      # its accuracy in log k while scanning and root finding (the growth
                                       # rate at the maximum is second-order in it); k_c is polished to K_RTOL
NUBAR_TOL = 1e-5                       # absolute accuracy of a marginal nubar
N_SCAN = 8
NUBAR_WINDOW = (0.0, 0.4)              # the paper's figure 4
JUMP = 1e-3                            # |G| beside a "root" above this: G jumps there (a mode lost), no crossing
REPRODUCE_STEP = 1e-3                  # a margin is checked by fresh spectra at nubar_c -+ this, k_c (reproduced)
DOMAIN_BAND = 1.25                     # table flows within this factor of h bound the scanned nubar range
INSET = 0.01                           # the scan's ends inset by this fraction of the nubar range (the lower
                                       # end comes from an interpolated table)


@dataclasses.dataclass
class Point:
    """One flow of the line: its growth rate max_k Re sigma at k, the rightmost modes there."""

    nubar: float
    flow: BaseFlow
    jacobian: object
    k: float
    sigma: complex
    kind: str
    at_edge: bool
    modes: list

    @property
    def growth(self) -> float:
        return self.sigma.real


@dataclasses.dataclass
class Critical:
    h: float
    points: list            # every evaluated Point, in nubar order
    marginal: list          # every Margin, in the order found
    verdict: str            # marginal | stable | unstable | jump | no steady flow | no physical mode
    domain: tuple           # (nubar_min, nubar_max) scanned
    skipped: list           # scanned nubar where the inverse map found no steady flow
    jumps: list             # sign changes where G jumps (the rightmost mode changes branch): no marginal point

    @property
    def unrated(self) -> list:
        """The evaluated nubar where no physical mode gives G (left out of the sign changes: a margin beside them
        may be missed)."""
        return [p.nubar for p in self.points if not math.isfinite(p.growth)]

    def flow_at(self, nubar):
        """The flow of the evaluated point at nubar."""
        return next(p.flow for p in self.points if p.nubar == nubar)

    def summary(self) -> dict:
        return {"h": self.h, "verdict": self.verdict, "marginal": [m.summary() for m in self.marginal],
                "domain": list(self.domain),
                "skipped": self.skipped, "jumps": self.jumps, "unrated": self.unrated,
                "scan": [{"nubar": p.nubar, "theta_deg": p.flow.theta_deg, "nu_wall": p.flow.nu_wall, "k": p.k,
                          "re": p.sigma.real, "im": abs(p.sigma.imag), "kind": p.kind, "at_edge": p.at_edge}
                         for p in self.points]}


def domain(material: Material, h: float, window=NUBAR_WINDOW) -> tuple:
    """(nubar_min, nubar_max) scanned at thickness h: from the thinnest flow of thickness h on the guess table
    (guesses.thinnest, with the table's flows within a factor DOMAIN_BAND of h) to the top of `window`. The table
    is too coarse to bound the dense side (thick dense flows occupy a sliver of angle, docs/inverse-map.md):
    scanned flows beyond the true domain are skipped when the inverse map finds none. NoSteadyFlow where the
    table has no flow near h."""
    thinnest = guesses.thinnest(material, h, DOMAIN_BAND)
    lo = max(thinnest, window[0])
    if lo >= window[1]:
        raise NoSteadyFlow(f"the steady flows of thickness h = {h} (nubar from {thinnest:.4g}) lie above the "
                           f"window nubar {window}")
    return lo, float(window[1])


def relation(flow, problem, nev, settings, comm, **options):
    """The whole dispersion relation over K_H_GRID / h, scouted at k h = K_H_SCOUT and continued from there
    both ways (each k rescouted right of the continued modes); options: of dispersion.compute."""
    return dispersion.compute(flow, K_H_GRID / flow.h, nev=nev, problem=problem, min_kept=1,
                              scout_at=int(np.argmin(np.abs(np.log(K_H_GRID / K_H_SCOUT)))), settings=settings,
                              comm=comm, **options)


def _scan(flow, problem, nev, settings, comm):
    """(k, sigma, kind, at_edge, modes) of max_k Re sigma: the most dangerous mode of relation."""
    d = relation(flow, problem, nev, settings, comm, xatol=K_SCAN_TOL)
    best = d.most_dangerous
    mode = dispersion.leading(d.best_modes)
    sigma = mode.sigma if mode is not None else complex(-math.inf, 0.0)   # no physical mode: no growth rate
    return best["k"], sigma, best["kind"], best["at_edge"], d.best_modes


def _local(flow, start, problem, nev, settings, comm, xatol):
    """(k, sigma, kind, modes, interior) of the maximum of Re sigma over log k within K_WINDOW of start = (k,
    modes), each evaluation continued from the nearest one; interior False where it ends on a bound (no local
    maximum: Re sigma still rises beyond it); None where there is no physical mode."""
    k0, modes0 = start
    bounds = (math.log(k0) - K_WINDOW, math.log(k0) + K_WINDOW)
    log_k, modes = dispersion.maximise(flow, bounds, {math.log(k0): modes0}, problem, nev, xatol, min_kept=1,
                                       settings=settings, comm=comm)
    mode = dispersion.leading(modes)
    if mode is None:
        return None
    return math.exp(log_k), mode.sigma, mode.kind, modes, min(log_k - bounds[0], bounds[1] - log_k) > 10 * xatol


def _edge(flow, start, problem, nev, settings, comm):
    """(k, sigma, kind, modes) of the leading physical mode at the k of start = (k, modes), a neighbour's maximum
    at an end of the k range, continued from its modes (one spectrum); None where there is none."""
    k, modes = start
    modes = dispersion.continued(flow, k, modes, problem, nev, min_kept=1, settings=settings, comm=comm)
    mode = dispersion.leading(modes)
    return None if mode is None else (k, mode.sigma, mode.kind, modes)


def reproduced(material, h, nubar, flow, k, sigma, problem, nev, settings, comm) -> tuple:
    """(growth below, growth above): Re sigma of the physical mode nearest sigma (margin.same_mode) in fresh
    scouted spectra (dispersion.modes_at, no continuation) at k of the flows nubar -+ REPRODUCE_STEP (continued
    from the margin's flow); NaN where there is no such mode or flow. A margin counts
    only where the two have opposite signs: the mode finder alone reproduces the crossing of the same mode."""
    out = []
    for side in (nubar - REPRODUCE_STEP, nubar + REPRODUCE_STEP):
        try:
            near_flow, _ = inverse.continued(material, h, side, flow)
        except NoSteadyFlow:
            out.append(math.nan)
            continue
        modes = [m for m in dispersion.modes_at(near_flow, k, problem, nev, settings=settings, comm=comm)
                 if m.physical]
        same = min(modes, key=lambda m: abs(m.sigma - sigma), default=None)
        out.append(same.sigma.real if same is not None and same_mode(same.sigma, sigma) else math.nan)
    return tuple(out)


def crossing(growths) -> bool:
    below, above = growths
    return bool(below * above < 0)   # False for NaN


def _starts(points, nubar) -> list:
    """The points whose most dangerous k starts the local k-maximisations at nubar: the nearest one on either
    side that is not at the end of the k range (one only where both hold the same k to K_WINDOW / 4: across
    a root the maximum over k can lie on a different branch on each side, e.g. at h 9 near nubar 0.27 a
    short-wave stable branch at k 0.38 above and the unstable one at k 0.24 below)."""
    inner = [p for p in points if not p.at_edge]
    below = max((p for p in inner if p.nubar <= nubar), key=lambda p: p.nubar, default=None)
    above = min((p for p in inner if p.nubar > nubar), key=lambda p: p.nubar, default=None)
    starts = sorted((p for p in (below, above) if p is not None), key=lambda p: abs(p.nubar - nubar))
    if len(starts) == 2 and abs(math.log(starts[0].k / starts[1].k)) <= K_WINDOW / 4:
        starts = starts[:1]
    return starts


def _edges(points, nubar) -> list:
    """The nearest point on either side of nubar where that point's maximum lies at an end of the k range (the
    stable side of a dilute margin, whose maximum lies at the long-wave end), nearest first."""
    below = max((p for p in points if p.nubar <= nubar), key=lambda p: p.nubar, default=None)
    above = min((p for p in points if p.nubar > nubar), key=lambda p: p.nubar, default=None)
    return sorted((p for p in (below, above) if p is not None and p.at_edge), key=lambda p: abs(p.nubar - nubar))


def _cost(a: Point, b: Point) -> float:
    """The estimated cost of settling the sign change of G between a and b: (n / 1000)^1.5 (a banded LU and its
    solves) at the largest resolution their modes needed, where the root finder's evaluations start."""
    return (max([m.n for m in a.modes + b.modes], default=0) / 1000) ** 1.5


def _logged(h: float, point: Point) -> None:
    if not math.isfinite(point.growth):
        log.warning("h = %g, nubar = %.6f: no physical mode at any k (G unknown: left out of the sign changes)", h,
                    point.nubar)
        return
    log.info("h = %g, nubar = %.6f: max_k Re sigma = %.6g at k = %.5g (Im %.4g)%s", h, point.nubar,
             point.sigma.real, point.k, abs(point.sigma.imag), " at the end of the k range" if point.at_edge else "")


def _dealing(comm) -> tuple:
    """(the mpi4py communicator over which along_thickness deals its scanned flows and its roots, the PETSc
    communicator of each rank's own solves: its serial LU): (None, comm) for one rank or none."""
    if comm is None or comm.getSize() == 1:
        return None, comm
    return comm.tompi4py(), petsc.loaded()[0].COMM_SELF


def along_thickness(material: Material, h: float, problem: Problem = Problem(), nev: int = 2,
                    n_scan: int = N_SCAN, window=NUBAR_WINDOW, settings: Settings = DEFAULT, comm=None) -> Critical:
    """Every marginal point of the steady flows of thickness h (module docstring); settings: those of every
    spectrum.compute; comm (PETSc): with P > 1 ranks the scanned flows' relations, then the sign changes of G,
    are handed to whichever rank is free (parallel.handed; the sign changes the costliest first by _cost;
    each rank's solves on COMM_SELF), every rank gets the whole result, the serial one (no evaluation sees another rank's or another
    sign change's); else every solve's."""
    if not (isinstance(n_scan, int) and n_scan >= 2):
        raise InputError(f"n_scan must be an integer >= 2, got {n_scan!r}")
    inverse.check_target(h, 0.5 * (window[0] + window[1]), material)
    try:
        lo, hi = domain(material, h, window)
    except NoSteadyFlow:
        return Critical(h, [], [], "no steady flow", (math.nan, math.nan), [], [])
    dealt, own = _dealing(comm)

    def evaluate(nubar, pool):
        """The Point at nubar by a local k-maximisation from the nearest points of `pool` (the scanned flows and
        this sign change's own evaluations, which it joins: nothing another sign change or rank computed), its
        flow continued from the nearest one (falling back to the k at the end of the range where a nearest
        point's maximum lies, then to the whole relation)."""
        known = min(pool, key=lambda p: abs(p.nubar - nubar))
        if known.nubar == nubar:   # brentq starts at the scanned ends
            return known
        flow, jacobian = inverse.from_neighbour(material, h, nubar, known.flow, known.jacobian)
        found = [r for r in (_local(flow, (p.k, p.modes), problem, nev, settings, own, K_SCAN_TOL)
                             for p in _starts(pool, nubar)) if r is not None]
        local, at_edge = max((r[:4] for r in found if r[4]), key=lambda r: r[1].real, default=None), False
        if local is None:   # the maximum at the end of the k range where a neighbour's lies, if one's does and
            # Re sigma there is not below what the searches reached on their bounds (else the whole relation)
            ends = [_edge(flow, (p.k, p.modes), problem, nev, settings, own) for p in _edges(pool, nubar)]
            local, at_edge = max((r for r in ends if r is not None), key=lambda r: r[1].real, default=None), True
            reached = max((r[1].real for r in found), default=-math.inf)
            if local is not None and local[1].real < reached:
                log.info("h = %g, nubar = %.6f: Re sigma %.4g at the end of the k range, below the %.4g reached on "
                         "a search's bound: the whole relation", h, nubar, local[1].real, reached)
                local = None
        if local is not None:
            k, sigma, kind, modes = local
            point = Point(nubar, flow, jacobian, k, sigma, kind, at_edge, modes)
        else:
            point = Point(nubar, flow, jacobian, *_scan(flow, problem, nev, settings, own))
        pool.append(point)
        _logged(h, point)
        return point

    def scanned(nubar):
        """The Point of a scanned flow, solved from the guess table (on its rank: the same on any), with its
        whole dispersion relation; None where there is no steady flow."""
        solved = inverse.found(material, h, nubar)
        if solved is None:
            return None
        flow, jacobian = solved
        point = Point(nubar, flow, jacobian, *_scan(flow, problem, nev, settings, own))
        _logged(h, point)
        return point

    def settle(pair):
        """(margin, jump: one of them None, the Points evaluated or polished) of the sign change of G between
        the scanned Points pair = (a, b), from the scanned flows and its own evaluations only (the same on any
        rank, in any order)."""
        a, b = pair
        pool = list(scan)
        try:
            root = brentq(lambda x: _rated(evaluate(x, pool)), a.nubar, b.nubar, xtol=NUBAR_TOL)
        except _Unrated as exc:
            log.warning("h = %g: no marginal point between nubar %.5f and %.5f: %s", h, a.nubar, b.nubar, exc)
            lost = {"nubar": exc.nubar, "below": a.growth, "above": b.growth, "reason": str(exc)}
            return None, lost, pool[len(scan):]
        new = pool[len(scan):]
        p = min((q for q in pool if math.isfinite(q.growth)), key=lambda q: abs(q.nubar - root))
        if abs(p.growth) > JUMP:   # at a smooth zero |G| ~ |G'| NUBAR_TOL at the nearest evaluation
            below = max((q for q in pool if q.nubar <= root), key=lambda q: q.nubar)
            above = min((q for q in pool if q.nubar > root), key=lambda q: q.nubar, default=below)
            end = min((below, above), key=lambda q: abs(q.growth))   # the mode that ends at the jump
            margin = jump.through(material, h, root, end, 1.0 if end is below else -1.0, b.growth > 0, problem,
                                  settings, own)
            if margin is None:
                log.warning("h = %g: G jumps from %.4g to %.4g across nubar = %.5f: the rightmost mode changes "
                            "branch, no marginal point", h, below.growth, above.growth, root)
            lost = None if margin is not None else {"nubar": root, "below": below.growth, "above": above.growth}
            return margin, lost, new
        polished = _local(p.flow, (p.k, p.modes), problem, nev, settings, own, dispersion.K_RTOL)
        if polished is not None and polished[4]:   # a copy: a scanned Point is shared by both adjacent sign changes
            p = dataclasses.replace(p, **dict(zip(("k", "sigma", "kind", "modes"), polished[:4])))
        stable_side = "below" if b.growth > 0 else "above"
        growths = reproduced(material, h, root, p.flow, p.k, p.sigma, problem, nev, settings, own)
        if not (crossing(growths) and (growths[0] < 0) == (stable_side == "below")):
            reason = (f"not reproduced by fresh spectra at k_c = {p.k:.5g}: Re sigma of the mode {growths[0]:.3g} "
                      f"at nubar {root - REPRODUCE_STEP:.5f}, {growths[1]:.3g} at {root + REPRODUCE_STEP:.5f}")
            log.warning("h = %g: no marginal point at nubar %.5f: %s", h, root, reason)
            return None, {"nubar": root, "below": a.growth, "above": b.growth, "reason": reason}, new + [p]
        margin = Margin.of(root, p.flow, p.k, p.sigma, stable_side=stable_side, growth_below=growths[0],
                           growth_above=growths[1])
        return margin, None, new + [p]

    # the scanned flows with their relations, then the sign changes of G, handed to the free ranks (the costliest
    # sign change first)
    inset = INSET * (hi - lo)
    nubars = [float(nubar) for nubar in np.linspace(lo + inset, hi - inset, n_scan)]
    scan = [p for p in parallel.handed(scanned, nubars, dealt) if p is not None]
    skipped = [nubar for nubar in nubars if nubar not in {p.nubar for p in scan}]
    rated = [p for p in scan if math.isfinite(p.growth)]   # a flow without a physical mode has no G
    changes = [(a, b) for a, b in zip(rated, rated[1:]) if (a.growth > 0) != (b.growth > 0)]
    settled = parallel.handed(settle, changes, dealt, costs=[_cost(*pair) for pair in changes])
    marginal = [margin for margin, _, _ in settled if margin is not None]
    jumps = [lost for _, lost, _ in settled if lost is not None]
    merged = {p.nubar: p for p in scan}   # a polished Point replaces its scanned copy
    merged.update((p.nubar, p) for _, _, new in settled for p in new)
    points = sorted(merged.values(), key=lambda p: p.nubar)
    if marginal:
        verdict = "marginal"
    elif jumps:
        verdict = "jump"
    elif not scan:
        verdict = "no steady flow"
    elif not rated:
        verdict = "no physical mode"
    else:
        verdict = "unstable" if rated[0].growth > 0 else "stable"
    return Critical(h, points, marginal, verdict, (lo, hi), skipped, jumps)


def unrated_text(unrated) -> str:
    """'no physical mode at nubar a, b' for a search's unrated flows: nubar values, or (nubar, theta_deg) pairs
    (then each with its inclination)."""
    return "no physical mode at nubar " + ", ".join(
        f"{u[0]:.5g} (theta {u[1]:.4f} deg)" if isinstance(u, (tuple, list)) else f"{u:.5g}" for u in unrated)


class _Unrated(RuntimeError):
    """A flow of the root finder where no physical mode gives G."""

    def __init__(self, nubar):
        super().__init__(f"no physical mode at nubar {nubar:.6g}")
        self.nubar = nubar


def _rated(point: Point) -> float:
    """G at the point, for the root finder (never a non-finite value); _Unrated where there is none."""
    if not math.isfinite(point.growth):
        raise _Unrated(point.nubar)
    return point.growth


