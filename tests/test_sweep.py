"""Sweeps (transient.sweep, steady.operating): steady sweeps against point-by-point
solutions and Carter's closed form, the file (xarray, resume after a kill, failures),
bad input, the plot dispatch and a Dask cluster on 127.0.0.1."""

from __future__ import annotations

import dataclasses
import math
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from steady import solve_normal, solve_shear
from steady.operating import max_layer_penetration, operating_point
from transient.scenario import parse_scenario
from transient.sweep import STATUS, parse_sweep, read_sweep, run_sweep

ROOT = Path(__file__).resolve().parents[1]

LAYER = """
[cylinder]
radius_m = 0.05
youngs_modulus_Pa = 210e9
poisson_ratio = 0.3
[base]
youngs_modulus_Pa = 210e9
poisson_ratio = 0.3
[layer]
thickness_m = 8e-5
normal_modulus_Pa = 2.9e9
normal_viscosity_Pa_s = 1.44997e7
shear_modulus_Pa = 1.11536e9
shear_viscosity_Pa_s = 5.5768e6
[friction]
coefficient = {mu}
[motion]
time_s                   = [0.0, 0.01, 0.05]
normal_load_N_per_m      = [0.0, 90623.0, 90623.0]
velocity_m_per_s         = [0.1, 0.1, 0.1]
tangential_force_N_per_m = [0.0, 0.0, 0.0]
[numerics]
cells_per_contact = 16
"""

BARE = """
[cylinder]
radius_m = 0.05
youngs_modulus_Pa = 210e9
poisson_ratio = 0.3
[base]
youngs_modulus_Pa = 210e9
poisson_ratio = 0.3
[friction]
coefficient = 0.3
[motion]
time_s                   = [0.0, 1.0]
normal_load_N_per_m      = [1e5, 1e5]
velocity_m_per_s         = [1.0, 1.0]
tangential_force_N_per_m = [0.0, 0.0]
"""


def _files(folder: Path, scenario: str, sweep: str) -> Path:
    folder.mkdir(parents=True, exist_ok=True)
    (folder / "base.toml").write_text(scenario)
    (folder / "sweep.toml").write_text('scenario = "base.toml"\n' + sweep)
    return folder / "sweep.toml"


def _cli(*args, cwd=None, **kw):
    env = dict(os.environ, PYTHONPATH=str(ROOT))
    return subprocess.run([sys.executable, "-m", "transient.cli", *args], cwd=cwd, env=env,
                          capture_output=True, text=True, **kw)


def _same(a, b):
    """Bitwise equality of float arrays, NaN equal to NaN."""
    a, b = np.asarray(a), np.asarray(b)
    return a.shape == b.shape and np.array_equal(a.view(np.int64), b.view(np.int64))


# --- the steady reference at an operating point ------------------------------------------

def test_operating_point_hertz_edges_and_peak():
    """Bare half-plane: edges at -+a = D0 R, pmax = E* a/(2R) (Hertz), L = 0, mu_R = 0."""
    p = parse_scenario(BARE).problem
    op = operating_point(p, 1.0, 1e5)
    a = math.sqrt(2 * p.groups(1.0, 1e5).W) * p.radius_m
    assert op.contact_left_m == pytest.approx(-a, rel=1e-6)
    assert op.contact_right_m == pytest.approx(a, rel=1e-6)
    assert op.pmax_Pa == pytest.approx(p.E_star * a / (2 * p.radius_m), rel=1e-5)
    assert abs(op.L) < 1e-8 and abs(op.mu_R) < 1e-8


def test_operating_point_mirrors_for_negative_speed():
    """V < 0 is the mirror image: edges swapped and negated, Q and m flip sign, the
    paper-frame values (D, L, mu_R, T/(mu w), creepage) are unchanged."""
    p = parse_scenario(LAYER.format(mu=0.3)).problem
    fwd = operating_point(p, 0.1, 9e4, creepage=1e-3)
    bwd = operating_point(p, -0.1, 9e4, creepage=1e-3)
    assert bwd.contact_left_m == pytest.approx(-fwd.contact_right_m, rel=1e-12)
    assert bwd.contact_right_m == pytest.approx(-fwd.contact_left_m, rel=1e-12)
    assert bwd.tangential_force_N_per_m == pytest.approx(-fwd.tangential_force_N_per_m, rel=1e-12)
    assert bwd.moment_N == pytest.approx(-fwd.moment_N, rel=1e-12)
    for k in ("D", "L", "mu_R", "T_over_muW", "creepage"):
        assert getattr(bwd, k) == pytest.approx(getattr(fwd, k), rel=1e-12)
    # the slip velocity V - omega R = delta V flips with V
    assert bwd.slip_velocity_m_per_s == pytest.approx(-fwd.slip_velocity_m_per_s, rel=1e-12)


def test_operating_point_matches_the_solvers_and_full_sliding():
    """mu_R = (M_p - T)/W against the shear solver's own moment; force control reproduces
    the creepage control's force; |Q| >= mu w is full sliding with T = mu W."""
    p = parse_scenario(LAYER.format(mu=0.3)).problem
    g = p.groups(0.1, 9e4)
    sol = solve_normal(g.K, g.C, g.W)
    sh = solve_shear(sol, C1=g.C1, K1=g.K1, beta=g.beta, mu=g.mu, delta=1e-3)
    op = operating_point(p, 0.1, 9e4, creepage=1e-3)
    assert op.mu_R == pytest.approx(sh.mu_R, rel=1e-10)
    assert op.T == pytest.approx(sh.T, rel=1e-12)
    back = operating_point(p, 0.1, 9e4, tangential_force_N_per_m=op.tangential_force_N_per_m)
    assert back.creepage == pytest.approx(1e-3, rel=1e-3)
    full = operating_point(p, 0.1, 9e4, tangential_force_ratio=1.5)
    assert full.full_sliding and full.T == pytest.approx(g.mu * g.W) and math.isnan(full.creepage)
    locked = operating_point(p, 0.1, 9e4, creepage=1.0)
    assert locked.full_sliding and locked.T_over_muW == pytest.approx(1.0)
    assert op.delta_max == pytest.approx(float(np.max(sol.penetration(np.linspace(-1, 1, 4001)))),
                                         rel=1e-4)
    with pytest.raises(ValueError, match="at most one"):
        operating_point(p, 0.1, 9e4, creepage=1e-3, tangential_force_ratio=0.1)
    with pytest.raises(ValueError, match="velocity_m_per_s"):
        operating_point(p, 0.0, 9e4)


def test_max_layer_penetration_over_the_contact_only():
    P = np.array([0.0, 1.0, 2.0, 0.0])
    zn = np.array([5.0, 0.1, 0.2, 7.0])
    assert max_layer_penetration(0.5, P, zn) == pytest.approx(1.2)


# --- steady sweeps ---------------------------------------------------------------------------

@pytest.fixture(scope="module")
def speed_sweep(tmp_path_factory):
    """A steady mu_R(V) sweep (free rolling, mu = 0) run in this process."""
    d = tmp_path_factory.mktemp("speed")
    path = _files(d, LAYER.format(mu=0.0), 'mode = "steady"\n[axes]\n'
                  "speed_m_per_s = [0.003, 0.01, 0.03, 0.1, 0.3, 1.0]\n")
    res = run_sweep(path, d / "out.nc", processes=1)
    return path, d / "out.nc", res


def test_steady_speed_sweep_equals_point_by_point(speed_sweep):
    """Each point of the sweep is the steady normal solution at its speed (solve_normal
    from Problem.groups), bitwise (with BLAS on one thread, as in a sweep's task)."""
    threadpoolctl = pytest.importorskip("threadpoolctl")
    path, out, res = speed_sweep
    p = parse_sweep(path.read_text(), base_dir=path.parent).scenario.problem
    assert np.all(res.status == STATUS["ok"])
    for i, V in enumerate(res.axes[0][1]):
        g = p.groups(V, 90623.0)
        with threadpoolctl.threadpool_limits(1):
            sol = solve_normal(g.K, g.C, g.W)
        assert res.variables["mu_R"][i] == sol.mu_R
        assert res.variables["D"][i] == sol.D and res.variables["L"][i] == sol.L
        assert res.variables["delta_max"][i] == sol.delta_max


def test_ok_points_outside_the_model_limits_say_so(speed_sweep, tmp_path):
    """An ok point whose penetration is beyond small strain (v3/h > STRAIN_MAX: the slow
    points of this layer) carries the warning in its message, kept in the file; the
    others an empty one; `viscoroll sweep` counts them at the end."""
    from steady.params import STRAIN_MAX

    path, out, res = speed_sweep
    p = parse_sweep(path.read_text(), base_dir=path.parent).scenario.problem
    strain = res.variables["delta_max"] / (p.layer.thickness_m / p.radius_m)
    assert strain.max() > STRAIN_MAX > strain.min()        # both kinds in the sweep
    assert np.all(res.status == STATUS["ok"])
    for m, e in zip(res.message, strain):
        assert ("layer penetration beyond small strain" in m) == (e > STRAIN_MAX), (m, e)
        assert (m == "") == (e <= STRAIN_MAX)              # nothing else is outside here
    assert list(read_sweep(out).message) == list(res.message)
    small = _files(tmp_path, LAYER.format(mu=0.0), 'mode = "steady"\n[axes]\n'
                   "speed_m_per_s = [0.003, 0.01, 1.0]\n")
    r = _cli("sweep", str(small), "--out", str(tmp_path / "s.nc"), "--quiet")
    assert r.returncode == 0, r.stderr
    assert "warning: 2 ok points: layer penetration beyond small strain" in r.stderr, r.stderr
    assert "failed:" not in r.stderr


def test_sweep_file_opens_in_xarray(speed_sweep):
    xr = pytest.importorskip("xarray")
    _, out, res = speed_sweep
    with xr.open_dataset(out, engine="h5netcdf") as ds:
        assert ds["mu_R"].dims == ("speed_m_per_s",)
        assert ds["speed_m_per_s"].attrs["units"] == "m/s"
        for name in ("D", "L", "delta_max", "mu_R", "contact_left_m", "contact_right_m",
                     "pmax_Pa", "tangential_force_N_per_m", "creepage", "status", "message"):
            assert name in ds and "long_name" in ds[name].attrs and "units" in ds[name].attrs
        assert ds["contact_left_m"].attrs["units"] == "m"
        np.testing.assert_array_equal(ds["mu_R"].values, res.variables["mu_R"])
        np.testing.assert_array_equal(ds["speed_m_per_s"].values, res.axes[0][1])


def _carter(tmp_path, speeds, frac):
    p = parse_scenario(BARE).problem
    g = p.groups(1.0, 1e5)
    deltas = np.asarray(frac) * g.mu * g.D0
    path = _files(tmp_path, BARE, f'mode = "steady"\n[axes]\nspeed_m_per_s = {list(speeds)}\n'
                  f"creepage = [{', '.join(repr(float(x)) for x in deltas)}]\n")
    res = run_sweep(path, tmp_path / "carter.nc", processes=1)
    assert np.all(res.status == STATUS["ok"])
    frac = np.asarray(frac)
    exact = np.sign(frac) * (1 - (1 - np.abs(frac)) ** 2)
    for row in res.variables["T_over_muW"]:
        np.testing.assert_allclose(row, exact, rtol=5e-3)
    return res


def test_carter_traction_creepage_curve(tmp_path):
    """Carter: T/(mu W) = 1 - (1 - |delta| R/(mu a))^2 (bare half-plane, like materials),
    from a creepage sweep, within 0.5% (measured: 1.4e-5)."""
    _carter(tmp_path, [1.0], [-0.6, 0.3, 0.9])


@pytest.mark.slow
def test_carter_both_directions(tmp_path):
    """As above at V = +-1 m/s and five creepages; the fixed-frame force flips with V."""
    frac = [-0.6, 0.1, 0.3, 0.6, 0.9]
    res = _carter(tmp_path, [-1.0, 1.0], frac)
    Q = res.variables["tangential_force_N_per_m"]
    np.testing.assert_allclose(Q[0], -Q[1], rtol=1e-12)
    assert np.all(np.sign(Q[1]) == np.sign(frac))


def test_failing_point_is_recorded_and_the_sweep_goes_on(tmp_path, monkeypatch):
    import steady.operating as operating

    real = operating.operating_point

    def flaky(problem, V, w, **kw):
        if V == 0.1:
            raise RuntimeError("solver exploded (test)")
        return real(problem, V, w, **kw)

    monkeypatch.setattr(operating, "operating_point", flaky)
    path = _files(tmp_path, LAYER.format(mu=0.0), 'mode = "steady"\n[axes]\n'
                  "speed_m_per_s = [0.01, 0.1, 1.0]\n")
    res = run_sweep(path, tmp_path / "f.nc", processes=1)
    assert list(res.status) == [STATUS["ok"], STATUS["failed"], STATUS["ok"]]
    assert "solver exploded" in res.message[1]
    assert math.isnan(res.variables["mu_R"][1]) and np.isfinite(res.variables["mu_R"][[0, 2]]).all()
    back = read_sweep(tmp_path / "f.nc")
    assert "solver exploded" in back.message[1] and back.status[1] == STATUS["failed"]


def test_resume_after_a_kill(tmp_path):
    """SIGKILL a CLI sweep after some points; the file is valid and holds them; --resume
    finishes only the rest and the result equals an uninterrupted sweep, bitwise."""
    speeds = ", ".join(repr(float(v)) for v in np.geomspace(0.003, 3.0, 20))
    sweep = f'mode = "steady"\npoints_per_task = 1\n[axes]\nspeed_m_per_s = [{speeds}]\n"layer.thickness_m" = [8e-5]\n'
    path = _files(tmp_path, LAYER.format(mu=0.0), sweep)
    out = tmp_path / "k.nc"
    env = dict(os.environ, PYTHONPATH=str(ROOT))
    proc = subprocess.Popen([sys.executable, "-m", "transient.cli", "sweep", str(path), "--out",
                             str(out), "--processes", "1", "--quiet"], env=env,
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    try:
        t0 = time.time()
        n_ok = 0
        while time.time() - t0 < 120:
            if out.exists():
                try:
                    n_ok = int(np.sum(read_sweep(out).status == STATUS["ok"]))
                except (OSError, KeyError, ValueError):
                    n_ok = 0
            if n_ok >= 3 or proc.poll() is not None:
                break
            time.sleep(0.05)
        proc.send_signal(signal.SIGKILL)
    finally:
        proc.wait(timeout=30)
    part = read_sweep(out)
    ok = part.status == STATUS["ok"]
    assert 3 <= ok.sum() < ok.size, "the kill came too late to test anything"
    r = _cli("sweep", str(path), "--out", str(out), "--resume", "--processes", "1")
    assert r.returncode == 0, r.stderr
    assert f"sweep: {int((~ok).sum())}/{int((~ok).sum())} points" in r.stderr  # only the rest ran
    full = run_sweep(path, tmp_path / "full.nc", processes=1)
    back = read_sweep(out)
    assert np.all(back.status == STATUS["ok"])
    for k in ("mu_R", "D", "L", "delta_max"):
        assert _same(back.variables[k], full.variables[k]), k
    # a resume against another sweep's file is refused
    other = _files(tmp_path / "other", LAYER.format(mu=0.0), sweep.replace("8e-5", "9e-5"))
    with pytest.raises(ValueError, match="another sweep"):
        run_sweep(other, out, resume=True, processes=1)


def test_pool_equals_in_process(speed_sweep, tmp_path):
    """The steady points in a pool of processes give the in-process results, bitwise."""
    path, _, res = speed_sweep
    pooled = run_sweep(path, tmp_path / "pool.nc", processes=2)
    for k in res.variables:
        assert _same(pooled.variables[k], res.variables[k]), k


# --- bad input -----------------------------------------------------------------------

@pytest.mark.parametrize("body, key", [
    ("[axes]\nspin_rate = [1.0]\n", "axes.spin_rate"),
    ("[axes]\nspeed_m_per_s = []\n", "axes.speed_m_per_s"),
    ('[axes]\n"layer.thickness_m" = 1e-4\n', "axes.layer.thickness_m"),
    ('[axes]\n"motion.time_s" = [1.0]\n', "axes.motion.time_s"),
    ('[axes]\n"layer.thickness_m" = [1e-4, -1.0]\n', "layer.thickness_m"),
    ('[axes]\ncreepage = [0.0]\ntangential_force_ratio = [0.1]\n', "creepage, tangential_force_ratio"),
    ('[axes]\nspeed_m_per_s = [0.0, 1.0]\n', "axes.speed_m_per_s[0]"),
    ('mode = "sideways"\n', "mode"),
])
def test_bad_sweep_exit_2_names_the_key(tmp_path, body, key):
    path = _files(tmp_path, LAYER.format(mu=0.3), body)
    r = _cli("sweep", str(path), "--out", str(tmp_path / "x.nc"))
    assert r.returncode == 2, r.stderr
    assert key in r.stderr and "Traceback" not in r.stderr
    assert not (tmp_path / "x.nc").exists()


def _sweep_problems(folder, body: str) -> list:
    """The problems parse_sweep lists for a sweep file with the layer scenario and body."""
    from transient.scenario import ScenarioError

    path = _files(folder, LAYER.format(mu=0.3), body)
    with pytest.raises(ScenarioError) as exc:
        parse_sweep(path.read_text(), base_dir=path.parent)
    return exc.value.problems


def test_bad_sweep_names_every_problem(tmp_path):
    """Every bad value of every axis, scenario keys included, in one go (a new user's
    file with several mistakes was told of the first only)."""
    p = _sweep_problems(tmp_path / "a", '[axes]\nspeed_m_per_s = [0.1, 0.0, 0.2, -inf]\n'
                        'normal_load_N_per_m = [-5.0, 100.0, -3.0]\n'
                        '"layer.thickness_m" = [1e-4, -1.0, -2.0]\n"layer.bogus" = [1.0]\n')
    text = "\n".join(p)
    for part in ("speed_m_per_s[1]", "speed_m_per_s[3]", "normal_load_N_per_m[0]",
                 "normal_load_N_per_m[2]", "layer.thickness_m[1] = -1", "layer.thickness_m[2] = -2",
                 "layer.bogus"):
        assert part in text, (part, text)
    assert len(p) == 7, text
    # an unknown operating-point key: once, under its own table, and the axes' problems
    # (repeats among bad values included) still all reported (a new user's finding)
    p = _sweep_problems(tmp_path / "b",
                        '[operating_point]\nspeeed_m_per_s = 1.0\n"friction.coefficient" = -0.1\n'
                        '[axes]\n"layer.thickness_m" = [5e-5, -1e-4, 0.0]\nspeed_m_per_s = [0.0, 0.1, 0.1]\n')
    assert [x.split(":")[0] for x in p if "speeed" in x] == ["operating_point.speeed_m_per_s"], p
    for part in ("speed_m_per_s[0]", "speed_m_per_s: repeated", "operating_point.friction.coefficient",
                 "layer.thickness_m[1] = -0.0001", "layer.thickness_m[2] = 0 m"):
        assert sum(part in x for x in p) == 1, (part, p)
    assert len(p) == 6, p
    # a bad dotted operating value once (it was also sent on to the scenario's check,
    # which named it again with another range), and an axis with repeats still has its
    # values checked against the scenario (an independent review)
    p = _sweep_problems(tmp_path / "c", '[operating_point]\n"friction.coefficient" = "abc"\n'
                        '[axes]\n"layer.thickness_m" = [1e-4, 1e-4, -1.0]\n')
    assert sum("friction.coefficient" in x for x in p) == 1, p
    assert any("layer.thickness_m: repeated" in x for x in p), p
    assert any("layer.thickness_m[2] = -1" in x for x in p), p
    # a scenario-key axis holding a non-number: its numbers are still checked against the
    # scenario, each under its index (they were skipped, and named without an index)
    p = _sweep_problems(tmp_path / "d", '[axes]\n"layer.thickness_m" = [-1.0, 1e-4, "x", -2.0]\n')
    assert sorted(x.split(" =")[0] for x in p) == [f"axes.layer.thickness_m[{i}]" for i in (0, 2, 3)], p
    # a value that parses but overflows the scaled groups is refused before the sweep runs
    # (it failed every such point at run time, exit 0: a new user's finding)
    p = _sweep_problems(tmp_path / "e", '[axes]\n"layer.normal_viscosity_Pa_s" = [1e7, 5e-324]\n')
    assert len(p) == 1 and p[0].startswith("axes.layer.normal_viscosity_Pa_s[1] = 4.94066e-324 Pa s: "
                                           "gives the scaled group"), p


@pytest.mark.parametrize("option", [("--processes", "0"), ("--processes", "-1"), ("--workers", "0")])
def test_bad_process_counts_exit_2(tmp_path, option):
    """A process or worker count below 1 is refused, naming the option and its range
    (`--processes -1` ran a sweep and exited 0: a new user's finding)."""
    path = _files(tmp_path, BARE, 'mode = "steady"\n[axes]\nspeed_m_per_s = [1.0]\n')
    r = _cli("sweep", str(path), "--out", str(tmp_path / "x.nc"), *option)
    assert r.returncode == 2 and f"{option[0]} = {option[1]}" in r.stderr and "[1, 1024]" in r.stderr
    assert not (tmp_path / "x.nc").exists()


def test_missing_scenario_exit_2(tmp_path):
    path = tmp_path / "s.toml"
    path.write_text('scenario = "nowhere.toml"\n[axes]\nspeed_m_per_s = [1.0]\n')
    r = _cli("sweep", str(path), "--out", str(tmp_path / "x.nc"))
    assert r.returncode == 2 and "scenario" in r.stderr and "nowhere.toml" in r.stderr


def test_bad_out_exit_2_names_it(speed_sweep, tmp_path):
    """--out under a file, or a folder: one line naming --out and the cause, exit 2,
    before any point runs (before, the temporary file's name and HDF5's errno text)."""
    path, _, _ = speed_sweep
    (tmp_path / "afile").write_text("")
    r = _cli("sweep", str(path), "--out", str(tmp_path / "afile" / "x.nc"))
    assert r.returncode == 2 and "Not a directory" in r.stderr and "afile is a file" in r.stderr
    assert ".tmp" not in r.stderr and r.stderr.count("\n") == 1
    r = _cli("sweep", str(path), "--out", str(tmp_path))
    assert r.returncode == 2 and "is a folder" in r.stderr and "sweep file" in r.stderr


def test_plot_dispatches_sweep_files(speed_sweep, tmp_path):
    _, out, _ = speed_sweep
    r = _cli("plot", str(out), "--out", str(tmp_path / "pics"))
    assert r.returncode == 0, r.stderr
    pics = sorted(p.name for p in (tmp_path / "pics").glob("*.png"))
    assert "sweep_mu_R_vs_speed_m_per_s.png" in pics
    # free rolling without friction: T/(mu w) holds nothing (0/0) and is not drawn (a
    # new user's finding: all-zero traction plots of free-rolling sweeps)
    v = read_sweep(out).variables["T_over_muW"]
    assert not np.any(np.isfinite(v) & (v != 0.0)), v
    # a run file's option on a sweep file: drawn, with a warning (it was ignored silently)
    r = _cli("plot", str(out), "--out", str(tmp_path / "pics2"), "--gif")
    assert r.returncode == 0 and "--gif applies to run files; ignored" in r.stderr, r.stderr
    assert "sweep_T_over_muW_vs_speed_m_per_s.png" not in pics, pics


# --- Dask ------------------------------------------------------------------------------

def test_dask_cluster_equals_in_process(speed_sweep, tmp_path):
    """A real scheduler with two worker processes on 127.0.0.1; the sweep submitted to
    it equals the in-process one bitwise."""
    distributed = pytest.importorskip("distributed")
    path, _, res = speed_sweep
    spec = parse_sweep(path.read_text(), base_dir=path.parent)
    spec = dataclasses.replace(spec, points_per_task=2)
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                                  host="127.0.0.1", dashboard_address=None,
                                  death_timeout=60) as cluster:
        got = run_sweep(spec, tmp_path / "dask.nc", scheduler=cluster.scheduler_address)
        with distributed.Client(cluster) as c:
            assert len(c.scheduler_info()["workers"]) == 2
    for k in res.variables:
        assert _same(got.variables[k], res.variables[k]), k
    assert np.all(got.status == STATUS["ok"])
    # --workers N: run_sweep starts (and stops) its own local cluster
    own = run_sweep(spec, tmp_path / "own.nc", workers=2)
    for k in res.variables:
        assert _same(own.variables[k], res.variables[k]), k


@pytest.mark.parametrize("name", sorted(p.name for p in (ROOT / "scenarios" / "sweeps").glob("*.toml")))
def test_bundled_sweeps_parse(name):
    from transient.sweep import load_sweep

    spec = load_sweep(ROOT / "scenarios" / "sweeps" / name)
    assert spec.n_points >= 2 and spec.scenario.problem.layer is not None
    text = (ROOT / "scenarios" / "sweeps" / name).read_text()
    assert text.startswith("#") and "viscoroll sweep scenarios/sweeps/" in text


def test_scenario_key_axes_of_a_prony_layer(tmp_path):
    # the bundled rubber (a Prony layer: [layer.normal], [layer.shear], [layer.shift]
    # sub-tables): its temperature, a sub-table's key and another section's key are
    # swept (a new user's sweep crashed on every scenario-key axis of such a layer);
    # each point's scenario is the file's with that value written into its text
    from transient.scenario import load_scenario
    from transient.sweep import with_dotted

    text = (ROOT / "scenarios" / "rubber-roll.toml").read_text()
    base = load_scenario(str(ROOT / "scenarios" / "rubber-roll.toml"))
    for key, old, new in (("layer.temperature_C", "\ntemperature_C = 20.0", 40.0),
                          ("layer.normal.equilibrium_modulus_Pa",
                           "\nequilibrium_modulus_Pa = 5e6", 2e6)):
        assert text.count(old) == 1, old
        expect = parse_scenario(text.replace(old, f"{old.split(' =')[0]} = {new!r}"))
        assert with_dotted(base, {key: new}).problem == expect.problem, key
    with pytest.raises(Exception, match="layer.normal.moduli_Pa: not a scalar key"):
        with_dotted(base, {"layer.normal.moduli_Pa": 1e6})
    with pytest.raises(Exception, match="layer.bogus.x: unknown key"):
        with_dotted(base, {"layer.bogus.x": 1.0})
    path = _files(tmp_path, text, 'mode = "steady"\n[operating_point]\nspeed_m_per_s = 1.0\n'
                  'normal_load_N_per_m = 5000.0\n[axes]\n"layer.temperature_C" = [10.0, 40.0]\n')
    res = run_sweep(path, tmp_path / "t.nc", processes=1)
    assert list(res.status) == [STATUS["ok"]] * 2, res.message
    # warmer rubber relaxes faster: at 1 m/s (above the loss peak here) mu_R changes
    assert res.variables["mu_R"][0] != res.variables["mu_R"][1]


def test_map_cells_are_centred_on_their_points_on_a_log_axis():
    """A map's cell edges lie midway between the points on the axis' own scale:
    geometric means on a log speed axis, so that each speed's row has the same height
    there (with linear midpoints the lowest of 0.01, 0.1, 1 m/s was a sliver)."""
    from transient.plot_sweep import _edges

    np.testing.assert_allclose(_edges([0.01, 0.1, 1.0], True),
                               [10 ** -2.5, 10 ** -1.5, 10 ** -0.5, 10 ** 0.5], rtol=1e-12)
    np.testing.assert_allclose(_edges([-0.002, 0.0, 0.002], False), [-0.003, -0.001, 0.001, 0.003])
    e = _edges([0.5], True)
    assert e[0] < 0.5 < e[1]


def test_plot_warns_about_unfinished_points(speed_sweep, tmp_path, capsys):
    """A sweep file with pending points (killed, or in progress) is drawn with a warning
    that counts them (before: blank maps and no word)."""
    from transient.plot_sweep import plot_sweep_file
    from transient.sweep import _write, read_sweep

    _, out, _ = speed_sweep
    res = read_sweep(out)
    res.status[2:] = 0
    part = tmp_path / "part.nc"
    _write(part, res)
    capsys.readouterr()
    assert plot_sweep_file(part, tmp_path / "plots")
    err = capsys.readouterr().err
    assert "2 of 6 points finished ok" in err and "4 pending" in err, err


@pytest.mark.parametrize("finished", [0, 1])
def test_interrupted_sweep_says_what_it_kept(tmp_path, monkeypatch, capsys, finished):
    """Ctrl-C during a sweep: the message counts the finished points in the file (it
    said "the finished points are in ..." with none finished: a new user's finding)."""
    from transient import cli
    from transient import sweep as sw

    path = _files(tmp_path, BARE, 'mode = "steady"\n[axes]\nspeed_m_per_s = [1.0, 2.0]\n')
    real = sw._in_process

    def stopped(tasks):  # Ctrl-C after `finished` tasks (one point each)
        for i, rows in enumerate(real(tasks)):
            if i == finished:
                raise KeyboardInterrupt
            yield rows

    monkeypatch.setattr(sw, "_in_process", stopped)
    out = tmp_path / "x.nc"
    rc = cli.main(["sweep", str(path), "--out", str(out), "--processes", "1", "--quiet"])
    err = capsys.readouterr().err
    assert rc == 130 and int((sw.read_sweep(out).finished).sum()) == finished
    want = (f"{finished} of 2 points are finished" if finished else "no point had finished")
    assert want in err and "--resume" in err, err
