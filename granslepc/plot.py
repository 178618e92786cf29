"""PNG of a base flow and the leading eigenfunctions (matplotlib, headless)."""
from __future__ import annotations


def plot_demo(spectrum, path: str) -> str:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    flow = spectrum.problem.baseflow
    z = spectrum.disc.z
    zmax = min(z[-1], 3 * flow.h)
    prof = flow.profiles(z)
    fig, axes = plt.subplots(1, 4, figsize=(14, 4), sharey=True)
    for ax, key, label in zip(axes[:3], ("nu0", "u0", "T0"), (r"$\nu_0$", r"$u_0$", r"$T_0$")):
        ax.plot(prof[key], z)
        ax.set_xlabel(label)
    axes[0].set_ylabel("z / d")
    axes[0].axhline(flow.h, ls=":", c="k")
    modes = spectrum.physical or spectrum.modes
    if modes:
        m = modes[0]
        for field, name in zip(m.fields, ("nu", "u", "v", "w", "T")):
            axes[3].plot(field.real, z, label=rf"Re $\hat{{{name}}}$")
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
