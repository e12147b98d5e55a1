"""Transient sweeps (transient.batch): a vmapped batch against the steady sweep at the
end states, a batch of one against `simulate`, and a Dask run against in-process."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from test_sweep import LAYER, _files, _same
from transient.sweep import STATUS, load_sweep, run_sweep

SWEEP = """mode = "{mode}"
[transient]
widths = 4
batch_size = 3
[axes]
speed_m_per_s = [-0.03, 0.1, 0.3]
"""


@pytest.fixture(scope="module")
def pair(tmp_path_factory):
    """The same sweep, transient (one batch of 3) and steady."""
    d = tmp_path_factory.mktemp("tsweep")
    tr = _files(d / "t", LAYER.format(mu=0.3), SWEEP.format(mode="transient"))
    st = _files(d / "s", LAYER.format(mu=0.3), SWEEP.format(mode="steady"))
    return (run_sweep(tr, d / "t.nc"), run_sweep(st, d / "s.nc", processes=1), tr)


def test_transient_end_states_agree_with_steady(pair):
    """End states of the vmapped batch (16 cells per contact, 4 contact widths rolled)
    against the steady sweep: D within 1.5%, L within 0.015, mu_R and Delta_max within
    3%, contact edges within 1.5% of the width (the discretisation error at 16 cells
    is ~1%, docs/studies.md); V < 0 is mirrored (edges in the fixed frame)."""
    tr, st, _ = pair
    assert np.all(tr.status == STATUS["ok"]), tr.message
    t, s = tr.variables, st.variables
    np.testing.assert_allclose(t["D"], s["D"], rtol=1.5e-2)
    np.testing.assert_allclose(t["L"], s["L"], atol=1.5e-2)
    np.testing.assert_allclose(t["mu_R"], s["mu_R"], rtol=3e-2)
    np.testing.assert_allclose(t["delta_max"], s["delta_max"], rtol=3e-2)
    width = s["contact_right_m"] - s["contact_left_m"]
    for k in ("contact_left_m", "contact_right_m"):
        assert np.all(np.abs(t[k] - s[k]) < 1.5e-2 * width), k
    # the steady copy in the transient file is the steady sweep, bitwise
    for k in ("D", "L", "mu_R", "delta_max", "pmax_Pa"):
        assert _same(t[f"{k}_steady"], s[k]), k
    np.testing.assert_allclose(t["pmax_Pa"], s["pmax_Pa"], rtol=3e-2)
    # free rolling: Q = 0 at the end state, to the solver's tolerance
    assert np.all(np.abs(t["T_over_muW"]) < 1e-6)
    # the approach is measured and shorter than the rolled distance
    for q in ("D", "L", "mu_R"):
        d = t[f"widths_to_1pct_{q}"]
        assert np.all((d >= 0) & (d < 4.0)), (q, d)
    # both say where the model's assumptions end (`point_warnings`): the slow point's
    # penetration is beyond small strain (v3/h = 0.21), the others' within (0.08, 0.05)
    beyond = lambda res: ["layer penetration beyond small strain" in m for m in res.message]
    assert beyond(tr) == beyond(st) == [True, False, False], (tr.message, st.message)


def test_points_of_different_windows_share_one_kernel():
    """Points whose windows differ in cells (one rests under load first: its contact
    creeps wider before it rolls) keep their runs' reference lengths, 4 windows each:
    ell/dx differs, and the shared G applies as G_scale G + G_shift J, each lane's the
    log kernel of its run alone (its cell and ell) on the batch's window."""
    from transient.batch import _point_scenario, batch_models
    from transient.core.kernels import log_kernel_matrix
    from transient.model import build_model
    from transient.scenario import parse_scenario

    scn = parse_scenario(LAYER.format(mu=0.3))
    rolling = _point_scenario(scn, dict(speed_m_per_s=0.1, normal_load_N_per_m=9e4), 3.0, 0.5)[0]
    resting = parse_scenario(LAYER.format(mu=0.3).replace(
        "time_s                   = [0.0, 0.01, 0.05]", "time_s = [0.0, 0.01, 0.03, 0.05]").replace(
        "normal_load_N_per_m      = [0.0, 90623.0, 90623.0]", "normal_load_N_per_m = [0.0, 9e4, 9e4, 9e4]").replace(
        "velocity_m_per_s         = [0.1, 0.1, 0.1]", "velocity_m_per_s = [0.0, 0.0, 0.1, 0.1]").replace(
        "tangential_force_N_per_m = [0.0, 0.0, 0.0]", "tangential_force_N_per_m = [0.0, 0.0, 0.0, 0.0]"))
    pts = [rolling, resting]
    grids = [build_model(p)[1] for p in pts]
    assert grids[0].reference_length / grids[0].dx != pytest.approx(grids[1].reference_length / grids[1].dx)
    models, _, _, G = batch_models(pts)
    assert models[1].G_shift is not None and float(models[1].G_shift) != 0.0
    for m, g in zip(models, grids):
        own = log_kernel_matrix(m.n_win, g.dx, g.reference_length)
        scale = 1.0 if m.G_scale is None else float(m.G_scale)    # None: the same cells
        np.testing.assert_allclose(scale * G + float(m.G_shift), own, rtol=0,
                                   atol=1e-14 * np.abs(own).max())


@pytest.mark.slow
def test_batch_of_one_equals_simulate(tmp_path):
    """A batch of one point is the convergence protocol run by `simulate` (same grid)."""
    from transient.batch import _point_scenario, run_batch
    from transient.runner import simulate
    from transient.scenario import parse_scenario

    scn = parse_scenario(LAYER.format(mu=0.3))
    values = dict(speed_m_per_s=0.1, normal_load_N_per_m=90623.0, creepage=5e-4)
    (i, status, msg, vals), = run_batch(scn, [(0, values)], widths=3.0, ramp_widths=0.5)
    assert status == STATUS["ok"], msg
    prot, info, op = _point_scenario(scn, values, 3.0, 0.5)
    res = simulate(prot)
    se = res.series
    R = prot.problem.radius_m
    n = max(8, int(round(1 / prot.numerics.cells_per_step)))
    cl, cr = se["contact_left_m"][-n:].mean() / R, se["contact_right_m"][-n:].mean() / R
    assert vals["D"] == pytest.approx(0.5 * (cr - cl), rel=1e-9)
    assert vals["tangential_force_N_per_m"] == pytest.approx(
        se["tangential_force_N_per_m"][-n:].mean(), rel=1e-9)


@pytest.mark.slow
def test_transient_dask_equals_in_process(pair, tmp_path):
    distributed = pytest.importorskip("distributed")
    tr, _, path = pair
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                                  host="127.0.0.1", dashboard_address=None) as cluster:
        got = run_sweep(load_sweep(path), tmp_path / "d.nc", scheduler=cluster.scheduler_address)
    for k in tr.variables:
        assert _same(got.variables[k], tr.variables[k]), k


@pytest.mark.parametrize("values", [
    dict(speed_m_per_s=-0.05, normal_load_N_per_m=9e4),
    dict(speed_m_per_s=0.2, normal_load_N_per_m=5e4, creepage=1e-3),
    dict(speed_m_per_s=0.1, normal_load_N_per_m=9e4, tangential_force_ratio=0.4),
])
def test_point_protocol_is_the_convergence_studys(values):
    """The batch's point scenario has the tables of `transient.study.convergence_scenario`
    (one home of the protocol: this keeps the copy from drifting)."""
    import dataclasses as dc

    from transient.batch import _point_scenario
    from transient.scenario import parse_scenario
    from transient.study import convergence_scenario

    scn = parse_scenario(LAYER.format(mu=0.3))
    mine, info, _ = _point_scenario(scn, values, 3.0, 0.5)
    V, w = values["speed_m_per_s"], values["normal_load_N_per_m"]
    if "creepage" in values:
        tang = dict(tangential_force_N_per_m=None, slip_velocity_m_per_s=np.full(2, values["creepage"] * V))
    else:
        Q = values.get("tangential_force_ratio", 0.0) * 0.3 * w
        tang = dict(tangential_force_N_per_m=np.full(2, Q), slip_velocity_m_per_s=None)
    const = dc.replace(scn, time_s=np.array([0.0, 1.0]), velocity_m_per_s=np.full(2, V),
                       normal_load_N_per_m=np.full(2, w), **tang)
    ref, rinfo = convergence_scenario(const, widths=3.0, ramp_widths=0.5)
    for k in ("time_s", "velocity_m_per_s", "normal_load_N_per_m", "tangential_force_N_per_m",
              "slip_velocity_m_per_s"):
        a, b = getattr(mine, k), getattr(ref, k)
        assert (a is None) == (b is None), k
        if a is not None:
            np.testing.assert_allclose(a, b, rtol=1e-12, atol=0, err_msg=k)
    assert mine.numerics == ref.numerics and info["t_ramp_s"] == pytest.approx(rinfo["t_ramp_s"], rel=1e-12)


def test_a_batch_of_one_has_the_grid_of_build_model():
    """One home of the grid: `batch_models` lays its grid out with build_model's own
    rules (`transient.model.grid_layout`, `time_step`), so a batch of one point is on
    the point's own `Grid`, bit for bit; two points of different contacts keep their
    own cells and steps (those of their runs alone), share the wider window in cells,
    and one kernel, scaled: each point's G_scale G (+ G_shift J) is the log kernel of its
    run alone (its cell and reference length) on the batch's window."""
    from transient.batch import GRID_BUCKET, _point_scenario, _round_up, _window_bucket, batch_models
    from transient.compiled import window_bucket
    from transient.core.kernels import log_kernel_matrix
    from transient.model import build_model, grid_layout
    from transient.scenario import parse_scenario

    scn = parse_scenario(LAYER.format(mu=0.3))
    pts = [_point_scenario(scn, dict(speed_m_per_s=V, normal_load_N_per_m=w), 3.0, 0.5)[0]
           for V, w in ((0.1, 9e4), (-0.05, 3e4))]
    grids = [build_model(p)[1] for p in pts]
    raws = []
    for p, g in zip(pts, grids):
        (m,), dts, steps, G = batch_models([p])
        # the point's own grid as laid out, widened to the batch's buckets (the window's
        # extra cells split over both ends, the cell centres kept, the grid's length
        # rounded up); build_model widens the same layout to the run's shape buckets
        _, win, x0, raw = grid_layout(p.numerics, g.a_est, g.a_max,
                                      np.asarray(p.position_range_m, float) / g.radius_m)
        raws.append(win)
        assert g.n_win == window_bucket(win) and g.x0 == x0 - ((g.n_win - win) // 2) * g.dx
        extra = _window_bucket(win) - win
        assert float(m.dx) == g.dx and m.n_win == win + extra
        assert m.G_scale is None and m.G_shift is None            # G as it is
        np.testing.assert_array_equal(G, log_kernel_matrix(m.n_win, g.dx, g.reference_length))
        assert float(m.x0) == x0 - (extra // 2) * g.dx
        assert g.n_grid >= raw + g.n_win - win and m.n_grid == _round_up(raw + extra, GRID_BUCKET)
        assert (dts[0], steps[0]) == (g.dt_s, g.n_steps)
    models, dts, steps, G = batch_models(pts)
    assert grids[0].dx != grids[1].dx                        # the test compares different cells
    assert models[0].n_win == _window_bucket(max(raws))
    for p, m, g, dt, n in zip(pts, models, grids, dts, steps):
        assert float(m.dx) == g.dx and (dt, n) == (g.dt_s, g.n_steps)
        # the window never reaches the grid's ends over the point's travel
        lo, hi = np.asarray(p.position_range_m, float) / g.radius_m
        x_end = float(m.x0) + (m.n_grid - 1) * float(m.dx)
        assert float(m.x0) < lo - 0.5 * m.n_win * g.dx and x_end > hi + 0.5 * m.n_win * g.dx
        own = log_kernel_matrix(m.n_win, g.dx, g.reference_length)   # the run's own ell
        shift = 0.0 if m.G_shift is None else float(m.G_shift)
        np.testing.assert_allclose(float(m.G_scale) * G + shift, own, rtol=0,
                                   atol=1e-14 * np.abs(own).max())
    assert float(models[0].G_scale) == 1.0 and float(models[1].G_scale) != 1.0


def test_the_reference_solve_sizes_the_batch_grid():
    """A batch sizes its grid from each point's steady reference (build_model's
    half_width), not from a second solve of the same problem: the grid is the one
    build_model chooses by itself (the same D to round-off), and a bad half_width is
    refused naming it."""
    from transient.batch import _point_scenario, _sizing_half_width
    from transient.model import build_model
    from transient.scenario import parse_scenario

    scn = parse_scenario(LAYER.format(mu=0.3))
    prot, _, op = _point_scenario(scn, dict(speed_m_per_s=0.1, normal_load_N_per_m=9e4), 3.0, 0.5)
    hw = _sizing_half_width(prot, op)
    assert hw == op.D
    own, given = build_model(prot)[1], build_model(prot, half_width=hw)[1]
    # the same D to round-off, and build_model keeps 10 digits of it (relative 5e-10 at
    # most): the same grid
    assert abs(hw / own.a_est - 1) < 1e-9 and given.a_est == own.a_est
    assert (given.n_win, given.n_grid, given.n_steps) == (own.n_win, own.n_grid, own.n_steps)
    assert given.dx == own.dx
    for bad in (0.0, -1.0, float("nan")):
        with pytest.raises(ValueError, match="half_width"):
            build_model(prot, half_width=bad)


def test_a_general_layer_sweeps_in_transient_mode(tmp_path):
    """A Prony layer (the bundled rubber roll: an equilibrium modulus and four branches
    per direction) in a transient sweep: its points finish and come out near the steady
    solution. Before, every such point crashed the sweep in the end state (it read the
    Maxwell groups, None for a general law): a new-user finding."""
    from transient.sweep import STATUS, run_sweep

    base = (Path(__file__).resolve().parents[1] / "scenarios" / "rubber-roll.toml").read_text()
    base = base.replace("cells_per_contact = 64", "cells_per_contact = 12")
    path = _files(tmp_path, base, 'mode = "transient"\n[transient]\nwidths = 3\n'
                  "[axes]\nspeed_m_per_s = [0.1]\n")
    res = run_sweep(path, tmp_path / "r.nc", processes=1)
    assert np.all(res.status == STATUS["ok"]), res.message
    v = res.variables
    # 12 cells per contact, 3 widths rolled: measured 1.3 % and 1.4 % off steady
    assert abs(v["D"][0] / v["D_steady"][0] - 1) < 0.03
    assert v["mu_R"][0] > 0 and abs(v["mu_R"][0] / v["mu_R_steady"][0] - 1) < 0.05


def test_plot_of_a_transient_sweep_draws_the_distance_to_steady(pair, tmp_path):
    """The transient mode's own outputs are drawn: the distances rolled to within 1 % of
    steady against the axis (a new user found no plot of them)."""
    from transient.plot_sweep import plot_sweep_file
    from transient.sweep import _write

    tr, _, _ = pair
    f = tmp_path / "t.nc"
    _write(f, tr)
    names = [p.name for p in plot_sweep_file(f, tmp_path / "plots")]
    assert "sweep_widths_to_1pct_vs_speed_m_per_s.png" in names, names
    assert np.all(np.isfinite(tr.variables["widths_to_1pct_mu_R"]))


def test_a_transient_file_of_the_shared_cell_layout_is_not_resumed(pair, tmp_path):
    """A transient sweep file without this version's layout attribute (written when a
    batch shared the finest contact's cell) is refused by --resume, which would mix two
    discretisations (1e-4 apart); the file is kept."""
    import shutil

    import h5py

    _, _, path = pair
    out = tmp_path / "old.nc"
    shutil.copy(path.parent.parent / "t.nc", out)
    with h5py.File(out, "r+") as f:
        assert int(f.attrs["transient_layout"]) == 2
        del f.attrs["transient_layout"]
        s = f["status"][()]
        s[0] = STATUS["pending"]
        f["status"][...] = s
    before = out.read_bytes()
    with pytest.raises(ValueError, match="shared the finest contact's cell"):
        run_sweep(load_sweep(path), out, resume=True)
    assert out.read_bytes() == before


def test_transient_pool_equals_in_process(pair, tmp_path):
    """Two batches in the default pool of worker processes, each pinned to its own core
    (`transient.sweep._init_worker`: XLA then runs the batch's program on one thread),
    give the in-process results, bitwise."""
    _, _, path = pair
    text = path.read_text().replace("batch_size = 3", "batch_size = 2")
    path2 = path.with_name("two_batches.toml")
    path2.write_text(text)
    spec = load_sweep(path2)
    here = run_sweep(spec, tmp_path / "here.nc", processes=1)
    pooled = run_sweep(spec, tmp_path / "pool.nc", processes=2)
    assert np.all(here.status == STATUS["ok"]), here.message
    for k in here.variables:
        assert _same(pooled.variables[k], here.variables[k]), k


def test_workers_get_disjoint_groups_of_cores():
    """`_core_groups`: the cores split into disjoint groups of near-equal size, one a
    worker; one core each, round robin, for more workers than cores."""
    from transient.sweep import _core_groups

    cores = [0, 1, 2, 3, 4, 5, 6]
    assert _core_groups(cores, 7) == [[c] for c in cores]
    assert _core_groups(cores, 9) == [[c] for c in cores]        # the initializer wraps round
    assert _core_groups(cores, 3) == [[0, 1, 2], [3, 4], [5, 6]]
    assert _core_groups(cores, 1) == [cores]


def _child_probe(q, counter, groups, parent):
    import ctypes
    import os

    from transient.sweep import _init_worker

    _init_worker(counter, groups, parent)
    sig = ctypes.c_int(0)
    ctypes.CDLL(None).prctl(2, ctypes.byref(sig))   # PR_GET_PDEATHSIG
    q.put((sorted(os.sched_getaffinity(0)), sig.value))


def test_a_pool_worker_is_pinned_and_ends_with_the_sweep():
    """The pool's initializer, in spawned processes as the pool starts them: the k-th
    worker on the k-th group of cores, and SIGTERM when the sweep's process dies
    (PR_SET_PDEATHSIG); VISCOROLL_PIN_WORKERS=off (groups None) leaves the mask."""
    import multiprocessing as mp
    import os
    import signal

    if not hasattr(os, "sched_setaffinity"):
        pytest.skip("no CPU affinity on this system")
    ctx = mp.get_context("spawn")
    mask = sorted(os.sched_getaffinity(0))
    counter, q = ctx.Value("i", 0), ctx.Queue()
    groups = [[c] for c in mask]
    got = []
    for g in (groups, groups, None):
        p = ctx.Process(target=_child_probe, args=(q, counter, g, os.getpid()))
        p.start()
        got.append(q.get(timeout=60))
        p.join(timeout=60)
    assert got[0] == ([mask[0]], signal.SIGTERM)
    assert got[1] == ([mask[1 % len(mask)]], signal.SIGTERM)
    assert got[2] == (mask, signal.SIGTERM)


def test_a_long_sweep_in_this_process_hints_at_the_pool(monkeypatch, capsys):
    """A transient sweep in this process says, after its second batch, that --processes
    N would run the rest on N cores, when the rest would take more than half a minute
    (a pool's start costs ~2 s: a short sweep gains nothing, a new user's finding); not
    on one core."""
    import transient.sweep as sw

    monkeypatch.setattr(sw, "_cores", lambda: 2)
    sw._pool_hint(10, 1.0)                       # 10 s left: not worth a pool
    assert capsys.readouterr().err == ""
    sw._pool_hint(40, 1.0)
    assert "--processes 2" in capsys.readouterr().err
    monkeypatch.setattr(sw, "_cores", lambda: 1)
    sw._pool_hint(400, 1.0)
    assert capsys.readouterr().err == ""


def test_processes_with_a_dask_cluster_is_refused(pair, tmp_path):
    """--processes with --workers or --scheduler: one of them (a new user's --processes 2
    --workers 2 ran on Dask, the option silently ignored)."""
    _, _, path = pair
    for kw in (dict(workers=2), dict(scheduler="tcp://127.0.0.1:1")):
        with pytest.raises(ValueError, match="processes and workers/scheduler"):
            run_sweep(load_sweep(path), tmp_path / "x.nc", processes=2, **kw)


def test_sigterm_during_a_pool_stops_it_as_ctrl_c_does(pair, tmp_path, monkeypatch, capsys):
    """SIGTERM (a batch scheduler's cancel, `timeout`) during a sweep's pool raises
    `Terminated` in the main thread, which ends the workers as Ctrl-C does; the command
    line then says "terminated", with the resume hint, and exits 143 (128 + 15)."""
    import signal

    import transient.sweep as sw
    from transient.cli import main

    before = signal.getsignal(signal.SIGTERM)
    old = sw._on_sigterm_interrupt()
    try:
        with pytest.raises(sw.Terminated):
            signal.raise_signal(signal.SIGTERM)
    finally:
        signal.signal(signal.SIGTERM, old)
    assert signal.getsignal(signal.SIGTERM) == before

    def stopped(*a, **k):
        raise sw.Terminated()

    monkeypatch.setattr(sw, "run_sweep", stopped)
    _, _, path = pair
    assert main(["sweep", str(path), "--out", str(tmp_path / "t.nc"), "--processes", "2"]) == 143
    assert "viscoroll sweep: terminated" in capsys.readouterr().err
