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

import os as _os
from importlib import import_module as _import_module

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
    _os.environ.setdefault("EQX_ON_ERROR", "nan")
    configure_xla()
    import jax

    jax.config.update("jax_enable_x64", True)
    if not compilation_cache or "jax_compilation_cache_dir" in _CONFIGURED:
        return
    _CONFIGURED.add("jax_compilation_cache_dir")
    folder = _os.environ.get("VISCOROLL_JAX_CACHE",
                            _os.path.join(_os.path.expanduser("~"), ".cache", "viscoroll", "jax"))
    if folder.lower() in ("", "0", "off", "none"):
        return
    try:
        _os.makedirs(folder, exist_ok=True)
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
#: (benchmarks/README.md, 2026-12-24): 0.20-0.21 -> 0.18-0.19 ms a step with diffrax,
#: 0.19-0.20 -> 0.15-0.16 ms for a bare scan over the step.
#:
#: - the concurrency-optimised scheduler off: it spreads independent kernels over
#:   threads, and the hand-over costs more than a kernel of 288 cells;
#: - XLA's tree-reduction rewriter off: it splits every sum over more than 32 values
#:   into a windowed partial sum and a second reduction (two kernels, one of them
#:   unfused; about 120 a step). Sums are then sequential: in float64 over at most a
#:   few thousand cells, a relative round-off of ~1e-13, far inside the solvers'
#:   tolerance;
#: - vectors of 512 bits preferred (LLVM's vectoriser; on a CPU with narrower registers,
#:   two or four of them a loop): the batch's kernels (a sweep's points in lockstep,
#:   `transient.core.batched`) are elementwise over (points, cells); measured
#:   (benchmarks/README.md, 2026-12-24, AMD EPYC with AVX-512), a 16-point chunk at 32 /
#:   128 cells a window 6.6 -> 5.5 ms / 19.3 -> 17.3 ms, and 8.2 -> 6.3 ms with XLA held
#:   to AVX2 (``--xla_cpu_max_isa=AVX2``); a single run's step 0.152 -> 0.148 ms;
#: - XLA's older loop emitters instead of its MLIR fusion emitters: the same kernels'
#:   speed, and XLA's compilation of a run's program 1.9 -> 1.1 s (what a cold run
#:   waits for).
XLA_CPU_FLAGS = ("--xla_cpu_enable_concurrency_optimized_scheduler=false",
                 "--xla_disable_hlo_passes=tree_reduction_rewriter",
                 "--xla_cpu_prefer_vector_width=512",
                 "--xla_cpu_use_fusion_emitters=false")
# options whose value is a comma-separated list: ours is merged into the user's list
_XLA_LISTS = ("--xla_disable_hlo_passes",)
# jaxlib releases the flags are tested with: XLA aborts the process on a flag it does not
# know, so another release runs with XLA's defaults
_XLA_TESTED = ((0, 10),)
_OFF = ("off", "0", "none", "false")


def _with_xla_options(flags: str) -> str:
    """``XLA_FLAGS`` with `XLA_CPU_FLAGS` added: an option the user set keeps the user's
    value, but for a list option (`_XLA_LISTS`), which gets ours appended."""
    toks = flags.split()
    for flag in XLA_CPU_FLAGS:
        name, value = flag.split("=", 1)
        i = next((k for k, t in enumerate(toks) if t.split("=", 1)[0] == name), None)
        if i is None:
            toks.append(flag)
        elif name in _XLA_LISTS:
            have = [v for v in toks[i].partition("=")[2].split(",") if v]
            if value not in have:
                toks[i] = f"{name}={','.join([*have, value])}"
    return " ".join(toks)


def configure_xla(enable: bool | None = None) -> bool:
    """Add `XLA_CPU_FLAGS` to ``XLA_FLAGS`` (process-wide: XLA reads it once, when JAX
    starts its backend). Returns whether ``XLA_FLAGS`` sets each of these options (ours,
    or the user's own value: the user's wins, but a list of disabled passes gets ours
    added).

    enable: None: on, unless ``VISCOROLL_XLA_FLAGS`` is "off"; True or False: as the
    process that sent a sweep's task had them (`transient.sweep`), so that its workers
    compile what it does. Nothing is added when off, for a jaxlib release the flags are
    not tested with (`_XLA_TESTED`), or when JAX's backend has started already (too late:
    the flags would not apply); a process that runs XLA's defaults then sets
    ``VISCOROLL_XLA_FLAGS=off``, so that the processes it starts (a sweep's workers) run
    them too: the same floats (an independent review found 7 of 19 variables of a Dask
    sweep differing otherwise)."""
    import sys

    flags = _os.environ.get("XLA_FLAGS", "")
    named = _with_xla_options(flags) == " ".join(flags.split())
    bridge = sys.modules.get("jax._src.xla_bridge")
    if bridge is not None and getattr(bridge, "backends_are_initialized", lambda: True)():
        if not named:
            _os.environ["VISCOROLL_XLA_FLAGS"] = "off"
        return named
    if enable is None:
        enable = _os.environ.get("VISCOROLL_XLA_FLAGS", "").lower() not in _OFF
    if not enable:
        _os.environ["VISCOROLL_XLA_FLAGS"] = "off"
        return named
    if _os.environ.get("VISCOROLL_XLA_FLAGS", "").lower() in _OFF:
        del _os.environ["VISCOROLL_XLA_FLAGS"]   # the sending process had them on
    if named:
        return True
    try:
        from importlib.metadata import version

        release = tuple(int(x) for x in version("jaxlib").split(".")[:2])
    except Exception:  # not installed as a distribution, or an odd version string
        return False
    if release not in _XLA_TESTED:
        return False
    _os.environ["XLA_FLAGS"] = _with_xla_options(flags)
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
        value = getattr(_import_module(f".{_LAZY[name]}", __name__), name)
    elif name == "__version__":
        value = _package_version()
    else:
        raise AttributeError(f"module 'transient' has no attribute {name!r}")
    globals()[name] = value  # found once; later look-ups do not come here
    return value


def __dir__():
    return sorted({*globals(), *__all__})
