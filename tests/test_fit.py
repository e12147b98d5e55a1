"""`steady.fit` and `viscoroll layer fit`: a known law recovered from synthetic data.

DMA: the representative rubber cover (issue 9; normal direction: E_inf = 5 MPa, four
branches 4..60 MPa at 1e-2..1e-5 s, WLF C1 = 8.86, C2 = 101.6 K at 20 degC) sampled
off the fit's relaxation-time grid; rolling friction: scenarios/fig2.toml's Maxwell
layer through `steady.solve_normal` (rigid bodies, eq. 2.5, to keep the tests fast).
"""

import json
import tomllib

import numpy as np
import pytest

from steady.fit import (DMACurve, RollingData, fit_dma, fit_rolling_friction, layer_toml,
                        maxwell_rolling_model, prony_from_dma, read_dma_csv)
from steady.normal import solve_normal
from steady.params import Layer, Prony, Shift, ViscoLayer
from transient.cli import main
from transient.scenario import load_scenario

RUBBER = Prony(5e6, (4e6, 8e6, 2e7, 6e7), (1e-2, 1e-3, 1e-4, 1e-5))
WLF = Shift("WLF", 20.0, C1=8.86, C2=101.6)
TEMPS = (-10.0, 0.0, 10.0, 20.0, 30.0, 40.0, 50.0)


def _rel(a, b):
    return np.max(np.abs(np.asarray(a) / np.asarray(b) - 1))


def _moments(p: Prony):
    """E_inf, E_0 - E_inf = sum E_i and the first moment int (E - E_inf) dt = sum E_i tau_i."""
    E, tau = np.array(p.moduli_Pa), np.array(p.relaxation_times_s)
    return np.array([p.equilibrium_modulus_Pa, E.sum(), (E * tau).sum()])


def _multi_T(kind="frequency", temps=TEMPS):
    curves = []
    for T in temps:
        law = RUBBER.shifted(WLF.a_T(T))
        if kind == "frequency":
            f = np.logspace(-1, 2, 25)
            Es, El = law.complex_modulus(2 * np.pi * f)
            curves.append(DMACurve(T, kind, f, Es, El))
        else:
            t = np.logspace(-5, -1, 33)
            curves.append(DMACurve(T, kind, t, law.relaxation_modulus(t), None))
    return curves


def _write_dma(path, curves):
    rows = ["temperature_C,frequency_Hz,storage_modulus_Pa,loss_modulus_Pa"]
    for c in curves:
        rows += [f"{c.temperature_C!r},{float(f)!r},{float(a)!r},{float(b)!r}"
                 for f, a, b in zip(c.x, c.storage, c.loss)]
    path.write_text("\n".join(rows) + "\n")


# --- DMA -> Prony ------------------------------------------------------------------------

def test_recovers_rubber_from_one_temperature():
    f = np.logspace(-1, 6, 57)            # 0.1 Hz .. 1 MHz: tau grid from 1.6e-7 s, off the true times
    w = 2 * np.pi * f
    Es, El = RUBBER.complex_modulus(w)
    p = prony_from_dma("frequency", w, Es, El)
    a, b = p.complex_modulus(w)
    assert _rel(a, Es) < 1e-3 and _rel(b, El) < 1e-3
    t = np.logspace(np.log10(1 / w.max()), np.log10(1 / w.min()), 200)
    assert _rel(p.relaxation_modulus(t), RUBBER.relaxation_modulus(t)) < 1e-3
    assert _rel(_moments(p), _moments(RUBBER)) < 1e-3
    # between the data points too (no wiggles between samples)
    wf = np.logspace(np.log10(w.min()), np.log10(w.max()), 1000)
    assert _rel(p.complex_modulus(wf)[1], RUBBER.complex_modulus(wf)[1]) < 1e-3


def test_recovers_rubber_from_relaxation_modulus():
    t = np.logspace(-6.5, 0, 53)
    p = prony_from_dma("time", t, RUBBER.relaxation_modulus(t))
    tf = np.logspace(-6.5, 0, 500)
    assert _rel(p.relaxation_modulus(tf), RUBBER.relaxation_modulus(tf)) < 1e-3
    assert p.equilibrium_modulus_Pa == pytest.approx(5e6, rel=1e-3)
    assert _rel(_moments(p)[1:], _moments(RUBBER)[1:]) < 1e-3


def test_fluid_data_give_no_equilibrium_modulus():
    maxwell = Prony.maxwell(1e7, 1e4)             # the paper's layer: tau = 1 ms, a fluid
    w = 2 * np.pi * np.logspace(0, 4, 33)
    p = prony_from_dma("frequency", w, *maxwell.complex_modulus(w))
    assert p.equilibrium_modulus_Pa < 1e-3 * 1e7
    assert p.n_branches == 1
    assert p.moduli_Pa[0] == pytest.approx(1e7, rel=1e-6)
    assert p.relaxation_times_s[0] == pytest.approx(1e-3, rel=1e-6)


@pytest.mark.parametrize("kind", ["frequency", "time"])
def test_master_curve_recovers_wlf(kind):
    fit = fit_dma(_multi_T(kind), reference_temperature_C=20.0)
    for T, la in fit.log10_a_T.items():
        assert la == pytest.approx(np.log10(WLF.a_T(T)), abs=1e-4), T
    assert fit.shift.C1 == pytest.approx(8.86, rel=1e-3)
    assert fit.shift.C2 == pytest.approx(101.6, rel=1e-3)
    x, st, lo = fit.master()
    if kind == "frequency":
        a, b = fit.prony.complex_modulus(x)
        assert _rel(a, st) < 1e-3 and _rel(b, lo) < 1e-3
    else:
        assert _rel(fit.prony.relaxation_modulus(x), st) < 1e-3


def test_default_reference_is_the_median_temperature():
    fit = fit_dma(_multi_T(temps=(0.0, 10.0, 20.0, 30.0, 40.0)))
    assert fit.reference_temperature_C == 20.0
    assert fit.shift.C1 == pytest.approx(8.86, rel=1e-3)


def test_toml_parses_into_the_params():
    fit = fit_dma(_multi_T())
    shear = Prony(fit.prony.equilibrium_modulus_Pa / 3, tuple(E / 3 for E in fit.prony.moduli_Pa),
                  fit.prony.relaxation_times_s, name="layer.shear")
    text = layer_toml(fit.prony, shear, fit.shift, 35.0, 2e-3, ("a comment",))
    d = tomllib.loads(text)["layer"]
    normal = Prony(**d["normal"], name="layer.normal")
    assert normal == fit.prony                       # exact round trip of the floats
    lay = ViscoLayer(d["thickness_m"], normal, Prony(**d["shear"], name="layer.shear"),
                     Shift(**d["shift"]), d["temperature_C"])
    assert lay.shift == fit.shift
    assert lay.a_T == pytest.approx(WLF.a_T(35.0), rel=1e-3)


def test_steady_fit_does_not_import_transient():
    import subprocess
    import sys
    code = ("import sys, steady.fit; "
            "sys.exit(1 if any(m.split('.')[0] in ('transient', 'jax') for m in sys.modules) else 0)")
    assert subprocess.run([sys.executable, "-c", code]).returncode == 0


# --- CLI: DMA ------------------------------------------------------------------------------

def test_cli_dma_writes_both_directions(tmp_path, capsys):
    csv = tmp_path / "dma.csv"
    curves = _multi_T()
    _write_dma(csv, curves[::-1])                    # temperatures in any order
    out = tmp_path / "layer.toml"
    png = tmp_path / "fit.png"
    assert main(["layer", "fit", str(csv), "--out", str(out), "--plot", str(png), "--json"]) == 0
    s = json.loads(capsys.readouterr().out)
    assert s["C1"] == pytest.approx(8.86, rel=1e-3) and s["C2"] == pytest.approx(101.6, rel=1e-3)
    d = tomllib.loads(out.read_text())["layer"]
    n, sh = Prony(**d["normal"]), Prony(**d["shear"], name="layer.shear")
    assert sh.equilibrium_modulus_Pa == pytest.approx(n.equilibrium_modulus_Pa / 3, rel=1e-12)
    assert sh.relaxation_times_s == n.relaxation_times_s
    assert d["temperature_C"] == 20.0 and "thickness_m" not in d
    assert png.stat().st_size > 10_000
    # the file exists now: refused without --overwrite
    assert main(["layer", "fit", str(csv), "--out", str(out)]) == 2
    assert "--overwrite" in capsys.readouterr().err


def test_cli_shear_data_to_the_shear_table_only(tmp_path, capsys):
    f = np.logspace(-1, 6, 36)
    Es, El = RUBBER.complex_modulus(2 * np.pi * f)
    csv = tmp_path / "g.csv"
    csv.write_text("frequency_Hz,storage_modulus_Pa,loss_modulus_Pa\n"
                   + "".join(f"{float(a)!r},{float(b)!r},{float(c)!r}\n" for a, b, c in zip(f, Es, El)))
    out = tmp_path / "l.toml"
    assert main(["layer", "fit", str(csv), "--out", str(out), "--data-modulus", "shear",
                 "--direction", "shear", "--thickness-m", "0.002"]) == 0
    d = tomllib.loads(out.read_text())["layer"]
    assert set(d) == {"thickness_m", "shear"}        # one temperature: no shift, no temperature
    assert Prony(**d["shear"]).equilibrium_modulus_Pa == pytest.approx(5e6, rel=1e-3)


def test_example_data_fit_to_the_noise_level(tmp_path, capsys):
    """scenarios/data/dma-example.csv: the rubber at 7 temperatures with 1 % noise."""
    out = tmp_path / "l.toml"
    assert main(["layer", "fit", "scenarios/data/dma-example.csv", "--out", str(out),
                 "--json"]) == 0
    s = json.loads(capsys.readouterr().out)
    assert 0.007 < s["rms_rel_error"] < 0.013       # the 1 % noise: neither under- nor overfit
    assert s["C1"] == pytest.approx(8.86, rel=0.01) and s["C2"] == pytest.approx(101.6, rel=0.01)
    assert s["equilibrium_modulus_Pa"] == pytest.approx(5e6, rel=0.005)


@pytest.mark.parametrize("body, needle", [
    ("frequency_Hz,storage_modulus_Pa,loss_modulus_Pa\n1,2,3\n2,2,3\n3,2,3\n",
     "3 points: too few"),
    ("frequency_Hz,storage_modulus_Pa,loss_modulus_Pa\n1,2,3\n2,-5,3\n3,2,3\n4,2,3\n5,2,3\n",
     "line 3: storage_modulus_Pa = -5 Pa: must be > 0"),
    ("frequency_Hz,storage_modulus_Pa,loss_modulus_Pa\n1,2,3\n3,2,3\n2,2,3\n4,2,3\n5,2,3\n",
     "line 4: frequency_Hz = 2 Hz: not increasing"),
    ("frequency_Hz,storage_modulus_Pa,loss_modulus_Pa\n1,2,3\n2,2,3\n2,2,3\n4,2,3\n5,2,3\n",
     "line 4: frequency_Hz = 2 Hz: duplicate"),
    ("frequency_Hz,storage_modulus_Pa\n1,2\n2,2\n3,2\n4,2\n5,2\n",
     "missing column 'loss_modulus_Pa'"),
    ("frequency_Hz,storage_modulus_Pa,loss_modulus_Pa,tan_delta\n1,2,3,1\n",
     "unknown column 'tan_delta'"),
    ("frequency_Hz,storage_modulus_Pa,loss_modulus_Pa\n1,2,x\n2,2,3\n3,2,3\n4,2,3\n5,2,3\n",
     "line 2: loss_modulus_Pa = 'x': not a number"),
    ("temperature_C,frequency_Hz,storage_modulus_Pa,loss_modulus_Pa\n"
     + "".join(f"{T},{f},2,3\n" for T in (10, 20) for f in (1, 2, 3, 4, 5)),
     "2 temperatures: a WLF fit needs at least 3"),
])
def test_bad_dma_input_exits_2_naming_it(tmp_path, capsys, body, needle):
    csv = tmp_path / "bad.csv"
    csv.write_text(body)
    assert main(["layer", "fit", str(csv), "--out", str(tmp_path / "o.toml")]) == 2
    err = capsys.readouterr().err
    assert needle in err, err
    assert not (tmp_path / "o.toml").exists()


def test_every_bad_cell_is_reported(tmp_path):
    csv = tmp_path / "bad.csv"
    csv.write_text("time_s,relaxation_modulus_Pa\n1,-2\n-1,3\n3,nan\n")
    with pytest.raises(ValueError) as e:
        read_dma_csv(csv)
    assert len(e.value.problems) == 3
    text = "\n".join(e.value.problems)
    for needle in ("line 2: relaxation_modulus_Pa = -2 Pa", "line 3: time_s = -1 s",
                   "line 4: relaxation_modulus_Pa = nan Pa: must be finite"):
        assert needle in text, text


# --- the inverse problem: rolling friction ---------------------------------------------------

@pytest.fixture(scope="module")
def rig():
    """fig2's rig and Maxwell layer; the fits use rigid bodies (eq. 2.5 in closed form,
    fast); `measured` is mu_R, width over 6 speeds through the transition (De from
    ~0.03 to ~30) made with the steady solver, `solve_normal(elastic=False)`."""
    scn = load_scenario("scenarios/fig2.toml")
    pr = scn.problem
    lay = pr.layer
    truth = dict(normal_modulus_Pa=lay.normal_modulus_Pa,
                 normal_viscosity_Pa_s=lay.normal_viscosity_Pa_s)
    w = float(scn.normal_load_N_per_m[-1])
    g = pr.groups(velocity_m_per_s=1.0, normal_load_N_per_m=w)     # K at 1 m/s
    V = np.logspace(np.log10(0.003), np.log10(3.0), 6)
    sols = [solve_normal(g.K / v, g.C, W=g.W, elastic=False) for v in V]
    measured = RollingData(V, np.array([s.mu_R for s in sols]),
                           np.array([2 * s.D * pr.radius_m for s in sols]))
    return pr, w, truth, maxwell_rolling_model(pr, w, elastic=False), measured


START_FACTORS = dict(normal_modulus_Pa=3.0, normal_viscosity_Pa_s=0.5)


def _start(truth):
    return {k: v * START_FACTORS[k] for k, v in truth.items()}


def test_rigid_model_is_the_steady_solver(rig):
    """The closed form of eq. 2.5 against solve_normal(elastic=False), in every regime,
    to the solver's accuracy (1e-6 at DEFAULT_N, docs/steady.md)."""
    _, _, truth, model, measured = rig
    mu, wd = model(truth, measured.speed_m_per_s)
    assert _rel(mu, measured.mu_R) < 1e-6 and _rel(wd, measured.contact_width_m) < 1e-6
    for K, C in ((1e3, 1e-2), (1e-2, 0.1), (1e-3, 1.0)):      # De ~ 1e-4, ~100, ~1e4
        s = solve_normal(K, C, W=1e-3, elastic=False)
        from steady.fit import _rigid_mu_R
        assert _rigid_mu_R(K, C, 1e-3) == pytest.approx((s.mu_R, s.D), rel=1e-6)


@pytest.mark.parametrize("with_width", [False, True])
def test_rolling_fit_recovers_maxwell_constants(rig, with_width):
    _, _, truth, model, measured = rig
    data = measured if with_width else RollingData(measured.speed_m_per_s, measured.mu_R)
    fit = fit_rolling_friction(data, model, _start(truth))
    for k, v in truth.items():
        assert fit.values[k] == pytest.approx(v, rel=1e-6), k
    assert fit.condition_number < 100 and fit.warnings == ()


def test_rolling_fit_uncertainty_covers_the_truth(rig):
    _, _, truth, model, _ = rig
    V = np.logspace(np.log10(0.003), np.log10(3.0), 8)
    mu, wd = model(truth, V)
    rng = np.random.default_rng(1)
    sigma = 0.02
    data = RollingData(V, mu * np.exp(sigma * rng.standard_normal(V.size)),
                       wd * np.exp(sigma * rng.standard_normal(V.size)))
    fit = fit_rolling_friction(data, model, _start(truth))
    assert 0.5 * sigma < fit.rms_residual < 1.5 * sigma
    for k, v in truth.items():
        lo, hi = fit.ci95[k]
        assert lo < v < hi, (k, lo, v, hi)
        assert 0 < fit.rel_std_error[k] < 0.1
    assert fit.dof == 2 * V.size - 2


def test_rolling_fit_flags_viscous_regime(rig):
    _, _, truth, model, _ = rig
    V = np.logspace(-5, -4, 4)                   # De < 1e-3: the layer acts as a dashpot
    mu, wd = model(truth, V)
    fit = fit_rolling_friction(RollingData(V, mu, wd), model, _start(truth))
    text = "\n".join(fit.warnings)
    assert "cannot separate" in text and "viscous regime" in text
    assert abs(fit.determined["normal_modulus_Pa"]) < 1e-2    # only eta_n is seen
    assert fit.values["normal_viscosity_Pa_s"] == pytest.approx(truth["normal_viscosity_Pa_s"],
                                                                rel=1e-6)


def test_rolling_fit_flags_elastic_regime_without_width(rig):
    _, _, truth, model, _ = rig
    V = np.logspace(1.5, 2.5, 4)                 # De > 100: a spring with a small loss
    mu, wd = model(truth, V)
    fit = fit_rolling_friction(RollingData(V, mu), model, _start(truth))
    text = "\n".join(fit.warnings)
    assert "cannot separate" in text and "elastic regime" in text
    assert abs(fit.correlation[0, 1]) > 0.99


def test_cli_rolling_fit(tmp_path, capsys, rig):
    _, w, truth, model, measured = rig
    V, mu, wd = measured.speed_m_per_s, measured.mu_R, measured.contact_width_m
    csv = tmp_path / "mu.csv"
    csv.write_text("speed_m_per_s,mu_R,contact_width_m\n"
                   + "".join(f"{float(a)!r},{float(b)!r},{float(c)!r}\n" for a, b, c in zip(V, mu, wd)))
    base = tmp_path / "base.toml"
    text = open("scenarios/fig2.toml").read()
    base.write_text(text.replace("3624914600.295914      # lambda_n", "1e10 # start"))
    out = tmp_path / "layer.toml"
    assert main(["layer", "fit", "--rolling-friction", str(csv), "--scenario", str(base),
                 "--rigid-bodies", "--out", str(out), "--json"]) == 0
    s = json.loads(capsys.readouterr().out)
    assert s["load_N_per_m"] == w and s["warnings"] == []
    lay = Layer(**tomllib.loads(out.read_text())["layer"])
    assert lay.normal_modulus_Pa == pytest.approx(truth["normal_modulus_Pa"], rel=1e-5)
    assert lay.normal_viscosity_Pa_s == pytest.approx(truth["normal_viscosity_Pa_s"], rel=1e-5)


@pytest.mark.parametrize("body, extra, needle", [
    ("speed_m_per_s,mu_R\n0.1,0.01\n0.2,0.005\n", [], "2 points: too few"),
    ("speed_m_per_s,mu_R\n0.1,0.01\n0.2,-0.005\n0.3,0.004\n", [],
     "line 3: mu_R = -0.005: must be > 0"),
    ("speed_m_per_s,mu_R\n0.1,0.01\n0.1,0.005\n0.3,0.004\n", [],
     "line 3: speed_m_per_s = 0.1 m/s: duplicate"),
    ("speed,mu_R\n0.1,0.01\n", [], "unknown column 'speed'"),
    ("speed_m_per_s,mu_R\n0.1,0.01\n0.2,0.005\n0.3,0.004\n", ["--no-scenario"],
     "--scenario BASE.toml: required"),
])
def test_bad_rolling_input_exits_2(tmp_path, capsys, body, extra, needle):
    csv = tmp_path / "mu.csv"
    csv.write_text(body)
    argv = ["layer", "fit", "--rolling-friction", str(csv), "--out", str(tmp_path / "o.toml")]
    if "--no-scenario" not in extra:
        argv += ["--scenario", "scenarios/fig2.toml"]
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert needle in err, err


@pytest.mark.slow
def test_example_rolling_data_elastic_bodies(tmp_path, capsys):
    """scenarios/data/rolling-friction-example.csv (fig2's layer, elastic bodies, 1 %
    noise) through solve_normal: the truth inside the 95 % intervals."""
    out = tmp_path / "l.toml"
    assert main(["layer", "fit", "--rolling-friction", "scenarios/data/rolling-friction-example.csv",
                 "--scenario", "scenarios/fig2.toml", "--out", str(out), "--json"]) == 0
    s = json.loads(capsys.readouterr().out)
    lay = load_scenario("scenarios/fig2.toml").problem.layer
    for k in ("normal_modulus_Pa", "normal_viscosity_Pa_s"):
        lo, hi = s["ci95"][k]
        assert lo < getattr(lay, k) < hi, (k, lo, hi)
    assert s["warnings"] == []


# --- the general law (needs the general-law steady solver, steady.layer_normal) ------------

RUBBER_SHEAR = Prony(1.7e6, (1.3e6, 2.7e6, 6.7e6, 2e7), (1e-2, 1e-3, 1e-4, 1e-5),
                     name="layer.shear")
STEEL = dict(youngs_modulus_Pa=210e9, poisson_ratio=0.3)
RUBBER_ROLL_TOML = """
[cylinder]
radius_m = 0.05
youngs_modulus_Pa = 210e9
poisson_ratio = 0.3
[base]
youngs_modulus_Pa = 210e9
poisson_ratio = 0.3
[layer]
thickness_m = 2e-3
[layer.normal]
equilibrium_modulus_Pa = 5e6
moduli_Pa = [4e6, 8e6, 2e7, 6e7]
relaxation_times_s = [1e-2, 1e-3, 1e-4, 1e-5]
[layer.shear]
equilibrium_modulus_Pa = 1.7e6
moduli_Pa = [1.3e6, 2.7e6, 6.7e6, 2e7]
relaxation_times_s = [1e-2, 1e-3, 1e-4, 1e-5]
[friction]
coefficient = 0.3
[motion]
time_s = [0.0, 0.01]
normal_load_N_per_m = [1e4, 1e4]
velocity_m_per_s = [1.0, 1.0]
tangential_force_N_per_m = [0.0, 0.0]
[output]
field_interval_s = 0.01
"""


@pytest.fixture(scope="module")
def rubber_roll():
    """A steel roll (R = 0.05 m) with a 2 mm cover of the representative rubber at
    w = 1e4 N/m, rigid bodies (the cover is ~1e3 times more compliant than the steel)."""
    pytest.importorskip("steady.layer_normal")
    from steady.fit import prony_rolling_model
    from steady.params import Elastic, Problem

    pr = Problem(0.05, Elastic(**STEEL, name="cylinder"), Elastic(**STEEL, name="base"),
                 ViscoLayer(2e-3, RUBBER, RUBBER_SHEAR), 0.3)
    return pr, prony_rolling_model(pr, 1e4, elastic=False)


def test_prony_model_of_one_branch_is_the_maxwell_model(rig):
    pytest.importorskip("steady.layer_normal")
    from steady.fit import prony_rolling_model
    import dataclasses
    pr, w, truth, maxwell, measured = rig
    visco = dataclasses.replace(pr, layer=pr.layer.visco())
    model = prony_rolling_model(visco, w, elastic=False)
    mu, wd = model(dict(shift_factor=1.0, modulus_scale=1.0), measured.speed_m_per_s)
    assert _rel(mu, measured.mu_R) < 1e-6 and _rel(wd, measured.contact_width_m) < 1e-6


def test_prony_rolling_fit_recovers_shift_and_scale(rubber_roll):
    pr, model = rubber_roll
    truth = dict(shift_factor=3.0, modulus_scale=1.2)
    V = np.logspace(-1, 2.5, 8)                  # across the bell's peak (~1 m/s)
    mu, wd = model(truth, V)
    assert 0 < np.argmax(mu) < V.size - 1
    fit = fit_rolling_friction(RollingData(V, mu), model,
                               dict(shift_factor=1.0, modulus_scale=1.0))
    for k, v in truth.items():
        assert fit.values[k] == pytest.approx(v, rel=1e-6), k
    assert fit.warnings == ()
    V1 = np.logspace(1.5, 3, 5)                  # above the peak only
    mu1, _ = model(truth, V1)
    fit1 = fit_rolling_friction(RollingData(V1, mu1), model,
                                dict(shift_factor=1.0, modulus_scale=1.0))
    assert any("one side of the mu_R peak" in m for m in fit1.warnings)


def test_cli_rolling_fit_of_a_prony_layer(tmp_path, capsys, rubber_roll):
    pr, model = rubber_roll
    try:
        load_scenario(RUBBER_ROLL_TOML)
    except ValueError:
        pytest.skip("the scenario parser does not read [layer.normal] tables yet")
    V = np.logspace(-1, 2.5, 6)
    mu, wd = model(dict(shift_factor=0.5, modulus_scale=0.8), V)
    csv = tmp_path / "mu.csv"
    csv.write_text("speed_m_per_s,mu_R,contact_width_m\n"
                   + "".join(f"{float(a)!r},{float(b)!r},{float(c)!r}\n" for a, b, c in zip(V, mu, wd)))
    base = tmp_path / "rubber.toml"
    base.write_text(RUBBER_ROLL_TOML)
    out = tmp_path / "layer.toml"
    assert main(["layer", "fit", "--rolling-friction", str(csv), "--scenario", str(base),
                 "--rigid-bodies", "--out", str(out), "--json"]) == 0
    s = json.loads(capsys.readouterr().out)
    assert s["values"]["shift_factor"] == pytest.approx(0.5, rel=1e-6)
    assert s["values"]["modulus_scale"] == pytest.approx(0.8, rel=1e-6)
    d = tomllib.loads(out.read_text())["layer"]
    n = Prony(**d["normal"])
    assert n.relaxation_times_s == pytest.approx([t * 0.5 for t in RUBBER.relaxation_times_s],
                                                 rel=1e-6)
    assert n.equilibrium_modulus_Pa == pytest.approx(0.8 * 5e6, rel=1e-6)
