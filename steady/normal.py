"""The steady normal problem in the moving frame (paper eqs. 2.1-2.4, 4.1-4.2, T = 0).

Frame and units (docs/model.md sections 2-3): the cylinder rolls in +x; material enters
the contact at its leading edge x = b and leaves at x = -a. The contact is mapped to
xi in [-1, 1] by x = (b-a)/2 + (a+b)/2 xi, so x/R = D (L + xi); all quantities are
the paper's dimensionless groups (P = 2p/(pi E*), D = (a+b)/(2R), L = (b-a)/(a+b),
W = 2w/(pi R E*), M = 2m/(pi E* R^2)). Contact edges in x/R: trailing
-a/R = D (L - 1), leading b/R = D (L + 1).

The equation (paper 2.1, derived again in docs/steady.md):

    CPV int_{-1}^{1} P(s)/(xi - s) ds + K P(xi) - (C/D) P'(xi) = D (L + xi),
    P(-1) = P(1) = 0,                    W = D int P dxi            (2.1, 2.3)

Method. Unknown F = P' (as the paper's eq. 2.2): P(xi) = int_{-1}^xi F, the
condition P(1) = 0 is int F = 0, and integrating the Cauchy term by parts
(P(+-1) = 0) turns it into a logarithmic one:

    int F(s) ln|xi - s| ds + K int_{-1}^xi F ds - (C/D) F(xi) - D L = D xi,
    int_{-1}^{1} F ds = 0.

Unknowns: F on the nodes and L (for given D). Nystrom discretisation on panels
geometrically graded towards both edges, Gauss-Legendre nodes on each panel, F the
panel-wise interpolant; the log kernel and the Volterra term are integrated exactly
for that interpolant (product integration through Legendre moments). The matrices
depend on the mesh only, so they are built once and cached; one solve for given D is
one dense LU (scipy.linalg), which Newton's derivative solve reuses. For given W,
D is found by Newton's method on ln W(ln D). The grading resolves the edge layers
of width ~ C/(D (1+K)) and the C = 0 edge singularities (Hertz: sqrt; K > 0:
exponents a, 1 - a with cot(pi a) = K/pi) up to K = K_CLOSED_FORM; for C = 0
beyond it (a near-jump at the leading edge) the exact closed form is returned
(`_no_spring`, docs/steady.md sections 1 and 3).

Special cases in the same code path: Hertz is K = C = 0; ``elastic=False`` drops
the log (Cauchy) term, which gives the rigid-body solution of paper eq. 2.5 (and for
K = 0 the Winkler parabola).
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass, field

import numpy as np

from .blas import on_one_blas_thread
from .params import SolveError, check_number

__all__ = ["NormalSolution", "solve_normal", "DEFAULT_N", "K_CLOSED_FORM"]

#: Gauss-Legendre nodes per panel at default settings (see docs/steady.md).
DEFAULT_N = 8
#: For C = 0 (no layer spring) and K above this, the closed form is used: the
#: leading-edge exponent atan(pi/K)/pi < 0.05 is a near-jump that the graded mesh
#: does not resolve to 1e-6 beyond K ~ 30 (docs/steady.md, section 3).
K_CLOSED_FORM = 20.0


# --- Legendre machinery on the reference panel t in [-1, 1] -----------------------

def _legendre_table(t, nmax):
    """P_0..P_nmax at t: array (nmax+1,) + t.shape."""
    t = np.asarray(t, dtype=float)
    out = np.empty((nmax + 1,) + t.shape)
    out[0] = 1.0
    if nmax >= 1:
        out[1] = t
    for n in range(1, nmax):
        out[n + 1] = ((2 * n + 1) * t * out[n] - n * out[n - 1]) / (n + 1)
    return out


def _legendre_integrals(t, nmax):
    """J_n(t) = int_{-1}^t P_n, n = 0..nmax: J_0 = t + 1, J_n = (P_{n+1}-P_{n-1})/(2n+1)."""
    Pt = _legendre_table(t, nmax + 1)
    J = np.empty((nmax + 1,) + np.shape(t))
    J[0] = np.asarray(t) + 1.0
    for n in range(1, nmax + 1):
        J[n] = (Pt[n + 1] - Pt[n - 1]) / (2 * n + 1)
    return J


def _log_moments(tau, nmax):
    """I_n(tau) = int_{-1}^{1} P_n(t) ln|tau - t| dt, n = 0..nmax, for |tau| <= ~1.5.

    I_0 = (tau+1) ln|tau+1| - (tau-1) ln|tau-1| - 2 and, integrating by parts with
    P_n = (P_{n+1} - P_{n-1})'/(2n+1), I_n = 2 (Q_{n+1} - Q_{n-1})/(2n+1), where
    Q_n(tau) = (1/2) CPV int P_n(t)/(tau - t) dt obeys Legendre's recurrence from
    Q_0 = (1/2) ln|(tau+1)/(tau-1)|, Q_1 = tau Q_0 - 1.
    """
    tau = np.asarray(tau, dtype=float)

    def xlogx(u):
        a = np.abs(u)
        return np.where(a > 0, u * np.log(np.where(a > 0, a, 1.0)), 0.0)

    Q = np.empty((nmax + 2,) + tau.shape)
    Q[0] = 0.5 * np.log(np.abs(tau + 1.0) / np.abs(tau - 1.0))
    Q[1] = tau * Q[0] - 1.0
    for n in range(1, nmax + 1):
        Q[n + 1] = ((2 * n + 1) * tau * Q[n] - n * Q[n - 1]) / (n + 1)
    I = np.empty((nmax + 1,) + tau.shape)
    I[0] = xlogx(tau + 1.0) - xlogx(tau - 1.0) - 2.0
    for n in range(1, nmax + 1):
        I[n] = 2.0 * (Q[n + 1] - Q[n - 1]) / (2 * n + 1)
    return I


def _graded_breaks(levels, ratio=0.3):
    """Panel ends on [-1, 1]: 4 equal panels on [-1/2, 1/2], and geometric panels
    of widths (1/2) ratio^k towards each edge (smallest (1/2) ratio^levels)."""
    d = 0.5 * ratio ** np.arange(levels + 1)            # distances to the edge
    right = 1.0 - d                                     # 0.5, 1 - 0.125, ...
    right = np.append(right, 1.0)
    mid = np.linspace(-0.5, 0.5, 5)
    return np.concatenate([-right[::-1], mid[1:-1], right])


@dataclass(frozen=True)
class _Operators:
    """Mesh-only data of the Nystrom method (N = panels * n nodes)."""

    breaks: np.ndarray      # (npan+1,) panel ends
    xi: np.ndarray          # (N,) nodes
    wq: np.ndarray          # (N,) Gauss weights on [-1, 1]
    logk: np.ndarray        # (N, N): (logk @ F)_i = int F(s) ln|xi_i - s| ds
    volt: np.ndarray        # (N, N): (volt @ F)_i = int_{-1}^{xi_i} F ds
    to_leg: np.ndarray      # (n, n): Legendre coefficients from panel values
    n: int


@functools.lru_cache(maxsize=8)
def _operators(n: int) -> _Operators:
    """Build (once per n) the product-integration matrices on the graded mesh.

    The grading depth grows with n (levels = 2n - 2, at most 24, ratio 0.3; the
    smallest panel is 2.4e-8 at n = 8), so that refining n refines both the
    polynomial degree and the edge resolution.
    """
    breaks = _graded_breaks(levels=min(2 * n - 2, 24))
    npan = breaks.size - 1
    mid = 0.5 * (breaks[1:] + breaks[:-1])
    half = 0.5 * (breaks[1:] - breaks[:-1])
    t, gw = np.polynomial.legendre.leggauss(n)
    xi = (mid[:, None] + half[:, None] * t[None, :]).ravel()
    wq = (half[:, None] * gw[None, :]).ravel()
    N = xi.size
    # Legendre coefficients c_m = (2m+1)/2 sum_k gw_k P_m(t_k) f_k (exact, deg < n)
    to_leg = ((2 * np.arange(n) + 1) / 2.0)[:, None] * _legendre_table(t, n - 1) * gw[None, :]

    # log kernel: int_panel f(s) ln|x - s| ds = h [ln h sum gw f + sum_m I_m(tau) c_m]
    tau = (xi[:, None] - mid[None, :]) / half[None, :]          # (N, npan)
    near = np.abs(tau) <= 1.5
    I = np.empty((n, N, npan))
    I[:, near] = _log_moments(tau[near], n - 1)
    # far panels: the kernel is smooth; a 4n-point Gauss rule is exact to ~1e-16
    T, GW = np.polynomial.legendre.leggauss(4 * n)
    PT = _legendre_table(T, n - 1)                                # (n, 4n)
    far_tau = tau[~near]
    I[:, ~near] = np.einsum("mq,pq->mp", PT * GW[None, :],
                            np.log(np.abs(far_tau[:, None] - T[None, :])))
    wlog = np.einsum("mip,mk->ipk", I, to_leg)                  # (N, npan, n)
    wlog = half[None, :, None] * (wlog + np.log(half)[None, :, None] * gw[None, None, :])
    logk = wlog.reshape(N, N)

    # Volterra: full panels to the left, and the partial panel holding the node
    pan_of = np.repeat(np.arange(npan), n)
    volt = np.where(np.arange(npan)[None, :, None] < pan_of[:, None, None],
                    (half[:, None] * gw[None, :])[None, :, :], 0.0)
    J = _legendre_integrals(t, n - 1)                           # (n_m, n_i)
    part = half[:, None, None] * np.einsum("mi,mk->ik", J, to_leg)[None, :, :]
    for p in range(npan):
        volt[p * n:(p + 1) * n, p, :] = part[p]
    volt = volt.reshape(N, N)
    for a in (breaks, xi, wq, logk, volt, to_leg):
        a.setflags(write=False)
    return _Operators(breaks, xi, wq, logk, volt, to_leg, n)


class _Piecewise:
    """A piecewise Legendre series on panels: f(x) = sum_m c[p, m] P_m(t), x = mid_p + half_p t."""

    def __init__(self, breaks, coeffs):
        self.breaks = breaks
        self.coeffs = coeffs
        self.mid = 0.5 * (breaks[1:] + breaks[:-1])
        self.half = 0.5 * (breaks[1:] - breaks[:-1])

    def __call__(self, x):
        x = np.asarray(x, dtype=float)
        flat = x.ravel()
        p = np.clip(np.searchsorted(self.breaks, flat, side="right") - 1, 0, self.mid.size - 1)
        t = (flat - self.mid[p]) / self.half[p]
        Pt = _legendre_table(t, self.coeffs.shape[1] - 1)
        val = np.einsum("mj,jm->j", Pt, self.coeffs[p])
        val = np.where((flat >= -1.0) & (flat <= 1.0), val, 0.0)
        return val.reshape(x.shape) if x.ndim else float(val[0])

    def antiderivative(self):
        """G(x) = int_{-1}^x f, as a piecewise series of one degree more."""
        c = self.coeffs
        npan, m1 = c.shape
        a = np.zeros((npan, m1 + 1))
        # int_{-1}^t P_0 = P_0 + P_1; int_{-1}^t P_m = (P_{m+1} - P_{m-1})/(2m+1)
        a[:, 0] += c[:, 0]
        a[:, 1] += c[:, 0]
        for m in range(1, m1):
            a[:, m + 1] += c[:, m] / (2 * m + 1)
            a[:, m - 1] -= c[:, m] / (2 * m + 1)
        a *= self.half[:, None]
        full = 2.0 * self.half * c[:, 0]                 # int over each panel
        a[:, 0] += np.concatenate([[0.0], np.cumsum(full)[:-1]])
        return _Piecewise(self.breaks, a)


# --- the solution object -----------------------------------------------------------

@dataclass(frozen=True)
class NormalSolution:
    """Steady moving-frame normal contact (paper 2.1-2.4, 4.1-4.2 with T = 0).

    Scalars (dimensionless, docs/model.md section 3): K, C (layer groups), W (load), D
    (contact half-length over R), D0 = sqrt(2W) (Hertz), D_over_D0, L (shift of the
    contact centre, in half-lengths, positive towards the leading edge), delta_max
    (max of v3/R over the contact; v3/R = D [K int_xi^1 P + (C/D) P]), xi_delta_max
    (where it is reached), M = D^2 int (xi + L) P dxi (rolling moment, free
    rolling) and mu_R = M/W (eq. 4.2). elastic: False for the rigid-body mode (2.5).
    Arrays: xi (N,) nodes in [-1, 1], P (N,) pressure P = 2p/(pi E*) there, F (N,)
    its derivative dP/dxi there. n: Gauss nodes per panel used.
    """

    K: float
    C: float
    W: float
    D: float
    L: float
    delta_max: float
    xi_delta_max: float
    M: float
    mu_R: float
    elastic: bool
    n: int
    xi: np.ndarray = field(repr=False)
    P: np.ndarray = field(repr=False)
    F: np.ndarray = field(repr=False)
    _F: object = field(repr=False, compare=False)      # callables: P', P, int_{-1}^xi P
    _P: object = field(repr=False, compare=False)
    _Pcum: object = field(repr=False, compare=False)

    @property
    def D0(self) -> float:
        """Hertz half-width over R at the same load, sqrt(2W)."""
        return math.sqrt(2.0 * self.W)

    @property
    def D_over_D0(self) -> float:
        return self.D / self.D0

    @property
    def x_trailing(self) -> float:
        """Trailing edge -a/R = D (L - 1) (material leaves the contact here)."""
        return self.D * (self.L - 1.0)

    @property
    def x_leading(self) -> float:
        """Leading edge b/R = D (L + 1) (material enters the contact here)."""
        return self.D * (self.L + 1.0)

    def pressure(self, xi):
        """P(xi) = 2p/(pi E*), vectorised over xi (any shape); 0 outside [-1, 1]."""
        return self._P(xi)

    def dpressure(self, xi):
        """dP/dxi, vectorised; 0 outside [-1, 1]."""
        return self._F(xi)

    def penetration(self, xi):
        """v3/R = D K int_xi^1 P ds + C P(xi): the layer's normal displacement.

        (The paper's Phi in eq. 2.4 as printed is -v3/(R D): a sign slip.)
        """
        xi = np.asarray(xi, dtype=float)
        total = float(self._Pcum(1.0))
        tail = total - self._Pcum(np.clip(xi, -1.0, 1.0))
        return self.D * self.K * tail + self.C * self._P(xi)


def _check_n(n):
    if isinstance(n, bool) or not isinstance(n, (int, np.integer)) or n < 4 or n > 40:
        raise ValueError(f"n = {n!r}: Gauss nodes per panel must be an integer in [4, 40]")
    return int(n)


def _base_matrix(ops: _Operators, K: float, elastic: bool) -> np.ndarray:
    """The part of the bordered system's matrix that does not depend on D: K volt
    (+ the log kernel when elastic) in the (N, N) block, zeros in the border."""
    N = ops.xi.size
    B = np.zeros((N + 1, N + 1))
    B[:N, :N] = K * ops.volt
    if elastic:
        B[:N, :N] += ops.logk
    return B


def _solve_fixed_D(ops: _Operators, K: float, C: float, D: float, elastic: bool,
                   with_derivative: bool = False, base: np.ndarray | None = None):
    """F (N,) and L for given D: the bordered Nystrom system (see module docstring).

    With ``with_derivative``, also dlnW/dlnD from one more solve with the same matrix:
    A(D) y = r(D) gives A y' = r' - A' y, with A' = (C/D^2) on the F diagonal and -1
    in the L column, r' = (xi, 0). One LU factorisation serves both solves (LAPACK
    getrf/getrs through scipy.linalg: numpy's solve factorised each time). base: `_base_matrix(ops, K, elastic)`, if built (Newton's
    iterations share it: building it is a fifth of a solve's time).
    """
    from scipy.linalg import lu_solve   # 0.1 s of imports: on first use
    from scipy.linalg.lapack import dgetrf

    N = ops.xi.size
    A = _base_matrix(ops, K, elastic) if base is None else base.copy()
    A[:N, :N][np.diag_indices(N)] -= C / D
    A[:N, N] = -D
    A[N, :N] = ops.wq
    A[N, N] = 0.0
    rhs = np.append(D * ops.xi, 0.0)
    # LAPACK's getrf itself: scipy's lu_factor warns (LinAlgWarning, a RuntimeWarning that
    # -W error turns into an exception no caller catches) where numpy's solve raised
    lu, piv, info = dgetrf(A, overwrite_a=True)
    if info != 0:  # info > 0: an exact zero pivot; as numpy.linalg.solve did
        raise np.linalg.LinAlgError(f"solve_normal: singular system at D = {D} (K = {K}, C = {C})")
    lu = (lu, piv)
    sol = lu_solve(lu, rhs, check_finite=False)
    F, L = sol[:N], float(sol[N])
    if not with_derivative:
        return F, L
    dr = np.append(ops.xi - (C / D**2) * F + L, 0.0)
    dF = lu_solve(lu, dr, check_finite=False)[:N]
    W = _load(ops, F, D)
    dW = W / D - D * float(ops.wq @ (ops.xi * dF))
    return F, L, D * dW / W


def _load(ops, F, D):
    """W = D int P dxi = -D int xi F dxi (eq. 2.3)."""
    return -D * float(ops.wq @ (ops.xi * F))


@on_one_blas_thread
def solve_normal(K, C, W=None, *, D=None, elastic: bool = True, n: int = DEFAULT_N,
                 rtol: float = 1e-12) -> NormalSolution:
    """Solve the steady normal problem for (K, C) and either the load W or the size D.

    Arguments:
        K: h pi E*/(2 V eta_n) >= 0 (layer viscosity group, eq. 2.1).
        C: h pi E*/(2 R lambda_n) >= 0 (layer compliance group, eq. 2.1).
        W: load 2w/(pi R E*) > 0; or, keyword-only,
        D: contact half-length (a+b)/(2R) > 0. Give exactly one of W, D.
        elastic: False drops the bodies' elasticity (the Cauchy term): paper eq. 2.5,
            needs C > 0.
        n: Gauss-Legendre nodes per panel, 4..40 (accuracy; DEFAULT_N meets 1e-6,
            see docs/steady.md). For C = 0 and K > K_CLOSED_FORM (elastic) the
            exact closed form is returned instead (`_no_spring`); n then only sets
            the nodes `xi` on which P and F are sampled.
        rtol: relative tolerance on W when D is found from W.

    Returns a `NormalSolution`. Raises ValueError for bad input (naming it).
    """
    K = check_number("K", K, "", low=0.0)
    C = check_number("C", C, "", low=0.0)
    if (W is None) == (D is None):
        raise ValueError("give exactly one of W (load) and D (contact size)")
    if not isinstance(elastic, (bool, np.bool_)):
        raise ValueError(f"elastic = {elastic!r}: must be True or False")
    if not elastic and C == 0.0:
        raise ValueError("C = 0: the rigid-body mode (elastic=False, eq. 2.5) needs "
                         "C in (0, inf)")
    n = _check_n(n)
    if D is not None:
        D = check_number("D", D, "", low=0.0, low_open=True)
    else:
        W = check_number("W", W, "", low=0.0, low_open=True)
    if elastic and C == 0.0 and K > K_CLOSED_FORM:
        return _no_spring(K, W, D, n)

    ops = _operators(n)
    if D is not None:
        F, L = _solve_fixed_D(ops, K, C, D, elastic)
        W = _load(ops, F, D)
    else:
        D, F, L = _find_D(ops, K, C, W, elastic, rtol)
    return _package(ops, K, C, W, D, F, L, elastic)


def _find_D(ops, K, C, W, elastic, rtol):
    """D with W(D) = W: Newton on ln W(ln D), the slope clipped to [1, 4]
    (W ~ D^2 for Hertz, D^3 for Winkler, so 2 <= dlnW/dlnD <= 3 in between)."""
    # first guess: the larger of Hertz and Winkler (rigid cylinder on the springs)
    guesses = [math.sqrt(2.0 * W)] if elastic else []
    if C > 0:
        guesses.append((1.5 * C * W) ** (1.0 / 3.0))
    if not elastic and K > 0:
        guesses.append(math.sqrt(K * W / 2.0))   # De -> 0 of eq. 2.5: W = 2 D^2/K
    x = math.log(max(guesses))
    best = (math.inf, None)
    prev = math.inf
    base = _base_matrix(ops, K, elastic)
    for _ in range(60):
        D = math.exp(x)
        F, L, slope = _solve_fixed_D(ops, K, C, D, elastic, with_derivative=True, base=base)
        w = _load(ops, F, D)
        if not (w > 0 and math.isfinite(slope)):
            raise SolveError(f"solve_normal: W(D) = {w} at D = {D} for K = {K}, C = {C}")
        f = math.log(w / W)
        if abs(f) < best[0]:
            best = (abs(f), (D, F, L))
        step = f / min(max(slope, 1.0), 4.0)
        if abs(f) < rtol or abs(step) < 1e-14:   # converged, or at round-off
            return D, F, L
        # stagnation at W(D)'s round-off (rigid mode: ~1e-9 relative): the best iterate
        if abs(f) < _W_NOISE and abs(f) > 0.5 * prev:
            return best[1]
        prev = abs(f)
        x -= step
    if best[0] < _W_NOISE:
        return best[1]
    raise SolveError(f"solve_normal: no convergence for K = {K}, C = {C}, W = {W}")


# W(D) is computed to about 1e-9 relative (rigid mode: 1e-9 to 5e-8 near De ~ 0.1);
# Newton stops there when it no longer gains (independent review: 16 of 441 rigid solves
# wandered at the round-off before this).
_W_NOISE = 1e-7


def _package(ops, K, C, W, D, F, L, elastic):
    n = ops.n
    npan = ops.breaks.size - 1
    Fc = (F.reshape(npan, n) @ ops.to_leg.T)
    Fp = _Piecewise(ops.breaks, Fc)
    Pp = Fp.antiderivative()
    Pcum = Pp.antiderivative()
    Pn = ops.volt @ F
    M = D**2 * float(ops.wq @ ((ops.xi + L) * Pn))      # eq. 4.1, T = 0, by parts
    sol = NormalSolution(K=K, C=C, W=W, D=D, L=L, delta_max=0.0, xi_delta_max=-1.0,
                         M=M, mu_R=M / W, elastic=bool(elastic), n=n,
                         xi=ops.xi, P=Pn, F=F, _F=Fp, _P=Pp, _Pcum=Pcum)
    dmax, xmax = _delta_max(sol)
    object.__setattr__(sol, "delta_max", dmax)
    object.__setattr__(sol, "xi_delta_max", xmax)
    return sol


def _delta_max(sol):
    """max over [-1, 1] of v3/R = D K int_xi^1 P + C P; stationary where C P' = K D P.

    The node values locate the maximum; on the panels next to it the stationary
    points are the roots of the local Legendre series C F - K D P.
    """
    grid = np.concatenate([[-1.0], sol.xi, [1.0]])
    g = sol.penetration(grid)
    i = int(np.argmax(g))
    best_x, best = float(grid[i]), float(g[i])
    if sol.C > 0:
        Fp, Pp = sol._F, sol._P
        npan = Fp.coeffs.shape[0]
        p0 = int(np.clip(np.searchsorted(Fp.breaks, grid[i], side="right") - 1, 0, npan - 1))
        cand = []
        for p in range(max(p0 - 1, 0), min(p0 + 2, npan)):
            c = -sol.K * sol.D * Pp.coeffs[p].copy()
            c[: Fp.coeffs.shape[1]] += sol.C * Fp.coeffs[p]
            r = np.polynomial.legendre.legroots(c) if np.any(c[1:]) else np.array([])
            r = r[np.isreal(r)].real
            r = r[(r >= -1.0) & (r <= 1.0)]
            cand.append(Fp.mid[p] + Fp.half[p] * r)
        cand = np.concatenate(cand) if cand else np.array([])
        if cand.size:
            gc = sol.penetration(cand)
            j = int(np.argmax(gc))
            if gc[j] > best:
                best_x, best = float(cand[j]), float(gc[j])
    return best, best_x


# --- C = 0: the exact solution (no layer spring) --------------------------------------

class _Closed:
    """P, P' and int_{-1}^xi P of P = c (1-xi)^a (1+xi)^(1-a), zero outside [-1, 1]."""

    def __init__(self, c, a, which):
        self.c, self.a, self.which = c, a, which

    def __call__(self, x):
        from scipy.special import betainc, beta

        x = np.asarray(x, dtype=float)
        c, a = self.c, self.a
        inside = (x >= -1.0) & (x <= 1.0)
        u = np.clip(x, -1.0, 1.0)
        with np.errstate(divide="ignore", invalid="ignore"):
            if self.which == "P":
                v = c * (1.0 - u) ** a * (1.0 + u) ** (1.0 - a)
            elif self.which == "F":
                v = c * (1.0 - u) ** (a - 1.0) * (1.0 + u) ** (-a) * (1.0 - 2.0 * a - u)
            else:   # int_{-1}^x P = 4 c B(2-a, 1+a) I_{(1+x)/2}(2-a, 1+a)
                v = 4.0 * c * beta(2.0 - a, 1.0 + a) * betainc(2.0 - a, 1.0 + a, (1.0 + u) / 2.0)
        if self.which == "Pcum":
            v = np.where(x > 1.0, v, np.where(inside, v, 0.0))
        else:
            v = np.where(inside, v, 0.0)
        return v if v.ndim else float(v)


def _no_spring(K, W, D, n):
    """Exact solution for C = 0, elastic bodies (docs/model.md 3 equation without the spring).

    K P + CPV int P(s)/(xi-s) ds = D (L + xi), bounded at both ends (Carleman):
    P = (D sin(pi a)/pi) (1-xi)^a (1+xi)^(1-a), cot(pi a) = K/pi, L = 1 - 2a
    (Plemelj on (z-1)^a (z+1)^(1-a) = z + 1 - 2a + O(1/z)), W = 2 a (1-a) D^2,
    M = K D int P^2 = K D c^2 8 Gamma(2a+1) Gamma(3-2a)/Gamma(4), Delta_max = K W at
    the trailing edge. Derivation in docs/steady.md section 1.
    """
    a = math.atan2(math.pi, K) / math.pi
    if D is None:
        D = math.sqrt(W / (2.0 * a * (1.0 - a)))
    else:
        W = 2.0 * a * (1.0 - a) * D**2
    c = D * math.sin(math.pi * a) / math.pi
    M = K * D * c**2 * 8.0 * math.gamma(2 * a + 1) * math.gamma(3 - 2 * a) / math.gamma(4)
    ops = _operators(n)
    Fc, Pc = _Closed(c, a, "F"), _Closed(c, a, "P")
    return NormalSolution(K=K, C=0.0, W=W, D=D, L=1.0 - 2.0 * a, delta_max=K * W,
                          xi_delta_max=-1.0, M=M, mu_R=M / W, elastic=True, n=n,
                          xi=ops.xi, P=Pc(ops.xi), F=Fc(ops.xi),
                          _F=Fc, _P=Pc, _Pcum=_Closed(c, a, "Pcum"))
