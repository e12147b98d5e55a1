"""A disk cache of exported chunk programs: a second run of the same size class
neither re-traces diffrax nor re-lowers the step.

`run_chunk_cached(model, y0, t0, dt, t_stop, n_steps, field_every)` has the signature
and the results of `transient.core.stepper.run_chunk`. It flattens the arguments'
pytree ``(model, y0, t0, dt, t_stop)``: the array leaves become the inputs of a
function of flat arrays, exported once per key with
``jax.export.export(jax.jit(...))`` and serialised to ``<compilation cache>/exported/``
(the folder `transient.configure_jax` gives JAX's persistent compilation cache), with
the output treedef pickled alongside. The key holds everything that defines the
program and is not an input array: the input treedef (the static fields of `Model`
and the layer laws, the structure of the state, whatever it is), the non-array leaves,
the arrays' shapes and dtypes, n_steps and field_every, the package version and a
digest of its sources, the jax, jaxlib, diffrax and equinox versions, the x64 flag,
``EQX_ON_ERROR`` and the backend. On a hit the program is deserialised and called
(``Exported.call``): nothing of diffrax is traced, and the compilation of the
(identical) StableHLO module hits JAX's persistent cache.

The program is generic over the pytree structure of the state (no field list here):
the input treedef is part of the key, the output treedef is stored with the program.

Any failure to export, write, read or deserialise falls back to the plain
`run_chunk` (logged once per process). ``VISCOROLL_EXPORT_CACHE=off`` disables the
cache (another value names its folder); so does a switched-off compilation cache
(``VISCOROLL_JAX_CACHE=off``) unless ``VISCOROLL_EXPORT_CACHE`` names a folder.
`STATS` counts, per process: "hit" (from disk), "miss" (exported and written),
"memory" (the program of an earlier chunk of this process), "fallback".
"""

from __future__ import annotations

import hashlib
import logging
import os
import pickle

import jax
import numpy as np

from .core.stepper import run_chunk

__all__ = ["run_chunk_cached", "cache_folder", "STATS"]

_LOG = logging.getLogger(__name__)
STATS = {"hit": 0, "miss": 0, "memory": 0, "fallback": 0}
_PROGRAMS: dict = {}   # key -> (jitted call of the exported program, out treedef)
_WARNED: list = []
FORMAT = 1             # bump when the file layout changes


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


def _key(treedef, leaves, n_steps: int, field_every: int) -> str:
    """Hex digest of everything that defines the compiled chunk (module docstring)."""
    from . import __version__

    import jaxlib

    import diffrax
    import equinox

    parts = [f"format={FORMAT}", f"viscoroll={__version__}", f"source={_source_digest()}",
             f"jax={jax.__version__}", f"jaxlib={jaxlib.__version__}",
             f"diffrax={diffrax.__version__}", f"equinox={equinox.__version__}",
             f"x64={bool(jax.config.jax_enable_x64)}",
             f"eqx_on_error={os.environ.get('EQX_ON_ERROR', '')}",
             f"backend={jax.default_backend()}", f"n_steps={int(n_steps)}",
             f"field_every={int(field_every)}", f"tree={treedef}"]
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


def _export(treedef, leaves, pos, arrays, n_steps, field_every):
    """Export the chunk as a function of the flat array leaves; (Exported, out treedef)."""
    out_tree = []

    def flat_chunk(*arrs):
        full = list(leaves)
        for i, a in zip(pos, arrs):
            full[i] = a
        model, y0, t0, dt, t_stop = jax.tree_util.tree_unflatten(treedef, full)
        out = run_chunk(model, y0, t0, dt, t_stop, n_steps, field_every)
        flat, tree = jax.tree_util.tree_flatten(out)
        out_tree.append(tree)
        return flat

    specs = [jax.ShapeDtypeStruct(np.shape(a), a.dtype,
                                  weak_type=bool(getattr(a, "weak_type", False))) for a in arrays]
    exp = jax.export.export(jax.jit(flat_chunk))(*specs)
    return exp, out_tree[-1]


def _load(path):
    with open(path, "rb") as f:
        blob = pickle.load(f)
    if blob.get("format") != FORMAT:
        raise ValueError(f"{path}: format {blob.get('format')!r}, expected {FORMAT}")
    exp = jax.export.deserialize(bytearray(blob["exported"]))
    out_tree = pickle.loads(blob["out_tree"])
    if out_tree.num_leaves != len(exp.out_avals):
        raise ValueError(f"{path}: {len(exp.out_avals)} outputs, "
                         f"the treedef has {out_tree.num_leaves}")
    return exp, out_tree


def _save(path, exp, out_tree):
    blob = dict(format=FORMAT, exported=bytes(exp.serialize()), out_tree=pickle.dumps(out_tree))
    os.makedirs(os.path.dirname(path), exist_ok=True)
    tmp = f"{path}.{os.getpid()}.tmp"
    with open(tmp, "wb") as f:
        pickle.dump(blob, f, protocol=pickle.HIGHEST_PROTOCOL)
    os.replace(tmp, path)  # atomic: a reader sees the old file or the whole new one


def _fallback(why: str, exc: BaseException, then: str = "using the plain jit path"):
    STATS["fallback"] += 1
    if not _WARNED:
        _WARNED.append(why)
        _LOG.warning("exported-program cache: %s (%s: %s); %s", why, type(exc).__name__, exc, then)


def _program(folder, treedef, leaves, pos, arrays, n_steps, field_every):
    """The jitted call of the exported program and its out treedef, from memory,
    disk, or a fresh export (written to disk)."""
    key = _key(treedef, leaves, n_steps, field_every)
    if key in _PROGRAMS:
        STATS["memory"] += 1
        return _PROGRAMS[key]
    path = os.path.join(folder, f"chunk-{key}.jaxexport")
    exp = None
    if os.path.exists(path):
        try:
            exp, out_tree = _load(path)
            STATS["hit"] += 1
        except Exception as exc:  # corrupt, truncated, from another version: re-export
            _fallback(f"cannot read {path}", exc, "exporting it again")
            exp = None
    if exp is None:
        exp, out_tree = _export(treedef, leaves, pos, arrays, n_steps, field_every)
        STATS["miss"] += 1
        try:
            _save(path, exp, out_tree)
        except Exception as exc:
            _fallback(f"cannot write {path}", exc, "running the program unsaved")
    prog = (jax.jit(exp.call), out_tree)
    _PROGRAMS[key] = prog
    return prog


def run_chunk_cached(model, y0, t0, dt, t_stop, n_steps: int, field_every: int):
    """`transient.core.stepper.run_chunk` through the exported-program cache (module
    docstring); the plain `run_chunk` when the cache is off or anything fails."""
    folder = cache_folder()
    if folder is None:
        return run_chunk(model, y0, t0, dt, t_stop, n_steps, field_every)
    try:
        leaves, treedef = jax.tree_util.tree_flatten((model, y0, t0, dt, t_stop))
        pos, arrays = _split(leaves)
        call, out_tree = _program(folder, treedef, leaves, pos, arrays, n_steps, field_every)
        out = call(*arrays)
        return jax.tree_util.tree_unflatten(out_tree, list(out))
    except Exception as exc:
        _fallback("export or call failed", exc)
        return run_chunk(model, y0, t0, dt, t_stop, n_steps, field_every)
