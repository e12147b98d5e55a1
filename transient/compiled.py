"""A disk cache of exported chunk programs: a second run of the same size class
neither imports diffrax nor re-traces or re-lowers the step.

`run_chunk_cached(model, y0, t0, dt, t_stop, n_steps, field_every)` has the signature
and the results of `transient.core.integrate.run_chunk`. It runs
`transient.core.integrate.chunk` (the snapshot cadence traced) on shapes rounded up to
buckets (`bucket`: at most 25 % more, so that scenarios of one size class share one
program, issue 11 item 1): the chunk's step count (the steps past the chunk's end are
no-ops: its stop time is passed as the chunk's end), the number of field snapshots
(the extra ones are dropped) and the control tables (padded in front, before t = 0,
with their first value: the same segment and weights for every t >= 0). The grid's
bucket is `transient.model.build_model`'s (a longer grid of virgin layer beyond the
travel). The results equal the unpadded `run_chunk`'s bit for bit
(tests/test_compiled.py).

It flattens the arguments' pytree ``(model, y0, t0, dt, t_stop, snap_every)``: the
array leaves become the inputs of a function of flat arrays, exported once per key
with ``jax.export.export(jax.jit(...))`` and serialised to ``<compilation
cache>/exported/`` (the folder `transient.configure_jax` gives JAX's persistent
compilation cache), with the output treedef pickled alongside. The key holds
everything that defines the program and is not an input array: the input treedef (the
static fields of `Model` and the layer laws, the structure of the state, whatever it
is), the non-array leaves, the arrays' shapes and dtypes, the bucketed step and
snapshot counts, the package version and a digest of its sources, the jax, jaxlib,
diffrax and equinox versions (from the installed packages' metadata: a hit imports
neither library), the x64 flag, ``EQX_ON_ERROR`` and the backend. Beside it, this
machine's compiled executable (``chunk-<key>-<machine>.xla``: `jax.experimental.
serialize_executable`, the machine a digest of jaxlib, the backend and the processor's
model and flags). On a hit that executable is loaded and called: nothing of diffrax is
imported or traced, nothing lowered or compiled (measured on the Carter start-up: the
chunk ready in 0.4 s, against 1.0 s for lowering ``Exported.call`` and loading XLA's
executable from JAX's persistent cache; the whole warm run 1.4 s against 2.0 s). Without
the executable (another machine, a first run) the exported program is compiled and its
executable written. Those compiles never come from JAX's persistent cache (an
executable loaded from it serialises without its kernels: `_FRESH`), and a loaded
executable that fails at its call is removed and compiled again.

The program is generic over the pytree structure of the state (no field list here):
the input treedef is part of the key, the output treedef is stored with the program.

Any failure to export, write, read or deserialise falls back to the plain
`run_chunk` (logged once per process). ``VISCOROLL_EXPORT_CACHE=off`` disables the
cache (another value names its folder); so does a switched-off compilation cache
(``VISCOROLL_JAX_CACHE=off``) unless ``VISCOROLL_EXPORT_CACHE`` names a folder.
`STATS` counts, per process: "hit" (from disk), "miss" (exported and written),
"memory" (the program of an earlier chunk of this process), "compiled" (XLA compiled
the program here: no executable of this machine on disk), "fallback".
"""

from __future__ import annotations

import dataclasses
import hashlib
import logging
import os
import pickle

import jax
import numpy as np

__all__ = ["run_chunk_cached", "program_cached", "cache_folder", "bucket", "window_bucket", "STATS"]

_LOG = logging.getLogger(__name__)
STATS = {"hit": 0, "miss": 0, "memory": 0, "fallback": 0, "compiled": 0}
_PROGRAMS: dict = {}   # key -> (compiled call of the chunk program, out treedef)
_WARNED: list = []
_FROM_FILE: dict = {}  # id(executable) -> its `.xla` file, for the executables loaded from one
FORMAT = 2             # bump when the file layout changes


def bucket(n: int) -> int:
    """n rounded up to a shape bucket: n itself up to 4, else the smallest m 2^k >= n
    with m in 4..7 (4, 5, 6, 7, 8, 10, 12, 14, 16, 20, ...: at most 25 % more)."""
    n = int(n)
    if n <= 4:
        return max(n, 0)
    k = (n - 1).bit_length() - 3   # 2^(k+2) < n <= 2^(k+3)
    m = -(-n // (1 << k))          # ceil(n / 2^k), in 5..8
    return m << k


def window_bucket(n: int) -> int:
    """The active window's cell count n rounded up to a finer bucket than `bucket`: n
    itself up to 16, else the smallest even m 2^k >= n with m in 8..15 (..., 128, 144,
    160, 176, ..., 256, 288, 320, ...: at most 12.5 % more). The window sets the cost of
    every contact iteration (dense n x n products), the grid only the layer's work."""
    n = int(n)
    if n <= 16:
        return max(n + n % 2, 0)
    k = (n - 1).bit_length() - 4   # 2^(k+3) < n <= 2^(k+4)
    m = -(-n // (1 << k))          # ceil(n / 2^k), in 9..16
    return m << k


def _run_chunk(*args):
    """The plain jit path (imports diffrax: only on a miss or a fallback)."""
    from .core.integrate import run_chunk

    return run_chunk(*args)


def _versions() -> str:
    """The libraries' versions from their metadata (importing diffrax and equinox
    would cost about 1 s)."""
    if not _VERSIONS:
        from importlib.metadata import PackageNotFoundError, version

        parts = []
        for name in ("jax", "jaxlib", "diffrax", "equinox"):
            try:
                parts.append(f"{name}={version(name)}")
            except PackageNotFoundError:
                parts.append(f"{name}=?")
        _VERSIONS.append(" ".join(parts))
    return _VERSIONS[0]


_VERSIONS: list = []


def cache_folder() -> str | None:
    """The folder of exported programs, or None when the cache is off:
    ``VISCOROLL_EXPORT_CACHE`` ("off" disables the cache, another value is the folder),
    else ``exported/`` in JAX's persistent compilation cache (`transient.configure_jax`)."""
    env = os.environ.get("VISCOROLL_EXPORT_CACHE", "")
    if env.lower() in ("0", "off", "no", "false", "none"):
        return None
    if env:
        return env
    base = jax.config.jax_compilation_cache_dir
    if not base:
        return None
    return os.path.join(base, "exported")


def _is_array(x) -> bool:
    return isinstance(x, (jax.Array, np.ndarray, np.generic))


_SOURCE: list = []


def _source_digest() -> str:
    """Digest of this package's sources (transient/*.py, transient/core/*.py): a checkout with another step
    (same version number, other code) must not find this one's programs."""
    if not _SOURCE:
        here = os.path.dirname(os.path.abspath(__file__))
        h = hashlib.sha256()
        for folder in (here, os.path.join(here, "core")):
            for name in sorted(os.listdir(folder)):
                if name.endswith(".py"):
                    with open(os.path.join(folder, name), "rb") as f:
                        h.update(os.path.relpath(os.path.join(folder, name), here).encode()
                                 + b"\0" + f.read())
        _SOURCE.append(h.hexdigest()[:16])
    return _SOURCE[0]


def _key(treedef, leaves, n_steps: int, n_snap: int) -> str:
    """Hex digest of everything that defines the compiled chunk (module docstring)."""
    from . import __version__

    parts = [f"format={FORMAT}", f"viscoroll={__version__}", f"source={_source_digest()}",
             f"jax={jax.__version__}", _versions(),
             f"x64={bool(jax.config.jax_enable_x64)}",
             f"eqx_on_error={os.environ.get('EQX_ON_ERROR', '')}",
             f"backend={jax.default_backend()}", f"n_steps={int(n_steps)}",
             f"n_snap={int(n_snap)}", f"tree={treedef}"]
    for x in leaves:
        if _is_array(x):
            parts.append(f"a{tuple(np.shape(x))}{np.dtype(x.dtype)}"
                         f"w{bool(getattr(x, 'weak_type', False))}")
        else:
            parts.append(f"s{type(x).__name__}:{x!r}")
    return hashlib.sha256("\n".join(parts).encode()).hexdigest()[:32]


def _split(leaves):
    """(positions of the array leaves, the arrays)."""
    pos = [i for i, x in enumerate(leaves) if _is_array(x)]
    return pos, [leaves[i] for i in pos]


def _export(treedef, leaves, pos, arrays, n_steps, n_snap):
    """Export the chunk as a function of the flat array leaves; (Exported, out treedef)."""
    from .core.integrate import chunk

    out_tree = []

    def flat_chunk(*arrs):
        full = list(leaves)
        for i, a in zip(pos, arrs):
            full[i] = a
        model, y0, t0, dt, t_stop, snap_every = jax.tree_util.tree_unflatten(treedef, full)
        out = chunk(model, y0, t0, dt, t_stop, snap_every, n_steps, n_snap)
        flat, tree = jax.tree_util.tree_flatten(out)
        out_tree.append(tree)
        return flat

    specs = [jax.ShapeDtypeStruct(np.shape(a), a.dtype,
                                  weak_type=bool(getattr(a, "weak_type", False))) for a in arrays]
    exp = jax.export.export(jax.jit(flat_chunk))(*specs)
    return exp, out_tree[-1]


def _read(path):
    """(blob, out treedef) of a program file of ours (the format checked)."""
    with open(path, "rb") as f:
        blob = pickle.load(f)
    if blob.get("format") != FORMAT:
        raise ValueError(f"{path}: format {blob.get('format')!r}, expected {FORMAT}")
    return blob, pickle.loads(blob["out_tree"])


def _write(path, blob):
    """Pickle blob to path atomically: a reader sees the old file or the whole new one."""
    os.makedirs(os.path.dirname(path), exist_ok=True)
    tmp = f"{path}.{os.getpid()}.tmp"
    with open(tmp, "wb") as f:
        pickle.dump(blob, f, protocol=pickle.HIGHEST_PROTOCOL)
    os.replace(tmp, path)


def _exported(blob, out_tree, path):
    """The exported program of a `.jaxexport` blob, checked against its out treedef."""
    exp = jax.export.deserialize(bytearray(blob["exported"]))
    if out_tree.num_leaves != len(exp.out_avals):
        raise ValueError(f"{path}: {len(exp.out_avals)} outputs, "
                         f"the treedef has {out_tree.num_leaves}")
    return exp


def _load(path):
    """(exported program, out treedef) of a `.jaxexport` file."""
    blob, out_tree = _read(path)
    return _exported(blob, out_tree, path), out_tree


def _save(path, exp, out_tree):
    _write(path, dict(format=FORMAT, exported=bytes(exp.serialize()),
                      out_tree=pickle.dumps(out_tree)))


def _fallback(why: str, exc: BaseException, then: str = "using the plain jit path"):
    STATS["fallback"] += 1
    if not _WARNED:
        _WARNED.append(why)
        _LOG.warning("exported-program cache: %s (%s: %s); %s", why, type(exc).__name__, exc, then)


_MACHINE: list = []
# The chunk's own compile options: XLA's defaults, so the same code, but a key of JAX's
# persistent cache that is never written: an executable loaded from that cache
# serialises without its kernels (measured: in the next process, "NOT_FOUND: Function
# wrapped_convert not found" at its first call), so the executable files are written
# from fresh compiles only (`_compiled`).
_FRESH = {"xla_cpu_enable_fast_math": False}


def _machine() -> str:
    """A digest of what a compiled CPU executable depends on beyond the program: the
    jaxlib version, the backend's platform version, the processor (its model and
    instruction-set flags) and ``XLA_FLAGS``, so that an executable is only loaded where
    it was built, as it was built."""
    if not _MACHINE:
        import platform

        cpu = f"{platform.machine()} {platform.processor()}"
        try:
            with open("/proc/cpuinfo") as f:
                lines = [ln for ln in f if ln.startswith(("model name", "flags", "Features"))]
            cpu += "".join(sorted(set(lines)))
        except OSError:
            pass
        dev = jax.devices()[0]
        # XLA_FLAGS as the backend read them (`transient.configure_xla`): they change the
        # compiled code (JAX's own cache keys hash them too)
        text = (f"{_versions()} {dev.platform} {dev.client.platform_version} {cpu} "
                f"{os.environ.get('XLA_FLAGS', '')}")
        _MACHINE.append(hashlib.sha256(text.encode()).hexdigest()[:12])
    return _MACHINE[0]


def _executable_path(folder, key) -> str:
    return os.path.join(folder, f"chunk-{key}-{_machine()}.xla")


def _load_executable(path):
    """This machine's serialised executable at path as a callable (no lowering, no
    look-up in JAX's cache: measured 0.4 s against 1.0 s for a warm Carter run's chunk),
    or None when there is none or it cannot be read (a warning: it is compiled again)."""
    if not os.path.exists(path):
        return None
    from jax.experimental.serialize_executable import deserialize_and_load

    try:
        blob, out_tree = _read(path)
        exe = deserialize_and_load(blob["executable"], blob["in_tree"], out_tree)
    except Exception as exc:  # corrupt, truncated
        _fallback(f"cannot load {path}", exc, "compiling it again")
        return None
    _FROM_FILE[id(exe)] = path
    return exe


def _compile(exp, arrays, path):
    """The exported program compiled here for these arrays, its executable written to
    path. Never taken from JAX's persistent cache (`_FRESH`): no entry is written under
    that key (JAX checks the minimum compile time at each write)."""
    from jax.experimental.serialize_executable import serialize

    dev = jax.devices()[0]
    low = jax.jit(exp.call).lower(*[jax.device_put(a, dev) for a in arrays])
    was = jax.config.jax_persistent_cache_min_compile_time_secs
    jax.config.update("jax_persistent_cache_min_compile_time_secs", 1e9)
    try:
        comp = low.compile(compiler_options=_FRESH)
    finally:
        jax.config.update("jax_persistent_cache_min_compile_time_secs", was)
    STATS["compiled"] += 1
    try:
        data, in_tree, out_tree = serialize(comp)
        _write(path, dict(format=FORMAT, executable=data, in_tree=in_tree,
                          out_tree=pickle.dumps(out_tree)))
    except Exception as exc:
        _fallback(f"cannot write {path}", exc, "running the executable unsaved")
    return comp


def _program(folder, treedef, leaves, pos, arrays, n_steps, n_snap):
    """The compiled call of the chunk program and its out treedef, from memory, from
    this machine's executable on disk, or from the exported program (on disk, or a
    fresh export written there) compiled now."""
    key = _key(treedef, leaves, n_steps, n_snap)
    if key in _PROGRAMS:
        STATS["memory"] += 1
        return _PROGRAMS[key]
    path = os.path.join(folder, f"chunk-{key}.jaxexport")
    xpath = _executable_path(folder, key)
    exp = exe = None
    if os.path.exists(path):
        try:
            blob, out_tree = _read(path)
            exe = _load_executable(xpath)
            if exe is None:
                exp = _exported(blob, out_tree, path)
            STATS["hit"] += 1
        except Exception as exc:  # corrupt, truncated, from another version: re-export
            _fallback(f"cannot read {path}", exc, "exporting it again")
            exp = exe = None
    if exe is None:
        if exp is None:
            exp, out_tree = _export(treedef, leaves, pos, arrays, n_steps, n_snap)
            STATS["miss"] += 1
            try:
                _save(path, exp, out_tree)
            except Exception as exc:
                _fallback(f"cannot write {path}", exc, "running the program unsaved")
        exe = _compile(exp, arrays, xpath)
    prog = (exe, out_tree)
    _PROGRAMS[key] = prog
    return prog


def _pad_tables(model, k: int):
    """The model with its control tables padded to k points in front: times t_0 - j
    (j = k - n .. 1, seconds; t = 0 is never before t_0) holding the first values.
    For every t >= t_0 the piecewise-linear table (`transient.core.stepper._table`)
    then picks the same segment with the same weight: the same floats."""
    t = np.asarray(model.t_tab, np.float64)
    p = k - t.shape[0]
    if p <= 0:
        return model
    front = lambda a: np.concatenate([np.full(p, np.asarray(a)[0]), np.asarray(a)])
    return dataclasses.replace(
        model, t_tab=np.concatenate([t[0] - np.arange(p, 0, -1, dtype=np.float64), t]),
        W_tab=front(model.W_tab), V_tab=front(model.V_tab), Tc_tab=front(model.Tc_tab))


def _prepared(model, y0, t0, dt, t_stop, n_steps: int, field_every: int):
    """The chunk's arguments on the buckets (module docstring): (treedef, leaves,
    positions of the array leaves, the arrays, bucketed step and snapshot counts)."""
    n_snap = n_steps // field_every
    f8 = np.float64
    t0, dt = np.asarray(t0, f8), np.asarray(dt, f8)
    # the padded steps past this chunk's end are no-ops (ContactStep: t1 > t_stop)
    t_end = np.minimum(np.asarray(t_stop, f8), t0 + dt * n_steps)
    args = (_pad_tables(model, max(8, bucket(np.shape(model.t_tab)[0]))), y0, t0, dt,
            t_end, np.asarray(field_every, np.int32))
    leaves, treedef = jax.tree_util.tree_flatten(args)
    pos, arrays = _split(leaves)
    return treedef, leaves, pos, arrays, bucket(n_steps), bucket(n_snap)


def program_cached(model, y0, n_steps: int, field_every: int) -> bool | None:
    """Whether the chunk program of this model's size class (`run_chunk_cached`'s
    arguments: state y0, n_steps steps a chunk, a snapshot every field_every) is in the
    cache already with this machine's executable (a run then compiles nothing); None
    when the cache is off. Cheap: no tracing, a key and a file look-up."""
    folder = cache_folder()
    if folder is None:
        return None
    treedef, leaves, _, _, nb_steps, nb_snap = _prepared(model, y0, 0.0, 1.0, 1.0, n_steps,
                                                         field_every)
    key = _key(treedef, leaves, nb_steps, nb_snap)
    return key in _PROGRAMS or os.path.exists(_executable_path(folder, key))


def run_chunk_cached(model, y0, t0, dt, t_stop, n_steps: int, field_every: int):
    """`transient.core.integrate.run_chunk` through the exported-program cache and the
    shape buckets (module docstring); the plain `run_chunk` when the cache is off or
    anything fails. The results are host (numpy) arrays of `run_chunk`'s shapes, but
    for y_end (as the program gives it)."""
    folder = cache_folder()
    if folder is None:
        return _run_chunk(model, y0, t0, dt, t_stop, n_steps, field_every)
    try:
        n_snap = n_steps // field_every
        treedef, leaves, pos, arrays, nb_steps, nb_snap = _prepared(
            model, y0, t0, dt, t_stop, n_steps, field_every)
        call, out_tree = _program(folder, treedef, leaves, pos, arrays, nb_steps, nb_snap)
        # every input on the device, committed, as the previous chunk's outputs are: a
        # host (numpy) input has an unspecified sharding, and jit compiled the program a
        # second time for the second chunk (measured: 8.5 s more on a cold start-up run,
        # and two executables to load from JAX's cache on a warm one)
        dev = jax.devices()[0]
        ins = [jax.device_put(a, dev) for a in arrays]
        try:
            out = call(*ins)
        except Exception as exc:
            bad = _FROM_FILE.pop(id(call), None)
            if bad is None:
                raise
            # an executable file that does not run here (see _FRESH): removed, and the
            # exported program compiled again, in this process (and written again)
            _fallback(f"cannot run {bad}", exc, "compiling the exported program again")
            try:
                os.remove(bad)
            except OSError:
                pass
            _PROGRAMS.pop(_key(treedef, leaves, nb_steps, nb_snap), None)
            call, out_tree = _program(folder, treedef, leaves, pos, arrays, nb_steps, nb_snap)
            out = call(*ins)
        y_end, series, fields = jax.tree_util.tree_unflatten(out_tree, list(out))
        series = jax.tree_util.tree_map(lambda a: np.asarray(a)[:n_steps], series)
        fields = jax.tree_util.tree_map(lambda a: np.asarray(a)[:n_snap], fields)
        return y_end, series, fields
    except Exception as exc:
        _fallback("export or call failed", exc)
        return _run_chunk(model, y0, t0, dt, t_stop, n_steps, field_every)
