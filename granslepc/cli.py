"""Command line: granslepc {info, baseflow, spectrum, atlas, plot, demo}. Bad input exits with code 2 and writes nothing.

PETSc/SLEPc options (-eps_*, -st_*, -pc_*, -ksp_*, -mat_*, -log_view, ...) anywhere on the line are passed
to PETSc's options database.
"""
from __future__ import annotations

import argparse
import json
import math
import os
import sys

from . import __version__, petsc_env

PETSC_PREFIXES = ("-eps_", "-st_", "-pc_", "-ksp_", "-mat_", "-log", "-options_", "-malloc", "-info", "-bv_", "-ds_",
                  "-rg_", "-fn_")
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
        raise ValueError(f"{name} needs a number, e.g. {name} -0.03+0.06i")
    del petsc_argv[i:i + 2]
    return value


def parse_sigma(text) -> complex:
    """A complex eigenvalue from '0.1', '-0.03+0.06i' or '-0.03+0.06j'; finite."""
    try:
        value = complex(str(text).replace("i", "j").replace(" ", ""))
    except ValueError:
        raise ValueError(f"an eigenvalue must be a number like -0.03+0.06i, got {text!r}") from None
    if not (math.isfinite(value.real) and math.isfinite(value.imag)):
        raise ValueError(f"an eigenvalue must be finite, got {text!r}")
    return value


def _material_only(p):
    from .model import PAPER_TYPOS
    g = p.add_argument_group("material (paper section 2)")
    g.add_argument("--e", type=float, default=0.6, help="restitution coefficient, 0 < e <= 1 (default 0.6)")
    g.add_argument("--e-w", type=float, default=None, help="particle-wall restitution (default: e)")
    g.add_argument("--phi", type=float, default=0.05, help="wall parameter phi > 0 (default 0.05)")
    g.add_argument("--nu-m", type=float, default=0.6, help="maximum solid fraction (default 0.6)")
    g.add_argument("--g0", default="lun-savage", help="radial distribution: lun-savage | carnahan-starling")
    g.add_argument("--bulk-viscosity", default="table1", help="f0: table1 (paper) | lun (Lun et al. 1984)")
    g.add_argument("--paper-typo", action="append", default=[], metavar="NAME", dest="paper_typos",
                   help="use this printed (erroneous) equation of the paper instead of the derived one, to test "
                        "what the paper's code may have carried (repeatable): " + ", ".join(PAPER_TYPOS))
    p.add_argument("--json", action="store_true", help="print a JSON summary")


def _material_args(p):
    _material_only(p)
    b = p.add_argument_group("base flow: either --theta and --nu-wall, or --h and --nubar")
    b.add_argument("--theta", type=float, help="inclination in degrees, 0 < theta < 90")
    b.add_argument("--nu-wall", type=float, help="density at the plane nu0(0), 0 < nu_wall < nu_m")
    b.add_argument("--h", type=float, help="flow thickness (1%% of max density), in grain diameters")
    b.add_argument("--nubar", type=float, help="mean density over [0, h]")
    b.add_argument("--guess", type=float, nargs=2, metavar=("THETA", "NU_WALL"),
                   help="starting point of the (h, nubar) inversion")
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
    g.add_argument("--profile-theta", type=float, default=20.5, help="angle of the figure-3 profiles (20.5)")
    g.add_argument("--n-profiles", type=int, default=6, help="profiles drawn at that angle (default 6)")
    p.add_argument("-o", "--output", help="HDF5 atlas file")


def _spectrum_args(p):
    from .spectrum import N_MAX, SCOUT_N, SIGMA_TOL
    g = p.add_argument_group("stability problem and discretization")
    g.add_argument("--k", type=float, required=p.prog.endswith("spectrum"),
                   help="transverse wavenumber k > 0, in 1/d")
    g.add_argument("--nev", type=int, default=4, help="rightmost isolated modes wanted (default 4; -eps_nev too)")
    g.add_argument("--target", help="complex sigma (e.g. -0.03+0.06i): the nev eigenvalues nearest it instead of "
                                    "the rightmost (-eps_target too, negative and complex values included)")
    g.add_argument("--near", nargs="+", metavar="SIGMA",
                   help="refine these approximate eigenvalues instead of scouting (continuation)")
    g.add_argument("--n", type=int, default=400, help="first resolution, grid points (default 400)")
    g.add_argument("--sigma-tol", type=float, default=SIGMA_TOL,
                   help=f"target on |sigma(n) - sigma(n/1.5)| / |sigma| (default {SIGMA_TOL:g}); n grows by 1.5 "
                        "until every reported mode meets it")
    g.add_argument("--n-max", type=int, help=f"bound of the resolution (default max({N_MAX}, n))")
    g.add_argument("--scout-n", type=int, default=SCOUT_N,
                   help=f"points of the dense scout that locates the candidates (default {SCOUT_N})")
    g.add_argument("--method", default="fd", choices=("fd", "cheb"),
                   help="fd: sparse FD + SLEPc (default); cheb: dense Chebyshev collocation (the paper's)")
    g.add_argument("--order", type=int, default=8, help="finite-difference order: 2, 4, 6, 8, 10 (default 8)")
    g.add_argument("--z-max", type=float, help="domain height in d (default max(5 h, 15 / k))")
    g.add_argument("--z-h", type=float, help="half the points lie below z_h, in d (default h)")
    g.add_argument("--farfield", default="exact", choices=("exact", "paper"),
                   help="exact: decaying subspace (default); paper: d/dz = -k")
    p.add_argument("-o", "--output", help="HDF5 result file")


def build_parser():
    p = argparse.ArgumentParser(prog="granslepc", description=__doc__.splitlines()[0])
    p.add_argument("--version", action="version", version=f"granslepc {__version__}")
    p.add_argument("--scalar", choices=petsc_env.SCALARS, help="PETSc build: real (default) or complex")
    sub = p.add_subparsers(dest="command", required=True)
    sub.add_parser("info", help="versions, scalar type and direct solvers")
    _material_args(sub.add_parser("baseflow", help="steady uniform flow (section 3)"))
    sp = sub.add_parser("spectrum", help="rightmost eigenvalues of the transverse modes (section 4)")
    _material_args(sp)
    _spectrum_args(sp)
    _atlas_args(sub.add_parser("atlas", help="steady-flow atlas over (theta, nu0(0)), existence range, "
                                             "inverted boundary (section 3.2); MPI splits the rows"))
    pp = sub.add_parser("plot", help="figures 2 and 3 (PNG and PDF) from an atlas file")
    pp.add_argument("atlas_file", help="HDF5 file written by granslepc atlas")
    pp.add_argument("-o", "--output-prefix", help="prefix of the figure files (default: the file name)")
    dp = sub.add_parser("demo", help="the paper's point B (e 0.6, phi 0.05, h 12.8, nubar 0.13, k 0.2)")
    dp.add_argument("-o", "--output-dir", default="demo-output", help="folder for demo.h5 and PNGs")
    dp.add_argument("--n", type=int, default=400)
    return p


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
        raise ValueError("give either --theta and --nu-wall, or --h and --nubar")
    if by_angle:
        return baseflow.solve(material, a.theta, a.nu_wall)
    return sweep.on_root(lambda: inverse.solve(material, a.h, a.nubar, tol=a.tol, guess=a.guess), sweep.world())


def cmd_info(a, petsc_argv):
    import h5py
    import mpi4py
    import numpy
    PETSc, SLEPc = petsc_env.import_petsc(a.scalar, petsc_argv)
    import petsc4py
    import slepc4py
    solvers = []
    for name in ("mumps", "superlu_dist"):
        solvers.append(name) if PETSc.Sys.hasExternalPackage(name) else None
    info = {"granslepc": __version__, "petsc": ".".join(map(str, PETSc.Sys.getVersion())),
            "slepc": ".".join(map(str, SLEPc.Sys.getVersion())), "petsc4py": petsc4py.__version__,
            "slepc4py": slepc4py.__version__, "mpi4py": mpi4py.__version__, "h5py": h5py.__version__,
            "numpy": numpy.__version__, "scalar_type": numpy.dtype(PETSc.ScalarType).name,
            "direct_solvers": solvers, "PETSC_DIR": os.environ.get("PETSC_DIR")}
    for key, value in info.items():
        print(f"{key:15s} {value}")
    return 0


def cmd_baseflow(a, petsc_argv):
    flow = _baseflow(a, _material(a))
    s = flow.summary()
    if a.json:
        print(json.dumps(s))
    else:
        for key, value in s.items():
            print(f"{key:10s} {value}")
    return 0


def _check_spectrum_args(a, petsc_argv):
    from .spectrum import check_resolution
    target = _pop_option(petsc_argv, "-eps_target")
    if target is not None:
        a.target = target
    nev = _pop_option(petsc_argv, "-eps_nev")
    if nev is not None:
        if not float(complex(nev).real).is_integer():
            raise ValueError(f"-eps_nev must be an integer >= 1, got {nev!r}")
        a.nev = int(complex(nev).real)
    if not (isinstance(a.k, float) and math.isfinite(a.k) and a.k > 0):
        raise ValueError(f"k must be > 0, got {a.k!r}")
    check_resolution(a.method, a.n, a.order)
    if a.nev < 1:
        raise ValueError(f"nev must be >= 1, got {a.nev}")
    if not (math.isfinite(a.sigma_tol) and a.sigma_tol > 0):
        raise ValueError(f"sigma-tol must be > 0, got {a.sigma_tol!r}")
    if a.n_max is not None and a.n_max < a.n:
        raise ValueError(f"n-max must be >= n = {a.n}, got {a.n_max}")
    if a.scout_n < 40:
        raise ValueError(f"scout-n must be >= 40, got {a.scout_n}")
    a.target = None if a.target is None else parse_sigma(a.target)
    a.near = None if a.near is None else [parse_sigma(s) for s in a.near]
    if a.target is not None and a.near is not None:
        raise ValueError("give --target or --near, not both")
    _check_output(a.output)


def run_spectrum(a, petsc_argv, material=None, flow=None):
    from . import spectrum
    from .operator import StabilityProblem
    _check_spectrum_args(a, petsc_argv)
    PETSc, _ = petsc_env.import_petsc(a.scalar, petsc_argv)
    material = material or _material(a)
    flow = flow or _baseflow(a, material)
    real = PETSc.ScalarType().dtype.kind != "c"
    problem = StabilityProblem(flow, a.k, farfield=a.farfield, real=real)
    result = spectrum.compute(problem, nev=a.nev, n=a.n, method=a.method, order=a.order, z_max=a.z_max,
                              z_h=a.z_h, sigma_tol=a.sigma_tol, n_max=a.n_max, near=a.near, target=a.target,
                              comm=PETSc.COMM_WORLD, scout_n=a.scout_n)
    result.info["petsc_options"] = PETSc.Options().getAll()
    result.info["petsc_options_unused"] = petsc_env.unused_options(PETSc)
    rank = PETSc.COMM_WORLD.getRank()
    params = {"k": a.k, "kx": 0.0, "farfield": a.farfield, "method": a.method, "n_first": a.n, "order": a.order}
    if a.output and rank == 0:
        from .results import write_spectrum
        write_spectrum(a.output, result, params)
    return flow, result, rank


def _report(flow, result, as_json):
    eig = [{"re": m.sigma.real, "im": m.sigma.imag, "error": m.error, "kind": m.kind, "physical": m.physical,
            "residual": m.residual, "n": m.n} for m in result.modes]
    summary = {"baseflow": flow.summary(), "eigenvalues": eig,
               "rejected": [{"re": m.sigma.real, "im": m.sigma.imag, "error": m.error, "kind": m.kind, "n": m.n}
                            for m in result.rejected], **result.info}
    if as_json:
        print(json.dumps(_finite(summary), default=str))
        return
    print("base flow: " + ", ".join(f"{k} = {v:.6g}" if isinstance(v, float) else f"{k} = {v}"
                                    for k, v in flow.summary().items()))
    info = result.info
    lo, hi = info["continuum"]
    print(f"continuous spectrum: [{lo:.6g}, {hi:.6g}] on the real axis (dilute far field), excluded")
    print(f"{info['solver']}: {info['source']} gave {info['targets']} target(s); {info['converged']} converged of "
          f"{info['requested']} requested (all converged: {info['all_converged']}, at most {info['iterations_max']} "
          f"restart(s) of max_it {info.get('max_it', '-')}, ncv {info.get('ncv', '-')}, tol {info.get('tolerance', '-')})")
    print(f"resolution: n = {info['n']} (levels {info['n_levels']}, bound {info['n_max']}), error vs n = "
          f"{info['n_coarse']}, sigma_tol = {info['sigma_tol']:g}, z_max = {info['z_max']:.4g}")
    if info.get("petsc_options_unused"):
        print(f"WARNING: PETSc options that nothing used: {' '.join(info['petsc_options_unused'])}")
    if not result.modes:
        print(f"no isolated mode among the {info['targets']} candidate(s): the rightmost spectrum is the continuum")
    print(f"{'Re sigma':>16s} {'Im sigma (+-)':>16s} {'error':>10s} {'residual':>10s}  kind")
    for m in result.modes:
        print(f"{m.sigma.real:16.10f} {m.sigma.imag:16.10f} {m.error:10.2e} {m.residual:10.2e}  {m.kind}")
    counts = {kind: sum(m.kind == kind for m in result.rejected) for kind in ("spurious", "continuum")}
    print(f"rejected on the way: {counts['spurious']} spurious, {counts['continuum']} continuum")


def _finite(value):
    """The value with non-finite floats as None (valid JSON: no bare NaN or Infinity)."""
    if isinstance(value, float):
        return value if math.isfinite(value) else None
    if isinstance(value, dict):
        return {key: _finite(item) for key, item in value.items()}
    if isinstance(value, (list, tuple)):
        return [_finite(item) for item in value]
    return value


def cmd_spectrum(a, petsc_argv):
    flow, result, rank = run_spectrum(a, petsc_argv)
    if rank == 0:
        _report(flow, result, a.json)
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


def _check_output(path):
    if path and not os.path.isdir(os.path.dirname(os.path.abspath(path))):
        raise ValueError(f"output folder of {path!r} does not exist")


def cmd_atlas(a, petsc_argv):
    from . import atlas, sweep
    material = _material(a)
    grid = atlas.Grid.spaced(tuple(a.theta_range), a.n_theta, tuple(a.nu_wall_range), a.n_nu_wall)
    if grid.nu_wall[-1] >= material.nu_m:
        raise ValueError(f"nu-wall-range must lie in (0, nu_m = {material.nu_m}), got {a.nu_wall_range}")
    if not (isinstance(a.n_profiles, int) and 1 <= a.n_profiles <= 50):
        raise ValueError(f"n-profiles must be in [1, 50], got {a.n_profiles}")
    from .baseflow import check_angle
    check_angle(a.profile_theta)
    _check_output(a.output)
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
    if not os.path.isfile(a.atlas_file):
        raise ValueError(f"atlas file {a.atlas_file!r} does not exist")
    from .plot import plot_atlas
    prefix = a.output_prefix or os.path.splitext(a.atlas_file)[0]
    _check_output(prefix)
    for name in plot_atlas(a.atlas_file, prefix):
        print(f"wrote {name}")
    return 0


COMMANDS = {"info": cmd_info, "baseflow": cmd_baseflow, "spectrum": cmd_spectrum, "atlas": cmd_atlas,
            "plot": cmd_plot, "demo": cmd_demo}


def main(argv=None) -> int:
    argv = sys.argv[1:] if argv is None else list(argv)
    ours, petsc_argv = _split_petsc(argv)
    parser = build_parser()
    a = parser.parse_args(ours)
    from .baseflow import NoSteadyFlow
    try:
        return COMMANDS[a.command](a, petsc_argv)
    except (ValueError, NoSteadyFlow, petsc_env.PetscUnavailable) as exc:
        print(f"granslepc: error: {exc}", file=sys.stderr)
        return 2
    except Exception as exc:
        petsc = sys.modules.get("petsc4py.PETSc")
        if petsc is not None and isinstance(exc, petsc.Error):
            options = " ".join(petsc_argv) or "none"
            print(f"granslepc: error: PETSc rejected the solver settings (PETSc options given: {options}): "
                  f"{exc}", file=sys.stderr)
            return 2
        raise
