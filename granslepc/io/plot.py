"""Figures (PNG, and PDF for the result files) with matplotlib's headless Agg backend: the demo, atlas
(paper figures 2-3), sweep (figures 4-6, 11) and mode files (figures 7-10)."""
from __future__ import annotations

import contextlib
import json
import logging
import os
import sys

from . import channel_figure, onset_figure

log = logging.getLogger(__name__)
UNITS = (r"$\nu_0$", r"$u_0$ / $\sqrt{g d}$", r"$T_0$ / $g d$")   # base-flow axes
TEX = {"nu": r"\nu", "u": "u", "v": "v", "w": "w", "T": "T"}   # the fields in mathtext


def _pyplot():
    """matplotlib.pyplot, with the headless Agg backend only where nobody chose one (no MPLBACKEND, pyplot not
    yet imported: a notebook or a script keeps its own)."""
    import matplotlib
    if "matplotlib.pyplot" not in sys.modules and not os.environ.get("MPLBACKEND"):
        matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    return plt


def _figure(**options):
    """A matplotlib Figure outside pyplot's global state (Agg canvas: savefig works; nothing to close)."""
    from matplotlib.figure import Figure
    return Figure(**options)


@contextlib.contextmanager
def _opened(source):
    """The Dataset of `source`: a result file's path (opened and closed here) or a Dataset (as it is)."""
    if not isinstance(source, (str, os.PathLike)):
        yield source
        return
    import xarray as xr
    with xr.open_dataset(source, engine="h5netcdf") as ds:
        yield ds


def plot_demo(spectrum, path: str) -> str:
    plt = _pyplot()
    flow = spectrum.problem.baseflow
    z = spectrum.disc.z
    zmax = min(z[-1], 3 * flow.h)
    prof = flow.profiles(z)
    fig, axes = plt.subplots(1, 4, figsize=(14, 4), sharey=True)
    for ax, key, label in zip(axes[:3], ("nu0", "u0", "T0"), UNITS):
        ax.plot(prof[key], z)
        ax.set_xlabel(label)
    axes[0].set_ylabel(r"$z$ / $d$")
    axes[0].axhline(flow.h, ls=":", c="k")
    modes = spectrum.physical or spectrum.modes
    if modes:
        m = modes[0]
        for field, name in zip(m.fields, TEX):
            axes[3].plot(field.real, z, label=rf"Re $\hat{{{TEX[name]}}}$")
        axes[3].set_title(f"sigma = {m.sigma.real:.5f} {m.sigma.imag:+.5f} i, k = {spectrum.problem.k}")
        axes[3].legend(fontsize=8)
    for ax in axes:
        ax.set_ylim(0, zmax)
    fig.suptitle(f"theta = {flow.theta_deg:.4f} deg, nu0(0) = {flow.nu_wall:.4f}: h = {flow.h:.3f}, "
                 f"nubar = {flow.nubar:.4f}, inverted = {flow.inverted}")
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)
    return path


FIGURE2_H = 30.0   # the h window of the paper's figure 2


def plot_atlas(path: str, prefix: str) -> list[str]:
    """Figures 2 and 3 of the paper from an atlas file: contours of constant theta in the (h, nubar) plane
    with the non-inverted zone shaded and the inverted boundary, and the profiles of one row. PNG and PDF."""
    import h5py
    import numpy as np
    plt = _pyplot()

    with h5py.File(path, "r") as fh:
        theta, h, nubar = fh["theta_deg"][()], fh["h"][()], fh["nubar"][()]
        ok, inverted = fh["status"][()] == 0, fh["inverted"][()]
        boundary = fh["inverted_boundary"][()]
        e, phi = fh.attrs["e"], fh.attrs["phi"]
        prof = {k: fh["profiles"][k][()] for k in fh["profiles"]} if "profiles" in fh else None
        prof_theta = fh["profiles"].attrs["theta_deg"] if prof else None
    written = []
    fig, ax = plt.subplots(figsize=(7, 5))
    plain = ok & ~inverted
    for i in range(h.shape[0] - 1):  # grid cells with four non-inverted corners, mapped to (h, nubar)
        for j in range(h.shape[1] - 1):
            if plain[i:i + 2, j:j + 2].all():
                corners = [(i, j), (i + 1, j), (i + 1, j + 1), (i, j + 1)]
                ax.fill([h[c] for c in corners], [nubar[c] for c in corners], color="0.85", lw=0)
    for i, t in enumerate(theta):
        if ok[i].sum() >= 2:
            ax.plot(h[i, ok[i]], nubar[i, ok[i]], lw=0.7, c="k")
            j = np.nonzero(ok[i])[0][-1]
            ax.annotate(f"{t:g}", (h[i, j], nubar[i, j]), fontsize=6)
    if boundary.size:
        ax.plot(boundary[:, 2], boundary[:, 3], lw=2, c="k", label="inverted / non-inverted boundary")
        ax.legend(fontsize=8)
    ax.set_xlim(0, FIGURE2_H)
    ax.set_ylim(0, 0.45)
    ax.set_xlabel(r"$h$ / $d$")
    ax.set_ylabel(r"$\bar\nu$")
    ax.set_title(f"steady uniform flows, contours of constant theta (deg); grey: non-inverted "
                 f"(e = {e:g}, phi = {phi:g})", fontsize=8)
    written += _save(fig, f"{prefix}-fig2")
    if prof is not None and prof["profile_h"].size:
        fig, axes = plt.subplots(1, 3, figsize=(12, 4), sharey=True)
        for m in range(prof["profile_h"].size):
            label = f"h = {prof['profile_h'][m]:.3g}, nubar = {prof['profile_nubar'][m]:.3g}"
            for ax, key in zip(axes, ("nu0", "u0", "T0")):
                ax.plot(prof[key][m], prof["z"], label=label)
        for ax, key in zip(axes, UNITS):
            ax.set_xlabel(key)
        axes[0].set_ylabel(r"$z$ / $d$")
        axes[0].legend(fontsize=7)
        fig.suptitle(f"profiles at theta = {prof_theta:g} deg (e = {e:g}, phi = {phi:g})")
        written += _save(fig, f"{prefix}-fig3")
    else:
        log.warning("figure 3 not drawn: the atlas file holds no steady-flow profiles at its profile angle "
                    "(atlas --profile-theta)")
    return written


def _save(fig, stem: str) -> list[str]:
    import matplotlib.pyplot as plt
    fig.tight_layout()
    out = [f"{stem}.png", f"{stem}.pdf"]
    for name in out:
        fig.savefig(name, dpi=120)
    plt.close(fig)
    return out


def _physical_growth(ds):
    """Re sigma of each flow's rightmost mode of a sweep, NaN where it is not physical."""
    import numpy as np

    from ..stability.spectrum import KINDS
    return np.where(ds.kind.values[..., 0] == KINDS.index("physical"), ds.sigma.values[..., 0].real, np.nan)


def _oblique_maps(ds, plt, title, prefix) -> list[str]:
    """Re sigma of the rightmost mode over (k, kx) for each flow of an oblique sweep where it is physical
    (blank elsewhere), the most dangerous mode marked."""
    import numpy as np
    a, b = ds.sigma.dims[:2]
    written = []
    growths = _physical_growth(ds)
    for i, x in enumerate(ds[a].values):
        for j, y in enumerate(ds[b].values):
            fig, ax = plt.subplots(figsize=(6.5, 5))
            growth = growths[i, j, :, :]
            mesh = ax.pcolormesh(ds.k.values, ds.kx.values, growth, shading="nearest", cmap="RdBu_r",
                                 vmin=-np.nanmax(np.abs(growth)), vmax=np.nanmax(np.abs(growth)))
            fig.colorbar(mesh, ax=ax, label=r"Re $\sigma$ / $\sqrt{g/d}$")
            if min(growth.shape) > 1 and np.nanmin(growth) < 0 < np.nanmax(growth):
                ax.contour(ds.k.values, ds.kx.values, growth, levels=[0.0], colors="k", linewidths=1)
            ax.plot(ds.k_max.values[i, j], ds.kx_max.values[i, j], "k*", ms=12, label="most dangerous")
            ax.set_xlabel(r"$k$ / $d^{-1}$")
            ax.set_ylabel(r"$k_x$ / $d^{-1}$")
            ax.legend(fontsize=8)
            ax.set_title(f"oblique modes, {a} = {x:g}, {b} = {y:g} ({title})", fontsize=8)
            written += _save(fig, f"{prefix}-oblique-{i}-{j}")
    return written


def _oblique_overview(ds, plt, title, prefix) -> list[str]:
    """Over the flows of an oblique sweep: the growth rate of the most dangerous mode over (kx, k) against
    the most dangerous transverse one (growth_max_transverse, else the kx = 0 row's best k), and the tilt
    atan(kx / k) of the most dangerous wave vector from the transverse direction; one line per value of the
    first flow coordinate."""
    import numpy as np
    a, b = ds.sigma.dims[:2]
    if "growth_max_transverse" in ds:
        transverse = ds.growth_max_transverse.values
    else:
        transverse = np.nanmax(_physical_growth(ds)[:, :, 0, :], axis=-1)
    tilt = np.degrees(np.arctan2(ds.kx_max.values, ds.k_max.values))
    fig, (g_ax, t_ax) = plt.subplots(1, 2, figsize=(11, 4.2))
    for i, x in enumerate(ds[a].values):
        line, = g_ax.plot(ds[b].values, ds.growth_max.values[i], "o-", label=f"{a} = {x:g}, over (kx, k)")
        g_ax.plot(ds[b].values, transverse[i], "s--", color=line.get_color(), mfc="none", label=f"{a} = {x:g}, kx = 0")
        t_ax.plot(ds[b].values, tilt[i], "o-", color=line.get_color(), label=f"{a} = {x:g}")
    g_ax.axhline(0, c="k", lw=0.6)
    g_ax.set_ylabel(r"max Re $\sigma$ / $\sqrt{g/d}$")
    t_ax.set_ylabel(r"tilt atan($k_x / k$) / degree")
    for ax in (g_ax, t_ax):
        ax.set_xlabel(b)
        ax.legend(fontsize=7)
    fig.suptitle(f"most dangerous oblique and transverse modes ({title})", fontsize=9)
    return _save(fig, f"{prefix}-oblique-overview")


PAPER_POINTS = {"A": (12.8, 0.08), "B": (12.8, 0.13), "C": (12.8, 0.16)}   # figure 4 of the paper


def dispersion_figure(source):
    """Figure 5 from a sweep or dispersion file (a path or its Dataset): Re and |Im| sigma of the rightmost mode
    against k, one line per flow, physical values (unresolved ones apart, hollow). Returns the Figure."""
    import numpy as np

    from ..stability.spectrum import KINDS
    with _opened(source) as ds:
        transverse, kinds = ((v.isel(kx=0) if "kx" in v.dims else v) for v in (ds.sigma, ds.kind))
        flows = transverse.dims[:-2]
        fig = _figure(figsize=(11, 4.2))
        re_ax, im_ax = fig.subplots(1, 2)
        for at in np.ndindex(*transverse.shape[:-2]):
            s, kind = transverse.values[at][:, 0], kinds.values[at][:, 0]
            physical, unresolved = kind == KINDS.index("physical"), kind == KINDS.index("unresolved")
            label = ", ".join(f"{name} = {ds[name].values[i]:g}" for name, i in zip(flows, at)) or \
                f"h = {ds.attrs['h']:.4g}, nubar = {ds.attrs['nubar']:.4g}"
            for ax, values in ((re_ax, s.real), (im_ax, np.abs(s.imag))):
                line, = ax.plot(ds.k.values, np.where(physical, values, np.nan), "o-", ms=3, label=label)
                if unresolved.any():   # not a converged value: drawn apart, hollow
                    ax.plot(ds.k.values[unresolved], values[unresolved], "o", ms=5, mfc="none",
                            color=line.get_color(), label=f"{label}, unresolved")
        re_ax.axhline(0, c="k", lw=0.6)
        for ax, name in ((re_ax, r"Re $\sigma$ / $\sqrt{g/d}$"), (im_ax, r"|Im $\sigma$| / $\sqrt{g/d}$")):
            ax.set_xlabel(r"$k$ / $d^{-1}$")
            ax.set_ylabel(name)
        re_ax.legend(fontsize=7)
        fig.suptitle(f"rightmost isolated mode, physical (hollow: unresolved) "
                     f"({_title(ds)}{', kx = 0' if 'kx' in ds.sigma.dims else ''})", fontsize=9)
    return fig


def _title(ds) -> str:
    return (f"e = {ds.attrs['e']:g}, phi = {ds.attrs['phi']:g}, gravity x{ds.attrs['gravity']:g}, "
            f"dissipation x{ds.attrs['dissipation']:g}")


def critical_figure(source):
    """From a critical search (a path or Dataset of io.results.critical_dataset): max_k Re sigma against nubar
    along the thickness h, the marginal points marked. Returns the Figure."""
    with _opened(source) as ds:
        fig = _figure(figsize=(6.5, 4.5))
        ax = fig.subplots()
        ax.plot(ds.nubar.values, ds.growth.values, "o-", ms=4, label=r"max$_k$ Re $\sigma$")
        ax.plot(ds.marginal_nubar.values, 0 * ds.marginal_nubar.values, "k*", ms=10, label="marginal")
        ax.axhline(0, c="k", lw=0.6)
        ax.set_xlabel(r"$\bar\nu$")
        ax.set_ylabel(r"max$_k$ Re $\sigma$ / $\sqrt{g/d}$")
        ax.legend(fontsize=8)
        ax.set_title(f"h = {ds.attrs['h']:g} d: {ds.attrs['verdict']} (e = {ds.attrs['e']:g}, "
                     f"phi = {ds.attrs['phi']:g})", fontsize=9)
    return fig


def plot_sweep(path: str, prefix: str) -> list[str]:
    """From a sweep file: the dispersion relations of its flows (figure 5: Re and Im sigma of the rightmost mode
    against k), and, where it holds critical searches, the marginal curve in the (h, nubar) plane with stationary,
    propagating and continuum marginal modes and the paper's points A, B, C (figures 4, 11, 12) and lambda_c / h
    against h (figure 6), theta_onset against e where its onsets vary e, a W-sweep's sigma against W / h. PNG, PDF."""
    plt = _pyplot()
    written = []
    with _opened(path) as ds:
        title = _title(ds)
        if "sigma" in ds:
            written += _save(dispersion_figure(ds), f"{prefix}-dispersion")
        if "kx" in ds.dims:
            written += _oblique_maps(ds, plt, title, prefix)
            if ds.sigma.shape[0] * ds.sigma.shape[1] > 1:
                written += _oblique_overview(ds, plt, title, prefix)
        if "marginal_nubar" in ds or "curve_nubar" in ds:
            written += _marginal_figures(ds, plt, title, prefix)
        if "onset_theta_deg" in ds and "e" in ds.onset_theta_deg.dims:   # issue 24's figure: io.onset_figure
            written += _save(onset_figure.theta_onset_figure(ds), f"{prefix}-onset")
        if "channel_sigma" in ds:   # a W-sweep: io.channel_figure
            written += _save(channel_figure.width_figure(ds), f"{prefix}-channel")
    return written


def _marginal_figures(ds, plt, title, prefix) -> list[str]:
    """The marginal curve in the (h, nubar) plane (figures 4, 11, 12: the critical searches' points, the
    followed branches as lines; stationary, propagating and continuum marginal modes; the paper's points A, B, C) and
    lambda_c / h against h (figure 6)."""
    import numpy as np
    points = []   # (h, nubar, lambda_c, stationary) arrays of each source, with its label and line style
    if "marginal_nubar" in ds:
        h = np.repeat(ds.h_critical.values[:, None], ds.sizes["crossing"], axis=1)
        points.append(("critical search", "none", h, ds.marginal_nubar.values, ds.marginal_lambda_c.values,
                       ds.marginal_stationary.values))
    if "curve_nubar" in ds:
        curve_h = np.repeat(ds.h_curve.values[None, :], ds.sizes["margin"], axis=0)
        points.append(("followed", "-", curve_h, ds.curve_nubar.values, ds.curve_lambda_c.values,
                       ds.curve_stationary.values))
    written = []
    for stem, ylabel in (("marginal", r"$\bar\nu$"), ("lambda", r"$\lambda_c / h$")):
        fig, ax = plt.subplots(figsize=(6.5, 5 if stem == "marginal" else 4.5))
        h_max = 30.0
        for source, line, h, nubar, lambda_c, stationary in points:
            y = nubar if stem == "marginal" else lambda_c / h
            h_max = max(h_max, float(np.nanmax(np.where(np.isfinite(y), h, np.nan), initial=0.0)) + 1)
            if line != "none":   # one line per branch, through its points in h order
                for row_h, row_y in zip(h, y):
                    keep = np.isfinite(row_y)
                    ax.plot(row_h[keep], row_y[keep], line, c="0.6", lw=1)
            for flag, marker, kind in ((0, "o", "propagating"), (1, "s", "stationary"), (2, "D", "continuum")):
                sel = (stationary == flag) & np.isfinite(y)
                if sel.any():
                    ax.plot(h[sel], y[sel], marker, ls="none", ms=4 if line != "none" else 6,
                            label=f"marginal, {kind} mode ({source})")
        if "curve_overtaken_re" in ds:   # followed margins where another mode is unstable ([marginal] check)
            y = ds.curve_nubar.values if stem == "marginal" else ds.curve_lambda_c.values / curve_h
            sel = np.isfinite(ds.curve_overtaken_re.values) & np.isfinite(y)
            if sel.any():
                ax.plot(curve_h[sel], y[sel], "kx", ms=8, label="another mode unstable there")
        if stem == "marginal":
            for name, (ph, pn) in PAPER_POINTS.items():
                ax.plot(ph, pn, "k+", ms=9)
                ax.annotate(name, (ph, pn), xytext=(4, 4), textcoords="offset points")
            ax.set_ylim(0, 0.45)
            ax.set_title(f"marginal stability ({title})", fontsize=9)
        else:
            ax.set_title(f"critical wavelength along the marginal curve ({title})", fontsize=9)
        ax.set_xlim(0, h_max)
        ax.set_xlabel(r"$h$ / $d$")
        ax.set_ylabel(ylabel)
        ax.legend(fontsize=8)
        written += _save(fig, f"{prefix}-{stem}")
    return written


def _mode_title(ds) -> str:
    sigma = complex(ds.sigma.values)
    return (f"h = {float(ds.attrs['h']):.2f} d, nubar = {ds.attrs['nubar']:.4f}, k = {ds.attrs['k']:g}/d, "
            f"e = {ds.attrs['e']:g}, phi = {ds.attrs['phi']:g}: sigma = {sigma.real:.5f} {sigma.imag:+.5f} i")


def eigenfunctions_figure(source):
    """Figure 7 from a mode file (a path or its Dataset): the real parts of the five eigenfunctions against z.
    Returns the Figure."""
    from ..stability.spectrum import FIELD_NAMES
    with _opened(source) as ds:
        h = float(ds.attrs["h"])
        fig = _figure(figsize=(5.5, 5))
        ax = fig.subplots()
        for name in FIELD_NAMES:
            ax.plot(ds[f"{name}_hat"].values.real, ds.z.values, label=rf"Re $\hat{{{TEX[name]}}}$")
        ax.axhline(h, ls=":", c="k", lw=0.8)
        ax.set_ylim(0, 2 * h)
        ax.set_xlabel(r"eigenfunction (max $|\hat w|$ = 1)")
        ax.set_ylabel(r"$z$ / $d$")
        ax.legend(fontsize=8)
        ax.set_title(_mode_title(ds), fontsize=8)
    return fig


def spectrum_figure(source):
    """From a spectrum or mode file (a path or its Dataset): the eigenvalues in the complex plane by kind and the
    continuous spectrum (a mode file: every eigenvalue met, and the mode starred). Returns the Figure."""
    import numpy as np

    from ..stability.spectrum import KINDS
    with _opened(source) as ds:
        mode = "spectrum_sigma" in ds
        values = (ds.spectrum_sigma if mode else ds.eigenvalues).values
        kinds = (ds.spectrum_kind if mode else ds.kind).values
        curve = [np.asarray(json.loads(c) if isinstance(c, str) else c, float)
                 for c in (ds.attrs["continuum_curve_real"], ds.attrs["continuum_curve_imag"])]
        fig = _figure(figsize=(6.5, 5))
        ax = fig.subplots()
        for code, kind in enumerate(KINDS):
            sel = kinds == code
            if sel.any():
                ax.plot(values[sel].real, values[sel].imag, "o", ms=4, label=kind)
        ax.plot(*curve, "k-", lw=3, alpha=0.3, label="continuous spectrum")
        if mode:
            sigma = complex(ds.sigma.values)
            ax.plot(sigma.real, sigma.imag, "r*", ms=12, label="this mode")
        ax.axvline(0, c="k", lw=0.5)
        ax.set_xlabel(r"Re $\sigma$ / $\sqrt{g/d}$")
        ax.set_ylabel(r"Im $\sigma$ / $\sqrt{g/d}$")
        ax.legend(fontsize=8)
        ax.set_title(_mode_title(ds) if mode else f"h = {ds.attrs['h']:.2f} d, nubar = {ds.attrs['nubar']:.4f}, "
                     f"k = {ds.attrs['k']:g}/d", fontsize=8)
    return fig


def plot_mode(path: str, prefix: str) -> list[str]:
    """From a mode file: the real parts of the five eigenfunctions against z (paper figure 7); the transverse
    velocity (v1, w1) as arrows with the free surface, and maps of u1, nu1, T1 (figures 8, 10, 12); mu(y) with
    w1 at the surface (figure 9); the spectrum in the complex plane by kind; the mechanism shares. PNG and PDF."""
    import numpy as np
    plt = _pyplot()
    written = []
    with _opened(path) as ds:
        title = _mode_title(ds)
        h = float(ds.attrs["h"])
        written += _save(eigenfunctions_figure(ds), f"{prefix}-eigenfunctions")

        y, zf = ds.y.values, ds.z_flow.values
        fig, axes = plt.subplots(2, 2, figsize=(11, 7), sharex=True, sharey=True)
        step_y, step_z = max(1, y.size // 24), max(1, zf.size // 20)
        ax = axes[0, 0]
        ax.quiver(y[::step_y], zf[::step_z], ds.v1.values[0, ::step_y, ::step_z].T,
                  ds.w1.values[0, ::step_y, ::step_z].T)
        ax.set_title(r"$(v_1, w_1)$ and the free surface", fontsize=9)
        maps = ((axes[0, 1], "u1", r"$u_1$"), (axes[1, 0], "nu1", r"$\nu_1$"), (axes[1, 1], "T1", r"$T_1$"))
        for ax, name, label in maps:
            c = ax.contourf(y, zf, ds[name].values[0].T, levels=21, cmap="RdBu_r")
            fig.colorbar(c, ax=ax)
            ax.set_title(label, fontsize=9)
        for ax in axes.ravel():
            ax.plot(y, ds.free_surface.values[0], "k-", lw=1.2)
            ax.set_ylim(0, zf[-1])
        for ax in axes[1]:
            ax.set_xlabel(r"$y$ / $d$")
        for ax in axes[:, 0]:
            ax.set_ylabel(r"$z$ / $d$")
        fig.suptitle(f"perturbed flow at t = 0 ({title}; surface: eps = {ds.attrs['eps']:.3g})", fontsize=8)
        written += _save(fig, f"{prefix}-fields")

        top = int(np.argmin(np.abs(zf - h)))
        fig, ax = plt.subplots(figsize=(7, 4))
        ax.plot(y, ds.mu.values[0], label=r"$\mu_1(y) = \int \nu_1\, dz$ / $d$")
        ax2 = ax.twinx()
        ax2.plot(y, ds.w1.values[0, :, top], "C1--", label=r"$w_1$ at $z = h$")
        ax.set_xlabel(r"$y$ / $d$")
        ax.set_ylabel(r"$\mu_1$ / $d$")
        ax2.set_ylabel(r"$w_1$ / $\sqrt{g d}$ (normalised)")
        ax.axhline(0, c="k", lw=0.5)
        fig.legend(fontsize=8, loc="upper right")
        ax.set_title(title, fontsize=8)
        written += _save(fig, f"{prefix}-surface")

        written += _save(spectrum_figure(ds), f"{prefix}-spectrum")

        fig, ax = plt.subplots(figsize=(7, 5))
        terms = [str(t) for t in ds.mechanism.values]
        share = ds.share.values
        pos = np.arange(len(terms))
        ax.barh(pos - 0.2, share.real, 0.4, label=r"Re (growth rate)")
        ax.barh(pos + 0.2, share.imag, 0.4, label=r"Im (frequency)")
        ax.set_yticks(pos, terms)
        ax.axvline(0, c="k", lw=0.6)
        ax.set_xlabel(r"share of $\sigma$ / $\sqrt{g/d}$")
        ax.legend(fontsize=8)
        ax.set_title(title, fontsize=8)
        written += _save(fig, f"{prefix}-mechanisms")
    return written
