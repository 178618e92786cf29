"""Summary of run/bench/sweep: wall time per rank count, parallel efficiency, and the time of each task
(followed branches of [marginal], critical searches per h, flows per grid point), the marginal points, and
whether the 1-rank and 2-rank files hold the same results."""
import json
import os
import sys

import numpy as np
import xarray as xr


def main(folder):
    walls = {}
    for line in open(os.path.join(folder, "times")):
        ranks, start, end = line.split()
        walls[int(ranks)] = float(end) - float(start)
    for ranks, wall in sorted(walls.items()):
        eff = walls[1] / (ranks * wall)
        print(f"{ranks} rank(s): wall {wall:.1f} s, parallel efficiency {eff:.2f}")
    ds = xr.open_dataset(os.path.join(folder, "ranks1.h5"), engine="h5netcdf")
    seconds = json.loads(ds.attrs.get("task_seconds", "{}"))
    for task, s in sorted(seconds.items(), key=lambda kv: int(kv[0])):
        print(f"task {task}: {s:.1f} s")
    if "marginal_nubar" in ds:
        for h, verdict, nubar, lam in zip(ds.h_critical.values, ds.verdict.values, ds.marginal_nubar.values,
                                          ds.marginal_lambda_c.values):
            print(f"h {h:5.1f}: {verdict:9s} marginal nubar {nubar} lambda_c/h {lam / h}")
    if "curve_nubar" in ds:
        for i in ds.margin.values:
            for h, nubar, lam, ev in zip(ds.h_curve.values, ds.curve_nubar.values[i], ds.curve_lambda_c.values[i],
                                         ds.curve_evaluations.values[i]):
                if np.isfinite(nubar):
                    print(f"margin {i}, h {h:6.3f}: nubar {nubar:.6f} lambda_c/h {lam / h:6.2f} ({ev} flows)")
            print(f"margin {i}: {[str(m) for m in ds.curve_message.values[i]]}")
    b = xr.open_dataset(os.path.join(folder, "ranks2.h5"), engine="h5netcdf")
    same = all(np.array_equal(ds[v].values, b[v].values, equal_nan=ds[v].dtype.kind in "fc") for v in ds.data_vars
               if v.startswith(("marginal", "curve")) or v in ("sigma", "verdict"))
    print(f"1-rank and 2-rank marginal results identical: {same}")


if __name__ == "__main__":
    main(sys.argv[1])
