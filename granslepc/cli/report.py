"""The command line's reports: a spectrum (text or JSON), a base flow and an onset."""
from __future__ import annotations

import json
import math

from ..io import netcdf
from ..studies import critical


def report(flow, result, as_json):
    if as_json:
        print(json.dumps(netcdf.finite({"baseflow": flow.summary(), **result.summary()}), default=str))
        return
    print_flow(flow)
    info = result.info
    lo, hi = info["continuum"]
    if info["kx"] == 0:
        print(f"continuous spectrum: [{lo:.6g}, {hi:.6g}] on the real axis (dilute far field), excluded")
    else:
        im_lo, im_hi = info["continuum_imag"]
        print(f"continuous spectrum: the curve sigma_loc(z) - i kx u0(z), Re in [{lo:.6g}, {hi:.6g}], Im in "
              f"[{im_lo:.6g}, {im_hi:.6g}] (dilute far field, advected), excluded")
    print(f"{info['solver']}: {info['source']} gave {info['targets']} target(s); {info['converged']} converged of "
          f"{info['requested']} requested (all converged: {info['all_converged']}, at most {info['iterations_max']} "
          f"restart(s) of max_it {info.get('max_it', '-')}, ncv {info.get('ncv', '-')}, tol {info.get('tolerance', '-')})")
    reach = info["n_reach"]
    bound = f"bound {info['n_max']}" + (f", or {reach} where the errors predict the target" if reach > info["n_max"]
                                        else "")
    print(f"resolution: n = {info['n']} (levels {info['n_levels']}, {bound}), error vs n = "
          f"{info['n_coarse']}, sigma_tol = {info['sigma_tol']:g}, z_max = {info['z_max']:.4g}")
    if "memory" in info:
        memory = info["memory"]
        mumps = (f"; MUMPS factors {memory['mumps_factor_mib_max_rank']:.0f} MiB on the largest rank, "
                 f"{memory['mumps_factor_mib_total']:.0f} MiB in all" if "mumps_factor_mib_total" in memory else "")
        print(f"memory: peak resident {', '.join(f'{m:.0f}' for m in memory['peak_rss_mib'])} MiB per rank{mumps}")
    if info.get("petsc_options_unused"):
        print(f"WARNING: PETSc options that nothing used: {' '.join(info['petsc_options_unused'])}")
    if not result.modes:
        print(f"no isolated mode among the {info['targets']} candidate(s): the rightmost spectrum is the continuum")
    print(f"{'Re sigma':>16s} {'Im sigma (+-)':>16s} {'error':>10s} {'residual':>10s}  kind")
    for m in result.modes:
        print(f"{m.sigma.real:16.10f} {m.sigma.imag:16.10f} {m.error:10.2e} {m.residual:10.2e}  {m.kind}"
              + (f" ({m.limit}: error " + ", ".join(f"{e:.1e}" for _, e in m.steps)
                 + f" at n {', '.join(str(n) for n, _ in m.steps)})" if m.limit else ""))
    for c in info.get("confirmation", []):
        found = ("none converged" if c["confirmed_re"] is None else
                 f"{c['confirmed_re']:.10f} {c['confirmed_im']:+.10f} i, |difference| {c['difference']:.1e}")
        mumps = (f", MUMPS {c['memory']['mumps_factor_mib_max_rank']:.0f} MiB on the largest rank"
                 if "mumps_factor_mib_max_rank" in c["memory"] else "")
        print(f"confirmed at n {c['n']}: {c['re']:.10f} {c['im']:+.10f} i -> {found} ({c['seconds']:.2f} s, peak "
              f"resident {', '.join(f'{m:.0f}' for m in c['memory']['peak_rss_mib'])} MiB per rank{mumps})")
    counts = {kind: sum(m.kind == kind for m in result.rejected) for kind in ("spurious", "continuum")}
    print(f"rejected on the way: {counts['spurious']} spurious ({info['moved']} moving with the target), "
          f"{counts['continuum']} continuum ({info['walks']} walking into it as n grows)")
    for kind, what in (("continuum", "walk"), ("spurious", "value moving with the target")):
        shown = max((m for m in result.rejected if m.evidence and m.kind == kind), key=lambda m: m.sigma.real,
                    default=None)
        if shown is not None:
            print(f"  the rightmost {what}: " + ", ".join(f"{s.real:.4g} {s.imag:+.2g} i at n {n}"
                                                         for n, s in shown.evidence))


def print_flow(flow):
    print("base flow: " + ", ".join(f"{k} = {v:.6g}" if isinstance(v, float) else f"{k} = {v}"
                                    for k, v in flow.summary().items()))


def print_onset(result):
    """The text report of an Onset: verdict, the parts of the line searched and skipped, the onset's flow and mode."""
    spans = ", ".join(f"{lo:.4g}-{hi:.4g}" for lo, hi in result.searched) or "none"
    skipped = ", ".join(f"{lo:.4g}-{hi:.4g} (theta >= {t:.4f} deg)" for (lo, hi), t in result.skipped) or "none"
    print(f"h = {result.h:g}: {result.verdict} (steady flows over nubar {result.domain[0]:.4g} to "
          f"{result.domain[1]:.4g}; searched {spans}; skipped {skipped})")
    if math.isfinite(result.theta_deg):
        growth = f", growth {result.growth:.4g} (unstable there)" if result.growth else ""
        print(f"  onset theta = {result.theta_deg:.6f} deg at nubar = {result.nubar:.6f} (nu_wall = "
              f"{result.nu_wall:.6g}): k_c = {result.k_c:.5g}, lambda_c = {result.lambda_c:.5g} "
              f"({result.lambda_c_over_h:.3g} h), Im sigma = {result.sigma_im:.5g}, {result.kind}{growth}")
    if result.unrated:
        print("  " + critical.unrated_text(result.unrated)
              + (": the onset is not established" if result.verdict == "unresolved" else ": above the onset"))


def print_critical(result):
    """The text report of a critical search: verdict, scanned range, each margin (and a mode followed through a
    jump of G)."""
    print(f"h = {result.h:g}: {result.verdict} (steady flows scanned over nubar {result.domain[0]:.4g} to "
          f"{result.domain[1]:.4g})")
    if result.unrated:
        print(f"  {critical.unrated_text(result.unrated)}: G unknown there, a margin beside them may be missed")
    for m in result.marginal:
        print(f"  marginal nubar = {m.nubar:.6f} (theta = {m.theta_deg:.6f} deg, nu_wall = {m.nu_wall:.6g}): "
              f"k_c = {m.k_c:.5g}, lambda_c = {m.lambda_c:.5g} ({m.lambda_c / result.h:.3g} h), "
              f"Im sigma = {m.sigma_im:.5g}, {m.kind}, stable {m.stable_side}")
        for point in m.through:   # the mode followed through a jump of G
            sigma = f"sigma = {point['re']:.6g} {point['im']:+.4g} i, error {point['error']:.1e} at n {point['n']}, " \
                    f"{point.get('outside', math.nan):.2g} of it above h" if "re" in point else "no such mode"
            print(f"    followed at nubar {point['nubar']:.6f}: {point['kind']}, {sigma}")
