"""Where the eigen-solves of the critical search go, by counts that do not depend on the machine's load.

  solves.py spectrum H NUBAR K              one default spectrum.compute
  solves.py relation H NUBAR [NUBAR ...]    critical._scan (the scan's dispersion relation and its maximum) per flow
  solves.py critical H [LO HI [N_SCAN]]     critical.along_thickness at H (window LO HI, default the whole one);
                                            under mpirun on COMM_WORLD, each rank's tally printed
  solves.py onset H                         onset.onset at H (the default run of `granslepc onset --h H`), as
                                            critical (its searches are critical.along_thickness)

Every shift-and-invert solve (eigensolvers.solve_sparse) and scout QZ (solve_dense without vectors) is tallied
by the search's stage that asked for it (scan relation, its k-maximisation, Brent's evaluations, the polish of
k_c, the reproduction check, a jump followed through) and by the kind of the mode it ended as in its spectrum
(physical, unresolved, spurious, continuum; "lost" where the solve's eigenvalue is none that the spectrum
reports or rejects): count, sum of n^1.5 (the cost of a banded LU and its solves, in units of n = 1000) and wall
seconds. A profile hook of this script only: the library is wrapped here, nothing in it is changed.

Measured (one process, this 2-core machine shared with other jobs, 2026-12-18; counts do not depend on the load):
relation 12.8 0.2288 0.2845 (the scan's two dense flows): 729 solves, sum 478, 62 scouts before spurious
candidates went unwalked and the k-maximisation honoured min_kept; 615, 359 and 53 after (the k-maximisation
125 -> 45 solves, 9 -> 0 scouts), the maxima unchanged (0.05406713 at k 0.26637; 0.010634989 + 0.0488858i at
k 0.149087). critical 12.8 0.07 0.1 2: 1415 solves, sum 329, 119 scouts either way (margin 0.084174); the
scouts took 52-55 % of the wall time (417-634 s at load 4-7), the 13 at n 225 alone a third. critical 12.8
0.28 0.32 2: 1082 -> 1054 solves, sum 1082 -> 1064 (margin 0.298181 either way), the root finder's
k-maximisations at n 2025-3038 over half the sum.
"""
import collections
import functools
import inspect
import logging
import sys
import time

import os

import numpy as np

from granslepc.flows import inverse
from granslepc.numerics import eigensolvers, petsc, threads
from granslepc.physics.model import Material
from granslepc.settings import DEFAULT
from granslepc.stability import spectrum
from granslepc.stability.problem import StabilityProblem
from granslepc.studies import critical, dispersion, jump, onset

threads.limit(1)
COMM = petsc.import_petsc()[0].COMM_WORLD
SIZE = COMM.getSize()

tally = collections.defaultdict(lambda: [0, 0.0, 0.0])   # (stage, what, kind) -> [count, sum (n/1000)^1.5, s]
stack, open_solves = [], []
VERBOSE = bool(os.environ.get("SOLVES_VERBOSE"))   # one line per spectrum: its modes, rejections and solves


def stage():
    outer = next((s for s in stack if s in ("scan", "brent", "polish", "reproduce", "through")), "other")
    return outer + ("/k-max" if "k-max" in stack else "")


def wrap(module, name, label=None):
    original = getattr(module, name)

    @functools.wraps(original)
    def wrapped(*args, **kwargs):
        tag = label
        if name == "_local":   # Brent's evaluations call it from evaluate, the polish from along_thickness
            tag = "brent" if any(f.function == "evaluate" for f in inspect.stack()[1:4]) else "polish"
        stack.append(tag)
        try:
            return original(*args, **kwargs)
        finally:
            stack.pop()
    setattr(module, name, wrapped)


def counted_sparse(original):
    def solve(A, B, n_fields, target, *args, **kwargs):
        start = time.perf_counter()
        pairs = original(A, B, n_fields, target, *args, **kwargs)
        n = A.shape[1] // n_fields
        open_solves.append([stage(), "solve", n, pairs.values, time.perf_counter() - start])
        return pairs
    return solve


def counted_dense(original):
    def solve(A, B, *args, **kwargs):
        start = time.perf_counter()
        pairs = original(A, B, *args, **kwargs)
        if kwargs.get("vectors", True) is False:
            n = A.shape[1] // 5
            open_solves.append([stage(), f"scout {n}", n, None, time.perf_counter() - start])
        return pairs
    return solve


def counted_compute(original):
    def compute(*args, **kwargs):
        mark = len(open_solves)
        result = original(*args, **kwargs)
        known = [(m.sigma, m.kind) for m in result.modes + result.rejected] + \
                [(s, m.kind) for m in result.rejected for _, s in m.evidence]
        for where, what, n, values, seconds in open_solves[mark:]:
            kind = "-"
            if values is not None:
                found = [complex(v.real, abs(v.imag)) for v in values]
                best = min(((abs(f - s) / max(abs(s), 1e-2), k) for f in found for s, k in known), default=None)
                kind = best[1] if best is not None and best[0] < 0.05 else "lost"
            entry = tally[(where, what, kind)]
            entry[0] += 1
            entry[1] += (n / 1000) ** 1.5
            entry[2] += seconds
        if VERBOSE:
            costs = collections.Counter((w, n) for w, what, n, v, _ in open_solves[mark:] if v is not None)
            print(f"compute k {result.problem.k:.5g} {result.info['source']} levels {result.info['n_levels']} "
                  f"scouts {result.info['scout_n']} | " + " ".join(f"{m.sigma:.5f}:{m.kind}" for m in result.modes)
                  + " | " + " ".join(f"{m.sigma:.4f}:{m.kind}{'(walk)' if m.evidence else ''}"
                                     for m in result.rejected) + f" | solves {sorted(costs.items())}", flush=True)
        del open_solves[mark:]
        return result
    return compute


def install():
    eigensolvers.solve_sparse = counted_sparse(eigensolvers.solve_sparse)
    eigensolvers.solve_dense = counted_dense(eigensolvers.solve_dense)
    spectrum.compute = counted_compute(spectrum.compute)
    for module, name, label in ((critical, "_scan", "scan"), (critical, "reproduced", "reproduce"),
                                (jump, "through", "through")):
        wrap(module, name, label)
    wrap(critical, "_local")
    wrap(dispersion, "maximise", "k-max")


def report(elapsed):
    print(f"{'stage':<18} {'what':<10} {'kind':<11} {'count':>6} {'sum (n/1e3)^1.5':>16} {'s':>8}")
    totals = collections.defaultdict(lambda: np.zeros(3))
    for (where, what, kind), (count, cost, seconds) in sorted(tally.items()):
        print(f"{where:<18} {what:<10} {kind:<11} {count:>6} {cost:>16.2f} {seconds:>8.1f}")
        totals[what.split()[0]] += (count, cost, seconds)
    for what, (count, cost, seconds) in totals.items():
        print(f"total {what}: {int(count)} solves, sum (n/1e3)^1.5 {cost:.2f}, {seconds:.0f} s")
    print(f"wall {elapsed:.0f} s, this process's CPU {time.process_time():.0f} s (the load-independent time)")


if __name__ == "__main__":
    if VERBOSE:
        logging.basicConfig(level=logging.INFO, format="%(name)s: %(message)s")
    install()
    if len(sys.argv) < 3:
        raise SystemExit(__doc__)
    mode, args = sys.argv[1], [float(a) for a in sys.argv[2:]]
    start = time.perf_counter()
    if mode == "spectrum":
        s = spectrum.compute(StabilityProblem(inverse.solve(Material(), args[0], args[1]), args[2]))
        print("modes " + ", ".join(f"{m.sigma.real:.10f} {m.sigma.imag:+.10f}i {m.kind}" for m in s.modes))
    elif mode == "relation":
        for nubar in args[1:]:
            k, sigma, kind, at_edge, _ = critical._scan(inverse.solve(Material(), args[0], nubar),
                                                        dispersion.Problem(), 2, DEFAULT, None)
            print(f"h {args[0]:g} nubar {nubar:g}: max Re sigma {sigma.real:.8g} {sigma.imag:+.6g}i at k {k:.6g} "
                  f"({kind}{', at edge' if at_edge else ''})")
    elif mode == "critical":
        window = tuple(args[1:3]) if len(args) >= 3 else critical.NUBAR_WINDOW
        n_scan = int(args[3]) if len(args) >= 4 else critical.N_SCAN
        c = critical.along_thickness(Material(), args[0], window=window, n_scan=n_scan, comm=COMM)
        if COMM.getRank() == 0:
            print(f"critical h {args[0]:g}: verdict {c.verdict}")
            for m in c.marginal:
                print(f"  margin nubar {m.nubar:.6f}: k_c {m.k_c:.5g}, Im sigma {m.sigma_im:.5g}, {m.kind}")
    elif mode == "onset":
        o = onset.onset(Material(), args[0], comm=COMM)
        if COMM.getRank() == 0:
            print(f"onset h {args[0]:g}: {o.verdict}, theta_onset {o.theta_deg:.6f} deg at nubar {o.nubar:.6f}, "
                  f"k_c {o.k_c:.5g}, Im sigma {o.sigma_im:.5g}; searched {o.searched}")
    else:
        raise SystemExit(__doc__)
    for rank in range(SIZE):   # each rank's own solves (mpirun: the critical search's are dealt over the ranks)
        if rank == COMM.getRank():
            if SIZE > 1:
                print(f"== rank {rank} of {SIZE}")
            report(time.perf_counter() - start)
        COMM.barrier()
