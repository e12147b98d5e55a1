"""`run_to_file` and the run file's safety against other processes (issues 10.5, 11.3,
13.1): one writer per file, a finished file never destroyed, fields streamed and
compressed, the dry run's estimates, and the run refused when it would not fit."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import h5py
import numpy as np
import pytest

from transient.check import check_run
from transient.cli import main
from transient.output import FIELDS, RunBusyError, RunWriter, read_run
from transient.scenario import parse_scenario
from transient_cases import scenario_text

ROOT = Path(__file__).resolve().parents[1]

# ~20000 steps of ~1 ms, a checkpoint every 100: several seconds of stepping, longer
# than a second process takes to start and reach its writer
TEXT = scenario_text(
    time_s=[0.0, 0.005, 20.0], load_W=[0.0, 1e-5, 1e-5], velocity=[0.1, 0.1, 0.1],
    tangential=[0.0, 0.0, 0.3], C=0.1, K=10.0, C1=0.26, K1=26.0, V_ref=0.1,
    numerics=dict(cells_per_contact=12, cells_per_step=1.0),
    output=dict(chunk_steps=100, field_interval_s=1.0))


# ~600 steps, a steady stretch at the end (for the closing check)
SHORT = scenario_text(
    time_s=[0.0, 0.005, 0.6], load_W=[0.0, 1e-5, 1e-5], velocity=[0.1, 0.1, 0.1],
    tangential=[0.0, 0.3, 0.3], C=0.1, K=10.0, C1=0.26, K1=26.0, V_ref=0.1,
    numerics=dict(cells_per_contact=12, cells_per_step=1.0),
    output=dict(chunk_steps=100, field_interval_s=0.05))


def _cli(*args, **kw):
    env = dict(os.environ, PYTHONPATH=str(ROOT) + os.pathsep + os.environ.get("PYTHONPATH", ""))
    return subprocess.Popen([sys.executable, "-m", "transient.cli", *args], cwd=ROOT, env=env,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, **kw)


def _wait_for(path: Path, proc, timeout=300.0):
    t0 = time.monotonic()
    while not path.exists():
        assert proc.poll() is None, f"the run ended first: {proc.communicate()}"
        assert time.monotonic() - t0 < timeout, "the writer never started"
        time.sleep(0.02)


def _contents(path: Path) -> dict:
    out = {}
    with h5py.File(path, "r") as f:
        f.visititems(lambda n, o: out.__setitem__(n, o[()]) if isinstance(o, h5py.Dataset) else None)
        out["attrs"] = {k: v for k, v in f.attrs.items()}
    return out


@pytest.mark.slow
def test_second_writer_is_refused_and_a_finished_file_survives_another_run(tmp_path):
    """Two real processes on one file (issue 13.1): the second, started while the first
    writes, exits 2 with one line and touches nothing; a later --overwrite killed before
    its first checkpoint leaves the finished file byte for byte as it was."""
    scn = tmp_path / "s.toml"
    scn.write_text(TEXT)
    out = tmp_path / "same.h5"
    lock = tmp_path / ".same.h5.lock"
    first = _cli("run", str(scn), "--out", str(out), "--overwrite", "--quiet")
    try:
        _wait_for(lock, first)
        second = _cli("run", str(scn), "--out", str(out), "--overwrite", "--quiet")
        o2, e2 = second.communicate(timeout=300)
        assert second.returncode == 2, (o2, e2)
        lines = e2.strip().splitlines()
        assert len([ln for ln in lines if "error" in ln]) == 1, e2
        assert "another process" in lines[-1] and str(out) in lines[-1]
        assert f"pid {first.pid}" in lines[-1]
        assert first.poll() is None, "the first run ended before the second was refused"
        o1, e1 = first.communicate(timeout=600)
    finally:
        if first.poll() is None:
            first.kill()
    assert first.returncode == 0, e1
    assert f"wrote {out}" in o1
    run = read_run(out)
    assert run.complete and run.time_s.size > 19000
    before = out.read_bytes()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["s.toml", "same.h5"]

    # a third run replacing it, killed as soon as it holds the lock, before its first
    # checkpoint: the finished file is untouched. (Its whole run in one chunk: with the
    # program in the cache a 100-step chunk reached its checkpoint within the 0.2 s on a
    # fast machine, and the overwrite then replaced the file, as it should)
    scn3 = tmp_path / "one-chunk" / "s.toml"
    scn3.parent.mkdir()
    assert "chunk_steps = 100\n" in TEXT
    scn3.write_text(TEXT.replace("chunk_steps = 100\n", "chunk_steps = 1000000\n"))
    third = _cli("run", str(scn3), "--out", str(out), "--overwrite", "--quiet")
    try:
        _wait_for(lock, third)
        time.sleep(0.2)
    finally:
        os.kill(third.pid, signal.SIGKILL)
        third.communicate()
    assert out.read_bytes() == before
    assert read_run(out).complete
    # its leftovers (a stale lock and temporary file) do not stop the next writer
    w = RunWriter(out, scenario_text="x", version="0", groups={}, x_m=[0.0, 1.0], overwrite=True)
    with pytest.raises(RunBusyError, match="another process"):
        RunWriter(out, scenario_text="x", version="0", groups={}, x_m=[0.0, 1.0], overwrite=True)
    with pytest.raises(RunBusyError):
        RunWriter.resume(out)
    w.close(complete=False)
    assert out.read_bytes() == before  # it wrote nothing: the old file stays


@pytest.fixture(scope="module")
def streamed(tmp_path_factory):
    """One run through run_to_file (fields streamed, not kept) and the same run kept in
    memory by simulate, for comparison."""
    from transient.runner import run_to_file, simulate

    d = tmp_path_factory.mktemp("streamed")
    scn = parse_scenario(SHORT, source="s.toml")
    res = run_to_file(scn, d / "r.h5")
    return scn, res, d / "r.h5", simulate(scn)


def test_run_to_file_streams_what_simulate_keeps(streamed):
    scn, res, path, mem = streamed
    run = read_run(path)
    assert run.complete and res.resumed_at_step is None
    np.testing.assert_array_equal(run.time_s, mem.series["time_s"])
    for k, v in run.series.items():
        np.testing.assert_array_equal(v, mem.series[k], err_msg=k)
    np.testing.assert_array_equal(run.field_time_s, mem.field_time_s)
    assert set(run.fields) == set(FIELDS)
    for k, v in run.fields.items():
        np.testing.assert_array_equal(v, mem.fields[k].astype(v.dtype), err_msg=k)
    # the check read back from the file (one snapshot, the last rows) is check_run's
    assert res.check is not None and res.check.values == check_run(path).values


def test_the_grid_is_one_object_and_the_run_file_describes_it(streamed):
    """build_model's Grid is the model's grid (no second copy of the numbers) and the
    run file's axis and attributes are its SI views."""
    from transient.model import Discretisation, Grid, build_model

    scn, res, path, mem = streamed
    model, grid = build_model(scn)
    assert Discretisation is Grid and isinstance(grid, Grid) and mem.disc == grid == res.disc
    assert (float(model.dx), float(model.x0)) == (grid.dx, grid.x0)
    assert (model.n_grid, model.n_win) == (grid.n_grid, grid.n_win)
    np.testing.assert_array_equal(grid.x, model.x_grid)
    R = scn.problem.radius_m
    # the grid's own contract (numerics.cells_per_contact, the end time in whole steps)
    assert 2 * grid.a_est / grid.dx == pytest.approx(scn.numerics.cells_per_contact, rel=1e-12)
    assert grid.n_steps * grid.dt_s == pytest.approx(scn.t_end, rel=1e-12)
    assert grid.a_max >= grid.a_est and grid.n_win % 2 == 0
    with h5py.File(path, "r") as f:
        np.testing.assert_array_equal(f["x_m"][()], grid.x_m)
        assert f.attrs["dx_m"] == grid.dx * R and f.attrs["dt_s"] == grid.dt_s
        assert f.attrs["n_window"] == grid.n_win and f.attrs["n_steps"] == grid.n_steps
        assert f.attrs["reference_length_m"] == grid.reference_length * R
    assert (grid.x0_m, grid.a_est_m, grid.a_max_m) == (grid.x0 * R, grid.a_est * R, grid.a_max * R)


def test_a_kept_run_stays_scaled_with_one_conversion_to_si(streamed):
    """simulate keeps the simulator's scaled output (raw, snapshots); its SI views are
    the writer's conversion of exactly those arrays (docs/model.md section 3 scales)."""
    from transient.core.stepper import Diagnostics
    from transient.runner import fields_si, series_si

    scn, _, path, mem = streamed
    p = scn.problem
    d = mem.raw["diag"]
    assert isinstance(d, Diagnostics) and d.W.shape == mem.raw["t"].shape
    assert set(mem.snapshots) == {"zn", "zt", "P", "q"}
    assert mem.snapshots["P"].shape == (len(mem.field_time_s), mem.disc.n_grid)
    # scaled in memory: the SI series are the raw arrays times the scales, bit for bit
    np.testing.assert_array_equal(mem.series["position_m"], mem.raw["xc"] * p.radius_m)
    np.testing.assert_array_equal(mem.series["normal_load_N_per_m"], d.W * p.force_scale_N_per_m)
    np.testing.assert_array_equal(mem.fields["pressure_Pa"], mem.snapshots["P"] * p.stress_scale_Pa)
    assert np.max(mem.snapshots["P"]) < 1.0 < np.max(mem.fields["pressure_Pa"])
    # mu_R = M/W (eq. 4.2) from the scaled moment and load, 0 while unloaded
    assert np.all(d.W > 0)
    np.testing.assert_allclose(mem.series["rolling_friction_coefficient"],
                               mem.series["moment_N"] / (mem.series["normal_load_N_per_m"]
                                                         * p.radius_m), rtol=1e-13)
    unloaded = dict(mem.raw, diag=d._replace(W=np.where(np.arange(d.W.size) < 3, 0.0, d.W)))
    conv = series_si(scn, unloaded)
    np.testing.assert_array_equal(conv["rolling_friction_coefficient"][:3], 0.0)
    np.testing.assert_array_equal(conv["rolling_friction_coefficient"][3:],
                                  mem.series["rolling_friction_coefficient"][3:])
    # the views are the converters applied to what is kept (and equal the file: above)
    assert conv.keys() == mem.series.keys()
    last = fields_si(scn, mem.model, mem.final)
    for k, v in last.items():
        np.testing.assert_array_equal(mem.fields[k][-1], v, err_msg=k)


def test_fields_are_compressed_and_open_with_xarray(streamed):
    xr = pytest.importorskip("xarray")
    _, _, path, mem = streamed
    with h5py.File(path, "r") as f:
        for k in FIELDS:
            assert f[k].compression == "gzip" and f[k].chunks == (1, f["x_m"].shape[0]), k
        raw = sum(f[k].size * f[k].dtype.itemsize for k in FIELDS)
        stored = sum(f[k].id.get_storage_size() for k in FIELDS)
    assert stored < raw / 3, (stored, raw)  # zeros away from the contact and the travel
    with xr.open_dataset(path, engine="h5netcdf") as ds:
        np.testing.assert_array_equal(ds["pressure_Pa"].values, mem.fields["pressure_Pa"])
        assert ds["pressure_Pa"].dims == ("field_time_s", "x_m")


def test_simulate_without_keeping_needs_a_writer(streamed):
    from transient.runner import simulate

    with pytest.raises(ValueError, match="writer"):
        simulate(streamed[0], keep=False)


def test_dry_run_prints_the_estimates(tmp_path, capsys):
    scn = tmp_path / "s.toml"
    scn.write_text(TEXT)
    assert main(["run", str(scn), "--dry-run"]) == 0
    out = capsys.readouterr().out
    from transient.model import build_model
    from transient.runner import estimate_run

    s = parse_scenario(TEXT, source=str(scn))
    est = estimate_run(s, build_model(s)[1])
    assert f"{est.n_steps} steps" in out and "estimated wall time" in out
    assert "file" in out and "peak memory" in out
    assert est.n_snapshots == 21  # t = 0 and every 1 s to 20 s
    assert 0 < est.file_bytes <= est.file_bytes_max


def test_a_run_too_big_for_the_disk_is_refused_unless_forced(tmp_path, capsys, monkeypatch,
                                                             streamed):
    import shutil

    scn = tmp_path / "s.toml"
    scn.write_text(SHORT)
    out = tmp_path / "r.h5"
    real = shutil.disk_usage
    monkeypatch.setattr(shutil, "disk_usage",
                        lambda p: real(p)._replace(free=1000))  # a nearly full disk
    assert main(["run", str(scn), "--out", str(out), "--quiet"]) == 2
    err = [ln for ln in capsys.readouterr().err.splitlines() if ": error: " in ln]
    assert len(err) == 1 and "output.field_interval_s" in err[0] and "--force" in err[0]
    assert not out.exists()
    # the dry run says so, and exits as the run would (it exited 0: a new user's finding)
    assert main(["run", str(scn), "--dry-run"]) == 2
    err = capsys.readouterr().err
    assert "error: " in err and "output.field_interval_s" in err and "would be refused" in err
    assert main(["run", str(scn), "--dry-run", "--force"]) == 0   # told to go ahead: warnings
    err = capsys.readouterr().err
    assert "warning: " in err and "output.field_interval_s" in err and "error" not in err
    assert main(["run", str(scn), "--out", str(out), "--quiet", "--force"]) == 0
    assert f"wrote {out}" in capsys.readouterr().out and read_run(out).complete


def test_a_chunk_holds_a_bounded_amount_of_field_snapshots():
    from transient.runner import CHUNK_FIELD_BYTES, cadence
    from transient.scenario import Output

    out = Output(field_interval_s=1e-3, chunk_steps=500)
    assert cadence(out, 1e-3, 10**6) == (500, 1, 1)  # no grid given: as the settings say
    for n_grid in (10, 10**4, 10**5, 10**7):
        chunk, snap_every, field_every = cadence(out, 1e-3, 10**6, n_grid)
        assert snap_every == field_every == 1 and chunk >= 1
        if 32 * n_grid <= CHUNK_FIELD_BYTES:  # else one snapshot per chunk, never fewer
            assert chunk == 500 or (chunk // snap_every) * 32 * n_grid <= CHUNK_FIELD_BYTES
        assert chunk == max(1, min(500, CHUNK_FIELD_BYTES // (32 * n_grid)))


def test_progress_eta_leaves_out_the_first_chunks_compilation(monkeypatch, capsys):
    """The ETA comes from the rate after the first chunk (which holds a first run's
    compilation): 10 s of compiling and 1 s per 100 steps after it gives 8 s left at
    step 200 of 1000, not 44 s (a new-user finding: 230 s shown for a 7.8 s rest)."""
    import transient.runner as rn

    clock = iter([0.0, 10.1, 11.1])          # start; after chunk 1; after chunk 2
    monkeypatch.setattr(rn._time, "perf_counter", lambda: next(clock))
    bar = rn._Progress(1000, True)
    bar.update(100, 0.1)
    # after the first chunk alone no rate is known yet: no number (it said 89.9 s here,
    # 14 s for the quick start's 0.4 s rest)
    assert capsys.readouterr().err.rstrip().endswith("eta -")
    bar.update(200, 0.2)
    err = capsys.readouterr().err
    assert err.rstrip().endswith("eta 8.0 s"), err


def test_a_long_estimate_says_it_in_hours_or_days():
    """A dry run's 3.51e+05 s read as nothing to a new user: it says about 4.1 days."""
    from transient.runner import RunEstimate

    est = lambda s: RunEstimate(n_steps=10, n_snapshots=2, n_chunks=1, wall_s=s, file_bytes=1e3,
                                file_bytes_max=2e3, peak_memory_bytes=1e8, cached=True).describe()
    assert "estimated wall time 3.51e+05 s (about 4.1 days)" in est(3.51e5)
    assert "estimated wall time 5e+03 s (about 1.4 hours)" in est(5000.0)
    assert "estimated wall time 30 s (its" in est(30.0)
    assert "(about 120 days)" in est(120 * 86400.0)      # not 1.2e+02 days


def test_the_estimate_learns_this_machine(tmp_path, monkeypatch):
    """The cost model's calibration (transient.runner, `_calibration`): each finished run
    records its measured/modelled time after the first chunk and its compile time; the
    estimate then scales the run's part by the median ratio and takes the median compile
    time of this machine (the constants, fitted on one machine, were 2-10 times off on
    another: a new user's 106 s estimate for 14 s). A broken file is ignored."""
    from transient import runner
    from transient.model import build_model

    path = tmp_path / "timings.json"
    monkeypatch.setattr(runner, "_calibration_file", lambda: (str(path), "this-machine"))
    scn = parse_scenario(SHORT)
    model, disc = build_model(scn)
    base = runner.estimate_run(scn, disc)   # no file: the constants
    assert runner._calibration() == (1.0, runner._COMPILE_S)
    fixed = runner._START_S + runner._CHECK_S
    run_part = base.wall_s - fixed - runner._COMPILE_S
    # three runs recorded (ratios 1.5, 2, 9: the median 2; compile 6, 8, 30 s: 8)
    for ratio, comp in ((1.5, 6.0), (2.0, 8.0), (9.0, 30.0)):
        first = comp + ratio * runner._run_cost(scn, disc, 100)
        rest = 0.3 / runner._run_cost(scn, disc, 1)   # 0.3 s of the model's steps: measured
        runner._record_timing(scn, disc, first + ratio * runner._run_cost(scn, disc, rest),
                              first, 100, 100 + rest, compiled_now=True)
    factor, comp = runner._calibration()
    assert factor == pytest.approx(2.0) and comp == pytest.approx(8.0)
    est = runner.estimate_run(scn, disc)
    assert est.wall_s - fixed - comp == pytest.approx(2.0 * run_part)
    assert "compilation included, about 8 s" in est.describe()   # (no model: cache not looked up)
    # another machine's entries are not this one's; the last 20 kept
    data = __import__("json").loads(path.read_text())
    assert list(data) == ["this-machine"] and len(data["this-machine"]["step"]) == 3
    for _ in range(30):
        runner._record_timing(scn, disc, 10.0, 1.0, 100, 100 + rest, compiled_now=False)
    data = __import__("json").loads(path.read_text())
    assert len(data["this-machine"]["step"]) == 20 and len(data["this-machine"]["compile_s"]) == 3
    # too short a run records no ratio; a broken file reads as none
    runner._record_timing(scn, disc, 0.1, 0.05, 100, 150, compiled_now=False)
    assert len(__import__("json").loads(path.read_text())["this-machine"]["step"]) == 20
    path.write_text("{not json")
    assert runner._calibration() == (1.0, runner._COMPILE_S)
    runner._record_timing(scn, disc, 10.0, 1.0, 100, 100 + rest, compiled_now=False)  # anew
    assert len(__import__("json").loads(path.read_text())["this-machine"]["step"]) == 1


def test_a_run_records_its_timing_and_a_bad_file_does_not_fail_it(tmp_path, monkeypatch):
    """`run_to_file` records this machine's timing at its end (`_record_timing` from
    `simulate`: the steps after the first chunk, and whether it compiled); a timings
    file of another shape (valid JSON, not ours) neither fails the run nor the dry run
    (an independent review: an AttributeError failed every finished run)."""
    import json

    from transient import runner
    from transient.runner import run_to_file

    path = tmp_path / "timings.json"
    monkeypatch.setattr(runner, "_calibration_file", lambda: (str(path), "m"))
    seen = []
    real = runner._record_timing
    monkeypatch.setattr(runner, "_record_timing", lambda *a, **k: seen.append((a, k)) or real(*a, **k))
    scn = parse_scenario(SHORT)
    run_to_file(scn, tmp_path / "a.h5", check=False)
    (s, disc, wall, first_s, first_steps, steps), kw = seen[-1]
    assert steps == disc.n_steps and 0 < first_steps <= steps and 0 < first_s <= wall
    assert set(kw) == {"compiled_now"}
    for junk in ({"m": 5}, {"m": {"step": "x", "compile_s": [1e9, "y"]}}, [1, 2]):
        path.write_text(json.dumps(junk))
        assert runner._calibration() == (1.0, runner._COMPILE_S)
        run_to_file(scn, tmp_path / "a.h5", overwrite=True, check=False)   # finishes
        assert read_run(tmp_path / "a.h5").complete
