"""Scenario files: a transient run's whole input, in TOML with units in the key names.

A scenario holds the physical problem (sections ``cylinder``, ``base``, ``layer``,
``friction``: mapped onto `steady.params.Elastic`, `Layer`, `Problem`, which own the
physical validation), the controls as piecewise-linear tables in time (``motion``),
and the numerical and output settings (``numerics``, ``output``, optional, with
defaults). docs/formats.md lists every key with its unit, range and default.

Validation is complete before any computation: every problem in the file is
collected and one `ScenarioError` (a `ValueError`) lists them, one line each, every
line naming the key path (``layer.thickness_m``), the value, the unit and the
allowed range. This module is numpy-only (no JAX): loading a scenario is cheap.

Frame and units: SI throughout; times from the start of the run (t = 0); the
cylinder centre starts at X_c(0) = 0 in the fixed (base) frame and moves with
V(t) = dX_c/dt, positive in +X (docs/model.md section 2).
"""

from __future__ import annotations

import dataclasses
import math
import os
import tomllib
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from steady.params import Elastic, Layer, Problem, Prony, Shift, ViscoLayer, check_number

__all__ = [
    "Scenario",
    "Numerics",
    "Output",
    "ScenarioError",
    "load_scenario",
    "parse_scenario",
]

_MAX_PROBLEMS_PER_TABLE = 5  # element problems reported per motion table


class ScenarioError(ValueError):
    """Invalid scenario. ``problems``: the list of one-line messages (str joins them)."""

    def __init__(self, problems: list[str]):
        self.problems = list(problems)
        super().__init__("\n".join(self.problems))


class _NotANumber:
    """Wraps a non-numeric TOML value (a string) so that `check_number` rejects it.

    `float("1.5")` would succeed; a scenario's numbers must be TOML numbers.
    `float()` of this object raises TypeError; its repr is the original value's.
    """

    def __init__(self, value):
        self.value = value

    def __repr__(self):
        return _short(self.value)


def _short(value, limit: int = 40) -> str:
    """repr(value), cut to ``limit`` characters: messages stay one short line."""
    r = repr(value)
    return r if len(r) <= limit else r[: limit - 3] + "..."


def _as_number(value, *, inf_string_ok: bool = False):
    """Prepare a raw TOML value for `check_number`.

    Strings are wrapped so they fail (except "inf"/"+inf" where ``inf_string_ok``);
    integers too large for a float become inf (then rejected as non-finite).
    """
    if isinstance(value, str):
        if inf_string_ok and value.strip().lower() in ("inf", "+inf"):
            return math.inf
        return _NotANumber(value)
    if isinstance(value, (list, dict)):
        return _NotANumber(value)
    if isinstance(value, int) and not isinstance(value, bool):
        try:
            float(value)
        except OverflowError:
            return math.inf if value > 0 else -math.inf
    return value


def _int(path: str, value, low: int, high: int, problems: list[str]) -> int | None:
    """A TOML integer in [low, high], or None with a problem recorded."""
    rng = f"[{low}, {high}]"
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, (int, np.integer)):
        problems.append(f"{path} = {_short(value)}: must be an integer in {rng}")
        return None
    if not low <= value <= high:
        problems.append(f"{path} = {value}: outside the allowed range {rng}")
        return None
    return int(value)


def _num(path: str, value, unit: str, problems: list[str], **rng) -> float | None:
    """`check_number` that records its message instead of raising."""
    try:
        return check_number(path, _as_number(value), unit, **rng)
    except ValueError as exc:
        problems.append(str(exc))
        return None


def _choice(path: str, value, allowed: tuple[str, ...], problems: list[str]) -> str | None:
    if not isinstance(value, str) or value not in allowed:
        problems.append(f"{path} = {_short(value)}: must be one of "
                        f"{', '.join(map(repr, allowed))}")
        return None
    return value


@dataclass(frozen=True)
class Numerics:
    """Numerical settings of a transient run (section ``[numerics]``).

    cells_per_contact: int in [8, 65536], default 64: grid cells per estimated
        contact width 2a.
    window_contact_widths: float in [1.2, 1000], default 1.5: length of the active
        window (cells that take part in a step), in estimated contact widths.
    cells_per_step: float in (0, 4], default 0.5: cylinder travel per step at the
        peak speed, in cells.
    dt_s: float > 0 [s] or None: the time step; overrides ``cells_per_step``;
        required when the velocity is zero throughout.
    dashpot_rule: how the layer's branches are integrated over a step
        (`transient.core.layer`): "exponential" (default: each branch's exact update for a
        strain linear over the step; second order and non-oscillating for every
        tau/dt) | "trapezoidal" (second order; rings when tau << dt) |
        "backward_euler" (first order). All apply to every branch; the parallel
        dashpot is always the exponential update's tau -> 0 limit.
    coupling: "decoupled" (default, the paper's: shear does not act on the
        pressure) | "coupled".
    reference_length_m: float > 0 [m] or None: the log kernel's reference length
        (docs/model.md section 4, 2D caveat); None lets the simulator choose.
    tolerance: float in (0, 1e-3], default 1e-10: relative tolerance of the
        per-step contact and stick/slip solves.
    max_iterations: int in [1, 10^7], default 500: iterations per solve.
    grid_margin_contact_widths: float in [1, 1000], default 3.0: the grid extends
        this many estimated contact widths beyond the travel on each side.
    """

    cells_per_contact: int = 64
    window_contact_widths: float = 1.5
    cells_per_step: float = 0.5
    dt_s: float | None = None
    dashpot_rule: str = "exponential"
    coupling: str = "decoupled"
    reference_length_m: float | None = None
    tolerance: float = 1e-10
    max_iterations: int = 500
    grid_margin_contact_widths: float = 3.0

    def __post_init__(self):
        problems = self._check()
        if problems:
            raise ScenarioError(problems)

    def _check(self) -> list[str]:
        p: list[str] = []
        s = "numerics."
        vals = dict(
            cells_per_contact=_int(s + "cells_per_contact", self.cells_per_contact,
                                   8, 65536, p),
            window_contact_widths=_num(s + "window_contact_widths",
                                       self.window_contact_widths, "contact widths",
                                       p, low=1.2, high=1000.0),
            cells_per_step=_num(s + "cells_per_step", self.cells_per_step, "cells", p,
                                low=0.0, low_open=True, high=4.0),
            dashpot_rule=_choice(s + "dashpot_rule", self.dashpot_rule,
                                 ("exponential", "trapezoidal", "backward_euler"), p),
            coupling=_choice(s + "coupling", self.coupling, ("decoupled", "coupled"), p),
            tolerance=_num(s + "tolerance", self.tolerance, "", p,
                           low=0.0, low_open=True, high=1e-3),
            max_iterations=_int(s + "max_iterations", self.max_iterations, 1, 10**7, p),
            grid_margin_contact_widths=_num(s + "grid_margin_contact_widths",
                                            self.grid_margin_contact_widths,
                                            "contact widths", p, low=1.0, high=1000.0),
        )
        if self.dt_s is not None:
            vals["dt_s"] = _num(s + "dt_s", self.dt_s, "s", p, low=0.0, low_open=True)
        if self.reference_length_m is not None:
            vals["reference_length_m"] = _num(s + "reference_length_m",
                                              self.reference_length_m, "m", p,
                                              low=0.0, low_open=True)
        if not p:  # normalise ints given as floats etc. only when all are valid
            for k, v in vals.items():
                object.__setattr__(self, k, v)
        return p


@dataclass(frozen=True)
class Output:
    """Output settings of a transient run (section ``[output]``).

    field_interval_s: float > 0 [s]: time between field snapshots (pressure,
        shear, dashpots, stick mask on the grid); the loader's default is
        t_end/100 (about 100 snapshots over the run).
    chunk_steps: int in [1, 10^7], default 500: steps per jitted chunk; the run
        file is flushed after every chunk.
    checkpoint: bool, default True: write a resume checkpoint after every chunk.
    """

    field_interval_s: float
    chunk_steps: int = 500
    checkpoint: bool = True

    def __post_init__(self):
        p: list[str] = []
        fi = _num("output.field_interval_s", self.field_interval_s, "s", p,
                  low=0.0, low_open=True)
        cs = _int("output.chunk_steps", self.chunk_steps, 1, 10**7, p)
        if not isinstance(self.checkpoint, bool):
            p.append(f"output.checkpoint = {_short(self.checkpoint)}: must be true or false")
        if p:
            raise ScenarioError(p)
        object.__setattr__(self, "field_interval_s", fi)
        object.__setattr__(self, "chunk_steps", cs)


# Sections and keys: key -> (unit, required). The physical ranges live in
# steady.params; the motion tables and numerics/output are checked here.
_PHYSICAL = {
    "cylinder": ("radius_m", "youngs_modulus_Pa", "poisson_ratio"),
    "base": ("youngs_modulus_Pa", "poisson_ratio"),
    "layer": ("thickness_m", "normal_modulus_Pa", "normal_viscosity_Pa_s",
              "shear_modulus_Pa", "shear_viscosity_Pa_s"),
    "friction": ("coefficient",),
}
_MOTION_REQUIRED = ("time_s", "normal_load_N_per_m", "velocity_m_per_s")
_MOTION_TANGENTIAL = ("tangential_force_N_per_m", "slip_velocity_m_per_s")
_NUMERICS_KEYS = tuple(f.name for f in dataclasses.fields(Numerics))
_OUTPUT_KEYS = tuple(f.name for f in dataclasses.fields(Output))
# the general law (issue 9): [layer.normal], [layer.shear] Prony tables (each replaces
# that direction's two shorthand keys), [layer.shift] and the layer's temperature
_LAYER_TABLES = ("normal", "shear", "shift")
_PRONY_KEYS = ("equilibrium_modulus_Pa", "moduli_Pa", "relaxation_times_s", "viscosity_Pa_s")
_SHIFT_KEYS = ("model", "reference_temperature_C", "C1", "C2", "activation_energy_J_per_mol")
_SHORTHAND = {d: (f"{d}_modulus_Pa", f"{d}_viscosity_Pa_s") for d in ("normal", "shear")}
_SECTIONS = {**{k: v for k, v in _PHYSICAL.items()},
             "layer": _PHYSICAL["layer"] + ("temperature_C",) + _LAYER_TABLES,
             "motion": _MOTION_REQUIRED + _MOTION_TANGENTIAL,
             "numerics": _NUMERICS_KEYS, "output": _OUTPUT_KEYS}
_OPTIONAL_SECTIONS = ("layer", "numerics", "output")
_VISCOSITIES = ("normal_viscosity_Pa_s", "shear_viscosity_Pa_s")

# Known-valid stand-ins: a physical key is validated by building its params
# object with this key's value and valid stand-ins for the others, so that every
# bad key is reported (params raises on the first) and the ranges stay in params.
_GOOD = dict(radius_m=1.0, youngs_modulus_Pa=1.0, poisson_ratio=0.0,
             thickness_m=1.0, normal_modulus_Pa=1.0, normal_viscosity_Pa_s=1.0,
             shear_modulus_Pa=1.0, shear_viscosity_Pa_s=1.0, coefficient=0.0)


def _build(section: str, values: dict):
    """The params object of a physical section (values already prepared)."""
    if section in ("cylinder", "base"):
        return Elastic(values["youngs_modulus_Pa"], values["poisson_ratio"], name=section)
    if section == "layer":
        return Layer(**values)
    if section == "friction":
        return Problem(1.0, _build("base", dict(youngs_modulus_Pa=1.0, poisson_ratio=0.0)),
                       _build("base", dict(youngs_modulus_Pa=1.0, poisson_ratio=0.0)),
                       None, values["coefficient"])
    raise AssertionError(section)


def _physical(section: str, table: dict, problems: list[str]) -> dict | None:
    """Validate one physical section key by key; return prepared values or None."""
    keys = _PHYSICAL[section]
    vals, ok = {}, True
    for key in keys:
        if key not in table:
            problems.append(f"{section}.{key}: missing (required key of [{section}])")
            ok = False
            continue
        v = _as_number(table[key], inf_string_ok=(key in _VISCOSITIES))
        if section == "cylinder" and key == "radius_m":
            if _num("cylinder.radius_m", v, "m", problems, low=0.0, low_open=True) is None:
                ok = False
            vals[key] = v
            continue
        probe = {k: _GOOD[k] for k in keys if k != "radius_m"}
        probe[key] = v
        try:
            _build(section, probe)
        except ValueError as exc:
            problems.append(str(exc))
            ok = False
        vals[key] = v
    return vals if ok else None


def _prony(direction: str, table, problems: list[str]) -> Prony | None:
    """A [layer.normal] / [layer.shear] table as a `steady.params.Prony`, every key
    checked (lists element by element; equal lengths); None with problems recorded."""
    path = f"layer.{direction}"
    if not isinstance(table, dict):
        problems.append(f"{path} = {_short(table)}: must be a table ([{path}])")
        return None
    n0 = len(problems)
    for key in table:
        if key not in _PRONY_KEYS:
            problems.append(f"{path}.{key[:40]}: unknown key; allowed in [{path}]: "
                            f"{', '.join(_PRONY_KEYS)}")
    e_inf = _num(f"{path}.equilibrium_modulus_Pa", table.get("equilibrium_modulus_Pa", 0.0),
                 "Pa", problems, low=0.0)
    visc = _num(f"{path}.viscosity_Pa_s", table.get("viscosity_Pa_s", 0.0), "Pa s", problems,
                low=0.0)
    lists = {}
    for key, unit in (("moduli_Pa", "Pa"), ("relaxation_times_s", "s")):
        v = table.get(key, [])
        if not isinstance(v, list):
            problems.append(f"{path}.{key} = {_short(v)}: must be an array of numbers > 0 "
                            f"[{unit}] (may be empty)")
            continue
        bad: list[str] = []
        lists[key] = [_num(f"{path}.{key}[{i}]", x, unit, bad, low=0.0, low_open=True)
                      for i, x in enumerate(v)]
        problems.extend(bad[:_MAX_PROBLEMS_PER_TABLE])
        if len(bad) > _MAX_PROBLEMS_PER_TABLE:
            problems.append(f"{path}.{key}: {len(bad) - _MAX_PROBLEMS_PER_TABLE} more bad entries")
    if len(lists) == 2 and len(lists["moduli_Pa"]) != len(lists["relaxation_times_s"]):
        problems.append(f"{path}.moduli_Pa has {len(lists['moduli_Pa'])} entries and "
                        f"{path}.relaxation_times_s {len(lists['relaxation_times_s'])}: "
                        "one relaxation time [s] per modulus [Pa] (equal lengths)")
    if len(problems) > n0:
        return None
    try:
        return Prony(e_inf, tuple(lists["moduli_Pa"]), tuple(lists["relaxation_times_s"]), visc,
                     name=path)
    except ValueError as exc:
        problems.append(str(exc))
        return None


def _shift_table(table, problems: list[str]) -> Shift | None:
    """[layer.shift] as a `steady.params.Shift`; None with problems recorded."""
    if not isinstance(table, dict):
        problems.append(f"layer.shift = {_short(table)}: must be a table ([layer.shift])")
        return None
    n0 = len(problems)
    for key in table:
        if key not in _SHIFT_KEYS:
            problems.append(f"layer.shift.{key[:40]}: unknown key; allowed in [layer.shift]: "
                            f"{', '.join(_SHIFT_KEYS)}")
    if "model" not in table:
        problems.append("layer.shift.model: missing; must be one of 'WLF', 'arrhenius'")
    else:
        _choice("layer.shift.model", table["model"], ("WLF", "arrhenius"), problems)
    units = dict(reference_temperature_C="degC", C1="", C2="K", activation_energy_J_per_mol="J/mol")
    vals = {}
    for key, unit in units.items():
        if key in table:
            vals[key] = _num(f"layer.shift.{key}", table[key], unit, problems)
    if "reference_temperature_C" not in table:
        problems.append("layer.shift.reference_temperature_C: missing (required key of "
                        "[layer.shift], degC)")
    if len(problems) > n0:
        return None
    try:
        return Shift(table["model"], **vals)
    except ValueError as exc:
        problems.append(str(exc))
        return None


def _layer(table: dict, problems: list[str]):
    """[layer]: the paper's `Layer` when both directions use the shorthand keys and
    there is no shift (today's files, unchanged); else a `ViscoLayer` (a shorthand
    direction becomes one Maxwell branch, `Prony.maxwell`). None with problems."""
    n0 = len(problems)
    general = any(k in table for k in _LAYER_TABLES + ("temperature_C",))
    if not general:
        vals = _physical("layer", table, problems)
        return None if vals is None else _build("layer", vals)
    h = None
    if "thickness_m" not in table:
        problems.append("layer.thickness_m: missing (required key of [layer])")
    else:
        h = _num("layer.thickness_m", table["thickness_m"], "m", problems, low=0.0, low_open=True)
    laws = {}
    for d in ("normal", "shear"):
        short = [k for k in _SHORTHAND[d] if k in table]
        if d in table and short:
            problems.append(f"layer.{d}: give either [layer.{d}] or layer.{short[0]} (the "
                            "one-branch shorthand), not both")
            _prony(d, table[d], problems)
        elif d in table:
            laws[d] = _prony(d, table[d], problems)
        elif len(short) == 2:
            lam = _num(f"layer.{short[0]}", table[short[0]], "Pa", problems, low=0.0, low_open=True)
            eta = _num(f"layer.{short[1]}", _as_number(table[short[1]], inf_string_ok=True),
                       "Pa s", problems, low=0.0, low_open=True, allow_inf=True)
            if lam is not None and eta is not None:
                try:
                    laws[d] = Prony.maxwell(lam, eta, name=f"layer.{d}")
                except ValueError as exc:   # a ratio that under- or overflows (hypothesis)
                    problems.append(str(exc))
        else:
            problems.append(f"layer.{d}: missing; give a [layer.{d}] table (equilibrium_modulus_Pa, "
                            f"moduli_Pa, relaxation_times_s, viscosity_Pa_s) or both "
                            f"layer.{_SHORTHAND[d][0]} [Pa] and layer.{_SHORTHAND[d][1]} [Pa s]")
    shift = _shift_table(table["shift"], problems) if "shift" in table else None
    T = None
    if "temperature_C" in table:
        T = _num("layer.temperature_C", table["temperature_C"], "degC", problems,
                 low=-273.15, low_open=True)
    if "shift" in table and "temperature_C" not in table:
        problems.append("layer.temperature_C: missing; required with [layer.shift] (the "
                        "layer's temperature in degC, > -273.15)")
    if "temperature_C" in table and "shift" not in table:
        problems.append(f"layer.temperature_C = {_short(table['temperature_C'])} degC: has no "
                        "effect without a [layer.shift] table (model = \"WLF\" or \"arrhenius\")")
    if len(problems) > n0 or any(v is None for v in laws.values()):
        return None
    try:
        return ViscoLayer(h, laws["normal"], laws["shear"], shift, T)
    except ValueError as exc:
        problems.append(str(exc))
        return None


def _table(path: str, value, unit: str, problems: list[str], **rng) -> np.ndarray | None:
    """A motion table: a TOML array of >= 2 numbers, each checked with ``rng``."""
    if not isinstance(value, list):
        problems.append(f"{path} = {_short(value)}: must be an array of at least 2 "
                        f"numbers [{unit}]")
        return None
    if len(value) < 2:
        problems.append(f"{path}: has {len(value)} entries; needs at least 2 "
                        f"(piecewise linear in time) [{unit}]")
        return None
    bad: list[str] = []
    out = []
    for i, v in enumerate(value):
        x = _num(f"{path}[{i}]", v, unit, bad, **rng)
        out.append(x)
    if bad:
        problems.extend(bad[:_MAX_PROBLEMS_PER_TABLE])
        if len(bad) > _MAX_PROBLEMS_PER_TABLE:
            problems.append(f"{path}: {len(bad) - _MAX_PROBLEMS_PER_TABLE} more bad entries")
        return None
    return np.array(out, dtype=np.float64)


def _motion(table: dict, problems: list[str]) -> dict | None:
    """Validate [motion]; return the arrays (keyed as in the file) or None."""
    n0 = len(problems)
    for key in _MOTION_REQUIRED:
        if key not in table:
            problems.append(f"motion.{key}: missing (required key of [motion])")
    given = [k for k in _MOTION_TANGENTIAL if k in table]
    if len(given) != 1:
        what = "both are given" if given else "neither is given"
        problems.append("motion: exactly one of tangential_force_N_per_m [N/m] or "
                        f"slip_velocity_m_per_s [m/s] is required; {what}")
    spec = dict(
        time_s=("s", dict(low=0.0)),
        normal_load_N_per_m=("N/m", dict(low=0.0)),
        velocity_m_per_s=("m/s", {}),
        tangential_force_N_per_m=("N/m", {}),
        slip_velocity_m_per_s=("m/s", {}),
    )
    lengths = {k: len(v) for k, v in table.items() if k in spec and isinstance(v, list)}
    if len(set(lengths.values())) > 1:
        problems.append("motion: tables must have equal lengths; got "
                        + ", ".join(f"{k}: {v}" for k, v in lengths.items()))
    arrays = {}
    for key, (unit, rng) in spec.items():
        if key in table:
            a = _table(f"motion.{key}", table[key], unit, problems, **rng)
            if a is not None:
                arrays[key] = a
    if len(problems) > n0:
        return None
    t = arrays["time_s"]
    if t[0] != 0.0:
        problems.append(f"motion.time_s[0] = {t[0]:g} s: the run starts at t = 0 s; "
                        "the first time must be 0")
    steps = np.diff(t)
    if np.any(steps <= 0):
        i = int(np.argmax(steps <= 0)) + 1
        problems.append(f"motion.time_s[{i}] = {t[i]:g} s: times must be strictly "
                        f"increasing (previous entry {t[i - 1]:g} s)")
    if np.all(arrays["normal_load_N_per_m"] == 0.0):
        problems.append("motion.normal_load_N_per_m: zero at every time; the load "
                        "must be > 0 N/m somewhere")
    return None if len(problems) > n0 else arrays


@dataclass(frozen=True, eq=False)
class Scenario:
    """A validated transient scenario (build it with `load_scenario`).

    problem: `steady.params.Problem` (its steady load and velocity are None: the
        tables carry them).
    time_s: (n,) strictly increasing from 0 [s]; normal_load_N_per_m: (n,) >= 0
        [N/m]; velocity_m_per_s: (n,) [m/s], V = dX_c/dt in the fixed frame;
        exactly one of tangential_force_N_per_m (n,) [N/m] (Q = integral of tau
        dX, the force the cylinder exerts on the base: positive in +X) or
        slip_velocity_m_per_s (n,) [m/s] (V - omega R) is not None. Values are
        linear in time between the entries. Arrays are read-only.
    numerics: `Numerics`; output: `Output`; text: the TOML source verbatim
    (regenerated by `with_overrides`); source: the path or "<string>"; warnings:
    the accepted-but-reported findings, one line each.
    """

    problem: Problem
    time_s: np.ndarray
    normal_load_N_per_m: np.ndarray
    velocity_m_per_s: np.ndarray
    tangential_force_N_per_m: np.ndarray | None
    slip_velocity_m_per_s: np.ndarray | None
    numerics: Numerics
    output: Output
    text: str
    source: str = "<string>"
    warnings: tuple[str, ...] = field(default=())

    @property
    def t_end(self) -> float:
        """End time of the run [s] (the last table entry)."""
        return float(self.time_s[-1])

    @property
    def peak_speed(self) -> float:
        """max |V(t)| [m/s] (attained at a table entry: V is piecewise linear)."""
        return float(np.max(np.abs(self.velocity_m_per_s)))

    @property
    def peak_load(self) -> float:
        """max w(t) [N/m]."""
        return float(np.max(self.normal_load_N_per_m))

    @property
    def travel_m(self) -> float:
        """X_c(t_end) - X_c(0) = int_0^t_end V dt [m] (exact: trapezoid per segment)."""
        return float(self.position_at(self.t_end))

    def position_at(self, t) -> np.ndarray:
        """Cylinder centre X_c(t) [m], fixed frame, X_c(0) = 0; exact for piecewise-linear V.

        t: scalar or array [s], clamped to [0, t_end]. Returns an array of t's shape.
        """
        t = np.clip(np.asarray(t, dtype=np.float64), 0.0, self.t_end)
        T, V = self.time_s, self.velocity_m_per_s
        X = np.concatenate([[0.0], np.cumsum(0.5 * (V[1:] + V[:-1]) * np.diff(T))])
        i = np.clip(np.searchsorted(T, t, side="right") - 1, 0, len(T) - 2)
        tau = t - T[i]
        slope = (V[i + 1] - V[i]) / (T[i + 1] - T[i])
        return X[i] + V[i] * tau + 0.5 * slope * tau**2

    @property
    def position_range_m(self) -> tuple[float, float]:
        """(min, max) of X_c(t) over the run [m]: at table entries or where V crosses 0."""
        T, V = self.time_s, self.velocity_m_per_s
        cand = [T]
        s = V[:-1] * V[1:] < 0
        if np.any(s):
            cand.append(T[:-1][s] - V[:-1][s] * (T[1:][s] - T[:-1][s]) / (V[1:][s] - V[:-1][s]))
        X = self.position_at(np.concatenate(cand))
        return float(X.min()), float(X.max())

    def motion_at(self, t) -> dict[str, np.ndarray]:
        """The controls at time(s) t [s] (np.interp: linear, clamped outside [0, t_end]).

        Keys: normal_load_N_per_m, velocity_m_per_s and the one tangential key given.
        """
        out = dict(
            normal_load_N_per_m=np.interp(t, self.time_s, self.normal_load_N_per_m),
            velocity_m_per_s=np.interp(t, self.time_s, self.velocity_m_per_s),
        )
        for key in _MOTION_TANGENTIAL:
            a = getattr(self, key)
            if a is not None:
                out[key] = np.interp(t, self.time_s, a)
        return out

    def with_overrides(self, **changes) -> "Scenario":
        """A copy with some ``numerics`` or ``output`` fields replaced (validated).

        E.g. ``s.with_overrides(cells_per_contact=16, chunk_steps=50)``. The copy's
        ``text`` is regenerated (`to_toml`) so that it describes the copy.
        """
        num_kw = {k: v for k, v in changes.items() if k in _NUMERICS_KEYS}
        out_kw = {k: v for k, v in changes.items() if k in _OUTPUT_KEYS}
        unknown = sorted(set(changes) - set(num_kw) - set(out_kw))
        if unknown:
            raise ScenarioError([f"with_overrides: unknown setting {k!r}; allowed: "
                                 f"{', '.join(_NUMERICS_KEYS + _OUTPUT_KEYS)}"
                                 for k in unknown])
        numerics = dataclasses.replace(self.numerics, **num_kw)
        output = dataclasses.replace(self.output, **out_kw)
        _check_cross(self.velocity_m_per_s, numerics)
        new = dataclasses.replace(self, numerics=numerics, output=output)
        text = f"# {self.source} with overrides {changes!r}\n" + new.to_toml()
        return dataclasses.replace(new, text=text)

    def to_toml(self) -> str:
        """The scenario as canonical TOML (every key, defaults written out).

        ``parse_scenario(s.to_toml())`` gives a scenario with the same values.
        """
        pr = self.problem
        lines = []

        def sec(name, items):
            lines.append(f"[{name}]")
            for k, v in items:
                if v is not None:
                    lines.append(f"{k} = {_toml_value(v)}")
            lines.append("")

        for name, body in (("cylinder", pr.cylinder), ("base", pr.base)):
            items = [("radius_m", pr.radius_m)] if name == "cylinder" else []
            sec(name, items + [("youngs_modulus_Pa", body.youngs_modulus_Pa),
                               ("poisson_ratio", body.poisson_ratio)])
        if isinstance(pr.layer, Layer):
            sec("layer", [(k, getattr(pr.layer, k)) for k in _PHYSICAL["layer"]])
        elif pr.layer is not None:
            lay = pr.layer
            sec("layer", [("thickness_m", lay.thickness_m), ("temperature_C", lay.temperature_C)])
            for d in ("normal", "shear"):
                law = getattr(lay, d)
                sec(f"layer.{d}", [("equilibrium_modulus_Pa", law.equilibrium_modulus_Pa),
                                   ("moduli_Pa", np.asarray(law.moduli_Pa, float)),
                                   ("relaxation_times_s", np.asarray(law.relaxation_times_s, float)),
                                   ("viscosity_Pa_s", law.viscosity_Pa_s)])
            if lay.shift is not None:
                sec("layer.shift", [(k, getattr(lay.shift, k)) for k in _SHIFT_KEYS])
        sec("friction", [("coefficient", pr.friction_coefficient)])
        sec("motion", [(k, getattr(self, k)) for k in _MOTION_REQUIRED + _MOTION_TANGENTIAL])
        sec("numerics", [(k, getattr(self.numerics, k)) for k in _NUMERICS_KEYS])
        sec("output", [(k, getattr(self.output, k)) for k in _OUTPUT_KEYS])
        return "\n".join(lines)


def _toml_value(v) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, str):
        return f'"{v}"'
    if isinstance(v, int):
        return str(v)
    if isinstance(v, np.ndarray):
        return "[" + ", ".join(_toml_value(float(x)) for x in v) + "]"
    v = float(v)
    if math.isinf(v):
        return "inf" if v > 0 else "-inf"
    return repr(v)  # shortest repr round-trips exactly


def _check_cross(velocity: np.ndarray, numerics: Numerics) -> None:
    """Checks that involve more than one section; raise ScenarioError."""
    if numerics.dt_s is None and np.all(velocity == 0.0):
        raise ScenarioError(["numerics.dt_s: required (a time step > 0 s) when "
                             "motion.velocity_m_per_s is zero throughout"])


def parse_scenario(text: str, source: str = "<string>") -> Scenario:
    """Parse and validate a scenario from TOML text.

    Raises `ScenarioError` (a ValueError) listing every problem found, one line each.
    """
    try:
        doc = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ScenarioError([f"{source}: not valid TOML: {exc}"]) from None
    except RecursionError:
        raise ScenarioError([f"{source}: not valid TOML: nested too deeply"]) from None
    problems: list[str] = []
    for name, value in doc.items():
        if name not in _SECTIONS:
            kind = "section" if isinstance(value, dict) else "key"
            problems.append(f"{name[:40]}: unknown {kind}; allowed sections: "
                            f"{', '.join(_SECTIONS)}")
        elif not isinstance(value, dict):
            problems.append(f"{name} = {_short(value)}: must be a table (a [{name}] section)")
    tables = {n: v for n, v in doc.items() if n in _SECTIONS and isinstance(v, dict)}
    for name, keys in _SECTIONS.items():
        if name not in doc and name not in _OPTIONAL_SECTIONS:
            problems.append(f"[{name}]: missing section (required)")
        for key in tables.get(name, {}):
            if key not in keys:
                problems.append(f"{name}.{key[:40]}: unknown key; allowed in [{name}]: "
                                f"{', '.join(keys)}")

    phys = {n: _physical(n, tables[n], problems) for n in _PHYSICAL if n in tables and n != "layer"}
    if "layer" in tables:
        phys["layer"] = _layer(tables["layer"], problems)
    motion = _motion(tables["motion"], problems) if "motion" in tables else None

    num_t = {k: v for k, v in tables.get("numerics", {}).items() if k in _NUMERICS_KEYS}
    numerics = None
    try:
        numerics = Numerics(**num_t)
    except ScenarioError as exc:
        problems.extend(exc.problems)
    out_t = {k: v for k, v in tables.get("output", {}).items() if k in _OUTPUT_KEYS}
    if "field_interval_s" not in out_t:
        out_t["field_interval_s"] = (motion["time_s"][-1] / 100.0 if motion is not None
                                     else 1.0)
    output = None
    try:
        output = Output(**out_t)
    except ScenarioError as exc:
        problems.extend(exc.problems)
    if motion is not None and numerics is not None:
        try:
            _check_cross(motion["velocity_m_per_s"], numerics)
        except ScenarioError as exc:
            problems.extend(exc.problems)
    if problems or any(v is None for v in phys.values()):
        raise ScenarioError(problems)

    problem = Problem(
        phys["cylinder"]["radius_m"],
        _build("cylinder", {k: phys["cylinder"][k] for k in _PHYSICAL["base"]}),
        _build("base", phys["base"]),
        phys.get("layer"),
        phys["friction"]["coefficient"],
    )
    for a in motion.values():
        a.setflags(write=False)
    warnings = _warnings(problem, motion)
    return Scenario(
        problem=problem,
        time_s=motion["time_s"],
        normal_load_N_per_m=motion["normal_load_N_per_m"],
        velocity_m_per_s=motion["velocity_m_per_s"],
        tangential_force_N_per_m=motion.get("tangential_force_N_per_m"),
        slip_velocity_m_per_s=motion.get("slip_velocity_m_per_s"),
        numerics=numerics,
        output=output,
        text=text,
        source=source,
        warnings=tuple(warnings),
    )


def _warnings(problem: Problem, motion: dict) -> list[str]:
    """Accepted but reported: |Q| > mu w (full sliding) at some time.

    |Q(t)| - mu w(t) is convex on each segment (|linear| minus linear), so its
    maximum over the run is at a table entry: checking the entries is exact.
    """
    out = []
    Q = motion.get("tangential_force_N_per_m")
    if Q is not None:
        mu = problem.friction_coefficient
        w = motion["normal_load_N_per_m"]
        with np.errstate(over="ignore"):  # huge finite inputs: mu w = inf is still a valid bound
            over = np.abs(Q) > mu * w
        if np.any(over):
            i = int(np.argmax(over))
            t = motion["time_s"]
            out.append(
                f"motion.tangential_force_N_per_m: |Q| exceeds mu w (full sliding: the "
                f"cylinder slides or skids) at {int(over.sum())} of {len(Q)} table times, "
                f"first at t = {t[i]:g} s: |Q| = {abs(Q[i]):g} N/m > mu w = "
                f"{mu * w[i]:g} N/m")
    return out


def load_scenario(path_or_text: str | os.PathLike) -> Scenario:
    """Load and validate a scenario from a file path or from TOML text.

    A `pathlib.Path` (or os.PathLike) is a path; a str is TOML text when it has a
    newline or an "=" in it, else a path. Raises `ScenarioError` for an unreadable
    file or any invalid content (every problem listed).
    """
    if isinstance(path_or_text, str) and ("\n" in path_or_text or "=" in path_or_text):
        return parse_scenario(path_or_text)
    path = Path(path_or_text)
    try:
        text = path.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as exc:
        raise ScenarioError([f"{path}: cannot read the scenario file: {exc}"]) from None
    return parse_scenario(text, source=str(path))
