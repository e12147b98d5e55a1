"""A plain-numpy transcription of `transient.core.stepper.step`, decoupled mode (for benchmarks only).

Same algorithm, same operators, same stopping rule (tolerance and iteration cap) as
`transient.core.contact.solve_normal_lcp` / `solve_tangential_box`, `transient.core.layer.LayerLaw`
and `transient.core.stepper.step`: fixed (base) frame, scaled units of `transient.core.kernels`
(lengths over R, P = 2p/(pi E*), q = 2 tau/(pi E*)), time in seconds. The physics
and its equation references live in those modules' docstrings (docs/model.md sections
1b, 4, 5b, 5.7); this file repeats the arithmetic line by line, with Python loops in
place of `lax.while_loop`, so that `benchmarks/bench_transient.py` can time it against
the JAX step and check that both give the same pressure. tests/test_numpy_step.py
checks it against the JAX step, state, diagnostics and energy, step by step.

The layer is the general Prony law per direction (`NumpyLaw`, from `Model.normal` and
`Model.shear`, any number of branches): every grid cell's branches are advanced each
step, with p = 0 outside the active window.

The state is the same `transient.core.stepper.State` with numpy arrays; `step` returns
(state, timings) where timings = dict(normal=s, tangential=s, total=s) [s] measured
with `time.perf_counter`, for the per-part breakdown.
"""

from __future__ import annotations

import time
from types import SimpleNamespace

import numpy as np

from transient.core.kernels import beta_operator
from transient.core.stepper import Diagnostics, State

__all__ = ["NumpyLaw", "numpy_model", "to_numpy_state", "solve_normal_lcp", "solve_tangential_box", "step"]

# Gauss-Legendre nodes and weights on [0, 1] (4 points), as transient.core.layer
_GL_X = 0.5 * (1 + np.array([-0.8611363115940526, -0.3399810435848563,
                             0.3399810435848563, 0.8611363115940526]))
_GL_W = 0.5 * np.array([0.3478548451374538, 0.6521451548625461,
                        0.6521451548625461, 0.3478548451374538])


class NumpyLaw:
    """`transient.core.layer.LayerLaw` in numpy (one direction of the layer, scaled units):
    e_inf [-], visc [s] floats; e, tau (nb,) [s]; rule one of transient.core.layer.RULES.
    Methods act elementwise on cells: S (nb, n), eps (n,), P (n,)."""

    def __init__(self, law):
        self.e_inf = float(law.e_inf)
        self.e = np.asarray(law.e, dtype=np.float64)
        self.tau = np.asarray(law.tau, dtype=np.float64)
        self.visc = float(law.visc)
        self.rule = law.rule

    def weights(self, dt):
        """(a, g) (nb,) of S^{n+1} = a S^n + e g (eps^{n+1} - eps^n)."""
        x = dt / self.tau
        if self.rule == "exponential":
            a = np.exp(-x)
            g = np.where(x > 1e-12, -np.expm1(-x) / np.where(x > 1e-12, x, 1.0), 1.0 - 0.5 * x)
        else:
            th = 0.5 if self.rule == "trapezoidal" else 1.0
            a = (1 - (1 - th) * x) / (1 + th * x)
            g = 1.0 / (1 + th * x)
        return a, g

    def step_modulus(self, dt):
        """E_step = e_inf + sum e g + visc/dt."""
        _, g = self.weights(dt)
        return self.e_inf + float(np.sum(self.e * g)) + self.visc / dt

    def compliance(self, dt):
        """c = 1/E_step (0 without a layer)."""
        E = self.step_modulus(dt)
        return 1.0 / E if E > 0 else 0.0

    def offset(self, dt, S, eps):
        """z^n (n,) of eps^{n+1} = c P^{n+1} + z^n."""
        a, g = self.weights(dt)
        H = np.sum(a[:, None] * S, axis=0) - float(np.sum(self.e * g)) * eps - self.visc / dt * eps
        return -self.compliance(dt) * H

    def advance(self, dt, S, eps, P1):
        """(S^{n+1}, eps^{n+1}) of every cell under the new stress P1."""
        a, g = self.weights(dt)
        eps1 = self.compliance(dt) * P1 + self.offset(dt, S, eps)
        S1 = a[:, None] * S + (self.e * g)[:, None] * (eps1 - eps)[None, :]
        return S1, eps1

    def instantaneous_compliance(self):
        """1/(e_inf + sum e) (0 with a parallel dashpot or without a layer)."""
        E = self.e_inf + float(np.sum(self.e))
        return 1.0 / E if (E > 0 and self.visc == 0) else 0.0

    def stored(self, S, eps):
        """Stored energy density (n,): e_inf eps^2/2 + sum S^2/(2 e)."""
        live = self.e > 0
        inv = np.where(live, 1.0 / np.where(live, self.e, 1.0), 0.0)
        return 0.5 * self.e_inf * eps**2 + 0.5 * np.sum(inv[:, None] * S**2, axis=0)

    def dissipation(self, dt, S0, eps0, S1, eps1):
        """Energy dissipated over the step per cell (n,): the branches' (exponential rule:
        the sum of squares c (d + b S_inf)^2 + k S_inf^2 per branch, d = S0 - S_inf, its
        coefficients in closed form when dt/tau > 1/2 and by 4-point Gauss-Legendre
        otherwise, as `LayerLaw._dissipation_coefficients`; the theta rules' booked
        S_bar dz) plus visc r^2 dt."""
        r = (eps1 - eps0) / dt
        live = self.e > 0
        if self.rule == "exponential":
            tau = self.tau
            x = dt / tau
            a = np.exp(-x)
            A = np.exp(-_GL_X[:, None] * x[None, :])
            W = _GL_W[:, None]
            m1, m2 = np.sum(W * A, axis=0), np.sum(W * A * A, axis=0)
            var = np.sum(W * (A - m1) ** 2, axis=0)
            fast = x > 0.5
            inv_et = np.where(live, 1.0 / np.where(live, self.e * tau, 1.0), 0.0)
            c = (np.where(fast, tau * 0.5 * (1 - a * a), dt * m2) * inv_et)[:, None]
            b = np.where(fast, 2.0 / (1 + a), m1 / m2)[:, None]
            k = (np.where(fast, tau * (x - 2 * np.tanh(0.5 * x)), dt * var / m2) * inv_et)[:, None]
            Sinf = self.e[:, None] * tau[:, None] * r[None, :]
            D = np.sum(c * (S0 - Sinf + b * Sinf) ** 2 + k * Sinf * Sinf, axis=0)
        else:
            lv = live[:, None]
            et = np.where(lv, (self.e * self.tau)[:, None], 1.0)
            th = 0.5 if self.rule == "trapezoidal" else 1.0
            dz = dt * (th * S1 + (1 - th) * S0) / et
            D = np.sum(np.where(lv, 0.5 * (S0 + S1) * dz, 0.0), axis=0)
        return D + self.visc * r * r * dt


def numpy_model(model) -> SimpleNamespace:
    """The fields of a `transient.model.Model` as numpy arrays / Python scalars; the
    layer laws as `NumpyLaw`. Decoupled mode only (ValueError for a coupled model)."""
    if model.coupled:
        raise ValueError("numpy_step: numerics.coupling = 'coupled' is not transcribed (decoupled only)")
    names = ("G", "t_tab", "W_tab", "V_tab", "Tc_tab")
    scal = ("dx", "x0", "beta", "mu")
    static = ("n_grid", "n_win", "force_control", "tol", "max_iter")
    d = {k: np.asarray(getattr(model, k), dtype=np.float64) for k in names}
    d.update({k: float(getattr(model, k)) for k in scal})
    d.update({k: getattr(model, k) for k in static})
    d["G_scale"], d["G_shift"] = model.G_scale, model.G_shift
    d.update(normal=NumpyLaw(model.normal), shear=NumpyLaw(model.shear))
    return SimpleNamespace(**d)


def to_numpy_state(y: State) -> State:
    """A `State` with every leaf as a numpy array (0-d for scalars; float64, the
    diagnostics' integer fields int32 as in the JAX state)."""
    return State(*(Diagnostics(*(np.array(d) for d in v)) if isinstance(v, Diagnostics)
                   else np.array(v, dtype=np.float64) for v in y))


def _masked_mean(x, mask):
    m = np.count_nonzero(mask)
    return float(np.sum(x[mask]) / m) if m > 0 else 0.0


_ROUNDOFF_EPS = 64.0


def _roundoff(Ax, b, mask):
    """As `transient.core.contact._roundoff`: the round-off level of A x + b on mask."""
    size = float(np.max(np.where(mask, np.abs(Ax) + np.abs(b), 0.0))) if mask.any() else 0.0
    return _ROUNDOFF_EPS * np.finfo(np.float64).eps * size


def solve_normal_lcp(matvec, diag, h, W, dx, P0, tol, max_iter):
    """Polonsky-Keer CG, as `transient.core.contact.solve_normal_lcp` (the round-off
    floor, the breakdown and the one-product step included).
    Returns (P (n,), gamma, iterations, error, A P (n,))."""
    n = h.shape[0]
    Wpos = max(W, 0.0)
    if Wpos <= 0:
        return np.zeros(n), 0.0, 0, 0.0, np.zeros(n)
    P = np.maximum(P0, 0.0)
    s0 = dx * P.sum()
    if s0 > 0:
        P = P * (Wpos / s0)
    else:
        P = np.zeros(n)
        P[np.argmin(h)] = Wpos / dx
    AP = matvec(P)
    t = np.zeros(n)
    G_old, delta, it, err = 1.0, 0.0, 0, np.inf
    while err > tol and it < max_iter:
        S = P > 0
        g = AP + h
        g = g - _masked_mean(g, S)
        Gn = float(np.sum(g[S] ** 2))
        floor = Gn <= np.count_nonzero(S) * _roundoff(AP, h, S) ** 2
        t = np.where(S, g + delta * (Gn / (G_old if G_old > 0 else 1.0)) * t, 0.0)
        At = matvec(t)
        rt = At - _masked_mean(At, S)
        den = float(np.sum(rt[S] * t[S]))
        broke = not (den > 0) and not floor
        alpha = float(np.sum(g[S] * t[S])) / den if (den > 0 and not floor) else 0.0
        Pc = np.where(S, P - alpha * t, 0.0)
        Pn = np.maximum(Pc, 0.0)
        collapsed = not bool(np.any(Pn > 0)) and not floor  # the Jacobi-scaled steepest step
        if collapsed:
            Pn = np.maximum(np.where(S, P - g / diag, 0.0), 0.0)
        overlap = (Pn == 0.0) & (g < 0.0)
        any_ol = bool(overlap.any())
        stp = alpha if alpha > 0 else 1.0 / diag
        Pn[overlap] -= stp * g[overlap]
        s = dx * Pn.sum()
        scale = Wpos / (s if s > 0 else 1.0)
        Pn *= scale
        plain = not (collapsed or any_ol or bool(np.any(Pc < 0.0)))
        APn = scale * (AP - alpha * At) if plain else matvec(Pn)
        err = dx * np.sum(np.abs(Pn - P)) / Wpos
        if broke:
            err = np.inf
        P, AP, G_old, it = Pn, APn, Gn, it + 1
        delta = 1.0 if (plain and not broke) else 0.0
    S = P > 0   # A P as carried (as the JAX solver: no product more)
    gamma = _masked_mean(AP + h, S)
    return P, gamma, it, err, AP


def solve_tangential_box(matvec, diag, r, bound, dx, q0, c, T, c0, tol, max_iter):
    """Projected CG for the Coulomb box, as `transient.core.contact.solve_tangential_box`
    (c given: creepage control; T given (c None): force control; the round-off floor,
    the breakdown and the one-product step included).
    Returns (q (n,), c, iterations, error)."""
    force = T is not None
    n = r.shape[0]
    lo, hi = -bound, bound
    scale = max(dx * bound.sum(), 1e-300)
    eps = np.finfo(np.float64).eps

    def restore_force(q, free):
        e = (T / dx - q.sum()) / max(np.count_nonzero(free), 1)
        return np.clip(np.where(free, q + e, q), lo, hi)

    q = np.clip(q0, lo, hi)
    if force:  # on the warm start's free cells (as transient.core.contact)
        interior = (q > lo) & (q < hi)
        q = restore_force(q, interior if interior.any() else bound > 0)

    def grad(Aq, free, c_prev):
        g = Aq - r
        cc = (_masked_mean(g, free) if free.any() else c_prev) if force else c
        return g - cc, cc

    Aq = matvec(q)
    t = np.zeros(n)
    G_old, delta, it, err = 1.0, 0.0, 0, np.inf
    cc = c0 if force else c
    while err > tol and it < max_iter:
        free = (q > lo) & (q < hi)
        g, cc = grad(Aq, free, cc)
        Gn = float(np.sum(g[free] ** 2))
        floor = Gn <= np.count_nonzero(free) * _roundoff(Aq, np.abs(r) + np.abs(cc), free) ** 2
        t = np.where(free, g + delta * (Gn / (G_old if G_old > 0 else 1.0)) * t, 0.0)
        if force:
            t = np.where(free, t - _masked_mean(t, free), 0.0)
        At = matvec(t)
        rt = At - _masked_mean(At, free) if force else At
        den = float(np.sum(rt[free] * t[free]))
        broke = not (den > 0) and not floor and bool(free.any())
        alpha = float(np.sum(g[free] * t[free])) / den if (den > 0 and not floor) else 0.0
        qc = np.where(free, q - alpha * t, q)
        qn = np.clip(qc, lo, hi)
        release = (((q >= hi) & (g > 0)) | ((q <= lo) & (g < 0))) & (bound > 0)
        any_rel = bool(release.any())
        stp = alpha if alpha > 0 else 1.0 / diag
        qn = np.where(release, np.clip(q - stp * g, lo, hi), qn)
        plain = not any_rel and bool(np.all(qn == qc))
        if force:
            qr = restore_force(qn, (qn > lo) & (qn < hi))
            plain = plain and (np.max(np.abs(qr - qn)) <= _ROUNDOFF_EPS * eps
                               * max(float(np.max(np.abs(qn))), 1e-300))
            qn = qr
        Aqn = Aq - alpha * At if plain else matvec(qn)
        err = dx * np.sum(np.abs(qn - q)) / scale
        if broke:
            err = np.inf
        q, Aq, G_old, it = qn, Aqn, Gn, it + 1
        delta = 1.0 if (plain and not broke) else 0.0
    free = (q > lo) & (q < hi)
    _, cc = grad(Aq, free, cc)   # A q as carried (as the JAX solver)
    return q, cc, it, err, Aq


def _edge(v, idx, direction):
    """As `transient.core.stepper._edge` (sub-cell zero, in cells beyond idx)."""
    n = v.shape[0]
    v0 = v[idx]
    v1 = v[min(max(idx - direction, 0), n - 1)]
    v2 = v[min(max(idx - 2 * direction, 0), n - 1)]
    c = 0.5 * (v0 - 2 * v1 + v2)
    b = v0 - v1 + c
    sq = np.sqrt(max(b * b - 4 * c * v0, 0.0))
    roots = [] if abs(c) <= 1e-300 else [u for u in ((-b - sq) / (2 * c), (-b + sq) / (2 * c)) if u >= 0]
    u = min(roots) if roots else 1e9
    if u > 1.0:
        u = v0 / (v1 - v0) if v1 > v0 else 0.5
    return min(max(u, 0.0), 1.0)


_JUMP_RATIO = 2.0 ** -0.5  # as transient.core.stepper._JUMP_RATIO


def _edge_shape(v0, v1, L):
    """As `transient.core.stepper._edge_shape`: (u, B) of the edge law through v0, v1."""
    r = min(max(v0 / (v1 if v1 > 0 else 1.0), 0.0), 1.0 - 1e-12)
    l = np.sqrt(L)
    root = np.sqrt(L + (1 + r) / (1 - r))
    b = (r * l + root) / (1 + r)
    b_minus_l = 1.0 / ((1 - r) * (root + l))
    return b_minus_l * (b + l) - 1.0, 2.0 * l * v1 / b_minus_l


def _interval(mask, value, xw, dx, ell):
    """As `transient.core.stepper._interval`: sub-cell edges of the longest run of mask,
    from the edge law with the boundary-layer length ell [scaled x]."""
    m = np.concatenate([[0], mask.astype(np.int8), [0]])
    dm = np.diff(m)
    starts, ends = np.flatnonzero(dm == 1), np.flatnonzero(dm == -1) - 1
    if starts.size == 0:
        return 0.0, 0.0, 0
    k = int(np.argmax(ends - starts))
    il, ir = int(starts[k]), int(ends[k])
    v = np.where(mask, value, 0.0)
    n, L = v.shape[0], ell / dx

    def side(i, direction):
        v0, v1 = v[i], v[min(max(i - direction, 0), n - 1)]
        _, B = _edge_shape(v0, v1, L)
        return 0.5 if v0 > _JUMP_RATIO * v1 else _edge(v * v + B * v, i, direction)

    return xw[il] - dx * side(il, -1), xw[ir] + dx * side(ir, 1), ir - il + 1


def _table(t, tt, vv):
    """As `transient.core.stepper._controls`: piecewise-linear table, constant outside."""
    i = min(max(int(np.sum(t >= tt)) - 1, 0), tt.shape[0] - 2)
    w = min(max((t - tt[i]) / (tt[i + 1] - tt[i]), 0.0), 1.0)
    return float(vv[i] + w * (vv[i + 1] - vv[i]))


def _shift(a, s):
    """As `transient.core.stepper._shift`: a moved by s cells, linear between cells,
    values below 1e-8 of the largest dropped."""
    k = int(np.floor(s))
    f = s - k
    out = (1 - f) * np.roll(a, k) + f * np.roll(a, k + 1)
    return np.where(np.abs(out) > 1e-8 * np.max(np.abs(out)), out, 0.0)


def step(m: SimpleNamespace, t0: float, t1: float, y: State):
    """Advance a numpy `State` from t0 to t1 [s]: `transient.core.stepper.step` (decoupled)
    in numpy. Returns (State, timings dict [s])."""
    tic = time.perf_counter()
    dt = t1 - t0
    n, dx, G = m.n_win, m.dx, m.G
    if m.G_scale is not None or m.G_shift is not None:
        raise ValueError("numpy_step: a batch lane's kernel (G_scale, G_shift) is not transcribed")
    ln, ls = m.normal, m.shear
    interp = lambda tab, t: _table(t, m.t_tab, tab)
    # place_window
    V0, V1 = interp(m.V_tab, t0), interp(m.V_tab, t1)
    W0, W1 = interp(m.W_tab, t0), interp(m.W_tab, t1)
    xc = float(y.xc)
    xc1 = xc + 0.5 * dt * (V0 + V1)
    mid = 0.5 * (y.diag.contact_left + y.diag.contact_right)
    i0 = int(np.round((xc1 + mid - m.x0) / dx)) - n // 2
    i0c = min(max(i0, 0), m.n_grid - n)
    xw = m.x0 + dx * (i0c + np.arange(n))
    sl_ = slice(i0c, i0c + n)
    P0, q0, en0, et0 = y.P[sl_], y.q[sl_], y.en[sl_], y.et[sl_]
    shift = lambda a: _shift(a, (xc1 - xc) / dx)
    c_prev = float(y.diag.c)

    # normal_solve: gap = f + G P + c_n P + z_n - gamma
    cn = ln.compliance(dt)
    h = 0.5 * (xw - xc1) ** 2 + ln.offset(dt, y.Sn[:, sl_], en0)
    An = lambda p: G @ p + cn * p
    t_n = time.perf_counter()
    P1, gam, it_n, err_n, AP1 = solve_normal_lcp(An, G[0, 0] + cn, h, W1, dx, shift(P0), m.tol, m.max_iter)
    t_n = time.perf_counter() - t_n

    # tangential_solve: S = c dt - A_t q + r
    ct = ls.compliance(dt)
    zt_off = ls.offset(dt, y.St[:, sl_], et0)
    At = lambda v: G @ v + ct * v
    dB = beta_operator(P1 - P0, dx)
    r = G @ q0 + (et0 - zt_off) - m.beta * dB
    bound = m.mu * P1
    # the previous step's sliding cells start on the new bound (as the JAX step)
    q_warm, P_warm = shift(q0), shift(P0)
    sliding = (np.abs(q_warm) >= (1.0 - 1e-9) * m.mu * P_warm) & (P_warm > 0) & (bound > 0)
    q_warm = np.where(sliding, np.sign(q_warm) * bound, q_warm)
    t_t = time.perf_counter()
    target = (interp(m.Tc_tab, t1) if m.force_control else
              0.5 * dt * (interp(m.Tc_tab, t0) + interp(m.Tc_tab, t1)))
    if (not np.any(q0) and not np.any(et0) and not np.any(y.St[:, sl_]) and m.beta == 0
            and target == 0):
        # an identically zero problem: q = 0, c = 0, no iteration (as the JAX step; under
        # force control with no cell in contact the solver's warm multiplier stays)
        c_dt = c_prev * dt if (m.force_control and not np.any(bound > 0)) else 0.0
        q1, it_t, err_t, Aq1 = np.zeros_like(P1), 0, 0.0, np.zeros_like(P1)
    elif m.force_control:
        T_req = interp(m.Tc_tab, t1)
        T1 = min(max(T_req, -m.mu * W1), m.mu * W1)
        q1, c_dt, it_t, err_t, Aq1 = solve_tangential_box(At, G[0, 0] + ct, r, bound, dx, q_warm, None,
                                                          T1, c_prev * dt, m.tol, m.max_iter)
        if abs(T_req) >= m.mu * W1 and W1 > 0 and m.mu > 0:  # full sliding, as the JAX step
            sg = 1.0 if T_req >= 0 else -1.0
            q1 = sg * bound
            Aq1 = sg * m.mu * (AP1 + (ct - cn) * P1)   # A_t q1 from A_n P1 (as the JAX step)
            g_full = Aq1 - r
            c_dt = g_full[P1 > 0].max() if T_req >= 0 else g_full[P1 > 0].min()
    else:
        c_dt = 0.5 * dt * (interp(m.Tc_tab, t0) + interp(m.Tc_tab, t1))
        q1, c_dt, it_t, err_t, Aq1 = solve_tangential_box(At, G[0, 0] + ct, r, bound, dx, q_warm, c_dt,
                                                          None, 0.0, m.tol, m.max_iter)
    t_t = time.perf_counter() - t_t
    Gq1 = Aq1 - ct * q1  # the solver's (G + c_t I) q1 (as the JAX step)
    S = c_dt + r - Aq1
    GP1 = AP1 - cn * P1  # the solver's (G + c_n I) P1

    # advance_layer: every cell, p = 0 outside the window
    Pf, qf = np.zeros_like(y.P), np.zeros_like(y.q)
    Pf[sl_], qf[sl_] = P1, q1
    Sn1, en1 = ln.advance(dt, y.Sn, y.en, Pf)
    St1, et1 = ls.advance(dt, y.St, y.et, qf)
    en1w = en1[sl_]

    # energy_increments (decoupled)
    Pb, qb = 0.5 * (P0 + P1), 0.5 * (q0 + q1)
    f1 = 0.5 * (xw - xc1) ** 2
    f0 = 0.5 * (xw - xc) ** 2
    gamma0 = float(np.min(f0 + en0)) if np.isnan(y.gamma) else float(y.gamma)
    gamma1 = gam if W1 > 0 else float(np.min(f1 + en1w))
    ext = (0.5 * (W0 + W1) * (gamma1 - gamma0) - dx * np.sum(Pb * (f1 - f0))
           + c_dt * dx * np.sum(qb) - m.beta * dx * np.sum(qb * dB))
    Dn = ln.dissipation(dt, y.Sn, y.en, Sn1, en1)
    Dt = ls.dissipation(dt, y.St, y.et, St1, et1)
    Un0, Un1 = ln.stored(y.Sn, y.en), ln.stored(Sn1, en1)
    Ut0, Ut1 = ls.stored(y.St, y.et), ls.stored(St1, et1)
    stored = 0.5 * dx * (P1 @ GP1 + q1 @ Gq1) + dx * np.sum(Un1 + Ut1)
    gap1 = GP1 + f1 + en1w - gamma1
    gap0 = G @ P0 + f0 + en0 - gamma0
    layer_disc = dx * np.sum(0.5 * (y.P + Pf) * (en1 - y.en) - (Un1 - Un0) - Dn
                             + 0.5 * (y.q + qf) * (et1 - y.et) - (Ut1 - Ut0) - Dt)
    disc = -0.5 * dx * np.sum((q1 - q0) * S) - dx * np.sum(Pb * (gap1 - gap0)) + layer_disc
    energy = y.energy + np.array([ext, dx * np.sum(Dn), dx * np.sum(Dt), dx * np.sum(q1 * S), disc])

    # diagnostics
    contact = P1 > 0
    cl, cr, _ = _interval(contact, P1, xw, dx, ln.instantaneous_compliance() / np.pi)
    margin = bound - np.abs(q1)
    stick = contact & (margin > 1e-9 * bound.max())
    sl, sr, ns = _interval(stick, margin, xw, dx, ls.instantaneous_compliance() / np.pi)
    T_act = dx * q1.sum()
    moment = dx * np.sum((xw - xc1) * P1) - T_act
    any_c = bool(contact.any())
    c1 = c_dt / dt if m.force_control else interp(m.Tc_tab, t1)
    f8, i4 = np.float64, np.int32
    diag = Diagnostics(W=f8(W1), V=f8(V1), c=f8(c1), T=f8(T_act), moment=f8(moment), gamma=f8(gamma1),
                       contact_left=f8(cl - xc1 if any_c else 0.0), contact_right=f8(cr - xc1 if any_c else 0.0),
                       stick_left=f8(sl - xc1 if ns else 0.0), stick_right=f8(sr - xc1 if ns else 0.0),
                       stick_fraction=f8(stick.sum() / max(contact.sum(), 1)),
                       iterations_normal=i4(it_n), iterations_tangential=i4(it_t),
                       error_normal=f8(err_n), error_tangential=f8(err_t), stored=f8(stored),
                       v3_max=f8(np.max(np.where(contact, en1w, 0.0))), failed=i4(0))

    y1 = State(zn=en1 - ln.instantaneous_compliance() * Pf, zt=et1 - ls.instantaneous_compliance() * qf,
               P=Pf, q=qf, xc=np.array(xc1), gamma=np.array(gamma1), diag=diag, energy=energy,
               en=en1, et=et1, Sn=Sn1, St=St1)
    return y1, dict(normal=t_n, tangential=t_t, total=time.perf_counter() - tic)
