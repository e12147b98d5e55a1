"""The convergence-to-steady study (issue 5, items 2 and 5): the runs land on `steady`,
the distances shrink with the Deborah number as measured (law below), the study is
mirror-symmetric, the JSON carries the keys, and bad input is refused.

Measured law (start-up materials, 16-24 cells per contact, docs/studies.md): the rolled
distance until D, L, Delta_max, mu_R stay within 1% of steady falls with
De = C/(K D) roughly as De^-0.6 for De >= 0.8 (Delta_max: 2, 1, 0.5, 0.25 contact widths
at De = 0.8, 2.5, 8.3, 25), and grows to several widths at small De; it does not grow
with De. All runs here share one compiled shape (same cells, widths, load)."""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np
import pytest

from steady import solve_normal
from transient import study
from transient.scenario import load_scenario, parse_scenario

SCENARIOS = Path(__file__).resolve().parent.parent / "scenarios"
START = SCENARIOS / "start-up.toml"
KW = dict(cells_per_contact=16, cells_per_step=1.0, widths=6.0)  # reduced resolution
SPEEDS = (0.1, 0.3, 1.0)  # m/s: De = 0.81, 2.47, 8.26


@pytest.fixture(scope="module")
def by_speed():
    scn = load_scenario(START)
    return {V: study.convergence(scn, velocity_m_per_s=V, **KW) for V in SPEEDS}


def test_runs_land_on_steady(by_speed):
    """Independent of the distances: after 6 widths every quantity is within 1% of the
    steady solution (relative; L absolute) at every speed."""
    for V, r in by_speed.items():
        for q in ("D", "L", "delta_max", "mu_R"):
            assert r.final_deviation[q] < 1e-2, f"V = {V}: {q} deviation {r.final_deviation[q]:.3g}"
        assert r.steady["D"] == pytest.approx(r.width_m / (2 * r.scenario.problem.radius_m))


def test_distances_shrink_with_deborah(by_speed):
    """The measured law: distances within 1% fall with De (not linear growth)."""
    De = {V: r.De for V, r in by_speed.items()}
    assert De[0.1] < De[0.3] < De[1.0]
    assert De[1.0] / De[0.1] == pytest.approx(10.25, rel=0.02)  # C/(K D): K ~ 1/V, D ~ const
    s = {q: [by_speed[V].within[q]["within_1pct"] for V in SPEEDS]
         for q in ("L", "delta_max", "mu_R")}
    for q, (s1, s2, s3) in s.items():
        assert None not in (s1, s2, s3), (q, s1, s2, s3)
        assert s1 > s2 > s3, f"{q}: distances {s1}, {s2}, {s3} widths at De {list(De.values())}"
        assert s3 < 0.6 * s1, f"{q}: {s3} vs {s1}"
    for q in ("L", "delta_max"):
        law = study.scaling_law(list(by_speed.values()), q)
        assert -0.9 < law["slope"] < -0.3, f"{q}: d ln s/d ln De = {law['slope']:.3g} ({law})"


def test_study_is_mirror_symmetric(by_speed):
    """reversal.toml ends rolling at -0.1 m/s with the same materials and load: the
    mirrored study must give the start-up's distances at +0.1 m/s."""
    r = study.convergence(load_scenario(SCENARIOS / "reversal.toml"), **KW)
    ref = by_speed[0.1]
    assert r.velocity_m_per_s == -0.1
    for q in ("D", "L", "delta_max", "mu_R"):
        # the mirrored grid sits at other float positions: equal to ~1e-6, not bitwise
        np.testing.assert_allclose(r.value[q], ref.value[q], rtol=1e-4, atol=1e-12, err_msg=q)
        assert r.within[q] == ref.within[q], q


def test_convergence_scenario_controls():
    """Constant speed from t = 0, load ramp over half a width, Q/w held (force control);
    the steady target is steady.solve_normal's."""
    scn = load_scenario(SCENARIOS / "fig4.toml")
    new, info = study.convergence_scenario(scn, widths=4.0)
    assert np.all(new.velocity_m_per_s == 0.1)
    assert list(new.normal_load_N_per_m) == [0.0, info["w"], info["w"]]
    Q = new.tangential_force_N_per_m
    assert Q[0] == 0 and Q[1] / new.normal_load_N_per_m[1] == pytest.approx(0.08, rel=1e-9)
    g = scn.problem.groups(velocity_m_per_s=0.1, normal_load_N_per_m=info["w"])
    sol = solve_normal(g.K, g.C, g.W)
    assert info["steady"]["D"] == sol.D and info["De"] == pytest.approx(g.C / (g.K * sol.D))
    travel = new.travel_m / info["width_m"]
    assert travel == pytest.approx(4.5, rel=1e-9)
    assert "delta" in info["steady"] and "T" not in info["steady"]
    sl, _ = study.convergence_scenario(load_scenario(SCENARIOS / "sliding.toml"),
                                       velocity_m_per_s=0.3)
    assert np.all(sl.slip_velocity_m_per_s == pytest.approx(0.3))  # creepage 1 kept


def test_within_is_stays_within():
    d = np.arange(6.0)
    dev = np.array([1.0, 0.005, 0.02, 0.009, 0.0005, 0.0004])
    assert study._within(d, dev, 1e-2) == 3.0
    assert study._within(d, dev, 1e-3) == 4.0
    assert study._within(d, dev, 1e-4) is None
    assert study._within(d, np.zeros(6), 1e-3) == 0.0


def _parser():
    p = argparse.ArgumentParser(prog="viscoroll")
    sub = p.add_subparsers(dest="command", required=True)
    study.register(sub)
    return p


def test_cli_json_keys_and_plot(by_speed, tmp_path, capsys):
    args = _parser().parse_args(["study", "convergence", str(START), "--json", "--widths", "6",
                                 "--cells-per-contact", "16", "--cells-per-step", "1",
                                 "--out", str(tmp_path)])
    assert args.func(args) == 0
    out = json.loads(capsys.readouterr().out)
    ref = by_speed[0.1]
    for q in ("D", "L", "delta_max", "delta", "mu_R"):
        assert {"within_1pct", "within_0p1pct"} <= set(out[q]), q
        assert out[q]["within_1pct"] == ref.within[q]["within_1pct"], q
        assert out[q]["within_0p1pct"] == ref.within[q]["within_0p1pct"], q
    assert out["run"]["De"] == pytest.approx(ref.De)
    png = tmp_path / "start-up_convergence.png"
    assert png.stat().st_size > 10_000


def test_sweep_plot_from_results(by_speed, tmp_path):
    path = study.plot_sweep(list(by_speed.values()), tmp_path / "sweep.png")
    assert path.stat().st_size > 10_000


@pytest.mark.parametrize("argv, word", [
    (["--sweep", "0.1,fast"], "--sweep"),
    (["--sweep", "0.1,-1"], "--sweep"),
    (["--sweep", ","], "--sweep"),
    (["--widths", "0"], "widths"),
])
def test_cli_bad_input_is_a_value_error(argv, word):
    args = _parser().parse_args(["study", "convergence", str(START), *argv])
    with pytest.raises(ValueError, match=word):
        args.func(args)


def test_no_steady_stretch_is_refused():
    src = (SCENARIOS / "sliding.toml").read_text()
    text = src.replace("velocity_m_per_s      = [0.1, 0.1,     0.1]",
                       "velocity_m_per_s      = [0.1, 0.2,     0.3]")
    assert text != src
    scn = parse_scenario(text)
    with pytest.raises(ValueError, match="constant"):
        study.convergence(scn, **KW)
