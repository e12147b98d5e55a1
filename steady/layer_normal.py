"""The steady normal problem for the general layer law (docs/layers.md section 4).

Generalises paper eq. 2.2 (`steady.normal`, the Maxwell layer) to a Prony series with
an equilibrium spring (docs/model.md section 1b). Frame and units as in
`steady.normal`: moving frame, rolling in +x, material enters at the leading edge
x = b (xi = 1) and leaves at x = -a (xi = -1); x/R = D (L + xi); P = 2p/(pi E*).

Equations (derived in docs/layers.md section 4). With u = v3/R the layer's
compression and theta = -du/dx_hat its compression rate along the contact
(x_hat = x/R), the bodies' elasticity gives (Johnson's half-plane, MODEL section 2)

    theta(xi) = D (L + xi) - int F(s) ln|xi - s| ds,          F = dP/dxi,  P = int_{-1}^xi F,

and the law in the moving frame (d/dt = -V d/dx; u = 0, S_i = 0 where material enters)

    u(xi)   = D int_xi^1 theta ds,
    S_i(xi) = e_i D int_xi^1 exp(-D (s - xi)/l_i) theta(s) ds,  l_i = V tau_i/R,
    P       = e_inf u + sum_i S_i.

Differentiating (dS_i/dxi = -e_i D theta + (D/l_i) S_i) and eliminating the slowest
branch * through P = e_inf u + sum S_i gives the collocation equation, for the
unknowns F (nodes) and L:

    -theta + (1/(e_g l_*)) [P - e_inf D int_xi^1 theta] + sum_{i != *} (e_i D/e_g)
        (1/l_i - 1/l_*) E_i theta - F/(e_g D) = 0,    int F = 0  (P(1) = 0),

e_g = e_inf + sum e_i the glassy modulus, E_i the exponential-kernel (right) Volterra
operator of branch i. For one Maxwell branch (e_inf = 0, e_1 = 1/C, l_1 = C/K) it is
exactly eq. 2.2 as `steady.normal` discretises it (K P - (C/D) F = theta); each further
branch adds one Volterra term with an exponential kernel; no branch gives the elastic
Winkler layer on the elastic bodies. The product integration of E_i on the graded
panels of `steady.normal` is exact for the panel interpolant up to a 48-point Gauss rule
on the exponential (graded to 20 l_i/D), so branches of any speed, far faster than the
passage included, are resolved.

The parallel dashpot (visc > 0, kappa = V visc/R) is solved in the integrated form
P = e_inf u + sum S_i + kappa theta at the nodes: with elastic bodies a dominant
(Carleman-type) equation whose bounded solution has P(+-1) = 0 with power-law edges,
(1 - xi)^a at the inlet and (1 + xi)^(1 - a) at the trailing edge, cot(pi a) =
1/(pi kappa) (the dashpot dominates at the inlet, where u = S_i = 0; for a pure dashpot
this is `steady.normal`'s C = 0 closed form with K = 1/kappa). For a weak dashpot
a ~ kappa: a near-jump to the rigid roll's inlet pressure that no polynomial follows.
So P = int_{-1}^xi F + c w, w = (1 - xi)^a (1 + xi)^(1 - a), with the edge amplitude c
one more unknown: the Cauchy transform of w is exact (the closed form), the extra
equation is theta(1) = 0 (P = u = S_i = 0 at the inlet), and the panel part F is then
regular enough for exponential convergence at every kappa (docs/layers.md section 4).
In the rigid mode the pressure jumps to kappa theta(1) at the inlet, the extra equation
there.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from .blas import on_one_blas_thread
from .normal import DEFAULT_N, _check_n, _operators, _Closed, _Piecewise, _legendre_table, _log_moments
from .params import ScaledProny, check_number

__all__ = ["LayerNormalSolution", "solve_layer_normal"]

_T, _GW = np.polynomial.legendre.leggauss(48)


def _incomplete_moments(t0, beta, nm):
    """G_m(t0) = int_{t0}^1 exp(-beta (t - t0)) P_m(t) dt, m < nm, for t0 (k,) in
    [-1, 1] and beta (p,) > 0: Gauss rules on [0, 20/beta] and [20/beta, 45/beta]
    clipped to the interval (the rest is below exp(-45)). Returns (p, k, nm)."""
    t0 = np.asarray(t0, float)[None, :]
    beta = np.asarray(beta, float)[:, None]
    span = 1.0 - t0
    c1 = np.minimum(span, 20.0 / beta)
    c2 = np.minimum(span, 45.0 / beta)
    out = 0.0
    for lo, hi in ((np.zeros_like(c1), c1), (c1, c2)):
        half = 0.5 * (hi - lo)
        y = (0.5 * (hi + lo))[..., None] + half[..., None] * _T                 # (p, k, q)
        Pm = _legendre_table(t0[..., None] + y, nm - 1)                          # (nm, p, k, q)
        wgt = half[..., None] * _GW * np.exp(-beta[..., None] * y)
        out = out + np.einsum("mpkq,pkq->pkm", Pm, wgt)
    return out


def _exp_volterra(ops, c):
    """Matrix E (N, N) and row e_left (N,) with (E theta)_k = int_{xi_k}^1
    exp(-c (s - xi_k)) theta(s) ds and e_left . theta the same at xi = -1, for theta
    given at the nodes (panel-wise Legendre interpolant). c = D/l > 0.

    On panel p (half-width h_p, t in [-1, 1]) with beta = c h_p:
    (E theta)(t_k) = h_p sum_m G_m(t_k) c_m + exp(-beta (1 - t_k)) (E theta)(right end),
    recursively from the leading edge, where E theta = 0."""
    n = ops.n
    br = ops.breaks
    npan = br.size - 1
    half = 0.5 * (br[1:] - br[:-1])
    t = np.append(np.polynomial.legendre.leggauss(n)[0], -1.0)
    N = ops.xi.size
    beta = c * half
    blk = half[:, None, None] * (_incomplete_moments(t, beta, n) @ ops.to_leg)   # (p, n+1, n)
    decay = np.exp(-beta[:, None] * (1.0 - t[None, :]))                          # (p, n+1)
    E = np.zeros((N, N))
    R = np.zeros(N)                    # (E theta) at the right end of the current panel
    for p in range(npan - 1, -1, -1):
        sl = slice(p * n, (p + 1) * n)
        rows = decay[p][:, None] * R[None, :]
        rows[:, sl] += blk[p]
        E[sl] = rows[:n]
        R = rows[n]
    return E, R


def _log_row_at_inlet(ops):
    """Row r (N,) with r . F = int F(s) ln(1 - s) ds for the panel interpolant of F.

    Per panel (x = mid + half t) as in `steady.normal._operators`:
    h [ln h sum gw f + sum_m I_m(tau) c_m], tau = (1 - mid)/half; on the last panel
    tau = 1 and I_0 = 2 ln 2 - 2, I_m = -2/(m (m + 1)) (m >= 1), exactly."""
    n, br = ops.n, ops.breaks
    mid = 0.5 * (br[1:] + br[:-1])
    half = 0.5 * (br[1:] - br[:-1])
    gw = np.polynomial.legendre.leggauss(n)[1]
    tau = (1.0 - mid) / half
    m = np.arange(n)
    I = np.empty((tau.size, n))
    I[-1] = np.where(m == 0, 2 * math.log(2.0) - 2.0, -2.0 / np.maximum(m * (m + 1), 1))
    I[:-1] = np.einsum("mq,pq->pm", _legendre_table(_T, n - 1) * _GW[None, :],
                       np.log(tau[:-1, None] - _T[None, :]))
    near = tau[:-1] <= 1.5
    if np.any(near):
        I[:-1][near] = _log_moments(tau[:-1][near], n - 1).T
    row = half[:, None] * (I @ ops.to_leg + np.log(half)[:, None] * gw[None, :])
    return row.ravel()


def _inlet_exponent(kappa):
    """a with cot(pi a) = 1/(pi kappa): the exponent of P ~ (1 - xi)^a at the inlet and
    (1 + xi)^(1 - a) at the trailing edge when the parallel dashpot dominates there
    (Carleman; steady.normal's C = 0 solution with K = 1/kappa)."""
    return math.atan(math.pi * kappa) / math.pi


class _Sum:
    """f(x) + g(x) for two vectorised callables."""

    def __init__(self, f, g):
        self.f, self.g = f, g

    def __call__(self, x):
        return self.f(x) + self.g(x)


@dataclass(frozen=True)
class LayerNormalSolution:
    """Steady normal contact on a layer of the general law (docs/layers.md section 4).

    Scalars (dimensionless, docs/model.md section 3): W, D, L, delta_max (max of
    v3/R over the contact), xi_delta_max, M = D^2 int (xi + L) P dxi (free rolling),
    mu_R = M/W; law (`ScaledProny`), V_over_R_per_s [1/s]; elastic; n.
    Arrays on the nodes xi (N,): P, F = dP/dxi, theta = -du/dx_hat, u = v3/R,
    S (n_branches, N) branch stresses. dissipation: dict(contact, wake, total) in the
    units of M (docs/layers.md section 5: M V/R = dissipated power, scaled).
    """

    law: ScaledProny
    V_over_R_per_s: float
    W: float
    D: float
    L: float
    delta_max: float
    xi_delta_max: float
    M: float
    mu_R: float
    elastic: bool
    n: int
    dissipation: dict
    xi: np.ndarray = field(repr=False)
    wq: np.ndarray = field(repr=False)
    P: np.ndarray = field(repr=False)
    F: np.ndarray = field(repr=False)
    theta: np.ndarray = field(repr=False)
    u: np.ndarray = field(repr=False)
    S: np.ndarray = field(repr=False)
    _P: object = field(repr=False, compare=False)
    _F: object = field(repr=False, compare=False)

    @property
    def D0(self) -> float:
        return math.sqrt(2.0 * self.W)

    @property
    def D_over_D0(self) -> float:
        return self.D / self.D0

    @property
    def x_trailing(self) -> float:
        return self.D * (self.L - 1.0)

    @property
    def x_leading(self) -> float:
        return self.D * (self.L + 1.0)

    def pressure(self, xi):
        """P(xi), vectorised; 0 outside [-1, 1]."""
        return self._P(xi)

    def dpressure(self, xi):
        """dP/dxi, vectorised; 0 outside [-1, 1] (so that `steady.shear.solve_shear`
        takes this solution as its pressure profile)."""
        return self._F(xi)


def _branches(law, vr):
    e_inf = float(law.e_inf)
    e = np.asarray(law.e, float)
    l = vr * np.asarray(law.tau, float)
    return e_inf, e, l, vr * float(law.visc)


def _system(ops, law, vr, D, elastic):
    """Assemble and solve for fixed D. Returns F, L, theta (at the nodes), Es, Vr and
    edge = (c, a) or None: with a parallel dashpot and elastic bodies the pressure is
    P = int_{-1}^xi F + c w(xi), w = (1 - xi)^a (1 + xi)^(1 - a) (F the panel part)."""
    e_inf, e, l, kappa = _branches(law, vr)
    N = ops.xi.size
    Tm = -ops.logk if elastic else np.zeros((N, N))     # theta = Tm F + D (L + xi)
    Vr = ops.wq[None, :] - ops.volt                     # int_xi^1
    Es = [_exp_volterra(ops, D / li) for li in l]
    one = np.ones(N)
    edge = None
    if kappa > 0:
        # integrated form P = e_inf u + sum S_i + kappa theta, collocated: P - Q theta = 0
        Q = e_inf * D * Vr + kappa * np.eye(N)
        for ei, (Ei, _) in zip(e, Es):
            Q = Q + ei * D * Ei
        m = N + 2 if elastic else N + 1
        A = np.zeros((m, m))
        rhs = np.zeros(m)
        A[:N, :N] = ops.volt - Q @ Tm
        A[:N, N] = -D * (Q @ one)
        rhs[:N] = D * (Q @ ops.xi)
        A[N, :N] = ops.wq
        if elastic:
            # Carleman-type (kappa theta holds the Cauchy term of P): the inlet is a
            # near-jump P ~ (1 - xi)^a, a ~ kappa (docs/layers.md section 4), which
            # polynomials cannot follow; it is carried by the edge function c w, whose
            # Cauchy transform is exact: CPV int w/(xi - s) ds = (pi/sin(pi a))
            # (xi + 1 - 2a) - pi cot(pi a) w. theta gets -c of it; the extra equation is
            # theta(1) = 0 (u = S_i = 0 and P = 0 at the inlet), scaled by kappa.
            a = _inlet_exponent(kappa)
            pk = math.pi * kappa
            s = math.sqrt(1.0 + pk**2)                       # kappa pi/sin(pi a)
            xp = 1.0 + ops.xi
            lr = np.log((1.0 - ops.xi) / xp)
            w = xp * np.exp(a * lr)
            # Hw = (s (xi + 1 - 2a) - w)/kappa without cancellation as kappa -> 0
            # (w = (1 + xi) r^a, r = (1 - xi)/(1 + xi); every term below is O(a))
            Hw = ((pk**2 / (s + 1.0)) * xp - 2.0 * a * s - xp * np.expm1(a * lr)) / kappa
            A[:N, N + 1] = w + Q @ Hw
            A[N + 1, :N] = -kappa * _log_row_at_inlet(ops)
            A[N + 1, N] = kappa * D
            A[N + 1, N + 1] = -s * (2.0 - 2.0 * a)
            rhs[N + 1] = -kappa * D
        else:
            # rigid: P(1) = int F = kappa theta(1) = kappa D (L + 1), the inlet jump
            A[N, N] = -kappa * D
            rhs[N] = kappa * D
    else:
        A = np.zeros((N + 1, N + 1))
        rhs = np.zeros(N + 1)
        eg = e_inf + e.sum()
        Q = -np.eye(N)
        a1 = 0.0
        if e.size:
            k = int(np.argmax(l))                        # the slowest branch is eliminated
            a1 = 1.0 / (eg * l[k])
            Q = Q - a1 * e_inf * D * Vr
            for i, (Ei, _) in enumerate(Es):
                if i != k:
                    Q = Q + (e[i] * D / eg) * (1.0 / l[i] - 1.0 / l[k]) * Ei
        A[:N, :N] = Q @ Tm + a1 * ops.volt
        A[:N, :N][np.diag_indices(N)] -= 1.0 / (eg * D)
        A[:N, N] = D * (Q @ one)
        rhs[:N] = -D * (Q @ ops.xi)
        A[N, :N] = ops.wq
    sol = np.linalg.solve(A, rhs)
    F, L = sol[:N], float(sol[N])
    theta = Tm @ F + D * (L + ops.xi)
    if A.shape[0] == N + 2:
        edge = (float(sol[N + 1]), a)
        theta = theta - edge[0] * Hw
    return F, L, theta, Es, Vr, edge


def _edge_integrals(edge):
    """(int w, int xi w) over [-1, 1] times c, exactly (beta functions); 0 without edge."""
    if edge is None:
        return 0.0, 0.0
    from scipy.special import beta

    c, a = edge
    i0 = 4.0 * beta(a + 1.0, 2.0 - a)
    return c * i0, c * (8.0 * beta(a + 1.0, 3.0 - a) - i0)


@on_one_blas_thread
def solve_layer_normal(law: ScaledProny, V_over_R_per_s: float, W: float | None = None, *,
                       D: float | None = None, elastic: bool = True, n: int = DEFAULT_N,
                       rtol: float = 1e-12) -> LayerNormalSolution:
    """Solve the steady normal problem on a layer of the general law.

    law: the normal law in scaled units (`Problem.scaled_layer()[0]`); V_over_R_per_s:
    V/R > 0 [1/s]; W (scaled load > 0) or, keyword-only, D ((a+b)/(2R) > 0);
    elastic: False drops the bodies' elasticity (rigid cylinder on the Winkler layer:
    `steady.reference.rigid_winkler` in closed form); n: Gauss nodes per panel (4..40).
    """
    if not isinstance(law, ScaledProny):
        raise ValueError(f"law = {law!r}: must be a steady.params.ScaledProny")
    vr = check_number("V_over_R_per_s", V_over_R_per_s, "1/s", low=0.0, low_open=True)
    if not isinstance(elastic, (bool, np.bool_)):
        raise ValueError(f"elastic = {elastic!r}: must be True or False")
    if law.e_inf == 0 and not law.e and law.visc == 0:
        raise ValueError("law: no stiffness (e_inf = 0, no branches, visc = 0)")
    n = _check_n(n)
    if (W is None) == (D is None):
        raise ValueError("give exactly one of W (load) and D (contact size)")
    ops = _operators(n)

    def at(Dv):
        F, L, theta, Es, Vr, edge = _system(ops, law, vr, Dv, elastic)
        return F, L, theta, Es, Vr, edge, Dv * (float(ops.wq @ (ops.volt @ F)) + _edge_integrals(edge)[0])

    if D is not None:
        D = check_number("D", D, "", low=0.0, low_open=True)
        out = at(D)
    else:
        W = check_number("W", W, "", low=0.0, low_open=True)
        from .reference import rigid_winkler

        guess = rigid_winkler(law, vr, W=W).D
        if elastic:
            guess = max(guess, math.sqrt(2.0 * W))
        D = _find_D(lambda Dv: at(Dv)[6], W, guess, rtol)
        out = at(D)
    F, L, theta, Es, Vr, edge, Wv = out
    return _package(ops, law, vr, Wv, D, F, L, theta, Es, Vr, edge, elastic)


def _find_D(load, W, guess, rtol):
    """D with load(D) = W: secant steps on ln W(ln D) from the guess, slope first 2.5
    (W ~ D^2 for Hertz, D^3 for Winkler), kept in [1, 4]; brentq on a bracket if the
    secant does not converge in 30 steps."""
    from scipy.optimize import brentq

    x0 = math.log(guess)
    f0 = math.log(load(guess) / W)
    x1 = x0 - f0 / 2.5
    for _ in range(30):
        f1 = math.log(load(math.exp(x1)) / W)
        if abs(f1) < rtol:
            return math.exp(x1)
        slope = (f1 - f0) / (x1 - x0) if x1 != x0 else 2.5
        slope = min(max(slope, 1.0), 4.0)
        x0, f0, x1 = x1, f1, x1 - f1 / slope
    f = lambda x: math.log(load(math.exp(x)) / W)
    lo, hi = x1 - 1.0, x1 + 1.0
    while f(lo) > 0:
        lo -= 1.0
    while f(hi) < 0:
        hi += 1.0
    return math.exp(brentq(f, lo, hi, xtol=1e-14, rtol=1e-15, maxiter=100))


def _package(ops, law, vr, W, D, F, L, theta, Es, Vr, edge, elastic):
    from .reference import wake_dissipation

    e_inf, e, l, kappa = _branches(law, vr)
    n = ops.n
    npan = ops.breaks.size - 1
    P = ops.volt @ F
    M = D**2 * float(ops.wq @ ((ops.xi + L) * P))
    if edge is not None:       # the edge function, integrated exactly
        i0, i1 = _edge_integrals(edge)
        P = P + edge[0] * (1.0 - ops.xi) ** edge[1] * (1.0 + ops.xi) ** (1.0 - edge[1])
        M += D**2 * (i1 + L * i0)
    u = D * (Vr @ theta)
    S = np.array([ei * D * (Ei @ theta) for ei, (Ei, _) in zip(e, Es)]).reshape(e.size, ops.xi.size)
    S_exit = np.array([ei * D * float(el @ theta) for ei, (_, el) in zip(e, Es)])
    u_exit = D * float(ops.wq @ theta)
    contact = sum(D * float(ops.wq @ S[i] ** 2) / (e[i] * l[i]) for i in range(e.size))
    contact += kappa * D * float(ops.wq @ theta**2)
    pscale = float(np.max(np.abs(P))) if P.size else 1.0
    wake = wake_dissipation(law, vr, u_exit, S_exit, stress_scale=pscale) if (e.size or kappa) else 0.0
    Fc = F.reshape(npan, n) @ ops.to_leg.T
    Fp = _Piecewise(ops.breaks, Fc)
    Pp = Fp.antiderivative()
    if edge is not None:
        Fp, Pp = _Sum(Fp, _Closed(*edge, "F")), _Sum(Pp, _Closed(*edge, "P"))
    # Delta_max: u is stationary where theta = 0; nodes, then roots of theta's panel series
    th = _Piecewise(ops.breaks, theta.reshape(npan, n) @ ops.to_leg.T)
    Th = th.antiderivative()
    uf = lambda x: D * (float(Th(1.0)) - Th(np.asarray(x, float)))
    grid = np.concatenate([[-1.0], ops.xi, [1.0]])
    g = uf(grid)
    i = int(np.argmax(g))
    best_x, best = float(grid[i]), float(g[i])
    p0 = int(np.clip(np.searchsorted(ops.breaks, best_x, side="right") - 1, 0, npan - 1))
    for p in range(max(p0 - 1, 0), min(p0 + 2, npan)):
        r = np.polynomial.legendre.legroots(th.coeffs[p]) if np.any(th.coeffs[p][1:]) else []
        r = np.asarray(r)
        r = r[np.isreal(r)].real if r.size else r
        r = r[(r >= -1) & (r <= 1)] if r.size else r
        for x in th.mid[p] + th.half[p] * r:
            v = float(uf(x))
            if v > best:
                best_x, best = float(x), v
    return LayerNormalSolution(
        law=law, V_over_R_per_s=vr, W=W, D=D, L=L, delta_max=best, xi_delta_max=best_x,
        M=M, mu_R=M / W, elastic=bool(elastic), n=n,
        dissipation=dict(contact=contact, wake=wake, total=contact + wake),
        xi=ops.xi, wq=ops.wq, P=P, F=F if edge is None else F + _Closed(*edge, "F")(ops.xi), theta=theta, u=u, S=S, _P=Pp, _F=Fp)
