"""transient.core: the simulator's pure numerical core (docs/model.md section 4).

Influence operators (`kernels`), the per-step contact solvers (`contact`), the layer's
law over a step (`layer`), the discrete model (`model`), the time step (`stepper`)
and its diffrax driver (`integrate`: `ContactStep`, `run_chunk`, imported on first
use, so that a run from the exported-program cache imports neither diffrax nor
equinox). Scaled units, fixed frame. The core imports neither the input/output modules (`transient.scenario`, `transient.output`) nor the user-facing
tools (`check`, `study`, `validity`, `plot`, `cli`, `sweep`); `tests/test_layering.py`
keeps it so. It does import JAX: `transient.configure_jax()` (float64) is the caller's.
"""

from .contact import NormalResult, TangentialResult, solve_normal_lcp, solve_tangential_box
from .kernels import beta_operator, default_reference_length, log_kernel_matrix
from .layer import LayerLaw
from .model import Model
from .stepper import Diagnostics, Failure, State, initial_state, step, stick_mask

__all__ = [
    "NormalResult", "TangentialResult", "solve_normal_lcp", "solve_tangential_box",
    "beta_operator", "default_reference_length", "log_kernel_matrix",
    "LayerLaw", "Model",
    "ContactStep", "Diagnostics", "Failure", "State", "initial_state", "run_chunk", "step",
    "stick_mask",
]


def __getattr__(name):
    if name in ("ContactStep", "run_chunk"):
        from . import integrate

        return getattr(integrate, name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
