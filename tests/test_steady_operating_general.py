"""`steady.operating.operating_point` for a general layer law (issue 9 with issue 12
item 1): the paper's Maxwell layer written as a Prony series with a vanishing
equilibrium spring goes through the general-law solvers (`steady.layer_normal`, the
shear law's creep compliance in `steady.solve_shear`) and must land on the Maxwell
path's numbers; the mirror for V < 0, force control against creepage control, full
sliding and the layer's compliance behave as for the Maxwell layer."""

from __future__ import annotations

import dataclasses
import math

import pytest

from steady.operating import layer_compliance, operating_point
from steady.params import Prony
from transient.scenario import parse_scenario

from test_sweep import LAYER

V, w = 0.1, 9e4


def _problems():
    p = parse_scenario(LAYER.format(mu=0.3)).problem
    vl = p.layer.visco()
    E = vl.normal.moduli_Pa[0]
    solid = lambda pr: Prony(1e-9 * pr.moduli_Pa[0], pr.moduli_Pa, pr.relaxation_times_s,
                             name=pr.name)
    g = dataclasses.replace(p, layer=dataclasses.replace(vl, normal=solid(vl.normal),
                                                         shear=solid(vl.shear)))
    assert p.is_maxwell and not g.is_maxwell and E > 0
    return p, g


def test_a_maxwell_law_through_the_general_solvers_matches_the_maxwell_path():
    p, g = _problems()
    m = operating_point(p, V, w, creepage=1e-3, shear_n=200)
    o = operating_point(g, V, w, creepage=1e-3, shear_n=200)
    assert (m.law, o.law) == ("maxwell", "prony") and o.groups is None
    assert o.W == pytest.approx(m.W, rel=1e-14) and o.mu == m.mu
    for k in ("D", "L", "delta_max", "M_pressure", "T", "mu_R", "pmax_Pa"):
        assert getattr(o, k) == pytest.approx(getattr(m, k), rel=1e-6), k
    assert [z[2] for z in o.shear.zones] == [z[2] for z in m.shear.zones]
    # the layer's compliance of the penetration: C of the paper (glassy 1/e, e_inf ~ 0)
    assert layer_compliance(g) == pytest.approx(layer_compliance(p), rel=1e-8)
    assert layer_compliance(p) == p.rates()["C"]


def test_general_law_mirror_force_control_and_full_sliding():
    _, g = _problems()
    fwd = operating_point(g, V, w, creepage=1e-3, shear_n=200)
    bwd = operating_point(g, -V, w, creepage=1e-3, shear_n=200)
    assert bwd.contact_left_m == pytest.approx(-fwd.contact_right_m, rel=1e-12)
    assert bwd.moment_N == pytest.approx(-fwd.moment_N, rel=1e-12)
    for k in ("D", "L", "mu_R", "T_over_muW", "creepage"):
        assert getattr(bwd, k) == pytest.approx(getattr(fwd, k), rel=1e-12)
    back = operating_point(g, V, w, tangential_force_N_per_m=fwd.tangential_force_N_per_m,
                           shear_n=200)
    assert back.creepage == pytest.approx(1e-3, rel=1e-3)
    full = operating_point(g, V, w, tangential_force_ratio=-1.2)
    assert full.full_sliding and full.T == pytest.approx(-full.mu * full.W) and math.isnan(full.creepage)
    free = operating_point(g, V, w, shear=False)
    assert free.shear is None and free.mu_R == pytest.approx(free.M_pressure / free.W)
