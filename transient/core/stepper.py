"""One time step of the fixed-frame simulator (diffrax drives it: `transient.core.integrate`).

Frame and units: fixed (base) frame, scaled units of `transient.core.kernels` (lengths
over R, P = 2p/(pi E*), q = 2 tau/(pi E*)), time in seconds. The layer at every base
material point x_j follows its law per direction (`transient.core.layer`, docs/model.md
section 1b: a Prony series, one internal variable per branch; the paper's Maxwell
element, eq. 1.7, is one branch), integrated exactly for a strain linear over the
step, which gives for the new layer displacements

    v3^{n+1} = c_n P^{n+1} + z_n^n,   u3^{n+1} = c_t q^{n+1} + z_t^n

(c: the step compliance 1/E_step; z: the history offset; lengths over R). For the
paper's Maxwell layer with the theta rules (numerics.dashpot_rule "trapezoidal",
"backward_euler") c = C + theta k dt and z = v3^n + (1 - theta) k dt P^n - C P^n
(docs/model.md 5b); the default rule "exponential" is exact for each branch. Every cell of
the grid is advanced each step, with p = 0 outside the window (the layer relaxes there).

The step's sub-steps: `place_window`, `normal_solve`, `tangential_solve`,
`advance_layer`, `approach`, `energy_increments`, `diagnostics`.

Normal problem at t_{n+1} (docs/model.md section 4), on the active window:

    gap = f + G P + c_n P + z_n - gamma >= 0, P >= 0, P gap = 0, dx sum P = W(t)
    f_j = (x_j - X_c)^2/2,  A_n = G + c_n I,  h = f + z_n.

Tangential problem (decoupled: the pressure is known). Slip increment of the
cylinder particle over the base particle at x_j over the step (docs/model.md 2, 5b):

    S = c dt + Delta(u1 - u2 - u3),   (u1 - u2) = -G q - beta B P
      = c dt - A_t q^{n+1} + r,
    A_t = G + c_t I,
    r   = G q^n + (u3^n - z_t) - beta B (P^{n+1} - P^n),

c = (V - omega R)/R [1/s]. Stick: S = 0, |q| <= mu P; slip: q = mu P sgn(S).
Under force control dx sum q = T(t) and c is the unknown.
Coupled mode (`Model.coupled`): the gap also holds the shear's normal displacement
-beta B q^{n+1} (docs/model.md section 2), and the two problems are swept to a fixed point.

Energy (docs/model.md 5.7), per step, in units of pi E* R^2/2 per unit length:
external work = W_bar dgamma - dx sum P_bar df + c dt dx sum q_bar
               - beta dx sum q_bar B dP   (the last term: decoupled mode only);
stored = dx [P.G P + q.G q]/2 + dx sum (layer springs, every cell: `LayerLaw.stored`)
         (+ beta dx q.B P coupled: Betti);
layer dissipation ("dashpot_normal", "dashpot_shear") = dx sum over every cell of the
branches' (and parallel dashpot's) dissipation (`LayerLaw.dissipation`), the wake
behind the contact included; friction dissipation = dx sum q^{n+1} S >= 0.
The balance closes up to contact-edge and O(dt) terms (tested), and exactly with the
discretisation term -dx sum (q^{n+1} - q^n) S/2 - dx sum P_bar (gap^{n+1} - gap^n)
+ dx sum [P_bar d(v3) + q_bar d(u3) - d(layer stored) - layer dissipation] (the last:
zero for one Maxwell branch under the theta rules).
"""

from __future__ import annotations

import enum
from typing import NamedTuple

import jax
import jax.numpy as jnp
import numpy as np

from .contact import cheap_or_costly, solve_normal_lcp, solve_tangential_box
from .kernels import beta_operator
from .model import Model

__all__ = ["State", "initial_state", "step", "Diagnostics", "Failure",
           "stick_mask", "Window", "LayerUpdate", "place_window", "normal_solve", "tangential_solve",
           "advance_layer", "approach", "energy_increments", "diagnostics"]

ENERGY_NAMES = ("external", "dashpot_normal", "dashpot_shear", "friction", "discretisation")

# coupled mode: sweeps of the fixed point between the normal and tangential problems
COUPLING_SWEEPS = 4


class Failure(enum.IntEnum):
    """Why a step failed (as diffrax's RESULTS): the code is carried in the compiled
    state as `Diagnostics.failed` (int32); ``Failure(code).message`` says it in words.
    0 (``NONE``): the step succeeded."""

    NONE = 0
    NORMAL_NOT_CONVERGED = 1
    TANGENTIAL_NOT_CONVERGED = 2
    WINDOW_EDGE = 3
    NONFINITE = 4
    GRID_END = 5

    @property
    def message(self) -> str:
        """What went wrong, and the setting to change where there is one."""
        return _FAILURE_MESSAGES[self]


_FAILURE_MESSAGES = {
    Failure.NONE: "no failure",
    Failure.NORMAL_NOT_CONVERGED: "the normal contact iteration did not converge",
    Failure.TANGENTIAL_NOT_CONVERGED: "the stick/slip iteration did not converge",
    Failure.WINDOW_EDGE: "the contact reached the edge of the active window (increase "
                         "numerics.window_contact_widths)",
    Failure.NONFINITE: "a NaN or inf appeared in the pressure, shear or slip (likely: extreme "
                       "parameters overflow the scaled groups: lower numerics.dt_s or cells_per_step)",
    Failure.GRID_END: "the active window reached the end of the grid (the grid is sized from the "
                      "travel and checked before the run: please report this)",
}


class Diagnostics(NamedTuple):
    """One step's diagnostics, at the step's end t1 (a pytree of scalars; a run's
    chunk output stacks them to (n_steps,) arrays). Fixed (base) frame, scaled units
    (docs/model.md section 3: lengths over R, forces per length over pi R E*/2, moments and
    energies per length over pi E* R^2/2); `transient.runner.series_si` converts to SI.

    W: normal load (scaled, W = 2 w/(pi E* R)); V: speed V/R [1/s];
    c: slip velocity (V - omega R)/R [1/s] (force control: the step's mean, c dt/dt;
    slip control: the prescribed value at t1);
    T: tangential force dx sum q (scaled like W);
    moment: moment about the centre, paper eq. 4.1 (dx sum (x - X_c) P - T, scaled);
    gamma: approach over R (as `State.gamma`);
    contact_left, contact_right: the contact's edges relative to the centre X_c, over R
    (sub-cell, 0 without contact); stick_left, stick_right: the stick zone's edges
    likewise (0 without stick); stick_fraction: stick cells over contact cells (1);
    iterations_normal, iterations_tangential: the solvers' iterations (int32);
    error_normal, error_tangential: their last relative change (1);
    stored: stored elastic energy (scaled); v3_max: the layer's largest normal
    displacement v3/R in the contact (1);
    failed: a `Failure` code (int32), 0 for a good step.
    """

    W: jax.Array
    V: jax.Array
    c: jax.Array
    T: jax.Array
    moment: jax.Array
    gamma: jax.Array
    contact_left: jax.Array
    contact_right: jax.Array
    stick_left: jax.Array
    stick_right: jax.Array
    stick_fraction: jax.Array
    iterations_normal: jax.Array
    iterations_tangential: jax.Array
    error_normal: jax.Array
    error_tangential: jax.Array
    stored: jax.Array
    v3_max: jax.Array
    failed: jax.Array

    @classmethod
    def zeros(cls) -> "Diagnostics":
        """The diagnostics of the initial state (no step yet): all zero (numpy scalars
        of the fields' dtypes: no JAX computation)."""
        return cls(**{k: np.zeros((), _DIAG_DTYPES.get(k, np.float64)) for k in cls._fields})

    def to_vector(self) -> np.ndarray:
        """The fields as one float64 vector in field order (the checkpoint's ``diag``
        dataset, docs/formats.md; the integer fields are exact in float64)."""
        return np.array([np.asarray(v, np.float64) for v in self], np.float64)

    def typed(self) -> "Diagnostics":
        """The fields in their own dtypes (float64; int32 for the iteration counts and
        `failed`). diffrax promotes every leaf of its state to the time's dtype
        (float64), so the state inside `run_chunk` carries them as exact float64;
        `run_chunk` gives them back typed."""
        return Diagnostics(**{k: jnp.asarray(v).astype(_DIAG_DTYPES.get(k, jnp.float64))
                              for k, v in self._asdict().items()})

    @classmethod
    def from_vector(cls, v) -> "Diagnostics":
        """Inverse of `to_vector` (a checkpoint's ``diag`` back into the state)."""
        v = np.asarray(v, np.float64)
        if v.shape != (len(cls._fields),):
            raise ValueError(f"checkpoint 'diag': {len(cls._fields)} values expected "
                             f"(transient.core.stepper.Diagnostics), got shape {v.shape}")
        return cls(**{k: np.asarray(x, _DIAG_DTYPES.get(k, np.float64))
                      for k, x in zip(cls._fields, v)})


_DIAG_DTYPES = dict(iterations_normal=np.int32, iterations_tangential=np.int32, failed=np.int32)


def stick_mask(model: Model, P, q):
    """The stick cells of a pressure and shear (scaled, any shape): in contact and
    below the friction bound |q| < mu P by more than 1e-9 of its largest value (the
    test of `diagnostics`). numpy arrays in, numpy out (no JAX computation: a run
    converts its snapshots with it, and every eager JAX operation costs a compilation);
    JAX arrays (traced or not) in, JAX out."""
    xp = np if isinstance(P, np.ndarray) and isinstance(q, np.ndarray) else jnp
    bound = (np.asarray(model.mu) if xp is np else model.mu) * P
    return (P > 0) & (bound - xp.abs(q) > 1e-9 * xp.max(bound))


class State(NamedTuple):
    """The simulator's state (all float64, scaled units).

    zn, zt (n_grid,): the layer's normal and shear displacement over R beyond its
    instantaneous elastic part (`LayerLaw.viscous_displacement`: the paper's dashpot
    displacements for a Maxwell layer; derived, for output);
    P, q (n_grid,): last pressure and shear (scaled); xc: centre position over R;
    gamma: approach over R; diag: the last step's `Diagnostics`;
    energy (len(ENERGY_NAMES),): cumulative work and dissipations;
    en, et (n_grid,): the layer's strains v3/R, u3/R at the base points;
    Sn, St (nb, n_grid): the branch stresses of the normal and shear laws
    (`transient.core.layer`; nb from `Model.normal`, `Model.shear`, padded to >= 1).
    """

    zn: jax.Array
    zt: jax.Array
    P: jax.Array
    q: jax.Array
    xc: jax.Array
    gamma: jax.Array
    diag: Diagnostics
    energy: jax.Array
    en: jax.Array = None
    et: jax.Array = None
    Sn: jax.Array = None
    St: jax.Array = None


def initial_state(model: Model) -> State:
    """A virgin layer, unloaded, the cylinder at x = 0 (numpy arrays, float64: no JAX
    computation; the chunk's output state has the same dtypes)."""
    f8 = np.float64
    z = np.zeros(model.n_grid, f8)
    return State(zn=z, zt=z, P=z, q=z, xc=np.zeros((), f8), gamma=np.full((), np.nan, f8),
                 diag=Diagnostics.zeros(), energy=np.zeros(len(ENERGY_NAMES), f8),
                 en=z, et=z, Sn=np.zeros((model.normal.n_branches, model.n_grid), f8),
                 St=np.zeros((model.shear.n_branches, model.n_grid), f8))


def _edge(v, idx, direction):
    """Sub-cell position (in cells, relative to cell idx) where v vanishes: the
    three-point quadratic through idx, idx - direction, idx - 2 direction
    (docs/model.md 5b), its smallest root in [0, 1] cells beyond idx. Callers pass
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


# the largest P_edge/P_next of a zero inside the next cell for any edge law between
# linear and square root ((u/(u+1))^(1/2) at u = 1): beyond it, a pressure jump
_JUMP_RATIO = 2.0 ** -0.5


def _edge_shape(v0, v1, L):
    """The edge law P(s) = A (sqrt(s + L) - sqrt(L)) through v0 = P(u), v1 = P(u + 1)
    (s: distance inside the edge, in cells; L: the boundary-layer length in cells,
    `_interval`): returns (u, B) with B = 2 A sqrt(L), so that P^2 + B P = A^2 s is
    linear in s. Closed form (r = v0/v1 < 1, k = (1 + r)/(1 - r), l = sqrt(L)):
    sqrt(u + 1 + L) = (r l + sqrt(L + k))/(1 + r), A = v1 (1 - r) (sqrt(L + k) + l)."""
    r = jnp.clip(v0 / jnp.where(v1 > 0, v1, 1.0), 0.0, 1.0 - 1e-12)
    l = jnp.sqrt(L)
    root = jnp.sqrt(L + (1 + r) / (1 - r))
    b = (r * l + root) / (1 + r)                    # sqrt(u + 1 + L)
    b_minus_l = 1.0 / ((1 - r) * (root + l))        # b - l, without cancellation
    u = b_minus_l * (b + l) - 1.0
    return u, 2.0 * l * v1 / b_minus_l


def _interval(mask, value, xw, dx, ell):
    """Left and right sub-cell edges (scaled x) of the longest run of `mask`, from
    the quantity `value` (> 0 inside) that vanishes at the edges; (0, 0) when empty.
    Returns (left, right, run length in cells).

    The edge law (docs/model.md section 5b, sub-cell edges; derived here). Near an
    edge the layer acts as a spring of the instantaneous compliance c = J(0)
    (`LayerLaw.instantaneous_compliance`; its creep acts through the history, an
    integral that vanishes faster at the edge) on the half-plane G: the operator
    c + G, Fourier symbol c + pi/|k| = (pi/|k|)(1 + ell |k|), so the edge has a
    boundary layer of length ell = c/pi [scaled x]. Below ell the spring dominates
    (a linear zero, the Winkler edge), above it the half-plane (a square-root zero,
    Hertz, Carter). The law P = A (sqrt(s + ell) - sqrt(ell)) (s: distance inside the
    edge) has both limits and no other parameter; P^2 + 2 A sqrt(ell) P is then
    linear in s, and its zero is taken from the three-point quadratic (`_edge`), A
    from the two cells next to the edge (`_edge_shape`). ell = 0 gives the bare
    half-plane's square root exactly, ell >> dx the linear zero. (A creep rate K_e =
    J'(0)/V turns the outer exponent into 1/2 -+ arctan(K_e/pi)/pi at the leading and
    trailing edge; at 64 cells per width that did not help, measured: the rolling
    profile leaves the asymptote within a cell or two.) Where the edge cell's value
    is not small against its neighbour's (ratio above 2^-1/2: no zero between linear
    and square root fits inside the next cell) the value jumps at the edge (a
    parallel dashpot, a branch much faster than the step): the edge is the cell's
    boundary."""
    n = mask.shape[0]
    idx = jnp.arange(n)
    last_gap = jax.lax.cummax(jnp.where(mask, -1, idx), axis=0)
    length = jnp.where(mask, idx - last_gap, 0)
    ir = jnp.argmax(length)
    nrun = length[ir]
    il = ir - nrun + 1
    v = jnp.where(mask, value, 0.0)
    L = ell / dx

    def side(i, direction):
        v0, v1 = v[i], v[jnp.clip(i - direction, 0, n - 1)]
        _, B = _edge_shape(v0, v1, L)
        u = _edge(v * v + B * v, i, direction)
        return jnp.where(v0 > _JUMP_RATIO * v1, 0.5, u)

    # both edges in one vectorised evaluation (the same floats as one by one, fewer
    # compiled kernels: 313 -> 297 fusions for the whole step with the vmap below)
    u = jax.vmap(side)(jnp.stack([il, ir]), jnp.array([-1, 1], dtype=il.dtype))
    left = xw[il] - dx * u[0]
    right = xw[ir] + dx * u[1]
    has = nrun > 0
    return jnp.where(has, left, 0.0), jnp.where(has, right, 0.0), nrun


def _controls(model: Model, t0, t1):
    """The piecewise-linear control tables V_tab, W_tab, Tc_tab (constant outside
    t_tab) at t0 and t1: (3, 2). One lookup for all six values (small tables: cheaper
    to compile than jnp.interp; one index and two gathers instead of six lookups, each
    of whose gathers was a kernel of its own in a batch)."""
    ts = jnp.stack([t0, t1])
    tt = model.t_tab
    i = jnp.clip(jnp.sum(ts[:, None] >= tt[None, :], axis=1) - 1, 0, tt.shape[0] - 2)
    w = jnp.clip((ts - tt[i]) / (tt[i + 1] - tt[i]), 0.0, 1.0)
    vv = jnp.stack([model.V_tab, model.W_tab, model.Tc_tab])
    return vv[:, i] + w * (vv[:, i + 1] - vv[:, i])


def _shift(a, s):
    """a moved by s cells (a(x - s dx)), linear between cells; s traced, |s| small.
    Used for warm starts only: the window's ends hold zeros, so wrap-around is harmless.

    Values below 1e-8 of the largest |a| are set to zero: a shift that is a whole
    number of cells up to round-off (cells_per_step = 1: s = 1 - 1e-9) leaves a residue
    of ~1e-9 of the edge value in the cell beyond each contact edge, a spurious member
    of the contact set that the normal solver then spent its iterations removing
    (measured on Carter's rolling contact, 100 cells: 39 iterations a step instead of 1,
    from a start 1.4e-10 from the solution). A start is only a start: the solvers'
    tolerance sets the result."""
    k = jnp.floor(s)
    f = s - k
    k = k.astype(jnp.int32)
    out = (1 - f) * jnp.roll(a, k) + f * jnp.roll(a, k + 1)
    return jnp.where(jnp.abs(out) > 1e-8 * jnp.max(jnp.abs(out)), out, 0.0)


class Window(NamedTuple):
    """Where the step works: the active window's first cell i0c (i0: unclipped), its
    cell centres xw (n_win,) [scaled x], the cylinder centre xc0 -> xc1, the controls
    at both ends (V [1/s], W scaled), and the window's slices of the state."""

    i0: jax.Array
    i0c: jax.Array
    xw: jax.Array
    xc1: jax.Array
    V1: jax.Array
    W0: jax.Array
    W1: jax.Array
    Tc0: jax.Array
    Tc1: jax.Array
    P0: jax.Array
    q0: jax.Array
    en0: jax.Array
    et0: jax.Array


def place_window(model: Model, t0, t1, y: State) -> Window:
    """Sub-step 1: move the cylinder (trapezoid on V) and place the active window:
    n_win cells centred on the last step's contact (it sits ahead of the cylinder's
    centre by L D when rolling), or on the cylinder before contact."""
    dt = t1 - t0
    n, dx = model.n_win, model.dx
    (V0, V1), (W0, W1), (Tc0, Tc1) = _controls(model, t0, t1)
    xc1 = y.xc + 0.5 * dt * (V0 + V1)
    mid = 0.5 * (y.diag.contact_left + y.diag.contact_right)
    i0 = jnp.round((xc1 + mid - model.x0) / dx).astype(jnp.int32) - n // 2
    i0c = jnp.clip(i0, 0, model.n_grid - n)
    win = lambda a: jax.lax.dynamic_slice(a, (i0c,), (n,))
    return Window(i0=i0, i0c=i0c, xw=model.x0 + dx * (i0c + jnp.arange(n, dtype=jnp.int32)).astype(jnp.float64), xc1=xc1, V1=V1,
                  W0=W0, W1=W1, Tc0=Tc0, Tc1=Tc1,
                  P0=win(y.P), q0=win(y.q), en0=win(y.en), et0=win(y.et))


def _win_rows(model: Model, w: Window, a):
    """The window's columns of a (nb, n_grid) branch array."""
    return jax.lax.dynamic_slice(a, (jnp.zeros_like(w.i0c), w.i0c), (a.shape[0], model.n_win))


def _G(model: Model, p, lanes=None):
    """G p (n_win,): the log kernel's product (G symmetric: `kernels.log_kernel_matrix`),
    as G_scale G p + G_shift sum(p) where a batch sets them (`Model`; a single run's are
    None: G p as it is, not times 1, which changed XLA's fusion of the product and so
    its last bits). Vmapped (lanes: `step`) as p G, so that the batch's product is
    (B, n) x (n, n) as laid out; G p under vmap is G P^T, transposed back (measured: 6 %
    of a batch's step in the transposes). The same sums; the order of the additions may
    differ."""
    Gp = model.G @ p if lanes is None else p @ model.G
    if model.G_scale is not None:
        Gp = model.G_scale * Gp
    return Gp if model.G_shift is None else Gp + model.G_shift * jnp.sum(p)


def _G_diagonal(model: Model):
    """The (constant) diagonal of the kernel `_G` applies."""
    d = model.G[0, 0] if model.G_scale is None else model.G_scale * model.G[0, 0]
    return d if model.G_shift is None else d + model.G_shift


def normal_solve(model: Model, w: Window, dt, y: State, q_est, P_warm, lanes=None):
    """Sub-step 2: the normal contact at t1 with the layer's step compliance c_n and
    history offset z_n (`transient.core.layer`): gap = f + G P + c_n P + z_n - gamma
    (- beta B q_est in the coupled mode). lanes: as `step`. Returns (NormalResult, A_n, h)."""
    cn = model.normal.compliance(dt)
    zoff = model.normal.offset(dt, _win_rows(model, w, y.Sn), w.en0)
    h = 0.5 * (w.xw - w.xc1) ** 2 + zoff
    An = lambda p: _G(model, p, lanes) + cn * p
    # (decoupled: no term at all, not 0 times B q_est: XLA keeps a product by 0.0, and
    # B's cumulative sum is a kernel of its own)
    hq = h - model.beta * beta_operator(q_est, model.dx) if model.coupled else h
    nres = solve_normal_lcp(An, _G_diagonal(model) + cn, hq,
                            w.W1, model.dx, P_warm, tol=model.tol, max_iter=model.max_iter,
                            lanes=lanes)
    return nres, An, h


def tangential_solve(model: Model, w: Window, t0, t1, y: State, P1, AP1, Gq0, q_warm, c_warm, P_warm,
                     lanes=None):
    """Sub-step 3: the stick/slip problem with the pressure P1 known (AP1: the normal
    operator's product (G + c_n I) P1, `NormalResult.AP`). Slip increment
    S = c dt - A_t q^{n+1} + r with A_t = G + c_t I (c_t: the shear layer's step
    compliance) and r = G q^n + (u3^n - z_t) - beta B (P^{n+1} - P^n), u3^n/R = et^n
    and z_t the shear history offset. lanes: as `step`. Returns (TangentialResult, A_t,
    r, dB, bound); dB is 0 on a step whose problem is identically zero (`zero`: it is
    used only multiplied by beta = 0 there)."""
    dt = t1 - t0
    ct = model.shear.compliance(dt)
    At = lambda v: _G(model, v, lanes) + ct * v
    bound = model.mu * P1
    # the control: the force at t1 (force control) or the rigid slip over the step
    target = w.Tc1 if model.force_control else 0.5 * dt * (w.Tc0 + w.Tc1)
    St_w = _win_rows(model, w, y.St)
    # An identically zero problem: no shear in the window's layer or on its cells
    # (q^n = u3^n = 0, every shear branch at rest), beta = 0 (no normal-to-tangential
    # coupling) and a zero control. Then r = 0 and the unique solution is q = 0, c = 0
    # (A_t is positive definite), which the solver reaches from its zero warm start in one
    # step: free rolling of a layer with beta = 0, the whole run. Skipped (0 iterations,
    # `zero`): in a batch the stick/slip solve of such points was a quarter of the step
    # (measured, benchmarks/README.md); the solver's values, not its iteration.
    quiet = ((jnp.max(jnp.abs(w.q0)) == 0) & (jnp.max(jnp.abs(w.et0)) == 0)
             & (jnp.max(jnp.abs(St_w)) == 0) & (model.beta == 0) & (target == 0))

    def solve():
        dB = beta_operator(P1 - w.P0, model.dx)
        return (*_tangential_box(model, w, dt, t1, At, ct, target, St_w, P1, AP1, Gq0, q_warm,
                                 c_warm, P_warm, bound, dB, lanes), dB)

    def zero():
        """The solver's values for this problem, in its dtypes, with no iteration: q = 0,
        A_t q = 0, r = 0; c = 0, but under force control with no cell in contact (no
        free cell) the solver keeps its warm multiplier c_warm (the last step's c: a
        cylinder off the base keeps its spin), and so does this (an independent review).
        dB is returned as 0, not B (P1 - P0): every use of it is multiplied by beta = 0
        (r, and the energy's beta q.B dP with q = 0), and its cumulative sum was 5-10 %
        of a batch's step."""
        res, r, dB = jax.tree_util.tree_map(lambda a: jnp.zeros(a.shape, a.dtype),
                                            jax.eval_shape(solve))
        c = res.c
        if model.force_control:
            c = jnp.where(jnp.any(bound > 0), c, jnp.asarray(c_warm, c.dtype))
        return res._replace(c=c, converged=jnp.ones_like(res.converged)), r, dB

    tres, r, dB = cheap_or_costly(quiet, zero, solve, lanes)
    return tres, At, r, dB, bound


def _tangential_box(model, w, dt, t1, At, ct, target, St_w, P1, AP1, Gq0, q_warm, c_warm,
                    P_warm, bound, dB, lanes):
    """`tangential_solve`'s solve: (TangentialResult, r)."""
    zoff = model.shear.offset(dt, St_w, w.et0)
    diag_t = _G_diagonal(model) + ct
    r = Gq0 + (w.et0 - zoff) - model.beta * dB
    # the warm start's sliding cells on the new bound: the previous step's slip zone,
    # moved with the contact, slides on (|q| = mu P there). Shifted, they sit a little
    # inside or outside the new bound, and inside they joined the free set: 101 free
    # cells for 72 at Carter's first iteration, a wrong first direction and ~40
    # iterations a step
    sliding = (jnp.abs(q_warm) >= (1.0 - 1e-9) * model.mu * P_warm) & (P_warm > 0) & (bound > 0)
    q_warm = jnp.where(sliding, jnp.sign(q_warm) * bound, q_warm)
    if model.force_control:
        T1 = target
        tres = solve_tangential_box(At, diag_t, r, bound, model.dx, q_warm,
                                    T=jnp.clip(T1, -model.mu * w.W1, model.mu * w.W1),
                                    c0=c_warm, tol=model.tol, max_iter=model.max_iter, lanes=lanes)
        # full sliding (|T| >= mu W): q = mu P sgn T exactly, and c the least rigid
        # slip that keeps every contact cell sliding that way (S >= 0 for T > 0)
        full = (jnp.abs(T1) >= model.mu * w.W1) & (w.W1 > 0) & (model.mu > 0)
        sg = jnp.where(T1 >= 0, 1.0, -1.0)
        q_full = sg * bound
        # A_t q_full = sg mu (G P1 + c_t P1), G P1 from the normal solve's product (AP1:
        # (G + c_n I) P1), not one product more
        Aq_full = sg * model.mu * (AP1 + (ct - model.normal.compliance(dt)) * P1)
        g_full = Aq_full - r
        in_c = P1 > 0
        c_full = jnp.where(sg > 0, jnp.max(jnp.where(in_c, g_full, -jnp.inf)),
                           jnp.min(jnp.where(in_c, g_full, jnp.inf)))
        tres = tres._replace(q=jnp.where(full, q_full, tres.q), c=jnp.where(full, c_full, tres.c),
                             converged=tres.converged | full, Aq=jnp.where(full, Aq_full, tres.Aq))
    else:
        tres = solve_tangential_box(At, diag_t, r, bound, model.dx, q_warm, c=target,
                                    tol=model.tol, max_iter=model.max_iter, lanes=lanes)
    return tres, r


class LayerUpdate(NamedTuple):
    """The layer after the step on the whole grid: strains en, et (n_grid,), branch
    states Sn, St (nb, n_grid), full-grid stresses Pf, qf (n_grid,)."""

    en: jax.Array
    et: jax.Array
    Sn: jax.Array
    St: jax.Array
    Pf: jax.Array
    qf: jax.Array


def advance_layer(model: Model, w: Window, dt, y: State, P1, q1) -> LayerUpdate:
    """Sub-step 4: advance every cell's branches (`LayerLaw.advance`): the window's
    cells under the new stresses, every other cell with p = 0 (a solid layer keeps
    relaxing behind the cylinder and carries that recovery back into the window)."""
    put = lambda w_: jax.lax.dynamic_update_slice(jnp.zeros_like(y.P), w_, (w.i0c,))
    Pf, qf = put(P1), put(q1)
    Sn, en = model.normal.advance(dt, y.Sn, y.en, Pf)
    St, et = model.shear.advance(dt, y.St, y.et, qf)
    return LayerUpdate(en=en, et=et, Sn=Sn, St=St, Pf=Pf, qf=qf)


def approach(w: Window, nres, en1w):
    """The approach gamma1 over R at t1: the normal solve's multiplier under load, else
    the gap's least value, min (f + v3/R) over the window (en1w: the window's strains
    v3/R after the step)."""
    return jnp.where(w.W1 > 0, nres.gamma, jnp.min(0.5 * (w.xw - w.xc1) ** 2 + en1w))


def energy_increments(model: Model, w: Window, dt, y: State, lay: LayerUpdate, P1, q1,
                      GP1, Gq1, GP0, S, dB, c_dt, gamma1, en1w):
    """Sub-step 5: the step's energy terms (module docstring), given the products
    G P1, G q1, G P0 (n_win,) that the step has already formed, the approach gamma1
    (`approach`) and the window's strains en1w: (increments of ENERGY_NAMES (5,),
    stored energy)."""
    dx = model.dx
    cpl = model.beta if model.coupled else 0.0
    P0, q0 = w.P0, w.q0
    Pb, qb = 0.5 * (P0 + P1), 0.5 * (q0 + q1)
    f1 = 0.5 * (w.xw - w.xc1) ** 2
    f0 = 0.5 * (w.xw - y.xc) ** 2
    gamma0 = jnp.where(jnp.isnan(y.gamma), jnp.min(f0 + w.en0), y.gamma)
    # the layer, every cell: branch dissipation and stored energy (transient.core.layer)
    Dn = model.normal.dissipation(dt, y.Sn, y.en, lay.Sn, lay.en)
    Dt = model.shear.dissipation(dt, y.St, y.et, lay.St, lay.et)
    Un0, Un1 = model.normal.stored(y.Sn, y.en), model.normal.stored(lay.Sn, lay.en)
    Ut0, Ut1 = model.shear.stored(y.St, y.et), model.shear.stored(lay.St, lay.et)
    Pbf = 0.5 * (y.P + lay.Pf)
    qbf = 0.5 * (y.q + lay.qf)
    # the scheme's exact balance: ext = d(stored) + d_n + d_t + d_f + disc, with
    # disc = -dx sum dq S/2 - dx sum P_bar dgap (friction booked with q^{n+1}; the
    # complementarity gaps at the contact edges) + the layer's own: its work
    # int P d(eps) (trapezoid) less its stored energy and booked dissipation
    gap1 = GP1 + f1 + en1w - cpl * beta_operator(q1, dx) - gamma1
    gap0 = GP0 + f0 + w.en0 - cpl * beta_operator(q0, dx) - gamma0
    # the sums as two stacked reductions (one kernel each instead of one per sum)
    grid = jnp.sum(jnp.stack([Dn, Dt, Un1 + Ut1, Pbf * (lay.en - y.en) - (Un1 - Un0) - Dn
                              + qbf * (lay.et - y.et) - (Ut1 - Ut0) - Dt]), axis=1)
    win = jnp.sum(jnp.stack([Pb * (f1 - f0), qb, qb * dB, q1 * S, (q1 - q0) * S,
                             Pb * (gap1 - gap0), P1 * GP1, q1 * Gq1]), axis=1)
    ext = 0.5 * (w.W0 + w.W1) * (gamma1 - gamma0) - dx * win[0] + c_dt * dx * win[1]
    if not model.coupled:  # decoupled: the dropped normal displacement's defect
        ext = ext - model.beta * dx * win[2]
    d_n, d_t = dx * grid[0], dx * grid[1]
    d_f = dx * win[3]
    stored = 0.5 * dx * (win[6] + win[7]) + dx * grid[2]
    if model.coupled:  # the reciprocal cross term (Betti): beta q.B P
        stored = stored + cpl * dx * q1 @ beta_operator(P1, dx)
    layer_disc = dx * grid[3]
    disc = -0.5 * dx * win[4] - dx * win[5] + layer_disc
    return jnp.stack([ext, d_n, d_t, d_f, disc]), stored


def diagnostics(model: Model, w: Window, t1, dt, nres, tres, P1, q1, en1w, c_dt, bound, gamma1, stored):
    """Sub-step 6: the step's `Diagnostics`."""
    dx, xw, xc1 = model.dx, w.xw, w.xc1
    contact = P1 > 0
    # the edges' boundary layers (`_interval`): ell = J(0)/pi of each direction's law
    margin = bound - jnp.abs(q1)
    stick = contact & (margin > 1e-9 * jnp.max(bound))
    # the contact's and the stick zone's edges in one vectorised evaluation
    ells = jnp.stack([model.normal.instantaneous_compliance(),
                      model.shear.instantaneous_compliance()]) / jnp.pi
    (cl, sl), (cr, sr), (_, ns) = jax.vmap(_interval, in_axes=(0, 0, None, None, 0))(
        jnp.stack([contact, stick]), jnp.stack([P1, margin]), xw, dx, ells)
    # the window's sums in one stacked reduction (one kernel, not five): the force, the
    # pressure's moment, the contact and stick cells, and the cells whose P or q is not
    # finite (a count, itself always finite)
    finite = jnp.isfinite(P1) & jnp.isfinite(q1)
    sums = jnp.sum(jnp.stack([q1, (xw - xc1) * P1, contact.astype(P1.dtype),
                              stick.astype(P1.dtype), jnp.where(finite, 0.0, 1.0)]), axis=1)
    T_act = dx * sums[0]
    moment = dx * sums[1] - T_act          # paper eq. 4.1, scaled
    failed = jnp.where(~nres.converged, 1, 0)
    failed = jnp.where((failed == 0) & ~tres.converged & (model.mu > 0), 2, failed)
    failed = jnp.where((failed == 0) & ((P1[0] > 0) | (P1[-1] > 0)), 3, failed)
    bad = (sums[4] > 0) | ~jnp.isfinite(c_dt)
    failed = jnp.where(bad, 4, failed)
    failed = jnp.where((failed == 0) & (w.i0 != w.i0c), 5, failed)
    ncont = jnp.maximum(sums[2], 1.0)
    W1, V1 = w.W1, w.V1
    # V and the slip velocity c R both at t1 (slip control: the table's value there, not
    # the step mean c_dt/dt, which made a locked cylinder's omega R = -a dt/2)
    c1 = c_dt / dt if model.force_control else w.Tc1
    return Diagnostics(
        W=W1, V=V1, c=c1, T=T_act, moment=moment, gamma=gamma1,
        contact_left=jnp.where(sums[2] > 0, cl - xc1, 0.0),
        contact_right=jnp.where(sums[2] > 0, cr - xc1, 0.0),
        stick_left=jnp.where(ns > 0, sl - xc1, 0.0), stick_right=jnp.where(ns > 0, sr - xc1, 0.0),
        stick_fraction=sums[3] / ncont,
        iterations_normal=nres.iterations.astype(jnp.int32),
        iterations_tangential=tres.iterations.astype(jnp.int32),
        error_normal=nres.error, error_tangential=tres.error,
        stored=stored, v3_max=jnp.max(jnp.where(contact, en1w, 0.0)), failed=failed.astype(jnp.int32),
    )


def step(model: Model, t0, t1, y: State, lanes=None, energy: bool = True) -> State:
    """Advance the state from t0 to t1 [s] (module docstring): place the window,
    solve the normal and tangential problems (swept to a fixed point in the coupled
    mode), advance the layer, book the energy, record the diagnostics.

    lanes: None for a single run; the `jax.vmap` axis name when the step runs vmapped
    over a batch (`transient.core.batched`: the solvers' products, `_G`).
    energy: False skips the energy terms (`State.energy` stays as it is and
    `Diagnostics.stored` is 0): a batch reports neither, and they are a tenth of its step
    (measured). Nothing else changes (the energy is never fed back)."""
    dt = t1 - t0
    w = place_window(model, t0, t1, y)
    shift = lambda a: _shift(a, (w.xc1 - y.xc) / model.dx)
    # the explicit part of the slip, the same in every sweep; G 0 = 0 without the product
    # where the window holds no shear (free rolling with beta = 0: every step; bitwise
    # the product's zeros), which in a batch was a tenth of the step's products
    Gq0 = cheap_or_costly(jnp.max(jnp.abs(w.q0)) == 0, lambda: jnp.zeros_like(w.q0),
                          lambda: _G(model, w.q0, lanes), lanes)
    GP0 = _G(model, w.P0, lanes) if energy else None  # the energy terms' old gap
    c_prev = y.diag.c

    def solve_pair(q_est, P_warm, q_warm, c_warm):
        """Normal problem with the shear estimate q_est, then the stick/slip problem."""
        nres, An, h = normal_solve(model, w, dt, y, q_est, P_warm, lanes)
        tres, At, r, dB, bound = tangential_solve(model, w, t0, t1, y, nres.P, nres.AP, Gq0, q_warm,
                                                  c_warm, P_warm, lanes)
        return nres, tres, r, dB, bound, h

    out = solve_pair(shift(w.q0), shift(w.P0), shift(w.q0), c_prev * dt)
    if model.coupled:
        # fixed point between the two problems (|beta| < 1: a contraction in practice)
        # (each sweep starts both solvers from the step's own warm starts: restarting the
        # box CG from a converged solution can stop short, see docs/transient.md)
        def body(i, carry):
            return solve_pair(carry[1].q, shift(w.P0), shift(w.q0), c_prev * dt)

        out = jax.lax.fori_loop(0, COUPLING_SWEEPS, body, out)
    nres, tres, r, dB, bound, h = out
    P1, q1, c_dt = nres.P, tres.q, tres.c
    ct = model.shear.compliance(dt)
    Gq1 = tres.Aq - ct * q1  # the solver's (G + c_t I) q1, not one product more
    S = c_dt + r - tres.Aq
    GP1 = nres.AP - model.normal.compliance(dt) * P1  # the solver's (G + c_n I) P1

    lay = advance_layer(model, w, dt, y, P1, q1)
    en1w = jax.lax.dynamic_slice(lay.en, (w.i0c,), (model.n_win,))
    gamma1 = approach(w, nres, en1w)
    if energy:
        dE, stored = energy_increments(model, w, dt, y, lay, P1, q1, GP1, Gq1, GP0, S, dB, c_dt,
                                       gamma1, en1w)
    else:  # not booked (a batch reports no energies): zero increments and stored energy
        dE, stored = jnp.zeros(len(ENERGY_NAMES)), jnp.zeros(())
    diag = diagnostics(model, w, t1, dt, nres, tres, P1, q1, en1w, c_dt, bound, gamma1, stored)
    return State(zn=model.normal.viscous_displacement(lay.en, lay.Pf),
                 zt=model.shear.viscous_displacement(lay.et, lay.qf),
                 P=lay.Pf, q=lay.qf, xc=w.xc1, gamma=gamma1, diag=diag, energy=y.energy + dE,
                 en=lay.en, et=lay.et, Sn=lay.Sn, St=lay.St)
