"""`granslepc channel`: the modes exp(sigma t + i kx x) of a channel of finite width (stability.channel) nearest a
target, each with its error from two resolutions in (y, z) and its kind; text or --json."""
from __future__ import annotations

import json
import time

from .. import ranges
from ..numerics import petsc as petsc_env
from .report import print_flow

def run(a, petsc_argv, material, flow_of) -> int:
    """Validate, solve and report; flow_of(material) gives the base flow (after the checks)."""
    from ..settings import Settings
    from ..stability import channel
    near = ranges.eigenvalue("--near", a.near)
    settings = Settings(n=a.n, sigma_tol=a.sigma_tol)
    channel.check_n_y("--n-y", a.n_y)
    PETSc, _ = petsc_env.import_petsc("complex" if a.kx != 0 and a.scalar != "real" else a.scalar, petsc_argv)
    flow = flow_of(material)
    problem = channel.ChannelProblem(flow, a.width, a.kx, a.sidewalls)
    start = time.perf_counter()
    result = channel.solve(problem, a.n_y, a.n, near, a.nev, settings, PETSc.COMM_WORLD, a.max_memory,
                           " (raise it with --max-memory GIB)")
    wall = time.perf_counter() - start
    if PETSc.COMM_WORLD.getRank() != 0:
        return 0
    if a.output:
        from ..io.results import write_channel
        write_channel(a.output, result, {"near": [near.real, near.imag], "sigma_tol": a.sigma_tol,
                                         "petsc_options": petsc_env.options(PETSc)})
    modes = result.modes
    sizes = result.sizes
    out = {"eigenvalues": [{"re": m.sigma.real, "im": m.sigma.imag, "error": m.error, "kind": m.kind} for m in modes],
           "width": a.width, "sidewalls": a.sidewalls, "kx": a.kx, "resolutions": sizes, "wall_s": wall,
           "baseflow": flow.summary()}
    if a.json:
        print(json.dumps(out, default=str))
        return 0
    print_flow(flow)
    for s in sizes:
        print(f"n_y {s['n_y']} x n_z {s['n_z']}: {s['unknowns']} unknowns, {s['nnz']} non-zeros, LU about "
              f"{s['factor_estimate_mib_per_rank']:.4g} MiB a rank")
    print(f"{'Re sigma':>16s} {'Im sigma':>16s} {'error':>10s}  kind")
    for m in modes:
        print(f"{m.sigma.real:16.10f} {m.sigma.imag:16.10f} {m.error:10.2e}  {m.kind}")
    return 0
