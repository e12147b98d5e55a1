"""diffrax driving the time step over a chunk of steps (`run_chunk`, `chunk`).

Frame and units as `transient.core.stepper` (fixed frame, scaled units, time in
seconds). The step itself (`transient.core.stepper.step`) is a custom diffrax solver
(`ContactStep`); the step times are given exactly (`diffrax.StepTo`).

This is the only module of the package that imports diffrax and equinox: a run whose
chunk program comes from the exported-program cache (`transient.compiled`) never
imports it, so that such a process pays neither library's import (about 1 s).
"""

from __future__ import annotations

import diffrax
import equinox as eqx
import jax
import jax.numpy as jnp

from .model import Model
from .stepper import Failure, State, step

__all__ = ["ContactStep", "run_chunk", "chunk"]

# The step under its own jit: diffrax traces the solver's step four times while it
# builds the loop (the state's shape, then the loop body); jit traces `step` once and
# reuses its jaxpr for the others (the call is inlined when XLA compiles the chunk).
# Measured on the Carter start-up: the chunk's trace and lowering 2.3 s -> 1.5 s.
_step = jax.jit(step)


class ContactStep(diffrax.AbstractSolver):
    """A diffrax solver whose step is the contact-constrained implicit step
    (`transient.core.stepper.step`; diffrax's supported extension point for custom
    solvers). The ODE term is unused: the layer's equations are integrated inside
    `step`."""

    model: Model
    term_structure = diffrax.AbstractTerm
    interpolation_cls = diffrax.LocalLinearInterpolation

    def order(self, terms):
        return 1 if self.model.normal.rule == "backward_euler" else 2

    def init(self, terms, t0, t1, y0, args):
        return None

    def step(self, terms, t0, t1, y0, args, solver_state, made_jump):
        # args = t_stop: steps that end after it leave the state as it is
        live = t1 <= args + 0.5 * (t1 - t0)
        # y0 as diffrax holds it (every leaf promoted to float64): the step's integer
        # diagnostics are stored in it exactly, `run_chunk` types them back
        like = lambda y: jax.tree_util.tree_map(lambda a, b: a.astype(b.dtype), y, y0)
        y1 = jax.lax.cond(live, lambda y: like(_step(self.model, t0, t1, y)), lambda y: y, y0)
        return y1, None, dict(y0=y0, y1=y1), None, diffrax.RESULTS.successful

    def func(self, terms, t0, y0, args):
        return jax.tree_util.tree_map(jnp.zeros_like, y0)


def _series(t, y, args):
    return dict(t=t, xc=y.xc, diag=y.diag, energy=y.energy)


def _fields(t, y, args):
    return dict(P=y.P, q=y.q, zn=y.zn, zt=y.zt)


def _failed(t, y, args, **kwargs):
    return y.diag.failed != Failure.NONE


def chunk(model: Model, y0: State, t0, dt, t_stop, snap_every, n_steps: int, n_snap: int):
    """`run_chunk` with the snapshot cadence traced: snap_every (int32 scalar, traced)
    steps between field snapshots, n_snap (static) snapshots held (those after the
    chunk's last step repeat its end and are junk). One program then serves every
    cadence of a size class (`transient.compiled` pads n_steps and n_snap to buckets).
    The snapshot times are the step times themselves (a gather of them), so that the
    result equals `run_chunk`'s with field_every = snap_every bit for bit."""
    ts = t0 + dt * jnp.arange(n_steps + 1, dtype=jnp.float64)
    idx = jnp.minimum(snap_every * jnp.arange(1, n_snap + 1, dtype=jnp.int32), n_steps)
    fts = ts[idx]  # within [t0, t1], non-decreasing (diffrax's requirements on SaveAt.ts)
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
    y_end = y_end._replace(diag=y_end.diag.typed())
    series = dict(series, diag=series["diag"].typed())  # (rows after the last step: junk)
    return y_end, series, fields


@eqx.filter_jit
def run_chunk(model: Model, y0: State, t0, dt, t_stop, n_steps: int, field_every: int):
    """Advance n_steps steps of dt from t0 [s] with diffrax (t0, dt, t_stop: float64
    scalars, traced; n_steps, field_every: static). The step times are given exactly
    (`diffrax.StepTo`); steps that end after t_stop are no-ops, so that every chunk
    of a run, the last included, has one compiled shape.

    Returns (y_end, series, fields): series is a dict of per-step arrays (t, xc,
    energy (n_steps, len(ENERGY_NAMES)), and diag: a `Diagnostics` of (n_steps,)
    arrays; rows for steps ending after t_stop or after a failure are to be dropped
    by the caller); fields a dict (P, q, zn, zt: (n_steps // field_every, n_grid)) at
    every field_every-th step. A failing step stops the chunk (a diffrax Event) with
    its `Failure` code in ``diag.failed``.
    """
    return chunk(model, y0, t0, dt, t_stop, jnp.asarray(field_every, jnp.int32), n_steps,
                 n_steps // field_every)
