"""Shear tractions, stick and slip zones, and rolling resistance: paper sections 3-4.

Everything is in the paper's scaled units (docs/model.md section 3) and in the moving
frame xi in [-1, 1], x = (b-a)/2 + (a+b)/2 xi, rolling in +x: material enters the
contact at xi = +1 (leading edge) and leaves at xi = -1.

Sign conventions (docs/model.md section 2, re-derived from paper eqs. 1.2-1.10):

- q = 2 tau/(pi E*), tau the shear traction that the cylinder exerts on the base,
  positive in +x.
- Slip velocity over V, cylinder particle minus base particle (u3 is the layer's
  top relative to the half-plane, eq. 1.7; d/dt = -V d/dx in the steady frame):

      rho(xi) = s_dot/V = delta - d(u1 - u2 - u3)/dx
              = delta + beta P - K1 q + (C1/D) q' - CPV int_{-1}^{1} q(t)/(xi - t) dt

  with d(u1 - u2)/dx = +(2/(pi E*)) CPV int tau/(x-s) ds - (k1 - k2) p (eq. 1.10
  applied to the base, loaded by +tau, and to the cylinder, loaded by -tau) and
  du3/dx = -(h/(V eta_tau)) tau + (h/lambda_tau) dtau/dx (eq. 1.8). This is the
  paper's rho of eq. 3.3 after one integration by parts (q(+-1) = 0).
- Stick: rho = 0 and |q| <= mu P (eqs. 3.2, 1.4). Slip: q = mu P sgn(rho) (eq. 3.4).
- delta = (V - omega R)/V (eq. 1.3); T = 2Q/(pi R E*) = D int q dxi (eq. 4.1 after
  integrating by parts), the force of the cylinder on the base, +x; the same force
  is applied to the cylinder's axle.
- Moment balance of the cylinder about its centre (section 4), m positive in the
  sense of the rolling rotation (a driving torque): m = int x p dx - R Q, i.e.
  M = D^2 int (xi + L) P dxi - T (eq. 4.1 integrated by parts), mu_R = M/W (eq. 4.2).

Two solvers:

- `solve_shear`: the general problem (eqs. 3.2-3.5) with the bodies' compliance
  (the Cauchy term) and the beta coupling, discretised with piecewise-linear q on
  a uniform node grid and collocated at the cell midpoints (a box scheme: second
  order, the stick condition of a node is the zero slip of the cell upstream of
  it), stick and slip sets found by an active-set iteration started from the sets
  of the same problem on a 4x coarser grid.
- `solve_shear_simplified`: the paper's closed forms 3.8-3.13 (beta = 0, the
  bodies' shear compliance neglected next to the layer's).

The pressure enters through a small protocol: any object with attributes D, L, W
and callables pressure(xi), dpressure(xi) (P and dP/dxi, zero outside [-1, 1]):
`steady.normal.NormalSolution`, or `PressureProfile` (here) built from the closed
forms with `hertz_profile` and `rigid_profile`.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass
from typing import Callable

import numpy as np

from .blas import on_one_blas_thread
from .params import SolveError, check_number

__all__ = [
    "PressureProfile",
    "hertz_profile",
    "rigid_profile",
    "ShearSolution",
    "solve_shear",
    "solve_shear_simplified",
    "simplified_groups",
    "simplified_two_zone",
]

N_DEFAULT = 800  # nodes per contact width of the general solver


# --- the pressure protocol -----------------------------------------------------

@dataclass(frozen=True)
class PressureProfile:
    """A contact pressure in the moving frame (the input of the shear solvers).

    D = (a+b)/(2R), L = (b-a)/(a+b), W = D int P dxi [-]; pressure(xi) = P and
    dpressure(xi) = dP/dxi (arrays of xi -> arrays of the same shape). K, C: the
    normal groups when known (needed only to turn theta into K1), else None.
    """

    D: float
    L: float
    W: float
    pressure: Callable
    dpressure: Callable
    K: float | None = None
    C: float | None = None


def hertz_profile(W: float) -> PressureProfile:
    """Hertz line contact (docs/model.md 5.1): D = sqrt(2W), L = 0, P = (D/pi) sqrt(1-xi^2)."""
    from . import reference

    W = check_number("W", W, "", low=0.0, low_open=True)
    D0 = reference.hertz_half_width(W)

    def dP(xi):
        xi = np.asarray(xi, dtype=float)
        inside = np.abs(xi) < 1.0
        with np.errstate(divide="ignore", invalid="ignore"):
            d = -(D0 / math.pi) * xi / np.sqrt(np.where(inside, 1.0 - xi**2, 1.0))
        edge = np.where(xi > 0, -np.inf, np.inf)
        return np.where(inside, d, np.where(np.abs(xi) == 1.0, edge, 0.0))

    return PressureProfile(D=D0, L=0.0, W=W,
                           pressure=lambda xi: reference.hertz_pressure(xi, W), dpressure=dP)


def rigid_profile(K: float, C: float, D: float) -> PressureProfile:
    """Rigid bodies on the Maxwell layer, paper eq. 2.5 (docs/model.md 5.2), at contact size D.

    P' = (D/K) [1 - (1/De) exp(xi/De)/sinh(1/De)], De = C/(K D); W = 2 D^2 L/K.
    """
    from . import reference

    K = check_number("K", K, "", low=0.0, low_open=True)
    C = check_number("C", C, "", low=0.0, low_open=True)
    D = check_number("D", D, "", low=0.0, low_open=True)
    De = C / (K * D)

    def P(xi):
        xi = np.asarray(xi, dtype=float)
        return np.where(np.abs(xi) <= 1.0, np.clip(reference.rigid_pressure(xi, K, C, D), 0.0, None), 0.0)

    def dP(xi):
        xi = np.asarray(xi, dtype=float)
        tail = 2.0 * np.exp((xi - 1.0) / De) / (-math.expm1(-2.0 / De))
        return np.where(np.abs(xi) <= 1.0, (D / K) * (1.0 - tail / De), 0.0)

    return PressureProfile(D=D, L=reference.rigid_shift(K, C, D), W=reference.rigid_load(K, C, D),
                           pressure=P, dpressure=dP, K=K, C=C)


# --- the result ------------------------------------------------------------------

@dataclass(frozen=True)
class ShearSolution:
    """Steady shear solution in scaled units (module docstring for the conventions).

    xi: (n+1,) nodes on [-1, 1]; q: (n+1,) shear 2 tau/(pi E*) at the nodes;
    P: (n+1,) pressure at the nodes; zones: list of (start, end, kind) with kind
    "stick" or "slip", ordered from xi = -1 to 1, covering [-1, 1];
    T = 2Q/(pi R E*), T_over_muW, delta = (V - omega R)/V (at full sliding under
    force control: the smallest creepage that slides the whole contact),
    M = 2m/(pi E* R^2), mu_R = M/W; B = delta/K1, De_tau = C1/(K1 D) (the simplified
    model's groups, nan without a shear dashpot); mu, C1, K1, beta: the inputs used
    (K1 = 1 for the simplified model given De_tau alone); rho: (n,) slip velocity over V at
    the cell midpoints xi_mid (general solver; None for the closed forms);
    iterations: active-set iterations on the n-cell grid (after the coarser grids'
    warm start; 0 for the closed forms).
    """

    xi: np.ndarray
    q: np.ndarray
    P: np.ndarray
    zones: list
    T: float
    T_over_muW: float
    delta: float
    M: float
    mu_R: float
    B: float
    De_tau: float
    mu: float
    C1: float = 0.0
    K1: float = 0.0
    beta: float = 0.0
    xi_mid: np.ndarray | None = None
    rho: np.ndarray | None = None
    iterations: int = 0

    @property
    def stick_length(self) -> float:
        """Total length in xi of the stick zones."""
        return float(sum(e - s for s, e, k in self.zones if k == "stick"))

    @property
    def kinds(self) -> list[str]:
        """The zone kinds from xi = -1 to 1, e.g. ['slip', 'stick', 'slip']."""
        return [k for _, _, k in self.zones]


# --- shared pieces -----------------------------------------------------------------

def _check_pressure(pressure) -> None:
    for name in ("D", "L", "W", "pressure", "dpressure"):
        if not hasattr(pressure, name):
            raise ValueError(f"pressure: missing attribute {name!r}; pass a NormalSolution "
                             "or a PressureProfile (D, L, W, pressure(xi), dpressure(xi))")
    check_number("pressure.D", pressure.D, "", low=0.0, low_open=True)
    check_number("pressure.W", pressure.W, "", low=0.0, low_open=True)
    check_number("pressure.L", pressure.L, "", low=-1.0, high=1.0)


def _layer_groups(pressure, C1, K1, theta) -> tuple[float, float]:
    """(C1, K1) from C1 with K1 or theta = C1 K/(C K1) (paper section 5)."""
    C1 = check_number("C1", C1, "", low=0.0)
    if K1 is not None and theta is not None:
        raise ValueError("give K1 or theta, not both")
    if theta is not None:
        theta = check_number("theta", theta, "", low=0.0, low_open=True)
        K = getattr(pressure, "K", None)
        C = getattr(pressure, "C", None)
        if not K or not C:
            raise ValueError(f"theta = {theta:g}: needs the normal groups K > 0 and C > 0 on the "
                             f"pressure (got K = {K}, C = {C}); give K1 instead")
        K1 = C1 * K / (C * theta)
    elif K1 is None:
        if C1 > 0:
            raise ValueError(f"C1 = {C1:g}: give K1 (>= 0) or theta (> 0) with it")
        K1 = 0.0
    K1 = check_number("K1", K1, "", low=0.0)
    return C1, K1


def _force_or_creepage(pressure, mu, T, delta):
    mu = check_number("mu", mu, "", low=0.0)
    if (T is None) == (delta is None):
        raise ValueError("give exactly one of T (tangential force) and delta (creepage)")
    if T is not None:
        lim = mu * pressure.W
        T = check_number("T", T, "", low=-lim * (1 + 1e-12), high=lim * (1 + 1e-12))
        T = min(max(T, -lim), lim)
    else:
        delta = check_number("delta", delta, "")
    return mu, T, delta


@functools.lru_cache(maxsize=4)
def _gauss(m: int) -> tuple[np.ndarray, np.ndarray]:
    """Gauss-Legendre nodes and weights on [-1, 1] (m points; an eigenvalue problem,
    so computed once per m). Read-only."""
    t, w = np.polynomial.legendre.leggauss(m)
    t.flags.writeable = w.flags.writeable = False
    return t, w


def _moment_pressure_part(pressure) -> float:
    """D^2 int (xi + L) P dxi (eq. 4.1 integrated by parts), by Gauss-Legendre in
    phi with xi = -cos(phi) (smooths the square-root edges)."""
    t, w = _gauss(200)
    phi = 0.5 * math.pi * (t + 1.0)
    xi = -np.cos(phi)
    f = (xi + pressure.L) * np.asarray(pressure.pressure(xi)) * np.sin(phi)
    return pressure.D**2 * 0.5 * math.pi * float(np.dot(w, f))


def _finish(pressure, xi, q, P, zones, T_ratio, delta, mu, C1, K1, beta=0.0,
            **extra) -> ShearSolution:
    W = pressure.W
    T = T_ratio * mu * W
    M = _moment_pressure_part(pressure) - T
    De = C1 / (K1 * pressure.D) if K1 > 0 else math.nan
    B = delta / K1 if K1 > 0 else math.nan
    return ShearSolution(xi=xi, q=q, P=P, zones=zones, T=T, T_over_muW=T_ratio, delta=delta,
                         M=M, mu_R=M / W, B=B, De_tau=De, mu=mu, C1=C1, K1=K1, beta=beta,
                         **extra)


def _merge(zones):
    """Merge neighbours of the same kind and drop empty intervals."""
    out = []
    for s, e, k in zones:
        if e - s <= 0.0:
            continue
        if out and out[-1][2] == k:
            out[-1] = (out[-1][0], e, k)
        else:
            out.append((s, e, k))
    return [(float(s), float(e), k) for s, e, k in out]


# --- the general solver (eqs. 3.2-3.5) ------------------------------------------------

GRADING = (2, 4, 8, 16)  # end bands: 8 cells of h/2, 8 of h/4, 8 of h/8, 16 of h/16


def shear_nodes(n: int) -> np.ndarray:
    """Nodes of the general solver: n uniform cells of h = 2/n on [-1, 1], the last 8
    cells at each end refined geometrically (h/2, h/4, h/8, then h/16 over the last h)
    so that thin zones at the contact edges (leading-edge slip) are resolved."""
    h = 2.0 / n
    inner = np.linspace(-1.0 + 8 * h, 1.0 - 8 * h, n - 15)
    band, x = [], 8 * h
    for f in GRADING:
        cells = 16 if f == GRADING[-1] else 8
        band.append(x - (h / f) * np.arange(1, cells + 1))
        x = band[-1][-1]
    tail = np.concatenate(band)  # distances from the end, 7.5 h down to 0
    tail[-1] = 0.0
    return np.concatenate([-1.0 + tail[::-1], inner, 1.0 - tail])


def _cauchy_matrix(xn: np.ndarray, xm: np.ndarray) -> np.ndarray:
    """H[i, j] with (H q)(xm_i) = CPV int q(t)/(xm_i - t) dt for q piecewise linear on xn.

    On a cell [t_c, t_c+1] with q linear, q(t) = f_c(t):
    CPV int f_c(t)/(x - t) dt = f_c(x) ln|(x - t_c)/(x - t_c+1)| - (q_c+1 - q_c).
    """
    h = np.diff(xn)
    tl, tr = xn[:-1][None, :], xn[1:][None, :]
    x = xm[:, None]
    Lg = x - tl                          # in place from here: (n, n) temporaries are
    Lg /= x - tr                         # most of the cost at n ~ 800
    np.abs(Lg, out=Lg)
    np.log(Lg, out=Lg)
    H = np.empty((xm.size, xn.size))
    left = np.subtract(tr, x, out=H[:, :-1])     # (t_c+1 - x)/h Lg + 1, to node c
    left /= h
    left *= Lg
    left += 1.0
    H[:, -1] = 0.0
    right = x - tl                               # (x - t_c)/h Lg - 1, to node c+1
    right /= h
    right *= Lg
    right -= 1.0
    H[:, 1:] += right
    return H


def _exp_volterra_linear(xn, xm, c):
    """E (n, n+1): (E q)_i = int_{xm_i}^1 exp(-c (s - xm_i)) q(s) ds for q piecewise
    linear on the nodes xn, exactly: on a cell [t_l, t_l + h],
    int exp(-c (s - t_l)) q = h [q_l phi2(-c h) + q_r (phi1 - phi2)(-c h)]."""
    from .reference import _phi

    h = np.diff(xn)
    n = h.size
    z = -c * h
    p1, p2 = _phi(1, z), _phi(2, z)
    cell = np.zeros((n, n + 1))                         # full-cell integrals from t_l
    cell[np.arange(n), np.arange(n)] = h * p2
    cell[np.arange(n), np.arange(n) + 1] = h * (p1 - p2)
    hz = -c * h / 2                                     # the half cell [xm_i, t_r]
    q1, q2 = _phi(1, hz), _phi(2, hz)
    E = np.zeros((n, n + 1))
    i = np.arange(n)
    # q(xm) = (q_l + q_r)/2 on [xm, t_r] of length h/2
    E[i, i] += 0.5 * h / 2 * q2
    E[i, i + 1] += 0.5 * h / 2 * q2 + h / 2 * (q1 - q2)
    dist = xn[None, :-1] - xm[:, None]                  # t_l of cell j minus xm_i
    fac = np.where(dist > 0, np.exp(-c * np.clip(dist, 0.0, None)), 0.0)   # (n, n)
    E += fac @ cell
    return E


def shear_layer_operator(law, V_over_R_per_s: float, D: float):
    """The shear layer's term of the slip velocity, du3/dx (scaled, moving frame), for a
    general law (`ScaledProny`), from its creep compliance J(t) = J_inf + rate t -
    sum_k j_k exp(-t/lam_k) (`reference.creep_spectrum`; docs/layers.md section 4b):

        du3/dx_hat = (J(0)/D) dq/dxi - [rate/Vh + sum_k j_k/m_k] q
                     + sum_k (j_k D/m_k^2) int_xi^1 exp(-D (s - xi)/m_k) q(s) ds,

    Vh = V/R, m_k = Vh lam_k. Returns (C1_eff = J(0), K1_eff = rate/Vh + sum j_k/m_k,
    [(weight_k, c_k = D/m_k)]). A Maxwell law gives C1_eff = C1, K1_eff = K1 and no
    Volterra term: eq. 3.3's layer part."""
    from .reference import creep_spectrum

    vr = check_number("V_over_R_per_s", V_over_R_per_s, "1/s", low=0.0, low_open=True)
    sp = creep_spectrum(law)
    m = vr * sp["lam"]
    J0 = sp["J_inf"] - float(np.sum(sp["j"]))
    K1 = sp["rate"] / vr + float(np.sum(sp["j"] / m))
    terms = [(jk * D / mk**2, D / mk) for jk, mk in zip(sp["j"], m)]
    return max(J0, 0.0), K1, terms


@on_one_blas_thread
def solve_shear(pressure, *, C1: float | None = None, K1: float | None = None,
                theta: float | None = None, beta: float = 0.0, mu: float,
                T: float | None = None, delta: float | None = None,
                n: int = N_DEFAULT, elastic: bool = True, max_iter: int = 200,
                law=None, V_over_R_per_s: float | None = None) -> ShearSolution:
    """The general steady shear problem (paper eqs. 3.2-3.5, 4.1-4.2), moving frame.

    Arguments:
      pressure: D, L, W, pressure(xi), dpressure(xi) (a NormalSolution or PressureProfile).
      C1 = h pi E*/(2 R lambda_tau) >= 0 and K1 = h pi E*/(2 V eta_tau) >= 0 (eq. 3.3),
        or theta = C1 K/(C K1) > 0 instead of K1 (needs pressure.K, pressure.C);
        C1 = K1 = 0 is no layer.
      law, V_over_R_per_s: instead of C1/K1/theta, a general shear law (`ScaledProny`,
        `Problem.scaled_layer()[1]`) at V/R [1/s]: its creep compliance replaces the
        Maxwell term (`shear_layer_operator`); the solution's C1, K1 are then J(0) and
        the local rate coefficient.
      beta: pi E* (k1 - k2)/2 (eq. 3.1). mu >= 0.
      T (|T| <= mu W) or delta (any finite creepage; beyond the full-sliding creepage the
        contact slides fully): exactly one.
      n: cells over [-1, 1] (uniform). elastic: keep the bodies' shear compliance
        (the Cauchy term); False drops it (the simplified model's assumption).
    Returns a `ShearSolution`. Raises ValueError on bad input.

    Discretisation: q piecewise linear on n+1 uniform nodes (q = 0 at xi = +-1, where
    P = 0); rho collocated at the n cell midpoints. Interior node j is either stick
    (rho = 0 at the midpoint of cell (j, j+1), upstream of it) or slip
    (q_j = s_j mu P_j, and s_j rho >= 0 checked on the same cell). The sets are found
    by an active-set iteration (started from the sets found at n // 4 cells, nested
    down to 64, or from all stick); zone edges are located inside their cell by linear
    extrapolation of the stick margin mu P - |q| (downstream edges of stick zones;
    when C1 = 0, of rho^2 on the slip side, as rho ~ sqrt(d) there in Carter) or of
    the slip velocity (upstream edges).
    """
    _check_pressure(pressure)
    terms = []
    if law is not None:
        if C1 is not None or K1 is not None or theta is not None:
            raise ValueError("give the shear law (law=) or C1 with K1/theta, not both")
        if V_over_R_per_s is None:
            raise ValueError("V_over_R_per_s: required with law= (the speed sets l = V tau/R)")
        C1, K1, terms = shear_layer_operator(law, V_over_R_per_s, pressure.D)
    else:
        if C1 is None:
            raise ValueError("C1: required (or give law= and V_over_R_per_s=)")
        C1, K1 = _layer_groups(pressure, C1, K1, theta)
    beta = check_number("beta", beta, "")
    mu, T, delta = _force_or_creepage(pressure, mu, T, delta)
    if isinstance(n, bool) or not isinstance(n, (int, np.integer)) or n < 8:
        raise ValueError(f"n = {n!r}: must be an integer >= 8 (cells across the contact)")
    return _solve_general(pressure, C1, K1, terms, beta, mu, T, delta, n, elastic, max_iter)


_WARM_MIN = 64  # the coarsest grid (cells) of the warm start's nested solves


def _status_on(sol: ShearSolution, xn: np.ndarray, sgn0: float) -> np.ndarray:
    """The node sets (0 stick, +-1 slip with the sign of q) of the solution `sol`, read
    on the nodes xn: stick inside its stick zones, elsewhere the sign of its q
    (linear between its nodes; sgn0 where it is 0)."""
    status = np.sign(np.interp(xn, sol.xi, sol.q))
    status[status == 0] = sgn0
    for start, end, kind in sol.zones:
        if kind == "stick":
            status[(xn >= start) & (xn <= end)] = 0.0
    return status


def _solve_general(pressure, C1, K1, terms, beta, mu, T, delta, n_cells, elastic, max_iter,
                   warm=True) -> ShearSolution:
    """`solve_shear` on checked inputs: C1, K1 and the retardation terms of the shear
    layer (`shear_layer_operator`), T or delta (the other None), n_cells (the n of
    `shear_nodes`). warm: start the active set from the solution at n_cells // 4
    (when that is at least _WARM_MIN; nested, down to it) instead of all stick: the
    iteration ends at the same sets, in fewer solves (tests/test_steady_shear.py
    compares it with the cold start)."""
    D = pressure.D
    xn = shear_nodes(n_cells)
    xm = 0.5 * (xn[:-1] + xn[1:])
    h = np.diff(xn)
    w = np.zeros(xn.size)  # trapezoid weights: int f dxi = w.f for piecewise-linear f
    w[:-1] += 0.5 * h
    w[1:] += 0.5 * h
    n = h.size
    Pn = np.clip(np.asarray(pressure.pressure(xn), dtype=float), 0.0, None)
    Pn[0] = Pn[-1] = 0.0
    Pm = np.clip(np.asarray(pressure.pressure(xm), dtype=float), 0.0, None)
    # rho(xm) = delta + beta P(xm) + G q, G: -K1 (mean) + (C1/D) (difference) - Cauchy.
    G = -_cauchy_matrix(xn, xm) if elastic else np.zeros((n, n + 1))
    i = np.arange(n)
    G[i, i] += -0.5 * K1 - C1 / (D * h)
    G[i, i + 1] += -0.5 * K1 + C1 / (D * h)
    for wk, ck in terms:              # a general shear law's retardation terms
        G += wk * _exp_volterra_linear(xn, xm, ck)
    c0 = beta * Pm
    intP = float(w @ Pn)  # the discrete load; T is measured relative to it

    if mu == 0.0:
        q = np.zeros(n + 1)
        d = math.nan if delta is None else delta
        return _finish(pressure, xn, q, Pn, [(-1.0, 1.0, "slip")], 0.0, d, mu, C1, K1, beta,
                       xi_mid=xm, rho=None)

    force = T is not None
    T_ratio = T / (mu * pressure.W) if force else None
    interior = np.arange(1, n)
    if force and abs(T_ratio) == 1.0:
        s = math.copysign(1.0, T_ratio)
        q = s * mu * Pn
        r0 = c0 + G @ q
        d = s * float(np.max(-s * r0[1:]))  # smallest creepage with s rho >= 0 on every cell
        return _finish(pressure, xn, q, Pn, [(-1.0, 1.0, "slip")], T_ratio, d, mu, C1, K1, beta,
                       xi_mid=xm, rho=d + r0)

    # status of interior nodes: 0 stick, +-1 slip; start from the sets of the solution
    # on a coarser grid (the same problem at n // 4 cells: 11 fine solves become 2 or 3
    # at n = 800), or from all stick
    sgn0 = math.copysign(1.0, T if force else (delta if delta != 0 else 1.0))
    status = np.zeros(n + 1)
    if warm and n_cells >= 4 * _WARM_MIN:
        try:
            coarse = _solve_general(pressure, C1, K1, terms, beta, mu, T, delta, n_cells // 4,
                                    elastic, max_iter)
            status = _status_on(coarse, xn, sgn0)
        except (RuntimeError, np.linalg.LinAlgError):  # no coarse sets: all stick
            pass
        if force and not np.any(status[1:-1] == 0):  # delta needs one stick node
            status[:] = 0.0
    status[0] = status[-1] = sgn0  # q = s mu P = 0 there
    seen = set()
    for it in range(1, max_iter + 1):
        stick = np.flatnonzero(status == 0)
        q = status * mu * Pn
        rhs = -(c0[stick] + G[stick] @ q)
        m = stick.size
        if force:
            # unknowns (q_stick, delta); T constraint h sum q = T_ratio mu h sum P
            A = np.empty((m + 1, m + 1))
            A[:m, :m] = G[np.ix_(stick, stick)]
            A[:m, m] = 1.0
            A[m, :m] = w[stick]
            A[m, m] = 0.0
            rhs = np.append(rhs, T_ratio * mu * intP - w @ q)
            sol = np.linalg.solve(A, rhs)
            q[stick] = sol[:-1]
            d = float(sol[-1])
        else:
            d = delta
            if m:
                q[stick] = np.linalg.solve(G[np.ix_(stick, stick)], rhs - d)
        rho = d + c0 + G @ q
        new = status.copy()
        over = (status == 0) & (np.abs(q) > mu * Pn)
        new[over] = np.sign(q[over])
        slip = np.flatnonzero(status != 0)
        slip = slip[(slip > 0) & (slip < n)]
        wrong = slip[status[slip] * rho[slip] < 0.0]
        new[wrong] = 0.0
        if force and not np.any(new[interior] == 0):  # keep one stick node for delta
            j = interior[np.argmin(np.abs(status[interior] * rho[interior]))]
            new[j] = 0.0
        if np.array_equal(new, status):
            break
        key = new.tobytes()
        if key in seen:  # a cycle: change one node at a time, the worst first
            viol = np.zeros(n + 1)
            viol[over] = np.abs(q[over]) - mu * Pn[over]
            viol[wrong] = -status[wrong] * rho[wrong]
            j = int(np.argmax(viol))
            new = status.copy()
            new[j] = np.sign(q[j]) if status[j] == 0 else 0.0
        seen.add(key)
        status = new
    else:
        raise SolveError(f"solve_shear: active set did not settle in {max_iter} iterations")

    T_ratio = float((w @ q) / (mu * intP))
    # at a stick zone's downstream end the margin vanishes like d when there is a
    # layer spring (q' jumps there); without one (Carter) like d^(3/2), and the slip
    # velocity on the slip side like sqrt(d)
    zones = _zones_from_status(xn, xm, status, q, Pn, rho, mu, 1.0 if C1 > 0 else 1.5)
    return _finish(pressure, xn, q, Pn, zones, T_ratio, d, mu, C1, K1, beta,
                   xi_mid=xm, rho=rho, iterations=it)


def _zones_from_status(xn, xm, status, q, Pn, rho, mu, p_margin):
    """Zones with sub-cell edges (see `solve_shear`)."""
    n = xn.size - 1
    kind = np.where(status == 0, 0, 1)
    kind[0], kind[-1] = kind[1], kind[-2]
    edges = []
    for j in range(n):
        if kind[j] == kind[j + 1]:
            continue
        if kind[j] == 0:  # stick node j, slip node j+1 ahead: upstream edge of a stick zone
            # cells j..j-1 have rho = 0; extrapolate s rho from the slip cells j+1, j+2
            s = status[j + 1]
            r1 = s * rho[j + 1]
            r2 = s * rho[j + 2] if j + 2 < n else r1
            e = xm[j + 1] - r1 * (xm[j + 2] - xm[j + 1]) / (r2 - r1) if r2 > r1 > 0 else xm[j + 1]
            e = min(max(e, xm[j]), xm[j + 1])
        else:  # slip node j, stick node j+1: downstream edge; extrapolate the margin
            s = status[j]
            if p_margin == 1.0:
                m1 = mu * Pn[j + 1] - s * q[j + 1]
                m2 = mu * Pn[j + 2] - s * q[j + 2] if j + 2 < n else m1
                e = xn[j + 1] - m1 * (xn[j + 2] - xn[j + 1]) / (m2 - m1) if m2 > m1 else xn[j + 1]
            else:  # no layer spring: s rho ~ sqrt(d) on the slip side (Carter); extrapolate rho^2
                r1 = (s * rho[j]) ** 2 if s * rho[j] > 0 else 0.0
                r2 = (s * rho[j - 1]) ** 2 if j >= 1 and s * rho[j - 1] > 0 else r1
                e = xm[j] + r1 * (xm[j] - xm[j - 1]) / (r2 - r1) if r2 > r1 else xm[j]
            e = min(max(e, xn[j]), xn[j + 1])
        edges.append((e, "stick" if kind[j + 1] == 0 else "slip"))
    zones = []
    start, k = -1.0, ("stick" if kind[0] == 0 else "slip")
    for e, nk in edges:
        zones.append((start, e, k))
        start, k = e, nk
    zones.append((start, 1.0, k))
    return _merge(zones)


# --- the simplified model (beta = 0, layer-dominated shear), eqs. 3.6-3.13 -----------
#
# Stick (eq. 3.6):  q - De_tau q' = B   ->  q = B + (q_e - B) kappa(xi - xi_e),
#                   kappa(x) = exp(x/De_tau), from the zone's upstream end xi_e.
# Slip (eq. 3.7):   q = mu P sgn(rho),  rho/K1 = B - q + De_tau q'.
# Material enters at xi = 1, so the solution is built by marching downstream from
# xi = 1 (q = 0 there): a stick zone ends where q reaches mu P (eqs. 3.9, 3.12), a
# slip zone ends where rho = B - mu P + De_tau mu P' changes sign (eq. 3.13). The
# paper's two-zone (3.8-3.9, criterion 3.10) and three-zone (3.11-3.13) forms are
# the cases that arise for pressures with a finite slope at the leading edge; a
# pressure with P'(1) = -inf (Hertz) gives a fourth zone (stick at the very leading
# edge), which the march handles too (docs/shear.md).

def simplified_groups(pressure, C1: float, K1: float, delta: float) -> tuple[float, float]:
    """(De_tau, B) of eqs. 3.6-3.7 from the general groups.

    Dropping the Cauchy term and beta in rho, stick is delta - K1 q + (C1/D) q' = 0,
    i.e. q - De_tau q' = B with De_tau = C1/(K1 D) = 2 V eta_tau/(lambda_tau (a+b))
    and B = delta/K1 = 2 delta V eta_tau/(h pi E*).
    """
    return C1 / (K1 * pressure.D), delta / K1


def simplified_two_zone(pressure, mu: float, De_tau: float, B: float) -> bool:
    """Criterion 3.10 (B >= 0): the contact starts with stick at the leading edge
    iff De_tau mu P'(1-0) + B <= 0 (two zones when the march meets no more)."""
    dP1 = float(pressure.dpressure(1.0))
    return De_tau * mu * dP1 + B <= 0.0


_SCAN = 8000  # scan points over [-1, 1] for the sign changes of the march


def _next_root(f, hi, lo=-1.0):
    """The first point below hi where f changes sign from < 0 (at hi-) to >= 0, or None."""
    m = max(int(_SCAN * (hi - lo) / 2.0), 16)
    x = np.linspace(hi, lo, m + 1)
    y = f(x)
    y[0] = min(y[0], -0.0)  # f = 0 at hi by construction (tangency or q = mu P)
    k = np.flatnonzero((y[1:] >= 0.0) & (y[:-1] < 0.0))
    if k.size == 0:
        return None
    k = k[0]
    if y[k + 1] == 0.0:
        return float(x[k + 1])
    from scipy.optimize import brentq

    return float(brentq(f, x[k + 1], x[k], xtol=1e-14))


def _simplified_zones(pressure, mu, De, B):
    """Zones of the closed forms for B > 0, from xi = 1 downstream, as a list of
    (start, end, kind, q_entry) with q_entry the value q takes at the zone's upstream end."""
    P = lambda x: np.asarray(pressure.pressure(x), dtype=float)
    dP = lambda x: np.asarray(pressure.dpressure(x), dtype=float)
    out = []
    hi = 1.0
    stick = simplified_two_zone(pressure, mu, De, B)
    q_e = 0.0
    while hi > -1.0:
        if stick:  # eq. 3.6 from (hi, q_e); ends where q = mu P (3.9 / 3.12)
            f = lambda x, hi=hi, q_e=q_e: B + (q_e - B) * np.exp((x - hi) / De) - mu * P(x)
            lo = _next_root(f, hi - 1e-9)
        else:  # q = mu P; ends where rho = B - mu P + De mu P' turns negative (3.13)
            f = lambda x: -(B - mu * P(x) + De * mu * dP(x))
            lo = _next_root(f, hi - 1e-9)
        lo = -1.0 if lo is None else lo
        out.append((lo, hi, "stick" if stick else "slip", q_e))
        q_e = float(mu * P(lo))
        hi, stick = lo, not stick
    return out[::-1]


def _simplified_q(zones, pressure, mu, De, B, x):
    x = np.asarray(x, dtype=float)
    q = mu * np.asarray(pressure.pressure(x), dtype=float)
    for lo, hi, kind, q_e in zones:
        if kind == "stick":
            inside = (x >= lo) & (x <= hi)
            q = np.where(inside, B + (q_e - B) * np.exp((x - hi) / De), q)
    return q


def _simplified_T_ratio(zones, pressure, mu, De, B) -> float:
    """int q dxi / int mu P dxi of the closed forms (Gauss-Legendre per zone, with
    xi = lo + (hi - lo)(1 - cos phi)/2 to smooth square-root ends)."""
    t, w = _gauss(96)
    phi = 0.5 * math.pi * (t + 1.0)
    total = 0.0
    for lo, hi, _, _ in zones:
        x = lo + 0.5 * (hi - lo) * (1.0 - np.cos(phi))
        jac = 0.25 * math.pi * (hi - lo) * np.sin(phi)
        total += float(np.dot(w, _simplified_q(zones, pressure, mu, De, B, x) * jac))
    return total / (mu * pressure.W / pressure.D)


def _B_full(pressure, mu, De):
    """Smallest B that slides the whole contact: sup over xi of mu (P - De_tau P')
    (inf when P' is unbounded at the leading edge, as for Hertz)."""
    x = np.linspace(-1.0, 1.0, 20001)
    with np.errstate(invalid="ignore"):
        v = mu * (np.asarray(pressure.pressure(x)) - De * np.asarray(pressure.dpressure(x)))
    return float(np.nanmax(v))


def solve_shear_simplified(pressure, *, mu: float, De_tau: float | None = None,
                           C1: float | None = None, K1: float | None = None,
                           theta: float | None = None, T: float | None = None,
                           B: float | None = None, delta: float | None = None,
                           n: int = N_DEFAULT) -> ShearSolution:
    """The paper's simplified shear model, closed forms 3.8-3.13 (beta = 0, the bodies'
    shear compliance neglected next to the layer's).

    The layer: De_tau = C1/(K1 D) > 0 alone (then delta and B coincide: K1 = 1 is
    used to report delta), or C1 > 0 with K1 > 0 or theta > 0 (theta = C1 K/(C K1)
    needs pressure.K, pressure.C). The loading: exactly one of T (|T| <= mu W),
    B = delta/K1 (eq. 3.7) and delta.
    q is returned on n+1 uniform nodes; the zone edges are the roots of 3.9, 3.12,
    3.13 to 1e-12 (module comment above). Full sliding (T = +-mu W, or |B| at or above
    sup mu (P - De_tau P')) gives q = mu P sgn(B); at T = +-mu W, B and delta are that
    threshold (inf for a pressure with P'(1) = -inf).
    """
    _check_pressure(pressure)
    D = pressure.D
    if De_tau is not None:
        if C1 is not None or K1 is not None or theta is not None:
            raise ValueError("give De_tau, or C1 with K1/theta, not both")
        De = check_number("De_tau", De_tau, "", low=0.0, low_open=True)
        K1v, C1v = 1.0, De * D  # B = delta when K1 = 1
    else:
        if C1 is None:
            raise ValueError("give De_tau, or C1 > 0 with K1 > 0 or theta > 0")
        C1v, K1v = _layer_groups(pressure, C1, K1, theta)
        if C1v <= 0 or K1v <= 0:
            raise ValueError(f"C1 = {C1v:g}, K1 = {K1v:g}: the simplified model needs both > 0 "
                             "(a layer with spring and dashpot)")
        De = C1v / (K1v * D)
    mu = check_number("mu", mu, "", low=0.0, low_open=True)
    if sum(v is not None for v in (T, B, delta)) != 1:
        raise ValueError("give exactly one of T, B and delta")
    if delta is not None:
        B = check_number("delta", delta, "", low=-1.0, high=1.0) / K1v
    if B is not None:
        B = check_number("B", B, "")
    if isinstance(n, bool) or not isinstance(n, (int, np.integer)) or n < 8:
        raise ValueError(f"n = {n!r}: must be an integer >= 8")
    xn = np.linspace(-1.0, 1.0, n + 1)
    Pn = np.asarray(pressure.pressure(xn), float)
    W = pressure.W
    Bf = _B_full(pressure, mu, De)

    def solve_B(Bv):  # (T/(mu W), zones) at B
        if abs(Bv) >= Bf:
            return math.copysign(1.0, Bv), [(-1.0, 1.0, "slip", 0.0)]
        if Bv == 0.0:
            return 0.0, [(-1.0, 1.0, "stick", 0.0)]
        z = _simplified_zones(pressure, mu, De, abs(Bv))
        return math.copysign(_simplified_T_ratio(z, pressure, mu, De, abs(Bv)), Bv), z

    if T is not None:
        lim = mu * W
        T = check_number("T", T, "", low=-lim * (1 + 1e-12), high=lim * (1 + 1e-12))
        tr = min(max(T / lim, -1.0), 1.0)
        if abs(tr) == 1.0:
            B = math.copysign(Bf, tr)
        elif tr == 0.0:
            B = 0.0
        else:  # T/(mu W) increases with B from 0 to 1 (at Bf)
            from scipy.optimize import brentq

            hi = Bf if math.isfinite(Bf) else mu * float(np.max(Pn))
            while solve_B(hi)[0] < abs(tr):
                hi *= 2.0
            B = math.copysign(brentq(lambda b: solve_B(b)[0] - abs(tr), 0.0, hi,
                                     xtol=1e-16, rtol=1e-13), tr)
    else:
        tr = None
    ratio, z = solve_B(B)
    tr = ratio if tr is None else tr
    s = 1.0 if B >= 0 else -1.0
    if z[0][2] == "slip" and len(z) == 1:
        q = s * mu * Pn
    elif B == 0.0:
        q = np.zeros_like(xn)
    else:
        q = s * _simplified_q(z, pressure, mu, De, abs(B), xn)
    zones = _merge([(lo, hi, k) for lo, hi, k, _ in z])
    return _finish(pressure, xn, q, Pn, zones, tr, B * K1v, mu, C1v, K1v)
