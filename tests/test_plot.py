"""`viscoroll plot` (transient.plot): pictures of a run file (issue 5, item 3).

The run file is synthetic (no simulator): the start-up scenario's text, a Hertz
pressure (docs/model.md section 6 / steady.reference) that moves with the cylinder across
the fixed grid, a Carter-like shear, and energy series that balance. The tests check
that the pictures are written as valid, non-blank images, that the steady overlay is
the steady solver's (independent rebuild from the groups), that the moving frame
puts the snapshot pressure peaks where the run's centre is, and that bad input is a
ValueError (exit 2 through the CLI's handler convention).
"""

from __future__ import annotations

import argparse
import math
from pathlib import Path

import re

import numpy as np
import pytest

from transient.output import RunWriter
from transient.plot import plot_run, register, steady_overlay
from transient.output import read_run

SCENARIO = Path(__file__).resolve().parents[1] / "scenarios" / "start-up.toml"
R, E, NU, W_LOAD, MU, V_END = 0.05, 210e9, 0.3, 90623.0, 0.3, 0.1


def _hertz(x, w):
    """Hertz line-contact pressure [Pa] at x [m] for load w [N/m] (like steel bodies)."""
    E_star = 1.0 / (2 * (1 - NU**2) / E)
    a = math.sqrt(4 * w * R / (math.pi * E_star)) if w > 0 else 0.0
    if a == 0.0:
        return np.zeros_like(x), 0.0
    p = 2 * w / (math.pi * a**2) * np.sqrt(np.clip(a**2 - x**2, 0, None))  # p0 = 2w/(pi a)
    return np.where(np.abs(x) < a, p, 0.0), a


def _integral(y, x) -> float:
    """int y dx over x in increasing order (trapezoid; x may be given decreasing)."""
    o = np.argsort(x)
    return float(np.trapezoid(np.asarray(y)[o], np.asarray(x)[o]))


def _moment_identity(ov) -> tuple[float, float]:
    """(overlay moment, int x p dx - R int tau dx): eq. 4.1 in the run's fixed sense."""
    return ov.moment_N, _integral(ov.x_m * ov.pressure_Pa, ov.x_m) - R * _integral(
        ov.shear_Pa, ov.shear_x_m)


def _write_run(path: Path, *, velocity_sign: float = 1.0, n_steps: int = 120, n_snap: int = 13,
               complete: bool = True, force_ratio: float | None = None,
               locked: bool = False) -> dict:
    """A small synthetic run: load ramp at rest, then rolling at V_END; returns its arrays.

    force_ratio: Q = force_ratio mu w throughout (else a small oscillating Q).
    locked: the scenario controls the slip velocity and the cylinder does not turn
    (V - omega R = V, delta = 1: the paper's total sliding)."""
    t_end = 0.06
    t = np.linspace(t_end / n_steps, t_end, n_steps)
    w = W_LOAD * np.clip(t / 0.005, 0, 1)
    V = velocity_sign * V_END * np.clip((t - 0.005) / 0.01, 0, 1)
    V0 = np.concatenate([[0.0], V])
    X = np.cumsum(0.5 * (V0[1:] + V0[:-1]) * np.diff(np.concatenate([[0.0], t])))  # trapezoid
    x = np.linspace(-3e-3, 8e-3, 1100) if velocity_sign >= 0 else np.linspace(-8e-3, 3e-3, 1100)
    a_all = np.array([_hertz(np.zeros(1), wi)[1] for wi in w])
    slip = V.copy() if locked else 1e-3 * V
    ext = np.cumsum(w * 1e-9 + 1e-3 * np.abs(V))
    stored = 0.5 * w * 1e-9 * np.ones_like(t)
    dn, ds, fr = 0.3 * (ext - stored), 0.1 * (ext - stored), 0.6 * (ext - stored)
    series = {
        "time_s": t, "position_m": X, "velocity_m_per_s": V, "omega_R_m_per_s": V - slip,
        "slip_velocity_m_per_s": slip, "normal_load_N_per_m": w,
        "tangential_force_N_per_m": (0.01 * MU * w * np.sin(50 * t) * (velocity_sign or 1.0)
                                     if force_ratio is None else force_ratio * MU * w),
        "moment_N": 0.0048 * w * R * (np.abs(V) > 0), "rolling_friction_coefficient":
        0.0048 * (np.abs(V) > 0) * np.ones_like(t), "contact_left_m": -a_all,
        "contact_right_m": a_all, "stick_left_m": -0.2 * a_all, "stick_right_m": 0.9 * a_all,
        "stick_fraction": 0.55 * np.ones_like(t), "external_work_J_per_m": ext,
        "stored_energy_J_per_m": stored, "dashpot_dissipation_normal_J_per_m": dn,
        "dashpot_dissipation_shear_J_per_m": ds, "friction_dissipation_J_per_m": fr,
        "energy_residual_J_per_m": ext - stored - dn - ds - fr,
    }
    ft = np.linspace(0.0, t_end, n_snap)
    Xs = np.interp(ft, np.concatenate([[0.0], t]), np.concatenate([[0.0], X]))
    ws = np.interp(ft, np.concatenate([[0.0], t]), np.concatenate([[0.0], w]))
    P = np.zeros((n_snap, x.size))
    S = np.zeros_like(P)
    M = np.zeros(P.shape, dtype=np.int8)
    for k in range(n_snap):
        p, a = _hertz(x - Xs[k], ws[k])
        P[k] = p
        S[k] = 0.5 * MU * p * np.sign(x - Xs[k])
        M[k] = ((x - Xs[k] > -0.2 * a) & (x - Xs[k] < 0.9 * a) & (p > 0)).astype(np.int8)
    fields = {"pressure_Pa": P, "shear_Pa": S, "stick_mask": M,
              "dashpot_normal_m": 1e-9 * P / P.max(), "dashpot_shear_m": 0 * P}
    groups = dict(K=10.0, C=0.1, W=1e-5, K1=26.0, C1=0.26, beta=0.0, mu=MU)
    text = SCENARIO.read_text()
    if locked:
        # a locked cylinder: slip velocity V - omega R = V (whatever the table's length)
        vel = re.search(r"^velocity_m_per_s\s*=\s*(\[.*\])", text, re.M).group(1)
        text = re.sub(r"^tangential_force_N_per_m\s*=.*$", f"slip_velocity_m_per_s = {vel}", text,
                      flags=re.M)
        assert "slip_velocity_m_per_s" in text and "tangential_force_N_per_m" not in text
    with RunWriter(path, scenario_text=text, version="test", groups=groups,
                   x_m=x) as wr:
        wr.append_series({k: v[: n_steps // 2] for k, v in series.items()})
        wr.append_series({k: v[n_steps // 2:] for k, v in series.items()})
        wr.append_fields(ft, fields)
        wr.flush()
        if complete:
            wr.close(complete=True)
    return dict(x=x, Xs=Xs, ft=ft, P=P)


@pytest.fixture(scope="module")
def run_file(tmp_path_factory) -> Path:
    p = tmp_path_factory.mktemp("run") / "run.h5"
    _write_run(p)
    return p


@pytest.fixture(scope="module")
def pictures(run_file, tmp_path_factory):
    """One `viscoroll plot RUN --out DIR --gif` through the handler (about 10 s):
    (exit status, printed paths, DIR)."""
    out = tmp_path_factory.mktemp("pics") / "new" / "dir"   # created with parents
    import contextlib
    import io
    buf = io.StringIO()
    with contextlib.redirect_stdout(buf):
        rc = _cli(["plot", str(run_file), "--out", str(out), "--gif"])
    return rc, [Path(p) for p in buf.getvalue().split()], out


def _png_ok(path: Path) -> None:
    """A valid PNG that is not blank (more than a few distinct colours)."""
    import matplotlib.image as mpimg
    assert path.stat().st_size > 5000, path
    img = mpimg.imread(path)
    assert img.ndim == 3 and img.shape[0] > 200 and img.shape[1] > 200
    rgb = np.round(255 * img[..., :3]).astype(np.uint32)
    packed = (rgb[..., 0] << 16) | (rgb[..., 1] << 8) | rgb[..., 2]
    assert np.unique(packed).size > 20


def test_plot_writes_every_picture(pictures):
    rc, paths, out = pictures
    assert rc == 0
    names = sorted(p.name for p in paths)
    assert names == ["contact_map.png", "energy.png", "histories.png", "profiles.gif",
                     "snapshots.png"]
    for p in paths:
        assert p.parent == out and p.exists()
        if p.suffix == ".png":
            _png_ok(p)
    assert sorted(q.name for q in out.iterdir()) == names


def test_gif_has_one_frame_per_snapshot(pictures):
    from PIL import Image
    _, _, out = pictures
    with Image.open(out / "profiles.gif") as im:
        assert im.format == "GIF"
        assert im.n_frames == 13          # the run's 13 snapshots
        im.seek(im.n_frames - 1)
        frame = np.asarray(im.convert("RGB"))
        assert len(np.unique(frame.reshape(-1, 3), axis=0)) > 5


def test_steady_overlay_is_the_steady_solution(run_file):
    """The overlay equals an independent rebuild: groups from the scenario at the
    run's last V, w; x/R = D (L + xi); p = (pi E*/2) P (steady.params scales)."""
    from steady.normal import solve_normal
    from transient.scenario import load_scenario

    run = read_run(run_file)
    ov = steady_overlay(run)
    prob = load_scenario(SCENARIO).problem
    g = prob.groups(velocity_m_per_s=V_END, normal_load_N_per_m=W_LOAD)
    ns = solve_normal(g.K, g.C, g.W)
    # the load of the overlay: integral of p dx = w (to the quadrature's accuracy)
    assert _integral(ov.pressure_Pa, ov.x_m) == pytest.approx(W_LOAD, rel=2e-3)
    assert ov.contact_left_m == pytest.approx(R * ns.D * (ns.L - 1), rel=1e-12)
    assert ov.contact_right_m == pytest.approx(R * ns.D * (ns.L + 1), rel=1e-12)
    # the layer shifts the contact forward (L > 0: Fig. 3 of the paper)
    assert ov.contact_right_m > -ov.contact_left_m
    # force control: the steady shear's resultant is the run's last Q (eq. 4.1)
    assert ov.shear_Pa is not None
    Q_last = run.series["tangential_force_N_per_m"][-1]
    assert abs(Q_last) > 10.0
    assert _integral(ov.shear_Pa, ov.shear_x_m) == pytest.approx(Q_last, rel=1e-3)
    assert ov.mu_R == pytest.approx(ov.moment_N / (W_LOAD * R), rel=1e-9)


def test_steady_overlay_mirrors_for_negative_speed(tmp_path):
    """Rolling in -X is the mirror image: edges swap sign, the pressure is reflected."""
    p_pos, p_neg = tmp_path / "pos.h5", tmp_path / "neg.h5"
    _write_run(p_pos)
    _write_run(p_neg, velocity_sign=-1.0)
    a, b = steady_overlay(read_run(p_pos)), steady_overlay(read_run(p_neg))
    assert b.contact_left_m == pytest.approx(-a.contact_right_m, rel=1e-12)
    assert b.contact_right_m == pytest.approx(-a.contact_left_m, rel=1e-12)
    np.testing.assert_allclose(b.x_m, -a.x_m)
    np.testing.assert_allclose(b.pressure_Pa, a.pressure_Pa)
    # tau_b(x) = -tau_a(-x): the mirrored run has the mirrored force Q_b = -Q_a
    np.testing.assert_allclose(b.shear_x_m, -a.shear_x_m)
    np.testing.assert_allclose(b.shear_Pa, -a.shear_Pa, atol=1e-9 * a.pressure_Pa.max())
    assert np.max(np.abs(a.shear_Pa)) > 1e3            # a real, nonzero steady shear
    assert b.creepage == pytest.approx(a.creepage, rel=1e-9)
    # the run's moment is in the fixed sense: it changes sign with the mirror
    assert b.moment_N == pytest.approx(-a.moment_N, rel=1e-9)
    assert b.mu_R == pytest.approx(-a.mu_R, rel=1e-9)
    for ov in (a, b):
        m, m_check = _moment_identity(ov)
        assert m == pytest.approx(m_check, rel=1e-4)  # measured 1.3e-5 (401 points)


def test_no_overlay_at_rest(tmp_path):
    p = tmp_path / "rest.h5"
    _write_run(p, velocity_sign=0.0)
    assert steady_overlay(read_run(p)) is None


@pytest.mark.slow
def test_pictures_without_overlay_at_rest(tmp_path):
    p = tmp_path / "rest.h5"
    _write_run(p, velocity_sign=0.0)
    assert len(plot_run(p, tmp_path / "o")) == 4


def _cli(argv):
    """Parse like transient.cli does and run the handler with its ValueError rule."""
    parser = argparse.ArgumentParser(prog="viscoroll")
    sub = parser.add_subparsers(dest="command", required=True)
    register(sub)
    args = parser.parse_args(argv)
    try:
        return int(args.func(args) or 0)
    except ValueError:
        return 2


def test_handler_exit_codes(run_file, tmp_path):
    """Bad input is a ValueError, exit status 2 through the CLI's convention."""
    assert _cli(["plot", str(tmp_path / "missing.h5"), "--out", str(tmp_path / "x")]) == 2
    notrun = tmp_path / "not_a_run.h5"
    notrun.write_bytes(b"not hdf5")
    assert _cli(["plot", str(notrun), "--out", str(tmp_path / "x")]) == 2
    a_file = tmp_path / "file.txt"
    a_file.write_text("x")
    assert _cli(["plot", str(run_file), "--out", str(a_file)]) == 2
    with pytest.raises(SystemExit):          # --out is required
        _cli(["plot", str(run_file)])


def test_bad_path_message_names_the_file(tmp_path):
    with pytest.raises(ValueError, match="missing.h5"):
        plot_run(tmp_path / "missing.h5", tmp_path / "o")


def test_module_does_not_import_jax():
    """The plot command reads files only: importing it must not start JAX."""
    import subprocess
    import sys
    code = ("import sys, transient.plot; "
            "sys.exit(1 if any(m == 'jax' or m.startswith('jax.') for m in sys.modules) else 0)")
    r = subprocess.run([sys.executable, "-c", code], cwd=Path(__file__).resolve().parents[1])
    assert r.returncode == 0


def test_moving_frame_centres_the_moving_hertz_pressure(tmp_path):
    """x - X_c(t_snapshot), X_c interpolated from position_m with X_c(0) = 0, puts
    the peak of the Hertz pressure that moves with the cylinder at x - X_c = 0."""
    from transient.plot import _centre_at
    p = tmp_path / "r.h5"
    data = _write_run(p)
    run = read_run(p)
    xc = _centre_at(run, run.field_time_s)
    np.testing.assert_allclose(xc, data["Xs"], atol=1e-15)
    assert xc[-1] > 4e-3                       # the cylinder did travel ~4.5 mm
    dx = np.diff(data["x"]).max()
    for k in range(1, run.field_time_s.size):  # loaded snapshots
        peak = run.x_m[np.argmax(run.fields["pressure_Pa"][k])] - xc[k]
        assert abs(peak) <= dx


def test_derived_series_match_the_definitions(run_file):
    """Without omega_R and mu_R in the file (the simulator may omit them), the
    derived omega R = V - (V - omega R) and mu_R = m/(w R) reproduce the series that
    this synthetic file does carry (R = 0.05 m from the scenario text)."""
    import dataclasses
    from transient.plot import _with_derived
    run = read_run(run_file)
    drop = {"omega_R_m_per_s", "rolling_friction_coefficient"}
    bare = dataclasses.replace(run, series={k: v for k, v in run.series.items() if k not in drop})
    d = _with_derived(bare)
    assert sorted(d["_derived"]) == sorted(drop)
    np.testing.assert_allclose(d["omega_R_m_per_s"], run.series["omega_R_m_per_s"], rtol=1e-14)
    np.testing.assert_allclose(d["rolling_friction_coefficient"],
                               run.series["rolling_friction_coefficient"], rtol=1e-12)
    assert _with_derived(run)["_derived"] == []


@pytest.mark.parametrize("sign", [1.0, -1.0])
@pytest.mark.parametrize("case", ["force_above_mu_w", "locked"])
def test_full_sliding_overlay_has_resultant_mu_w(tmp_path, case, sign):
    """Total sliding (eq. 3.4: q = mu P sgn): |Q| > mu w under force control, or a
    locked cylinder (delta = 1) under slip control. The overlay's resultant is
    mu w with the sign of the slip, for either rolling direction."""
    p = tmp_path / "s.h5"
    if case == "locked":
        _write_run(p, velocity_sign=sign, locked=True)
        want = sign * MU * W_LOAD          # slip V - omega R = V: tau along the slip
    else:
        _write_run(p, velocity_sign=sign, force_ratio=-1.2 * sign)
        want = -sign * MU * W_LOAD
    ov = steady_overlay(read_run(p))
    assert ov.shear_Pa is not None, ov.note
    assert _integral(ov.shear_Pa, ov.shear_x_m) == pytest.approx(want, rel=3e-3)
    pos = ov.shear_Pa[np.abs(ov.shear_Pa) > 1e-9 * np.abs(ov.shear_Pa).max()]
    assert np.all(np.sign(pos) == np.sign(want))
    m, m_check = _moment_identity(ov)      # dominated by -R Q here
    assert m == pytest.approx(m_check, rel=1e-4)   # measured 2e-6..1e-5
    assert ov.mu_R == pytest.approx(m / (W_LOAD * R), rel=1e-9)


def test_partial_run_without_fields_or_energy(tmp_path):
    """An incomplete file with a subset of series and no fields: the histories only
    (the writer accepts any subset, docs/formats.md); --gif then is a clean error."""
    p = tmp_path / "partial.h5"
    t = np.linspace(1e-3, 2e-2, 20)
    wr = RunWriter(p, scenario_text=SCENARIO.read_text(), version="test", groups={},
                   x_m=np.linspace(-1e-3, 1e-3, 5))
    wr.append_series({"time_s": t, "normal_load_N_per_m": W_LOAD * t / t[-1],
                      "velocity_m_per_s": 0.0 * t, "moment_N": 0.0 * t})
    wr.flush()
    wr.close(complete=False)
    run = read_run(p)
    assert not run.complete and run.field_time_s.size == 0
    assert [q.name for q in plot_run(p, tmp_path / "o", steady=False)] == ["histories.png"]
    with pytest.raises(ValueError, match="pressure_Pa"):
        plot_run(p, tmp_path / "o2", gif=True)
    assert not (tmp_path / "o2").exists()     # refused before anything is written


@pytest.mark.slow
def test_real_start_up_run_meets_its_overlay(tmp_path):
    """The simulator's start-up run (16 cells per contact, about 40 s with the JIT)
    drawn with its overlay: at the end (about 10 contact widths rolled) the moving
    frame of the plot puts the transient pressure on the steady one. Measured on
    this run: contact edges within 1e-6 m of steady (cell 1.2e-4 m), pressure
    relative L2 difference 0.8%, mu_R 0.4% (0.13% pressure at 32 cells)."""
    import dataclasses
    from transient.scenario import load_scenario
    from transient.runner import build_model, simulate
    from transient.plot import _centre_at

    s = load_scenario(SCENARIO).with_overrides(cells_per_contact=16, chunk_steps=200)
    model, _ = build_model(s)
    g = s.problem.groups(velocity_m_per_s=V_END, normal_load_N_per_m=W_LOAD)
    p = tmp_path / "start-up.h5"
    with RunWriter(p, scenario_text=s.text, version="test", groups=dataclasses.asdict(g),
                   x_m=model.x_grid * s.problem.radius_m) as wr:
        simulate(s, writer=wr)
        wr.close(complete=True)
    assert len(plot_run(p, tmp_path / "pics", gif=True)) == 5
    run = read_run(p)
    ov = steady_overlay(run)
    dx = float(np.diff(run.x_m).mean())
    assert abs(run.series["contact_left_m"][-1] - ov.contact_left_m) < 0.1 * dx
    assert abs(run.series["contact_right_m"][-1] - ov.contact_right_m) < 0.1 * dx
    xc = _centre_at(run, run.field_time_s)[-1]
    p_steady = np.interp(run.x_m - xc, ov.x_m, ov.pressure_Pa)
    diff = run.fields["pressure_Pa"][-1] - p_steady
    assert np.linalg.norm(diff) < 0.02 * np.linalg.norm(p_steady)
    mu_R = run.series["moment_N"][-1] / (W_LOAD * R)
    assert mu_R == pytest.approx(ov.mu_R, rel=0.01)


def test_time_axes_start_at_the_start_of_the_run(run_file, tmp_path, monkeypatch):
    # the series' first row is the end of the first step (t = dt); the histories' time
    # axis starts at t = 0, and the cumulative energies start from (0, 0)
    import transient.plot as plot

    figs = {}

    def keep(fig, path):
        figs[Path(path).name] = fig
        return path

    monkeypatch.setattr(plot, "_save", keep)
    plot_run(run_file, tmp_path / "o", steady=False)
    run = read_run(run_file)
    ts = 1e3 if run.time_s[-1] < 1.0 else 1.0
    assert run.time_s[0] > 0
    for ax in figs["histories.png"].axes:
        lo, hi = ax.get_xlim()
        assert lo == 0.0 and hi == pytest.approx(ts * run.time_s[-1])
    if "energy.png" in figs:
        for line in figs["energy.png"].axes[0].get_lines():
            x, y = line.get_data()
            assert x[0] == 0.0 and y[0] == 0.0


def test_sweep_plot_axes_log_scale_and_labels():
    """Sweep plots: a positive axis over 30x or more is a log axis (a viscosity map over
    1e6..1e8 Pa s was linear); a log axis of a few decades is labelled at 1, 2, 3, 5 x
    10^k as plain numbers, the minor ticks unlabelled (they overlapped on a one-decade
    speed axis: a new user)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import numpy as np

    from transient.plot_sweep import _log_axis, _log_labels

    assert _log_axis("layer.normal_viscosity_Pa_s", [1e6, 1e7, 1e8])
    assert not _log_axis("layer.thickness_m", [5e-5, 1e-4])
    assert _log_axis("speed_m_per_s", [-0.3, -0.03]) and not _log_axis("speed_m_per_s", [-1.0, 1.0])
    fig, ax = plt.subplots()
    ax.plot([0.05, 0.1, 0.2], [1.0, 2.0, 3.0])
    ax.set_xscale("log")
    _log_labels(ax)
    fig.canvas.draw()
    labels = [t.get_text() for t in ax.get_xticklabels() if t.get_text()]
    assert labels == ["0.05", "0.1", "0.2"], labels
    assert not any(t.get_text() for t in ax.xaxis.get_minorticklabels())
    plt.close(fig)
