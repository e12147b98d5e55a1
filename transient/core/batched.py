"""Many operating points advanced in lockstep: one diffrax solve whose state holds B points.

The same step as a single run (`transient.core.stepper.step`, the physics of
docs/model.md section 4, fixed frame, scaled units; its energy terms not booked: a batch
reports none, `step`'s ``energy``), `jax.vmap`-ed over the points *inside*
the diffrax solver, so that diffrax's own control flow (the step loop, the saving) is
traced and compiled once, unbatched, instead of being vmapped per point (that made every
branch a select and the compilation twice that of a single run, measured:
benchmarks/bench_sweep.py).

Time: diffrax integrates over the lockstep step index k (dimensionless, k = 0..n_steps);
point i's physical times are t_i = t0_i + dt_i k [s], the same floats as
`run_chunk`'s ts = t0 + dt arange(n + 1). A point steps while its step ends by its
t_stop_i (within half a step) and it has not failed (`Diagnostics.failed` != 0 freezes
it at the failing step's state, as `run_chunk`'s event stops it); a lockstep step with no
live point is skipped (`lax.cond` on an unbatched predicate: no work).

Shared kernel: the points share G (n_win, n_win), each applying G_scale G + G_shift J
(`transient.core.model.Model`; `transient.batch.batch_models`: cells of different widths
and reference lengths); then every normal and tangential CG iteration's products of the
batch are one (B, n_win) x (n_win, n_win) matrix product.
"""

from __future__ import annotations

import dataclasses

import diffrax
import equinox as eqx
import jax
import jax.numpy as jnp

from .model import Model
from .stepper import Failure, State, step

__all__ = ["BatchStep", "run_batch_chunk"]

# the vmap's axis name: the solvers reduce their one-product branch over it
# (`transient.core.contact.cheap_or_costly`)
LANES = "lanes"


def _step_batch(models: Model, G, t0, t1, y: State) -> State:
    """vmap of `step` over the batch (models, y: leaves (B, ...); t0, t1: (B,) [s]);
    G (n_win, n_win) shared by all points (each applies its G_scale, G_shift)."""
    def one(m, a, b, yi):
        return step(dataclasses.replace(m, G=G), a, b, yi, lanes=LANES, energy=False)

    return jax.vmap(one, axis_name=LANES)(models, t0, t1, y)


class BatchStep(diffrax.AbstractSolver):
    """A diffrax solver (its supported extension point for custom solvers) that advances
    the batch of points (module docstring) by one lockstep step; args = (t0, dt, t_stop),
    each (B,) [s]. The ODE term is unused: the layer is integrated inside `step`."""

    models: Model
    G: jax.Array
    term_structure = diffrax.AbstractTerm
    interpolation_cls = diffrax.LocalLinearInterpolation

    def order(self, terms):
        return 1 if self.models.normal.rule == "backward_euler" else 2

    def init(self, terms, t0, t1, y0, args):
        return None

    def step(self, terms, k0, k1, y0, args, solver_state, made_jump):
        t_base, dt, t_stop = args
        t0, t1 = t_base + dt * k0, t_base + dt * k1   # run_chunk's floats
        live = (t1 <= t_stop + 0.5 * (t1 - t0)) & (y0.diag.failed == Failure.NONE)
        # y0 as diffrax holds it (every leaf promoted to float64): cast the step's integer
        # diagnostics back into it exactly
        like = lambda y: jax.tree_util.tree_map(lambda a, b: a.astype(b.dtype), y, y0)

        def advance(y):
            y1 = like(_step_batch(self.models, self.G, t0, t1, y))
            keep = lambda a, b: jnp.where(live.reshape(live.shape + (1,) * (a.ndim - 1)), a, b)
            return jax.tree_util.tree_map(keep, y1, y)

        y1 = jax.lax.cond(jnp.any(live), advance, lambda y: y, y0)
        return y1, None, dict(y0=y0, y1=y1), None, diffrax.RESULTS.successful

    def func(self, terms, t0, y0, args):
        return jax.tree_util.tree_map(jnp.zeros_like, y0)


def _series(t, y, args):
    return dict(xc=y.xc, diag=y.diag)


@eqx.filter_jit
def run_batch_chunk(models: Model, G, y0: State, t0, dt, t_stop, n_steps: int):
    """Advance a batch of B points n_steps lockstep steps (module docstring).

    models, y0: `Model` and `State` pytrees with leaves stacked to (B, ...) (the static
    fields equal); G: the shared (n_win, n_win) kernel; t0, dt, t_stop: (B,)
    float64 [s]: each point's chunk start, step and end time; n_steps: static.
    Returns (y_end, series): series a dict of (B, n_steps) arrays (xc, and diag: a
    `Diagnostics`, typed); rows of a point after its t_stop, or after its failure (the
    failing step's row repeated), are to be dropped by the caller.
    """
    ks = jnp.arange(n_steps + 1, dtype=jnp.float64)
    sol = diffrax.diffeqsolve(
        diffrax.ODETerm(lambda t, y, args: y),
        BatchStep(models, G),
        t0=ks[0], t1=ks[-1], dt0=None, y0=y0, args=(t0, dt, t_stop),
        saveat=diffrax.SaveAt(subs=[diffrax.SubSaveAt(steps=True, fn=_series),
                                    diffrax.SubSaveAt(t1=True)]),
        stepsize_controller=diffrax.StepTo(ts=ks),
        max_steps=n_steps,
        throw=False,
    )
    series, final = sol.ys
    y_end = jax.tree_util.tree_map(lambda a: a[-1], final)
    y_end = y_end._replace(diag=y_end.diag.typed())
    # (n_steps, B, ...) -> (B, n_steps, ...)
    series = jax.tree_util.tree_map(lambda a: jnp.moveaxis(a, 0, 1), series)
    return y_end, dict(series, diag=series["diag"].typed())
