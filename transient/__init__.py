"""transient: the fixed-frame time-domain simulator (JAX + diffrax).

Integrates the layer's law (the paper's Maxwell element, eq. 1.7, or a Prony series per
direction) on a grid of base material points while the cylinder moves, solving the
normal contact and the stick/slip problem at each step (docs/model.md section 4); checks
the steady state against `steady`.

Layers: `core/` is the pure numerical core (`kernels`: influence operators, `contact`:
per-step solvers, `layer`: the layer's law over a step, `model`: the discrete model,
`stepper`: the step and its diffrax driver), importing no I/O and no tool. Around it:
input/output (`scenario`: TOML input and validation, `output`: HDF5 run files), the
bridge from a scenario to the core (`model.build_model`: the `Model` and its `Grid`)
and the run loop (`runner`: `simulate`, `run_to_file`; results scaled in memory, one
conversion to SI for the file and the SI views), and the tools (`check` vs steady,
`validity`, `study`, `batch` and `sweep`, `plot`, `cli`: the `viscoroll` command).
Every public name is imported on first use (PEP 562): `import transient` loads nothing
heavy, reading scenarios needs numpy only, reading files h5py, and only the JAX-based
names start JAX.

Importing the package changes nothing global: no environment variable, no JAX
setting. `configure_jax` does, explicitly; the CLI calls it before JAX is imported,
and `build_model`, `simulate` and `run_to_file` call it.
"""

import os
from importlib import import_module

_LAZY = {
    "Numerics": "scenario", "Output": "scenario", "Scenario": "scenario",
    "ScenarioError": "scenario", "load_scenario": "scenario", "parse_scenario": "scenario",
    # h5py on first use: `viscoroll steady` needs neither it nor JAX
    "FIELDS": "output", "SERIES": "output", "Run": "output", "RunExistsError": "output",
    "RunBusyError": "output", "RunWriter": "output", "read_run": "output",
    "run_to_file": "runner", "RunFileResult": "runner", "RunInterrupted": "runner",
    "estimate_run": "runner", "RunEstimate": "runner",
    "simulate": "runner", "RunResult": "runner", "SimulationError": "runner",
    "build_model": "model", "Model": "model", "Grid": "model", "Discretisation": "model",
    "State": "core.stepper", "step": "core.stepper", "ContactStep": "core.integrate", "run_chunk": "core.integrate",
    "initial_state": "core.stepper", "Diagnostics": "core.stepper", "Failure": "core.stepper", "LayerLaw": "core.layer",
    "check_run": "check", "check_result": "check", "CheckReport": "check",
}

__all__ = [*_LAZY, "__version__", "configure_jax"]


def configure_jax(*, compilation_cache: bool = True) -> None:
    """Set JAX up for the simulator (idempotent):

    - ``jax_enable_x64``: float64 throughout (the solvers' tolerances need it);
    - ``EQX_ON_ERROR=nan`` unless the user set it: runtime checks inside equinox and
      diffrax report by NaN instead of a host callback, so that a compiled chunk has
      no callback and the persistent cache can keep it (a NaN in a step stops the run
      with a `SimulationError`). Equinox reads it when it is first imported: call this
      before importing `transient.model` & co. to have it (the CLI does);
    - JAX's persistent compilation cache in ``VISCOROLL_JAX_CACHE`` (default
      ``~/.cache/viscoroll/jax``; "off" disables it): compilation is most of what a
      short run waits for. ``compilation_cache=False`` leaves JAX's setting as it is.
      The keys do not depend on the folder's path (XLA's own caches are off), so a
      copied or moved cache still hits.
    """
    os.environ.setdefault("EQX_ON_ERROR", "nan")
    import jax

    jax.config.update("jax_enable_x64", True)
    if not compilation_cache or "jax_compilation_cache_dir" in _CONFIGURED:
        return
    _CONFIGURED.add("jax_compilation_cache_dir")
    folder = os.environ.get("VISCOROLL_JAX_CACHE",
                            os.path.join(os.path.expanduser("~"), ".cache", "viscoroll", "jax"))
    if folder.lower() in ("", "0", "off", "none"):
        return
    try:
        os.makedirs(folder, exist_ok=True)
    except OSError:
        return
    jax.config.update("jax_compilation_cache_dir", folder)
    jax.config.update("jax_persistent_cache_min_compile_time_secs", 0.5)
    # JAX writes the cache folder's path into the compile options (XLA's GPU autotune
    # cache by default) and hashes them into every key: a copied or moved cache
    # (another HOME, a CI cache, a benchmark's copy) then missed everything and
    # compiled again (measured: 8 s on a "warm" Carter run). With none of XLA's
    # caches the keys do not depend on where the folder is.
    jax.config.update("jax_persistent_cache_enable_xla_caches", "none")


_CONFIGURED: set = set()


def _package_version() -> str:
    """The installed distribution's version (importlib.metadata: ~50 ms, so on first use)."""
    try:
        from importlib.metadata import version

        return version("viscoroll")
    except Exception:  # not installed (running from a checkout)
        return "0.1.0"


def __getattr__(name):
    if name in _LAZY:
        value = getattr(import_module(f".{_LAZY[name]}", __name__), name)
    elif name == "__version__":
        value = _package_version()
    else:
        raise AttributeError(f"module 'transient' has no attribute {name!r}")
    globals()[name] = value  # found once; later look-ups do not come here
    return value


def __dir__():
    return sorted({*globals(), *__all__})
