"""Per-step contact solvers: fixed-shape projected conjugate gradients in JAX.

Both per-step problems of docs/model.md section 4 / 5b are convex quadratic programs on
the active window (n cells of width dx, scaled units of `transient.core.kernels`):

Normal (load control)::

    minimise  P.A P/2 + h.P   over P >= 0,  dx sum P = W,
    gap = A P + h - gamma >= 0,  P gap = 0    (gamma: the load multiplier = approach)

with A = G + d_n I (G: log kernel, d_n: the layer's instantaneous compliance plus the
dashpot's implicit share) and h = profile + frozen dashpot dent + explicit share.
Solved by the Polonsky-Keer (1999) constrained conjugate gradient iteration
(Wear 231, 206-219): CG on the contact set with the gap's mean removed, clipping,
re-admission of penetrating cells, and rescaling to the load.

Tangential (Coulomb box)::

    minimise  q.A q/2 - (c + r).q   over |q_j| <= mu P_j  [and dx sum q = T]

whose optimality conditions are exactly stick (slip increment S = c + r - A q = 0,
|q| < mu P) and slip (q = mu P sgn S) (docs/model.md 5b). Under force control c (the
rigid slip over the step) is the multiplier of the force constraint. Solved by the
same projected CG iteration generalised to a box: CG on the free (stick) set, with
the mean removed when the force is prescribed, clipping to the box, release of
bound cells whose gradient points inwards, and a shift of the free cells to restore
the force.

All loops are `lax.while_loop`s with fixed shapes; iteration counts are returned so
that callers can report them and detect non-convergence.
"""

from __future__ import annotations

from typing import NamedTuple

import jax
import jax.numpy as jnp

__all__ = ["NormalResult", "TangentialResult", "solve_normal_lcp", "solve_tangential_box",
           "cheap_or_costly"]


class NormalResult(NamedTuple):
    """P (n,): scaled pressure; gamma: approach multiplier (scaled by R);
    iterations: int; error: last relative change dx sum|dP|/W; converged: bool;
    AP (n,): the operator applied to the returned P, as the iteration carries it (the
    caller's energy terms reuse it: one product fewer; within a few ulps of a fresh
    product)."""

    P: jax.Array
    gamma: jax.Array
    iterations: jax.Array
    error: jax.Array
    converged: jax.Array
    AP: jax.Array = None


class TangentialResult(NamedTuple):
    """q (n,): scaled shear; c: rigid slip over the step (given, or the multiplier
    under force control), scaled by R; iterations; error; converged; Aq (n,): the
    operator applied to the returned q (as `NormalResult.AP`: the caller's slip and
    energy terms reuse it)."""

    q: jax.Array
    c: jax.Array
    iterations: jax.Array
    error: jax.Array
    converged: jax.Array
    Aq: jax.Array = None


def cheap_or_costly(pred, cheap, costly, lanes=None):
    """``cheap()`` where pred holds, else ``costly()`` (callables of no argument returning
    the same pytree), computing the costly branch only where it is needed.

    lanes: None for a single evaluation (a `lax.cond`). Under `jax.vmap(...,
    axis_name=lanes)` (a batch, `transient.core.batched`) a per-lane cond would become a
    select that computes both branches with every operand broadcast to the batch, the
    shared kernel matrix G included (for the solvers' extra product below: (B, n, n) each
    iteration, a batched matrix-vector product instead of one matrix product, measured a
    third of the batch's step at 128 cells). There pred is reduced over the lanes
    (`lax.psum`): the costly branch, computed for the whole batch, only where some lane
    needs it; each lane takes its own branch's value, the floats of a per-lane cond,
    bitwise (tests/test_contact.py). (Against evaluations one by one, a batch's matrix
    products may round differently, ~1e-14 relative.)"""
    if lanes is None:
        return jax.lax.cond(pred, cheap, costly)
    need = jax.lax.psum(jnp.where(pred, 0, 1), lanes) > 0
    pick = lambda: jax.tree_util.tree_map(lambda a, b: jnp.where(pred, a, b), cheap(), costly())
    return jax.lax.cond(need, pick, cheap)


def _masked_mean(x, mask):
    m = jnp.sum(mask, dtype=x.dtype)
    return jnp.where(m > 0, jnp.sum(jnp.where(mask, x, 0.0)) / jnp.maximum(m, 1), 0.0)


# a residual this many machine epsilons of its terms' size is round-off (`_roundoff`)
_ROUNDOFF_EPS = 64.0


def _roundoff(Ax, b, mask):
    """The round-off level of a residual A x + b on mask: `_ROUNDOFF_EPS` epsilons of
    the largest term (a dense product's sum and the mean's removal lose a few digits)."""
    size = jnp.max(jnp.where(mask, jnp.abs(Ax) + jnp.abs(b), 0.0))
    return _ROUNDOFF_EPS * jnp.finfo(Ax.dtype).eps * size


def solve_normal_lcp(matvec, diag, h, W, dx, P0, *, tol=1e-10, max_iter=500, lanes=None):
    """Polonsky-Keer CG for the normal problem above.

    matvec: P (n,) -> A P (n,); diag: A's (constant) diagonal; h (n,); W: load (scaled, = dx sum P); dx: cell width;
    P0 (n,): warm start (any; made feasible here); lanes: the `jax.vmap` axis name when
    called in a batch of solves (`cheap_or_costly`), else None. Returns `NormalResult`.
    W <= 0 returns P = 0.
    """
    n = h.shape[0]
    Wpos = jnp.maximum(W, 0.0)
    # Feasible start: the warm start rescaled to the load; from nothing, the load on
    # the deepest point.
    P0 = jnp.maximum(P0, 0.0)
    s0 = dx * jnp.sum(P0)
    # (a select, not .at[].set: under vmap that is a scatter, which XLA runs as a loop
    # over the lanes, a tenth of a batch's step for a start used only from nothing)
    deepest = jnp.where(jnp.arange(n) == jnp.argmin(h), 1.0 / dx, 0.0)
    P0 = jnp.where(s0 > 0, P0 * (Wpos / jnp.where(s0 > 0, s0, 1.0)), deepest * Wpos)

    def body(state):
        P, AP, t, G_old, delta, it, _ = state
        S = P > 0
        g = AP + h
        g = g - _masked_mean(g, S)
        Gn = jnp.sum(jnp.where(S, g * g, 0.0))
        # the gap on the contact set is level to round-off: the solution, up to an
        # overlap. A conjugate step from a round-off residual is a step along noise
        # (t.A t ~ 1e-55, alpha ~ 1e16 measured): it wrecked the pressure of a rigid
        # rolling contact (A = c I, solved to round-off in one step) about once in 2000
        # steps, and the next step's zero length then read as convergence
        floor = Gn <= jnp.sum(S, dtype=g.dtype) * _roundoff(AP, h, S) ** 2
        t = jnp.where(S, g + delta * (Gn / jnp.where(G_old > 0, G_old, 1.0)) * t, 0.0)
        At = matvec(t)
        rt = At - _masked_mean(At, S)
        den = jnp.sum(jnp.where(S, rt * t, 0.0))
        # a non-positive curvature off the floor is a breakdown, not a solution: no step,
        # not converged, the conjugation restarted
        broke = ~(den > 0) & ~floor
        alpha = jnp.where((den > 0) & ~floor,
                          jnp.sum(jnp.where(S, g * t, 0.0)) / jnp.where(den > 0, den, 1.0), 0.0)
        Pc = jnp.where(S, P - alpha * t, 0.0)
        Pn = jnp.maximum(Pc, 0.0)
        # a conjugate step that clips every cell to zero (seen with a stiff, nearly
        # diagonal A) would "converge" on P = 0: take the Jacobi-scaled steepest step
        # instead (it keeps the sum over the contact set, so it cannot collapse) and
        # restart the conjugation
        collapsed = ~jnp.any(Pn > 0) & ~floor
        Pn = jnp.where(collapsed, jnp.maximum(jnp.where(S, P - g / diag, 0.0), 0.0), Pn)
        overlap = (Pn == 0.0) & (g < 0.0)
        any_ol = jnp.any(overlap)
        step = jnp.where(alpha > 0, alpha, 1.0 / diag)
        Pn = jnp.where(overlap, Pn - step * g, Pn)
        s = dx * jnp.sum(Pn)
        scale = Wpos / jnp.where(s > 0, s, 1.0)
        Pn = Pn * scale
        # A Pn: where the step was a plain conjugate step (nothing clipped, collapsed or
        # admitted: Pn = scale (P - alpha t)), by linearity from the products in hand,
        # A Pn = scale (A P - alpha A t); else one product more. The converging steps
        # are plain: one product per iteration instead of two
        plain = ~(collapsed | any_ol | jnp.any(Pc < 0.0))
        APn = cheap_or_costly(plain, lambda: scale * (AP - alpha * At), lambda: matvec(Pn), lanes)
        err = dx * jnp.sum(jnp.abs(Pn - P)) / jnp.where(Wpos > 0, Wpos, 1.0)
        err = jnp.where(broke, jnp.inf, err)
        # the conjugation restarts after any step that was not plain (a clip, an
        # admission, a collapse) or broke down: carried on over a changed set it gave a
        # step of ~1e-13 that read as convergence far from the solution (an independent
        # review: tests/test_contact.py, warm-started dense force-controlled solves)
        return Pn, APn, t, Gn, jnp.where(plain & ~broke, 1.0, 0.0), it + 1, err

    def cond(state):
        *_, it, err = state
        return (err > tol) & (it < max_iter)

    init = (P0, matvec(P0), jnp.zeros(n), jnp.array(1.0), jnp.array(0.0), jnp.array(0),
            jnp.array(jnp.inf))
    init = jax.lax.cond(Wpos > 0, lambda s: s, lambda s: s[:6] + (jnp.array(0.0),), init)
    P, AP, _, _, _, it, err = jax.lax.while_loop(cond, body, init)
    P = jnp.where(Wpos > 0, P, 0.0)
    # A P as the iteration carries it (a product, or after a plain step the update from
    # the products in hand: a few ulps from a fresh product), not one product more
    AP = jnp.where(Wpos > 0, AP, 0.0)
    S = P > 0
    gamma = _masked_mean(AP + h, S)   # the gap's mean on the contact (as the iteration's g)
    return NormalResult(P, gamma, it, err, err <= tol, AP)


def solve_tangential_box(matvec, diag, r, bound, dx, q0, *, c=None, T=None, c0=0.0,
                         tol=1e-10, max_iter=500, lanes=None):
    """Projected CG for the Coulomb box problem above.

    matvec: q -> A q; diag: A's (constant) diagonal; r (n,): the explicit part of the slip increment; bound (n,) >= 0:
    mu P (the traction bound; 0 outside contact); dx: cell width; q0 (n,): warm start.
    Exactly one of c (creepage control: the rigid slip over the step) or T (force
    control: dx sum q = T, c becomes the multiplier; c0 its warm start). lanes: as
    `solve_normal_lcp`. Returns `TangentialResult`; slip increment S = c + r - A q.
    """
    if (c is None) == (T is None):
        raise ValueError("solve_tangential_box: give exactly one of c (creepage) or T (force)")
    force = T is not None
    n = r.shape[0]
    lo, hi = -bound, bound
    scale = jnp.maximum(dx * jnp.sum(bound), 1e-300)

    def restore_force(q, free):
        # shift the free cells uniformly so that dx sum q = T (then clip)
        nf = jnp.sum(free, dtype=q.dtype)
        e = (T / dx - jnp.sum(q)) / jnp.maximum(nf, 1)
        return jnp.clip(jnp.where(free, q + e, q), lo, hi)

    q = jnp.clip(q0, lo, hi)
    if force:
        # restore the force on the warm start's free (stick) cells only: shifting cells that
        # sit on the bound would make them spuriously free, and the multiplier c (their mean
        # gradient) wrong when the iteration then stops at once
        interior = (q > lo) & (q < hi)
        q = restore_force(q, jnp.where(jnp.any(interior), interior, bound > 0))

    def grad(Aq, free, c_prev):
        g = Aq - r
        if force:
            cc = jnp.where(jnp.any(free), _masked_mean(g, free), c_prev)
        else:
            cc = c
        return g - cc, cc

    def body(state):
        q, Aq, t, G_old, delta, it, _, cc = state
        free = (q > lo) & (q < hi)
        g, cc = grad(Aq, free, cc)
        Gn = jnp.sum(jnp.where(free, g * g, 0.0))
        # a gradient at round-off on the free set: no conjugate step along noise, and a
        # non-positive curvature off it is a breakdown (as `solve_normal_lcp`)
        floor = Gn <= jnp.sum(free, dtype=g.dtype) * _roundoff(Aq, jnp.abs(r) + jnp.abs(cc), free) ** 2
        t = jnp.where(free, g + delta * (Gn / jnp.where(G_old > 0, G_old, 1.0)) * t, 0.0)
        if force:
            t = jnp.where(free, t - _masked_mean(t, free), 0.0)
        At = matvec(t)
        rt = At - _masked_mean(At, free) if force else At
        den = jnp.sum(jnp.where(free, rt * t, 0.0))
        broke = ~(den > 0) & ~floor & jnp.any(free)
        alpha = jnp.where((den > 0) & ~floor,
                          jnp.sum(jnp.where(free, g * t, 0.0)) / jnp.where(den > 0, den, 1.0), 0.0)
        qc = jnp.where(free, q - alpha * t, q)
        qn = jnp.clip(qc, lo, hi)
        # bound cells whose descent direction (-g) points into the box are released
        release = ((q >= hi) & (g > 0) | (q <= lo) & (g < 0)) & (bound > 0)
        any_rel = jnp.any(release)
        # PK's step for re-admitted cells; a Jacobi step when CG had nothing to do
        step = jnp.where(alpha > 0, alpha, 1.0 / diag)
        qn = jnp.where(release, jnp.clip(q - step * g, lo, hi), qn)
        plain = ~any_rel & jnp.all(qn == qc)
        if force:
            qr = restore_force(qn, (qn > lo) & (qn < hi))
            # the conjugate step keeps the force (t has no mean on the free cells): the
            # restoring shift is round-off there
            plain = plain & (jnp.max(jnp.abs(qr - qn)) <= _ROUNDOFF_EPS * jnp.finfo(q.dtype).eps
                             * jnp.maximum(jnp.max(jnp.abs(qn)), 1e-300))
            qn = qr
        # A qn: after a plain conjugate step (nothing clipped or released, the force's
        # shift at round-off) A q - alpha A t, from the products in hand (as
        # `solve_normal_lcp`: one product per iteration); else one product more
        Aqn = cheap_or_costly(plain, lambda: Aq - alpha * At, lambda: matvec(qn), lanes)
        err = dx * jnp.sum(jnp.abs(qn - q)) / scale
        err = jnp.where(broke, jnp.inf, err)
        # restart after a clip or a release, as in `solve_normal_lcp`
        return qn, Aqn, t, Gn, jnp.where(plain & ~broke, 1.0, 0.0), it + 1, err, cc

    def cond(state):
        it, err = state[5], state[6]
        return (err > tol) & (it < max_iter)

    c_init = jnp.asarray(c0 if force else c, dtype=r.dtype)
    init = (q, matvec(q), jnp.zeros(n), jnp.array(1.0), jnp.array(0.0), jnp.array(0),
            jnp.array(jnp.inf), c_init)
    q, Aq, _, _, _, it, err, cc = jax.lax.while_loop(cond, body, init)
    free = (q > lo) & (q < hi)
    _, cc = grad(Aq, free, cc)   # A q as carried (`solve_normal_lcp`'s AP likewise)
    return TangentialResult(q, cc, it, err, err <= tol, Aq)
