"""Grid benchmark: |sigma(n) - sigma_ref| against n on the Malik and the adapted grids (FD order 8), for the
rightmost isolated modes of point B and of two thick flows; sigma_ref: the adapted grid at the largest n.

  grid.py [B|h16|h30 ...]   (default: all three) one table per flow and mode; order: log of the error ratio
                            over log of the n ratio between successive rows
"""
import sys

import numpy as np

from granslepc.flows import baseflow
from granslepc.numerics import eigensolvers, threads
from granslepc.physics.model import Material
from granslepc.stability import domain
from granslepc.stability.problem import StabilityProblem

threads.limit(1)   # one BLAS thread per process, as the CLI (granslepc.numerics.threads)

# (theta, nu0(0)) from inverse.solve, k, and the modes (from spectrum.dense pictures at n 200 and 300)
FLOWS = {"B": ((21.27094330197979, 0.06148000864613681), 0.2, [0.0589806 + 0.0716661j]),          # h 12.8, 0.13
         "h16": ((21.984196640751794, 0.04032971212099576), 0.2, [-0.0506 + 0.0901j, -0.1295 + 0.3022j]),
         "h30": ((22.642116034424763, 0.014208774017181978), 0.2, [0.115033 + 0.034838j, -0.054624 + 0.421938j])}
NS = (200, 300, 450, 675, 1000, 1500)
N_REF = 2250


def sigma(setup, n, target):
    _, A, B, _ = setup.matrices(n)
    values = eigensolvers.solve_sparse(A, B, 5, target=target, nev=1).values
    return complex(values[np.argmin(np.abs(values - target))])


def table(name):
    (theta, nu_wall), k, modes = FLOWS[name]
    p = StabilityProblem(baseflow.solve(Material(), theta, nu_wall), k, real=True)
    setups = {g: domain.Setup.of(p, "fd", 8, None, None, g) for g in domain.GRIDS}
    for target in modes:
        ref = sigma(setups["adapted"], N_REF, target)
        print(f"\n{name} (h {p.baseflow.h:.4g}, nubar {p.baseflow.nubar:.4g}, k {k}): mode {ref:.10f} "
              f"(adapted, n {N_REF})\n     n  " + "  ".join(f"{g:>16s}" for g in domain.GRIDS), flush=True)
        errors = {g: [abs(sigma(s, n, target) - ref) for n in NS] for g, s in setups.items()}
        for i, n in enumerate(NS):
            cells = []
            for g in domain.GRIDS:
                e = errors[g]
                order = np.log(e[i - 1] / e[i]) / np.log(n / NS[i - 1]) if i else np.nan
                cells.append(f"{e[i]:8.1e} ({order:4.1f})")
            print(f"  {n:5d}  " + "  ".join(cells), flush=True)


if __name__ == "__main__":
    for name in sys.argv[1:] or FLOWS:
        table(name)
