"""Closed-form reference solutions (docs/model.md section 5), in the paper's scaled units.

Scaled units (docs/model.md section 3): lengths over R (x_hat = x/R), stresses
P = 2p/(pi E*), q = 2 tau/(pi E*), load W = 2w/(pi R E*) = int P dx_hat,
tangential force T = 2Q/(pi R E*). The moving-frame coordinate of the paper is
xi in [-1, 1], x = (b-a)/2 + (a+b)/2 xi.

Used by the tests and by the steady-state checks of the transient simulator;
nothing here calls a numerical solver.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .params import check_number

__all__ = [
    "hertz_half_width",
    "hertz_pressure",
    "rigid_pressure",
    "rigid_shift",
    "rigid_load",
    "winkler_half_width",
    "winkler_pressure",
    "carter_stick_half_width",
    "carter_creepage",
    "carter_shear",
    "RigidWinkler",
    "rigid_winkler",
    "wake_dissipation",
    "creep_compliance",
    "creep_spectrum",
    "rest_creep_half_width",
]


# --- 5.1 Hertz line contact (no layer) -------------------------------------------

def hertz_half_width(W: float) -> float:
    """D0 = a/R = sqrt(2W) (docs/model.md 5.1; paper section 5)."""
    return math.sqrt(2.0 * W)


def hertz_pressure(xi, W: float):
    """P(xi) = (D0/pi) sqrt(1 - xi^2) on xi in [-1, 1], zero outside (docs/model.md 5.1).

    The peak P0 = D0/pi is the Hertz p0 = E* a/(2R) in scaled units.
    """
    xi = np.asarray(xi, dtype=float)
    D0 = hertz_half_width(W)
    return (D0 / math.pi) * np.sqrt(np.clip(1.0 - xi**2, 0.0, None))


# --- 5.2 Rigid bodies on the Maxwell layer (paper eq. 2.5) -----------------------

def _coth_minus_de(De: float) -> float:
    """coth(1/De) - De, stable for large De (series 1/(3De) - 1/(45 De^3) ...)."""
    x = 1.0 / De
    if x < 1e-3:
        return x / 3.0 - x**3 / 45.0 + 2.0 * x**5 / 945.0
    return 1.0 / math.tanh(x) - De


def rigid_pressure(xi, K: float, C: float, D: float):
    """Paper eq. 2.5, the rigid cylinder and base on the Maxwell layer, moving frame.

    P(xi) = (D/K) [coth(1/De) + xi - exp(xi/De)/sinh(1/De)],  De = C/(K D),
    for K > 0, C > 0, D > 0; xi in [-1, 1]. It solves K P - (C/D) P' = D (L + xi)
    with P(-1) = P(1) = 0 (eq. 2.1 without the Cauchy term).
    """
    xi = np.asarray(xi, dtype=float)
    De = C / (K * D)
    x = 1.0 / De
    # exp(xi/De)/sinh(1/De) = 2 exp((xi-1)/De) / (1 - exp(-2/De)), no overflow
    tail = 2.0 * np.exp((xi - 1.0) * x) / (-math.expm1(-2.0 * x))
    coth = 1.0 / math.tanh(x)
    return (D / K) * (coth + xi - tail)


def rigid_shift(K: float, C: float, D: float) -> float:
    """L = coth(1/De) - De for eq. 2.5 (docs/model.md 5.2); L -> 1 as De -> 0."""
    return _coth_minus_de(C / (K * D))


def rigid_load(K: float, C: float, D: float) -> float:
    """W = D int P dxi = 2 D^2 L / K for eq. 2.5 (integrate K P - (C/D)P' = D(L+xi))."""
    return 2.0 * D**2 * rigid_shift(K, C, D) / K


# --- 5.3 Elastic layer only (Winkler), rigid cylinder at rest --------------------

def winkler_half_width(C: float, W: float) -> float:
    """a/R = (3 C W / 2)^(1/3): p = (lambda_n/h)(gamma - x^2/(2R)) (docs/model.md 5.3).

    In scaled units P = (g - x_hat^2/2)/C with g = gamma/R = (a/R)^2/2, and
    W = int P dx_hat = (2/3)(a/R)^3/C.
    """
    return (1.5 * C * W) ** (1.0 / 3.0)


def winkler_pressure(x_hat, C: float, W: float):
    """P(x_hat) = (a_hat^2 - x_hat^2)/(2C) inside |x_hat| < a_hat, zero outside."""
    x_hat = np.asarray(x_hat, dtype=float)
    a = winkler_half_width(C, W)
    return np.clip(a**2 - x_hat**2, 0.0, None) / (2.0 * C)


# --- 5.4 Carter's 2D rolling (no layer, beta = 0, |T| < mu W) ------------------

def carter_stick_half_width(W: float, mu: float, T: float) -> float:
    """a'/R = D0 sqrt(1 - |T|/(mu W)) (docs/model.md 5.4); the stick zone is at the
    leading edge: x_hat in [D0 - 2 a', D0] for rolling in +x."""
    return hertz_half_width(W) * math.sqrt(1.0 - abs(T) / (mu * W))


def carter_creepage(W: float, mu: float, T: float) -> float:
    """delta = (V - omega R)/V = sgn(T) mu (a - a')/R (docs/model.md 5.4).

    Sign: T is the force the cylinder exerts on the base (+x); in slip tau has the
    sign of the slip velocity V - omega R + d(u1 - u2 - u3)/dt, so delta has the
    sign of T.
    """
    D0 = hertz_half_width(W)
    return math.copysign(mu * (D0 - carter_stick_half_width(W, mu, T)), T)


def carter_shear(x_hat, W: float, mu: float, T: float):
    """q(x_hat) of Carter's steady rolling, scaled (q = 2 tau/(pi E*)), moving frame.

    q = sgn(T) mu P0 [sqrt(1 - x^2/a^2) - (a'/a) sqrt(1 - (x - a + a')^2/a'^2)],
    the second term only in the stick zone at the leading edge (docs/model.md 5.4),
    with P0 = D0/pi, a = D0, a' from `carter_stick_half_width`.
    """
    x = np.asarray(x_hat, dtype=float)
    a = hertz_half_width(W)
    ap = carter_stick_half_width(W, mu, T)
    P0 = a / math.pi
    outer = np.sqrt(np.clip(1.0 - (x / a) ** 2, 0.0, None))
    inner = np.sqrt(np.clip(1.0 - ((x - a + ap) / ap) ** 2, 0.0, None)) if ap > 0 else 0.0
    return math.copysign(1.0, T) * mu * P0 * (outer - (ap / a) * inner)


# --- 5.2b Rigid cylinder rolling on a Winkler layer of the general law -----------------
#
# Derivation (docs/layers.md section 3). Moving frame, scaled units: x = x_phys/R,
# u = v3/R (the layer's compression), P = 2p/(pi E*). Rigid bodies: in contact
# u = g - x^2/2; material enters undeformed at the leading edge x = b (u = 0, all
# S_i = 0 there), so g = b^2/2 and, with d = b - x >= 0 the distance behind the
# leading edge, u = b d - d^2/2, -du/dx = x = b - d. At a material point d/dt = -V d/dx,
# so each branch dS_i/dt + S_i/tau_i = e_i du/dt becomes, with l_i = V tau_i/R,
#     dS_i/dd + S_i/l_i = e_i (b - d),  S_i(0) = 0
#     => S_i = e_i [b l_i (1 - exp(-d/l_i)) - d^2 phi2(-d/l_i)],
# phi_k(z) = (e^z - sum_{j<k} z^j/j!)/z^k (phi2 -> 1/2 as l_i -> inf: the elastic
# branch e_i u; l_i -> 0: a dashpot e_i l_i x). The parallel dashpot adds
# visc du/dt = kappa x, kappa = V visc/R: a pressure jump kappa b at the inlet (the
# strain rate jumps from 0 to V b/R there). At the trailing edge x = -a the pressure
# falls continuously to zero (without a dashpot P is a function of the continuous
# state u, S_i; with one, the implicit step's complementarity keeps a point in contact
# while its pressure is positive), so P(d = A) = 0, A = a + b = 2D. P is linear in b:
#     b = [e_inf A^2/2 + sum_i e_i A^2 phi2(-A/l_i) + kappa A]
#         / [e_inf A + sum_i e_i l_i (1 - exp(-A/l_i)) + kappa].
# Maxwell (e_inf = 0, one branch e_1 = 1/C, l_1 = C/K, De = l_1/D): L = 2b/A - 1 =
# coth(1/De) - De and P is paper eq. 2.5 (tested).
# Load and moment (free rolling, M = int x P dx, mu_R = M/W) in closed form:
#     int_0^A S_i dd   = e_i [b A^2 phi2 - A^3 phi3],
#     int_0^A d S_i dd = e_i [b A^3 (phi2 - phi3) - A^4 (phi3 - phi4)],  phi_k at -A/l_i.

def _phi(k: int, z):
    """phi_k(z) = (e^z - sum_{j<k} z^j/j!)/z^k = sum_m z^m/(m+k)!, for z <= 0, stable
    (series for |z| < 2, the direct formula beyond)."""
    z = np.asarray(z, dtype=float)
    out = np.empty_like(z)
    small = np.abs(z) < 2.0
    zs = z[small]
    acc = np.zeros_like(zs)
    for m in range(40, -1, -1):       # Horner on sum_m z^m/(m+k)!
        acc = acc * zs + 1.0 / math.factorial(m + k)
    out[small] = acc
    zb = z[~small]
    poly = sum(zb**j / math.factorial(j) for j in range(k))
    out[~small] = (np.exp(zb) - poly) / zb**k
    return out


def _law_arrays(law):
    e = np.asarray(law.e, dtype=float)
    tau = np.asarray(law.tau, dtype=float)
    return float(law.e_inf), e, tau, float(law.visc)


@dataclass(frozen=True)
class RigidWinkler:
    """Steady rolling of a rigid cylinder on a rigidly backed Winkler layer of a
    general Prony law (`rigid_winkler`). Scaled units (docs/model.md section 3):
    lengths over R, P = 2p/(pi E*). Moving frame, rolling in +x.

    b: leading edge b/R; a: trailing edge at x = -a/R; D = (a+b)/(2R); L = (b-a)/(a+b);
    W = int P dx (load), M = int x P dx (rolling moment, free rolling), mu_R = M/W;
    delta_max = max of u = v3/R over the contact (g = b^2/2 where x = 0 is in contact);
    l (n,) = V tau_i/R branch lengths; kappa = V visc/R (parallel dashpot).
    """

    law: object
    V_over_R_per_s: float
    b: float
    a: float
    W: float
    M: float
    l: np.ndarray
    kappa: float

    @property
    def D(self) -> float:
        return 0.5 * (self.a + self.b)

    @property
    def L(self) -> float:
        return (self.b - self.a) / (self.a + self.b)

    @property
    def mu_R(self) -> float:
        return self.M / self.W

    @property
    def delta_max(self) -> float:
        lo = -self.a
        x0 = min(max(0.0, lo), self.b)
        return 0.5 * (self.b**2 - x0**2)

    def compression(self, x):
        """u(x) = v3/R = (b^2 - x^2)/2 in contact, nan outside [-a, b] (see `wake`)."""
        x = np.asarray(x, dtype=float)
        return np.where((x >= -self.a) & (x <= self.b), 0.5 * (self.b**2 - x**2), np.nan)

    def branch_stresses(self, x):
        """S_i(x), shape (n,) + x.shape, in contact; 0 ahead of the contact."""
        e_inf, e, tau, visc = _law_arrays(self.law)
        x = np.asarray(x, dtype=float)
        d = np.clip(self.b - x, 0.0, self.a + self.b)
        out = []
        for ei, li in zip(e, self.l):
            y = d / li
            out.append(ei * (self.b * li * -np.expm1(-y) - d**2 * _phi(2, -y)))
        return np.array(out).reshape((len(e),) + x.shape)

    def pressure(self, x):
        """P(x) = e_inf u + sum S_i + kappa x on [-a, b) (x = b: the inlet value,
        kappa b), 0 outside."""
        e_inf = float(self.law.e_inf)
        x = np.asarray(x, dtype=float)
        inside = (x >= -self.a) & (x <= self.b)
        u = 0.5 * (self.b**2 - np.clip(x, -self.a, self.b) ** 2)
        P = e_inf * u + self.branch_stresses(x).sum(axis=0) + self.kappa * x
        return np.where(inside, P, 0.0)

    def dissipation(self) -> dict:
        """Power dissipated per unit length, in units of the rolling moment's power
        (M V/R in scaled form, docs/layers.md section 5):
        contact = sum_i int S_i^2/(e_i l_i) dx + kappa int (du/dx)^2 dx over [-a, b],
        wake = the same behind the contact (`wake_dissipation`). Their sum equals M.
        The contact part by Gauss quadrature on panels graded towards the inlet
        (the branch layers of width l_i)."""
        e_inf, e, tau, visc = _law_arrays(self.law)
        x, w = _inlet_graded_rule(-self.a, self.b, min(self.l) if len(self.l) else 1.0)
        S = self.branch_stresses(x)
        contact = sum(float(w @ (S[i] ** 2)) / (e[i] * self.l[i]) for i in range(len(e)))
        contact += self.kappa * float(w @ (x**2))
        u_exit = 0.5 * (self.b**2 - self.a**2)
        S_exit = self.branch_stresses(np.array(-self.a))
        wake = wake_dissipation(self.law, self.V_over_R_per_s, u_exit, S_exit,
                                stress_scale=float(np.max(np.abs(self.pressure(x)))))
        return dict(contact=contact, wake=wake, total=contact + wake)


def _inlet_graded_rule(lo, hi, lmin, q=20):
    """Composite Gauss rule on [lo, hi] graded geometrically towards hi down to
    ~lmin/10 (resolves exponential layers exp(-(hi-x)/l) with l >= lmin)."""
    span = hi - lo
    d = [span]
    while d[-1] > 0.1 * min(lmin, span) and len(d) < 60:
        d.append(d[-1] * 0.4)
    d.append(0.0)
    br = hi - np.array(d)
    t, gw = np.polynomial.legendre.leggauss(q)
    mid, half = 0.5 * (br[1:] + br[:-1]), 0.5 * (br[1:] - br[:-1])
    return (mid[:, None] + half[:, None] * t).ravel(), (half[:, None] * gw).ravel()


def _b_of_A(law, l, kappa, A):
    e_inf, e, tau, visc = _law_arrays(law)
    Y = A / l
    num = e_inf * A**2 / 2 + float(np.sum(e * A**2 * _phi(2, -Y))) + kappa * A
    den = e_inf * A + float(np.sum(e * l * -np.expm1(-Y))) + kappa
    return num / den


def _load_moment(law, l, kappa, b, A):
    e_inf, e, tau, visc = _law_arrays(law)
    Y = A / l
    p2, p3, p4 = _phi(2, -Y), _phi(3, -Y), _phi(4, -Y)
    W = e_inf * (b * A**2 / 2 - A**3 / 6) + kappa * (b * A - A**2 / 2)
    W += float(np.sum(e * (b * A**2 * p2 - A**3 * p3)))
    dP = e_inf * (b * A**3 / 3 - A**4 / 8) + kappa * (b * A**2 / 2 - A**3 / 3)
    dP += float(np.sum(e * (b * A**3 * (p2 - p3) - A**4 * (p3 - p4))))
    return W, b * W - dP              # M = int x P = int (b - d) P dd


def rigid_winkler(law, V_over_R_per_s: float, *, W: float | None = None,
                  D: float | None = None) -> RigidWinkler:
    """Rigid cylinder rolling at speed V on a rigidly backed Winkler layer whose law is
    `law` (a `steady.params.ScaledProny`: e_inf, e_i, tau_i [s], visc [s]), in closed
    form (derivation above and in docs/layers.md section 3).

    V_over_R_per_s: V/R > 0 [1/s] (sets l_i = V tau_i/R and kappa = V visc/R).
    Give exactly one of W (scaled load 2w/(pi R E*) > 0) and D ((a+b)/(2R) > 0).
    For given W the contact size is the root of the monotone W(D) (brentq in ln D).
    """
    from scipy.optimize import brentq

    vr = check_number("V_over_R_per_s", V_over_R_per_s, "1/s", low=0.0, low_open=True)
    e_inf, e, tau, visc = _law_arrays(law)
    l = vr * tau
    kappa = vr * visc
    if (W is None) == (D is None):
        raise ValueError("give exactly one of W (load) and D (contact size)")

    def at(Dv):
        A = 2.0 * Dv
        b = _b_of_A(law, l, kappa, A)
        Wv, M = _load_moment(law, l, kappa, b, A)
        return b, A - b, Wv, M

    if D is not None:
        D = check_number("D", D, "", low=0.0, low_open=True)
    else:
        W = check_number("W", W, "", low=0.0, low_open=True)
        f = lambda s: math.log(at(math.exp(s))[2] / W)
        lo, hi = math.log(1e-8), math.log(1.0)
        while f(lo) > 0:
            lo -= 5.0
        while f(hi) < 0:
            hi += 2.0
        D = math.exp(brentq(f, lo, hi, xtol=1e-15, rtol=4 * np.finfo(float).eps, maxiter=300))
    b, a, Wv, M = at(D)
    return RigidWinkler(law=law, V_over_R_per_s=vr, b=b, a=a, W=Wv, M=M, l=l, kappa=kappa)


def _wake_matrix(law, V_over_R_per_s):
    """Behind the contact (p = 0) the layer obeys, in d = -(x + a) >= 0 (distance
    behind the trailing edge; time since exit = d R/V):
        kappa = 0: e_inf u + sum S_i = 0, so dS/dd = -B S with
                   B = diag(1/l) - e (1/l)^T / e_g,  e_g = e_inf + sum e_i;
        kappa > 0: state y = (u, S), du/dd = -(e_inf u + sum S)/kappa,
                   dS_i/dd = -S_i/l_i + e_i du/dd.
    Returns (B, has_u)."""
    e_inf, e, tau, visc = _law_arrays(law)
    l = V_over_R_per_s * tau
    kappa = V_over_R_per_s * visc
    n = e.size
    if kappa == 0.0:
        eg = e_inf + e.sum()
        return np.diag(1.0 / l) - np.outer(e, 1.0 / l) / eg, False
    B = np.zeros((n + 1, n + 1))
    B[0, 0] = e_inf / kappa
    B[0, 1:] = 1.0 / kappa
    B[1:, 0] = e * e_inf / kappa
    B[1:, 1:] = np.diag(1.0 / l) + np.outer(e, np.ones(n)) / kappa
    return B, True


def wake_dissipation(law, V_over_R_per_s: float, u_exit: float, S_exit, *,
                     stress_scale: float | None = None) -> float:
    """Dissipation in the wake behind the contact, in the scaled units of M (M V/R):
    int_{-inf}^{-a} [sum_i S_i^2/(e_i l_i) + kappa (du/dx)^2] dx, for the layer leaving
    the contact with compression u_exit (= v3/R) and branch stresses S_exit (n,).
    The wake is the linear system of `_wake_matrix` (p = 0 there), solved exactly by
    its eigen-decomposition (its modes decay: eigenvalues > 0; a Maxwell fluid's
    frozen dent is the zero mode, which carries no stress: it may only be excited at
    round-off, 1e-8 of stress_scale, default max |S_exit|).
    """
    e_inf, e, tau, visc = _law_arrays(law)
    if e.size == 0 and visc == 0.0:
        return 0.0
    vr = float(V_over_R_per_s)
    l = vr * tau
    kappa = vr * visc
    B, has_u = _wake_matrix(law, vr)
    S_exit = np.asarray(S_exit, dtype=float).ravel()
    y0 = np.concatenate([[u_exit], S_exit]) if has_u else S_exit
    lam, Vec = np.linalg.eig(B)
    c = np.linalg.solve(Vec, y0.astype(complex))
    keep = np.abs(lam) > 1e-12 * np.max(np.abs(lam))
    # y(d) = sum_k c_k v_k exp(-lam_k d): the zero mode (if any) must not be excited
    off = 1 if has_u else 0
    scale = float(np.max(np.abs(y0[off:]), initial=0.0)) if stress_scale is None else float(stress_scale)
    # a non-decaying mode may carry a frozen dent (u) but no branch stress
    frozen_S = np.abs(Vec[off:, ~keep] @ c[~keep]) if np.any(~keep) else np.zeros(0)
    if frozen_S.size and np.max(frozen_S, initial=0.0) > 1e-8 * max(scale, 1e-300):
        raise ValueError("wake_dissipation: the exit state excites a non-decaying wake mode "
                         "(a fluid layer leaving the contact under stress)")
    lam, Vec, c = lam[keep], Vec[:, keep], c[keep]
    G = 1.0 / (lam[:, None] + lam[None, :])                  # int_0^inf e^{-(lk+lm) d} dd
    total = 0.0
    for i in range(e.size):
        r = Vec[off + i, :] * c                              # S_i = sum_k r_k e^{-lam_k d}
        total += float(np.real(r @ G @ r)) / (e[i] * l[i])
    if has_u:
        # du/dd = -(e_inf u + sum S)/kappa; (du/dx)^2 = (du/dd)^2
        rate = -(e_inf * Vec[0, :] + Vec[1:, :].sum(axis=0)) * c / kappa
        total += kappa * float(np.real(rate @ G @ rate))
    return total


# --- 5.3b Creep at rest: rigid cylinder pressed into the layer by a constant load --------

def creep_spectrum(law) -> dict:
    """The creep compliance of the scaled law (`ScaledProny`) as a sum of exponentials:
    J(t) = J_inf + rate t - sum_k j_k exp(-t/lam_k)  (t >= 0),
    returned as dict(J_inf, rate, j (k,), lam (k,)); J(0) = J_inf - sum j_k.

    Laplace: J(s) = 1/(s Q(s)), Q(s) = e_inf + sum_i e_i s/(s + 1/tau_i) + visc s.
    Solid (e_inf > 0): J_inf = 1/e_inf, rate = 0, a term per root s_k < 0 of Q (one
    between each pair of poles -1/tau_i, one between the slowest pole and 0, one below
    the fastest pole with a parallel dashpot: "a small root solve"), lam_k = -1/s_k,
    j_k = -1/(s_k Q'(s_k)). Fluid (e_inf = 0): Q = s R(s), rate = 1/eta_0 with
    eta_0 = R(0) = sum e_i tau_i + visc, J_inf = sum e_i tau_i^2/eta_0^2 and a term per
    root of R, j_k = -1/(s_k^2 R'(s_k)). Kelvin-Voigt: J = (1 - exp(-e t/visc))/e; a pure
    parallel dashpot: J = t/visc.
    """
    from scipy.optimize import brentq

    e_inf, e, tau, visc = _law_arrays(law)
    poles = np.sort(-1.0 / tau)                         # most negative first
    fluid = e_inf == 0.0
    if fluid:
        f = lambda s: float(np.sum(e / (s + 1.0 / tau))) + visc                # R(s)
        fp = lambda s: -float(np.sum(e / (s + 1.0 / tau) ** 2))
    else:
        f = lambda s: e_inf + float(np.sum(e * s / (s + 1.0 / tau))) + visc * s  # Q(s)
        fp = lambda s: float(np.sum(e * (1.0 / tau) / (s + 1.0 / tau) ** 2)) + visc
    if fluid and e.size == 0:                            # a pure parallel dashpot: u = t/visc
        return dict(J_inf=0.0, rate=1.0 / visc, j=np.zeros(0), lam=np.zeros(0))
    if not fluid and e.size == 0:
        if visc == 0:
            return dict(J_inf=1.0 / e_inf, rate=0.0, j=np.zeros(0), lam=np.zeros(0))
        return dict(J_inf=1.0 / e_inf, rate=0.0, j=np.array([1.0 / e_inf]),
                    lam=np.array([visc / e_inf]))
    brackets = [(poles[i], poles[i + 1]) for i in range(poles.size - 1)]
    if not fluid:
        brackets.append((poles[-1], 0.0))
    if visc > 0:
        lo = poles[0] * 2.0
        while np.sign(f(lo)) == np.sign(f(poles[0] * (1 + 1e-12))):
            lo *= 10.0
        brackets.insert(0, (lo, poles[0]))
    roots = []
    for lo, hi in brackets:
        w = hi - lo
        roots.append(brentq(f, lo + 1e-13 * abs(w), hi - 1e-13 * abs(w), xtol=1e-300,
                            rtol=4 * np.finfo(float).eps, maxiter=500))
    roots = np.array(roots)
    if fluid:
        eta0 = float(np.sum(e * tau)) + visc
        j = np.array([-1.0 / (s**2 * fp(s)) for s in roots])
        return dict(J_inf=float(np.sum(e * tau**2)) / eta0**2, rate=1.0 / eta0, j=j,
                    lam=-1.0 / roots)
    j = np.array([-1.0 / (s * fp(s)) for s in roots])
    return dict(J_inf=1.0 / e_inf, rate=0.0, j=j, lam=-1.0 / roots)


def creep_compliance(law, t_s):
    """Creep compliance J(t) of the scaled law (`ScaledProny`) at times t >= 0 [s]:
    the compression u (= v3/R) under a unit step of P at t = 0 (docs/layers.md 3),
    from `creep_spectrum`. J(0) = 1/(e_inf + sum e_i) without a parallel dashpot
    (glassy), 0 with one; J(inf) = 1/e_inf for a solid. J >= 0: the sum's round-off
    below 0 at t = 0 (with a dashpot, J(0) = J_inf - sum j_k = 0) is clipped."""
    sp = creep_spectrum(law)
    t = np.asarray(t_s, dtype=float)
    J = sp["J_inf"] + sp["rate"] * t
    for jk, lk in zip(sp["j"], sp["lam"]):
        J = J - jk * np.exp(-t / lk)
    return np.maximum(J, 0.0)


def rest_creep_half_width(law, W: float, t_s):
    """Half-width a(t)/R of a rigid cylinder pressed into the Winkler layer by a load W
    (scaled) applied as a step at t = 0 and held: a(t) = (3 J(t) W / 2)^(1/3).

    Derivation (docs/layers.md section 3): the contact only grows, so each point's compression
    is u(x, s) = (g(s) - x^2/2)_+ since it entered, and W(t) = int_0^t E(t-s)
    d/ds[int u dx] ds with int u dx = (2/3) a^3 (Lee-Radok, pointwise for Winkler);
    inverting with the creep compliance, (2/3) a(t)^3 = J(t) W. A solid saturates at
    the equilibrium (Winkler) contact of compliance 1/e_inf, `winkler_half_width`.
    """
    return (1.5 * creep_compliance(law, t_s) * W) ** (1.0 / 3.0)
