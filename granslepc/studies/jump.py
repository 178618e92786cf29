"""A jump of the growth rate G(nubar) along a thickness (studies.critical): the mode that the search lost, followed
at its k through the flows beside the jump, to tell a margin the search missed (the mode crosses Re sigma = 0,
or merges into the continuous spectrum at sigma -> 0) from a change of branch of the rightmost mode."""
from __future__ import annotations

import logging
import math

import numpy as np

from ..flows import inverse
from ..flows.baseflow import NoSteadyFlow
from ..stability import spectrum
from .margin import Margin, same_mode

log = logging.getLogger(__name__)

THROUGH = (-1e-3, 0.0, 1e-4, 1e-3)     # offsets from a jump (towards the side where its mode is lost) at which
                                       # that mode is followed at its k
MERGE = 0.02                           # |sigma| of its last physical point below which a mode that turns into
                                       # the continuum merges into it at sigma -> 0 (a margin of kind continuum)


def followed(flow, k, sigma, problem, settings, comm) -> dict:
    """The eigenvalue nearest sigma (margin.same_mode; a physical or unresolved mode before
    a rejected one) of a spectrum refining sigma (with the scout's candidates right of it) at k of `flow`:
    {nubar, re, im, kind, error, n, outside} (outside: the share of the eigenfunction's velocity norm above the
    flow's thickness h, for a physical or unresolved mode; its growth as the mode delocalises), or
    {nubar, kind: "none"} where there is none."""
    result = spectrum.compute(problem.at(flow, k), 1, settings, near=[sigma], rescout=True, comm=comm)
    # a mode before an image of the continuum
    near = [[m for m in ms if same_mode(m.sigma, sigma)] for ms in (result.modes, result.rejected)]
    found = min(near[0] or near[1], key=lambda m: abs(m.sigma - sigma), default=None)
    if found is None:
        return {"nubar": flow.nubar, "kind": "none"}
    record = {"nubar": flow.nubar, "re": found.sigma.real, "im": abs(found.sigma.imag), "kind": found.kind,
              "error": found.error, "n": found.n}
    if found.fields is not None:
        z = result.disc.z
        weight = np.sum(np.abs(found.fields[1:4]) ** 2, axis=0)
        cumulative = np.concatenate([[0.0], np.cumsum(0.5 * (weight[1:] + weight[:-1]) * np.diff(z))])
        record["outside"] = float(1.0 - np.interp(flow.h, z, cumulative) / cumulative[-1])
    if found.evidence:
        record["walk"] = [[int(n), s.real, abs(s.imag)] for n, s in found.evidence]
    return record


def through(material, h, root, end, side, unstable_above, problem, settings, comm):
    """The margin where G jumps at `root`, or None: the mode of `end` (the evaluation beside the jump with the
    smaller |G|) followed at its k through the flows root + side THROUGH (side +-1: towards the side where the
    search lost it; each refining the last value, each flow continued from the last). A margin of kind "continuum"
    where the mode's last physical point has |sigma| < MERGE and the next one is an image of the continuum or gone
    (the mode merges into the continuous spectrum at sigma -> 0, at the nubar where Re sigma extrapolated from its
    last two physical points reaches 0, within the followed points; Im sigma its last; "through" holds the followed
    points: sigma, kind, error, n, the share of the eigenfunction above h, a continuum image's walk in n). A mode
    physical at two followed flows with opposite signs is an isolated crossing: a margin of the usual kind at the
    zero of Re sigma interpolated linearly between them (k_c the k of `end`). Otherwise None: the search's jump
    stands."""
    flow, sigma, through = end.flow, end.sigma, []
    for offset in THROUGH:
        try:
            flow, _ = inverse.continued(material, h, root + side * offset, flow)
        except NoSteadyFlow:
            break
        point = followed(flow, end.k, sigma, problem, settings, comm)
        through.append(point)
        log.info("h = %g, nubar = %.6f, k = %.5g: the jumping mode is %s%s", h, point["nubar"], end.k,
                 point["kind"], f" at {point['re']:.6g} {point['im']:+.6g}i" if "re" in point else "")
        if point["kind"] not in ("physical", "unresolved"):
            break
        sigma = complex(point["re"], point["im"])
    stable_side = "below" if unstable_above else "above"
    for a, b in zip(through, through[1:]):
        if a["kind"] == b["kind"] == "physical" and a["re"] * b["re"] < 0:   # an isolated crossing: a margin
            nubar = a["nubar"] - a["re"] * (b["nubar"] - a["nubar"]) / (b["re"] - a["re"])
            flow, _ = inverse.continued(material, h, nubar, end.flow)
            sigma = complex(a["re"] + (b["re"] - a["re"]) * (nubar - a["nubar"]) / (b["nubar"] - a["nubar"]), a["im"])
            below, above = sorted((a, b), key=lambda q: q["nubar"])
            return Margin.of(nubar, flow, end.k, sigma, stable_side=stable_side, growth_below=below["re"],
                             growth_above=above["re"], through=tuple(through))
    physical = [p for p in through if p["kind"] == "physical"]
    if not physical or through[-1]["kind"] not in ("continuum", "none") or \
            abs(complex(physical[-1]["re"], physical[-1]["im"])) >= MERGE:
        return None
    last, first = physical[-1], through[-1]
    nubar = last["nubar"]   # where Re sigma reaches 0: extrapolated from the last two physical points, if any
    if len(physical) > 1 and physical[-2]["re"] != last["re"]:
        reach = last["nubar"] - last["re"] * (last["nubar"] - physical[-2]["nubar"]) / (last["re"] - physical[-2]["re"])
        nubar = float(np.clip(reach, *sorted((last["nubar"], first["nubar"]))))
    log.warning("h = %g: near nubar %.5f the mode of G %.4g merges into the continuum (sigma %.4g %+.4gi at %.5f, "
                "then %s at %.5f): a margin of kind continuum", h, nubar, end.growth, last["re"], last["im"],
                last["nubar"], first["kind"], first["nubar"])
    flow, _ = inverse.continued(material, h, nubar, end.flow)
    growths = sorted([(last["nubar"], last["re"]), (first["nubar"], first.get("re", math.nan))])
    return Margin.of(nubar, flow, end.k, complex(0.0, last["im"]), "continuum", stable_side=stable_side,
                     growth_below=growths[0][1], growth_above=growths[1][1], through=tuple(through))
