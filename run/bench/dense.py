"""Dense-flow benchmark (issue "Dense and thick flows resolved"): the default mode finder at dense and thick
flows, each reported mode confirmed by the second, independent discretization (multi-domain Chebyshev, 'mdcheb',
aimed at the FD modes), and the critical search of h 12.8.

  dense.py modes [CASE ...]   per case: the default spectrum.compute (time, levels, modes with error and kind),
                              then mdcheb near each physical mode: |sigma_fd - sigma_mdcheb| (cases: CASES)
  dense.py critical [H]       critical.along_thickness at H (default 12.8) on the ranks of mpirun: time, margins
Flows by (h, nubar) from the shipped guess table. Under mpirun the modes' solves are distributed, the critical
search's flows handed to the free ranks (rank 0 prints).
Measured: critical 12.8 on 2 ranks 1782 s (2026-12-18, load average 3-4.7 on the 2 cores, the run's two ranks
among it; 24.8 min lightly shared before the solves of run/bench/solves.py were cut): margins 0.084174 (k_c
0.15541) and 0.298190 (k_c 0.13875), both propagating; the wall times are too load-dependent to compare.
With the scanned flows and the sign changes dealt over the 2 ranks (each rank solving alone; measured with
run/bench/solves.py critical 12.8, the same search): 1952 s at load 6-10, each rank given ~24 % of a core (7.7
CPU min per rank); rank 0 2987 solves and 240 scouts (927 s in scouts), rank 1 1500 and 118 (490 s): rank 0
got the two costly roots. Margins 0.084174 (k_c 0.16893, Im sigma 0.080438: not the maximum over k, a fresh
spectrum at that flow gives Re sigma -1.9e-4 there and -2e-7 at k 0.15541; one rank over the same two scanned
flows, 0.0616 and 0.1173, gives 0.084174 at k_c 0.15694: the root finder's k depends on its path, the stable
neighbour's maximum lying at the long-wave end; not yet traced further) and 0.298190 (k_c 0.13875).
A reduced search (tests/test_mpi's h 12.8 case: window 0.082-0.087, 3 k, n 200) on 2 ranks: 98-123 s
(35 CPU s per rank) distributed, 48-58 s (17-18) dealt, at load 6-8.
On the idle machine (2026-12-18, load average 2.0: the run's own two ranks; commit 070df31, dealt, with the mode
finder's two refinement rules): critical 12.8 on 2 ranks **414 s** (6.9 min, 820 CPU s, peak RSS 278 MiB per
rank), margins 0.084174 (k_c 0.15541, Im sigma 0.077513) and 0.298190 (k_c 0.13875, Im sigma 0.051619), both
propagating: the goal of 300 s is not met.
Then (wp-speed, 2026-12-22, counted with run/bench/solves.py on the shared machine, load 4-7: wall times
meaningless, CPU times and counts not): the scouts' QZ replaced by the standard eigenproblem of (A - B)^-1 B
(eigensolvers.pencil_values, 4-12x faster at n 100-225, the same eigenvalues to rounding); each sign change
settled from the scanned flows and its own evaluations only (no result depends on the dealing); the scanned
relations and the sign changes handed to whichever rank is free. solves.py critical 12.8 0.07 0.1 2 (serial):
1415 solves (sum (n/1e3)^1.5 329), 119 scouts taking 166 s of 326 s wall, 161 CPU s before; 1403 (324), the
119 scouts 27 s of 159 s, 91 CPU s after; margin 0.084174 both, k_c 0.15542 -> 0.15541 (within the polish's
K_RTOL). mpirun -n 2 solves.py critical 12.8 with the scouts and the fix, statically dealt: margins 0.084174
(k_c 0.15541, Im 0.077513) and 0.298190 (k_c 0.13874, Im 0.05162: docs 0.13875, within K_RTOL); 563 CPU s for
both ranks (820 before), but rank 1 had 3027 solves (sum 1393) and 239 scouts, rank 0 1516 (1069) and 119: the
idle wall time is about rank 1's share. Handed to the free ranks (commit 871215d): the same margins and digits;
rank 0 1680 solves (sum 1313) and 120 scouts, 241 s in them, rank 1 2863 (1149) and 238, 359 s (the dilute
root's evaluations where the stable side's maximum lies at the long-wave end take whole relations); 732 s wall
at load 4-5, 296 CPU s per rank (MPI's waits spin: a rank's CPU time runs to the end), 591 in all against 820:
about 300 s on 2 idle ranks by that measure, not timed there.
On the idle machine (2026-12-22 16:00, load average 1.6-2.0: the run's own ranks; commit 480f703): critical 12.8
on 2 ranks **331 s** (5.5 min; 658 CPU s, MPI's waits spinning; peak RSS 343 MiB), margins 0.084174 (k_c 0.15541,
Im sigma 0.077513) and 0.298190 (k_c 0.13874, Im sigma 0.05162), both propagating: 20 % faster than 414 s, the
goal of 300 s not met. Again at 17:49 (commit f2a330f: with the shift test of unresolved modes and the grid's
core floor 1e-6 z_h): **336 s**, the same margins and digits, peak RSS 322 MiB.
A climb in k (dispersion.climb, steps 0.05) for the root finder's evaluations instead of Brent's bounded search
was tried and dropped: on the reduced search 286 -> 232 k-maximisation solves but 38 -> 44 in the polish, 1355
solves in all, 95 CPU s (no gain measurable), the same margin.
Then (wp-speed, 2026-12-24, the shared machine at load 5-10: wall times meaningless; commits 871e6fc, fc7f4d8):
profiled (cProfile, solves.py critical 12.8 0.07 0.1 2, serial): of 256 s, 66 in SLEPc's solves, 36 in the
scouts' eigenvalues, 59 in assembling matrices (627 assemblies for 508 levels' solves, most at an n already
assembled), 25 in the eigenfunctions' spline correlation, 27 in base flows; and two whole relations (~540 solves,
~50 scouts) paid by Brent's evaluations on the stable side, whose neighbour's maximum lies at the long-wave end of
the k range. Now each Setup assembles once per n, the correlation fits one spline, and such an evaluation is
rated at that end's k by one continued spectrum (critical._edge). The reduced search, main then this branch, one
after the other: 1487 -> 966 solves (sum (n/1e3)^1.5 354 -> 229), 119 -> 63 scouts, 126 -> 80 CPU s; margin
0.084174, k_c 0.15541 either way. mpirun -n 2 solves.py critical 12.8 (fc7f4d8, load 5-10): the same margins
and digits (0.084174, k_c 0.15541, Im sigma 0.077513; 0.298190, k_c 0.13874, Im sigma 0.05162); rank 0 1880
solves (sum 1418) and 120 scouts, rank 1 2234 (1126) and 153 (871215d: 1680 (1313) and 120, 2863 (1149) and
238): 4114 solves and 273 scouts in all, against 4543 and 358; 320 CPU s per rank (MPI's waits spin).
Main (0236306) and this branch side by side, 2 ranks each (load 5-7): main rank 0 1880 solves (sum 1418) and
120 scouts, rank 1 3072 (1243) and 238, 420 CPU s per rank, 2495 s wall; this branch rank 0 the same, rank 1
2234 (1126) and 153, 323 CPU s per rank, 2207 s wall; the same margins and digits. 23 % fewer CPU s: on 2 idle
ranks about 331 x 323 / 420 = 255 s by that ratio; rank 0 (the dense root) now the longer one.
Timed on the idle machine (2026-12-24, commit 1a9cd5a, load 1.4 before, 2.0 after: the run's own ranks):
`mpirun -n 2 dense.py critical 12.8` **316 s** (315 CPU s per rank): margins 0.084174 (k_c 0.15541, Im sigma
0.077513) and 0.298190 (k_c 0.13874, Im sigma 0.05162), propagating. The CPU ratio overestimated the gain (the
fixed costs, base flows and scans, did not shrink): 336 -> 316 s, the 300 s goal not met.
A serial cProfile of the search (2026-12-24, loaded machine) put 355 of 1397 s in base flows, 263 s of them in
inverse.line: the 8 scanned flows, continued one from the last on every rank before the relations were handed
out (56 CPU s at h 12.8 unprofiled; 47 s solving each from the guess table). Each scanned flow is now solved
from the table by the rank that computes its relation: `mpirun -n 2 dense.py critical 12.8` **266 s** on the
idle machine (load 0.9 before, 2.0 after; 266 CPU s per rank): margins 0.084174 (k_c 0.15541, Im sigma
0.077514) and 0.298190 (k_c 0.13874, Im sigma 0.05162), propagating: the 300 s goal is met.
2026-12-25, idle machine: with the settled grid and two finder fixes (commit 1d91b64) 202 s (202 CPU s per rank);
with the mdcheb scout beside FD's (it holds modes that FD's scout at 100-225 points does not, e.g. h 30, nubar
0.25, k 0.0579's second mode) 244 s (243 CPU s per rank); with stalled modes followed to n 2025 (commit 1c4dbf0)
262 s (261 CPU s per rank); the same margins and digits. `dense.py modes`: dense-h16
6.0 s (was 5.8), stationary-h12.8 3.4 (3.2), thick-h30 4.3 (3.4), the same modes.
Later that day (the density unknown scaled by sqrt(nu0^2 + nu0'^2), the dense solves equilibrated, lost candidates
keeping their tries and the raised scout's candidates among them; commit after d0372f7): 214 s (214 CPU s per
rank), the same margins and digits (k_c 0.13874); `dense.py modes`: dense-h16 6.6 s, stationary-h12.8 3.6,
thick-h30 4.1, B 3.4, the same modes to the printed digits.
Then (commit 8f57a95: the dense shift-and-invert's fixed start vector, the lost candidates from the highest scout
and right of the nev-th reported mode): 265 s (264 CPU s per rank), the same margins; 82c65da timed beside it the
same day: 238 s (the machine about 10 % slower than the day before). `dense.py modes`: dense-h16 5.5 s,
stationary-h12.8 4.0, thick-h30 4.5, B 4.3, the same modes, errors and mdcheb differences to the printed digits.
"""
import sys
import time

from granslepc.flows import inverse
from granslepc.numerics import petsc, threads
from granslepc.physics.model import Material
from granslepc.settings import Settings
from granslepc.stability import spectrum
from granslepc.stability.problem import StabilityProblem
from granslepc.studies import critical

threads.limit(1)   # one BLAS thread per process, as the CLI (granslepc.numerics.threads)

PETSc, SLEPc = petsc.import_petsc()
REAL = petsc.real_scalars()
RANK, SIZE = PETSc.COMM_WORLD.getRank(), PETSc.COMM_WORLD.getSize()
CASES = {"dense-h16": (16.0, 0.3, 0.2), "stationary-h12.8": (12.8, 0.224, 0.27), "thick-h30": (30.0, 0.1, 0.2),
         "B": (12.8, 0.13, 0.2)}
MDCHEB_N = 320


def say(text):
    if RANK == 0:
        print(text, flush=True)


def bench_modes(names):
    say(f"| case | h | nubar | k | default run (s) | n levels | mode | error | kind | mdcheb n {MDCHEB_N}: "
        "|sigma_fd - sigma_mdcheb| |")
    say("|---|---|---|---|---|---|---|---|---|---|")
    for name in names:
        h, nubar, k = CASES[name]
        problem = StabilityProblem(inverse.solve(Material(), h, nubar), k, real=REAL)
        problem.coefficients([0.0])   # the generated code loaded before the clock starts
        start = time.perf_counter()
        fd = spectrum.compute(problem, comm=PETSc.COMM_WORLD)
        elapsed = time.perf_counter() - start
        physical = [m.sigma for m in fd.modes if m.physical]
        check = spectrum.compute(problem, near=physical, comm=PETSc.COMM_WORLD,
                                 settings=Settings(method="mdcheb", n=MDCHEB_N)) if physical else None
        for i, m in enumerate(fd.modes):
            other = (min(check.modes, key=lambda c: abs(c.sigma - m.sigma)) if check and check.modes and
                     m.physical else None)
            agree = f"{abs(other.sigma - m.sigma):.1e} ({other.kind})" if other else "-"
            first = f"| {name} | {h:g} | {nubar:g} | {k:g} | {elapsed:.1f} | {fd.info['n_levels']} |" if i == 0 \
                else "| | | | | | |"
            say(f"{first} {m.sigma.real:.10f} {m.sigma.imag:+.10f}i | {m.error:.1e} | {m.kind} | {agree} |")


def bench_critical(h):
    start = time.perf_counter()
    c = critical.along_thickness(Material(), h, comm=PETSc.COMM_WORLD)
    cpu = PETSc.COMM_WORLD.tompi4py().allgather(time.process_time())   # each rank's: the load-independent time
    say(f"critical h {h:g} on {SIZE} rank(s): {time.perf_counter() - start:.0f} s, CPU "
        f"{' + '.join(f'{t:.0f}' for t in cpu)} s, verdict {c.verdict}")
    for m in c.marginal:
        say(f"  margin nubar {m.nubar:.6f}: k_c {m.k_c:.5g}, Im sigma {m.sigma_im:.5g}, {m.kind}")
    for j in c.jumps:
        say(f"  jump {j}")


if __name__ == "__main__":
    mode, args = sys.argv[1], sys.argv[2:]
    if mode == "modes":
        bench_modes(args or list(CASES))
    elif mode == "critical":
        bench_critical(float(args[0]) if args else 12.8)
    else:
        raise SystemExit(__doc__)
