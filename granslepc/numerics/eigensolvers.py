"""Eigen-solvers for A x = sigma B x (B singular), two entry points as in Dedalus:

* :func:`solve_dense`: every finite eigenvalue by the QZ algorithm (scipy) with eigenvectors, without them by
  the standard eigenproblem of the shifted and inverted pencil (:func:`pencil_values`), or the `nev` nearest
  a point by dense shift-and-invert. Serial, for small problems and references.
* :func:`solve_sparse`: the `nev` eigenpairs nearest a (complex) target by SLEPc Krylov-Schur with
  shift-and-invert on distributed PETSc AIJ matrices and an LU factorisation (MUMPS, SuperLU_dist).
  A real PETSc build takes complex targets through the real equivalent form of the shifted pencil
  (:func:`real_equivalent`), so both builds aim anywhere in the complex plane.

PETSc/SLEPc and MPI live here (and in the sweep layer) only. Options of PETSc's database (-eps_*, -st_*,
-pc_*, -ksp_*, -mat_*) override these settings (EPS.setFromOptions); the report gives what SLEPc used.
"""
from __future__ import annotations

import dataclasses
import logging
import resource

import numpy as np
import scipy.linalg
import scipy.sparse as sps
import scipy.sparse.linalg as spla

from .. import ranges
from ..errors import InputError
from . import equilibration, petsc

DIRECT_SOLVERS = ranges.CHOICES["direct_solver"]
# auto: PETSc's own sequential LU on one rank (reverse Cuthill-McKee ordering: the FD matrices are banded;
# 2-3x faster than MUMPS there, run/bench/spectrum), MUMPS on several; an auto LU that fails is redone by MUMPS
log = logging.getLogger(__name__)
MAX_ABS = 1e6   # eigenvalues beyond this modulus are the infinite ones of the singular B
DENSE_SHIFT = 1.0   # the shift s of pencil_values: right of the growth rates met (|sigma| < 0.1), not one of them
MUMPS_RELAXATIONS = (80, 320)   # ICNTL(14), MUMPS's extra working space in % of its analysis (default 20), tried in
                                # turn where its factorisation runs out of it (pivoting filled more than analysed:
                                # the complex channel at n_y 12, n_z 100 on 2 ranks), unless the user set it
MUMPS_SHORT = (-8, -9)          # INFOG(1): its integer, its real working space too small
START_SEED = 20021   # of start_vector
DENSE_MAX_IT = 300   # Arnoldi restarts of the dense shift-and-invert (ARPACK's default, 10 n, never ends when a
                     # target sits in the continuum's crowd: what has not converged by then is reported missing)


@dataclasses.dataclass
class Eigenpairs:
    """Eigenvalues (complex), eigenvectors (columns, complex, global), relative residuals and the solver's
    report (what it was asked, what it used, what converged)."""

    values: np.ndarray
    vectors: np.ndarray
    residuals: np.ndarray
    info: dict


def solve_dense(A, B, near: complex | None = None, nev: int = 6, vectors: bool = True) -> Eigenpairs:
    """All finite eigenpairs by QZ (infinite eigenvalues of the singular B removed), or, with `near`, the `nev`
    nearest that point by shift-and-invert Arnoldi on the dense LU of A - near B, started from start_vector (the
    same pencil gives the same eigenpairs whatever was solved before); each on the equilibrated pencil
    (equilibration.ruiz; the residuals are its, relative to its norm)."""
    r, c = equilibration.ruiz(A, B)
    A, B = ((M.toarray() if sps.issparse(M) else np.asarray(M)) * r[:, None] * c[None, :] for M in (A, B))
    if near is None:
        if vectors:
            w, V, solver = *scipy.linalg.eig(A, B), "scipy QZ"
        else:
            w, V, solver = pencil_values(A, B), np.zeros((A.shape[0], 0)), "scipy shifted and inverted"
    else:
        lu = scipy.linalg.lu_factor(A.astype(complex) - near * B)
        op = spla.LinearOperator(A.shape, matvec=lambda x: scipy.linalg.lu_solve(lu, B @ x), dtype=complex)
        try:
            mu, V = spla.eigs(op, k=nev, which="LM", tol=1e-14, maxiter=DENSE_MAX_IT,
                              v0=start_vector(A.shape[0]))
        except spla.ArpackNoConvergence as exc:  # the converged ones are kept, the count is reported
            mu, V = exc.eigenvalues, exc.eigenvectors
        w = near + 1.0 / mu
        solver = f"ARPACK dense shift-and-invert near {complex(near):.6g}"
    keep = np.isfinite(w) & (np.abs(w) < MAX_ABS)
    w = w[keep]
    if V.shape[1]:
        V = V[:, keep]
        res = np.linalg.norm(A @ V - (B @ V) * w, axis=0) / np.maximum(np.linalg.norm(V, axis=0), 1e-300)
        res /= max(np.linalg.norm(A, 1), 1.0)
        V = V * c[:, None]
    else:
        res = np.full(w.size, np.nan)
    requested = w.size if near is None else nev
    return Eigenpairs(w, V, res, {"solver": solver, "converged": int(w.size), "requested": int(requested),
                                  "all_converged": bool(w.size >= requested)})


def start_vector(size: int) -> np.ndarray:
    """A fixed complex start vector of the dense Arnoldi (pseudo-random, seed START_SEED, as ARPACK's own is
    random; the infinite eigenvalues are mu = 0 of the shifted and inverted pencil and never the largest).
    ARPACK's own start vector comes from a generator whose state carries over between calls: h 30, nubar 0.3,
    k 0.0603, mdcheb n 600 gave one eigenvalue from two targets to 7e-11 in a fresh process and 1.9e-9 after
    other solves. (The operator applied to it first changes what a target inside a crowd singular to rounding
    returns: at h 8.5, nubar 0.4, k 1 a value 0.02 from the target, neither the target's shadow nor QZ's nearest
    eigenvalue.)"""
    rng = np.random.default_rng(START_SEED)
    return rng.standard_normal(size) + 1j * rng.standard_normal(size)


def pencil_values(A: np.ndarray, B: np.ndarray, shift: float = DENSE_SHIFT) -> np.ndarray:
    """The eigenvalues of the pencil (A, B), sigma = shift + 1 / mu with mu those of (A - shift B)^-1 B (dense LU,
    then Hessenberg QR: the scouts' FD pencils at n 100-225, 5 fields, 4-12x faster than QZ, the same finite
    eigenvalues to rounding: measured 1e-10 relative, 3e-6 at the ill-conditioned end of the continuum's crowd
    near -2); the infinite ones of the singular B come out as mu ~ 0 (removed by the caller, MAX_ABS). QZ
    where A - shift B is singular."""
    try:
        shifted = scipy.linalg.lu_factor(A - shift * B, check_finite=False)
    except (ValueError, np.linalg.LinAlgError):
        return scipy.linalg.eigvals(A, B)
    M = scipy.linalg.lu_solve(shifted, B, check_finite=False)
    if not np.all(np.isfinite(M)):
        return scipy.linalg.eigvals(A, B)
    mu = scipy.linalg.eigvals(M, overwrite_a=True, check_finite=False)
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):   # mu ~ 0: the infinite ones
        return shift + 1.0 / mu


def node_partition(n_nodes: int, n_fields: int, size: int, rank: int) -> tuple[int, int]:
    """Row range [start, end) of a rank: whole nodes, split as evenly as possible."""
    base, extra = divmod(n_nodes, size)
    first = rank * base + min(rank, extra)
    count = base + (rank < extra)
    return n_fields * first, n_fields * (first + count)


def real_equivalent(A, B, shift: complex, n_fields: int):
    """(M, D): the real pencil equivalent to (A - shift B, B) for real A, B; unknowns interleaved node by node
    as [Re x (n_fields), Im x (n_fields)], so a rank still owns whole nodes (2 n_fields unknowns a node).
    A and B may hold only some nodes' rows (rows of whole nodes, global columns): M and D then hold those
    nodes' rows of the equivalent pencil.

    M = [[A - a B, b B], [-b B, A - a B]], D = diag(B, B) with shift = a + i b. An eigenpair (theta, [p; q]) of
    (M, D) gives x = p + i q with (A - shift B) x = theta B x, so sigma = shift + theta; the images conj(theta)
    have p + i q = 0 and are recognised by that.
    """
    a, b = shift.real, shift.imag
    A, B = A.real.tocsr(), B.real.tocsr()
    shifted = A - a * B
    M = sps.vstack([sps.hstack([shifted, b * B]), sps.hstack([-b * B, shifted])], format="csr")
    D = sps.vstack([sps.hstack([B, 0 * B]), sps.hstack([0 * B, B])], format="csr")
    rows, cols = _interleaving(A.shape[0], n_fields), _interleaving(A.shape[1], n_fields)
    return M[rows][:, cols].tocsr(), D[rows][:, cols].tocsr()


def _interleaving(size: int, n_fields: int) -> np.ndarray:
    """Block index [Re part (size), Im part (size)] of each interleaved position."""
    node, field = np.divmod(np.arange(size), n_fields)
    return np.argsort(np.concatenate([2 * n_fields * node + field, 2 * n_fields * node + n_fields + field]))


def _from_real_equivalent(vector: np.ndarray, n_fields: int) -> np.ndarray:
    w = vector.reshape(-1, 2 * n_fields)
    return (w[:, :n_fields] + 1j * w[:, n_fields:]).ravel()


def _padded(A, B, first: int) -> sps.csr_matrix:
    """A with explicit zeros where B or the diagonal has entries and A has none (rows of A are global rows
    first, first + 1, ...). SLEPc shifts A - sigma B in place; PETSc's own LU mis-factors, without an
    error, a matrix whose pattern grew in that shift (measured on [[0, 1], [1, 0]] - 0.1 I: wrong eigenvalues),
    so the pattern is complete beforehand."""
    A, B = A.tocoo(), B.tocoo()
    diagonal = np.arange(A.shape[0])
    rows = np.concatenate([A.row, B.row, diagonal])
    cols = np.concatenate([A.col, B.col, first + diagonal])
    data = np.concatenate([A.data, np.zeros(B.nnz + A.shape[0], dtype=A.dtype)])
    return sps.csr_matrix((data, (rows, cols)), shape=A.shape)


def _petsc_matrix(PETSc, M: sps.csr_matrix, comm, rows: tuple[int, int]):
    """The AIJ matrix of which this rank owns rows [start, end); M holds either all rows or just those."""
    start, end = rows
    local = M if M.shape[0] == end - start < M.shape[1] else M[start:end]
    local.sort_indices()
    mat = PETSc.Mat().createAIJ(size=((end - start, M.shape[1]), (end - start, M.shape[1])),
                                csr=(local.indptr.astype(PETSc.IntType), local.indices.astype(PETSc.IntType),
                                     local.data.astype(PETSc.ScalarType)), comm=comm)
    mat.assemble()
    return mat


def solve_sparse(A: sps.csr_matrix, B: sps.csr_matrix, n_fields: int, target: complex, nev: int = 1,
                 tol: float = 1e-12, direct_solver: str = "auto", comm=None, scalar: str | None = None,
                 ncv: int | None = None, max_it: int = 100) -> Eigenpairs:
    """The `nev` eigenpairs nearest `target` (in modulus) by SLEPc Krylov-Schur with shift-and-invert, gathered
    on every rank. A and B hold all rows, or (distributed assembly) only this rank's rows of
    node_partition(n_nodes, n_fields, size, rank); each rank inserts just those into the PETSc AIJ matrices.

    A complex target in a real PETSc build is solved in the real equivalent form (twice the unknowns);
    options in PETSc's database (-eps_*, -st_*, -pc_*, -mat_*) override every setting made here.
    """
    if direct_solver not in DIRECT_SOLVERS:
        raise InputError(f"direct solver must be one of {DIRECT_SOLVERS}, got {direct_solver!r}")
    PETSc, SLEPc = petsc.import_petsc(scalar)
    comm = comm or PETSc.COMM_WORLD
    is_real = np.dtype(PETSc.ScalarType).kind != "c"
    target = complex(target)
    if is_real and (np.iscomplexobj(A) and np.any(A.data.imag) or np.iscomplexobj(B) and np.any(B.data.imag)):
        raise InputError("a complex operator cannot be solved with a real PETSc build: use the complex build")
    equivalent = is_real and target.imag != 0.0
    if equivalent:
        A, B = real_equivalent(A.tocsr(), B.tocsr(), target, n_fields)
        fields, shift = 2 * n_fields, 0.0
        nev_eps = 2 * nev        # each eigenvalue comes with its conjugate image
    else:
        if is_real:
            A, B = A.real, B.real
        fields, shift, nev_eps = n_fields, (target.real if is_real else target), nev
    rows = node_partition(A.shape[1] // fields, fields, comm.getSize(), comm.getRank())
    if A.shape[0] not in (A.shape[1], rows[1] - rows[0]):
        raise ValueError(f"A holds {A.shape[0]} rows: neither all {A.shape[1]} nor this rank's {rows}")
    first = 0 if A.shape[0] == A.shape[1] else rows[0]
    Ap, Bp = _petsc_matrix(PETSc, _padded(A, B, first), comm, rows), _petsc_matrix(PETSc, B.tocsr(), comm, rows)
    chosen = direct_solver if direct_solver != "auto" else "petsc" if comm.getSize() == 1 else "mumps"
    if chosen == "petsc" and comm.getSize() > 1:
        raise InputError(f"direct solver 'petsc' is sequential: use mumps or superlu_dist on {comm.getSize()} ranks")
    try:
        eps = _solved(SLEPc, PETSc, Ap, Bp, comm, nev_eps, ncv, shift, tol, max_it, chosen)
    except PETSc.Error as exc:
        if direct_solver != "auto" or chosen != "petsc":
            raise
        # PETSc's LU does not pivot: a zero pivot (or diagonal) falls back to MUMPS, which does
        log.warning("PETSc's LU failed at target %s (%s): solving with MUMPS", target,
                    str(exc).strip().splitlines()[-1])
        eps = _solved(SLEPc, PETSc, Ap, Bp, comm, nev_eps, ncv, shift, tol, max_it, "mumps")
    nconv = eps.getConverged()
    vr, vi = Ap.createVecs()
    scatter, full = PETSc.Scatter.toAll(vr)
    values, vectors, residuals = [], [], []
    for i in range(nconv):
        value = complex(eps.getEigenpair(i, vr, vi))
        # relative to the eigenvalue of the pencil: the real equivalent form's is sigma - target
        residual = eps.computeError(i, SLEPc.EPS.ErrorType.ABSOLUTE) / max(abs(target + value), 1e-300) \
            if equivalent else eps.computeError(i, SLEPc.EPS.ErrorType.RELATIVE)
        scatter.scatter(vr, full, PETSc.InsertMode.INSERT, PETSc.ScatterMode.FORWARD)
        vec = full.getArray().copy().astype(complex)
        if is_real and value.imag != 0:
            scatter.scatter(vi, full, PETSc.InsertMode.INSERT, PETSc.ScatterMode.FORWARD)
            vec = vec + 1j * full.getArray()
        if equivalent:
            x = _from_real_equivalent(vec, n_fields)
            if np.linalg.norm(x) < 0.1 * np.linalg.norm(vec):  # ~sqrt(2) for an eigenvector, ~0 for an image
                continue   # the conjugate image of another eigenvalue
            value, vec = target + value, x
        values.append(value)
        vectors.append(vec)
        residuals.append(residual)
    used_nev, used_ncv, used_mpd = eps.getDimensions()
    used_tol, used_max_it = eps.getTolerances()
    st, pc = eps.getST(), eps.getST().getKSP().getPC()
    used_target = complex(eps.getTarget()) + (target if equivalent else 0)
    wanted = used_nev // 2 if equivalent else used_nev
    info = {"solver": f"SLEPc {eps.getType()} + {st.getType()} ({pc.getType()} {pc.getFactorSolverType()})",
            "converged": len(values), "requested": int(wanted), "all_converged": bool(len(values) >= wanted),
            "iterations": int(eps.getIterationNumber()), "max_it": int(used_max_it), "ncv": int(used_ncv),
            "target": [used_target.real, used_target.imag], "tolerance": float(used_tol),
            "real_equivalent_form": bool(equivalent), "ranks": int(comm.getSize())}
    info["memory"] = _memory(eps, comm)
    for obj in (eps, Ap, Bp, vr, vi, full, scatter):
        obj.destroy()
    size = A.shape[1] // (2 if equivalent else 1)
    vectors = np.array(vectors).T if vectors else np.zeros((size, 0), complex)
    return Eigenpairs(np.array(values, dtype=complex), vectors, np.array(residuals), info)


def _memory(eps, comm) -> dict:
    """Peak resident memory of each rank's process (MiB, so far in its life) and, for MUMPS, the memory its
    factorisation used (INFOG(21): the largest rank's, INFOG(22): all ranks', MiB) and its analysis estimated
    (INFOG(16), INFOG(17), in core, MiB)."""
    peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0   # KiB on Linux
    out = {"peak_rss_mib": [float(v) for v in comm.tompi4py().allgather(peak)] if comm.getSize() > 1
           else [float(peak)]}
    pc = eps.getST().getKSP().getPC()
    if pc.getFactorSolverType() == "mumps":
        factor = pc.getFactorMatrix()
        out["mumps_factor_mib_max_rank"] = float(factor.getMumpsInfog(21))
        out["mumps_factor_mib_total"] = float(factor.getMumpsInfog(22))
        out["mumps_estimate_mib_max_rank"] = float(factor.getMumpsInfog(16))
        out["mumps_estimate_mib_total"] = float(factor.getMumpsInfog(17))
    return out


def _mumps_status(PETSc, pc) -> int:
    """MUMPS's INFOG(1) of the PC's factor; 0 where there is no factor yet (the error came before it)."""
    try:
        return int(pc.getFactorMatrix().getMumpsInfog(1))
    except PETSc.Error:
        return 0


def _solved(SLEPc, PETSc, Ap, Bp, comm, nev, ncv, shift, tol, max_it, direct_solver, relaxation=None):
    """The EPS of Krylov-Schur shift-and-invert at `shift` with an LU of `direct_solver`, solved (PETSc's
    options database applied last: it overrides every setting). relaxation: MUMPS's ICNTL(14) for this solve
    (None: MUMPS's default). A MUMPS factorisation short of working space (MUMPS_SHORT) is redone with the next
    larger of MUMPS_RELAXATIONS, with a warning, unless the user set ICNTL(14)."""
    eps = SLEPc.EPS().create(comm)
    eps.setOperators(Ap, Bp)
    eps.setProblemType(SLEPc.EPS.ProblemType.GNHEP)
    eps.setType(SLEPc.EPS.Type.KRYLOVSCHUR)
    eps.setDimensions(nev, ncv or max(2 * nev + 10, 20))
    eps.setTarget(shift)
    eps.setWhichEigenpairs(SLEPc.EPS.Which.TARGET_MAGNITUDE)
    eps.setTolerances(tol, max_it)
    st = eps.getST()
    st.setType(SLEPc.ST.Type.SINVERT)
    ksp = st.getKSP()
    ksp.setType(PETSc.KSP.Type.PREONLY)
    pc = ksp.getPC()
    pc.setType(PETSc.PC.Type.LU)
    pc.setFactorSolverType(direct_solver)
    if direct_solver == "petsc":
        pc.setFactorOrdering(PETSc.Mat.OrderingType.RCM)
    options, key = PETSc.Options(), f"{ksp.getOptionsPrefix() or ''}mat_mumps_icntl_14"
    users = relaxation is None and options.hasName(key)
    if relaxation is not None:
        options[key] = relaxation   # read when the factor is made, in this solve; removed below
    eps.setFromOptions()
    try:
        eps.solve()
        return eps
    except PETSc.Error:
        infog = _mumps_status(PETSc, pc) if direct_solver == "mumps" else 0
        eps.destroy()
        larger = [r for r in MUMPS_RELAXATIONS if relaxation is None or r > relaxation]
        if infog not in MUMPS_SHORT or users or not larger:
            raise
    finally:
        if relaxation is not None:
            options.delValue(key)
    log.warning("MUMPS ran out of working space (INFOG(1) = %d at ICNTL(14) = %s): factorising again with %d",
                infog, relaxation or "its default", larger[0])
    return _solved(SLEPc, PETSc, Ap, Bp, comm, nev, ncv, shift, tol, max_it, direct_solver, larger[0])
