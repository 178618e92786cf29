"""Command line: granslepc {info, baseflow, spectrum, mode, dispersion, critical, sweep, atlas, plot, demo}.

Exit codes (EXIT_CODES, also in --help): 0 done; 1 internal error; 2 bad input (nothing written); 3 no steady
flow; 4 no physical mode converged (spectrum without --allow-partial, mode); 5 every task of a sweep failed;
129 SIGHUP, 130 Ctrl-C (SIGINT), 131 SIGQUIT, 143 SIGTERM (under MPI a signal to any one rank ends every rank).

PETSc/SLEPc options (-eps_*, -st_*, -pc_*, -ksp_*, -mat_*, -log_view, ...) anywhere on the line are passed
to PETSc's options database.
"""
from __future__ import annotations

import argparse
import contextlib
import functools
import json
import logging
import os
import signal
import sys
import time

from . import __version__, files, petsc_env, results, threads, validate
from .errors import InputError

PETSC_PREFIXES = ("-eps_", "-st_", "-pc_", "-ksp_", "-mat_", "-log", "-options_", "-malloc", "-info", "-bv_", "-ds_",
                  "-rg_", "-fn_")
SECOND_SAY = 2.0   # s a rank other than 0 waits before it reports an internal error (rank 0 may report it first)
DEMO = {"e": 0.6, "phi": 0.05, "h": 12.8, "nubar": 0.13, "k": 0.2, "guess": (21.27, 0.0615)}


def _is_number(text: str) -> bool:
    try:
        complex(text.replace("i", "j"))
    except ValueError:
        return False
    return True


def _split_petsc(argv):
    """(granslepc arguments, PETSc options with their values); a value may be negative or complex."""
    ours, petsc = [], []
    i = 0
    while i < len(argv):
        if argv[i].startswith(PETSC_PREFIXES):
            petsc.append(argv[i])
            if i + 1 < len(argv) and (not argv[i + 1].startswith("-") or _is_number(argv[i + 1])):
                i += 1
                petsc.append(argv[i])
        else:
            ours.append(argv[i])
        i += 1
    return ours, petsc


def _pop_option(petsc_argv: list, name: str):
    """Remove `name` and its value from the PETSc options; return the value (None where absent)."""
    if name not in petsc_argv:
        return None
    i = petsc_argv.index(name)
    value = petsc_argv[i + 1] if i + 1 < len(petsc_argv) and _is_number(petsc_argv[i + 1]) else None
    if value is None:
        raise InputError(f"{name} needs a number, e.g. {name} -0.03+0.06i")
    del petsc_argv[i:i + 2]
    return value


def _material_only(p):
    from .model import BULK_VISCOSITIES, PAPER_TYPOS, RADIAL_DISTRIBUTIONS
    g = p.add_argument_group("material (paper section 2)")
    g.add_argument("--e", type=float, default=0.6, help="restitution coefficient, 0 < e <= 1 (default 0.6)")
    g.add_argument("--e-w", type=float, default=None, help="particle-wall restitution (default: e)")
    g.add_argument("--phi", type=float, default=0.05, help="specularity coefficient phi of the wall (default 0.05)")
    g.add_argument("--nu-m", type=float, default=0.6, help="maximum solid fraction (default 0.6)")
    g.add_argument("--g0", default="lun-savage", choices=RADIAL_DISTRIBUTIONS,
                   help="radial distribution g0 (default lun-savage)")
    g.add_argument("--bulk-viscosity", default="table1", choices=BULK_VISCOSITIES,
                   help="f0: table1 (the paper's, default) or lun (Lun et al. 1984)")
    g.add_argument("--paper-typo", action="append", default=[], dest="paper_typos", choices=sorted(PAPER_TYPOS),
                   help="use this printed (erroneous) equation of the paper instead of the derived one, to test "
                        "what the paper's code may have carried (repeatable; default: none, the physics)")
    p.add_argument("--json", action="store_true", help="print a JSON summary")


def _material_args(p):
    _material_only(p)
    b = p.add_argument_group("base flow: either --theta and --nu-wall, or --h and --nubar")
    b.add_argument("--theta", type=float, help="inclination of the plane")
    b.add_argument("--nu-wall", type=float, help="density at the plane nu0(0), below nu_m")
    b.add_argument("--h", type=float, help="flow thickness (where the density falls to 1%% of its maximum)")
    b.add_argument("--nubar", type=float, help="mean density over [0, h]")
    b.add_argument("--guess", type=float, nargs=2, metavar=("THETA", "NU_WALL"),
                   help="starting point (theta, nu_wall) of the (h, nubar) inversion (default: the shipped table)")
    b.add_argument("--tol", type=float, default=1e-8, help="relative tolerance on (h, nubar) (default 1e-8)")


def _atlas_args(p):
    _material_only(p)
    g = p.add_argument_group("grid of (theta, nu0(0)) and root finding")
    g.add_argument("--theta-range", type=float, nargs=2, default=(10.0, 35.0), metavar=("MIN", "MAX"),
                   help="angles in degrees (default 10 35)")
    g.add_argument("--n-theta", type=int, default=26, help="grid angles (default 26)")
    g.add_argument("--nu-wall-range", type=float, nargs=2, default=(0.003, 0.55), metavar=("MIN", "MAX"),
                   help="wall densities nu0(0), log-spaced (default 0.003 0.55)")
    g.add_argument("--n-nu-wall", type=int, default=16, help="grid wall densities (default 16)")
    g.add_argument("--h-max", type=float, default=float("inf"),
                   help="thickest flow counted in the existence range (default: no limit, the paper's "
                        "definition; 30 for the window of figure 2)")
    g.add_argument("--profile-theta", type=float, default=20.5, help="angle of the figure-3 profiles (default 20.5)")
    g.add_argument("--n-profiles", type=int, default=6, help="profiles drawn at that angle (default 6)")
    p.add_argument("-o", "--output", help="path of the HDF5 atlas file")


def _solver_args(p, nev: int):
    """The discretization and mode-finder settings shared by spectrum, dispersion and critical."""
    from .spectrum import GRID, GRIDS, N_MAX, N_MAX_MDCHEB, SCOUT_N, SIGMA_TOL
    g = p.add_argument_group("stability problem and discretization")
    g.add_argument("--nev", type=int, default=nev, help=f"rightmost isolated modes wanted (default {nev})")
    g.add_argument("--n", type=int, default=400, help="first resolution, grid points (default 400)")
    g.add_argument("--sigma-tol", type=float, default=SIGMA_TOL,
                   help=f"target on |sigma(n) - sigma(n/1.5)| / |sigma| (default {SIGMA_TOL:g}); n grows by 1.5 "
                        "until every reported mode meets it")
    g.add_argument("--n-max", type=int,
                   help=f"bound of the resolution (default max({N_MAX}, n); mdcheb: max({N_MAX_MDCHEB}, n))")
    g.add_argument("--scout-n", type=int, default=SCOUT_N,
                   help=f"points of the dense scout that locates the candidates (default {SCOUT_N})")
    g.add_argument("--method", default="fd", choices=validate.CHOICES["method"],
                   help="fd: sparse FD + SLEPc (default); cheb: dense Chebyshev collocation (the paper's); "
                        "mdcheb: dense Chebyshev collocation on subdomains split at the free surface")
    g.add_argument("--order", type=int, default=8, choices=validate.CHOICES["order"],
                   help="finite-difference order (default 8)")
    g.add_argument("--grid", default=GRID, choices=GRIDS,
                   help=f"map of the points: malik (eq 4.9) or adapted (clustered where the base flow varies: "
                        f"sharp free surfaces of dense flows; default {GRID})")
    g.add_argument("--farfield", default="exact", choices=validate.CHOICES["farfield"],
                   help="exact: decaying subspace (default); paper: d/dz = -k")
    g.add_argument("--max-memory", type=float, metavar="GIB",
                   help="refuse resolutions whose factorisation needs more memory than this, in GiB (default "
                        "80 %% of the machine's memory)")
    m = p.add_argument_group("mechanism switches: the linearised equations only, never the base flow (section 6.1)")
    m.add_argument("--gravity", type=float, default=1.0, help="scale of gravity (default 1)")
    m.add_argument("--dissipation", type=float, default=1.0,
                   help="scale of the collisional dissipation gamma (default 1; 0: the paper's gamma = 0)")


def _spectrum_args(p):
    _solver_args(p, nev=4)
    g = p.add_argument_group("wavenumber and targets")
    g.add_argument("--k", type=float, required=p.prog.split()[-1] in ("spectrum", "mode"),
                   help="transverse wavenumber k > 0, in 1/d")
    g.add_argument("--kx", type=float, default=0.0,
                   help="streamwise wavenumber of oblique modes exp(sigma t + i kx x + i k y), in 1/d (default 0: "
                        "the paper's transverse modes; kx != 0 runs in the complex PETSc build)")
    g.add_argument("--target", help="a complex sigma in sqrt(g/d) (e.g. -0.03+0.06i): the nev eigenvalues nearest it "
                                    "instead of "
                                    "the rightmost (-eps_target too, negative and complex values included)")
    g.add_argument("--near", nargs="+", metavar="SIGMA",
                   help="refine these approximate complex eigenvalues, in sqrt(g/d), instead of scouting "
                        "(continuation)")
    g.add_argument("--z-max", type=float, help="domain height in d (default max(5 h, 15 / k))")
    g.add_argument("--z-h", type=float, help="half the points lie below z_h, in d (default h)")
    p.add_argument("-o", "--output", help="path of the HDF5 result file")
    if p.prog.split()[-1] == "spectrum":
        p.add_argument("--allow-partial", action="store_true",
                       help="exit 0 even when no physical mode converged (default: exit code 4)")
        p.add_argument("--confirm-n", type=int, metavar="N",
                       help="after the resolution, re-solve each physical mode at N points (FD, MUMPS over the "
                            "MPI ranks; up to 50000 and beyond within --max-memory): the confirmed eigenvalue, "
                            "its difference, time and memory per rank")


def _dispersion_args(p):
    _solver_args(p, nev=2)
    g = p.add_argument_group("wavenumbers")
    g.add_argument("--k-min", type=float, default=0.02, help="smallest k, in 1/d (default 0.02)")
    g.add_argument("--k-max", type=float, default=1.0, help="largest k, in 1/d (default 1)")
    g.add_argument("--nk", type=int, default=25, help="wavenumbers, evenly spaced (default 25)")
    g.add_argument("--kx", type=float, default=0.0,
                   help="streamwise wavenumber of oblique modes, in 1/d (default 0: transverse; != 0: complex build)")
    g.add_argument("--kx-max", type=float,
                   help="map over (kx, k) with kx from 0 to this, and the most dangerous mode over both by 2-D "
                        "optimisation (default: none, one kx)")
    g.add_argument("--nkx", type=int, default=6, help="streamwise wavenumbers of the map, evenly spaced (default 6)")


def _critical_args(p):
    _material_only(p)
    from .critical import N_SCAN, NUBAR_WINDOW
    g = p.add_argument_group("line of the (h, nubar) plane")
    g.add_argument("--h", type=float, required=True, help="flow thickness, in grain diameters")
    g.add_argument("--nubar-window", type=float, nargs=2, default=NUBAR_WINDOW, metavar=("MIN", "MAX"),
                   help=f"mean densities searched, within the steady-flow domain (default {NUBAR_WINDOW[0]:g} "
                        f"{NUBAR_WINDOW[1]:g}, figure 4)")
    g.add_argument("--n-scan", type=int, default=N_SCAN,
                   help=f"flows scanned before the root finding (default {N_SCAN})")
    _solver_args(p, nev=2)


def build_parser():
    p = argparse.ArgumentParser(prog="granslepc", description=__doc__.splitlines()[0],
                                formatter_class=argparse.RawDescriptionHelpFormatter,
                                epilog="exit codes:\n" + "\n".join(f"  {c:3d}  {m}" for c, m in EXIT_CODES.items()))
    p.add_argument("--version", action="version", version=f"granslepc {__version__}")
    p.add_argument("--scalar", choices=petsc_env.SCALARS, help="PETSc build: real (default) or complex")
    p.add_argument("--debug", action="store_true", help="print the traceback of an internal error (exit code 1)")
    p.add_argument("--threads", type=int,
                   help="BLAS threads per process (default: OPENBLAS_NUM_THREADS / OMP_NUM_THREADS where set, else 1: "
                        "these problems are too small for a threaded BLAS, and MPI runs one process per core)")
    common = argparse.ArgumentParser(add_help=False)
    common.add_argument("--quiet", action="store_true", help="warnings only (no progress lines)")
    sub = p.add_subparsers(dest="command", required=True)
    sub.add_parser = functools.partial(sub.add_parser, parents=[common])
    sub.add_parser("info", help="versions, scalar type and direct solvers")
    _material_args(sub.add_parser("baseflow", help="steady uniform flow (section 3)"))
    sp = sub.add_parser("spectrum", help="rightmost eigenvalues of the transverse modes (section 4)")
    _material_args(sp)
    _spectrum_args(sp)
    mp = sub.add_parser("mode", help="one physical mode: eigenfunctions, perturbed fields, free surface, "
                                     "adjoint and the growth rate split by mechanism (figures 7-10)")
    _material_args(mp)
    _spectrum_args(mp)
    g = mp.add_argument_group("the mode and its picture")
    g.add_argument("--which", type=int, default=0, help="index of the physical mode, rightmost first (default 0)")
    g.add_argument("--wavelengths", type=float, default=2.0, help="wavelengths in y of the fields (default 2)")
    g.add_argument("--n-y", type=int, default=81, help="points in y (default 81)")
    g.add_argument("--n-t", type=int, default=8, help="times over one period or e-folding time (default 8)")
    dp = sub.add_parser("dispersion", help="sigma(k) of one flow and its most dangerous mode (figure 5)")
    _material_args(dp)
    _dispersion_args(dp)
    _critical_args(sub.add_parser("critical", help="marginal points along a thickness h (figures 4 and 6)"))
    sw = sub.add_parser("sweep", help="batch job: dispersion relations over a flow grid, critical searches and "
                                      "marginal curves by continuation (JOB.toml, see granslepc.job); MPI groups "
                                      "split the tasks")
    sw.add_argument("job_file", help="path of the TOML job file")
    sw.add_argument("-o", "--output", required=True, help="path of the HDF5 result file (xarray/h5netcdf readable)")
    sw.add_argument("--resume", action="store_true", help="complete a partial run from its journal OUT.parts")
    sw.add_argument("--accept-changes", action="store_true",
                    help="with --resume: keep journaled tasks computed by another version or with other settings "
                         "(default: refuse, exit 2)")
    sw.add_argument("--wait", action="store_true",
                    help="wait for another run writing the same OUT to end (default: refuse, exit 2)")
    sw.add_argument("--ranks-per-task", type=int, default=1, help="MPI ranks that share one task (default 1)")
    sw.add_argument("--json", action="store_true", help="print a JSON summary")
    _atlas_args(sub.add_parser("atlas", help="steady-flow atlas over (theta, nu0(0)), existence range, "
                                             "inverted boundary (section 3.2); MPI splits the rows"))
    pp = sub.add_parser("plot", help="figures (PNG and PDF) from an atlas file (figures 2, 3), a sweep file "
                                     "(figures 4, 5, 6, 11, 12) or a mode file (figures 7-10)")
    pp.add_argument("atlas_file", metavar="FILE", help="path of an HDF5 file written by granslepc atlas, sweep or mode")
    pp.add_argument("-o", "--output-prefix",
                    help="path prefix of the figure files (default: the file name without .h5)")
    dp = sub.add_parser("demo", help="the paper's point B (e 0.6, phi 0.05, h 12.8, nubar 0.13, k 0.2)")
    dp.add_argument("-o", "--output-dir", default="demo-output",
                    help="path of the folder for demo.h5 and demo.png (default demo-output)")
    dp.add_argument("--n", type=int, default=400, help="grid points (default 400)")
    _annotate(p)
    return p


def _annotate(parser) -> None:
    """Append each numeric option's valid range and units (validate.annotation: the table the validation uses)
    to its help, in every sub-command."""
    for action in parser._actions:
        if isinstance(action, argparse._SubParsersAction):
            for sub in action.choices.values():
                _annotate(sub)
        elif validate.annotation(action.dest):
            action.help = f"{action.help} {validate.annotation(action.dest)}"


def _material(a):
    from .model import Material
    return Material(e=a.e, phi=a.phi, e_w=a.e_w, nu_m=a.nu_m, g0=a.g0, bulk_viscosity=a.bulk_viscosity,
                    paper_typos=tuple(a.paper_typos))


def _baseflow(a, material):
    """The flow of --theta --nu-wall, or of --h --nubar by the inverse map (under MPI on rank 0, broadcast)."""
    from . import baseflow, inverse, sweep
    by_angle = a.theta is not None or a.nu_wall is not None
    by_shape = a.h is not None or a.nubar is not None
    if by_angle == by_shape or (by_angle and None in (a.theta, a.nu_wall)) or (by_shape and None in (a.h, a.nubar)):
        raise InputError("give either --theta and --nu-wall, or --h and --nubar")
    if by_angle:
        return baseflow.solve(material, a.theta, a.nu_wall, u_guess=inverse.slip_guess(material, a.theta, a.nu_wall))
    if a.guess is None:
        inverse.share_table(material, sweep.world())   # a new material's table built by every rank together
    return sweep.on_root(lambda: inverse.solve(material, a.h, a.nubar, tol=a.tol, guess=a.guess), sweep.world())


def cmd_info(a, petsc_argv):
    import h5py
    import mpi4py
    import numpy
    PETSc, SLEPc = petsc_env.import_petsc(a.scalar, petsc_argv)
    import petsc4py
    import slepc4py
    solvers = ["petsc (one rank)"]
    for name in ("mumps", "superlu_dist"):
        solvers.append(name) if PETSc.Sys.hasExternalPackage(name) else None
    info = {"granslepc": __version__, "petsc": ".".join(map(str, PETSc.Sys.getVersion())),
            "slepc": ".".join(map(str, SLEPc.Sys.getVersion())), "petsc4py": petsc4py.__version__,
            "slepc4py": slepc4py.__version__, "mpi4py": mpi4py.__version__, "h5py": h5py.__version__,
            "numpy": numpy.__version__, "scalar_type": numpy.dtype(PETSc.ScalarType).name,
            "direct_solvers": solvers, "PETSC_DIR": os.environ.get("PETSC_DIR"),
            "threads": ", ".join(f"{lib} {n}" for lib, n in threads.current().items()) or "not limited (no threadpoolctl)"}
    if _rank() == 0:
        for key, value in info.items():
            print(f"{key:15s} {value}")
    return 0


def cmd_baseflow(a, petsc_argv):
    flow = _baseflow(a, _material(a))
    s = flow.summary()
    if _rank() != 0:
        return 0
    if a.json:
        print(json.dumps(s))
    else:
        for key, value in s.items():
            print(f"{key:10s} {value}")
    return 0


def _check_solver_args(a):
    """What validate.arguments cannot know: the resolution's minimum for the method and order."""
    from .spectrum import check_resolution
    check_resolution(a.method, a.n, a.order)


def _scalar_for(a, oblique: bool | None = None):
    """The PETSc build: --scalar, else complex for oblique modes (default: --kx != 0; the real build cannot
    hold them; petsc_env says so where only the real build is installed)."""
    if oblique if oblique is not None else getattr(a, "kx", 0.0) != 0.0:
        if a.scalar == "real":
            raise InputError("oblique modes (kx != 0) need the complex PETSc build: drop --scalar real")
        return "complex"
    return a.scalar


def _solve_options(a, PETSc) -> tuple:
    """(dispersion.Problem, keyword arguments of spectrum.compute) of the solver arguments."""
    from .dispersion import Problem
    problem = Problem(farfield=a.farfield, real=PETSc.ScalarType().dtype.kind != "c", gravity=a.gravity,
                      dissipation=a.dissipation, kx=getattr(a, "kx", 0.0))
    return problem, {"n": a.n, "method": a.method, "order": a.order, "sigma_tol": a.sigma_tol, "n_max": a.n_max,
                     "scout_n": a.scout_n, "grid": a.grid, "comm": PETSc.COMM_WORLD}


def _check_spectrum_args(a, petsc_argv):
    target = _pop_option(petsc_argv, "-eps_target")
    if target is not None:
        a.target = target
    nev = _pop_option(petsc_argv, "-eps_nev")
    if nev is not None:
        if not float(complex(nev).real).is_integer():
            raise InputError(f"-eps_nev must be an integer >= 1, got {nev!r}")
        a.nev = int(complex(nev).real)
    validate.arguments(a)
    _check_solver_args(a)
    a.target = None if a.target is None else validate.eigenvalue("--target", a.target)
    a.near = None if a.near is None else [validate.eigenvalue("--near", s) for s in a.near]
    if a.target is not None and a.near is not None:
        raise InputError("give --target or --near, not both")


def run_spectrum(a, petsc_argv, material=None, flow=None):
    from . import spectrum
    _check_spectrum_args(a, petsc_argv)
    PETSc, _ = petsc_env.import_petsc(_scalar_for(a), petsc_argv)
    material = material or _material(a)
    flow = flow or _baseflow(a, material)
    problem, solve = _solve_options(a, PETSc)
    result = spectrum.compute(problem.at(flow, a.k), nev=a.nev, z_max=a.z_max, z_h=a.z_h, near=a.near,
                              target=a.target, **solve)
    if getattr(a, "confirm_n", None):
        result.info["confirmation"] = [c.summary() for c in spectrum.confirm(result, a.confirm_n, comm=solve["comm"],
                                                                            max_memory=a.max_memory)]
    result.info["petsc_options"] = PETSc.Options().getAll()
    result.info["petsc_options_unused"] = petsc_env.unused_options(PETSc)
    rank = PETSc.COMM_WORLD.getRank()
    params = {"k": a.k, "kx": a.kx, "farfield": a.farfield, "method": a.method, "n_first": a.n, "order": a.order,
              "gravity": a.gravity, "dissipation": a.dissipation}
    if a.output and rank == 0:
        from .results import write_spectrum
        write_spectrum(a.output, result, params)
    return flow, result, rank


def _report(flow, result, as_json):
    eig = [{"re": m.sigma.real, "im": m.sigma.imag, "error": m.error, "kind": m.kind, "physical": m.physical,
            "residual": m.residual, "n": m.n} for m in result.modes]
    summary = {"baseflow": flow.summary(), "eigenvalues": eig,
               "rejected": [{"re": m.sigma.real, "im": m.sigma.imag, "error": m.error, "kind": m.kind, "n": m.n,
                             "evidence": [[n, s.real, s.imag] for n, s in m.evidence]} for m in result.rejected],
               **result.info}
    if as_json:
        print(json.dumps(results.finite(summary), default=str))
        return
    _print_flow(flow)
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


def _print_flow(flow):
    print("base flow: " + ", ".join(f"{k} = {v:.6g}" if isinstance(v, float) else f"{k} = {v}"
                                    for k, v in flow.summary().items()))


def cmd_spectrum(a, petsc_argv):
    flow, result, rank = run_spectrum(a, petsc_argv)
    if rank == 0:
        _report(flow, result, a.json)
    if not result.physical and not a.allow_partial:
        _say("error: no physical mode converged to --sigma-tol within --n-max (the result lists what was found; "
             "--allow-partial accepts it with exit code 0)")
        return 4
    return 0


def cmd_mode(a, petsc_argv):
    from . import eigenmode
    _check_spectrum_args(a, petsc_argv)
    PETSc, _ = petsc_env.import_petsc(_scalar_for(a), petsc_argv)
    flow = _baseflow(a, _material(a))
    problem, solve = _solve_options(a, PETSc)
    mode = eigenmode.compute(problem.at(flow, a.k), which=a.which, nev=a.nev, wavelengths=a.wavelengths, n_y=a.n_y,
                             n_t=a.n_t, z_max=a.z_max, z_h=a.z_h, near=a.near, target=a.target, **solve)
    if PETSc.COMM_WORLD.getRank() != 0:
        return 0
    if a.output:
        params = {"k": a.k, "farfield": a.farfield, "method": a.method, "n_first": a.n, "order": a.order,
                  "gravity": a.gravity, "dissipation": a.dissipation, "which": a.which}
        results.write_mode(a.output, mode, {**params, "petsc_options": PETSc.Options().getAll()})
    m = mode.mode
    summary = {"baseflow": flow.summary(), "k": a.k, "sigma": {"re": m.sigma.real, "im": m.sigma.imag},
               "error": m.error, "kind": m.kind, "n": m.n, "mechanisms": mode.split.table(),
               "shares_closure": mode.split.closure, "statements": mode.statements}
    if a.json:
        print(json.dumps(results.finite(summary)))
        return 0
    _print_flow(flow)
    print(f"k = {a.k:g}: sigma = {m.sigma.real:.8f} {m.sigma.imag:+.8f} i (error {m.error:.1e}, n {m.n})")
    print(f"{'mechanism':22s} {'Re share':>12s} {'Im share':>12s}   (sum - sigma: {mode.split.closure:.1e} |sigma|)")
    for row in mode.split.table():
        print(f"{row['term']:22s} {row['re']:12.6f} {row['im']:12.6f}")
    st = mode.statements
    print(f"vortex cells in depth {st['cells_in_depth']}; phase to the down-flow -w1(h): density "
          f"{st['density_phase_deg']:.1f} deg, velocity {st['velocity_phase_deg']:.1f} deg; drift velocity "
          f"{st['drift_velocity']:.5g}")
    if a.output:
        print(f"wrote {a.output}")
    return 0


def cmd_dispersion(a, petsc_argv):
    import numpy as np
    from . import dispersion
    _check_solver_args(a)
    if a.kx_max is not None and a.kx != 0:
        raise InputError("give --kx (one streamwise wavenumber) or --kx-max (a map from kx = 0), not both")
    oblique_map = a.kx_max is not None
    PETSc, _ = petsc_env.import_petsc(_scalar_for(a, oblique_map or a.kx != 0), petsc_argv)
    flow = _baseflow(a, _material(a))
    problem, solve = _solve_options(a, PETSc)
    ks = np.linspace(a.k_min, a.k_max, a.nk)
    if oblique_map:
        return _oblique_map(a, flow, problem, ks, solve, PETSc)
    d = dispersion.compute(flow, ks, nev=a.nev, problem=problem, **solve)
    if PETSc.COMM_WORLD.getRank() != 0:
        return 0
    from .spectrum import KINDS
    rows = [{"k": float(k), "modes": [{"re": s.real, "im": s.imag, "error": e, "kind": KINDS[c], "n": int(n)}
                                      for s, e, c, n in zip(d.sigma[i], d.error[i], d.kind[i], d.n[i]) if c >= 0]}
            for i, k in enumerate(d.k)]
    summary = {"baseflow": flow.summary(), "dispersion": rows, "most_dangerous": d.most_dangerous, **d.info}
    if a.json:
        print(json.dumps(results.finite(summary)))
        return 0
    _print_flow(flow)
    print(f"{'k':>10s} {'Re sigma':>14s} {'Im sigma (+-)':>14s} {'error':>9s}  kind")
    for row in rows:
        for j, m in enumerate(row["modes"]):
            print(f"{row['k'] if j == 0 else '':>10} {m['re']:14.8f} {m['im']:14.8f} {m['error']:9.1e}  {m['kind']}")
    best = d.most_dangerous
    edge = " (at the end of the k range: the maximum may lie outside it)" if best["at_edge"] else ""
    print(f"most dangerous: k = {best['k']:.6g}, sigma = {best['re']:.8f} {best['im']:+.8f} i{edge}")
    return 0


def _oblique_map(a, flow, problem, ks, solve, PETSc) -> int:
    import numpy as np
    from . import oblique
    from . import sweep
    kxs = np.linspace(0.0, a.kx_max, a.nkx)
    comm, mapper = sweep.world(), map
    if comm is not None and comm.Get_size() > 1:   # the rows dealt over the ranks, each solved on its own
        solve, mapper = {**solve, "comm": PETSc.COMM_SELF}, sweep.mapper(comm, progress=not a.quiet)
    m = oblique.compute(flow, kxs, ks, problem, nev=a.nev, mapper=mapper, **solve)
    if PETSc.COMM_WORLD.getRank() != 0:
        return 0
    summary = {"baseflow": flow.summary(), "kx": kxs.tolist(), "k": ks.tolist(),
               "growth": m.sigma[..., 0].real.tolist(), "frequency": m.sigma[..., 0].imag.tolist(),
               "most_dangerous": m.most_dangerous, "most_dangerous_transverse": m.transverse}
    if a.json:
        print(json.dumps(results.finite(summary)))
        return 0
    _print_flow(flow)
    print("Re sigma of the rightmost mode; rows kx, columns k = " + " ".join(f"{k:.4g}" for k in ks))
    for kx, row in zip(kxs, m.sigma[..., 0]):
        print(f"kx {kx:8.4g}: " + " ".join(f"{s.real:+.5f}" for s in row))
    for label, best in (("transverse", m.transverse), ("over (kx, k)", m.most_dangerous)):
        edge = " (at the edge of the map)" if best["at_edge"] else ""
        print(f"most dangerous {label}: kx = {best.get('kx', 0.0):.5g}, k = {best['k']:.5g}, sigma = "
              f"{best['re']:.8f} {best['im']:+.8f} i{edge}")
    return 0


def cmd_critical(a, petsc_argv):
    from . import critical, inverse, sweep
    _check_solver_args(a)
    lo, hi = a.nubar_window
    PETSc, _ = petsc_env.import_petsc(a.scalar, petsc_argv)
    material = _material(a)
    problem, solve = _solve_options(a, PETSc)
    inverse.share_table(material, sweep.world())
    result = critical.along_thickness(material, a.h, problem, nev=a.nev, n_scan=a.n_scan, window=(lo, hi), **solve)
    if PETSc.COMM_WORLD.getRank() != 0:
        return 0
    summary = result.summary()
    if a.json:
        print(json.dumps(results.finite(summary)))
        return 0
    print(f"h = {a.h:g}: {result.verdict} (steady flows scanned over nubar {result.domain[0]:.4g} to "
          f"{result.domain[1]:.4g})")
    for m in result.marginal:
        print(f"  marginal nubar = {m['nubar']:.6f} (theta = {m['theta_deg']:.6f} deg, nu_wall = {m['nu_wall']:.6g}): "
              f"k_c = {m['k_c']:.5g}, lambda_c = {m['lambda_c']:.5g} ({m['lambda_c'] / a.h:.3g} h), "
              f"Im sigma = {m['sigma_im']:.5g}, {m['kind']}, stable {m['stable_side']}")
    return 0


def cmd_sweep(a, petsc_argv):
    from . import batch, job, sweep
    work = job.load(a.job_file)
    comm = sweep.world()
    size = comm.Get_size() if comm is not None else 1
    if not (isinstance(a.ranks_per_task, int) and 1 <= a.ranks_per_task <= size and size % a.ranks_per_task == 0):
        raise InputError(f"ranks-per-task must divide the {size} MPI rank(s), got {a.ranks_per_task}")
    PETSc, _ = petsc_env.import_petsc(_scalar_for(a, work.kx is not None), petsc_argv)
    if (PETSc.ScalarType().dtype.kind == "c") == work.problem.real:
        from dataclasses import replace
        work = replace(work, problem=replace(work.problem, real=not work.problem.real))
    counts = batch.run(work, a.output, comm=comm, ranks_per_task=a.ranks_per_task, resume=a.resume,
                       wait=a.wait, accept_changes=a.accept_changes,
                       provenance={"petsc_options": PETSc.Options().getAll(), "mpi_ranks": size,
                                   "ranks_per_task": a.ranks_per_task})
    if size > 1:   # every rank exits with rank 0's code
        counts = comm.bcast(counts, root=0)
    if _rank() == 0:
        summary = {"output": a.output, "tasks": counts}
        print(json.dumps(summary) if a.json else f"wrote {a.output}: " + ", ".join(f"{v} {k}" for k, v in counts.items()))
    if counts["failed"] == sum(counts.values()):
        _say(f"error: every task of the sweep failed ({counts['failed']}; each one's message is in {a.output})")
        return 5
    return 0


def cmd_demo(a, petsc_argv):
    os.makedirs(a.output_dir, exist_ok=True)
    args = ["spectrum", "--e", DEMO["e"], "--phi", DEMO["phi"], "--h", DEMO["h"], "--nubar", DEMO["nubar"],
            "--guess", *DEMO["guess"], "--k", DEMO["k"], "--n", a.n, "-o", os.path.join(a.output_dir, "demo.h5")]
    ns = build_parser().parse_args([str(v) for v in args])  # the spectrum command's own defaults
    ns.scalar = a.scalar
    print("granslepc demo: the paper's point B (e = 0.6, phi = 0.05, h = 12.8, nubar = 0.13), k = 0.2", flush=True)
    flow, result, rank = run_spectrum(ns, petsc_argv)
    if rank == 0:
        _report(flow, result, False)
        from .plot import plot_demo
        png = plot_demo(result, os.path.join(a.output_dir, "demo.png"))
        print(f"wrote {ns.output} and {png}")
    return 0


def cmd_atlas(a, petsc_argv):
    from . import atlas, sweep
    material = _material(a)
    grid = atlas.Grid.spaced(tuple(a.theta_range), a.n_theta, tuple(a.nu_wall_range), a.n_nu_wall)
    if grid.nu_wall[-1] >= material.nu_m:
        raise InputError(f"nu-wall-range must lie in (0, nu_m = {material.nu_m}), got {a.nu_wall_range}")
    comm = sweep.world()
    result = atlas.compute(material, grid, h_max=a.h_max, mapper=sweep.mapper(comm))
    rank = comm.Get_rank() if comm is not None else 0
    if rank == 0:
        from .plot import FIGURE2_H
        profiles = atlas.profiles(material, a.profile_theta, grid.nu_wall, a.n_profiles, min(a.h_max, FIGURE2_H))
        if a.output:
            from .results import write_atlas
            write_atlas(a.output, result, profiles, {"theta_range": list(a.theta_range), "n_theta": a.n_theta,
                                                     "nu_wall_range": list(a.nu_wall_range),
                                                     "n_nu_wall": a.n_nu_wall})
        summary = result.summary()
        if a.json:
            print(json.dumps(summary))
        else:
            for key, value in summary.items():
                if key != "inverted_boundary":
                    print(f"{key:22s} {value}")
            for b in summary.get("inverted_boundary", []):
                print(f"inverted boundary: h = {b['h']:.4g}, nubar = {b['nubar']:.4g} (theta = {b['theta_deg']:g})")
        if a.output:
            print(f"wrote {a.output}", file=sys.stderr)
    return 0


def cmd_plot(a, petsc_argv):
    if os.path.isdir(a.atlas_file):
        raise InputError(f"FILE {a.atlas_file!r} is a folder: give a file written by granslepc atlas, sweep or mode")
    if not os.path.isfile(a.atlas_file):
        raise InputError(f"FILE {a.atlas_file!r} does not exist")
    import h5py
    from .plot import plot_atlas, plot_mode, plot_sweep
    from .results import ATLAS_TITLE, MODE_TITLE, SPECTRUM_TITLE, SWEEP_TITLE
    prefix = a.output_prefix or os.path.splitext(a.atlas_file)[0]
    validate.output("--output-prefix", prefix)
    try:
        with h5py.File(a.atlas_file, "r") as fh:
            title = fh.attrs.get("title", ATLAS_TITLE if "theta_deg" in fh else None)
    except OSError as exc:
        raise InputError(f"{a.atlas_file!r} is not an HDF5 file ({exc})") from None
    plotter = {ATLAS_TITLE: plot_atlas, SWEEP_TITLE: plot_sweep, MODE_TITLE: plot_mode}.get(title)
    if plotter is None:
        hint = " (a spectrum file: `granslepc mode` writes a mode file with figures)" if title == SPECTRUM_TITLE else ""
        raise InputError(f"{a.atlas_file!r} is not an atlas, sweep or mode file{hint}")
    for name in plotter(a.atlas_file, prefix):
        print(f"wrote {name}")
    return 0


COMMANDS = {"info": cmd_info, "baseflow": cmd_baseflow, "spectrum": cmd_spectrum, "mode": cmd_mode,
            "dispersion": cmd_dispersion,
            "critical": cmd_critical, "sweep": cmd_sweep, "atlas": cmd_atlas,
            "plot": cmd_plot, "demo": cmd_demo}


def _configure_logging(quiet: bool) -> None:
    """Progress and information on stderr from the first MPI rank only (the launcher's rank variable: no MPI
    import needed to know it), warnings from every rank. NumExpr's "defaulting to N threads" note (logged at
    INFO whenever xarray imports it) is not ours: its logger keeps warnings only."""
    rank = _rank()
    level = logging.WARNING if quiet or rank != 0 else logging.INFO
    logging.basicConfig(level=level, format=f"granslepc[{rank}] %(levelname)s %(name)s: %(message)s")
    logging.getLogger("granslepc").setLevel(level)
    logging.getLogger("numexpr.utils").setLevel(logging.WARNING)


SIGNALS = (signal.SIGINT, signal.SIGTERM, signal.SIGHUP, signal.SIGQUIT)   # exit 128 + number: 130, 143, 129, 131


def _signalled(signum, frame):
    """A signal ends the run with 128 + its number. Serially it unwinds (SIGINT as Ctrl-C, KeyboardInterrupt):
    temporary files are removed on the way out. Under MPI it reached this rank only (a scheduler's or a user's
    kill) and the others would wait for it in their next collective call: the job is aborted, every rank ends
    and mpirun returns 128 + signum."""
    name = signal.Signals(signum).name
    if _size() > 1:
        print(f"granslepc: rank {_rank()} terminated by {name}: aborting every rank", file=sys.stderr, flush=True)
        _abort(128 + signum)
    if signum == signal.SIGINT:
        raise KeyboardInterrupt
    print(f"granslepc: terminated by {name}", file=sys.stderr)
    raise SystemExit(128 + signum)


def _abort(code: int) -> None:
    """End every rank of the MPI job now with `code` (MPI_Abort: mpirun returns it)."""
    from mpi4py import MPI
    MPI.COMM_WORLD.Abort(code)


def main(argv=None) -> int:
    argv = sys.argv[1:] if argv is None else list(argv)
    ours, petsc_argv = _split_petsc(argv)
    parser = build_parser()
    a = parser.parse_args(ours)
    _configure_logging(a.quiet)
    previous = {signum: signal.signal(signum, _signalled) for signum in SIGNALS}
    try:
        return _run(a, petsc_argv)
    finally:
        for signum, handler in previous.items():
            signal.signal(signum, handler)


EXIT_CODES = {0: "done", 1: "internal error (one line; the traceback with --debug), or a full disk",
              2: "bad input, nothing written",
              3: "no steady flow: (h, nubar) or (theta, nu_wall) outside the steady-flow domain (a physical answer)",
              4: "the solver did not converge what was asked (no physical mode)",
              5: "sweep: every task failed (the file records each task's message)",
              129: "hung up (SIGHUP)", 130: "interrupted (Ctrl-C, SIGINT)", 131: "quit (SIGQUIT)",
              143: "terminated (SIGTERM)"}


def _say(message: str) -> None:
    """One line on stderr, from the first MPI rank only (every rank meets the same error and exits with the
    same code)."""
    if _rank() == 0:
        print(f"granslepc: {message}", file=sys.stderr)


def _rank() -> int:
    return int(os.environ.get("OMPI_COMM_WORLD_RANK") or os.environ.get("PMI_RANK") or 0)


def _size() -> int:
    """Ranks of the MPI job, from the launcher's variable (1 without one)."""
    return int(os.environ.get("OMPI_COMM_WORLD_SIZE") or os.environ.get("PMI_SIZE") or 1)


def _fail(message: str) -> int:
    """One line for a failure that may meet one rank only, once per job: serially, or under MPI from rank 0, or
    from the failing rank where rank 0 did not fail (another rank waits SECOND_SAY s for rank 0 to end the job
    first); exit code 1, under MPI by aborting the job (the other ranks would wait for this one)."""
    if _size() > 1 and _rank() != 0:
        time.sleep(SECOND_SAY)
    print(f"granslepc: {message}", file=sys.stderr, flush=True)
    if _size() > 1:
        _abort(1)
    return 1


def _internal_error(exc) -> int:
    return _fail(f"internal error on rank {_rank()}: {type(exc).__name__}: {exc} (--debug shows the traceback)")


def _unused_petsc_options() -> None:
    """Warn of PETSc options nothing used (a misspelt -eps_* option is otherwise ignored silently)."""
    petsc = sys.modules.get("petsc4py.PETSc")
    unused = petsc_env.unused_options(petsc) if petsc is not None else []
    if unused:
        _say(f"warning: PETSc options that nothing used (misspelt?): {' '.join(unused)}")


def _run(a, petsc_argv) -> int:
    from .baseflow import NoSteadyFlow
    from .eigenmode import ModeNotFound
    try:
        validate.arguments(a)
        threads.for_cli(a.threads, os.environ)
        code = COMMANDS[a.command](a, petsc_argv)
        _unused_petsc_options()
        return code
    except KeyboardInterrupt:
        _say("interrupted")
        return 130
    except ModeNotFound as exc:
        _say(f"error: {exc}")
        return 4
    except NoSteadyFlow as exc:
        _say(f"no steady flow: {exc}")
        return 3
    except (InputError, petsc_env.PetscUnavailable) as exc:  # job.JobError is an InputError
        _say(f"error: {exc}")
        return 2
    except Exception as exc:
        petsc = sys.modules.get("petsc4py.PETSc")
        if petsc is not None and isinstance(exc, petsc.Error):
            options = " ".join(petsc_argv) or "none"
            reason = str(exc).strip().splitlines()[-1].lstrip("[0123456789] ")
            _say(f"error: PETSc rejected the solver settings (PETSc options given: {options}): {reason}")
            return 2
        if isinstance(exc, OSError) and exc.errno in files.DISK_FULL:   # not ours: the message says what to do
            return _fail(f"error: {exc.strerror}" + (f": {exc.filename}" if exc.filename else ""))
        if a.debug:
            raise
        return _internal_error(exc)
