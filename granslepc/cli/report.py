"""The command line's reports: a spectrum (text or JSON) and a base flow."""
from __future__ import annotations

import json

from ..io import netcdf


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
    print(f"resolution: n = {info['n']} (levels {info['n_levels']}, bound {info['n_max']}), error vs n = "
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
        print(f"{m.sigma.real:16.10f} {m.sigma.imag:16.10f} {m.error:10.2e} {m.residual:10.2e}  {m.kind}")
    for c in info.get("confirmation", []):
        found = ("none converged" if c["confirmed_re"] is None else
                 f"{c['confirmed_re']:.10f} {c['confirmed_im']:+.10f} i, |difference| {c['difference']:.1e}")
        mumps = (f", MUMPS {c['memory']['mumps_factor_mib_max_rank']:.0f} MiB on the largest rank"
                 if "mumps_factor_mib_max_rank" in c["memory"] else "")
        print(f"confirmed at n {c['n']}: {c['re']:.10f} {c['im']:+.10f} i -> {found} ({c['seconds']:.2f} s, peak "
              f"resident {', '.join(f'{m:.0f}' for m in c['memory']['peak_rss_mib'])} MiB per rank{mumps})")
    counts = {kind: sum(m.kind == kind for m in result.rejected) for kind in ("spurious", "continuum")}
    print(f"rejected on the way: {counts['spurious']} spurious, {counts['continuum']} continuum ({info['walks']} "
          f"walking into it as n grows)")
    walker = max((m for m in result.rejected if m.evidence), key=lambda m: m.sigma.real, default=None)
    if walker is not None:
        print("  the rightmost walk: " + ", ".join(f"{s.real:.4g} {s.imag:+.2g} i at n {n}"
                                                   for n, s in walker.evidence))


def print_flow(flow):
    print("base flow: " + ", ".join(f"{k} = {v:.6g}" if isinstance(v, float) else f"{k} = {v}"
                                    for k, v in flow.summary().items()))
