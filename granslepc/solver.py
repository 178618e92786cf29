"""Eigen-solvers for A x = sigma B x (B singular): SLEPc Krylov-Schur with shift-and-invert on distributed
PETSc AIJ matrices, and the dense scipy QZ reference.

PETSc/SLEPc and MPI live here (and in the sweep layer) only. Options on the command line (-eps_*, -st_*,
-pc_*, -ksp_*, -mat_mumps_*) reach the solver through PETSc's options database (EPS.setFromOptions).
"""
from __future__ import annotations

import dataclasses

import numpy as np
import scipy.linalg
import scipy.sparse as sps
import scipy.sparse.linalg as spla

from . import petsc_env

DIRECT_SOLVERS = ("mumps", "superlu_dist")


@dataclasses.dataclass
class Eigenpairs:
    """Eigenvalues (complex), eigenvectors (columns, complex, global), relative residuals and the solver's
    report (converged count, requested count, whether all requested converged)."""

    values: np.ndarray
    vectors: np.ndarray
    residuals: np.ndarray
    info: dict


def dense_eigenpairs(A, B, max_abs: float = 1e6, near: complex | None = None, nev: int = 6) -> Eigenpairs:
    """All finite eigenpairs by the QZ algorithm (infinite eigenvalues of the singular B removed), or, with
    `near`, the `nev` eigenpairs nearest that point by shift-and-invert Arnoldi on the dense LU of A - near B
    (the infinite eigenvalues of B map to 0 there and never come first)."""
    A = A.toarray() if sps.issparse(A) else np.asarray(A)
    B = B.toarray() if sps.issparse(B) else np.asarray(B)
    if near is None:
        w, V = scipy.linalg.eig(A, B)
        solver = "scipy.linalg.eig"
    else:
        lu = scipy.linalg.lu_factor(A.astype(complex) - near * B)
        op = spla.LinearOperator(A.shape, matvec=lambda x: scipy.linalg.lu_solve(lu, B @ x), dtype=complex)
        try:
            mu, V = spla.eigs(op, k=nev, which="LM", tol=1e-14)
        except spla.ArpackNoConvergence as exc:  # the converged ones are kept, the count is reported
            mu, V = exc.eigenvalues, exc.eigenvectors
        w = near + 1.0 / mu
        solver = f"ARPACK shift-and-invert near {near:.6g}"
    keep = np.isfinite(w) & (np.abs(w) < max_abs)
    w, V = w[keep], V[:, keep]
    res = np.linalg.norm(A @ V - (B @ V) * w, axis=0) / np.maximum(np.linalg.norm(V, axis=0), 1e-300)
    res /= max(np.linalg.norm(A, 1), 1.0)
    requested = w.size if near is None else nev
    return Eigenpairs(w, V, res, {"solver": solver, "converged": int(w.size), "requested": int(requested),
                                  "all_converged": bool(w.size >= requested)})


def node_partition(n_nodes: int, n_fields: int, size: int, rank: int) -> tuple[int, int]:
    """Row range [start, end) of a rank: whole nodes, split as evenly as possible."""
    base, extra = divmod(n_nodes, size)
    first = rank * base + min(rank, extra)
    count = base + (rank < extra)
    return n_fields * first, n_fields * (first + count)


def _petsc_matrix(PETSc, M: sps.csr_matrix, comm, rows: tuple[int, int]):
    start, end = rows
    local = M[start:end]
    local.sort_indices()
    mat = PETSc.Mat().createAIJ(size=((end - start, M.shape[0]), (end - start, M.shape[1])),
                                csr=(local.indptr.astype(PETSc.IntType), local.indices.astype(PETSc.IntType),
                                     local.data.astype(PETSc.ScalarType)), comm=comm)
    mat.assemble()
    return mat


def slepc_eigenpairs(A: sps.csr_matrix, B: sps.csr_matrix, n_fields: int, nev: int = 4, target: float = 0.5,
                     tol: float = 1e-12, direct_solver: str = "mumps", comm=None, scalar: str | None = None,
                     ncv: int | None = None, max_it: int = 100, which: str = "TARGET_REAL") -> Eigenpairs:
    """The `nev` eigenpairs whose real part is nearest `target` (shift-and-invert Krylov-Schur), gathered on
    every rank. With a target right of the spectrum this asks for the rightmost eigenvalues: the crowd of
    nearly real eigenvalues near 0 (see operator.scaling) would win a nearest-in-modulus selection against
    propagating modes with Re sigma ~ 0.

    Each rank inserts only its own rows (whole nodes) of the CSR matrices into the PETSc AIJ matrices.
    """
    if direct_solver not in DIRECT_SOLVERS:
        raise ValueError(f"direct solver must be one of {DIRECT_SOLVERS}, got {direct_solver!r}")
    PETSc, SLEPc = petsc_env.import_petsc(scalar)
    comm = comm or PETSc.COMM_WORLD
    is_real = np.dtype(PETSc.ScalarType).kind != "c"
    if is_real and (np.iscomplexobj(A) and np.any(A.data.imag) or np.iscomplexobj(B) and np.any(B.data.imag)):
        raise ValueError("a complex operator cannot be solved with a real PETSc build")
    rows = node_partition(A.shape[0] // n_fields, n_fields, comm.getSize(), comm.getRank())
    if is_real:
        A, B = A.real, B.real
    Ap, Bp = _petsc_matrix(PETSc, A.tocsr(), comm, rows), _petsc_matrix(PETSc, B.tocsr(), comm, rows)
    eps = SLEPc.EPS().create(comm)
    eps.setOperators(Ap, Bp)
    eps.setProblemType(SLEPc.EPS.ProblemType.GNHEP)
    eps.setType(SLEPc.EPS.Type.KRYLOVSCHUR)
    eps.setDimensions(nev, ncv or max(2 * nev + 20, 40))
    eps.setTarget(target)
    eps.setWhichEigenpairs(getattr(SLEPc.EPS.Which, which))
    eps.setTolerances(tol, max_it)
    st = eps.getST()
    st.setType(SLEPc.ST.Type.SINVERT)
    ksp = st.getKSP()
    ksp.setType(PETSc.KSP.Type.PREONLY)
    pc = ksp.getPC()
    pc.setType(PETSc.PC.Type.LU)
    pc.setFactorSolverType(direct_solver)
    eps.setFromOptions()
    eps.solve()
    nconv = eps.getConverged()
    vr, vi = Ap.createVecs()
    scatter, full = PETSc.Scatter.toAll(vr)
    values, vectors, residuals = [], [], []
    for i in range(nconv):
        value = eps.getEigenpair(i, vr, vi)
        residuals.append(eps.computeError(i, SLEPc.EPS.ErrorType.RELATIVE))
        scatter.scatter(vr, full, PETSc.InsertMode.INSERT, PETSc.ScatterMode.FORWARD)
        vec = full.getArray().copy().astype(complex)
        if is_real and value.imag != 0:
            scatter.scatter(vi, full, PETSc.InsertMode.INSERT, PETSc.ScatterMode.FORWARD)
            vec = vec + 1j * full.getArray()
        values.append(complex(value))
        vectors.append(vec)
    info = {"solver": f"SLEPc {eps.getType()} + {st.getType()} ({pc.getFactorSolverType()})",
            "converged": int(nconv), "requested": int(nev), "all_converged": bool(nconv >= nev),
            "iterations": int(eps.getIterationNumber()), "target": float(np.real(eps.getTarget())),
            "tolerance": float(eps.getTolerances()[0]), "ranks": int(comm.getSize())}
    for obj in (eps, Ap, Bp, vr, vi, full, scatter):
        obj.destroy()
    vectors = np.array(vectors).T if vectors else np.zeros((A.shape[0], 0), complex)
    return Eigenpairs(np.array(values, dtype=complex), vectors, np.array(residuals), info)
