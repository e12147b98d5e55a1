"""transient: the fixed-frame time-domain simulator (JAX + diffrax).

Integrates the layer's Maxwell equations (paper eq. 1.7) on a grid of base material
points while the cylinder moves, solving the normal contact and the stick/slip
problem at each step (MODEL.md section 4); checks the steady state against `steady`.

Modules: `scenario` (TOML input, validation), `kernels` (influence operators),
`contact` (per-step solvers), `model` (discretisation), `stepper` (the step and the
diffrax solver), `runner` (chunked runs: `simulate`), `output` (HDF5), `check` (vs steady),
`cli` (the `viscoroll` command). The JAX-based names are imported on first use, so
that reading scenarios and files does not start JAX.
"""

import os
from importlib import import_module

# Runtime checks inside equinox/diffrax report by NaN instead of a host callback, so
# that the compiled chunk has no callbacks and JAX's persistent compilation cache can
# keep it between runs (transient.model); a NaN in a step stops the run with a
# SimulationError (transient.stepper's NaN check). A user's own setting wins.
os.environ.setdefault("EQX_ON_ERROR", "nan")

from .output import FIELDS, SERIES, Run, RunExistsError, RunWriter, read_run
from .scenario import Numerics, Output, Scenario, ScenarioError, load_scenario, parse_scenario

try:
    from importlib.metadata import version as _version

    __version__ = _version("viscoroll")
except Exception:  # not installed (running from a checkout)
    __version__ = "0.1.0"

_LAZY = {
    "simulate": "runner", "RunResult": "runner", "SimulationError": "runner",
    "build_model": "model", "Model": "model", "Discretisation": "model",
    "State": "stepper", "step": "stepper", "ContactStep": "stepper", "run_chunk": "stepper",
    "initial_state": "stepper", "LayerLaw": "layer",
    "check_run": "check", "check_result": "check", "CheckReport": "check",
}

__all__ = [
    "FIELDS", "SERIES", "Run", "RunExistsError", "RunWriter", "read_run",
    "Numerics", "Output", "Scenario", "ScenarioError", "load_scenario", "parse_scenario",
    *_LAZY, "__version__",
]


def __getattr__(name):
    if name in _LAZY:
        return getattr(import_module(f".{_LAZY[name]}", __name__), name)
    raise AttributeError(f"module 'transient' has no attribute {name!r}")
