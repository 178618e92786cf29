"""Command line: granslepc {info, baseflow, spectrum, mode, dispersion, critical, onset, sweep, atlas, plot, demo,
channel}.

Exit codes (EXIT_CODES, also in --help): 0 done; 1 internal error; 2 bad input (nothing written); 3 no steady
flow; 4 no physical mode converged (spectrum without --allow-partial, mode); 5 every task of a sweep failed;
129 SIGHUP, 130 Ctrl-C (SIGINT), 131 SIGQUIT, 141 the output's reader went away, 143 SIGTERM (under MPI a signal
to any one rank ends every rank). PETSc/SLEPc options (-eps_*, -st_*, -pc_*, -ksp_*, -mat_*, -log_view, ...)
anywhere on the line are passed to PETSc's options database.
"""
from __future__ import annotations

import json
import os
import signal
import sys

from .. import files, ranges
from ..errors import InputError
from ..io import netcdf, results
from ..numerics import petsc as petsc_env, threads
from ..version import __version__
from .parser import DEMO, build_parser, pop_option, split_petsc
from .process import SIGNALS, closed_output, configure_logging, fail, internal_error, say, signalled, world_rank
from .report import print_critical, print_flow, print_onset, report


def _material(a):
    from ..physics.model import CLOSURE_FIELDS, Material
    names = ("e", "phi", "e_w", "nu_m", "g0", "closure", "bulk_viscosity", "wall", *CLOSURE_FIELDS)
    return Material(paper_typos=tuple(a.paper_typos), **{name: getattr(a, name) for name in names})


def _baseflow(a, material):
    """The flow of --theta --nu-wall, or of --h --nubar by the inverse map (under MPI on rank 0, broadcast)."""
    from ..flows import steady
    from .. import parallel
    return steady.flow(material, a.theta, a.nu_wall, a.h, a.nubar, guess=a.guess, tol=a.tol,
                       comm=parallel.world())


def cmd_info(a, petsc_argv):
    import h5py
    import mpi4py
    import numpy
    petsc_env.import_petsc(a.scalar, petsc_argv)
    build = petsc_env.describe()
    info = {"granslepc": __version__, **{key: build[key] for key in ("petsc", "slepc", "petsc4py", "slepc4py")},
            "mpi4py": mpi4py.__version__, "h5py": h5py.__version__, "numpy": numpy.__version__,
            **{key: build[key] for key in ("scalar_type", "direct_solvers", "PETSC_DIR")},
            "threads": ", ".join(f"{lib} {n}" for lib, n in threads.current().items()) or "not limited (no threadpoolctl)"}
    from ..physics.closures import CLOSURES
    from ..physics.walls import WALLS
    if world_rank() == 0:
        print(json.dumps({**info, "closures": [c.summary() for c in CLOSURES.values()],
                          "walls": [w.summary() for w in WALLS.values()]}) if a.json else "\n".join(
            f"{key:15s} {value}" for key, value in {**info, "closures": ", ".join(CLOSURES),
                                                    "walls": ", ".join(WALLS)}.items()))
    return 0


def cmd_baseflow(a, petsc_argv):
    flow = _baseflow(a, _material(a))
    s = flow.summary()
    if world_rank() != 0:
        return 0
    if a.json:
        print(json.dumps(s))
    else:
        for key, value in s.items():
            print(f"{key:10s} {value}")
    return 0


def _settings(a):
    """The Settings of the solver arguments, checked (what ranges.arguments cannot know, e.g. the resolution's
    minimum for the method and order, fails here, before any computation)."""
    from ..settings import Settings
    return Settings(method=a.method, n=a.n, order=a.order, n_max=a.n_max, sigma_tol=a.sigma_tol, scout_n=a.scout_n,
                    grid=a.grid, z_max=getattr(a, "z_max", None), z_h=getattr(a, "z_h", None))


def _scalar_for(a, oblique: bool | None = None):
    """The PETSc build: --scalar, else complex for oblique modes (default: --kx != 0; the real build cannot
    hold them; petsc_env says so where only the real build is installed)."""
    if oblique if oblique is not None else getattr(a, "kx", 0.0) != 0.0:
        if a.scalar == "real":
            raise InputError("oblique modes (kx != 0) need the complex PETSc build: drop --scalar real")
        return "complex"
    return a.scalar


def _solve_options(a, PETSc) -> tuple:
    """(dispersion.Problem, Settings) of the solver arguments."""
    from ..studies.dispersion import Problem
    problem = Problem(farfield=a.farfield, real=petsc_env.real_scalars(), gravity=a.gravity,
                      dissipation=a.dissipation, kx=getattr(a, "kx", 0.0))
    return problem, _settings(a)


def _check_spectrum_args(a, petsc_argv):
    target = pop_option(petsc_argv, "-eps_target")
    if target is not None:
        a.target = target
    nev = pop_option(petsc_argv, "-eps_nev")
    if nev is not None:
        if not float(complex(nev).real).is_integer():
            raise InputError(f"-eps_nev must be an integer >= 1, got {nev!r}")
        a.nev = int(complex(nev).real)
    ranges.arguments(a)
    _settings(a)
    a.target = None if a.target is None else ranges.eigenvalue("--target", a.target)
    a.near = None if a.near is None else [ranges.eigenvalue("--near", s) for s in a.near]
    if a.target is not None and a.near is not None:
        raise InputError("give --target or --near, not both")


def run_spectrum(a, petsc_argv, material=None, flow=None):
    from ..stability import confirmation, spectrum
    _check_spectrum_args(a, petsc_argv)
    PETSc, _ = petsc_env.import_petsc(_scalar_for(a), petsc_argv)
    material = material or _material(a)
    flow = flow or _baseflow(a, material)
    problem, settings = _solve_options(a, PETSc)
    result = spectrum.compute(problem.at(flow, a.k), a.nev, settings, near=a.near, target=a.target,
                              comm=PETSc.COMM_WORLD)
    if getattr(a, "confirm_n", None):
        confirmed = confirmation.confirm(result, a.confirm_n, comm=PETSc.COMM_WORLD, max_memory=a.max_memory)
        result.info["confirmation"] = [c.summary() for c in confirmed]
    result.info["petsc_options"] = petsc_env.options(PETSc)
    result.info["petsc_options_unused"] = petsc_env.unused_options(PETSc)
    rank = PETSc.COMM_WORLD.getRank()
    params = {"k": a.k, "kx": a.kx, "farfield": a.farfield, "method": a.method, "n_first": a.n, "order": a.order,
              "gravity": a.gravity, "dissipation": a.dissipation}
    if a.output and rank == 0:
        from ..io.results import write_spectrum
        write_spectrum(a.output, result, params)
    return flow, result, rank


def cmd_spectrum(a, petsc_argv):
    flow, result, rank = run_spectrum(a, petsc_argv)
    if rank == 0:
        report(flow, result, a.json)
    if not result.physical and not a.allow_partial:
        say("error: no physical mode converged to --sigma-tol within --n-max (the result lists what was found; "
             "--allow-partial accepts it with exit code 0)")
        return 4
    return 0


def cmd_mode(a, petsc_argv):
    from ..stability import eigenmode
    _check_spectrum_args(a, petsc_argv)
    PETSc, _ = petsc_env.import_petsc(_scalar_for(a), petsc_argv)
    flow = _baseflow(a, _material(a))
    problem, settings = _solve_options(a, PETSc)
    mode = eigenmode.compute(problem.at(flow, a.k), which=a.which, nev=a.nev, wavelengths=a.wavelengths, n_y=a.n_y,
                             n_t=a.n_t, settings=settings, near=a.near, target=a.target, comm=PETSc.COMM_WORLD)
    if PETSc.COMM_WORLD.getRank() != 0:
        return 0
    if a.output:
        params = {"k": a.k, "farfield": a.farfield, "method": a.method, "n_first": a.n, "order": a.order,
                  "gravity": a.gravity, "dissipation": a.dissipation, "which": a.which}
        results.write_mode(a.output, mode, {**params, "petsc_options": petsc_env.options(PETSc)})
    m = mode.mode
    summary = {"baseflow": flow.summary(), "k": a.k, "sigma": {"re": m.sigma.real, "im": m.sigma.imag},
               "error": m.error, "kind": m.kind, "n": m.n, "mechanisms": mode.split.table(),
               "shares_closure": mode.split.closure, "statements": mode.statements}
    if a.json:
        print(json.dumps(netcdf.finite(summary)))
        return 0
    print_flow(flow)
    print(f"k = {a.k:g}: sigma = {m.sigma.real:.8f} {m.sigma.imag:+.8f} i (error {m.error:.1e}, n {m.n})")
    print(f"{'mechanism':22s} {'Re share':>12s} {'Im share':>12s}   (sum - sigma: {mode.split.closure:.1e} |sigma|)")
    for row in mode.split.table():
        print(f"{row['term']:22s} {row['re']:12.6f} {row['im']:12.6f}")
    st = mode.statements
    print(f"vortex cells in depth {st['cells_in_depth']}; phase to the down-flow -w1(h): density "
          f"{st['density_phase_deg']:.1f} deg, velocity {st['velocity_phase_deg']:.1f} deg; drift velocity "
          f"{st['drift_velocity']:.5g}")
    return 0


def cmd_dispersion(a, petsc_argv):
    import numpy as np
    from ..studies import dispersion
    _settings(a)
    oblique_map = a.kx_max is not None
    if oblique_map and (a.kx != 0 or a.output):
        raise InputError("give --kx (one streamwise wavenumber, -o writes its relation) or --kx-max (a map from kx = "
                         "0; a sweep job with [modes] kx writes one), not both")
    PETSc, _ = petsc_env.import_petsc(_scalar_for(a, oblique_map or a.kx != 0), petsc_argv)
    flow = _baseflow(a, _material(a))
    problem, settings = _solve_options(a, PETSc)
    ks = np.linspace(a.k_min, a.k_max, a.nk)
    if oblique_map:
        return _oblique_map(a, flow, problem, ks, settings, PETSc)
    d = dispersion.compute(flow, ks, nev=a.nev, problem=problem, settings=settings, comm=PETSc.COMM_WORLD)
    if PETSc.COMM_WORLD.getRank() != 0:
        return 0
    if a.output:
        results.write_dispersion(a.output, d, flow, {"farfield": a.farfield, "method": a.method, "n_first": a.n,
                                                     "order": a.order, "petsc_options": petsc_env.options(PETSc)})
    rows = [{"k": float(k), "modes": [{"re": s.real, "im": s.imag, "error": e, "kind": c, "n": int(n), "limit": why}
                                      for s, e, c, n, why in zip(d.sigma[i], d.error[i], d.kind[i], d.n[i], d.limit[i])
                                      if c != dispersion.NO_MODE]}
            for i, k in enumerate(d.k)]
    summary = {"baseflow": flow.summary(), "dispersion": rows, "most_dangerous": d.most_dangerous, **d.info}
    if a.json:
        print(json.dumps(netcdf.finite(summary)))
        return 0
    print_flow(flow)
    print(f"{'k':>10s} {'Re sigma':>14s} {'Im sigma (+-)':>14s} {'error':>9s}  kind")
    for row in rows:
        for j, m in enumerate(row["modes"]):
            print(f"{row['k'] if j == 0 else '':>10} {m['re']:14.8f} {m['im']:14.8f} {m['error']:9.1e}  {m['kind']}")
    best = d.most_dangerous
    edge = " (at the end of the k range: the maximum may lie outside it)" if best["at_edge"] else ""
    print(f"most dangerous: k = {best['k']:.6g}, sigma = {best['re']:.8f} {best['im']:+.8f} i{edge}")
    return 0


def _oblique_map(a, flow, problem, ks, settings, PETSc) -> int:
    import numpy as np
    from ..studies import oblique
    from .. import parallel
    kxs = np.linspace(0.0, a.kx_max, a.nkx)
    world, comm, mapper = parallel.world(), PETSc.COMM_WORLD, map
    if world is not None and world.Get_size() > 1:   # the rows dealt over the ranks, each solved on its own
        comm, mapper = PETSc.COMM_SELF, parallel.mapper(world, progress=not a.quiet)
    m = oblique.compute(flow, kxs, ks, problem, nev=a.nev, mapper=mapper, settings=settings, comm=comm)
    if PETSc.COMM_WORLD.getRank() != 0:
        return 0
    summary = {"baseflow": flow.summary(), "kx": kxs.tolist(), "k": ks.tolist(),
               "growth": m.sigma[..., 0].real.tolist(), "frequency": m.sigma[..., 0].imag.tolist(),
               "most_dangerous": m.most_dangerous, "most_dangerous_transverse": m.transverse}
    if a.json:
        print(json.dumps(netcdf.finite(summary)))
        return 0
    print_flow(flow)
    print("Re sigma of the rightmost mode; rows kx, columns k = " + " ".join(f"{k:.4g}" for k in ks))
    for kx, row in zip(kxs, m.sigma[..., 0]):
        print(f"kx {kx:8.4g}: " + " ".join(f"{s.real:+.5f}" for s in row))
    for label, best in (("transverse", m.transverse), ("over (kx, k)", m.most_dangerous)):
        edge = " (at the edge of the map)" if best["at_edge"] else ""
        print(f"most dangerous {label}: kx = {best.get('kx', 0.0):.5g}, k = {best['k']:.5g}, sigma = "
              f"{best['re']:.8f} {best['im']:+.8f} i{edge}")
    return 0


def _along_thickness(a, petsc_argv, search):
    """search(material, h, problem, nev=, n_scan=, window=, settings=, comm=) of the line arguments (critical,
    onset), the guess table shared over the ranks first; (its result, the rank)."""
    from ..flows import guesses
    from .. import parallel
    _settings(a)
    lo, hi = a.nubar_window
    PETSc, _ = petsc_env.import_petsc(a.scalar, petsc_argv)
    material = _material(a)
    problem, settings = _solve_options(a, PETSc)
    guesses.share_table(material, parallel.world())
    result = search(material, a.h, problem, nev=a.nev, n_scan=a.n_scan, window=(lo, hi), settings=settings,
                    comm=PETSc.COMM_WORLD)
    return result, PETSc.COMM_WORLD.getRank()


def cmd_critical(a, petsc_argv):
    from ..studies import critical
    result, rank = _along_thickness(a, petsc_argv, critical.along_thickness)
    if rank == 0:
        print(json.dumps(netcdf.finite(result.summary()))) if a.json else print_critical(result)
    return 0


def cmd_onset(a, petsc_argv):
    from ..studies import onset
    result, rank = _along_thickness(a, petsc_argv, onset.onset)
    if rank == 0:
        print(json.dumps(netcdf.finite(result.to_dict()))) if a.json else print_onset(result)
    return 0


def cmd_sweep(a, petsc_argv):
    from ..jobs import runner, spec
    from .. import parallel
    work = spec.load(a.job_file)
    comm = parallel.world()
    size = comm.Get_size() if comm is not None else 1
    if not (isinstance(a.ranks_per_task, int) and 1 <= a.ranks_per_task <= size and size % a.ranks_per_task == 0):
        raise InputError(f"ranks-per-task must divide the {size} MPI rank(s), got {a.ranks_per_task}")
    PETSc, _ = petsc_env.import_petsc(_scalar_for(a, work.complex_modes), petsc_argv)
    if petsc_env.real_scalars() != work.problem.real:
        from dataclasses import replace
        work = replace(work, problem=replace(work.problem, real=not work.problem.real))
    counts = runner.run(work, a.output, comm=comm, ranks_per_task=a.ranks_per_task, resume=a.resume,
                       wait=a.wait, accept_changes=a.accept_changes,
                       provenance={"petsc_options": petsc_env.options(PETSc), "mpi_ranks": size,
                                   "ranks_per_task": a.ranks_per_task})
    if size > 1:   # every rank exits with rank 0's code
        counts = comm.bcast(counts, root=0)
    if world_rank() == 0:
        summary = {"output": a.output, "tasks": counts}
        print(json.dumps(summary) if a.json else f"wrote {a.output}: " + ", ".join(f"{v} {k}" for k, v in counts.items()))
    if counts["failed"] == sum(counts.values()):
        say(f"error: every task of the sweep failed ({counts['failed']}; each one's message is in {a.output})")
        return 5
    return 0


def cmd_demo(a, petsc_argv):
    """Point B by the Python API with the spectrum command's defaults (granslepc.api), at --n."""
    from .. import api
    from ..io.plot import plot_demo
    os.makedirs(a.output_dir, exist_ok=True)
    PETSc, _ = petsc_env.import_petsc(a.scalar, petsc_argv)
    print("granslepc demo: the paper's point B (e = 0.6, phi = 0.05, h = 12.8, nubar = 0.13), k = 0.2", flush=True)
    flow = api.flow(h=DEMO["h"], nubar=DEMO["nubar"], guess=DEMO["guess"], e=DEMO["e"], phi=DEMO["phi"])
    result = api.eigenmodes(flow, DEMO["k"], n=a.n, comm=PETSc.COMM_WORLD)
    if PETSc.COMM_WORLD.getRank() == 0:
        report(flow, result.result, False)
        h5 = result.to_netcdf(os.path.join(a.output_dir, "demo.h5"))
        png = plot_demo(result.result, os.path.join(a.output_dir, "demo.png"))
        print(f"wrote {h5} and {png}")
    return 0


def cmd_atlas(a, petsc_argv):
    from ..flows import atlas
    from .. import parallel
    material = _material(a)
    grid = atlas.Grid.spaced(tuple(a.theta_range), a.n_theta, tuple(a.nu_wall_range), a.n_nu_wall)
    if grid.nu_wall[-1] >= material.nu_m:
        raise InputError(f"nu-wall-range must lie in (0, nu_m = {material.nu_m}), got {a.nu_wall_range}")
    comm = parallel.world()
    result = atlas.compute(material, grid, h_max=a.h_max, mapper=parallel.mapper(comm))
    rank = comm.Get_rank() if comm is not None else 0
    if rank == 0:
        from ..io.plot import FIGURE2_H
        profiles = atlas.profiles(material, a.profile_theta, grid.nu_wall, a.n_profiles, min(a.h_max, FIGURE2_H))
        if a.output:
            from ..io.results import write_atlas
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
    from ..io.plot import plot_atlas, plot_mode, plot_sweep
    from ..io.netcdf import ATLAS_TITLE, MODE_TITLE, SPECTRUM_TITLE, SWEEP_TITLE
    prefix = a.output_prefix or os.path.splitext(a.atlas_file)[0]
    ranges.output("--output-prefix", prefix)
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


def cmd_channel(a, petsc_argv):
    from . import channel
    return channel.run(a, petsc_argv, _material(a), lambda material: _baseflow(a, material))


COMMANDS = {"info": cmd_info, "baseflow": cmd_baseflow, "spectrum": cmd_spectrum, "mode": cmd_mode,
            "dispersion": cmd_dispersion,
            "critical": cmd_critical, "onset": cmd_onset, "sweep": cmd_sweep, "atlas": cmd_atlas,
            "plot": cmd_plot, "demo": cmd_demo, "channel": cmd_channel}


def main(argv=None) -> int:
    argv = sys.argv[1:] if argv is None else list(argv)
    ours, petsc_argv = split_petsc(argv)
    parser = build_parser()
    a = parser.parse_args(ours)
    configure_logging(a.quiet)
    previous = {signum: signal.signal(signum, signalled) for signum in SIGNALS}
    try:
        return _run(a, petsc_argv)
    finally:
        for signum, handler in previous.items():
            signal.signal(signum, handler)


def _unused_petsc_options() -> None:
    """Warn of PETSc options nothing used (a misspelt -eps_* option is otherwise ignored silently)."""
    petsc = petsc_env.loaded()[0]
    unused = petsc_env.unused_options(petsc) if petsc is not None else []
    if unused:
        say(f"warning: PETSc options that nothing used (misspelt?): {' '.join(unused)}")


def _run(a, petsc_argv) -> int:
    from ..flows.baseflow import NoSteadyFlow
    from ..stability.eigenmode import ModeNotFound
    try:
        ranges.arguments(a)
        threads.for_cli(a.threads, os.environ)
        code = COMMANDS[a.command](a, petsc_argv)
        _unused_petsc_options()
        return code
    except KeyboardInterrupt:
        say("interrupted")
        return 130
    except BrokenPipeError:
        return closed_output()
    except ModeNotFound as exc:
        say(f"error: {exc}")
        return 4
    except NoSteadyFlow as exc:
        say(f"no steady flow: {exc}")
        return 3
    except (InputError, petsc_env.PetscUnavailable) as exc:  # job.JobError is an InputError
        say(f"error: {exc}")
        return 2
    except Exception as exc:
        petsc = petsc_env.loaded()[0]
        if petsc is not None and isinstance(exc, petsc.Error):
            options = " ".join(petsc_argv) or "none"
            reason = str(exc).strip().splitlines()[-1].lstrip("[0123456789] ")
            say(f"error: PETSc rejected the solver settings (PETSc options given: {options}): {reason}")
            return 2
        if isinstance(exc, OSError) and exc.errno in files.DISK_FULL:   # not ours: the message says what to do
            return fail(f"error: {exc.strerror}" + (f": {exc.filename}" if exc.filename else ""))
        if a.debug:
            raise
        return internal_error(exc)
