"""The exported-program cache of the chunk (issue 11.1, `transient.compiled`): a run
through the exported program (its shapes padded to buckets) equals the plain jit run
bit for bit; a second process finds the program on disk and runs without importing
diffrax or equinox; another scenario of the same size class finds the same program; a
grid rounded up to its bucket gives the unpadded grid's results; a corrupt cache file
falls back cleanly (re-exported, the same results)."""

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


def test_second_process_hits_the_cache_without_diffrax(runs, tmp_path):
    """A new process runs the program from disk: diffrax and equinox are not even
    imported, nothing but the program is compiled, the results are the same bits."""
    plain, _, cache, _ = runs
    out = tmp_path / "second.npz"
    code = (
        "import json, logging, sys, numpy as np\n"
        "import jax\n"
        "compiles = []\n"
        "class Log(logging.Handler):\n"
        "    def emit(self, rec):\n"
        "        m = rec.getMessage()\n"
        "        if m.startswith('Compiling '):\n"
        "            compiles.append(m.split()[1])\n"
        "logging.getLogger('jax').addHandler(Log())\n"
        "jax.config.update('jax_log_compiles', True)\n"
        "import transient\n"
        "from transient import compiled, load_scenario, simulate\n"
        f"s = load_scenario({str(SCN)!r}).with_overrides(cells_per_contact=12)\n"
        "r = simulate(s)\n"
        "d = {f'series/{k}': np.asarray(v) for k, v in r.series.items()}\n"
        "d.update({f'fields/{k}': np.asarray(v) for k, v in r.fields.items()})\n"
        "d['field_time_s'] = np.asarray(r.field_time_s)\n"
        f"np.savez({str(out)!r}, **d)\n"
        "print(json.dumps(dict(compiled.STATS, compiles=compiles,\n"
        "                      mods=[m for m in ('diffrax', 'equinox') if m in sys.modules])))\n"
    )
    env = dict(os.environ, VISCOROLL_EXPORT_CACHE=str(cache),
               PYTHONPATH=str(ROOT) + os.pathsep + os.environ.get("PYTHONPATH", ""))
    for attempt in range(2):
        res = subprocess.run([sys.executable, "-c", code], cwd=ROOT, env=env,
                             capture_output=True, text=True, timeout=600)
        assert res.returncode == 0, res.stderr[-3000:]
        stats = json.loads(res.stdout.strip().splitlines()[-1])
        assert stats.pop("mods") == [], "a cache hit imported diffrax or equinox"
        compiles = stats.pop("compiles")
        assert stats["hit"] == 1 and stats["miss"] == 0 and stats["fallback"] == 0, stats
        with np.load(out) as f:
            _assert_bitwise(plain, {k: f[k] for k in f.files})
        # the first process finds this machine's executable that the fixture's process
        # wrote (or compiles the exported program and writes it); the second compiles
        # nothing: the executable is loaded as serialised (no lowering, no
        # look-up in JAX's cache), and no eager JAX operation (a small compile each)
        # runs anywhere in the run
        assert compiles == [] if attempt else set(compiles) <= {"jit(call)"}, compiles
        assert len(list(cache.glob("chunk-*.xla"))) == 1


def _rerun(cache, monkeypatch, caplog):
    """`simulate` of the fixture's scenario from the cache folder as a new process would
    (no program in memory, no warning given yet): (arrays, STATS delta, warnings)."""
    from transient import compiled, simulate

    monkeypatch.setenv("VISCOROLL_EXPORT_CACHE", str(cache))
    monkeypatch.setattr(compiled, "_PROGRAMS", {})
    monkeypatch.setattr(compiled, "_WARNED", [])
    before = dict(compiled.STATS)
    caplog.clear()
    with caplog.at_level("WARNING", logger="transient.compiled"):
        res = simulate(_scenario())
    delta = {k: compiled.STATS[k] - before[k] for k in before}
    return _arrays(res), delta, " ".join(rec.getMessage() for rec in caplog.records)


def test_corrupt_cache_file_falls_back_and_is_rewritten(runs, monkeypatch, caplog):
    from transient import compiled

    plain, _, cache, _ = runs
    (path,) = cache.glob("chunk-*.jaxexport")
    path.write_bytes(b"not a pickled program" * 10)
    again, delta, warned = _rerun(cache, monkeypatch, caplog)
    assert delta["fallback"] == 1 and delta["miss"] == 1 and delta["hit"] == 0, delta
    assert "cannot read" in warned
    _assert_bitwise(plain, again)
    compiled._load(str(path))  # re-exported and written whole: readable again


def test_corrupt_executable_falls_back_and_is_rewritten(runs, monkeypatch, caplog):
    """This machine's serialised executable (`chunk-<key>-<machine>.xla`) unreadable:
    the exported program is compiled again (a warning), the executable rewritten, the
    results the same bits."""
    from transient import compiled

    plain, _, cache, _ = runs
    (path,) = cache.glob("chunk-*.xla")
    assert compiled._machine() in path.name
    path.write_bytes(b"not an executable" * 10)
    again, delta, warned = _rerun(cache, monkeypatch, caplog)
    assert delta["hit"] == 1 and delta["miss"] == 0 and delta["fallback"] == 1, delta
    assert delta["compiled"] == 1 and "cannot load" in warned
    _assert_bitwise(plain, again)
    again, delta, _ = _rerun(cache, monkeypatch, caplog)  # rewritten: loads again
    _assert_bitwise(plain, again)
    assert delta["fallback"] == 0 and delta["compiled"] == 0, delta


def test_an_executable_that_fails_to_run_is_removed_and_compiled_again(runs, monkeypatch, caplog):
    """A loaded executable whose call fails (as one serialised from an executable that
    JAX had loaded from its own cache did: a kernel missing) is removed, the exported
    program is compiled in this process instead, and the results are the same bits."""
    import jax.experimental.serialize_executable as se

    plain, _, cache, _ = runs
    (path,) = cache.glob("chunk-*.xla")

    def broken(*args, **kw):
        def call(*a):
            raise RuntimeError("NOT_FOUND: Function wrapped_convert not found (type id: 1)")
        return call

    with monkeypatch.context() as mp:
        mp.setattr(se, "deserialize_and_load", broken)
        again, delta, warned = _rerun(cache, mp, caplog)
    assert delta["fallback"] == 1 and delta["miss"] == 0 and delta["compiled"] == 1, delta
    assert "cannot run" in warned
    _assert_bitwise(plain, again)
    # removed and written again from this process's fresh compile: it loads and runs
    again, delta, _ = _rerun(cache, monkeypatch, caplog)
    _assert_bitwise(plain, again)
    assert path.exists() and delta["fallback"] == 0 and delta["compiled"] == 0, delta


def test_cache_off_uses_the_plain_path(monkeypatch):
    from transient import compiled

    monkeypatch.setenv("VISCOROLL_EXPORT_CACHE", "off")
    assert compiled.cache_folder() is None
    monkeypatch.setenv("VISCOROLL_EXPORT_CACHE", "/some/folder")
    assert compiled.cache_folder() == "/some/folder"


def test_bucket_rounds_up_by_at_most_a_quarter():
    from transient.compiled import bucket

    got = [bucket(n) for n in range(1, 5000)]
    assert got[:12] == [1, 2, 3, 4, 5, 6, 7, 8, 10, 10, 12, 12]
    for n, b in enumerate(got, start=1):
        assert n <= b <= max(4, 1.25 * n), (n, b)
        assert bucket(b) == b  # a bucket is its own bucket
    assert sorted(got) == got  # monotonic
    assert len(set(got)) < 60  # few programs for 5000 sizes


def test_window_bucket_rounds_up_by_at_most_an_eighth_and_stays_even():
    from transient.compiled import window_bucket

    got = [window_bucket(n) for n in range(2, 5000, 2)]   # windows are even
    assert got[:16] == list(range(2, 33, 2))               # small windows: themselves
    for n, b in zip(range(2, 5000, 2), got):
        assert n <= b <= 1.125 * n and b % 2 == 0, (n, b)
        assert window_bucket(b) == b
    assert sorted(got) == got and len(set(got)) < 100


def _scenario_text_load(w: float) -> str:
    return SCN.read_text().replace("90623.0", repr(w))


def test_same_size_class_finds_the_program(runs, monkeypatch):
    """Another load (another cell width, grid and step count, in the same buckets)
    runs the program of the fixture's scenario: no new export, no re-tracing."""
    from transient import compiled, parse_scenario, simulate
    from transient.compiled import bucket
    from transient.model import build_model
    from transient.runner import cadence

    _, exported, cache, _ = runs
    other = parse_scenario(_scenario_text_load(97000.0)).with_overrides(cells_per_contact=12)
    (_, d0), (_, d1) = build_model(_scenario()), build_model(other)
    c0 = cadence(_scenario().output, d0.dt_s, d0.n_steps, d0.n_grid)
    c1 = cadence(other.output, d1.dt_s, d1.n_steps, d1.n_grid)
    # the premise: another size, the same buckets (grid, chunk steps, snapshots)
    assert (d0.dx_m, d0.n_steps) != (d1.dx_m, d1.n_steps) and d0.n_win == d1.n_win
    assert d0.n_grid == d1.n_grid and bucket(c0[0]) == bucket(c1[0])
    assert bucket(c0[0] // c0[1]) == bucket(c1[0] // c1[1])
    monkeypatch.setenv("VISCOROLL_EXPORT_CACHE", str(cache))
    monkeypatch.setattr(compiled, "_PROGRAMS", {})   # as in a new process: from disk
    before = dict(compiled.STATS)
    res = simulate(other)
    delta = {k: compiled.STATS[k] - before[k] for k in before}
    assert delta["miss"] == 0 and delta["fallback"] == 0 and delta["hit"] == 1, delta
    assert len(list(cache.glob("chunk-*.jaxexport"))) == 1
    assert res.series["time_s"].size == d1.n_steps
    np.testing.assert_allclose(res.series["normal_load_N_per_m"][-10:], 97000.0, rtol=1e-12)


def test_grid_bucket_changes_no_result(runs, monkeypatch):
    """The grid rounded up to its bucket (virgin layer beyond the travel) against the
    grid as sized: the same series and, on the common cells, the same fields, to
    round-off (the energy's sums run over every cell: summed in another order)."""
    import transient.model as tm
    from transient import simulate

    plain, _, _, _ = runs
    monkeypatch.setattr(tm, "bucket", lambda n: n)
    monkeypatch.setenv("VISCOROLL_EXPORT_CACHE", "off")
    exact = _arrays(simulate(_scenario()))
    n_exact = exact["fields/pressure_Pa"].shape[1]
    assert n_exact < plain["fields/pressure_Pa"].shape[1]  # the premise: it was padded
    assert sorted(exact) == sorted(plain)
    for k, a in exact.items():
        b = plain[k]
        if k.startswith("fields/"):
            assert not np.any(b[:, n_exact:]), k   # the padded cells stay virgin
            b = b[:, :n_exact]
        assert a.shape == b.shape, k
        if "energy" in k or "work" in k or "dissipation" in k:
            np.testing.assert_allclose(a, b, rtol=1e-12, atol=1e-12 * np.max(np.abs(b)), err_msg=k)
        else:
            assert a.tobytes() == b.tobytes(), k


def test_a_copied_compilation_cache_still_hits(tmp_path):
    """JAX's cache keys must not depend on the cache folder's path: a cache that is
    copied or moved (another HOME, a CI cache) is still found. Before, JAX wrote the
    folder's path into the compile options (XLA's autotune cache) and every key
    changed with it: a "warm" run in a copied cache compiled again."""
    import shutil

    code = (
        "import jax, transient\n"
        "transient.configure_jax()\n"
        "jax.config.update('jax_persistent_cache_min_compile_time_secs', 0)\n"
        "import jax.numpy as jnp\n"
        "print(float(jax.jit(lambda x: jnp.sin(x) * 3.0 + x ** 2)(jnp.float64(0.5))))\n"
    )

    def run_in(folder):
        env = dict(os.environ, VISCOROLL_JAX_CACHE=str(folder),
                   PYTHONPATH=str(ROOT) + os.pathsep + os.environ.get("PYTHONPATH", ""))
        res = subprocess.run([sys.executable, "-c", code], cwd=ROOT, env=env,
                             capture_output=True, text=True, timeout=300)
        assert res.returncode == 0, res.stderr[-3000:]
        return sorted(p.name for p in Path(folder).iterdir() if p.name.startswith("jit_"))

    first = run_in(tmp_path / "a")
    assert any(n.startswith("jit__lambda") for n in first), first
    shutil.copytree(tmp_path / "a", tmp_path / "b")
    assert run_in(tmp_path / "b") == first, "the copied cache missed and compiled again"


def test_another_load_of_a_layer_keeps_the_window_bucket():
    """The window's cell count follows the ratio of the largest contact (creep at rest)
    to the peak one, which moves with the load on a visco-elastic layer: at the bundled
    start-up's resolution the windows as laid out differ (142-144 cells over loads 1-2
    times the scenario's), and build_model rounds them to one bucket, so that the runs
    share one program (a new-user finding: 1800 N/m compiled again, 1550 N/m did not).
    The reference length stays the laid-out window's (the approach's datum)."""
    import dataclasses

    from transient import load_scenario
    from transient.compiled import window_bucket as bucket
    from transient.model import build_model, grid_layout, reference_length

    base = load_scenario(str(SCN))
    raws, wins = set(), set()
    for f in (1.0, 1.5, 2.0):
        s = dataclasses.replace(base, normal_load_N_per_m=np.asarray(base.normal_load_N_per_m) * f)
        m, g = build_model(s)
        _, raw, _, _ = grid_layout(s.numerics, g.a_est, g.a_max,
                                   np.asarray(s.position_range_m, float) / g.radius_m)
        assert g.n_win == bucket(raw) == m.n_win == m.G.shape[0]
        assert g.reference_length == reference_length(s.numerics, g.radius_m, raw, g.dx)
        raws.add(raw)
        wins.add(g.n_win)
    assert len(raws) > 1 and len(wins) == 1, (raws, wins)


def test_the_estimate_knows_whether_the_program_is_cached(runs, monkeypatch, tmp_path):
    """`estimate_run` (`viscoroll run --dry-run`) looks the chunk program up: found in
    the cache the fixture filled, the estimate holds its load and not its compilation;
    an empty cache, a first run's compilation (a new user found the estimate 5-10 times
    low on a first run)."""
    from transient import compiled, runner
    from transient.model import build_model
    from transient.runner import _COMPILE_S, _LOAD_S, estimate_run

    _, _, cache, _ = runs
    # the cost model's constants (the fixture's runs recorded this machine's timings in
    # the cache: tests/test_run_file.py checks that calibration)
    monkeypatch.setattr(runner, "_calibration", lambda: (1.0, _COMPILE_S))
    monkeypatch.setattr(compiled, "_PROGRAMS", {})   # as in a new process: from disk
    scn = _scenario()
    model, disc = build_model(scn)
    monkeypatch.setenv("VISCOROLL_EXPORT_CACHE", str(cache))
    hit = estimate_run(scn, disc, model)
    monkeypatch.setenv("VISCOROLL_EXPORT_CACHE", str(tmp_path / "empty"))
    miss = estimate_run(scn, disc, model)
    assert (hit.cached, miss.cached) == (True, False)
    assert miss.wall_s - hit.wall_s == pytest.approx(_COMPILE_S - _LOAD_S)
    assert "in the cache" in hit.describe() and "first run" in miss.describe()
    monkeypatch.setenv("VISCOROLL_EXPORT_CACHE", "off")
    assert estimate_run(scn, disc, model).cached is None
