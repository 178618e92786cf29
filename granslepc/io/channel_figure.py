"""The figure of a W-sweep (a sweep job's [channel], issue 25): Re and Im sigma of the channel modes nearest the
target against the width over the thickness, W / h, one colour per flow of the job's grid; physical modes filled,
unresolved ones open, the largest physical Re sigma at each width joined by a line."""
from __future__ import annotations

import numpy as np

from ..stability.channel import KINDS


def growth_against_width(width, sigma, kind, h, labels, title: str = ""):
    """A matplotlib Figure of two panels (Re sigma, Im sigma) against width / h. Plain arrays: width (n_w,) in d;
    sigma (flows, n_w, modes) complex, NaN where there is no mode; kind (the same shape) codes of channel.KINDS,
    -1 none; h (flows,) the flows' thicknesses; labels (flows,) their legend entries."""
    from matplotlib.figure import Figure
    fig = Figure(figsize=(6.5, 6.0))
    re_ax, im_ax = fig.subplots(2, 1, sharex=True)
    physical = KINDS.index("physical")
    for i, (s, codes, thickness, label) in enumerate(zip(sigma, kind, h, labels)):
        x = np.broadcast_to(np.asarray(width, float)[:, None] / thickness, s.shape)
        for ax, part in ((re_ax, s.real), (im_ax, np.abs(s.imag))):
            for code, fill in ((physical, f"C{i}"), (1 - physical, "none")):
                sel = codes == code
                ax.plot(x[sel], part[sel], "o", ms=5, mec=f"C{i}", mfc=fill,
                        label=f"{label}: {KINDS[code]}" if ax is re_ax and sel.any() else None)
        best = np.where(codes == physical, s.real, -np.inf).max(axis=1)
        re_ax.plot(x[:, 0], np.where(np.isfinite(best), best, np.nan), "-", c=f"C{i}", lw=1)
    re_ax.axhline(0, c="k", lw=0.5)
    re_ax.set_ylabel(r"Re $\sigma$ / $\sqrt{g/d}$")
    im_ax.set_ylabel(r"|Im $\sigma$| / $\sqrt{g/d}$")
    im_ax.set_xlabel(r"channel width $W / h$")
    re_ax.legend(fontsize=7)
    re_ax.set_title(title, fontsize=9)
    return fig


def width_figure(ds):
    """growth_against_width of a sweep Dataset with channel_sigma: its flows (the [flows] grid, flattened), widths
    and modes, each flow labelled by its h and nubar."""
    grid = ds.channel_sigma.shape[:2]
    flows = int(np.prod(grid))
    h = ds.h_value.values.reshape(flows)
    labels = [f"h {a:.3g}, nubar {b:.3g}" for a, b in zip(h, ds.nubar_value.values.reshape(flows))]
    modes = ds.channel_sigma.shape[2:]
    sigma = ds.channel_sigma.values.reshape(flows, *modes)
    kind = ds.channel_kind.values.reshape(flows, *modes)
    title = (f"channels, {ds.channel_sidewalls.values} sidewalls, kx = {float(ds.channel_kx):g}; "
             f"n_y {int(ds.channel_n_y)} x n_z {int(ds.channel_n_z)}")
    return growth_against_width(ds.width.values, sigma, kind, h, labels, title)
