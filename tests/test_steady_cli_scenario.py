"""`viscoroll steady SCENARIO.toml`: physical inputs, the last constant stretch, any
layer law; the same JSON keys as the groups mode."""

import argparse
import json
import math
import types
from pathlib import Path

import numpy as np
import pytest

from steady import cli as steady_cli
from steady.layer_normal import solve_layer_normal
from steady.params import Elastic, Problem, Prony, ViscoLayer
from transient.cli import main

ROOT = Path(__file__).resolve().parents[1]


def _json(capsys, argv, rc=0):
    assert main(argv) == rc
    out = capsys.readouterr()
    return json.loads(out.out.strip()) if rc == 0 else out.err


def test_maxwell_scenario_equals_the_groups_mode(capsys):
    from transient.scenario import load_scenario

    scn = load_scenario(ROOT / "scenarios" / "start-up.toml")
    d = _json(capsys, ["steady", str(ROOT / "scenarios" / "start-up.toml"), "--json"])
    g = scn.problem.groups(velocity_m_per_s=0.1, normal_load_N_per_m=90623.0)
    ref = _json(capsys, ["steady", "--K", repr(g.K), "--C", repr(g.C), "--W", repr(g.W), "--json"])
    for k, v in ref.items():
        assert d[k] == v, k
    assert d["law"] == "maxwell" and d["speed_m_per_s"] == 0.1 and d["load_N_per_m"] == 90623.0
    assert d["rolling_resistance_N_per_m"] == pytest.approx(d["mu_R"] * 90623.0, rel=1e-14)
    assert d["contact_leading_m"] == pytest.approx(d["x_leading"] * 0.05, rel=1e-14)


def test_operating_point_overrides(capsys):
    f = str(ROOT / "scenarios" / "start-up.toml")
    d = _json(capsys, ["steady", f, "--speed-m-per-s", "0.2", "--load-N-per-m", "5e4", "--json"])
    assert d["speed_m_per_s"] == 0.2 and d["load_N_per_m"] == 5e4
    d1 = _json(capsys, ["steady", f, "--json"])
    assert d["K"] == pytest.approx(d1["K"] / 2, rel=1e-14)


def test_negative_speed_rolls_in_minus_x_as_the_mirror_image(capsys):
    # docs/steady.md: rolling in -x is solved as its mirror image (a new user's
    # --speed-m-per-s -0.05 was refused): the same contact and mu_R, the speed signed
    f = str(ROOT / "scenarios" / "start-up.toml")
    a = _json(capsys, ["steady", f, "--speed-m-per-s", "0.05", "--json"])
    b = _json(capsys, ["steady", f, "--speed-m-per-s", "-0.05", "--json"])
    assert a["speed_m_per_s"] == 0.05 and b["speed_m_per_s"] == -0.05
    for k in ("D", "L", "mu_R", "delta_max", "contact_trailing_m", "contact_leading_m"):
        assert a[k] == b[k], k


RUBBER_N = Prony(5e6, (4e6, 8e6, 2e7, 6e7), (1e-2, 1e-3, 1e-4, 1e-5), name="layer.normal")
RUBBER_S = Prony(1.7e6, (1.3e6, 2.7e6, 6.7e6, 2e7), (1e-2, 1e-3, 1e-4, 1e-5), name="layer.shear")


def _fake_scenario(Q=0.0):
    """A scenario-like object (the loader's contract in steady.cli.register) with the
    rubber cover: steel roll R = 0.05 m, 2 mm cover, w = 2e4 N/m at 1 m/s."""
    steel = Elastic(210e9, 0.3)
    pr = Problem(0.05, steel, steel, ViscoLayer(2e-3, RUBBER_N, RUBBER_S), 0.5)
    t = np.array([0.0, 0.01, 0.02, 0.1])
    return types.SimpleNamespace(
        problem=pr, time_s=t, normal_load_N_per_m=np.array([0.0, 2e4, 2e4, 2e4]),
        velocity_m_per_s=np.array([0.0, 0.0, 1.0, 1.0]),
        tangential_force_N_per_m=np.array([0.0, 0.0, Q, Q]), slip_velocity_m_per_s=None,
        source="fake.toml")


def _run(capsys, scn, extra=()):
    parser = argparse.ArgumentParser()
    sub = parser.add_subparsers(dest="command")
    steady_cli.register(sub, load_scenario=lambda path: scn)
    args = parser.parse_args(["steady", "fake.toml", "--json", *extra])
    try:
        assert args.func(args) == 0
    finally:
        steady_cli._LOADER = None
    return json.loads(capsys.readouterr().out.strip())


def test_prony_scenario_uses_the_general_solver(capsys):
    scn = _fake_scenario()
    d = _run(capsys, scn)
    keys = [k for k, _ in steady_cli.NORMAL_KEYS]
    assert all(k in d for k in keys)
    assert d["K"] is None and d["C"] is None and d["law"] == "prony"
    pr = scn.problem
    W = 2 * 2e4 / (math.pi * 0.05 * pr.E_star)
    s = solve_layer_normal(pr.scaled_layer()[0], 1.0 / 0.05, W=W)
    for k in ("W", "D", "L", "mu_R", "delta_max"):
        assert d[k] == pytest.approx(getattr(s, k), rel=1e-13), k
    assert d["speed_m_per_s"] == 1.0 and d["load_N_per_m"] == 2e4


def test_prony_with_a_tangential_force_solves_the_general_shear(capsys):
    from steady.shear import solve_shear

    scn = _fake_scenario(Q=200.0)
    d = _run(capsys, scn)
    pr = scn.problem
    W = 2 * 2e4 / (math.pi * 0.05 * pr.E_star)
    s = solve_layer_normal(pr.scaled_layer()[0], 1.0 / 0.05, W=W)
    sh = solve_shear(s, law=pr.scaled_layer()[1], V_over_R_per_s=20.0, mu=0.5, beta=0.0,
                     T=2 * 200.0 / (math.pi * 0.05 * pr.E_star))
    assert d["delta"] == pytest.approx(sh.delta, rel=1e-12) and d["delta"] > 0
    assert [z["kind"] for z in d["zones"]] == sh.kinds
    assert d["mu_R"] == pytest.approx(sh.mu_R, rel=1e-12)
    assert d["rolling_resistance_N_per_m"] == pytest.approx(sh.mu_R * 2e4, rel=1e-12)


def test_prony_normal_with_a_maxwell_shear_law_solves_the_shear(capsys):
    """A general normal law with a Maxwell shear law: the shear solver (paper eqs.
    3.2-3.5) runs on the general-law pressure."""
    from steady.shear import solve_shear

    scn = _fake_scenario(Q=200.0)
    shear = Prony.maxwell(3e7, 3e7 * 1e-3, "layer.shear")
    steel = Elastic(210e9, 0.3)
    scn.problem = Problem(0.05, steel, steel, ViscoLayer(2e-3, RUBBER_N, shear), 0.5)
    d = _run(capsys, scn)
    pr = scn.problem
    W = 2 * 2e4 / (math.pi * 0.05 * pr.E_star)
    s = solve_layer_normal(pr.scaled_layer()[0], 1.0 / 0.05, W=W)
    C1 = 1 / pr.scaled_layer()[1].e[0]
    sh = solve_shear(s, mu=0.5, C1=C1, K1=C1 * 0.05 / (1.0 * 1e-3), beta=0.0,
                     T=2 * 200.0 / (math.pi * 0.05 * pr.E_star))
    assert d["T_over_muW"] == pytest.approx(200.0 / (0.5 * 2e4), rel=1e-12)
    assert d["delta"] == pytest.approx(sh.delta, rel=1e-12)
    assert d["delta"] > 0 and d["zones"]


def test_bad_input_exits_2(capsys):
    f = str(ROOT / "scenarios" / "start-up.toml")
    err = _json(capsys, ["steady", f, "--K", "1"], rc=2)
    assert "--K" in err and "scenario" in err
    err = _json(capsys, ["steady", f, "--beta", "0.2"], rc=2)
    assert "--beta: not with a scenario file" in err
    err = _json(capsys, ["steady", f, "--speed-m-per-s", "0", "--load-N-per-m", "1e4"], rc=2)
    assert "--speed-m-per-s = 0 m/s: must be non-zero" in err
    err = _json(capsys, ["steady", "--K", "1", "--C", "0.1"], rc=2)
    assert "--W or --D" in err
    err = _json(capsys, ["steady", "--K", "1", "--C", "0.1", "--W", "1e-3",
                         "--speed-m-per-s", "1"], rc=2)
    assert "only with a scenario" in err


def test_no_constant_stretch():
    scn = _fake_scenario()
    scn.velocity_m_per_s = np.array([0.0, 0.0, 1.0, 2.0])
    with pytest.raises(ValueError, match="no constant stretch"):
        steady_cli.operating_point(scn)


def test_prony_scenario_prints_its_laws_not_none(capsys):
    """A general law has no K, C (the paper's Maxwell groups): the table prints the
    laws' scaled constants (`Problem.scaled_layer`) in their place, never 'None'; the
    JSON keeps K, C null and gives the constants as layer_normal (layer_shear with shear)."""
    scn = _fake_scenario(Q=200.0)
    normal, shear = scn.problem.scaled_layer()
    parser = argparse.ArgumentParser()
    sub = parser.add_subparsers(dest="command")
    steady_cli.register(sub, load_scenario=lambda path: scn)
    try:
        args = parser.parse_args(["steady", "fake.toml"])
        assert args.func(args) == 0
        table = capsys.readouterr().out
    finally:
        steady_cli._LOADER = None
    rows = {line.split()[0]: line for line in table.splitlines()}
    assert "None" not in table and "K" not in rows and "C" not in rows
    for key, law in (("layer_normal", normal), ("layer_shear", shear)):
        assert f"e_inf {law.e_inf:.6g};" in rows[key]
        for e, tau in zip(law.e, law.tau):
            assert f"e {e:.6g} tau {tau:.6g} s" in rows[key]
    assert list(rows)[:2] == ["layer_normal", "layer_shear"]
    d = _run(capsys, scn)
    assert d["K"] is None and d["C"] is None
    for key, law in (("layer_normal", normal), ("layer_shear", shear)):
        assert d[key] == dict(e_inf=law.e_inf, e=list(law.e), tau_s=list(law.tau),
                              visc_s=law.visc)
    assert "layer_shear" not in _run(capsys, _fake_scenario(Q=0.0))


@pytest.mark.parametrize("name", ["start-up.toml", "rubber-roll.toml"])
def test_every_row_of_the_scenario_table_says_what_it_is(capsys, name):
    """The text table of `viscoroll steady SCENARIO`: each row has a description (a new
    user found `elastic` and `n` without one)."""
    from transient.cli import main

    assert main(["steady", str(ROOT / "scenarios" / name)]) == 0
    rows = [ln for ln in capsys.readouterr().out.splitlines() if ln.strip()]
    bare = [ln for ln in rows if len(ln.split(None, 2)) < 3]
    assert rows and not bare, bare


def test_speed_and_load_options_keep_the_scenarios_tangential_force(capsys):
    """A new user's --speed-m-per-s/--load-N-per-m dropped the scenario's force and
    solved free rolling: the force stays, and equals the same scenario solved with
    that speed and load in its own table."""
    scn = _fake_scenario(Q=200.0)
    d = _run(capsys, scn, ["--speed-m-per-s", "0.5", "--load-N-per-m", "1.5e4"])
    moved = _fake_scenario(Q=200.0)
    moved.velocity_m_per_s = np.array([0.0, 0.0, 0.5, 0.5])
    moved.normal_load_N_per_m = np.array([0.0, 1.5e4, 1.5e4, 1.5e4])
    ref = _run(capsys, moved)
    assert d["T_over_muW"] == pytest.approx(200.0 / (0.5 * 1.5e4), rel=1e-12)
    for k in ("delta", "mu_R", "T", "D", "rolling_resistance_N_per_m"):
        assert d[k] == ref[k], k


def test_T_ratio_and_delta_replace_the_scenarios_control(capsys):
    scn = _fake_scenario(Q=200.0)
    free = _run(capsys, _fake_scenario())
    d = _run(capsys, scn, ["--T-ratio", "0.4"])
    assert d["T_over_muW"] == pytest.approx(0.4, rel=1e-12)
    assert d["tangential_force_N_per_m"] == pytest.approx(0.4 * 0.5 * 2e4, rel=1e-12)
    assert free["tangential_force_N_per_m"] == 0.0
    # the creepage of that force, given as --delta, gives the force back
    e = _run(capsys, scn, ["--delta", repr(d["delta"])])
    assert e["T_over_muW"] == pytest.approx(0.4, rel=1e-6)
    # --T-ratio 0 is free rolling: no shear keys, the free-rolling mu_R
    z = _run(capsys, scn, ["--T-ratio", "0"])
    assert "delta" not in z and z["mu_R"] == free["mu_R"]
    # the rolling resistance proper: the pressure's moment, the same with and without Q
    # (beta = 0: the shear leaves the pressure alone), to the shear solver's own
    # quadrature of the moment (9e-10 measured)
    assert d["pressure_moment_N_per_m"] == pytest.approx(free["rolling_resistance_N_per_m"], rel=1e-8)
    assert d["rolling_resistance_N_per_m"] == pytest.approx(
        d["pressure_moment_N_per_m"] - 0.4 * 0.5 * 2e4, rel=1e-9)
    with pytest.raises(ValueError, match=r"--T-ratio.*1\.5"):
        _run(capsys, scn, ["--T-ratio", "1.5"])


def test_negative_speed_reports_the_force_in_the_fixed_frame(capsys):
    """At V < 0, --T-ratio R is Q = R mu w in +x, as the scenario's Q: T_over_muW and
    tangential_force_N_per_m say R and Q back (they said -R: an independent review);
    the mirror image (-V, -Q) has the same rolling-sense results."""
    scn = _fake_scenario(Q=200.0)
    neg = _run(capsys, scn, ["--speed-m-per-s", "-1", "--T-ratio", "0.3"])
    assert neg["T_over_muW"] == pytest.approx(0.3, rel=1e-12)
    assert neg["tangential_force_N_per_m"] == pytest.approx(0.3 * 0.5 * 2e4, rel=1e-12)
    mirror = _run(capsys, scn, ["--speed-m-per-s", "1", "--T-ratio", "-0.3"])
    assert mirror["T_over_muW"] == pytest.approx(-0.3, rel=1e-12)
    for k in ("mu_R", "M", "D", "L", "delta", "pressure_moment_N_per_m", "rolling_resistance_N_per_m"):
        assert neg[k] == pytest.approx(mirror[k], rel=1e-12, abs=1e-15), k
    # the scenario's force beyond mu w at a lighter load: refused in N/m, naming the way out
    with pytest.raises(ValueError, match=r"tangential_force_N_per_m = 200 N/m at the load 300 N/m.*--load-N-per-m"):
        _run(capsys, scn, ["--load-N-per-m", "300"])


def test_scenario_mode_warns_where_the_model_ends(capsys):
    """The limits `viscoroll run` warns of (steady.params: a/R, h/a, v3/h) in scenario
    mode too, after the results, exit 0 (it was silent: a new user's finding). At 1 mm/s
    the start-up's layer creeps to v3/h ~ 6; v3/h from the printed Delta_max."""
    scn = str(ROOT / "scenarios" / "start-up.toml")
    assert main(["steady", scn, "--json"]) == 0
    out = capsys.readouterr()
    assert "warning" not in out.err, out.err
    assert main(["steady", scn, "--speed-m-per-s", "0.001", "--json"]) == 0
    out = capsys.readouterr()
    r = json.loads(out.out)
    from transient.scenario import load_scenario

    pr = load_scenario(scn).problem
    strain = r["delta_max"] * pr.radius_m / pr.layer.thickness_m
    assert strain > 0.1
    assert f"v3/h = {strain:.3g} > 0.1" in out.err, out.err


@pytest.mark.parametrize("eta, start", [
    (5e-324, "viscoroll steady: error: layer.normal_viscosity_Pa_s = 4.94066e-324 Pa s: gives "
             "the scaled group k_n = inf"),          # the groups overflow: named by their key
    (1e-10, "viscoroll steady: error: solve_normal: no convergence for K = 1.4"),  # beyond the solver
])
def test_extreme_layer_values_are_one_line_exit_2(tmp_path, capsys, eta, start):
    """Individually valid but absurd layer values: one line naming what went wrong, exit 2
    (a traceback for 1e-10 Pa s, and "K = inf" of a K never entered, for a new user)."""
    text = (ROOT / "scenarios" / "start-up.toml").read_text()
    import re

    text = re.sub(r"(?m)^normal_viscosity_Pa_s\s*=.*$", f"normal_viscosity_Pa_s = {eta!r}", text)
    path = tmp_path / "e.toml"
    path.write_text(text)
    assert main(["steady", str(path)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith(start), err
