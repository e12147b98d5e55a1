"""The generalised layer law's parameters (steady.params: Prony, Shift, ViscoLayer):
the Maxwell shorthand maps onto one branch with the paper's constants, the scaled
constants reproduce the paper's C and k_n, time-temperature superposition scales the
times, and bad input names the key, value and range."""

import math

import numpy as np
import pytest

from steady.params import Elastic, Layer, Problem, Prony, Shift, ViscoLayer

STEEL = Elastic(2.1e11, 0.3)


def test_maxwell_shorthand_is_one_branch_with_the_papers_constants():
    lay = Layer(1e-4, 1e7, 1e4, 5e6, 2e4)
    v = lay.visco()
    assert v.normal.moduli_Pa == (1e7,) and v.normal.relaxation_times_s == (1e4 / 1e7,)
    assert v.normal.equilibrium_modulus_Pa == 0 and v.normal.viscosity_Pa_s == 0
    assert v.as_maxwell() == lay
    p_old, p_new = Problem(0.02, STEEL, STEEL, lay, 0.1), Problem(0.02, STEEL, STEEL, v, 0.1)
    assert p_new.is_maxwell and p_new.rates() == pytest.approx(p_old.rates(), rel=1e-15)
    n, s = p_old.scaled_layer()
    r = p_old.rates()
    # docs/model.md 1b: C = 1/e_1, k_n = 1/(e_1 tau_1), alike in shear
    assert 1 / n.e[0] == pytest.approx(r["C"], rel=1e-14)
    assert 1 / (n.e[0] * n.tau[0]) == pytest.approx(r["k_n"], rel=1e-14)
    assert 1 / s.e[0] == pytest.approx(r["C1"], rel=1e-14)
    assert 1 / (s.e[0] * s.tau[0]) == pytest.approx(r["k_tau"], rel=1e-14)


def test_elastic_layer_has_no_branch():
    v = Layer(1e-4, 1e7, math.inf, 5e6, math.inf).visco()
    assert v.normal.n_branches == 0 and v.normal.equilibrium_modulus_Pa == 1e7
    assert v.normal.is_solid and not Layer(1e-4, 1e7, 1.0, 5e6, 1.0).visco().normal.is_solid


def test_general_layer_has_no_maxwell_groups():
    pr = Prony(1e6, (1e7, 2e6), (1e-4, 1e-2))
    p = Problem(0.02, STEEL, STEEL, ViscoLayer(1e-4, pr, pr), 0.1)
    assert not p.is_maxwell
    with pytest.raises(ValueError, match="no Maxwell groups"):
        p.rates()


def test_complex_modulus_limits_and_relaxation_modulus():
    pr = Prony(1e6, (1e7, 2e6), (1e-4, 1e-2), viscosity_Pa_s=5.0)
    Es, El = pr.complex_modulus(np.array([1e-9, 1e12]))
    assert Es[0] == pytest.approx(1e6, rel=1e-9)          # rubbery plateau E_inf
    assert Es[1] == pytest.approx(1.3e7, rel=1e-6)        # glassy E_inf + sum E_i
    assert El[1] == pytest.approx(5.0 * 1e12, rel=1e-3)   # the parallel dashpot dominates
    assert pr.relaxation_modulus([0.0])[0] == pytest.approx(1.3e7)
    assert pr.relaxation_modulus([1e3])[0] == pytest.approx(1e6)


def test_wlf_and_arrhenius_shift():
    wlf = Shift("WLF", 20.0, C1=8.86, C2=101.6)
    assert wlf.a_T(20.0) == 1.0
    assert math.log10(wlf.a_T(45.0)) == pytest.approx(-8.86 * 25 / (101.6 + 25), rel=1e-14)
    arr = Shift("arrhenius", 20.0, activation_energy_J_per_mol=1e5)
    T, Tr = 60 + 273.15, 20 + 273.15
    assert math.log(arr.a_T(60.0)) == pytest.approx(1e5 / 8.314462618 * (1 / T - 1 / Tr), rel=1e-12)
    pr = Prony(1e6, (1e7,), (1e-3,), viscosity_Pa_s=2.0)
    lay = ViscoLayer(1e-4, pr, pr, wlf, 45.0).effective()
    a = wlf.a_T(45.0)
    assert lay.normal.relaxation_times_s == (1e-3 * a,) and lay.normal.viscosity_Pa_s == 2.0 * a
    assert lay.shift is None


@pytest.mark.parametrize("kwargs, match", [
    (dict(moduli_Pa=(1e6,), relaxation_times_s=()), "one relaxation time per modulus"),
    (dict(moduli_Pa=(-1e6,), relaxation_times_s=(1.0,)), r"moduli_Pa\[0\] = -1e\+06 Pa"),
    (dict(moduli_Pa=(1e6,), relaxation_times_s=(0.0,)), r"relaxation_times_s\[0\] = 0 s"),
    (dict(equilibrium_modulus_Pa=-1.0), "equilibrium_modulus_Pa = -1 Pa"),
    (dict(), "no stiffness"),
    (dict(moduli_Pa="1e6", relaxation_times_s=(1.0,)), "must be a list"),
])
def test_bad_prony_input_is_named(kwargs, match):
    with pytest.raises(ValueError, match=match):
        Prony(**kwargs)


def test_bad_shift_input_is_named():
    pr = Prony(1e6)
    with pytest.raises(ValueError, match="temperature_C: required"):
        ViscoLayer(1e-4, pr, pr, Shift("WLF", 20.0, C1=8.86, C2=101.6))
    with pytest.raises(ValueError, match="no effect"):
        ViscoLayer(1e-4, pr, pr, None, 30.0)
    with pytest.raises(ValueError, match="outside the WLF range"):
        ViscoLayer(1e-4, pr, pr, Shift("WLF", 20.0, C1=8.86, C2=101.6), -90.0)
    with pytest.raises(ValueError, match="C2: required"):
        Shift("WLF", 20.0, C1=8.86)
    with pytest.raises(ValueError, match="must be one of"):
        Shift("VFT", 20.0)
