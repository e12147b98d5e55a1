"""One time step of the fixed-frame simulator, and diffrax driving it.

Frame and units: fixed (base) frame, scaled units of `transient.kernels` (lengths
over R, P = 2p/(pi E*), q = 2 tau/(pi E*)), time in seconds. Layer (paper eq. 1.7,
MODEL.md section 1) at every base material point x_j:

    v3 = C P + z_n,   dz_n/dt = k_n P,     u3 = C1 q + z_t,   dz_t/dt = k_tau q

with C = h pi E*/(2 R lambda_n), k_n = h pi E*/(2 R eta_n) (so K = k_n R/V), and
C1, k_tau likewise. The dashpots are integrated with the theta rule
(theta = 1/2 trapezoidal, 2nd order; 1 backward Euler, MODEL.md 5b):

    z^{n+1} = z^n + k dt [(1 - theta) P^n + theta P^{n+1}]

Normal problem at t_{n+1} (MODEL.md section 4), on the active window:

    gap = f + G P + C P + z_n - gamma >= 0, P >= 0, P gap = 0, dx sum P = W(t)
    f_j = (x_j - X_c)^2/2,  A_n = G + (C + theta k_n dt) I,
    h = f + z_n^n + (1 - theta) k_n dt P^n.

Tangential problem (decoupled: the pressure is known). Slip increment of the
cylinder particle over the base particle at x_j over the step (MODEL.md 2, 5b):

    S = c dt + Delta(u1 - u2 - u3),   (u1 - u2) = -G q - beta B P
      = c dt - A_t q^{n+1} + r,
    A_t = G + (C1 + theta k_tau dt) I,
    r   = (G + C1 - (1 - theta) k_tau dt) q^n - beta B (P^{n+1} - P^n),

c = (V - omega R)/R [1/s]. Stick: S = 0, |q| <= mu P; slip: q = mu P sgn(S).
Under force control dx sum q = T(t) and c is the unknown.
Coupled mode (`Model.coupled`): the gap also holds the shear's normal displacement
-beta B q^{n+1} (MODEL.md section 2), and the two problems are swept to a fixed point.

Energy (MODEL.md 5.7), per step, in units of pi E* R^2/2 per unit length:
external work = W_bar dgamma - dx sum P_bar df + c dt dx sum q_bar
               - beta dx sum q_bar B dP   (the last term: decoupled mode only);
stored = dx [P.G P + C P.P + q.G q + C1 q.q]/2   (+ beta dx q.B P coupled: Betti);
dashpot dissipation = dx sum P_bar dz_n (+ the same for shear);
friction dissipation = dx sum q^{n+1} S >= 0.
The balance closes up to contact-edge and O(dt) terms (tested), and exactly with the
discretisation term -dx sum (q^{n+1} - q^n) S/2 - dx sum P_bar (gap^{n+1} - gap^n).
"""

from __future__ import annotations

from typing import NamedTuple

import diffrax
import equinox as eqx
import jax
import jax.numpy as jnp

from .contact import solve_normal_lcp, solve_tangential_box
from .kernels import beta_operator
from .model import Model

__all__ = ["State", "initial_state", "step", "ContactStep", "run_chunk", "DIAG_NAMES", "FAIL_MESSAGES"]

# Per-step diagnostics carried in the state (scaled units; converted in `simulate`).
DIAG_NAMES = (
    "W", "V", "c", "T", "moment", "gamma",
    "contact_left", "contact_right", "stick_left", "stick_right", "stick_fraction",
    "iterations_normal", "iterations_tangential", "error_normal", "error_tangential",
    "stored", "v3_max", "failed",
)
_D = {name: i for i, name in enumerate(DIAG_NAMES)}
ENERGY_NAMES = ("external", "dashpot_normal", "dashpot_shear", "friction", "discretisation")

# coupled mode: sweeps of the fixed point between the normal and tangential problems
COUPLING_SWEEPS = 4

FAIL_MESSAGES = {
    1: "the normal contact iteration did not converge",
    2: "the stick/slip iteration did not converge",
    3: "the contact reached the edge of the active window (increase numerics.window_contact_widths)",
    4: "a NaN or inf appeared in the pressure, shear or slip (likely: extreme parameters "
       "overflow the scaled groups, or k_n dt >> 1: lower numerics.dt_s or cells_per_step)",
    5: "the active window reached the end of the grid (the grid is sized from the travel and "
       "checked before the run: please report this)",
}


class State(NamedTuple):
    """The simulator's state (all float64, scaled units).

    zn, zt (n_grid,): normal and shear dashpot displacements over R at base points;
    P, q (n_grid,): last pressure and shear (scaled); xc: centre position over R;
    gamma: approach over R; diag (len(DIAG_NAMES),): last step's diagnostics;
    energy (len(ENERGY_NAMES),): cumulative work and dissipations;
    """

    zn: jax.Array
    zt: jax.Array
    P: jax.Array
    q: jax.Array
    xc: jax.Array
    gamma: jax.Array
    diag: jax.Array
    energy: jax.Array


def initial_state(model: Model) -> State:
    """A virgin layer, unloaded, the cylinder at x = 0."""
    f8 = jnp.float64  # strong types: the chunk's output state must match its input
    z = jnp.zeros(model.n_grid, f8)
    return State(zn=z, zt=z, P=z, q=z, xc=jnp.asarray(0.0, f8), gamma=jnp.asarray(jnp.nan, f8),
                 diag=jnp.zeros(len(DIAG_NAMES), f8), energy=jnp.zeros(len(ENERGY_NAMES), f8))


def _edge(v, idx, direction):
    """Sub-cell position (in cells, relative to cell idx) where v vanishes: the
    three-point quadratic through idx, idx - direction, idx - 2 direction
    (MODEL.md 5b), its smallest root in [0, 1] cells beyond idx. Callers pass
    v = value for a linear zero (with a layer) and v = value^2 for a square-root
    zero (bare half-plane: Hertz, Carter), so that v has a simple root."""
    n = v.shape[0]
    v0 = v[idx]
    v1 = v[jnp.clip(idx - direction, 0, n - 1)]
    v2 = v[jnp.clip(idx - 2 * direction, 0, n - 1)]
    c = 0.5 * (v0 - 2 * v1 + v2)
    b = v0 - v1 + c
    # v(u) = v0 + b u + c u^2, u in cells beyond idx; smallest root in [0, 1]
    disc = jnp.maximum(b * b - 4 * c * v0, 0.0)
    sq = jnp.sqrt(disc)
    safe_c = jnp.where(jnp.abs(c) > 1e-300, c, 1.0)
    r1 = (-b - sq) / (2 * safe_c)
    r2 = (-b + sq) / (2 * safe_c)
    lin = jnp.where(v1 > v0, v0 / jnp.where(v1 > v0, v1 - v0, 1.0), 0.5)
    big = 1e9
    r1 = jnp.where((r1 >= 0) & (jnp.abs(c) > 1e-300), r1, big)
    r2 = jnp.where((r2 >= 0) & (jnp.abs(c) > 1e-300), r2, big)
    u = jnp.minimum(r1, r2)
    u = jnp.where(u <= 1.0, u, lin)
    return jnp.clip(u, 0.0, 1.0)


def _interval(mask, value, xw, dx, sqrt_type):
    """Left and right sub-cell edges (scaled x) of the longest run of `mask`,
    from the quantity `value` (> 0 inside) that vanishes at the edges linearly
    or, where `sqrt_type` (a traced bool), like a square root; (0, 0) when empty.
    Returns (left, right, run length in cells)."""
    n = mask.shape[0]
    idx = jnp.arange(n)
    last_gap = jax.lax.cummax(jnp.where(mask, -1, idx), axis=0)
    length = jnp.where(mask, idx - last_gap, 0)
    ir = jnp.argmax(length)
    nrun = length[ir]
    il = ir - nrun + 1
    v = jnp.where(mask, value, 0.0)
    v = jnp.where(sqrt_type, v * v, v)
    left = xw[il] - dx * _edge(v, il, -1)
    right = xw[ir] + dx * _edge(v, ir, 1)
    has = nrun > 0
    return jnp.where(has, left, 0.0), jnp.where(has, right, 0.0), nrun


def _table(t, tt, vv):
    """Piecewise-linear control table vv(tt) at time t, constant outside (small tables:
    cheaper to compile than jnp.interp)."""
    i = jnp.clip(jnp.sum(t >= tt) - 1, 0, tt.shape[0] - 2)
    w = jnp.clip((t - tt[i]) / (tt[i + 1] - tt[i]), 0.0, 1.0)
    return vv[i] + w * (vv[i + 1] - vv[i])


def _shift(a, s):
    """a moved by s cells (a(x - s dx)), linear between cells; s traced, |s| small.
    Used for warm starts only: the window's ends hold zeros, so wrap-around is harmless."""
    k = jnp.floor(s)
    f = s - k
    k = k.astype(jnp.int32)
    return (1 - f) * jnp.roll(a, k) + f * jnp.roll(a, k + 1)


def step(model: Model, t0, t1, y: State) -> State:
    """Advance the state from t0 to t1 [s] (module docstring)."""
    dt = t1 - t0
    th = model.theta
    n = model.n_win
    dx = model.dx
    interp = lambda tab, t: _table(t, model.t_tab, tab)
    V0, V1 = interp(model.V_tab, t0), interp(model.V_tab, t1)
    W0, W1 = interp(model.W_tab, t0), interp(model.W_tab, t1)
    xc1 = y.xc + 0.5 * dt * (V0 + V1)
    # the active window: n cells centred on the last step's contact (it sits ahead of
    # the cylinder's centre by L D when rolling), or on the cylinder before contact
    mid = 0.5 * (y.diag[_D["contact_left"]] + y.diag[_D["contact_right"]])
    i0 = jnp.round((xc1 + mid - model.x0) / dx).astype(jnp.int32) - n // 2
    i0c = jnp.clip(i0, 0, model.n_grid - n)
    xw = model.x0 + dx * (i0c + jnp.arange(n, dtype=jnp.int32)).astype(jnp.float64)
    win = lambda a: jax.lax.dynamic_slice(a, (i0c,), (n,))
    P0, q0, zn0, zt0 = win(y.P), win(y.q), win(y.zn), win(y.zt)
    shift = lambda a: _shift(a, (xc1 - y.xc) / dx)

    # --- normal problem ----------------------------------------------------------
    f1 = 0.5 * (xw - xc1) ** 2
    f0 = 0.5 * (xw - y.xc) ** 2
    diag_n = model.G[0, 0] + model.C + th * model.k_n * dt
    An = lambda p: model.G @ p + (model.C + th * model.k_n * dt) * p
    h = f1 + zn0 + (1 - th) * model.k_n * dt * P0
    # coupled mode: the shear's normal displacement -beta B q (MODEL.md section 2) enters
    # the gap; decoupled (the paper's): it is dropped
    cpl = model.beta if model.coupled else 0.0
    diag_t = model.G[0, 0] + model.C1 + th * model.k_tau * dt
    At = lambda v: model.G @ v + (model.C1 + th * model.k_tau * dt) * v
    c_prev = y.diag[_D["c"]]
    if model.force_control:
        T1 = interp(model.Tc_tab, t1)
    else:
        c_given = 0.5 * dt * (interp(model.Tc_tab, t0) + interp(model.Tc_tab, t1))

    Gq0 = model.G @ q0  # the explicit part of the slip, the same in every sweep

    def solve_pair(q_est, P_warm, q_warm, c_warm):
        """Normal problem with the shear estimate q_est, then the stick/slip problem."""
        nres = solve_normal_lcp(An, diag_n, h - cpl * beta_operator(q_est, dx), W1, dx, P_warm,
                                tol=model.tol, max_iter=model.max_iter)
        P1 = nres.P
        dB = beta_operator(P1 - P0, dx)
        r = Gq0 + (model.C1 - (1 - th) * model.k_tau * dt) * q0 - model.beta * dB
        bound = model.mu * P1
        if model.force_control:
            tres = solve_tangential_box(At, diag_t, r, bound, dx, q_warm,
                                        T=jnp.clip(T1, -model.mu * W1, model.mu * W1),
                                        c0=c_warm, tol=model.tol, max_iter=model.max_iter)
            # full sliding (|T| >= mu W): q = mu P sgn T exactly, and c the least rigid
            # slip that keeps every contact cell sliding that way (S >= 0 for T > 0)
            full = (jnp.abs(T1) >= model.mu * W1) & (W1 > 0) & (model.mu > 0)
            sg = jnp.where(T1 >= 0, 1.0, -1.0)
            q_full = sg * bound
            g_full = At(q_full) - r
            in_c = P1 > 0
            c_full = jnp.where(sg > 0, jnp.max(jnp.where(in_c, g_full, -jnp.inf)),
                               jnp.min(jnp.where(in_c, g_full, jnp.inf)))
            tres = tres._replace(q=jnp.where(full, q_full, tres.q), c=jnp.where(full, c_full, tres.c),
                                 converged=tres.converged | full)
        else:
            tres = solve_tangential_box(At, diag_t, r, bound, dx, q_warm, c=c_given,
                                        tol=model.tol, max_iter=model.max_iter)
        return nres, tres, r, dB, bound

    nres, tres, r, dB, bound = solve_pair(shift(q0), shift(P0), shift(q0), c_prev * dt)
    if model.coupled:
        # fixed point between the two problems (|beta| < 1: a contraction in practice)
        # (each sweep starts both solvers from the step's own warm starts: restarting the
        # box CG from a converged solution can stop short, see docs/transient.md)
        def body(i, carry):
            nres, tres, r, dB, bound = carry
            return solve_pair(tres.q, shift(P0), shift(q0), c_prev * dt)

        nres, tres, r, dB, bound = jax.lax.fori_loop(0, COUPLING_SWEEPS, body, (nres, tres, r, dB, bound))
    P1, q1, c_dt = nres.P, tres.q, tres.c
    zn1 = zn0 + model.k_n * dt * ((1 - th) * P0 + th * P1)
    zt1 = zt0 + model.k_tau * dt * ((1 - th) * q0 + th * q1)
    Atq1 = At(q1)
    S = c_dt + r - Atq1

    # --- energy (module docstring) -------------------------------------------------
    Pb, qb = 0.5 * (P0 + P1), 0.5 * (q0 + q1)
    gamma0 = jnp.where(jnp.isnan(y.gamma), jnp.min(f0 + zn0), y.gamma)
    gamma1 = jnp.where(W1 > 0, nres.gamma, jnp.min(f1 + zn1))
    ext = (0.5 * (W0 + W1) * (gamma1 - gamma0) - dx * jnp.sum(Pb * (f1 - f0))
           + c_dt * dx * jnp.sum(qb))
    if not model.coupled:  # decoupled: the dropped normal displacement's defect
        ext = ext - model.beta * dx * jnp.sum(qb * dB)
    d_n = dx * jnp.sum(Pb * (zn1 - zn0))
    d_t = dx * jnp.sum(qb * (zt1 - zt0))
    d_f = dx * jnp.sum(q1 * S)
    AnP1 = An(P1)
    stored = 0.5 * dx * (P1 @ AnP1 - th * model.k_n * dt * P1 @ P1
                         + q1 @ Atq1 - th * model.k_tau * dt * q1 @ q1)
    if model.coupled:  # the reciprocal cross term (Betti): beta q.B P
        stored = stored + cpl * dx * q1 @ beta_operator(P1, dx)
    # the scheme's exact balance: ext = d(stored) + d_n + d_t + d_f + disc, with
    # disc = -dx sum dq S/2 - dx sum P_bar dgap (friction booked with q^{n+1}; the
    # complementarity gaps at the contact edges): both O(dt), shrinking with refinement
    gap1 = AnP1 + h - cpl * beta_operator(q1, dx) - gamma1
    gap0 = model.G @ P0 + model.C * P0 + f0 + zn0 - cpl * beta_operator(q0, dx) - gamma0
    disc = -0.5 * dx * jnp.sum((q1 - q0) * S) - dx * jnp.sum(Pb * (gap1 - gap0))
    energy = y.energy + jnp.stack([ext, d_n, d_t, d_f, disc])

    # --- diagnostics ---------------------------------------------------------------
    contact = P1 > 0
    cl, cr, _ = _interval(contact, P1, xw, dx, model.C == 0)
    margin = bound - jnp.abs(q1)
    stick = contact & (margin > 1e-9 * jnp.max(bound))
    sl, sr, ns = _interval(stick, margin, xw, dx, model.C1 == 0)
    T_act = dx * jnp.sum(q1)
    moment = dx * jnp.sum((xw - xc1) * P1) - T_act          # paper eq. 4.1, scaled
    failed = jnp.where(~nres.converged, 1, 0)
    failed = jnp.where((failed == 0) & ~tres.converged & (model.mu > 0), 2, failed)
    failed = jnp.where((failed == 0) & ((P1[0] > 0) | (P1[-1] > 0)), 3, failed)
    bad = ~(jnp.all(jnp.isfinite(P1)) & jnp.all(jnp.isfinite(q1)) & jnp.isfinite(c_dt))
    failed = jnp.where(bad, 4, failed)
    failed = jnp.where((failed == 0) & (i0 != i0c), 5, failed)
    ncont = jnp.maximum(jnp.sum(contact, dtype=jnp.float64), 1.0)
    diag = jnp.stack([
        W1, V1, c_dt / dt, T_act, moment, gamma1,
        jnp.where(jnp.any(contact), cl - xc1, 0.0), jnp.where(jnp.any(contact), cr - xc1, 0.0),
        jnp.where(ns > 0, sl - xc1, 0.0), jnp.where(ns > 0, sr - xc1, 0.0), jnp.sum(stick, dtype=jnp.float64) / ncont,
        nres.iterations.astype(float), tres.iterations.astype(float), nres.error, tres.error,
        stored, jnp.max(jnp.where(contact, model.C * P1 + zn1, 0.0)), failed.astype(float),
    ])
    put = lambda full, w: jax.lax.dynamic_update_slice(full, w, (i0c,))
    return State(zn=put(y.zn, zn1), zt=put(y.zt, zt1), P=put(jnp.zeros_like(y.P), P1),
                 q=put(jnp.zeros_like(y.q), q1), xc=xc1, gamma=gamma1, diag=diag, energy=energy)


class ContactStep(diffrax.AbstractSolver):
    """A diffrax solver whose step is the contact-constrained implicit step above
    (diffrax's supported extension point for custom solvers). The ODE term is unused:
    the layer's equations are integrated inside `step`."""

    model: Model
    term_structure = diffrax.AbstractTerm
    interpolation_cls = diffrax.LocalLinearInterpolation

    def order(self, terms):
        return 2 if self.model.theta == 0.5 else 1

    def init(self, terms, t0, t1, y0, args):
        return None

    def step(self, terms, t0, t1, y0, args, solver_state, made_jump):
        # args = t_stop: steps that end after it leave the state as it is
        live = t1 <= args + 0.5 * (t1 - t0)
        y1 = jax.lax.cond(live, lambda y: step(self.model, t0, t1, y), lambda y: y, y0)
        return y1, None, dict(y0=y0, y1=y1), None, diffrax.RESULTS.successful

    def func(self, terms, t0, y0, args):
        return jax.tree_util.tree_map(jnp.zeros_like, y0)


def _series(t, y, args):
    return dict(t=t, xc=y.xc, diag=y.diag, energy=y.energy)


def _fields(t, y, args):
    return dict(P=y.P, q=y.q, zn=y.zn, zt=y.zt)


def _failed(t, y, args, **kwargs):
    return y.diag[_D["failed"]] > 0


@eqx.filter_jit
def run_chunk(model: Model, y0: State, t0, dt, t_stop, n_steps: int, field_every: int):
    """Advance n_steps steps of dt from t0 [s] with diffrax (t0, dt, t_stop: float64
    scalars, traced; n_steps, field_every: static). The step times are given exactly
    (`diffrax.StepTo`); steps that end after t_stop are no-ops, so that every chunk
    of a run, the last included, has one compiled shape.

    Returns (y_end, series, fields): series is a dict of per-step arrays (t, xc,
    diag, energy; rows for steps ending after t_stop or after a failure are to be
    dropped by the caller); fields a dict (P, q, zn, zt: (n_steps // field_every,
    n_grid)) at every field_every-th step. A failing step stops the chunk (a diffrax
    Event) with its failure code in diag.
    """
    ts = t0 + dt * jnp.arange(n_steps + 1, dtype=jnp.float64)
    fts = ts[field_every::field_every]  # the same floats as the step times (within [t0, t1])
    sol = diffrax.diffeqsolve(
        diffrax.ODETerm(lambda t, y, args: y),
        ContactStep(model),
        t0=ts[0], t1=ts[-1], dt0=None, y0=y0, args=t_stop,
        saveat=diffrax.SaveAt(subs=[diffrax.SubSaveAt(steps=True, fn=_series),
                                    diffrax.SubSaveAt(ts=fts, fn=_fields),
                                    diffrax.SubSaveAt(t1=True)]),
        stepsize_controller=diffrax.StepTo(ts=ts),
        event=diffrax.Event(_failed),
        max_steps=n_steps,
        throw=False,
    )
    series, fields, final = sol.ys
    y_end = jax.tree_util.tree_map(lambda a: a[-1], final)
    return y_end, series, fields
