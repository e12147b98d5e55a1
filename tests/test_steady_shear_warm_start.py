"""steady.shear: the nested warm start of the active set (a coarse grid's stick and
slip sets as the first guess, issue 11.1) ends at the same sets, and so at the same
solution, as the cold start from all stick, in fewer solves on the fine grid."""

import math

import numpy as np
import pytest

from steady.layer_normal import solve_layer_normal
from steady.normal import solve_normal
from steady.params import Elastic, Problem, Prony, ViscoLayer
from steady.shear import _solve_general, shear_layer_operator, solve_shear

MU = 0.3


NAMES = ("carter", "carter braking", "carter creepage", "fig4 curve 1", "fig4 curve 4",
         "layer creepage", "prony law")


@pytest.fixture(scope="module")
def cases():
    hertz = solve_normal(0.0, 0.0, W=1e-3)           # Carter: bench_process's case
    layer = solve_normal(1.0, 0.1, W=0.01)           # the paper's Fig. 4 pressure
    steel = Elastic(210e9, 0.3)
    rubber = Problem(0.05, steel, steel, ViscoLayer(
        2e-3, Prony(5e6, (4e6, 8e6, 2e7), (1e-2, 1e-3, 1e-4), name="layer.normal"),
        Prony(1.7e6, (1.3e6, 2.7e6, 6.7e6), (1e-2, 1e-3, 1e-4), name="layer.shear")), 0.5)
    normal, shear = rubber.scaled_layer()
    prony = solve_layer_normal(normal, 20.0, W=2 * 2e4 / (math.pi * 0.05 * rubber.E_star))
    return dict([
        ("carter", (hertz, dict(C1=0.0, T=0.5 * MU * hertz.W))),
        ("carter braking", (hertz, dict(C1=0.0, T=-0.9 * MU * hertz.W))),
        ("carter creepage", (hertz, dict(C1=0.0, delta=1e-3))),
        ("fig4 curve 1", (layer, dict(C1=0.1, theta=0.1, beta=-0.4, T=0.6 * MU * layer.W))),
        ("fig4 curve 4", (layer, dict(C1=0.1, theta=0.1, beta=0.4, T=0.8 * MU * layer.W))),
        ("layer creepage", (layer, dict(C1=0.05, K1=0.5, beta=0.3, delta=-2e-2))),
        ("prony law", (prony, dict(law=shear, V_over_R_per_s=20.0, T=0.4 * MU * prony.W))),
    ])


@pytest.mark.parametrize("name", NAMES)
def test_warm_start_finds_the_cold_start_sets(cases, name):
    pressure, kw = cases[name]
    n = 800
    warm = solve_shear(pressure, mu=MU, n=n, **kw)
    law = kw.get("law")
    if law is not None:
        C1, K1, terms = shear_layer_operator(law, kw["V_over_R_per_s"], pressure.D)
    else:
        from steady.shear import _layer_groups

        C1, K1 = _layer_groups(pressure, kw["C1"], kw.get("K1"), kw.get("theta"))
        terms = []
    cold = _solve_general(pressure, C1, K1, terms, kw.get("beta", 0.0), MU, kw.get("T"),
                          kw.get("delta"), n, True, 200, warm=False)
    assert warm.kinds == cold.kinds, name
    np.testing.assert_allclose([z[1] for z in warm.zones], [z[1] for z in cold.zones],
                               rtol=0, atol=1e-12)
    scale = MU * float(np.max(cold.P))
    np.testing.assert_allclose(warm.q, cold.q, rtol=0, atol=1e-12 * scale)
    assert warm.delta == pytest.approx(cold.delta, rel=1e-10, abs=1e-15)
    assert warm.T == pytest.approx(cold.T, rel=1e-12)
    assert warm.iterations < cold.iterations or cold.iterations <= 2, (warm.iterations,
                                                                      cold.iterations)
