"""The exported-program cache of the chunk (issue 11.1, `transient.compiled`): a run
through the exported program equals the plain jit run bit for bit; a second process
finds the program on disk and runs without tracing diffrax; a corrupt cache file falls
back cleanly (re-exported, the same results)."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[1]
SCN = ROOT / "scenarios" / "start-up.toml"


def _scenario():
    from transient import load_scenario

    return load_scenario(str(SCN)).with_overrides(cells_per_contact=12)


def _arrays(r) -> dict:
    out = {f"series/{k}": np.asarray(v) for k, v in r.series.items()}
    out.update({f"fields/{k}": np.asarray(v) for k, v in r.fields.items()})
    out["field_time_s"] = np.asarray(r.field_time_s)
    return out


def _assert_bitwise(a: dict, b: dict):
    assert sorted(a) == sorted(b)
    for k in a:
        assert a[k].shape == b[k].shape and a[k].dtype == b[k].dtype, k
        # bitwise: the same bytes (NaN included), not merely close
        assert a[k].tobytes() == b[k].tobytes(), k


@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    """(plain jit run, exported run (a miss), cache folder, STATS delta of the miss)."""
    from transient import compiled, simulate

    cache = tmp_path_factory.mktemp("exported")
    mp = pytest.MonkeyPatch()
    try:
        mp.setenv("VISCOROLL_EXPORT_CACHE", "off")
        plain = simulate(_scenario())
        mp.setenv("VISCOROLL_EXPORT_CACHE", str(cache))
        before = dict(compiled.STATS)
        exported = simulate(_scenario())
        delta = {k: compiled.STATS[k] - before[k] for k in before}
    finally:
        mp.undo()
    return _arrays(plain), _arrays(exported), cache, delta


def test_exported_run_equals_plain_jit_bitwise(runs):
    plain, exported, cache, delta = runs
    assert delta["miss"] == 1 and delta["fallback"] == 0 and delta["hit"] == 0
    assert len(list(cache.glob("chunk-*.jaxexport"))) == 1
    assert plain["series/time_s"].size > 100
    _assert_bitwise(plain, exported)


def test_second_process_hits_the_cache_without_tracing(runs, tmp_path):
    plain, _, cache, _ = runs
    out = tmp_path / "second.npz"
    code = (
        "import json, sys, numpy as np, diffrax\n"
        "def boom(*a, **k):\n"
        "    raise RuntimeError('diffrax traced')\n"
        "diffrax.diffeqsolve = boom\n"
        "import transient\n"
        "from transient import compiled, load_scenario, simulate\n"
        f"s = load_scenario({str(SCN)!r}).with_overrides(cells_per_contact=12)\n"
        "r = simulate(s)\n"
        "d = {f'series/{k}': np.asarray(v) for k, v in r.series.items()}\n"
        "d.update({f'fields/{k}': np.asarray(v) for k, v in r.fields.items()})\n"
        "d['field_time_s'] = np.asarray(r.field_time_s)\n"
        f"np.savez({str(out)!r}, **d)\n"
        "print(json.dumps(compiled.STATS))\n"
    )
    env = dict(os.environ, VISCOROLL_EXPORT_CACHE=str(cache),
               PYTHONPATH=str(ROOT) + os.pathsep + os.environ.get("PYTHONPATH", ""))
    res = subprocess.run([sys.executable, "-c", code], cwd=ROOT, env=env, capture_output=True,
                         text=True, timeout=600)
    assert res.returncode == 0, res.stderr[-3000:]
    stats = json.loads(res.stdout.strip().splitlines()[-1])
    assert stats["hit"] == 1 and stats["miss"] == 0 and stats["fallback"] == 0, stats
    with np.load(out) as f:
        second = {k: f[k] for k in f.files}
    _assert_bitwise(plain, second)


def test_corrupt_cache_file_falls_back_and_is_rewritten(runs, monkeypatch, caplog):
    from transient import compiled, simulate

    plain, _, cache, _ = runs
    (path,) = cache.glob("chunk-*.jaxexport")
    path.write_bytes(b"not a pickled program" * 10)
    monkeypatch.setenv("VISCOROLL_EXPORT_CACHE", str(cache))
    monkeypatch.setattr(compiled, "_PROGRAMS", {})   # as in a new process
    monkeypatch.setattr(compiled, "_WARNED", [])
    before = dict(compiled.STATS)
    with caplog.at_level("WARNING", logger="transient.compiled"):
        again = simulate(_scenario())
    delta = {k: compiled.STATS[k] - before[k] for k in before}
    assert delta["fallback"] == 1 and delta["miss"] == 1 and delta["hit"] == 0, delta
    assert any("cannot read" in rec.getMessage() for rec in caplog.records)
    _assert_bitwise(plain, _arrays(again))
    compiled._load(str(path))  # re-exported and written whole: readable again


def test_cache_off_uses_the_plain_path(monkeypatch):
    from transient import compiled

    monkeypatch.setenv("VISCOROLL_EXPORT_CACHE", "off")
    assert compiled.cache_folder() is None
    monkeypatch.setenv("VISCOROLL_EXPORT_CACHE", "/some/folder")
    assert compiled.cache_folder() == "/some/folder"
