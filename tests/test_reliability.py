"""Reliability of `viscoroll run` (issue 6.2-6.5): validity warnings against closed
forms, the grid guarantee, a real SIGKILL then --resume against an uninterrupted
run, a forced solver failure, bitwise determinism of the run file.

The runs are tiny (12 cells per contact, a window of ~20 cells) and share one
compiled shape (in this process) except the failure run; the killed run is a
subprocess. Scenario groups: steel on steel (E* = 115 GPa), R = 0.05 m
(tests/transient_cases.py)."""

from __future__ import annotations

import math
import os
import re
import signal
import subprocess
import sys
import time
from pathlib import Path

import h5py
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from steady import solve_normal
from transient.cli import main
from transient.model import build_model
from transient.output import read_run
from transient.scenario import parse_scenario
from transient.core.stepper import Failure
from transient.validity import check_grid, validity_warnings, window_index_range

from transient_cases import H, R, scenario_text

ROOT = Path(__file__).resolve().parents[1]


def _warn(text: str) -> list[str]:
    s = parse_scenario(text)
    model, disc = build_model(s)
    return validity_warnings(s, model, disc)


def _number(pattern: str, lines: list[str]) -> float:
    """The number captured by ``pattern`` in the one line it matches."""
    hits = [m for m in (re.search(pattern, ln) for ln in lines) if m]
    assert len(hits) == 1, (pattern, lines)
    return float(hits[0].group(1))


# --- 6.2 validity warnings: numbers against closed forms -----------------------------

def test_narrow_contact_at_a_light_load_hertz():
    # no layer: a = R sqrt(2W) (Hertz, docs/model.md 5.1); the grid is sized at the peak
    # load, so at W/1000 the contact spans 16 sqrt(1e-3) = 0.506 cells
    text = scenario_text(time_s=[0, 0.01, 0.02], load_W=[0, 1e-5, 1e-8], velocity=[0.1] * 3,
                         tangential=[0, 0, 0], numerics=dict(cells_per_contact=16))
    w = _warn(text)
    cells = _number(r"spans ([\d.e+-]+) cells", w)
    assert cells == pytest.approx(16 * math.sqrt(1e-3), abs=0.006)
    assert "t = 0.02 s" in w[0]
    same = scenario_text(time_s=[0, 0.01, 0.02], load_W=[0, 1e-5, 1e-5], velocity=[0.1] * 3,
                         tangential=[0, 0, 0], numerics=dict(cells_per_contact=16))
    assert _warn(same) == []


def test_time_step_moving_more_than_a_cell():
    W, cpc = 1e-5, 16
    dx = 2 * R * math.sqrt(2 * W) / cpc           # Hertz contact width / cells
    dt = 2.5 * dx / 0.1
    text = scenario_text(time_s=[0, 40 * dt], load_W=[W, W], velocity=[0.1, 0.1],
                         tangential=[0, 0], numerics=dict(cells_per_contact=cpc, dt_s=dt))
    w = _warn(text)
    assert _number(r"= ([\d.]+) cells of", w) == pytest.approx(2.5, rel=2e-3)
    ok = scenario_text(time_s=[0, 40 * dt], load_W=[W, W], velocity=[0.1, 0.1],
                       tangential=[0, 0], numerics=dict(cells_per_contact=cpc))
    assert not any("time step" in x for x in _warn(ok))


def test_layer_not_thin_against_the_contact():
    # a stiff elastic layer (C = 1e-5, no dashpot): a is Hertz's within 0.5 %
    # (C = 1e-4 widens it by 2.4 %); W chosen so that h/a_Hertz = 0.8
    W = (H / 0.8 / R) ** 2 / 2
    text = scenario_text(time_s=[0, 0.01], load_W=[W, W], velocity=[0.1, 0.1],
                         tangential=[0, 0], C=1e-5, K=0.0, numerics=dict(cells_per_contact=16))
    ratio = _number(r"h/a = ([\d.]+) >", _warn(text))
    assert ratio == pytest.approx(H / (solve_normal(0.0, 1e-5, W).D * R), rel=2e-3)
    assert ratio == pytest.approx(0.8, rel=5e-3)
    thick_ok = scenario_text(time_s=[0, 0.01], load_W=[16 * W, 16 * W], velocity=[0.1, 0.1],
                             tangential=[0, 0], C=1e-5, K=0.0, numerics=dict(cells_per_contact=16))
    assert not any("not thin" in x for x in _warn(thick_ok))  # h/a = 0.2


def test_penetration_beyond_small_strain_at_rest_winkler():
    # soft elastic layer at rest: rigid-body Winkler bound (docs/model.md 5.3)
    # p = (gamma - x^2/2R) lambda/h, W = (2/3) (a/R)^3 / C, v3 = gamma = a^2/(2R)
    C, W = 1.0, 1e-5
    a_R = (1.5 * C * W) ** (1 / 3)
    strain = 0.5 * a_R**2 * R / H
    assert strain > 0.1
    text = scenario_text(time_s=[0, 1.0], load_W=[W, W], velocity=[0.0, 0.0],
                         tangential=[0, 0], C=C, K=0.0, numerics=dict(dt_s=0.5))
    assert _number(r"v3/h = ([\d.]+) of", _warn(text)) == pytest.approx(strain, rel=2e-3)
    stiff = scenario_text(time_s=[0, 1.0], load_W=[W, W], velocity=[0.0, 0.0],
                          tangential=[0, 0], C=0.01, K=0.0, numerics=dict(dt_s=0.5))
    assert not any("penetration" in x for x in _warn(stiff))  # strain 0.007


def test_contact_may_outgrow_the_window_after_a_slow_crawl():
    # rolls at 0.1 m/s (the window is sized there), then crawls at 1e-5 m/s for 2 s:
    # the crawl moves 20 um, << a, so a point under its middle is pressed for ~2 s;
    # the creep compliance k_n t = 40 >> C, so the contact is Winkler's (docs/model.md 5.3)
    # with the compliance C + k_n t: a = R (3 (C + k_n t) W / 2)^(1/3) (the bodies'
    # own compliance, ~ a/R = 0.08, changes a by ~0.1 %)
    C, K, W = 0.1, 10.0, 1e-5
    text = scenario_text(time_s=[0, 0.01, 0.02, 2.02], load_W=[W] * 4,
                         velocity=[0.1, 0.1, 1e-5, 1e-5], tangential=[0] * 4, C=C, K=K,
                         V_ref=0.1, numerics=dict(cells_per_contact=16))
    s = parse_scenario(text)
    model, disc = build_model(s)
    w = validity_warnings(s, model, disc)
    dwell = _number(r"for up to ([\d.e+-]+) s", w)
    assert dwell == pytest.approx(2.0, rel=0.01)
    k_n = s.problem.rates()["k_n"]
    assert k_n == pytest.approx(K * 0.1 / R)
    a_creep = R * (1.5 * (C + k_n * dwell) * W) ** (1 / 3)
    assert _number(r"half-width ([\d.e+-]+) m >", w) == pytest.approx(a_creep, rel=5e-3)
    # rolling throughout: a pass lasts (4/3) a / V, the contact stays in the window
    steady = scenario_text(time_s=[0, 0.01, 0.02], load_W=[W] * 3, velocity=[0.1] * 3,
                           tangential=[0] * 3, C=C, K=K, V_ref=0.1,
                           numerics=dict(cells_per_contact=16))
    s = parse_scenario(steady)
    model, disc = build_model(s)
    assert not any("outgrow" in x for x in validity_warnings(s, model, disc))
    from transient.validity import dwell_time_s
    assert dwell_time_s(s, disc.a_est_m) == pytest.approx(
        4 / 3 * disc.a_est_m / 0.1, rel=0.02)


# --- 6.2 the travel never leaves the grid ----------------------------------------------

@settings(max_examples=25, deadline=None)
@given(st.lists(st.floats(-0.5, 0.5), min_size=2, max_size=5),
       st.floats(1.0, 5.0), st.sampled_from([8, 16, 40]))
def test_grid_covers_the_travel(V, margin, cpc):
    n = len(V)
    text = scenario_text(time_s=list(np.linspace(0, 0.02, n)), load_W=[1e-5] * n,
                         velocity=V if any(V) else [0.1] * n, tangential=[0] * n,
                         numerics=dict(cells_per_contact=cpc, grid_margin_contact_widths=margin))
    s = parse_scenario(text)
    model, disc = build_model(s)
    x0 = float(model.x0) * R
    check_grid(s.position_range_m, x0, disc.dx_m, disc.n_grid, disc.n_win)
    # the window around every sampled centre position lies on the grid, with the
    # margin of grid_margin_contact_widths estimated contact widths beyond it
    X = s.position_at(np.linspace(0, s.t_end, 200))
    i0 = np.round((X - x0) / disc.dx_m).astype(int) - disc.n_win // 2
    slack = margin * 2 * disc.a_max_m / disc.dx_m - 1
    assert i0.min() >= slack and (disc.n_grid - disc.n_win - i0.max()) >= slack


def test_check_grid_boundary_is_exact():
    x0, dx, n_win = -0.01, 1e-4, 20
    rng = (-0.003, 0.0071)
    i_lo, i_hi = window_index_range(rng, x0, dx, n_win)
    need = i_hi + n_win                     # cells the window needs at the high end
    check_grid(rng, x0, dx, need, n_win)    # exactly enough
    with pytest.raises(ValueError, match=r"^motion: the travel leaves the grid at its high end.*"
                       r"X_c = 0.0071 m.*needs 1 cells beyond"):
        check_grid(rng, x0, dx, need - 1, n_win)
    with pytest.raises(ValueError, match=r"^motion: the travel leaves the grid at its low end.*"
                       r"needs 3 cells below"):
        check_grid(rng, x0 + (i_lo + 3) * dx, dx, 10**6, n_win)


# --- 6.3 / 6.5: killed, resumed, repeated runs -----------------------------------------

KILL_TEXT = scenario_text(
    time_s=[0.0, 0.005, 10.0], load_W=[0.0, 1e-5, 1e-5], velocity=[0.1, 0.1, 0.1],
    tangential=[0.0, 0.0, 0.3], C=0.1, K=10.0, C1=0.26, K1=26.0, V_ref=0.1,
    numerics=dict(cells_per_contact=12, cells_per_step=1.0),
    output=dict(chunk_steps=100, field_interval_s=1.0))
# ~9900 steps of ~1 ms; chunks of 100 steps (a flush and a checkpoint each), field
# snapshots every 1000 steps (the interval of ~991 steps rounded to whole chunks)


# the SIGKILL protocol (a real kill mid-run, resume, an uninterrupted reference) costs about
# a minute of CI: its three tests run with -m slow; test_output and test_sweep keep a kill
# and a resume in the default suite
@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    """Two uninterrupted in-process runs (A, B) of KILL_TEXT, and one killed with
    SIGKILL in a subprocess (C, copied as C_killed before it is resumed)."""
    d = tmp_path_factory.mktemp("runs")
    scn = d / "s.toml"
    scn.write_text(KILL_TEXT)
    paths = {k: d / f"{k}.h5" for k in ("A", "B", "C")}
    for k in ("A", "B"):
        assert main(["run", str(scn), "--out", str(paths[k]), "--quiet"]) == 0
    env = dict(os.environ, PYTHONPATH=str(ROOT) + os.pathsep + os.environ.get("PYTHONPATH", ""))
    proc = subprocess.Popen([sys.executable, "-m", "transient.cli", "run", str(scn), "--out",
                             str(paths["C"])], cwd=ROOT, env=env, stdout=subprocess.DEVNULL,
                            stderr=subprocess.PIPE)
    seen, buf, t0 = 0, b"", time.monotonic()
    try:
        while seen < 3000:  # the progress bar: "step k/N" after each flushed chunk
            assert time.monotonic() - t0 < 300, "no progress"
            chunk = os.read(proc.stderr.fileno(), 4096)
            assert chunk, f"the run ended before the kill: {buf[-500:]!r}"
            buf += chunk
            steps = re.findall(rb"step (\d+)/(\d+)", buf)
            if steps:
                seen, total = map(int, steps[-1])
                assert seen < total, "the run finished before the kill"
        time.sleep(0.05)  # into the next chunk (~0.2 s each): not right after a flush
    finally:
        os.kill(proc.pid, signal.SIGKILL)
        proc.wait()
        proc.stderr.close()
    killed = d / "C_killed.h5"
    killed.write_bytes(paths["C"].read_bytes())
    return dict(paths, scenario=scn, killed=killed, seen=seen)


def _all_items(path):
    """Every dataset (path -> array) and attribute ((object, name) -> value) of a file."""
    data, attrs = {}, {}
    with h5py.File(path, "r") as f:
        def visit(name, obj):
            for k, v in obj.attrs.items():
                if k != "created_utc" and k != "DIMENSION_LIST" and k != "REFERENCE_LIST":
                    attrs[(name, k)] = v
            if isinstance(obj, h5py.Dataset):
                data[name] = obj[()]
        visit("/", f)
        f.visititems(visit)
    return data, attrs


@pytest.mark.slow
def test_killed_file_opens_and_holds_the_flushed_history(runs):
    k = read_run(runs["killed"])
    a = read_run(runs["A"])
    assert not k.complete and a.complete
    assert k.checkpoint_step is not None and k.checkpoint_step >= runs["seen"]
    n = len(k.time_s)
    assert runs["seen"] <= n < len(a.time_s)
    for name, v in k.series.items():         # the prefix of the uninterrupted history
        assert np.all(np.isfinite(v)), name
        np.testing.assert_array_equal(v, a.series[name][:n], err_msg=name)
    m = len(k.field_time_s)
    for name, v in k.fields.items():
        np.testing.assert_array_equal(v, a.fields[name][:m], err_msg=name)


@pytest.mark.slow
def test_resume_after_sigkill_ends_with_the_uninterrupted_history(runs, capsys):
    assert main(["run", str(runs["scenario"]), "--out", str(runs["C"]), "--resume",
                 "--quiet"]) == 0
    c, a = read_run(runs["C"]), read_run(runs["A"])
    assert c.complete
    np.testing.assert_allclose(c.time_s, a.time_s, rtol=1e-12, atol=0)
    assert set(c.series) == set(a.series) and set(c.fields) == set(a.fields)
    for name in a.series:
        np.testing.assert_allclose(c.series[name], a.series[name], rtol=1e-12,
                                   atol=1e-12 * np.max(np.abs(a.series[name])), err_msg=name)
    np.testing.assert_allclose(c.field_time_s, a.field_time_s, rtol=1e-12, atol=0)
    for name in a.fields:
        np.testing.assert_allclose(c.fields[name], a.fields[name], rtol=1e-12,
                                   atol=1e-12 * np.max(np.abs(a.fields[name])), err_msg=name)
    # a complete run cannot be resumed, and is not overwritten without --overwrite
    capsys.readouterr()
    assert main(["run", str(runs["scenario"]), "--out", str(runs["C"]), "--resume"]) == 2
    assert "run is complete, nothing to resume" in capsys.readouterr().err
    assert main(["run", str(runs["scenario"]), "--out", str(runs["C"])]) == 2
    assert "pass --overwrite" in capsys.readouterr().err


@pytest.mark.slow
def test_checkpoints_and_snapshots_follow_the_output_settings(runs):
    # chunk_steps = 100 is honoured although the snapshots are ~991 steps apart: the
    # killed run was checkpointed at a multiple of 100 steps; snapshots every 1000
    # steps (whole chunks), plus t = 0 and the end
    k, a = read_run(runs["killed"]), read_run(runs["A"])
    assert k.checkpoint_step % 100 == 0
    dt = a.time_s[0]
    n = len(a.time_s)
    expect = np.concatenate([[0.0], dt * np.arange(1000, n + 1, 1000), [dt * n]])
    np.testing.assert_allclose(a.field_time_s, expect, rtol=1e-12)


def test_same_scenario_gives_bitwise_the_same_file(runs):
    da, aa = _all_items(runs["A"])
    db, ab = _all_items(runs["B"])
    assert da.keys() == db.keys() and aa.keys() == ab.keys()
    assert "checkpoint/zn" in da and "pressure_Pa" in da
    for name in da:
        assert da[name].dtype == db[name].dtype, name
        assert da[name].tobytes() == db[name].tobytes(), name
    for key in aa:
        assert np.asarray(aa[key]).tobytes() == np.asarray(ab[key]).tobytes(), key


# --- 6.4 solver failure ---------------------------------------------------------------

def test_non_convergence_stops_with_time_step_residual_and_cause(tmp_path, capsys):
    # unloaded for 10 steps (the solves are trivial), then max_iterations = 1 fails
    # at the first loaded step
    text = scenario_text(time_s=[0.0, 0.01, 0.02, 0.03], load_W=[0.0, 0.0, 1e-5, 1e-5],
                         velocity=[0.1] * 4, tangential=[0.0] * 4, C=0.1, K=10.0, V_ref=0.1,
                         numerics=dict(cells_per_contact=12, max_iterations=1),
                         output=dict(chunk_steps=4, field_interval_s=0.008))
    scn = tmp_path / "s.toml"
    scn.write_text(text)
    out = tmp_path / "r.h5"
    s = parse_scenario(text)
    disc = build_model(s)[1]
    assert main(["run", str(scn), "--out", str(out), "--quiet"]) == 3
    err = capsys.readouterr().err.splitlines()[-1]
    # the first step whose end time has a load: t_k = k dt > 0.01 s
    k = math.floor(0.01 / disc.dt_s + 1e-9) + 1
    m = re.search(r"error: step (\d+) at t = ([\d.e+-]+) s: the normal contact iteration did "
                  r"not converge \(normal residual ([\d.e+-]+), .*normal iterations 1, ", err)
    assert m, err
    assert int(m.group(1)) == k and float(m.group(2)) == pytest.approx(k * disc.dt_s, rel=1e-5)
    assert float(m.group(3)) > s.numerics.tolerance
    assert "numerics.max_iterations = 1" in err and "raise max_iterations" in err
    assert Failure.NORMAL_NOT_CONVERGED.message in err
    assert f"kept in {out}" in err
    run = read_run(out)
    assert not run.complete
    assert len(run.time_s) == k - 1           # every step before the failed one
    np.testing.assert_allclose(run.time_s, disc.dt_s * np.arange(1, k), rtol=1e-12)
    for v in (*run.series.values(), *run.fields.values()):
        assert np.all(np.isfinite(v))
    assert np.all(run.fields["pressure_Pa"] == 0.0)   # unloaded until then


def test_non_finite_result_stops_the_run_and_is_not_written(tmp_path, monkeypatch):
    # a NaN that no failure code flags (here injected into the moment of one step)
    import transient.runner as sim
    from transient.output import RunWriter

    s = parse_scenario(KILL_TEXT)
    model, disc = build_model(s)
    chunk = s.output.chunk_steps      # < the field interval's steps: chunks keep their size
    n_bad = chunk + 37                # inside the second chunk
    t_bad = n_bad * disc.dt_s
    orig = sim.series_si

    def poisoned(scenario, raw):
        si = orig(scenario, raw)
        i = np.searchsorted(si["time_s"], t_bad * (1 - 1e-12))
        if i < len(si["time_s"]):
            si["moment_N"] = si["moment_N"].copy()
            si["moment_N"][i] = np.nan
        return si

    monkeypatch.setattr(sim, "series_si", poisoned)
    out = tmp_path / "r.h5"
    w = RunWriter(out, scenario_text=s.text, version="test", groups={}, x_m=model.x_grid * R)
    with pytest.raises(sim.SimulationError, match=rf"^step {n_bad} at t = ([\d.]+) s: a "
                       r"non-finite value \(NaN or inf\) in moment_N; it was not written"):
        sim.simulate(s, writer=w, stop_after_steps=n_bad + 100)
    w.close(complete=False)
    run = read_run(out)
    assert len(run.time_s) == n_bad - 1 and run.checkpoint_step == chunk
    for v in run.series.values():
        assert np.all(np.isfinite(v))


def test_the_grid_does_not_depend_on_the_blas_thread_count():
    """The grid is sized from steady solves whose last bits follow OpenBLAS's thread
    count; build_model keeps 10 digits of the estimates, so that a run and its resumption
    in another process (one BLAS thread in `viscoroll run`, more in a notebook or a test
    process) lie on the same grid, to the bit (the slow SIGKILL tests compare them
    bitwise; before, the approach differed by 4e-14)."""
    code = ("import sys; sys.path.insert(0, 'tests'); from test_reliability import KILL_TEXT; "
            "from transient import parse_scenario; from transient.model import build_model; "
            "g = build_model(parse_scenario(KILL_TEXT))[1]; "
            "print(repr((g.a_est, g.a_max, g.dx, g.x0, g.n_grid, g.n_win, g.dt_s, g.n_steps)))")
    out = []
    for threads in ("1", "2"):
        env = dict(os.environ, OPENBLAS_NUM_THREADS=threads,
                   PYTHONPATH=str(ROOT) + os.pathsep + os.environ.get("PYTHONPATH", ""))
        res = subprocess.run([sys.executable, "-c", code], cwd=ROOT, env=env,
                             capture_output=True, text=True, timeout=300)
        assert res.returncode == 0, res.stderr[-2000:]
        out.append(res.stdout.strip())
    assert out[0] == out[1], out
