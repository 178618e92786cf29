"""The onset of the instability at a flow thickness: the smallest inclination theta_onset at which a steady flow of
thickness h is unstable, over the mean densities of the steady-flow domain (issue 24, item 3).

The unstable flows of the line nubar -> theta(nubar) at h form intervals bounded by margins
(critical.along_thickness), by jumps of G = max_k Re sigma, or by the ends of the domain; on each such interval the
smallest theta lies at one of its ends or at an interior minimum of theta(nubar). So theta_onset is the smallest
of these candidates, and "stable" where no flow is unstable.

Pruning (the argument that nothing of lower theta is missed): theta(nubar) is sampled first on N_LINE flows (base
flows only, a fraction of one dispersion relation's cost) and the domain is cut at the sampled local maxima of
theta into pieces, each holding at most one valley of theta. The pieces are searched (critical.along_thickness on
the piece, its scan as dense as the full search's over the domain with n_scan flows) in the order of their
smallest theta; a piece whose smallest theta is not below the best onset found so far cannot hold a lower one
(every flow of it is at least as inclined) and is skipped, its smallest theta bounded from below by refining its
valley (minimize_scalar to VALLEY_TOL in nubar) where it lies inside the piece. A cut lies at a local maximum of
theta: the flows a piece's search does not scan (critical's inset at each end) are its most inclined ones, never
the onset of an unstable interval that reaches the cut (the interval goes on into the neighbour, where theta is
lower). What the critical search cannot resolve (an unstable sliver between two scanned flows) the onset cannot
either, nor a dip of theta between two samples of the line (N_LINE sets that resolution): within these, the
result is the full search's.
"""
from __future__ import annotations

import dataclasses
import logging
import math

import numpy as np
from scipy.optimize import minimize_scalar

from ..errors import InputError
from ..flows import inverse
from ..flows.baseflow import NoSteadyFlow
from ..physics.model import Material
from ..settings import DEFAULT, Settings
from . import critical
from .dispersion import Problem
from .margin import STATIONARY

log = logging.getLogger(__name__)

N_LINE = 13             # flows sampling theta(nubar) over the domain before any spectrum
VALLEY_TOL = 1e-4       # nubar accuracy of a valley of theta (a bound for pruning, or an interior onset)
VERDICTS = ("marginal", "interior minimum", "unstable at the end", "jump", "stable", "no physical mode",
            "no steady flow", "unresolved")


@dataclasses.dataclass(frozen=True)
class Onset:
    """theta_onset at thickness h and its flow (nubar, nu_wall) and mode (k_c, Im sigma, kind of MARGIN_KINDS);
    verdict one of VERDICTS: "marginal" (at a margin), "interior minimum" (at a minimum of theta inside an unstable
    interval: growth > 0 there), "unstable at the end" (at an end of the domain or window: growth > 0 there),
    "jump" (at a jump of G that bounds unstable flows), else no onset (theta_deg NaN): "stable", "no physical
    mode" (the searches rated no flow), "no steady flow"; "unresolved": searched flows without a physical mode
    (unrated: (nubar, theta_deg) of each, critical.Critical.unrated) lie at or below the lowest unstable theta found, or
    no unstable flow was found beside them, so the onset is not established (theta_deg, where given, bounds it
    from above; unrated flows above an onset leave it standing). margins: every Margin of the searched pieces; searched
    and skipped: the pieces' (nubar_min, nubar_max), skipped with the smallest theta that ruled them out;
    steady_theta_deg: (min, max) of theta over the N_LINE flows sampled across the domain (clipped to the window:
    the steady flows' inclinations at h, to the sampling; NaN where there are none). Away
    from a margin k_c, sigma and growth (Re sigma) are those of the evaluated flow nearest the onset's nubar."""

    h: float
    theta_deg: float
    nubar: float
    nu_wall: float
    k_c: float
    lambda_c: float
    lambda_c_over_h: float
    sigma_im: float
    kind: str | None
    verdict: str
    growth: float = 0.0
    margins: tuple = ()
    domain: tuple = (math.nan, math.nan)
    searched: tuple = ()
    skipped: tuple = ()
    steady_theta_deg: tuple = (math.nan, math.nan)
    unrated: tuple = ()

    @classmethod
    def none(cls, h, verdict, **extra) -> Onset:
        nan = math.nan
        return cls(h, nan, nan, nan, nan, nan, nan, nan, None, verdict, nan, **extra)

    def to_dict(self) -> dict:
        """Plain values (JSON; NaN where there is no onset)."""
        out = {f.name: getattr(self, f.name) for f in dataclasses.fields(self)}
        out["margins"] = [m.summary() for m in self.margins]
        out["domain"], out["searched"] = list(self.domain), [list(w) for w in self.searched]
        out["steady_theta_deg"] = list(self.steady_theta_deg)
        out["skipped"] = [{"window": list(w), "theta_min_deg": t} for w, t in self.skipped]
        out["unrated"] = [{"nubar": nubar, "theta_deg": t} for nubar, t in self.unrated]
        return out


def pieces(sampled) -> list:
    """The sampled line [(nubar, flow)] cut at its interior local maxima of theta: lists of consecutive samples,
    neighbours sharing the cut."""
    theta = [f.theta_deg for _, f in sampled]
    cuts = [i for i in range(1, len(theta) - 1) if theta[i - 1] < theta[i] >= theta[i + 1]]
    bounds = [0] + cuts + [len(sampled) - 1]
    return [sampled[a:b + 1] for a, b in zip(bounds, bounds[1:])]


def valley(material, h, bounds, start) -> tuple:
    """(nubar, flow) of the smallest theta between bounds (nubar_min, nubar_max) about the sampled minimum
    start = (nubar, flow): refined to VALLEY_TOL (bounded Brent minimisation, each flow solved afresh)."""
    found = {}

    def theta(nubar):
        solved = inverse.line(material, h, [nubar])
        found[nubar] = solved[0][1] if solved else None
        return found[nubar].theta_deg if solved else math.inf
    minimize_scalar(theta, bounds=bounds, method="bounded", options={"xatol": VALLEY_TOL})
    return min([start] + [(x, f) for x, f in found.items() if f is not None], key=lambda s: s[1].theta_deg)


def _candidates(material, h, result, piece, ends) -> list:
    """(theta, nubar, flow, verdict, margin or None, point) of every end and interior valley of the unstable
    intervals of one piece's search `result` (a critical.Critical over the piece), `point` the evaluated flow
    nearest (its k and sigma, where no margin gives them). ends: the piece's ends that are ends of the domain
    (its others are cuts at local maxima of theta: never below an interval's other candidates, left out)."""
    rated = [p for p in result.points if math.isfinite(p.growth)]
    if not rated:
        return []
    bounds = [(piece[0][0], None, "unstable at the end")] + sorted(
        [(m.nubar, m, "marginal") for m in result.marginal] +
        [(j["nubar"], None, "jump") for j in result.jumps], key=lambda b: b[0]) + \
        [(piece[-1][0], None, "unstable at the end")]
    sampled = dict(piece)
    out = []
    for (a, ma, va), (b, mb, vb) in zip(bounds, bounds[1:]):
        inside = [p for p in rated if a < p.nubar < b]
        if inside:
            unstable = min(inside, key=lambda p: abs(p.nubar - 0.5 * (a + b))).growth > 0
        elif ma is not None or mb is not None:   # two margins with no evaluated flow between them
            unstable = ma.stable_side == "below" if ma is not None else mb.stable_side == "above"
        else:
            continue
        if not unstable:
            continue
        here = []
        for nubar, margin, verdict in ((a, ma, va), (b, mb, vb)):
            if verdict == "unstable at the end" and nubar not in ends:
                continue
            point = min(rated, key=lambda p: abs(p.nubar - nubar))
            flow = sampled.get(nubar, point.flow)
            here.append((margin.theta_deg if margin else flow.theta_deg, nubar, flow, verdict, margin, point))
        interior = [i for i, (x, _) in enumerate(piece) if a < x < b]
        if interior:
            i = min(interior, key=lambda j: piece[j][1].theta_deg)
            if piece[i][1].theta_deg < min((c[0] for c in here), default=math.inf):
                lo, hi = max(a, piece[max(i - 1, 0)][0]), min(b, piece[min(i + 1, len(piece) - 1)][0])
                nubar, flow = valley(material, h, (lo, hi), piece[i])
                point = min(rated, key=lambda p: abs(p.nubar - nubar))
                here.append((flow.theta_deg, nubar, flow, "interior minimum", None, point))
        out.extend(here)
    return out


def onset(material: Material, h: float, problem: Problem = Problem(), nev: int = 2, n_scan: int = critical.N_SCAN,
          window=critical.NUBAR_WINDOW, settings: Settings = DEFAULT, comm=None) -> Onset:
    """theta_onset at thickness h over the steady flows of nubar within `window` (module docstring); nev, n_scan,
    settings, comm: those of each piece's critical.along_thickness."""
    if not (isinstance(n_scan, int) and n_scan >= 2):
        raise InputError(f"n_scan must be an integer >= 2, got {n_scan!r}")
    inverse.check_target(h, 0.5 * (window[0] + window[1]), material)
    try:
        lo, hi = critical.domain(material, h, window)
    except NoSteadyFlow:
        return Onset.none(h, "no steady flow")
    inset = critical.INSET * (hi - lo)   # as the critical search's scan
    sampled = [(nubar, flow) for nubar, flow, _ in inverse.line(material, h, np.linspace(lo + inset, hi - inset,
                                                                                       N_LINE))]
    if len(sampled) < 2:
        return Onset.none(h, "no steady flow", domain=(lo, hi))
    ends = {sampled[0][0], sampled[-1][0]}
    spacing = (1 - 2 * critical.INSET) * (hi - lo) / (n_scan - 1)   # of the full search's scan
    steady = (min(f.theta_deg for _, f in sampled), max(f.theta_deg for _, f in sampled))
    log.info("h = %g: theta from %.4f to %.4f deg over nubar %.4g to %.4g (%d flows)", h, *steady, sampled[0][0],
             sampled[-1][0], len(sampled))
    best, margins, searched, skipped, rated, unrated = None, [], [], [], False, []
    for piece in sorted(pieces(sampled), key=lambda p: min(f.theta_deg for _, f in p)):
        window_of = (piece[0][0], piece[-1][0])
        floor = min(f.theta_deg for _, f in piece)
        if best is not None and floor >= best[0]:
            i = min(range(len(piece)), key=lambda j: piece[j][1].theta_deg)
            if 0 < i < len(piece) - 1:   # a valley inside the piece: its true floor, between the samples
                floor = valley(material, h, (piece[i - 1][0], piece[i + 1][0]), piece[i])[1].theta_deg
            if floor >= best[0]:
                log.info("h = %g: nubar %.4g to %.4g skipped: theta >= %.6f deg there, above the onset %.6f deg",
                         h, *window_of, floor, best[0])
                skipped.append((window_of, floor))
                continue
        # scanned as densely as the full search over the domain, from the piece's one end to the other (the
        # search scans inside its window by 1 %: widened by that)
        width = (window_of[1] - window_of[0]) / (1 - 2 * critical.INSET)
        count = max(2, math.ceil((window_of[1] - window_of[0]) / spacing - 1e-9) + 1)
        result = critical.along_thickness(material, h, problem, nev=nev, n_scan=count,
                                          window=(window_of[0] - critical.INSET * width,
                                                  window_of[1] + critical.INSET * width),
                                          settings=settings, comm=comm)
        searched.append(window_of)
        margins.extend(result.marginal)
        rated = rated or any(math.isfinite(p.growth) for p in result.points)
        unrated.extend((nubar, result.flow_at(nubar).theta_deg) for nubar in result.unrated)
        for candidate in _candidates(material, h, result, piece, ends):
            if best is None or candidate[0] < best[0]:
                best = candidate
    extra = {"margins": tuple(sorted(margins, key=lambda m: m.nubar)), "domain": (lo, hi),
             "searched": tuple(searched), "skipped": tuple(skipped),
             "steady_theta_deg": steady, "unrated": tuple(sorted(set(unrated)))}
    below = [u for u in extra["unrated"] if best is None or u[1] <= best[0]]
    if below:
        log.warning("h = %g: %s%s: the onset is not established", h, critical.unrated_text(below),
                    f", below the lowest unstable theta found, {best[0]:.6f} deg" if best else "")
    if best is None:
        return Onset.none(h, "unresolved" if below else "stable" if rated else "no physical mode", **extra)
    theta, nubar, flow, verdict, margin, point = best
    verdict = "unresolved" if below else verdict
    if margin is not None:
        k, sigma, kind, nu_wall, growth = margin.k_c, margin.sigma, margin.kind, margin.nu_wall, 0.0
    else:
        k, sigma, nu_wall, growth = point.k, point.sigma, flow.nu_wall, point.sigma.real
        kind = "stationary" if abs(sigma.imag) < STATIONARY else "propagating"
    lam = 2 * math.pi / k
    log.info("h = %g: onset at theta = %.6f deg (nubar %.6f, %s), k_c = %.5g, lambda_c = %.4g h", h, theta, nubar,
             verdict, k, lam / h)
    return Onset(h, theta, nubar, nu_wall, k, lam, lam / h, abs(sigma.imag), kind, verdict, growth, **extra)
