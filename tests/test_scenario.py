"""Scenario loading and validation (transient/scenario.py; issue 4.2, 6.1)."""

from __future__ import annotations

import math
import re
import tomllib
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from transient.scenario import ScenarioError, load_scenario, parse_scenario
from transient_cases import toml_dump as _dump

ROOT = Path(__file__).resolve().parents[1]

BASE = """
[cylinder]
radius_m = 0.05
youngs_modulus_Pa = 210e9
poisson_ratio = 0.3

[base]
youngs_modulus_Pa = 70e9
poisson_ratio = 0.25

[layer]
thickness_m = 1e-4
normal_modulus_Pa = 1e9
normal_viscosity_Pa_s = 1e7
shear_modulus_Pa = 4e8
shear_viscosity_Pa_s = inf

[friction]
coefficient = 0.3

[motion]
time_s = [0.0, 1.0, 2.0, 4.0]
normal_load_N_per_m = [0.0, 1e4, 1e4, 1e4]
velocity_m_per_s = [0.0, 0.0, 0.5, -0.25]
tangential_force_N_per_m = [0.0, 0.0, 100.0, 100.0]
"""


def _doc():
    return tomllib.loads(BASE)


def _problems(text: str) -> list[str]:
    with pytest.raises(ScenarioError) as info:
        parse_scenario(text)
    err = info.value
    assert isinstance(err, ValueError)
    assert str(err) == "\n".join(err.problems)
    return err.problems


def test_valid_scenario_maps_onto_params():
    s = parse_scenario(BASE)
    p = s.problem
    assert p.radius_m == 0.05 and p.cylinder.youngs_modulus_Pa == 210e9
    assert p.base.poisson_ratio == 0.25 and p.friction_coefficient == 0.3
    assert p.layer.shear_viscosity_Pa_s == math.inf
    assert p.rates()["k_tau"] == 0.0  # inf viscosity: no shear dashpot
    assert p.normal_load_N_per_m is None and p.velocity_m_per_s is None
    assert s.slip_velocity_m_per_s is None
    np.testing.assert_array_equal(s.tangential_force_N_per_m, [0, 0, 100, 100])
    assert s.text == BASE and s.source == "<string>"
    assert s.warnings == ()
    assert s.output.field_interval_s == pytest.approx(4.0 / 100)
    with pytest.raises(ValueError):
        s.time_s[0] = 1.0  # read-only


def test_kinematics_exact_for_piecewise_linear_velocity():
    s = parse_scenario(BASE)
    # V: 0 on [0,1], 0 -> 0.5 on [1,2], 0.5 -> -0.25 on [2,4]
    # X(2) = 0.25; on [2,4]: V = 0.5 - 0.375 (t-2); X(4) = 0.25 + 1 - 0.75 = 0.5
    assert s.travel_m == pytest.approx(0.5, rel=1e-14)
    # V = 0 at t = 2 + 4/3: maximum X = 0.25 + 0.5*(4/3) - 0.1875*(16/9) = 0.5833...
    lo, hi = s.position_range_m
    assert lo == 0.0 and hi == pytest.approx(0.25 + 2 / 3 - 1 / 3, rel=1e-14)
    # position_at against a fine trapezoid integration of np.interp(V)
    t = np.linspace(0, 4, 400001)
    V = np.interp(t, s.time_s, s.velocity_m_per_s)
    X = np.concatenate([[0], np.cumsum(0.5 * (V[1:] + V[:-1]) * np.diff(t))])
    np.testing.assert_allclose(s.position_at(t[::1000]), X[::1000], atol=1e-11)
    m = s.motion_at(np.array([0.5, 1.5, 3.0]))
    np.testing.assert_allclose(m["normal_load_N_per_m"], [5e3, 1e4, 1e4])
    np.testing.assert_allclose(m["velocity_m_per_s"], [0.0, 0.25, 0.125])
    np.testing.assert_allclose(m["tangential_force_N_per_m"], [0.0, 50.0, 100.0])
    assert "slip_velocity_m_per_s" not in m
    assert s.peak_speed == 0.5 and s.t_end == 4.0 and s.peak_load == 1e4


def test_bare_half_plane_without_layer_and_string_inf_viscosity():
    doc = _doc()
    del doc["layer"]
    assert parse_scenario(_dump(doc)).problem.layer is None
    doc = _doc()
    doc["layer"]["normal_viscosity_Pa_s"] = "inf"
    assert parse_scenario(_dump(doc)).problem.layer.normal_viscosity_Pa_s == math.inf


@pytest.mark.parametrize("section,key,value,pattern", [
    ("cylinder", "radius_m", -1.0, r"cylinder\.radius_m = -1 m: .*\(0, inf\)"),
    ("cylinder", "poisson_ratio", 0.6, r"cylinder\.poisson_ratio = 0\.6: .*\(-1, 0\.5\]"),
    ("base", "youngs_modulus_Pa", "70e9", r"base\.youngs_modulus_Pa = '70e9' Pa: must be a number"),
    ("layer", "thickness_m", math.inf, r"layer\.thickness_m = inf m: must be finite"),
    ("layer", "normal_modulus_Pa", math.inf, r"layer\.normal_modulus_Pa = inf Pa"),
    ("layer", "shear_viscosity_Pa_s", -math.inf, r"layer\.shear_viscosity_Pa_s = -inf Pa s"),
    ("layer", "normal_viscosity_Pa_s", "infinite", r"layer\.normal_viscosity_Pa_s = 'infinite'"),
    ("friction", "coefficient", math.nan, r"friction\.coefficient = nan"),
    ("friction", "coefficient", True, r"friction\.coefficient = True"),
    ("numerics", "cells_per_contact", 7, r"numerics\.cells_per_contact = 7: .*\[8, 65536\]"),
    ("numerics", "cells_per_contact", 64.0, r"numerics\.cells_per_contact = 64\.0: must be an integer"),
    ("numerics", "window_contact_widths", 1.0, r"numerics\.window_contact_widths = 1 contact widths: .*\[1\.2"),
    ("numerics", "cells_per_step", 0.0, r"numerics\.cells_per_step = 0 cells: .*\(0, 4\]"),
    ("numerics", "cells_per_step", 4.5, r"numerics\.cells_per_step = 4\.5 cells"),
    ("numerics", "dt_s", 0.0, r"numerics\.dt_s = 0 s: .*\(0, inf\)"),
    ("numerics", "dashpot_rule", "euler", r"numerics\.dashpot_rule = 'euler': must be one of"),
    ("numerics", "coupling", 1, r"numerics\.coupling = 1: must be one of"),
    ("numerics", "reference_length_m", math.inf, r"numerics\.reference_length_m = inf m: must be finite"),
    ("numerics", "tolerance", 1e-2, r"numerics\.tolerance = 0\.01: .*\(0, 0\.001\]"),
    ("numerics", "max_iterations", 0, r"numerics\.max_iterations = 0: .*\[1, "),
    ("numerics", "grid_margin_contact_widths", 0.5, r"numerics\.grid_margin_contact_widths = 0\.5"),
    ("output", "field_interval_s", -1.0, r"output\.field_interval_s = -1 s"),
    ("output", "chunk_steps", 0, r"output\.chunk_steps = 0: .*\[1, "),
    ("output", "checkpoint", "yes", r"output\.checkpoint = 'yes': must be true or false"),
    ("cylinder", "colour", "red", r"cylinder\.colour: unknown key; allowed in \[cylinder\]"),
])
def test_each_bad_key_is_named(section, key, value, pattern):
    doc = _doc()
    doc.setdefault(section, {})[key] = value
    problems = _problems(_dump(doc))
    assert len(problems) == 1, problems
    assert re.search(pattern, problems[0]), problems[0]


@pytest.mark.parametrize("lam, eta, tau", [(1e9, 5e-324, "0"), (5e-324, 1e7, "inf")])
def test_a_branch_whose_relaxation_time_under_or_overflows_is_a_problem(lam, eta, tau):
    """A [layer] with the shorthand keys on the general path (temperature_C): a modulus
    and a viscosity each valid whose ratio eta/lambda is 0 or inf in floating point is
    one named problem (hypothesis found it raising a bare ValueError)."""
    doc = _doc()
    doc["layer"].update(normal_modulus_Pa=lam, normal_viscosity_Pa_s=eta, temperature_C=20.0)
    problems = _problems(_dump(doc))
    hit = [p for p in problems if "relaxation time" in p]
    assert len(hit) == 1 and hit[0].startswith("layer.normal.viscosity_Pa_s / modulus_Pa = "), problems
    assert f"the relaxation time is {tau} s" in hit[0], hit[0]


def test_all_problems_are_collected():
    doc = _doc()
    doc["cylinder"]["radius_m"] = 0.0
    doc["cylinder"]["youngs_modulus_Pa"] = -1.0
    del doc["base"]["poisson_ratio"]
    doc["layer"]["thickness_m"] = math.nan
    doc["extra"] = {"a": 1}
    doc["top"] = 3
    doc["motion"]["slip_velocity_m_per_s"] = [0.0, 0.0, 0.0, 0.0]
    doc["numerics"] = {"tolerance": 1.0, "max_iterations": -3}
    problems = _problems(_dump(doc))
    expected = ["cylinder.radius_m", "cylinder.youngs_modulus_Pa",
                "base.poisson_ratio: missing", "layer.thickness_m = nan",
                "extra: unknown section", "top: unknown key", "exactly one of",
                "numerics.tolerance", "numerics.max_iterations"]
    for e in expected:
        assert any(e in p for p in problems), (e, problems)
    assert len(problems) == len(expected), problems


@pytest.mark.parametrize("edit,pattern", [
    (lambda m: m.update(time_s=[0.0, 1.0, 1.0, 2.0]), r"time_s\[2\] = 1 s: .*strictly increasing"),
    (lambda m: m.update(time_s=[0.5, 1.0, 2.0, 3.0]), r"time_s\[0\] = 0\.5 s: .*must be 0"),
    (lambda m: m.update(time_s=[0.0, 1.0, 2.0]), r"equal lengths; got time_s: 3, normal_load_N_per_m: 4"),
    (lambda m: m.update(normal_load_N_per_m=[0.0, 0.0, 0.0, 0.0]), r"zero at every time"),
    (lambda m: m.update(normal_load_N_per_m=[0.0, -1.0, 1.0, 1.0]), r"normal_load_N_per_m\[1\] = -1 N/m"),
    (lambda m: m.update(velocity_m_per_s=[0.0, math.inf, 1.0, 1.0]), r"velocity_m_per_s\[1\] = inf m/s: must be finite"),
    (lambda m: m.update(velocity_m_per_s=[0.0, "1", 1.0, 1.0]), r"velocity_m_per_s\[1\] = '1' m/s"),
    (lambda m: m.update(velocity_m_per_s=1.0), r"velocity_m_per_s = 1\.0: must be an array"),
    (lambda m: m.update(time_s=[0.0], normal_load_N_per_m=[1.0], velocity_m_per_s=[1.0],
                        tangential_force_N_per_m=[0.0]), r"time_s: has 1 entries; needs at least 2"),
    (lambda m: m.pop("tangential_force_N_per_m"), r"exactly one of .*neither is given"),
    (lambda m: m.pop("time_s"), r"motion\.time_s: missing"),
])
def test_motion_tables(edit, pattern):
    doc = _doc()
    edit(doc["motion"])
    problems = _problems(_dump(doc))
    assert any(re.search(pattern, p) for p in problems), problems


def test_zero_velocity_throughout_needs_dt():
    doc = _doc()
    doc["motion"]["velocity_m_per_s"] = [0.0, 0.0, 0.0, 0.0]
    (p,) = _problems(_dump(doc))
    assert "numerics.dt_s: required" in p
    doc["numerics"] = {"dt_s": 1e-3}
    assert parse_scenario(_dump(doc)).numerics.dt_s == 1e-3


def test_force_above_friction_limit_is_accepted_and_reported():
    doc = _doc()
    # mu w = 3000 N/m at full load; Q(0) = 1 > mu * 0 and Q = 4000 > 3000 at t = 4
    doc["motion"]["tangential_force_N_per_m"] = [1.0, 0.0, 100.0, -4000.0]
    s = parse_scenario(_dump(doc))
    (w,) = s.warnings
    assert "exceeds mu w" in w and "2 of 4 table times" in w and "first at t = 0 s" in w


def test_slip_velocity_control_and_file_loading(tmp_path):
    doc = _doc()
    del doc["motion"]["tangential_force_N_per_m"]
    doc["motion"]["slip_velocity_m_per_s"] = [0.0, 0.0, 1e-3, 1e-3]
    text = _dump(doc)
    f = tmp_path / "s.toml"
    f.write_text(text)
    for arg in (f, str(f)):
        s = load_scenario(arg)
        assert s.source == str(f) and s.text == text
        assert s.tangential_force_N_per_m is None
        np.testing.assert_array_equal(s.slip_velocity_m_per_s, [0, 0, 1e-3, 1e-3])
    with pytest.raises(ScenarioError, match="cannot read the scenario file"):
        load_scenario(tmp_path / "missing.toml")
    with pytest.raises(ScenarioError, match="not valid TOML"):
        load_scenario("[cylinder\nradius_m = 1")


def test_overrides_validate_and_round_trip():
    s = parse_scenario(BASE)
    r = s.with_overrides(cells_per_contact=16, chunk_steps=7, dt_s=1e-4)
    assert (r.numerics.cells_per_contact, r.output.chunk_steps, r.numerics.dt_s) == (16, 7, 1e-4)
    assert s.numerics.cells_per_contact == 64  # the original is unchanged
    back = parse_scenario(r.text)
    assert back.numerics == r.numerics and back.output == r.output
    assert back.problem == r.problem
    for k in ("time_s", "normal_load_N_per_m", "velocity_m_per_s", "tangential_force_N_per_m"):
        np.testing.assert_array_equal(getattr(back, k), getattr(r, k))
    with pytest.raises(ScenarioError, match=r"numerics\.cells_per_contact = 2"):
        s.with_overrides(cells_per_contact=2)
    with pytest.raises(ScenarioError, match="unknown setting 'speed'"):
        s.with_overrides(speed=3)


def test_bundled_scenarios_load():
    files = sorted((ROOT / "scenarios").glob("*.toml"))
    assert files
    for f in files:
        s = load_scenario(f)
        assert s.warnings == (), (f, s.warnings)


# --- property-based: malformed and extreme scenarios ------------------------------

_WEIRD = st.one_of(
    st.floats(allow_nan=True, allow_infinity=True),
    st.sampled_from([0.0, -0.0, 1e-300, 1e300, -1e300, 5e-324, 1.7e308, 0.5, 8, 65537]),
    st.integers(min_value=-(2**70), max_value=2**70),
    st.text(max_size=5),
    st.sampled_from(["inf", "+inf", "-inf", "nan", "1.0", "trapezoidal", "coupled"]),
    st.booleans(),
    st.lists(st.floats(allow_nan=True, allow_infinity=True), max_size=5),
    st.dictionaries(st.sampled_from(["a", "b"]), st.integers(), max_size=2),
)

# every line starts with the key path it is about: section[.table][.key[index]] or [section]
_LINE = re.compile(r"^\[?(cylinder|base|layer|friction|motion|numerics|output|extra|<string>)"
                   r"(\.[A-Za-z_][A-Za-z_0-9]*)?(\.[A-Za-z_][A-Za-z_0-9]*(\[\d+\])?)?\]?[ :]")


@st.composite
def _mutated(draw):
    doc = _doc()
    if draw(st.booleans()):
        doc["numerics"] = {}
        doc["output"] = {}
    for _ in range(draw(st.integers(1, 6))):
        sec = draw(st.sampled_from(sorted(doc) + ["extra"]))
        action = draw(st.sampled_from(["delete", "set", "add", "drop_section", "table"]))
        table = doc.setdefault(sec, {})
        if not isinstance(table, dict):
            continue
        keys = sorted(table)
        if action == "drop_section":
            doc.pop(sec)
        elif action == "delete" and keys:
            table.pop(draw(st.sampled_from(keys)))
        elif action == "set" and keys:
            table[draw(st.sampled_from(keys))] = draw(_WEIRD)
        elif action == "table" and sec == "motion" and keys:
            k = draw(st.sampled_from(keys))
            n = draw(st.integers(0, 6))
            table[k] = draw(st.lists(_WEIRD.filter(lambda v: not isinstance(v, (list, dict))),
                                     min_size=n, max_size=n))
        else:
            from transient.scenario import _SECTIONS
            names = list(_SECTIONS.get(sec, ())) + ["unknown_key"]
            table[draw(st.sampled_from(names))] = draw(_WEIRD)
    return doc


@settings(max_examples=1000, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(_mutated())
def test_property_loads_or_raises_scenario_error(doc):
    text = _dump(doc)
    try:
        tomllib.loads(text)
    except tomllib.TOMLDecodeError:
        return  # the writer above cannot express this document (e.g. odd text keys)
    try:
        s = parse_scenario(text)
    except ScenarioError as exc:
        assert exc.problems
        for line in exc.problems:
            assert "\n" not in line and _LINE.match(line), line
        return
    # loaded: everything must be finite and consistent
    for k in ("time_s", "normal_load_N_per_m", "velocity_m_per_s"):
        a = getattr(s, k)
        assert np.all(np.isfinite(a)) and len(a) == len(s.time_s) >= 2
    assert np.all(np.diff(s.time_s) > 0) and s.time_s[0] == 0
    assert (s.tangential_force_N_per_m is None) != (s.slip_velocity_m_per_s is None)
    assert math.isfinite(s.travel_m) and s.peak_load > 0


def test_docs_list_every_key():
    from transient.scenario import _SECTIONS
    doc = (ROOT / "docs" / "formats.md").read_text()
    for sec, keys in _SECTIONS.items():
        for k in keys:
            assert re.search(rf"`\[{sec}\][^`]*\b{k}\b", doc) or f"`{k}`" in doc, (sec, k)


_FRAGMENTS = st.sampled_from(
    ["[cylinder]", "[motion]", "[[base]]", "radius_m = ", "time_s = [", "]", ",", "=",
     "inf", "nan", "-1", "1e999", '"x"', "true", "{", "}", "\n", " ", "[layer]",
     "a.b = 1", "# c", "0x10", "1979-05-27", "'''", "[" * 3000])


@settings(max_examples=300, deadline=None)
@given(st.one_of(st.text(max_size=200), st.lists(_FRAGMENTS, max_size=40).map("".join)))
def test_property_arbitrary_text_raises_only_scenario_error(text):
    with pytest.raises(ScenarioError) as info:
        parse_scenario(text)
    assert info.value.problems and all("\n" not in p for p in info.value.problems)


def test_deep_nesting_and_long_values_give_short_messages():
    with pytest.raises(ScenarioError, match="nested too deeply"):
        parse_scenario("x = " + "[" * 100000)
    doc = _doc()
    doc["cylinder"]["radius_m"] = "r" * 10000
    doc["motion"]["velocity_m_per_s"] = "v" * 10000
    problems = _problems(_dump(doc))
    assert len(problems) == 2 and all(len(p) < 200 for p in problems), problems
