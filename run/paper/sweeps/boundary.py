"""Markdown table of the stationary/propagating boundary from sweep files of dispersion relations over (h, nubar)
(run/paper/sweeps/stationary-boundary.toml): per flow the task's status, the most dangerous physical mode
(k_max, max Re sigma, Im sigma, its error, whether k_max is an end of the k list) and what it says: stationary
(|Im sigma| < 1e-6) or propagating where it grows, stable where every k kept a physical mode and none grows,
undetermined where some k kept none (the task is `not converged`) and the physical ones are stable.

  .venv/bin/python run/paper/sweeps/boundary.py boundary.h5 [more.h5 ...]   (rows of later files replace earlier)
"""
import sys

import numpy as np
import xarray as xr

STATIONARY = 1e-6   # |Im sigma| below this: stationary


def rows(path: str) -> dict:
    ds = xr.open_dataset(path, engine="h5netcdf")
    statuses = ds.status.attrs["flag_meanings"].split()
    out = {}
    for i, h in enumerate(ds.h.values):
        for j, nubar in enumerate(ds.nubar.values):
            status = statuses[int(ds.status.values[i, j]) + 1].replace("_", " ")
            if status in ("no steady flow", "missing", "failed"):
                out[(float(h), round(float(nubar), 4))] = [f"{h:g}", f"{nubar:.2f}", status] + [""] * 6
                continue
            growth, im = float(ds.growth_max.values[i, j]), float(ds.frequency_max.values[i, j])
            if not np.isfinite(growth):
                verdict = "undetermined (no physical mode)"
            elif growth > 0:
                verdict = "stationary" if abs(im) < STATIONARY else "propagating"
            else:
                verdict = "stable" if status == "done" else "undetermined (some k unresolved)"
            out[(float(h), round(float(nubar), 4))] = [
                f"{h:g}", f"{nubar:.2f}", status, f"{float(ds.k_max.values[i, j]):.4f}", f"{growth:+.6f}",
                f"{abs(im):.6f}", f"{float(ds.error_max.values[i, j]):.0e}", f"{int(ds.at_edge_max.values[i, j])}",
                verdict]
    return out


def table(paths) -> str:
    merged = {}
    for path in paths:
        merged.update(rows(path))
    lines = ["| h | nubar | status | k_max | max Re sigma | Im sigma | error | at edge | most dangerous |",
             "|---|---|---|---|---|---|---|---|---|"]
    return "\n".join(lines + ["| " + " | ".join(merged[key]) + " |" for key in sorted(merged)])


if __name__ == "__main__":
    print(table(sys.argv[1:]))
