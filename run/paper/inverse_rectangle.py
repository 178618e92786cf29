"""The inverse map (h, nubar) -> (theta, nu0(0)) over the rectangle of the paper's figures (h 1..30,
nubar 0.02..0.4), from the atlas guess: per point the flow found or the no-steady-flow report, and the time.
Points are split over MPI ranks (granslepc.parallel); each rank builds the guess atlas once.
Usage: [mpirun -n N] python inverse_rectangle.py OUT.json [--e 0.6] [--phi 0.05]
"""
import argparse
import json
import time

import numpy as np

from granslepc import parallel
from granslepc.flows import inverse
from granslepc.flows.baseflow import NoSteadyFlow
from granslepc.physics.model import Material

H = (1.5, 3.0, 6.0, 10.0, 15.0, 20.0, 25.0, 30.0)
NUBAR = (0.02, 0.05, 0.1, 0.15, 0.2, 0.25, 0.3, 0.35, 0.4)


def invert(material, target):
    h, nubar = target
    start = time.perf_counter()
    try:
        flow = inverse.solve(material, h, nubar)
        out = {"theta_deg": flow.theta_deg, "nu_wall": flow.nu_wall, "h_found": flow.h, "nubar_found": flow.nubar}
    except NoSteadyFlow as exc:
        out = {"no_steady_flow": str(exc)}
    return {"h": h, "nubar": nubar, "seconds": time.perf_counter() - start, **out}


def main():
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("output")
    p.add_argument("--e", type=float, default=0.6)
    p.add_argument("--phi", type=float, default=0.05)
    a = p.parse_args()
    material = Material(e=a.e, phi=a.phi)
    comm = parallel.world()
    targets = [(h, nubar) for h in H for nubar in NUBAR]
    rows = parallel.run(lambda t: invert(material, t), targets, comm, "inverse map")
    if comm is None or comm.Get_rank() == 0:
        with open(a.output, "w") as fh:
            json.dump({"e": a.e, "phi": a.phi, "points": rows}, fh, indent=1)
        table = np.full((len(H), len(NUBAR)), "", dtype=object)
        for r in rows:
            cell = f"{r['theta_deg']:.3f}" if "theta_deg" in r else "none"
            table[H.index(r["h"]), NUBAR.index(r["nubar"])] = f"{cell} ({r['seconds']:.0f} s)"
        print("| h \\ nubar | " + " | ".join(map(str, NUBAR)) + " |\n" + "|---" * (len(NUBAR) + 1) + "|")
        for i, h in enumerate(H):
            print(f"| {h} | " + " | ".join(table[i]) + " |")


if __name__ == "__main__":
    main()
