"""The bell-curve figure's physics (steady.figures.mu_R_vs_speed_layers) and its files."""

import csv
import math

import numpy as np
import pytest

from steady import figures
from steady import reference as ref
from steady.params import Shift


def _rigid_mu(law, V):
    pr = figures._layers_problem(law)
    c = figures.LAYERS_CASE
    W = 2 * c["load_N_per_m"] / (math.pi * c["radius_m"] * pr.E_star)
    return ref.rigid_winkler(pr.scaled_layer()[0], V / c["radius_m"], W=W).mu_R


def test_wlf_shift_is_scaling_the_times_and_the_speed():
    (_, r20), (_, r50), _, _ = figures.layer_laws()
    a = Shift("WLF", 20.0, C1=8.86, C2=101.6).a_T(50.0)
    assert a == pytest.approx(10 ** (-8.86 * 30 / 131.6), rel=1e-14)
    assert np.allclose(r50.relaxation_times_s, np.array(r20.relaxation_times_s) * a, rtol=1e-15)
    # steady rolling depends on V tau only: the warm curve is the cold one at V a_T
    for V in (0.1, 3.0, 100.0):
        assert _rigid_mu(r50, V) == pytest.approx(_rigid_mu(r20, V * a), rel=1e-12)


def test_solids_peak_and_the_fluid_falls():
    laws = dict(figures.layer_laws())
    V = np.logspace(-3, 4, 29)
    for name in ("rubber, 20 degC", "SLS (5 + 92 MPa, 1 ms)"):
        mu = np.array([_rigid_mu(laws[name], v) for v in V])
        k = int(np.argmax(mu))
        assert 0 < k < V.size - 1, name
        assert mu[0] < 0.1 * mu[k] and mu[-1] < 0.1 * mu[k], name
    mx = np.array([_rigid_mu(laws["Maxwell (97 MPa, 1 ms)"], v) for v in V[V > 0.1]])
    assert np.all(np.diff(mx) < 0)


@pytest.mark.slow
def test_figure_files(tmp_path):
    png, path = figures.mu_R_vs_speed_layers(tmp_path)
    assert png.stat().st_size > 10_000
    rows = list(csv.DictReader(open(path)))
    assert {r["law"] for r in rows} == {lab for lab, _ in figures.layer_laws()}
    # the steel bodies change mu_R of the rubber cover by 1e-4 .. 4e-4 (D/D0 ~ 90)
    rig = {(r["law"], float(r["V_m_per_s"])): float(r["mu_R"]) for r in rows if r["bodies"] == "rigid"}
    for r in rows:
        if r["bodies"] == "elastic" and r["law"].startswith("rubber"):
            V = float(r["V_m_per_s"])
            key = min((k for k in rig if k[0] == r["law"]), key=lambda k: abs(math.log(k[1] / V)))
            if abs(math.log(key[1] / V)) < 1e-9:
                assert float(r["mu_R"]) == pytest.approx(rig[key], rel=1e-3)
                assert float(r["mu_R"]) != rig[key]
