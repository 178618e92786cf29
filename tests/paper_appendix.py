"""The paper's printed equations, transcribed by hand with the typos corrected (docs/paper-typos.md),
as an independent reference for the symbolically generated ones. Each correction is marked FIX; the ones
named in `printed` (model.PAPER_TYPOS) are left as printed instead."""
import numpy as np


def base_flow_rhs(nu, T, Tp, theta, e, f, printed=()):
    """Eqs (3.3)-(3.5); f[name] = (f, f', f'', ...) at nu."""
    f1, f1p = f["f1"][0], f["f1"][1]
    f2, f3, f3p, f5 = f["f2"][0], f["f3"][0], f["f3"][1], f["f5"][0]
    c, t = np.cos(theta), np.tan(theta)
    dnu = -(nu * c + f1 * Tp) / (f1p * T)
    du = f1 / f2 * t * np.sqrt(T)
    production = t if "eq0:T0" in printed else t**2   # FIX: tan^2, printed tan
    d2T = (((1 - e**2) * f5 * f2 - f1**2 * production) / (f2 * f3) * T
           + nu * f3p / (f3 * f1p * T) * c * Tp + (f1 * f3p / (f3 * f1p) - 0.5) * Tp**2 / T)
    return dnu, du, d2T


def wall_values(nu, u, theta, e_w, phi, f):
    """Eqs (3.8)-(3.9) (with e_w where the print has e)."""
    f1, f3, f6, f7 = f["f1"][0], f["f3"][0], f["f6"][0], f["f7"][0]
    t2 = np.tan(theta) ** 2
    T = phi**2 * f6**2 / (f1**2 * t2) * u**2
    dT = phi * f6 / f3 * (-1 + phi * f6 * (1 - e_w**2) * f7 / (f1**2 * t2)) * u**2
    return T, dT


def appendix_matrices(nu, u, T, Tp, theta, e, e_w, phi, k, sigma, f, printed=()):
    """L, M, N (eq 4.3) and Q, R (eq 4.4, rows 1, 2, 3, 5) of appendix A.2, complex form, kx = 0."""
    g = lambda name, o=0: f[name][o]
    s = np.sqrt(T)
    dnu, du, d2T = base_flow_rhs(nu, T, Tp, theta, e, f, printed)
    t = np.tan(theta)
    d2u = t * ((g("f1", 1) / g("f2") - g("f1") * g("f2", 1) / g("f2") ** 2) * dnu * s + g("f1") / g("f2") * Tp / (2 * s))

    def dz(name, power):  # d/dz [f_name^(o) T^power] for the jets below
        return lambda o=0: g(name, o + 1) * dnu * T**power + g(name, o) * power * T ** (power - 1) * Tp

    eta, deta = g("f2") * s, dz("f2", 0.5)()
    xi, dxi = g("f0") * s, dz("f0", 0.5)()
    K, dK = g("f3") * s, dz("f3", 0.5)()
    P0 = g("f1") * T
    a0, da0 = g("f1", 1) * T, dz("f1", 1.0)(1)
    b0, db0 = g("f1"), g("f1", 1) * dnu
    c0, dc0 = g("f2", 1) * s, dz("f2", 0.5)(1)
    d0 = 0.5 * g("f2") / s
    dd0 = 0.5 * (g("f2", 1) * dnu / s - 0.5 * g("f2") * Tp / T**1.5)
    e0, de0 = g("f3", 1) * s, dz("f3", 0.5)(1)
    h0 = 0.5 * g("f3") / s
    dh0 = 0.5 * (g("f3", 1) * dnu / s - 0.5 * g("f3") * Tp / T**1.5)
    dissipation = 1.0 if "table2:gamma1" in printed else 1 - e**2   # FIX: Table 2 lacks (1 - e^2)
    l0 = dissipation * g("f5", 1) * T**1.5
    m0 = 1.5 * dissipation * g("f5") * s
    n0, p0 = phi * g("f6", 1) * s, 0.5 * phi * g("f6") / s
    q0 = (1 - e_w**2) * g("f7", 1) * T**1.5
    r0 = 1.5 * (1 - e_w**2) * g("f7") * s
    eta_s = phi * g("f6") * s
    i = 1j
    L = np.zeros((5, 5), complex)
    M = np.zeros((5, 5), complex)
    N = np.zeros((5, 5), complex)
    L[1, 1] = eta
    L[2, 2] = eta
    L[3, 3] = xi + 4 / 3 * eta
    L[4, 4] = K
    M[0, 3] = nu
    M[1, 0] = c0 * du
    M[1, 1] = deta
    M[1, 4] = d0 * du
    M[2, 2] = deta
    M[2, 3] = i * k * (xi + eta / 3)
    M[3, 0] = -a0
    M[3, 2] = i * k * (xi + eta / 3)
    M[3, 3] = dxi + 4 / 3 * deta
    M[3, 4] = -b0
    M[4, 0] = e0 * Tp
    M[4, 1] = 2 * eta * du
    M[4, 3] = -P0
    M[4, 4] = dK + h0 * Tp
    N[0, 0] = sigma
    N[0, 2] = i * k * nu
    N[0, 3] = du if "eq1:nu" in printed else dnu     # FIX: printed du0/dz
    N[1, 0] = np.sin(theta) + c0 * d2u + dc0 * du
    N[1, 1] = -sigma * nu - k**2 * eta
    N[1, 3] = -nu * du
    N[1, 4] = d0 * d2u + dd0 * du
    N[2, 0] = -i * k * a0
    N[2, 2] = -sigma * nu - k**2 * (xi + 4 / 3 * eta)
    N[2, 3] = i * k * deta
    N[2, 4] = -i * k * b0
    N[3, 0] = -np.cos(theta) - da0
    N[3, 2] = i * k * (dxi - 2 / 3 * deta)
    N[3, 3] = -sigma * nu - k**2 * eta
    N[3, 4] = -db0
    N[4, 0] = c0 * du**2 + e0 * d2T + de0 * Tp - l0
    N[4, 2] = -i * k * P0
    N[4, 3] = -1.5 * nu * Tp
    N[4, 4] = -1.5 * nu * sigma - k**2 * K + d0 * du**2 + h0 * d2T + dh0 * Tp - m0
    Q = np.zeros((4, 5), complex)
    R = np.zeros((4, 5), complex)
    R[0, 3] = 1
    Q[1, 1] = eta
    R[1, 0] = c0 * du - u * n0
    R[1, 1] = -eta_s
    R[1, 4] = d0 * du - u * p0       # not printed: zero on the base flow by eq (3.8)
    Q[2, 2] = eta
    R[2, 2] = -eta_s
    R[2, 3] = i * k * eta
    Q[3, 1] = -eta * u
    Q[3, 4] = -K
    R[3, 0] = -e0 * Tp - c0 * u * du + q0
    R[3, 1] = -eta * du
    R[3, 3] = P0                     # not printed: multiplies w = 0 (the work of Sigma_zz)
    R[3, 4] = -h0 * Tp - d0 * u * du + r0
    return L, M, N, Q, R
