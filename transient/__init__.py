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

__all__ = [*_LAZY, "__version__", "configure_jax", "configure_xla", "XLA_CPU_FLAGS"]


def configure_jax(*, compilation_cache: bool = True) -> None:
    """Set JAX up for the simulator (idempotent):

    - ``jax_enable_x64``: float64 throughout (the solvers' tolerances need it);
    - ``EQX_ON_ERROR=nan`` unless the user set it: runtime checks inside equinox and
      diffrax report by NaN instead of a host callback, so that a compiled chunk has
      no callback and the persistent cache can keep it (a NaN in a step stops the run
      with a `SimulationError`). Equinox reads it when it is first imported: call this
      before importing `transient.model` & co. to have it (the CLI does);
    - XLA's CPU options `XLA_CPU_FLAGS` in ``XLA_FLAGS`` (`configure_xla`), before JAX
      starts its backend;
    - JAX's persistent compilation cache in ``VISCOROLL_JAX_CACHE`` (default
      ``~/.cache/viscoroll/jax``; "off" disables it): compilation is most of what a
      short run waits for. ``compilation_cache=False`` leaves JAX's setting as it is.
      The keys do not depend on the folder's path (XLA's own caches are off), so a
      copied or moved cache still hits.
    """
    os.environ.setdefault("EQX_ON_ERROR", "nan")
    configure_xla()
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

#: XLA options of the CPU backend that `configure_xla` adds to ``XLA_FLAGS``. The step is
#: hundreds of small kernels (a few hundred cells each: docs/transient.md), so what
#: costs is per kernel, not arithmetic. Measured on the start-up at 128 cells in contact
#: (benchmarks/README.md): 0.18 -> 0.15 ms a step.
#:
#: - the concurrency-optimised scheduler off: it spreads independent kernels over
#:   threads, and the hand-over costs more than a kernel of 288 cells (-8 %);
#: - XLA's tree-reduction rewriter off: it splits every sum over more than 32 values
#:   into a windowed partial sum and a second reduction (two kernels, one of them
#:   unfused; about 120 a step). Sums are then sequential: in float64 over at most a
#:   few thousand cells, a relative round-off of ~1e-13, far inside the solvers'
#:   tolerance.
XLA_CPU_FLAGS = ("--xla_cpu_enable_concurrency_optimized_scheduler=false",
                 "--xla_disable_hlo_passes=tree_reduction_rewriter")
# jaxlib releases the flags are tested with: XLA aborts the process on a flag it does not
# know, so another release runs with XLA's defaults
_XLA_TESTED = ((0, 10),)


def configure_xla() -> bool:
    """Add `XLA_CPU_FLAGS` to ``XLA_FLAGS`` (process-wide: XLA reads it once, when JAX
    starts its backend). Returns whether ``XLA_FLAGS`` names each of these options (ours,
    or the user's own setting of it: the user's wins). Nothing is added when
    ``VISCOROLL_XLA_FLAGS`` is "off", when JAX's backend has started already (too late:
    the flags would not apply, and the compiled-program cache's key must say what the
    programs were compiled with), or for a jaxlib release the flags are not tested with
    (`_XLA_TESTED`)."""
    import sys

    flags = os.environ.get("XLA_FLAGS", "")
    names = [f.split("=")[0] for f in XLA_CPU_FLAGS]
    if all(n in flags for n in names):
        return True
    if os.environ.get("VISCOROLL_XLA_FLAGS", "").lower() in ("off", "0", "none", "false"):
        return False
    bridge = sys.modules.get("jax._src.xla_bridge")
    if bridge is not None and getattr(bridge, "backends_are_initialized", lambda: True)():
        return False
    try:
        from importlib.metadata import version

        release = tuple(int(x) for x in version("jaxlib").split(".")[:2])
    except Exception:  # not installed as a distribution, or an odd version string
        return False
    if release not in _XLA_TESTED:
        return False
    new = [f for f, n in zip(XLA_CPU_FLAGS, names) if n not in flags]
    os.environ["XLA_FLAGS"] = " ".join([flags, *new]).strip()
    return True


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
