"""Find, choose and import a PETSc/SLEPc build (real or complex scalars).

granslepc works with any petsc4py/slepc4py >= 3.18 it can import (conda-forge, Spack, modules, Debian).
Debian ships a real and a complex build side by side, selected by PETSC_DIR/SLEPC_DIR; ``run/setup``
records both in ``<prefix>/share/granslepc/petsc-builds.json`` (``python -m granslepc.numerics.petsc record``)
so that ``granslepc --scalar complex`` or ``GRANSLEPC_SCALAR=complex`` switch builds without the user
exporting anything. Where no build is recorded, the environment is used as it is.
"""
from __future__ import annotations

import glob
import json
import os
import signal
import sys

from .. import ranges
from ..errors import InputError

MIN_VERSION = (3, 18)
SCALARS = ranges.CHOICES["scalar"]
_CONFIG_ENV = "GRANSLEPC_PETSC_CONFIG"
_INSTALL_HINT = (
    "install petsc4py and slepc4py >= 3.18: on Debian/Ubuntu run ./run/setup (or apt-get install "
    "python3-petsc4py-real python3-slepc4py-real python3-petsc4py-complex python3-slepc4py-complex), "
    "with conda 'conda install -c conda-forge petsc4py slepc4py mpi4py', with Spack 'spack install "
    "py-slepc4py', or load your site's PETSc/SLEPc module"
)


class PetscUnavailable(RuntimeError):
    """No usable petsc4py/slepc4py of the requested scalar type."""


def config_path() -> str:
    return os.environ.get(_CONFIG_ENV) or os.path.join(sys.prefix, "share", "granslepc", "petsc-builds.json")


def discover_debian_builds(root: str = "/usr/lib") -> dict:
    """Debian's PETSc/SLEPc build pairs, {'real': {...}, 'complex': {...}}, newest version first."""
    builds = {}
    for scalar in SCALARS:
        for petsc_dir in sorted(glob.glob(f"{root}/petscdir/petsc*/*-{scalar}"), reverse=True):
            version = os.path.basename(os.path.dirname(petsc_dir))[len("petsc"):]
            arch = os.path.basename(petsc_dir)
            slepc_dir = f"{root}/slepcdir/slepc{version}/{arch}"
            if os.path.isdir(slepc_dir):
                builds[scalar] = {"PETSC_DIR": petsc_dir, "SLEPC_DIR": slepc_dir}
                break
    return builds


def record(path: str | None = None) -> dict:
    """Write the discovered builds to the config file; return them."""
    builds = discover_debian_builds()
    path = path or config_path()
    os.makedirs(os.path.dirname(path), exist_ok=True)
    with open(path, "w") as fh:
        json.dump(builds, fh, indent=2)
    return builds


def recorded_builds() -> dict:
    try:
        with open(config_path()) as fh:
            return json.load(fh)
    except (OSError, ValueError):
        return {}


def requested_scalar(scalar: str | None = None) -> str | None:
    scalar = scalar or os.environ.get("GRANSLEPC_SCALAR") or None
    if scalar is not None and scalar not in SCALARS:
        raise InputError(f"scalar type must be one of {SCALARS} (GRANSLEPC_SCALAR / --scalar), got {scalar!r}")
    return scalar


def select(scalar: str | None = None) -> str | None:
    """Point PETSC_DIR/SLEPC_DIR at the recorded build of `scalar`; must run before petsc4py is imported."""
    scalar = requested_scalar(scalar)
    builds = recorded_builds()
    if scalar is None and "PETSC_DIR" not in os.environ and "real" in builds:
        scalar = "real"
    if scalar in builds:
        if "petsc4py.PETSc" in sys.modules and os.environ.get("PETSC_DIR") != builds[scalar]["PETSC_DIR"]:
            raise PetscUnavailable("petsc4py is already imported with another build; choose the scalar "
                                   "type before the first PETSc call")
        os.environ.update(builds[scalar])
        _use_build_python_path(builds, scalar)
    return scalar


def _use_build_python_path(builds: dict, scalar: str) -> None:
    """Debian's petsc4py.pth/slepc4py.pth put $PETSC_DIR|$SLEPC_DIR/lib/python3/dist-packages on sys.path
    when the interpreter starts; changing the variables later must swap those entries too."""
    sub = os.path.join("lib", "python3", "dist-packages")
    dirs = ("PETSC_DIR", "SLEPC_DIR")
    known = {os.path.normpath(os.path.join(b[d], sub)) for b in builds.values() for d in dirs if d in b}
    sys.path[:] = [p for p in sys.path if os.path.normpath(p) not in known]
    for d in dirs:
        path = os.path.join(builds[scalar][d], sub)
        if os.path.isdir(path):
            sys.path.append(path)


_LOADED = {}   # the build chosen by the first import: PETSc is one per process


def import_petsc(scalar: str | None = None, argv: list[str] | None = None):
    """Import (PETSc, SLEPc) of the requested scalar type, passing `argv` options to PETSc. The first call
    chooses the build (PETSC_DIR/SLEPC_DIR, once; scalar None: GRANSLEPC_SCALAR, else real); later calls
    return it, or refuse another scalar type asked for explicitly (the environment's default only counts for
    the first call: --kx may have chosen the complex build over it)."""
    if _LOADED:
        if scalar not in (None, _LOADED["scalar"]):
            raise PetscUnavailable(f"the {_LOADED['scalar']} PETSc build is already loaded in this process; "
                                   f"choose the scalar type before the first PETSc call")
        return _LOADED["modules"]
    scalar = select(scalar)
    try:
        import petsc4py
        import slepc4py
    except ImportError as exc:
        raise PetscUnavailable(f"petsc4py/slepc4py not importable ({exc}); {_INSTALL_HINT}") from exc
    args = [sys.argv[0]] + list(argv or [])
    signums = (signal.SIGINT, signal.SIGHUP, signal.SIGQUIT, signal.SIGTERM)
    python_handlers = {s: signal.getsignal(s) for s in signums}
    mask = signal.pthread_sigmask(signal.SIG_BLOCK, signums)   # one arriving meanwhile waits for Python's handler
    try:
        petsc4py.init(args)
        slepc4py.init(args)
        from petsc4py import PETSc
        from slepc4py import SLEPc
    except Exception as exc:  # a broken PETSC_DIR raises ImportError/RuntimeError from the C layer
        raise PetscUnavailable(f"petsc4py/slepc4py failed to load with PETSC_DIR="
                               f"{os.environ.get('PETSC_DIR')!r} ({exc}); {_INSTALL_HINT}") from exc
    finally:
        # PETSc's own handlers replace Python's (cli: a signal ends every rank)
        for sig, handler in python_handlers.items():
            if callable(handler):
                signal.signal(sig, handler)
        signal.pthread_sigmask(signal.SIG_SETMASK, mask)
    version = PETSc.Sys.getVersion()
    if tuple(version[:2]) < MIN_VERSION or tuple(SLEPc.Sys.getVersion()[:2]) < MIN_VERSION:
        raise PetscUnavailable(f"PETSc/SLEPc {version} found, >= 3.18 needed; {_INSTALL_HINT}")
    have = "complex" if PETSc.ScalarType().dtype.kind == "c" else "real"
    if scalar is not None and have != scalar:
        raise PetscUnavailable(f"a {scalar} PETSc build was requested but the importable one "
                               f"(PETSC_DIR={os.environ.get('PETSC_DIR')!r}) is {have}; point PETSC_DIR/"
                               f"SLEPC_DIR at a {scalar} build or run ./run/setup")
    PETSc.Sys.pushErrorHandler("python")  # errors become PETSc.Error carrying PETSc's trace, not printed by C
    _LOADED.update(scalar=have, modules=(PETSc, SLEPc))
    return PETSc, SLEPc


def loaded() -> tuple:
    """(PETSc, SLEPc) of the build import_petsc loaded in this process, or (None, None) before it did."""
    return _LOADED.get("modules", (None, None))


def communicator(group):
    """PETSc's communicator over the mpi4py communicator `group` (None for None: PETSc's default), in the build
    import_petsc loaded."""
    if group is None:
        return None
    PETSc = loaded()[0] or import_petsc()[0]
    return PETSc.Comm(group)


def unused_options(PETSc) -> list[str]:
    """Options of PETSc's database that nothing has used so far (PetscOptionsLeftGet, as -options_left reports
    at exit), as '-name value' strings; [] where the C function cannot be reached."""
    import ctypes
    try:
        lib = ctypes.CDLL(PETSc.__file__)
        get, restore = lib.PetscOptionsLeftGet, lib.PetscOptionsLeftRestore
    except (OSError, AttributeError):
        return []
    integer = ctypes.c_int64 if PETSc.IntType().itemsize == 8 else ctypes.c_int32
    count, names, values = integer(), ctypes.POINTER(ctypes.c_char_p)(), ctypes.POINTER(ctypes.c_char_p)()
    args = (None, ctypes.byref(count), ctypes.byref(names), ctypes.byref(values))
    if get(*args) != 0:
        return []
    left = [f"-{names[i].decode()}" + (f" {values[i].decode()}" if values[i] else "") for i in range(count.value)]
    restore(*args)
    return left


def main(argv: list[str] | None = None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    if argv[:1] != ["record"]:
        print("usage: python -m granslepc.numerics.petsc record [PATH]", file=sys.stderr)
        return 2
    builds = record(argv[1] if len(argv) > 1 else None)
    print(json.dumps(builds, indent=2))
    return 0


if __name__ == "__main__":
    sys.exit(main())
