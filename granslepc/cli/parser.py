"""The command line's parser: every command's options (ranges and units in their help, from granslepc.ranges), and
the split of the argument list into ours and PETSc's options."""
from __future__ import annotations

import argparse

from .. import ranges
from ..errors import InputError
from ..numerics import petsc as petsc_env
from ..settings import DEFAULT, N_MAX, N_MAX_MDCHEB
from ..version import __version__
from .process import EXIT_CODES

PETSC_PREFIXES = ("-eps_", "-st_", "-pc_", "-ksp_", "-mat_", "-log", "-options_", "-malloc", "-info", "-bv_", "-ds_",
                  "-rg_", "-fn_")
DESCRIPTION = "Linear stability of rapid granular chute flows (Forterre & Pouliquen, JFM 2002) with PETSc/SLEPc"
DEMO = {"e": 0.6, "phi": 0.05, "h": 12.8, "nubar": 0.13, "k": 0.2, "guess": (21.27, 0.0615)}


def _is_number(text: str) -> bool:
    try:
        complex(text.replace("i", "j"))
    except ValueError:
        return False
    return True


def split_petsc(argv):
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


def pop_option(petsc_argv: list, name: str):
    """Remove `name` and its value from the PETSc options; return the value (None where absent)."""
    if name not in petsc_argv:
        return None
    i = petsc_argv.index(name)
    value = petsc_argv[i + 1] if i + 1 < len(petsc_argv) and _is_number(petsc_argv[i + 1]) else None
    if value is None:
        raise InputError(f"{name} needs a number, e.g. {name} -0.03+0.06i")
    del petsc_argv[i:i + 2]
    return value


def _option(group, *flags, **options):
    """group.add_argument(*flags, **options), its help followed by the option's valid range and units (the table
    the validation uses: granslepc.ranges)."""
    dest = options.get("dest") or next((f for f in flags if f.startswith("--")), flags[0]).lstrip("-").replace("-", "_")
    note = ranges.annotation(dest)
    if note and options.get("help"):
        options["help"] = f"{options['help']} {note}"
    return group.add_argument(*flags, **options)


def _material_only(p):
    from ..physics.closures import CLOSURES
    from ..physics.model import BULK_VISCOSITIES, FRICTION_FIELDS, PAPER_TYPOS, RADIAL_DISTRIBUTIONS, Material
    from ..ranges import RANGES
    from ..physics.walls import WALLS
    d = Material()   # the paper's material: the defaults
    g = p.add_argument_group("material (paper section 2)")
    _option(g, "--e", type=float, default=d.e, help=f"restitution coefficient, 0 < e <= 1 (default {d.e:g})")
    _option(g, "--e-w", type=float, default=None, help="particle-wall restitution (default: e)")
    _option(g, "--phi", type=float, default=d.phi, help=f"specularity coefficient phi of the wall (default {d.phi:g})")
    _option(g, "--nu-m", type=float, default=d.nu_m, help=f"maximum solid fraction (default {d.nu_m:g})")
    _option(g, "--g0", default=d.g0, choices=RADIAL_DISTRIBUTIONS, help=f"radial distribution g0 (default {d.g0})")
    _option(g, "--closure", default=None, choices=tuple(CLOSURES),
            help=f"kinetic-theory closure (`granslepc info --json` lists them; default {d.closure})")
    _option(g, "--ekt-c", type=float, default=d.ekt_c,
            help=f"constant c of the correlation length of closure extended (default {d.ekt_c:g})")
    for name in FRICTION_FIELDS:   # Johnson & Jackson's frictional stress (closure frictional)
        _option(g, f"--{name.replace('_', '-')}", type=float, default=getattr(d, name),
                help=f"{RANGES[name][5]} (default {getattr(d, name):g})")
    _option(g, "--wall", default=d.wall, choices=tuple(WALLS),
            help=f"wall conditions at the plane (`granslepc info --json` lists them; default {d.wall})")
    _option(g, "--bulk-viscosity", default=None, choices=BULK_VISCOSITIES,
            help="f0: table1 (the paper's, closure lun-table1) or lun (Lun et al. 1984, closure lun)")
    _option(g, "--paper-typo", action="append", default=[], dest="paper_typos", choices=sorted(PAPER_TYPOS),
            help="use this printed (erroneous) equation of the paper instead of the derived one, to test "
                 "what the paper's code may have carried (repeatable; default: none, the physics)")
    _option(p, "--json", action="store_true", help="print a JSON summary")


def _material_args(p):
    _material_only(p)
    b = p.add_argument_group("base flow: either --theta and --nu-wall, or --h and --nubar")
    _option(b, "--theta", type=float, help="inclination of the plane")
    _option(b, "--nu-wall", type=float, help="density at the plane nu0(0), below nu_m")
    _option(b, "--h", type=float, help="flow thickness (where the density falls to 1%% of its maximum)")
    _option(b, "--nubar", type=float, help="mean density over [0, h]")
    _option(b, "--guess", type=float, nargs=2, metavar=("THETA", "NU_WALL"),
            help="starting point (theta, nu_wall) of the (h, nubar) inversion (default: the shipped table)")
    _option(b, "--tol", type=float, default=1e-8, help="relative tolerance on (h, nubar) (default 1e-8)")


def _atlas_args(p):
    _material_only(p)
    g = p.add_argument_group("grid of (theta, nu0(0)) and root finding")
    _option(g, "--theta-range", type=float, nargs=2, default=(10.0, 35.0), metavar=("MIN", "MAX"),
            help="angles in degrees (default 10 35)")
    _option(g, "--n-theta", type=int, default=26, help="grid angles (default 26)")
    _option(g, "--nu-wall-range", type=float, nargs=2, default=(0.003, 0.55), metavar=("MIN", "MAX"),
            help="wall densities nu0(0), log-spaced (default 0.003 0.55)")
    _option(g, "--n-nu-wall", type=int, default=16, help="grid wall densities (default 16)")
    _option(g, "--h-max", type=float, default=float("inf"),
            help="thickest flow counted in the existence range (default: no limit, the paper's "
                 "definition; 30 for the window of figure 2)")
    _option(g, "--profile-theta", type=float, default=20.5, help="angle of the figure-3 profiles (default 20.5)")
    _option(g, "--n-profiles", type=int, default=6, help="profiles drawn at that angle (default 6)")
    _option(p, "-o", "--output", help="path of the HDF5 atlas file")


def _solver_args(p, nev: int):
    """The discretization and mode-finder settings shared by spectrum, dispersion, critical and onset."""
    from ..stability.domain import GRIDS
    g = p.add_argument_group("stability problem and discretization")
    _option(g, "--nev", type=int, default=nev, help=f"rightmost isolated modes wanted (default {nev})")
    _option(g, "--n", type=int, default=DEFAULT.n, help=f"first resolution, grid points (default {DEFAULT.n})")
    _option(g, "--sigma-tol", type=float, default=DEFAULT.sigma_tol,
            help=f"target on |sigma(n) - sigma(n/1.5)| / |sigma| (default {DEFAULT.sigma_tol:g}); n grows "
                 "by 1.5 until every reported mode meets it")
    _option(g, "--n-max", type=int,
            help=f"bound of the resolution (default max({N_MAX}, n); mdcheb: max({N_MAX_MDCHEB}, n))")
    _option(g, "--scout-n", type=int, default=DEFAULT.scout_n,
            help=f"points of the dense scout that locates the candidates (default {DEFAULT.scout_n})")
    _option(g, "--method", default=DEFAULT.method, choices=ranges.CHOICES["method"],
            help="fd: sparse FD + SLEPc (default); cheb: dense Chebyshev collocation (the paper's); "
                 "mdcheb: dense Chebyshev collocation on subdomains split at the free surface")
    _option(g, "--order", type=int, default=DEFAULT.order, choices=ranges.CHOICES["order"],
            help=f"finite-difference order (default {DEFAULT.order})")
    _option(g, "--grid", default=DEFAULT.grid, choices=GRIDS,
            help=f"map of the points: malik (eq 4.9) or adapted (clustered where the base flow varies: "
                 f"sharp free surfaces of dense flows; default {DEFAULT.grid})")
    _option(g, "--farfield", default="exact", choices=ranges.CHOICES["farfield"],
            help="exact: decaying subspace (default); paper: d/dz = -k")
    _option(g, "--max-memory", type=float, metavar="GIB",
            help="refuse resolutions whose factorisation needs more memory than this, in GiB (default "
                 "80 %% of the machine's memory)")
    m = p.add_argument_group("mechanism switches: the linearised equations only, never the base flow (section 6.1)")
    _option(m, "--gravity", type=float, default=1.0, help="scale of gravity (default 1)")
    _option(m, "--dissipation", type=float, default=1.0,
            help="scale of the collisional dissipation gamma (default 1; 0: the paper's gamma = 0)")


def _spectrum_args(p):
    _solver_args(p, nev=ranges.NEV[p.prog.split()[-1]])
    g = p.add_argument_group("wavenumber and targets")
    _option(g, "--k", type=float, required=p.prog.split()[-1] in ("spectrum", "mode"),
            help="transverse wavenumber k > 0, in 1/d")
    _option(g, "--kx", type=float, default=0.0,
            help="streamwise wavenumber of oblique modes exp(sigma t + i kx x + i k y), in 1/d (default 0: "
                 "the paper's transverse modes; kx != 0 runs in the complex PETSc build)")
    _option(g, "--target", help="a complex sigma in sqrt(g/d) (e.g. -0.03+0.06i): the nev eigenvalues nearest it "
                             "instead of "
                             "the rightmost (-eps_target too, negative and complex values included)")
    _option(g, "--near", nargs="+", metavar="SIGMA",
            help="refine these approximate complex eigenvalues, in sqrt(g/d), instead of scouting "
                 "(continuation)")
    _option(g, "--z-max", type=float, help="domain height in d (default max(5 h, 15 / k))")
    _option(g, "--z-h", type=float, help="half the points lie below z_h, in d (default h)")
    _option(p, "-o", "--output", help="path of the HDF5 result file")
    if p.prog.split()[-1] == "spectrum":
        _option(p, "--allow-partial", action="store_true",
                help="exit 0 even when no physical mode converged (default: exit code 4)")
        _option(p, "--confirm-n", type=int, metavar="N",
                help="after the resolution, re-solve each physical mode at N points (FD, MUMPS over the MPI ranks; "
                     "up to 50000 and beyond within --max-memory): the confirmed eigenvalue, its difference, time "
                     "and memory per rank")


def _dispersion_args(p):
    from ..studies.dispersion import K_GRID
    _solver_args(p, nev=ranges.NEV["dispersion"])
    g = p.add_argument_group("wavenumbers")
    _option(g, "--k-min", type=float, default=K_GRID[0], help=f"smallest k, in 1/d (default {K_GRID[0]:g})")
    _option(g, "--k-max", type=float, default=K_GRID[1], help=f"largest k, in 1/d (default {K_GRID[1]:g})")
    _option(g, "--nk", type=int, default=K_GRID[2], help=f"wavenumbers, evenly spaced (default {K_GRID[2]})")
    _option(g, "--kx", type=float, default=0.0,
            help="streamwise wavenumber of oblique modes, in 1/d (default 0: transverse; != 0: complex build)")
    _option(g, "--kx-max", type=float,
            help="map over (kx, k) with kx from 0 to this, and the most dangerous mode over both by 2-D "
                 "optimisation (default: none, one kx)")
    _option(g, "--nkx", type=int, default=6, help="streamwise wavenumbers of the map, evenly spaced (default 6)")
    _option(p, "-o", "--output", help="path of the HDF5 dispersion file (not for --kx-max: a sweep job's [modes] kx)")


def _critical_args(p, command="critical"):
    _material_only(p)
    from ..studies.critical import N_SCAN, NUBAR_WINDOW
    g = p.add_argument_group("line of the (h, nubar) plane")
    _option(g, "--h", type=float, required=True, help="flow thickness, in grain diameters")
    _option(g, "--nubar-window", type=float, nargs=2, default=NUBAR_WINDOW, metavar=("MIN", "MAX"),
            help=f"mean densities searched, within the steady-flow domain (default {NUBAR_WINDOW[0]:g} "
                 f"{NUBAR_WINDOW[1]:g}, figure 4)")
    _option(g, "--n-scan", type=int, default=N_SCAN,
            help=f"flows scanned before the root finding (default {N_SCAN}; onset: as densely, over the "
                 "parts of the window it searches)")
    _solver_args(p, nev=ranges.NEV[command])


def _channel_args(p):
    from ..stability import channel
    g = p.add_argument_group("channel and discretization")
    _option(g, "--width", type=float, required=True, help="channel width W, in d")
    _option(g, "--sidewalls", default="slip", choices=ranges.CHOICES["sidewalls"],
            help="slip: frictionless adiabatic sidewalls (default; the base flow is the plane's)")
    _option(g, "--kx", type=float, default=0.0, help="streamwise wavenumber, in 1/d (default 0; != 0: complex build)")
    _option(g, "--near", required=True, help="a complex sigma in sqrt(g/d): the modes nearest it")
    _option(g, "--nev", type=int, default=channel.NEV, help=f"modes wanted (default {channel.NEV})")
    _option(g, "--n-y", type=int, default=channel.N_Y,
            help=f"Chebyshev points across, at least {channel.N_Y_MIN} (default {channel.N_Y})")
    _option(g, "--n", type=int, default=channel.N_Z, help=f"grid points in z (default {channel.N_Z})")
    _option(g, "--sigma-tol", type=float, default=channel.SIGMA_TOL,
            help="physical where |sigma - sigma at (n_y, n) / 1.5| <= this max(|sigma|, 0.01) "
                 f"(default {channel.SIGMA_TOL:g})")
    _option(g, "--max-memory", type=float, metavar="GIB",
            help="refuse an (n_y, n) whose LU needs more memory than this, in GiB, estimated before assembling "
                 "(default 80 %% of the machine's memory)")
    _option(g, "-o", "--output", help="path of the HDF5 file of the modes, their eigenfunctions on (y, z) and the base flow")


def build_parser():
    p = argparse.ArgumentParser(prog="granslepc", description=DESCRIPTION,
                                formatter_class=argparse.RawDescriptionHelpFormatter,
                                epilog="exit codes:\n" + "\n".join(f"  {c:3d}  {m}" for c, m in EXIT_CODES.items()))
    _option(p, "--version", action="version", version=f"granslepc {__version__}")
    _option(p, "--scalar", choices=petsc_env.SCALARS, help="PETSc build: real (default) or complex")
    _option(p, "--debug", action="store_true", help="print the traceback of an internal error (exit code 1)")
    _option(p, "--threads", type=int,
            help="BLAS threads per process (default: OPENBLAS_NUM_THREADS / OMP_NUM_THREADS where set, else 1: "
                 "these problems are too small for a threaded BLAS, and MPI runs one process per core)")
    common = argparse.ArgumentParser(add_help=False)
    _option(common, "--quiet", action="store_true", help="warnings only (no progress lines)")
    sub = p.add_subparsers(dest="command", required=True)

    def command(name, help):
        return sub.add_parser(name, help=help, parents=[common])

    ip = command("info", help="versions, scalar type, direct solvers, the kinetic-theory closures and the walls")
    _option(ip, "--json", action="store_true",
            help="print a JSON object (with the closures and the walls: name, reference, parameters)")
    _material_args(command("baseflow", help="steady uniform flow (section 3)"))
    sp = command("spectrum", help="rightmost eigenvalues of the transverse modes (section 4)")
    _material_args(sp)
    _spectrum_args(sp)
    mp = command("mode", help="one physical mode: eigenfunctions, perturbed fields, free surface, "
                                     "adjoint and the growth rate split by mechanism (figures 7-10)")
    _material_args(mp)
    _spectrum_args(mp)
    g = mp.add_argument_group("the mode and its picture")
    _option(g, "--which", type=int, default=0, help="index of the physical mode, rightmost first (default 0)")
    _option(g, "--wavelengths", type=float, default=2.0, help="wavelengths in y of the fields (default 2)")
    _option(g, "--n-y", type=int, default=81, help="points in y (default 81)")
    _option(g, "--n-t", type=int, default=8, help="times over one period or e-folding time (default 8)")
    dp = command("dispersion", help="sigma(k) of one flow and its most dangerous mode (figure 5)")
    _material_args(dp)
    _dispersion_args(dp)
    _critical_args(command("critical", help="marginal points along a thickness h (figures 4 and 6)"))
    _critical_args(command("onset", help="the smallest inclination of an unstable steady flow of thickness h "
                                         "(over nubar): its flow, k_c, lambda_c / h, Im sigma"), "onset")
    sw = command("sweep", help="batch job: dispersion relations over a flow grid, critical searches and "
                                      "marginal curves by continuation (JOB.toml, see granslepc.jobs.spec); MPI groups "
                                      "split the tasks")
    _option(sw, "job_file", help="path of the TOML job file")
    _option(sw, "-o", "--output", required=True, help="path of the HDF5 result file (xarray/h5netcdf readable)")
    _option(sw, "--resume", action="store_true", help="complete a partial run from its journal OUT.parts")
    _option(sw, "--accept-changes", action="store_true",
            help="with --resume: keep journaled tasks computed by another version or with other settings "
                 "(default: refuse, exit 2)")
    _option(sw, "--wait", action="store_true",
            help="wait for another run writing the same OUT to end (default: refuse, exit 2)")
    _option(sw, "--ranks-per-task", type=int, default=1, help="MPI ranks that share one task (default 1)")
    _option(sw, "--json", action="store_true", help="print a JSON summary")
    _atlas_args(command("atlas", help="steady-flow atlas over (theta, nu0(0)), existence range, "
                                             "inverted boundary (section 3.2); MPI splits the rows"))
    pp = command("plot", help="figures (PNG and PDF) from an atlas file (figures 2, 3), a sweep file "
                                     "(figures 4, 5, 6, 11, 12) or a mode file (figures 7-10)")
    _option(pp, "atlas_file", metavar="FILE", help="path of an HDF5 file written by granslepc atlas, sweep or mode")
    _option(pp, "-o", "--output-prefix",
            help="path prefix of the figure files (default: the file name without .h5)")
    cp = command("channel", help="modes of a channel of finite width (issue 25, first part: slip sidewalls)")
    _material_args(cp)
    _channel_args(cp)
    dp = command("demo", help="the paper's point B (e 0.6, phi 0.05, h 12.8, nubar 0.13, k 0.2)")
    _option(dp, "-o", "--output-dir", default="demo-output",
            help="path of the folder for demo.h5 and demo.png (default demo-output)")
    _option(dp, "--n", type=int, default=DEFAULT.n, help=f"grid points (default {DEFAULT.n})")
    return p
