"""The discrete model a transient step reads: operators, controls, layer laws.

Scaled units of `transient.core.kernels` (lengths over R, stresses over pi E*/2, loads
and forces per length over pi R E*/2), time in seconds; fixed (base) frame, grid of
n_grid cells of width dx centred at x_j = x0 + j dx, active window of n_win cells
(docs/model.md section 4). Built from a scenario by `transient.model.build_model`;
this module knows nothing of scenarios or files.
"""

from __future__ import annotations

import dataclasses

import jax
import numpy as np

from .layer import LayerLaw

__all__ = ["Model"]


def _static(**kw):
    """A meta field of a `jax.tree_util.register_dataclass` pytree: part of the
    treedef (hashed, static under jit), not a leaf."""
    return dataclasses.field(metadata=dict(static=True), **kw)


@jax.tree_util.register_dataclass
@dataclasses.dataclass(frozen=True, eq=False)
class Model:
    """Everything the time step needs (scaled units; see module docstring).

    Arrays: G (n_win, n_win) log kernel, applied as G_scale G + G_shift J (J the matrix
    of ones) where a batch sets them (its lanes of different cells and reference lengths
    share the G of one lane: `transient.batch.batch_models`; None for a single run:
    G as it is);
    tables t_tab (k,) [s], W_tab (k,) scaled load, V_tab (k,) V/R [1/s],
    Tc_tab (k,) scaled tangential force or slip velocity over R [1/s].
    Scalars: G_scale, G_shift (or None), dx, x0 (grid origin), beta, mu.
    Layer: normal, shear (`transient.core.layer.LayerLaw`: the scaled Prony constants as
    arrays, the branch count a static shape, the integration rule static).
    Static: coupled (shear acts on the pressure), n_grid, n_win, force_control, tol,
    max_iter.

    A JAX pytree (a frozen dataclass registered with `jax.tree_util.register_dataclass`:
    the arrays and scalars are its leaves, the static fields its treedef);
    `dataclasses.replace` makes a changed copy.
    """

    G: jax.Array
    G_scale: float | None
    G_shift: float | None
    t_tab: jax.Array
    W_tab: jax.Array
    V_tab: jax.Array
    Tc_tab: jax.Array
    dx: float
    x0: float
    beta: float
    mu: float
    normal: LayerLaw
    shear: LayerLaw
    coupled: bool = _static()
    n_grid: int = _static()
    n_win: int = _static()
    force_control: bool = _static()
    tol: float = _static()
    max_iter: int = _static()

    @property
    def x_grid(self) -> np.ndarray:
        """Cell centres of the grid, scaled by R (n_grid,)."""
        return float(self.x0) + float(self.dx) * np.arange(self.n_grid)
