"""Kinetic-theory constitutive model of Lun et al. (1984): paper Table 1 and eqs (2.4)-(2.8).

Non-dimensional (d, sqrt(g d), g d): P = f1 T, eta = f2 T^1/2, xi = f0 T^1/2, K = f3 T^1/2,
gamma = (1-e^2) f5 T^3/2, and at the wall eta* = phi f6 T^1/2, gamma* = (1-e_w^2) f7 T^3/2.
Each f_i is written once, symbolically, and evaluated with its exact nu-derivatives.
"""
from __future__ import annotations

import dataclasses
import functools

import numpy as np
import sympy as sp

from ..errors import InputError
from ..ranges import PACKING

FUNCTIONS = ("f0", "f1", "f2", "f3", "f5", "f6", "f7")
RADIAL_DISTRIBUTIONS = ("lun-savage", "carnahan-starling")
BULK_VISCOSITIES = ("table1", "lun")
PAPER_TYPOS = {
    "eq0:T0": "base-flow energy balance (3.5) with the printed tan(theta) for tan^2(theta)",
    "table2:gamma1": "linearised dissipation gamma_1 (Table 2: l0, m0, N51, N55) without the factor (1-e^2)",
    "eq1:nu": "linearised mass balance (N14) with the printed du0/dz w1 for dnu0/dz w1",
}
MAX_ORDER = 3  # highest nu-derivative of the f_i the base flow and operator need


@dataclasses.dataclass(frozen=True)
class Material:
    """Parameters of the kinetic theory and of the wall (paper section 2).

    e: particle restitution coefficient, 0 < e <= 1; e_w: particle-wall restitution (default e);
    phi: wall momentum-transfer (specularity) parameter > 0; nu_m: maximum solid fraction;
    g0: radial distribution ('lun-savage' eq 2.9, or 'carnahan-starling');
    bulk_viscosity: 'table1' (paper's f0 = 8 sqrt(pi)/3 eta nu^2 g0) or 'lun' (Lun et al. 1984,
    8/(3 sqrt(pi)) eta nu^2 g0, a factor pi smaller);
    paper_typos: printed equations of the paper to use in place of the derived ones (names in
    PAPER_TYPOS), to test what the paper's code may have carried; () is the physics.
    """

    e: float = 0.6
    phi: float = 0.05
    e_w: float | None = None
    nu_m: float = 0.6
    g0: str = "lun-savage"
    bulk_viscosity: str = "table1"
    paper_typos: tuple = ()

    def __post_init__(self):
        if self.e_w is None:
            object.__setattr__(self, "e_w", self.e)
        unknown = sorted(set(self.paper_typos) - set(PAPER_TYPOS))
        if unknown:
            raise InputError(f"paper_typos must be among {sorted(PAPER_TYPOS)}, got {unknown}")
        object.__setattr__(self, "paper_typos", tuple(sorted(set(self.paper_typos))))
        for name in ("e", "e_w"):
            value = getattr(self, name)
            if not (isinstance(value, (int, float)) and 0.0 < value <= 1.0):
                raise InputError(f"{name} must be in (0, 1], got {value!r}")
        if not (isinstance(self.phi, (int, float)) and 0.0 < self.phi <= 1.0):
            raise InputError(f"phi (specularity coefficient) must be in (0, 1], got {self.phi!r}")
        if not (isinstance(self.nu_m, (int, float)) and 0.0 < self.nu_m <= PACKING):
            raise InputError(f"nu_m must be in (0, {PACKING}] (at most hexagonal packing), got {self.nu_m!r}")
        if self.g0 not in RADIAL_DISTRIBUTIONS:
            raise InputError(f"g0 must be one of {RADIAL_DISTRIBUTIONS}, got {self.g0!r}")
        if self.bulk_viscosity not in BULK_VISCOSITIES:
            raise InputError(f"bulk_viscosity must be one of {BULK_VISCOSITIES}, got {self.bulk_viscosity!r}")

    @property
    def nu_singular(self) -> float:
        """Solid fraction where g0 diverges (nu_m for Lun-Savage, 1 for Carnahan-Starling)."""
        return self.nu_m if self.g0 == "lun-savage" else 1.0


NU, E, NU_M = sp.symbols("nu e nu_m", positive=True)


def radial_distribution(kind: str, nu=NU, nu_m=NU_M):
    """g0(nu): Lun & Savage (1986), paper eq (2.9), or Carnahan & Starling."""
    if kind == "lun-savage":
        return (1 - nu / nu_m) ** (-sp.Rational(5, 2) * nu_m)
    return (2 - nu) / (2 * (1 - nu) ** 3)


def symbolic_functions(g0_kind: str, bulk_viscosity: str, nu=NU, e=E, nu_m=NU_M) -> dict:
    """Table 1 of the paper as sympy expressions of (nu, e, nu_m)."""
    g0 = radial_distribution(g0_kind, nu, nu_m)
    eta = (1 + e) / 2
    pi = sp.pi
    f0_prefactor = 8 * sp.sqrt(pi) / 3 if bulk_viscosity == "table1" else 8 / (3 * sp.sqrt(pi))
    return {
        "f0": f0_prefactor * eta * nu**2 * g0,
        "f1": nu + 4 * eta * nu**2 * g0,
        "f2": 5 * sp.sqrt(pi) / 96 * (1 / (eta * (2 - eta)) / g0 + sp.Rational(8, 5) * (3 * eta - 1) / (2 - eta) * nu
                                      + sp.Rational(64, 25) * eta * ((3 * eta - 2) / (2 - eta) + 12 / pi) * nu**2 * g0),
        "f3": 25 * sp.sqrt(pi) / (16 * eta * (41 - 33 * eta))
        * (1 / g0 + sp.Rational(12, 5) * eta * (1 + eta * (4 * eta - 3)) * nu
           + sp.Rational(16, 25) * eta**2 * (9 * eta * (4 * eta - 3) + 4 / pi * (41 - 33 * eta)) * nu**2 * g0),
        "f5": 12 / sp.sqrt(pi) * nu**2 * g0,
        "f6": pi * sp.sqrt(3) / (6 * nu_m) * nu * g0,
        "f7": 3 * sp.sqrt(3) * pi / (12 * nu_m) * nu * g0,
    }


@functools.lru_cache(maxsize=None)
def _evaluator(g0_kind: str, bulk_viscosity: str, names: tuple, max_order: int, module: str):
    from . import codegen

    def build():
        funcs = symbolic_functions(g0_kind, bulk_viscosity)
        return (NU, E, NU_M), [sp.diff(funcs[name], NU, order) for name in names for order in range(max_order + 1)], None
    return codegen.compiled("constitutive", (g0_kind, bulk_viscosity, names, max_order), build, modules=module)[0]


def constitutive(material: Material, nu, names: tuple = FUNCTIONS, max_order: int = MAX_ORDER) -> dict:
    """{name: array (max_order+1, *nu.shape)} of f_i and its nu-derivatives at `nu`."""
    nu = np.asarray(nu, dtype=float)
    values = _evaluator(material.g0, material.bulk_viscosity, tuple(names), max_order, "numpy")(
        nu, material.e, material.nu_m)
    values = [np.broadcast_to(np.asarray(v, dtype=float), nu.shape) for v in values]
    n = max_order + 1
    return {name: np.stack(values[i * n:(i + 1) * n]) for i, name in enumerate(names)}


def scalar_evaluator(material: Material, names: tuple, max_order: int):
    """Fast scalar f(nu) -> flat list [names[0]_0, names[0]_1, ..., names[-1]_max_order] (math module)."""
    fn = _evaluator(material.g0, material.bulk_viscosity, tuple(names), max_order, "math")
    e, nu_m = material.e, material.nu_m
    return lambda nu: fn(nu, e, nu_m)
