"""Normal modes X^(y, z) exp(sigma t + i kx x) of a channel of finite width W between sidewalls y = 0 and y = W
(issue 25, first part: frictionless sidewalls on the unbounded plane's 1-D base flow).

With `sidewalls='slip'` (frictionless, adiabatic, impermeable walls) nothing of the base flow depends on y, so
the plane's 1-D flow is the channel's exactly, and the operator is the 1-D one with i k replaced by d/dy
(physics.transverse). At y = 0, W:

* v = 0 (impermeable), replacing the y-momentum row;
* du/dy = 0 and dw/dy = 0: no friction, sigma_xy = eta (du/dy + i kx v) = 0 and sigma_zy = eta (dw/dy + dv/dz)
  = 0 with v = 0 along the wall, replacing the x- and z-momentum rows;
* dT/dy = 0: adiabatic, the heat flux q_y = -kappa dT/dy (no density-gradient flux in this kinetic theory)
  vanishes, replacing the energy row;
* dnu/dy = 0 is not imposed: the mass balance holds no y-derivative of nu (it is first order in nu, and nu
  enters it only through sigma nu and the advection by u0), so it takes no condition and is kept at the
  sidewalls, as at the plane and the far end; dnu/dy = 0 follows from the mirror symmetry of the walls (the
  modes extend evenly across them: cos(m pi y / W) for nu, u, w, T, sin for v).

Corners. Along z = 0 the plane's rows hold (w = 0 in the mass row, x-, y-slip and energy flux in the x-,
y-momentum and energy rows, z-momentum kept), along z = z_max the far rows; where the two meet the sidewall
conditions replace the x-, y-momentum and energy rows (z = 0) and the u, v, w, T far rows (z = z_max), except
dw/dy = 0 at z = 0: there w = 0 along the plane already fixes w and dw/dy, and the z-momentum balance is kept, as
in 1-D. Far field: the plane's 'paper' condition d/dz = -kappa with kappa the operator sqrt(kx^2 - d2/dy2) on
the interior y nodes, d2/dy2 with the field's sidewall condition (Neumann for u, w, T, Dirichlet for v): for a
mode cos(m pi y / W) it is the 1-D problem's farfield='paper' at k = m pi / W, so the 2-D spectrum holds the
1-D eigenvalues of the same z grid at those k.
"""
from __future__ import annotations

import dataclasses
import math

import numpy as np

from .. import parallel, ranges
from ..errors import InputError
from ..flows.baseflow import BaseFlow
from ..numerics import discretization, eigensolvers, petsc, tensor_product as tp
from ..physics import transverse
from ..settings import Settings
from . import domain, eigenfunctions
from .problem import U, V, W, T, WALL_REPLACES, BoundaryRow, StabilityProblem, check_scale

SIDEWALLS = ranges.CHOICES["sidewalls"]
SLIP = (tp.SideCondition(U, U, "neumann"), tp.SideCondition(V, V, "dirichlet"),
        tp.SideCondition(W, W, "neumann", skip=(0,)), tp.SideCondition(T, T, "neumann"))
FAR_FIELDS = {U: "neumann", V: "dirichlet", W: "neumann", T: "neumann"}
COARSER = 1.5     # the second resolution: n_y and n_z divided by this
N_Y_MIN = 6
N_Y, N_Z, NEV = 16, 200, 2   # the defaults of `granslepc channel` and of a sweep's [channel]: points across and in z,
SIGMA_TOL = 1e-6             # modes, and the error target (relative to max(|sigma|, 0.01))
SIZES = ("n_y", "n_z", "unknowns", "nnz", "factor_estimate_mib_per_rank", "memory")   # of each resolution's report


@dataclasses.dataclass(frozen=True, eq=False)
class ChannelProblem:
    """A channel of width W (in d) on the 1-D base flow, modes exp(sigma t + i kx x) discretized in y and z."""

    baseflow: BaseFlow
    width: float
    kx: float = 0.0
    sidewalls: str = "slip"
    gravity: float = 1.0
    dissipation: float = 1.0

    def __post_init__(self):
        ranges.number("width", self.width, ranges.RANGES["width"])
        ranges.number("kx", self.kx, ranges.RANGES["kx"])
        ranges.choice("sidewalls", self.sidewalls, SIDEWALLS)
        for name in ("gravity", "dissipation"):
            check_scale(name, getattr(self, name))
        if self.baseflow.material.frictional:   # physics.transverse has no frictional form (docs/closures.md)
            raise InputError(f"closure {self.baseflow.material.closure!r} is not available for channels: "
                             "its frictional stress is not in the transverse operator")

    def plane(self, m: int = 1) -> StabilityProblem:
        """The 1-D problem of the mode cos(m pi y / W): k = m pi / W, farfield 'paper', complex unless kx = 0."""
        return StabilityProblem(self.baseflow, m * math.pi / self.width, self.kx, "paper", self.kx == 0,
                                self.gravity, self.dissipation)

    def power_coefficients(self, z) -> dict:
        """{L, M, NA, NB, Q, R: (DEGREE + 1, len(z), rows, 5)}: the coefficient of (d/dy)^p; real for kx = 0."""
        c = transverse.evaluate_powers(self.baseflow.state(z), self.baseflow.material, self.plane()._params())
        return {name: v.real if self.kx == 0 else v for name, v in c.items()}

    def z_rows(self, p: int) -> list[BoundaryRow]:
        """The plane's wall rows (eq 4.4) and the far rows' d/dz part, power p of d/dy."""
        c = self.power_coefficients(np.zeros(1))
        eye = np.eye(5)
        wall = [BoundaryRow(0, eq, c["Q"][p, 0, i], c["R"][p, 0, i]) for i, eq in enumerate(WALL_REPLACES)]
        return wall + [BoundaryRow(-1, f, eye[f] * (p == 0), 0 * eye[f]) for f in FAR_FIELDS]

    def far_terms(self, trans: tp.Transverse) -> list:
        """(field, K): kappa = sqrt(kx^2 - d2/dy2) of each far-field row, with the field's sidewall condition."""
        return [(f, tp.decay_operator(trans, kind, self.kx)) for f, kind in FAR_FIELDS.items()]


def setup(problem: ChannelProblem, settings: Settings) -> domain.Setup:
    """The z domain of the channel: the plane's (domain.Setup.of) at k = pi / W, the 1-D problem it compares to."""
    return domain.Setup.of(problem.plane(), settings.method, settings.order, settings.z_max, settings.z_h,
                           settings.grid)


def check_n_y(name: str, n_y) -> None:
    """InputError naming `name` unless n_y, the Chebyshev points across, is an integer >= N_Y_MIN."""
    if not (isinstance(n_y, (int, np.integer)) and n_y >= N_Y_MIN):
        raise InputError(f"{name} must be an integer >= {N_Y_MIN} (Chebyshev points across the channel), got {n_y!r}")


def grids(problem: ChannelProblem, zsetup: domain.Setup, n_y: int, n_z: int):
    """(disc, trans): the z discretization (n_z points) and the Chebyshev points across (n_y)."""
    check_n_y("n_y", n_y)
    disc = discretization.discretize(zsetup.method, n_z, zsetup.z_max, zsetup.z_h, zsetup.order,
                                     mapping=zsetup.mapping)
    return disc, tp.transverse(n_y, problem.width, transverse.DEGREE)


def matrices(problem: ChannelProblem, zsetup: domain.Setup, n_y: int, n_z: int, part=(0, 1)):
    """CSR (A, B) of the 5 n_y n_z pencil: this rank's rows of eigensolvers.node_partition (part = (rank, size))."""
    disc, trans = grids(problem, zsetup, n_y, n_z)
    c = problem.power_coefficients(disc.z)
    row_scale, col_scale = zsetup.problem.scaling(disc.z)
    blocks = [discretization.assemble(disc, {name: c[name][p] for name in ("L", "M", "NA", "NB")},
                                      problem.z_rows(p), row_scale, col_scale, permute=False)
              for p in range(transverse.DEGREE + 1)]
    lo, hi = (i // 5 for i in eigensolvers.node_partition(n_y * n_z, 5, part[1], part[0]))
    return tp.assemble(trans, blocks, 5, problem.far_terms(trans), SLIP, col_scale, nodes=(lo, hi))


def fields(zsetup: domain.Setup, z, vector, n_y: int) -> np.ndarray:
    """(5, n_y, n_z): the eigenvector's fields (nu, u, v, w, T)(y, z), unscaled (x = S_c y) and normalised as the
    1-D eigenfunctions (eigenfunctions.normalised: the velocity component of largest modulus is 1). v is the
    physical one: the 2-D operator holds d/dy, not i k, so no factor i as in the 1-D real form."""
    col_scale = zsetup.problem.scaling(z)[1]
    X = np.asarray(vector).reshape(len(z), n_y, 5) * col_scale[:, None, :]
    return eigenfunctions.normalised(X.transpose(2, 1, 0))


def factor_memory(zsetup: domain.Setup, n_y: int, n_z: int, near: complex) -> float:
    """Bytes of the LU at (n_y, n_z), all ranks together (ranges.channel_memory_needed), in the PETSc build
    loaded and for the target `near` (a real build solves a complex one in the real equivalent form)."""
    return ranges.channel_memory_needed(n_y, n_z, zsetup.order, zsetup.method, petsc.real_scalars(),
                                        complex(near).imag != 0)


def eigenpairs(problem, zsetup, n_y, n_z, near: complex, nev: int, direct_solver="auto", comm=None):
    """(values, modes' fields (nev, 5, n_y, n_z), report with the sizes): the nev eigenvalues nearest `near` at
    one resolution (SLEPc shift-and-invert, rows distributed over the PETSc communicator `comm`, default
    COMM_WORLD)."""
    comm = comm or petsc.import_petsc()[0].COMM_WORLD
    estimate = factor_memory(zsetup, n_y, n_z, near) / comm.getSize() / 2 ** 20
    A, B = matrices(problem, zsetup, n_y, n_z, (comm.getRank(), comm.getSize()))
    pairs = eigensolvers.solve_sparse(A, B, 5, near, nev, direct_solver=direct_solver, comm=comm)
    nnz = comm.tompi4py().allreduce(A.nnz) if comm.getSize() > 1 else A.nnz
    pairs.info.update(n_y=int(n_y), n_z=int(n_z), unknowns=5 * n_y * n_z, nnz=int(nnz),
                      factor_estimate_mib_per_rank=estimate)
    order = np.argsort(np.abs(pairs.values - near))[:nev]
    z = grids(problem, zsetup, n_y, n_z)[0].z
    modes = np.array([fields(zsetup, z, pairs.vectors[:, i], n_y) for i in order]).reshape(-1, 5, n_y, n_z)
    return pairs.values[order], modes, pairs.info


@dataclasses.dataclass(frozen=True, eq=False)
class ChannelMode:
    sigma: complex
    error: float
    kind: str
    fields: np.ndarray   # (5, n_y, n_z): eigenfunctions (nu, u, v, w, T)(y, z), `fields` normalised


@dataclasses.dataclass(frozen=True, eq=False)
class ChannelSpectrum:
    """The modes of `problem` at (n_y, n_z) on the points y (across) and z, and the two solves' reports."""

    problem: ChannelProblem
    modes: list
    y: np.ndarray
    z: np.ndarray
    infos: list

    @property
    def sizes(self) -> list[dict]:
        """Each resolution's SIZES (the solve's report): the finer first."""
        return [{key: info[key] for key in SIZES} for info in self.infos]


def solve(problem: ChannelProblem, n_y: int, n_z: int, near: complex, nev: int = 1,
          settings: Settings | None = None, comm=None, max_memory: float | None = None,
          hint: str = "") -> ChannelSpectrum:
    """The nev eigenvalues nearest `near` at (n_y, n_z), each with its error |sigma - the nearest eigenvalue at
    (n_y, n_z) / COARSER|, kind 'physical' where that is within sigma_tol max(|sigma|, sigma_floor), else
    'unresolved', and eigenfunctions; infos: the two solves' reports (sizes, memory). An LU over max_memory GiB
    (ranges.channel_memory: this machine's share of it, where the ranks span machines) is refused before
    anything is assembled."""
    settings = settings or Settings(n=n_z)
    zsetup = setup(problem, settings)
    disc, trans = grids(problem, zsetup, n_y, n_z)
    comm = comm or petsc.import_petsc()[0].COMM_WORLD
    share = parallel.node_share(comm.tompi4py()) if comm.getSize() > 1 else 1.0
    ranges.channel_memory(n_y, n_z, factor_memory(zsetup, n_y, n_z, near), max_memory, hint, share)
    coarse_res = (max(N_Y_MIN, round(n_y / COARSER)), max(16, round(n_z / COARSER)))
    fine, shapes, info = eigenpairs(problem, zsetup, n_y, n_z, near, nev, settings.direct_solver, comm)
    coarse, _, coarse_info = eigenpairs(problem, zsetup, *coarse_res, near, max(nev + 2, 2 * nev),
                                        settings.direct_solver, comm)
    modes = []
    for sigma, X in zip(fine, shapes):
        error = float(np.min(np.abs(coarse - sigma))) if coarse.size else math.inf
        modes.append(ChannelMode(complex(sigma), error, kind(sigma, error, settings), X))
    return ChannelSpectrum(problem, modes, trans.y, disc.z, [info, coarse_info])


KINDS = ("physical", "unresolved")


def kind(sigma: complex, error: float, settings: Settings) -> str:
    """'physical' where error <= sigma_tol max(|sigma|, sigma_floor) (spectrum's target), else 'unresolved'."""
    return "physical" if error <= settings.sigma_tol * max(abs(sigma), settings.sigma_floor) else "unresolved"
