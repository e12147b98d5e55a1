"""Closed-form reference solutions (MODEL.md section 5), in the paper's scaled units.

Scaled units (MODEL.md section 3): lengths over R (x_hat = x/R), stresses
P = 2p/(pi E*), q = 2 tau/(pi E*), load W = 2w/(pi R E*) = int P dx_hat,
tangential force T = 2Q/(pi R E*). The moving-frame coordinate of the paper is
xi in [-1, 1], x = (b-a)/2 + (a+b)/2 xi.

Used by the tests and by the steady-state checks of the transient simulator;
nothing here calls a numerical solver.
"""

from __future__ import annotations

import math

import numpy as np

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
]


# --- 5.1 Hertz line contact (no layer) -------------------------------------------

def hertz_half_width(W: float) -> float:
    """D0 = a/R = sqrt(2W) (MODEL.md 5.1; paper section 5)."""
    return math.sqrt(2.0 * W)


def hertz_pressure(xi, W: float):
    """P(xi) = (D0/pi) sqrt(1 - xi^2) on xi in [-1, 1], zero outside (MODEL.md 5.1).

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
    """L = coth(1/De) - De for eq. 2.5 (MODEL.md 5.2); L -> 1 as De -> 0."""
    return _coth_minus_de(C / (K * D))


def rigid_load(K: float, C: float, D: float) -> float:
    """W = D int P dxi = 2 D^2 L / K for eq. 2.5 (integrate K P - (C/D)P' = D(L+xi))."""
    return 2.0 * D**2 * rigid_shift(K, C, D) / K


# --- 5.3 Elastic layer only (Winkler), rigid cylinder at rest --------------------

def winkler_half_width(C: float, W: float) -> float:
    """a/R = (3 C W / 2)^(1/3): p = (lambda_n/h)(gamma - x^2/(2R)) (MODEL.md 5.3).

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
    """a'/R = D0 sqrt(1 - |T|/(mu W)) (MODEL.md 5.4); the stick zone is at the
    leading edge: x_hat in [D0 - 2 a', D0] for rolling in +x."""
    return hertz_half_width(W) * math.sqrt(1.0 - abs(T) / (mu * W))


def carter_creepage(W: float, mu: float, T: float) -> float:
    """delta = (V - omega R)/V = sgn(T) mu (a - a')/R (MODEL.md 5.4).

    Sign: T is the force the cylinder exerts on the base (+x); in slip tau has the
    sign of the slip velocity V - omega R + d(u1 - u2 - u3)/dt, so delta has the
    sign of T.
    """
    D0 = hertz_half_width(W)
    return math.copysign(mu * (D0 - carter_stick_half_width(W, mu, T)), T)


def carter_shear(x_hat, W: float, mu: float, T: float):
    """q(x_hat) of Carter's steady rolling, scaled (q = 2 tau/(pi E*)), moving frame.

    q = sgn(T) mu P0 [sqrt(1 - x^2/a^2) - (a'/a) sqrt(1 - (x - a + a')^2/a'^2)],
    the second term only in the stick zone at the leading edge (MODEL.md 5.4),
    with P0 = D0/pi, a = D0, a' from `carter_stick_half_width`.
    """
    x = np.asarray(x_hat, dtype=float)
    a = hertz_half_width(W)
    ap = carter_stick_half_width(W, mu, T)
    P0 = a / math.pi
    outer = np.sqrt(np.clip(1.0 - (x / a) ** 2, 0.0, None))
    inner = np.sqrt(np.clip(1.0 - ((x - a + ap) / ap) ** 2, 0.0, None)) if ap > 0 else 0.0
    return math.copysign(1.0, T) * mu * P0 * (outer - (ap / a) * inner)
