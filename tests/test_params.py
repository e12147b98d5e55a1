"""steady.params: validation at the boundary and the paper's groups (docs/model.md 3)."""

import math

import pytest

from steady.params import Elastic, Groups, Layer, Problem, check_number, effective_modulus

NAN, INF = float("nan"), float("inf")


def steel(name="cylinder"):
    return Elastic(210e9, 0.3, name=name)


def layer(**kw):
    base = dict(thickness_m=1e-4, normal_modulus_Pa=1e8, normal_viscosity_Pa_s=1e6,
                shear_modulus_Pa=4e7, shear_viscosity_Pa_s=5e5)
    base.update(kw)
    return Layer(**base)


def problem(**kw):
    base = dict(radius_m=0.05, cylinder=steel(), base=Elastic(70e9, 0.33, name="base"),
                layer=layer(), friction_coefficient=0.2, normal_load_N_per_m=1e4,
                velocity_m_per_s=2.0)
    base.update(kw)
    return Problem(**base)


# --- the groups against a hand computation --------------------------------------

def test_effective_modulus_and_groups_by_hand():
    # like steels: 1/E* = 2 (1 - 0.09)/210e9  ->  E* = 115.384615... GPa
    E = effective_modulus(210e9, 0.3, 210e9, 0.3)
    assert E == pytest.approx(210e9 / 1.82, rel=1e-14)
    p = problem()
    Es = 1.0 / ((1 - 0.09) / 210e9 + (1 - 0.33**2) / 70e9)
    assert p.E_star == pytest.approx(Es, rel=1e-14)
    g = p.groups()
    s = 1e-4 * math.pi * Es / 2                       # h pi E*/2
    assert g.K == pytest.approx(s / (2.0 * 1e6), rel=1e-14)      # /(V eta_n)
    assert g.C == pytest.approx(s / (0.05 * 1e8), rel=1e-14)     # /(R lambda_n)
    assert g.K1 == pytest.approx(s / (2.0 * 5e5), rel=1e-14)
    assert g.C1 == pytest.approx(s / (0.05 * 4e7), rel=1e-14)
    assert g.W == pytest.approx(2 * 1e4 / (math.pi * 0.05 * Es), rel=1e-14)
    k1 = (1 - 0.6) * 1.3 / 210e9
    k2 = (1 - 0.66) * 1.33 / 70e9
    assert g.beta == pytest.approx(math.pi * Es * (k1 - k2) / 2, rel=1e-12)
    assert g.mu == 0.2
    # theta = eta_tau lambda_n/(eta_n lambda_tau) (section 5)
    assert g.theta == pytest.approx(5e5 * 1e8 / (1e6 * 4e7), rel=1e-12)
    # the scales invert the groups
    assert g.W * p.force_scale_N_per_m == pytest.approx(1e4, rel=1e-14)


def test_like_materials_have_no_coupling_and_no_layer_is_hertz():
    p = problem(base=steel("base"), layer=None)
    g = p.groups()
    assert g.beta == 0.0 and g.K == 0.0 and g.C == 0.0
    assert g.D0 == pytest.approx(math.sqrt(2 * g.W))


def test_infinite_viscosity_is_an_elastic_layer():
    p = problem(layer=layer(normal_viscosity_Pa_s=INF, shear_viscosity_Pa_s=INF))
    g = p.groups()
    assert g.K == 0.0 and g.K1 == 0.0 and g.C > 0


def test_speed_and_load_override():
    p = problem(normal_load_N_per_m=None, velocity_m_per_s=None)
    g = p.groups(velocity_m_per_s=4.0, normal_load_N_per_m=2e4)
    assert g.K == pytest.approx(problem().groups().K / 2, rel=1e-14)
    assert g.W == pytest.approx(problem().groups().W * 2, rel=1e-14)
    with pytest.raises(ValueError, match="velocity_m_per_s"):
        p.groups()


# --- bad input: a ValueError naming parameter, value, unit and range ------------

@pytest.mark.parametrize("make,words", [
    (lambda: Elastic(0.0, 0.3), ["youngs_modulus_Pa", "0", "Pa", "(0, inf)"]),
    (lambda: Elastic(-1e9, 0.3), ["youngs_modulus_Pa", "-1e+09", "Pa"]),
    (lambda: Elastic(INF, 0.3), ["youngs_modulus_Pa", "inf", "finite"]),
    (lambda: Elastic(NAN, 0.3), ["youngs_modulus_Pa", "nan"]),
    (lambda: Elastic(1e9, -1.0), ["poisson_ratio", "-1", "(-1, 0.5]"]),
    (lambda: Elastic(1e9, 0.51), ["poisson_ratio", "0.51", "(-1, 0.5]"]),
    (lambda: Elastic(1e9, NAN), ["poisson_ratio", "nan"]),
    (lambda: layer(thickness_m=0.0), ["layer.thickness_m", "0", " m", "(0, inf)"]),
    (lambda: layer(thickness_m=INF), ["layer.thickness_m", "inf"]),
    (lambda: layer(normal_modulus_Pa=-5.0), ["layer.normal_modulus_Pa", "-5", "Pa"]),
    (lambda: layer(shear_modulus_Pa=INF), ["layer.shear_modulus_Pa", "inf"]),
    (lambda: layer(normal_viscosity_Pa_s=0.0), ["layer.normal_viscosity_Pa_s", "0", "Pa s"]),
    (lambda: layer(shear_viscosity_Pa_s=-1.0), ["layer.shear_viscosity_Pa_s", "-1", "Pa s"]),
    (lambda: layer(shear_viscosity_Pa_s=NAN), ["layer.shear_viscosity_Pa_s", "nan"]),
    (lambda: problem(radius_m=0.0), ["radius_m", "0", " m"]),
    (lambda: problem(radius_m=INF), ["radius_m", "inf"]),
    (lambda: problem(friction_coefficient=-0.1), ["friction", "-0.1", "[0, inf)"]),
    (lambda: problem(friction_coefficient=NAN), ["friction", "nan"]),
    (lambda: problem(friction_coefficient=INF), ["friction", "inf"]),
    (lambda: problem(normal_load_N_per_m=0.0), ["normal_load_N_per_m", "0", "N/m"]),
    (lambda: problem(normal_load_N_per_m=INF), ["normal_load_N_per_m", "inf"]),
    (lambda: problem(velocity_m_per_s=-1.0), ["velocity_m_per_s", "-1", "m/s"]),
    (lambda: Groups(K=-1.0, C=0.1, W=1e-3), ["K = -1", "[0, inf)"]),
    (lambda: Groups(K=1.0, C=0.1, W=0.0), ["W = 0", "(0, inf)"]),
    (lambda: Groups(K=1.0, C=NAN, W=1e-3), ["C = nan"]),
    (lambda: Groups(K=1.0, C=0.1, W=1e-3, beta=INF), ["beta", "inf"]),
])
def test_bad_input_names_parameter_value_unit_range(make, words):
    with pytest.raises(ValueError) as e:
        make()
    msg = str(e.value)
    for w in words:
        assert w in msg, (w, msg)


def test_check_number_rejects_non_numbers_and_bools():
    for v in ("abc", "2.5", None, True, [1.0]):   # numeric strings too: a number is a number
        with pytest.raises(ValueError, match="x = "):
            check_number("x", v, "m", low=0.0)
    assert check_number("x", 2.5, "m") == 2.5
    assert check_number("eta", INF, "Pa s", low=0.0, low_open=True, allow_inf=True) == INF
