"""`viscoroll check`, `viscoroll run`'s closing comparison, the plots' steady overlay and
the convergence study's target for a general layer law (issue 9, with issue 12 item 1:
one steady reference, `steady.operating.operating_point`).

A short run: steel-like bodies on a three-branch standard-linear-solid-like layer
(equilibrium spring, branches at 1/8, 2/3 and 4 times the passage time 2a/V, the same
law in shear), friction 0.3 with a tangential force 0.3 mu w ramped with the load,
32 cells per contact, six contact widths. Measured against steady (errors as the check
judges them): D 1.9e-3 (tol 5e-3), L 4.7e-4, Delta_max 8.7e-4, mu_R 5.8e-5, pressure
L2 1.3e-3, creepage 2.0e-4. The same file against the steady solution of a layer 2 degC
warmer (WLF, a_T = 0.85) fails D, L, Delta_max and the pressure profile."""

from __future__ import annotations

import contextlib
import io
import json
import shutil

import h5py

import numpy as np
import pytest

from steady.layer_normal import solve_layer_normal
from steady.operating import layer_compliance, operating_point
from steady.params import ScaledProny
from transient.check import check_run
from transient.cli import main
from transient.output import read_run
from transient.plot import steady_overlay
from transient.scenario import parse_scenario
from transient.study import steady_target

from layer_cases import Law, rolling_general_text
from transient_cases import load_of, toml_value

LAW = Law(e_inf=5.0, e=(20.0, 10.0, 2.0), tau=(3e-3, 0.015, 0.1))
W, MU, RATIO = 1e-4, 0.3, 0.3
WLF = '[layer.shift]\nmodel = "WLF"\nreference_temperature_C = 20.0\nC1 = 8.86\nC2 = 101.6\n'


def _text(temperature_C: float | None = None) -> str:
    D = solve_layer_normal(ScaledProny(LAW.e_inf, LAW.e, LAW.tau, 0.0), 2.0, W).D
    txt = rolling_general_text(LAW, W, widths=6, D_guess=D, numerics=dict(cells_per_contact=32))
    Q = load_of(RATIO * MU * W)
    txt = txt.replace("coefficient = 0.0", f"coefficient = {MU}")
    txt = txt.replace("slip_velocity_m_per_s = [0.0, 0.0, 0.0]",
                      f"tangential_force_N_per_m = {toml_value([0.0, Q, Q])}")
    if temperature_C is not None:
        txt = txt.replace("[layer]\n", f"[layer]\ntemperature_C = {temperature_C}\n") + WLF
    return txt


@pytest.fixture(scope="module")
def op():
    """The steady reference at the run's operating point (one solve for the module)."""
    return operating_point(parse_scenario(_text()).problem, 0.1, load_of(W),
                           tangential_force_ratio=RATIO)


@pytest.fixture(scope="module")
def general_run(tmp_path_factory):
    d = tmp_path_factory.mktemp("general")
    (d / "s.toml").write_text(_text(temperature_C=20.0))   # at the reference: a_T = 1
    buf = io.StringIO()
    with contextlib.redirect_stdout(buf):
        assert main(["run", str(d / "s.toml"), "--out", str(d / "r.h5"), "--quiet"]) == 0
    return d / "r.h5", buf.getvalue()


def test_check_of_a_general_law_run_passes(general_run, op, capsys):
    path, _ = general_run
    capsys.readouterr()
    assert main(["check", str(path), "--json"]) == 0
    v = json.loads(capsys.readouterr().out)
    assert v["passed"] is True
    judged = {q for q in ("D", "L", "delta_max", "mu_R", "pressure_L2", "creepage", "T")
              if f"{q}_pass" in v}
    assert judged == {"D", "L", "delta_max", "mu_R", "pressure_L2", "creepage"}
    # the steady side is the general-law solution (not a Maxwell stand-in)
    pr = parse_scenario(_text()).problem
    assert not pr.is_maxwell
    assert op.law == "prony" and op.groups is None
    assert v["D_steady"] == pytest.approx(op.D, rel=1e-12)
    assert v["creepage_steady"] == pytest.approx(op.creepage, rel=1e-9)
    # the transient's Delta_max: glassy compliance times P plus the stored z_n
    assert layer_compliance(pr) == pytest.approx(1.0 / (LAW.e_inf + sum(LAW.e)), rel=1e-12)


def test_run_prints_the_closing_comparison_for_a_general_law(general_run):
    path, out = general_run
    assert "no steady comparison" not in out
    assert "steady state vs `steady`" in out and "all figures within tolerance" in out, out
    assert "creepage (V - omega R)/V" in out and "FAIL" not in out


def test_a_shifted_temperature_fails_the_check(general_run):
    """The same run judged against a layer 2 degC warmer (relaxation times x 0.85)."""
    path, _ = general_run
    bad = path.parent / "warm.h5"
    shutil.copy(path, bad)
    with h5py.File(bad, "r+") as f:
        f.attrs["scenario_toml"] = _text(temperature_C=22.0)
    rep = check_run(bad)
    assert not rep.passed
    failed = {q for q in rep.figures if not rep.values[f"{q}_pass"]}
    assert {"D", "pressure_L2"} <= failed, rep.table()
    assert rep.values["D_transient"] < rep.values["D_steady"]  # faster relaxation: wider


def test_overlay_and_study_target_use_the_general_law(general_run, op):
    run = read_run(general_run[0])
    ov = steady_overlay(run)
    assert ov is not None and ov.creepage is not None
    assert (ov.contact_left_m, ov.contact_right_m) == pytest.approx(
        (op.contact_left_m, op.contact_right_m), rel=1e-9)
    assert ov.mu_R == pytest.approx(op.mu_R, rel=1e-9)
    assert np.all(np.isfinite(ov.shear_Pa))
    scn = parse_scenario(_text())
    target, sol, notes = steady_target(scn, 0.1, load_of(W), "force", RATIO * MU * load_of(W))
    assert target["D"] == pytest.approx(op.D, rel=1e-12) and target["delta"] == pytest.approx(
        op.creepage, rel=1e-9)
    assert target["mu_R"] == pytest.approx(op.mu_R, rel=1e-12) and not notes
    assert sol.D == op.D
