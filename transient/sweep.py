"""Sweeps: curves and maps over operating points and scenario keys (`viscoroll sweep`).

A sweep file (TOML, docs/sweep.md) names a base scenario (materials, numerics), a mode,
an operating point and axes; the product of the axes is swept:

    scenario = "base.toml"            # relative to the sweep file
    mode = "steady"                   # or "transient"
    [operating_point]                 # what is not swept; speed and load default to the
    speed_m_per_s = 1.0               #   scenario's last constant stretch; no tangential
    normal_load_N_per_m = 5000.0      #   control: free rolling (Q = 0)
    [axes]
    speed_m_per_s = [0.01, 0.1, 1.0]

Operating keys (`OPERATING_KEYS`): speed_m_per_s (signed, non-zero), normal_load_N_per_m
(> 0) and at most one tangential control: creepage (V - omega R)/V, tangential_force_ratio
Q/(mu w), tangential_force_N_per_m. Any scalar key of the scenario's physical sections by
its dotted name ("layer.thickness_m", "friction.coefficient", ...) is also an axis.

Modes. "steady": each point is `steady.operating.operating_point` (the paper's
moving-frame solution), run in parallel processes. "transient": each point runs the
convergence study's protocol (`transient.study.convergence_scenario`: virgin layer, load
ramp over ``ramp_widths`` contact widths, then ``widths`` more at the point's speed) and
reports its end state (the mean over the last steps, as `transient.check`) and the
rolled distance after which D, L, mu_R stay within 1% of steady (as
`transient.study.convergence`). The points of one batch share one grid of cells (the
largest window and travel of the batch, in cells) and one compiled program, and run
together in one diffrax solve with `jax.vmap` of the step inside it
(`transient.core.batched.run_batch_chunk`), each with its own cell and step
dt = cells_per_step dx R/|V|, those of its run alone (points that finish first idle).

Execution: a pool of ``processes`` worker processes, each on its own core (default:
steady, the cores; transient, 1: in this process); ``workers=N`` starts
a local Dask cluster, ``scheduler="tcp://HOST:PORT"`` submits to a running one; a task
is a batch of points, and the partition into tasks does not depend on where they run,
so the results are bitwise identical.

Output (`SWEEP_VARIABLES`): one netCDF-4-compatible HDF5 file (written with h5py
dimension scales, like the run files; `xarray.open_dataset(path, engine="h5netcdf")`
opens it), one dimension per axis named by its key, every variable with ``units``,
``long_name`` and ``description``, ``status`` (0 pending, 1 ok, 2 failed) and ``message``
per point (a failure's, or an ok point's model-validity warnings: `point_warnings`). The file is rewritten under a temporary name and renamed after every
finished task: a killed sweep leaves a valid file that has every point finished before
the last task in flight; ``resume=True`` skips the finished (ok or failed) points.
"""

from __future__ import annotations

import hashlib
import json
import math
import os
import signal
import sys
import threading
import time as _time
import tomllib
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from steady.params import check_number

from .scenario import Scenario, ScenarioError, load_scenario, parse_scenario

__all__ = [
    "SweepSpec",
    "SweepResult",
    "OPERATING_KEYS",
    "SWEEP_VARIABLES",
    "load_sweep",
    "parse_sweep",
    "with_dotted",
    "run_sweep",
    "read_sweep",
    "point_warnings",
    "warning_kinds",
]

MODES = ("steady", "transient")
TANGENTIAL_KEYS = ("creepage", "tangential_force_ratio", "tangential_force_N_per_m")
# operating key: (unit, long name)
OPERATING_KEYS = {
    "speed_m_per_s": ("m/s", "rolling speed V = dX_c/dt (signed; V < 0 is mirrored)"),
    "normal_load_N_per_m": ("N/m", "normal load w per unit length"),
    "creepage": ("1", "creepage (V - omega R)/V"),
    "tangential_force_ratio": ("1", "tangential force ratio Q/(mu w)"),
    "tangential_force_N_per_m": ("N/m", "tangential force Q the cylinder exerts on the base, +X"),
}
_TRANSIENT_OPTIONS = {"widths": (15.0, "contact widths", 1e4), "ramp_widths": (0.5, "contact widths", 100.0),
                      "batch_size": (16, "points", 4096)}
_TOP_KEYS = ("scenario", "mode", "operating_point", "axes", "transient", "points_per_task")

# name: (units, long_name, description); all modes
_COMMON = {
    "D": ("1", "contact half-length (a+b)/(2R)", "D = (a + b)/(2R), paper's frame (docs/model.md section 3)"),
    "L": ("1", "contact shift", "L = (b - a)/(a + b): the contact centre's shift towards the "
          "leading edge, in half-widths"),
    "delta_max": ("1", "layer penetration", "Delta_max = max v3/R over the contact, v3 = C R P + z_n"),
    "mu_R": ("1", "rolling friction coefficient", "mu_R = M/W, M = D^2 int (xi + L) P dxi - T "
             "(the paper's eqs. 4.1-4.2), rolling sense (mirrored for V < 0)"),
    "contact_left_m": ("m", "left contact edge", "left contact edge relative to the cylinder's "
                       "centre, fixed frame"),
    "contact_right_m": ("m", "right contact edge", "right contact edge relative to the cylinder's "
                        "centre, fixed frame"),
    "pmax_Pa": ("Pa", "peak pressure", "maximum contact pressure"),
    "tangential_force_N_per_m": ("N/m", "tangential force", "Q, the force the cylinder exerts "
                                 "on the base (integral of tau dX), +X, fixed frame"),
    "T_over_muW": ("1", "traction ratio", "Q/(mu w) in the paper's frame (NaN when mu = 0)"),
    "creepage": ("1", "creepage", "(V - omega R)/V; NaN where undefined (full sliding under "
                 "force control)"),
}
_TRANSIENT = {
    "widths_to_1pct_D": ("contact widths", "distance rolled to within 1 % of steady D",
                         "rolled distance since full load (steady contact widths 2a) after which "
                         "D stays within 1% of steady (0: within it from full load on); NaN: never"),
    "widths_to_1pct_L": ("contact widths", "distance rolled to within 0.01 of steady L", "as widths_to_1pct_D for L "
                         "(absolute deviation 0.01)"),
    "widths_to_1pct_mu_R": ("contact widths", "distance rolled to within 1 % of steady mu_R", "as widths_to_1pct_D for mu_R"),
    "D_steady": ("1", "steady D", "D of the steady solution at the point"),
    "L_steady": ("1", "steady L", "L of the steady solution at the point"),
    "delta_max_steady": ("1", "steady Delta_max", "Delta_max of the steady solution at the point"),
    "mu_R_steady": ("1", "steady mu_R", "mu_R of the steady solution at the point"),
    "pmax_Pa_steady": ("Pa", "steady peak pressure", "pmax_Pa of the steady solution at the point"),
    "n_steps": ("1", "steps", "time steps of the point's run"),
}
SWEEP_VARIABLES = {"steady": dict(_COMMON), "transient": {**_COMMON, **_TRANSIENT}}
STATUS = {"pending": 0, "ok": 1, "failed": 2}
# how a transient batch lays its points out (the file attribute transient_layout): 2, each
# point on cells of its own width, its run's alone (`transient.batch.batch_models`); files
# without it shared the finest cell. A resume does not mix the two (their points differ by
# up to 1e-4 where the contacts differ).
TRANSIENT_LAYOUT = 2


# --- the sweep file ---------------------------------------------------------------------

@dataclass(frozen=True)
class SweepSpec:
    """A validated sweep (build it with `load_sweep` / `parse_sweep`).

    scenario: the base `Scenario`; mode: "steady" | "transient"; operating: dict of the
    fixed values (operating keys and dotted scenario keys); axes: tuple of (key, (n,)
    float array), in the file's order; widths, ramp_widths, batch_size: the transient
    protocol and batch; points_per_task: steady points per task (None: automatic);
    text: the sweep TOML; source: its path.
    """

    scenario: Scenario
    mode: str
    operating: dict
    axes: tuple
    widths: float = 15.0
    ramp_widths: float = 0.5
    batch_size: int = 16
    points_per_task: int | None = None
    text: str = ""
    source: str = "<string>"

    @property
    def shape(self) -> tuple[int, ...]:
        return tuple(len(v) for _, v in self.axes)

    @property
    def n_points(self) -> int:
        return int(np.prod(self.shape, dtype=np.int64))

    @property
    def control(self) -> str | None:
        """The tangential control key (axis or operating point), or None (free rolling)."""
        keys = [k for k, _ in self.axes if k in TANGENTIAL_KEYS] + [
            k for k in self.operating if k in TANGENTIAL_KEYS]
        return keys[0] if keys else None

    def point(self, index: int) -> dict:
        """The values at flat point index (C order over the axes): operating + axes."""
        idx = np.unravel_index(index, self.shape) if self.axes else ()
        out = dict(self.operating)
        for (k, v), i in zip(self.axes, idx):
            out[k] = float(v[i])
        return out

    def fingerprint(self) -> str:
        """A hash of what the results depend on (resume refuses another sweep's file)."""
        doc = dict(scenario=self.scenario.to_toml(), mode=self.mode,
                   operating=sorted(self.operating.items()),
                   axes=[(k, [float(x) for x in v]) for k, v in self.axes],
                   widths=self.widths, ramp=self.ramp_widths, batch=self.batch_size)
        return hashlib.sha256(json.dumps(doc, sort_keys=True).encode()).hexdigest()


def _dump_toml(doc: dict) -> str:
    """A TOML text of a scenario document: sections of scalars and number arrays."""
    def val(v):
        if isinstance(v, bool):
            return "true" if v else "false"
        if isinstance(v, str):
            return json.dumps(v)
        if isinstance(v, list):
            return "[" + ", ".join(val(x) for x in v) + "]"
        if isinstance(v, int):
            return str(v)
        v = float(v)
        return ("inf" if v > 0 else "-inf") if math.isinf(v) else repr(v)

    lines = []

    def table(name, body):  # scalars and arrays under [name], then its sub-tables
        lines.append(f"[{name}]")
        lines.extend(f"{k} = {val(v)}" for k, v in body.items() if not isinstance(v, dict))
        lines.append("")
        for k, v in body.items():
            if isinstance(v, dict):  # e.g. [layer.normal], [layer.shift] of a Prony layer
                table(f"{name}.{k}", v)

    for sec, body in doc.items():
        table(sec, body)
    return "\n".join(lines)


def with_dotted(scenario: Scenario, values: dict, *, context: str = "") -> Scenario:
    """A copy of ``scenario`` with scalar keys replaced by dotted name, e.g.
    ``{"layer.thickness_m": 1e-4}``; validated by `parse_scenario` (a `ScenarioError`
    names the key). Only scalar keys of sections are allowed; ``context`` prefixes
    the messages (e.g. "axes.")."""
    if not values:
        return scenario
    doc = tomllib.loads(scenario.to_toml())
    problems = []
    for key, v in values.items():
        parts = key.split(".")
        sec, name = parts[0], parts[-1]
        if len(parts) < 2 or sec not in doc:
            problems.append(f"{context}{key}: unknown key; give a scenario key as "
                            f"section.key (sections: {', '.join(doc)}) or one of "
                            f"{', '.join(OPERATING_KEYS)}")
            continue
        if sec in ("numerics", "output"):
            problems.append(f"{context}{key}: numerics and output are not swept (the points "
                            "of a sweep share one discretisation); set them in the scenario")
            continue
        table = doc[sec]  # down the sub-tables, e.g. layer.normal.equilibrium_modulus_Pa
        for i, part in enumerate(parts[1:-1], start=1):
            table = table.get(part) if isinstance(table, dict) else None
            if not isinstance(table, dict):
                break
        if not isinstance(table, dict):
            problems.append(f"{context}{key}: unknown key; {'.'.join(parts[:i + 1])} is not "
                            "a table of the scenario")
            continue
        if isinstance(table.get(name), (list, dict)):
            what = (f"a table of {len(table[name])} entries" if isinstance(table[name], list)
                    else "a section")
            problems.append(f"{context}{key}: not a scalar key ({what}); only scalar keys "
                            "are swept")
            continue
        table[name] = v
    if problems:
        raise ScenarioError(problems)
    try:
        return parse_scenario(_dump_toml(doc), source=f"{scenario.source} with {values}")
    except ScenarioError as exc:
        raise ScenarioError([f"{context}{line}" for line in exc.problems]) from None


def _operating_value(key: str, value, where: str) -> float:
    unit = OPERATING_KEYS[key][0]
    v = check_number(where, value, "" if unit == "1" else unit,
                     low=0.0 if key == "normal_load_N_per_m" else -math.inf,
                     low_open=key == "normal_load_N_per_m")
    if key == "speed_m_per_s" and v == 0.0:
        raise ValueError(f"{where} = 0 m/s: the speed must be non-zero (steady rolling)")
    return v


def _flatten(table: dict, prefix: str = "") -> dict:
    out = {}
    for k, v in table.items():
        if isinstance(v, dict):
            out.update(_flatten(v, f"{prefix}{k}."))
        else:
            out[f"{prefix}{k}"] = v
    return out


def parse_sweep(text: str, *, base_dir: str | os.PathLike = ".", source: str = "<string>",
                scenario: Scenario | None = None) -> SweepSpec:
    """Parse and validate a sweep file's text (module docstring). The scenario path is
    relative to ``base_dir``; ``scenario`` (a `Scenario`) replaces the file's. Raises a
    `ScenarioError` (a ValueError) listing every problem, each naming its key."""
    try:
        doc = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ScenarioError([f"{source}: not valid TOML: {exc}"]) from None
    problems = [f"{k}: unknown key; allowed: {', '.join(_TOP_KEYS)}" for k in doc if k not in _TOP_KEYS]
    mode = doc.get("mode", "steady")
    if mode not in MODES:
        problems.append(f"mode = {mode!r}: must be one of {', '.join(MODES)}")
    if scenario is None:
        if "scenario" not in doc:
            problems.append("scenario: missing (the base scenario file, relative to the sweep file)")
        elif not isinstance(doc["scenario"], str):
            problems.append(f"scenario = {doc['scenario']!r}: must be a path (a string)")
        else:
            path = Path(base_dir) / doc["scenario"]
            if not path.is_file():
                problems.append(f"scenario = {doc['scenario']!r}: no such file ({path})")
            else:
                try:
                    scenario = load_scenario(path)
                except ScenarioError as exc:
                    problems += [f"scenario ({path}): {p}" for p in exc.problems]
    for sec in ("operating_point", "axes", "transient"):
        if sec in doc and not isinstance(doc[sec], dict):
            problems.append(f"{sec}: must be a table ([{sec}])")
    op_in = _flatten(doc.get("operating_point", {})) if isinstance(doc.get("operating_point", {}), dict) else {}
    ax_in = _flatten(doc.get("axes", {})) if isinstance(doc.get("axes", {}), dict) else {}
    operating, axes, dotted = {}, [], {}
    for key, v in op_in.items():
        where = f"operating_point.{key}"
        if key not in OPERATING_KEYS and "." not in key:
            problems.append(f"{where}: unknown key; allowed: {', '.join(OPERATING_KEYS)} "
                            "or a scalar scenario key by its dotted name (section.key)")
            continue
        try:
            if key in OPERATING_KEYS:
                operating[key] = _operating_value(key, v, where)
            else:
                operating[key] = check_number(where, v, "")
                dotted[key] = v   # only a number goes on to the scenario's own check
        except ValueError as exc:
            problems.append(str(exc))
    scenario_checks = []  # (dotted key, {value: its first index}) of the axes
    for key, vals in ax_in.items():
        where = f"axes.{key}"
        if not isinstance(vals, list):
            problems.append(f"{where} = {vals!r}: must be an array of numbers (the axis' values)")
            continue
        if not vals:
            problems.append(f"{where}: empty; give at least one value")
            continue
        if key not in OPERATING_KEYS and "." not in key:
            problems.append(f"{where}: unknown axis key; allowed: {', '.join(OPERATING_KEYS)} "
                            "or a scalar scenario key by its dotted name (section.key)")
            continue
        arr, bad, numeric = [], [], {}
        for i, v in enumerate(vals):  # every bad value named, not the first alone
            try:
                arr.append(_operating_value(key, v, f"{where}[{i}]") if key in OPERATING_KEYS
                           else check_number(f"{where}[{i}]", v, ""))
                numeric.setdefault(arr[-1], i)
            except ValueError as exc:
                bad.append(str(exc))
        if key not in OPERATING_KEYS:  # its numbers go to the scenario's check, bad or not
            scenario_checks.append((key, numeric))
        if bad:
            if len({repr(v) for v in vals}) != len(vals):
                bad.append(f"{where}: repeated values; an axis' values must be distinct")
            problems += bad
            continue
        if len(set(arr)) != len(arr):
            # reported, and the distinct values still go on to the scenario's check
            problems.append(f"{where}: repeated values; an axis' values must be distinct")
            arr = list(dict.fromkeys(arr))
        axes.append((key, np.array(arr, dtype=np.float64)))
    tang = [k for k in list(operating) + [k for k, _ in axes] if k in TANGENTIAL_KEYS]
    if len(tang) > 1:
        problems.append(f"{', '.join(tang)}: at most one tangential control (operating point "
                        "or axis) per sweep")
    if any(k in operating for k, _ in axes):
        both = [k for k, _ in axes if k in operating]
        problems.append(f"{', '.join(both)}: both an axis and an operating-point value; give one")
    opts = {}
    tr = doc.get("transient", {}) if isinstance(doc.get("transient", {}), dict) else {}
    for k in tr:
        if k not in _TRANSIENT_OPTIONS:
            problems.append(f"transient.{k}: unknown key; allowed: {', '.join(_TRANSIENT_OPTIONS)}")
    for k, (default, unit, high) in _TRANSIENT_OPTIONS.items():
        try:
            low = dict(low=1.0) if k == "batch_size" else dict(low=0.0, low_open=True)
            v = check_number(f"transient.{k}", tr.get(k, default), unit, high=high, **low)
            if k == "batch_size":
                if v != int(v):
                    raise ValueError(f"transient.batch_size = {v:g}: must be an integer")
                v = int(v)
            opts[k] = v
        except ValueError as exc:
            problems.append(str(exc))
    ppt = doc.get("points_per_task")
    if ppt is not None:
        try:
            ppt = int(check_number("points_per_task", ppt, "points", low=1, high=10**6))
        except ValueError as exc:
            problems.append(str(exc))
    if scenario is not None:
        # the operating point's scenario keys first: when they are bad, the axes' values
        # are checked without them (each problem reported once, under its own table)
        dotted_ok = True
        if dotted:
            try:
                with_dotted(scenario, dotted, context="operating_point.")
            except ScenarioError as exc:
                problems += exc.problems
                dotted_ok = False
        # scenario keys: validate each axis value once (not the product), every value
        # (a new user's file with two bad keys was told of the first only), each problem
        # under the value's index, and the numbers of an axis that also holds non-numbers
        from .validity import check_scaled

        for key, numeric in scenario_checks:
            name = f"axes.{key}"
            for v, i in numeric.items():
                try:
                    scn_v = with_dotted(scenario, {**(dotted if dotted_ok else {}), key: float(v)},
                                        context="axes.")
                    # and the scaled groups the simulator and the steady solvers compute
                    # with (a viscosity of 5e-324 Pa s parses, and made K = inf: every such
                    # point failed at run time, exit 0; a new user's finding)
                    check_scaled(scn_v)
                except ScenarioError as exc:
                    problems += [f"{name}[{i}]{line[len(name):]}" if line.startswith(name + " ")
                                 or line.startswith(name + ":") else f"{line} (at {name}[{i}])"
                                 for line in exc.problems]
                except ValueError as exc:
                    problems += [f"{name}[{i}]{line[len(key):]}" if line.startswith(key + " = ")
                                 else f"{name}[{i}] = {v:g}: {line}"
                                 for line in getattr(exc, "problems", None) or [str(exc)]]
        for key in ("speed_m_per_s", "normal_load_N_per_m"):
            if key in operating or any(k == key for k, _ in axes):
                continue
            from .check import last_steady_stretch

            try:
                _, t1 = last_steady_stretch(scenario)
            except ValueError:
                problems.append(f"operating_point.{key}: missing, and the scenario has no "
                                "constant stretch to take it from")
                continue
            m = scenario.motion_at(t1)
            name = "velocity_m_per_s" if key == "speed_m_per_s" else key
            operating[key] = float(m[name])
    problems = list(dict.fromkeys(problems))
    if problems:
        raise ScenarioError(problems)
    return SweepSpec(scenario=scenario, mode=mode, operating=operating, axes=tuple(axes),
                     widths=opts["widths"], ramp_widths=opts["ramp_widths"],
                     batch_size=opts["batch_size"], points_per_task=ppt, text=text, source=source)


def load_sweep(path: str | os.PathLike) -> SweepSpec:
    """Load and validate a sweep file (`parse_sweep`, scenario relative to its folder)."""
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as exc:
        raise ScenarioError([f"{path}: cannot read the sweep file: {exc}"]) from None
    return parse_sweep(text, base_dir=path.parent, source=str(path))


# --- one point ------------------------------------------------------------------------

def _split(values: dict):
    """(V, w, control key or None, control value, dotted scenario keys) of a point."""
    tang = [k for k in values if k in TANGENTIAL_KEYS]
    key = tang[0] if tang else None
    dotted = {k: v for k, v in values.items() if k not in OPERATING_KEYS}
    return (values["speed_m_per_s"], values["normal_load_N_per_m"], key,
            values[key] if key else 0.0, dotted)


def _steady_values(op) -> dict:
    return {k: float(getattr(op, k)) for k in _COMMON}


def _nan_values(mode: str) -> dict:
    return {k: math.nan for k in SWEEP_VARIABLES[mode]}


def point_warnings(problem, values: dict) -> str:
    """An ok point's message: where its D, L, Delta_max (`values`, the sweep's variables)
    leave the model's assumptions (`steady.params.limit_warnings`, what `viscoroll
    steady` warns of), 'warning: ...' lines joined by ' | '; '' inside them."""
    from steady.params import limit_warnings

    lay = problem.layer
    h = None if lay is None else lay.thickness_m / problem.radius_m
    return " | ".join(f"warning: {w}" for w in limit_warnings(values["D"], h, values["delta_max"],
                                                              values["L"]))


def warning_kinds(message: str) -> list[str]:
    """The kinds of an ok point's warnings (`point_warnings`' message): each line's text
    before its first ':', e.g. 'layer penetration beyond small strain'."""
    return [w.removeprefix("warning: ").split(":")[0] for w in message.split(" | ") if w]


def _steady_task(task: dict) -> list:
    """Worker: the steady points of one task -> [(index, status, message, values)]."""
    from steady.operating import operating_point

    out = []
    cache = {}
    for index, values in task["points"]:
        V, w, key, cv, dotted = _split(values)
        try:
            dk = tuple(sorted(dotted.items()))
            if dk not in cache:
                cache[dk] = with_dotted(task["scenario"], dotted).problem
            op = operating_point(cache[dk], V, w, **({key: cv} if key else {}))
            vals = _steady_values(op)
            out.append((index, STATUS["ok"], point_warnings(cache[dk], vals), vals))
        except (ValueError, ArithmeticError, RuntimeError, np.linalg.LinAlgError) as exc:
            out.append((index, STATUS["failed"], f"{type(exc).__name__}: {exc}", _nan_values("steady")))
    return out


def _transient_task(task: dict) -> list:
    """Worker: one batch of transient points -> [(index, status, message, values)]. XLA's
    options as the sending process had them (`transient.configure_xla`: a worker whose
    backend started already keeps its own)."""
    from . import configure_xla
    from .batch import run_batch

    configure_xla(task.get("xla"))

    return run_batch(task["scenario"], task["points"], widths=task["widths"],
                     ramp_widths=task["ramp_widths"], pad_to=task.get("batch_size"))


def _run_task(task: dict) -> list:
    """One task (a batch of points) of either mode; module-level so that processes and
    Dask workers import it by name.

    BLAS runs on one thread inside a task (`steady.blas.one_blas_thread`: numpy's and
    scipy's OpenBLAS): the LU factorisations of the steady solvers round differently
    with different thread counts, and Dask's workers start with one BLAS thread;
    parallelism is across tasks.
    """
    from steady.blas import one_blas_thread

    with one_blas_thread():
        return (_steady_task if task["mode"] == "steady" else _transient_task)(task)


# --- the file -----------------------------------------------------------------------------

@dataclass
class SweepResult:
    """A sweep's results in memory (and the file's content).

    axes: tuple of (key, values); mode; variables: dict name -> array of the axes' shape;
    status: int8 array (`STATUS`); message: object array of str; attrs: file attributes.
    """

    axes: tuple
    mode: str
    variables: dict
    status: np.ndarray
    message: np.ndarray
    attrs: dict = field(default_factory=dict)

    @property
    def finished(self) -> np.ndarray:
        return self.status != STATUS["pending"]


def _axis_meta(key: str) -> tuple[str, str]:
    if key in OPERATING_KEYS:
        return OPERATING_KEYS[key]
    sec, _, name = key.partition(".")
    unit = name.rsplit("_", 1)[-1] if "_" in name else "1"
    unit = {"Pa": "Pa", "m": "m", "s": "s", "C": "degC"}.get(unit, "1")
    if name.endswith("_Pa_s"):
        unit = "Pa s"
    return unit, f"scenario key {key}"


def _write(path: Path, res: SweepResult) -> None:
    """Write the whole file under a temporary name, then rename (atomic on POSIX)."""
    import h5py

    tmp = path.with_name(f".{path.name}.tmp{os.getpid()}")
    with h5py.File(tmp, "w", track_order=True) as f:
        for k, v in res.attrs.items():
            f.attrs[k] = v
        dims = []
        for key, vals in res.axes:
            d = f.create_dataset(key, data=np.asarray(vals, np.float64), track_times=False)
            d.make_scale(key)
            unit, desc = _axis_meta(key)
            d.attrs["units"], d.attrs["long_name"], d.attrs["description"] = unit, key, desc
            dims.append(d)

        def put(name, data, units, long_name, desc):
            d = f.create_dataset(name, data=data, track_times=False)
            d.attrs["units"], d.attrs["long_name"], d.attrs["description"] = units, long_name, desc
            for i, s in enumerate(dims):
                d.dims[i].attach_scale(s)
            return d

        for name, (units, ln, desc) in SWEEP_VARIABLES[res.mode].items():
            if name in f:  # an axis of that name (an imposed control) is the coordinate
                continue
            put(name, np.asarray(res.variables[name], np.float64), units, ln, desc)
        d = put("status", res.status.astype(np.int8), "1", "point status",
                "0: pending (not run yet), 1: ok, 2: failed (see message)")
        d.attrs["flag_values"] = np.array([0, 1, 2], np.int8)
        d.attrs["flag_meanings"] = "pending ok failed"
        put("message", np.asarray([str(m) for m in res.message.ravel()], dtype=object)
            .reshape(res.status.shape).astype(h5py.string_dtype("utf-8")), "", "point message",
            "failed: why; ok: where the point leaves the model's assumptions (contact not small "
            "against R, layer not thin, penetration beyond small strain: 'warning: ...' lines "
            "joined by ' | ', steady.params.limit_warnings), empty when inside them; pending: empty")
    with open(tmp, "rb") as fh:
        os.fsync(fh.fileno())
    os.replace(tmp, path)


def read_sweep(path: str | os.PathLike) -> SweepResult:
    """Read a sweep file into a `SweepResult` (h5py; xarray's h5netcdf engine works too)."""
    from .output import open_for_reading

    with open_for_reading(path, "sweep file") as f:
        attrs = {k: (v.decode() if isinstance(v, bytes) else v) for k, v in f.attrs.items()}
        if attrs.get("viscoroll_kind") != "sweep":
            raise ValueError(f"{path}: not a viscoroll sweep file (no viscoroll_kind = 'sweep')")
        mode = attrs["mode"]
        keys = json.loads(attrs["axes"])
        axes = tuple((k, f[k][()]) for k in keys)
        variables = {k: f[k][()] for k in SWEEP_VARIABLES[mode] if k not in keys}
        status = f["status"][()]
        message = np.array([m.decode() if isinstance(m, bytes) else m
                            for m in f["message"][()].ravel()], dtype=object).reshape(status.shape)
    return SweepResult(axes=axes, mode=mode, variables=variables, status=status, message=message,
                       attrs=attrs)


def _empty(spec: SweepSpec) -> SweepResult:
    from transient import __version__

    shape = spec.shape
    attrs = dict(viscoroll_kind="sweep", mode=spec.mode, title=f"viscoroll sweep ({spec.mode})",
                 axes=json.dumps([k for k, _ in spec.axes]), fingerprint=spec.fingerprint(),
                 sweep_toml=spec.text, scenario_toml=spec.scenario.to_toml(),
                 operating_point=json.dumps(spec.operating), viscoroll_version=__version__,
                 **(dict(transient_layout=TRANSIENT_LAYOUT) if spec.mode == "transient" else {}),
                 Conventions="CF-1.8",
                 references="Contact of elastic bodies with thin visco-elastic coatings under "
                 "conditions of rolling or sliding friction (the journal paper); docs/model.md")
    return SweepResult(axes=spec.axes, mode=spec.mode,
                       variables={k: np.full(shape, np.nan) for k in SWEEP_VARIABLES[spec.mode]},
                       status=np.zeros(shape, np.int8), message=np.full(shape, "", dtype=object),
                       attrs=attrs)


# --- execution ----------------------------------------------------------------------------

def _tasks(spec: SweepSpec, pending: list[int], n_parallel: int) -> list[dict]:
    """The partition of the pending points into tasks: transient: batches of batch_size
    in index order; steady: points_per_task (default: about 4 tasks per worker, at most
    50 points)."""
    if spec.mode == "transient":
        size = spec.batch_size
    elif spec.points_per_task is not None:
        size = spec.points_per_task
    else:
        size = max(1, min(50, math.ceil(len(pending) / (4 * max(1, n_parallel)))))
    base = dict(mode=spec.mode, scenario=spec.scenario, widths=spec.widths,
                ramp_widths=spec.ramp_widths)
    if spec.mode == "transient":
        from . import configure_xla

        base["xla"] = configure_xla()   # the workers compile with this process's XLA options
        base["batch_size"] = min(size, len(pending))   # a short last batch: padded lanes
    return [dict(base, points=[(i, spec.point(i)) for i in pending[j:j + size]])
            for j in range(0, len(pending), size)]


def _in_process(tasks):
    for t in tasks:
        yield _run_task(t)


def _cores() -> int:
    """The cores this process may run on (its affinity mask where the system has one)."""
    try:
        return len(os.sched_getaffinity(0))
    except (AttributeError, OSError):
        return os.cpu_count() or 1


class WorkersDied(RuntimeError):
    """A sweep's worker processes ended before their tasks did (killed, out of memory,
    or a script without the ``__main__`` guard); the file keeps the finished points."""


def _core_groups(cores: list, processes: int) -> list:
    """The cores of each of ``processes`` workers: the mask split into disjoint groups
    (sizes differing by at most one), or one core each, round robin, where there are
    more workers than cores."""
    if processes >= len(cores):
        return [[c] for c in cores]
    m, extra = divmod(len(cores), processes)
    out, k = [], 0
    for i in range(processes):
        size = m + (1 if i < extra else 0)
        out.append(cores[k:k + size])
        k += size
    return out


def _init_worker(counter, groups, parent: int) -> None:
    """A pool worker's initializer (Linux; numpy and this module are imported, JAX has not
    started):

    - the k-th worker on the cores groups[k mod len] (`_core_groups`; none with
      ``VISCOROLL_PIN_WORKERS=off``), so that XLA sizes its thread pool from them: a
      worker a core on a machine with as many cores as workers. Two threads of a batch's
      program on two cores, and two such processes side by side, cost more than they
      gain (measured, benchmarks/README.md: a 16-point chunk at 128 cells a window 12.5
      ms on 2 threads, 11.2 ms on one core; two pinned workers 0.54 s for the 32-point
      benchmark, 0.76 s unpinned);
    - the worker ends when the sweep's process does (``PR_SET_PDEATHSIG``): a killed
      sweep left its workers running their batches, then idle, for good;
    - Ctrl-C (SIGINT) ignored: the sweep's process ends its workers (a new user's
      Ctrl-C left them hung between tasks, 5 times in 8)."""
    import ctypes
    import signal

    # a terminal's Ctrl-C reaches the whole process group: the sweep's process ends the
    # workers itself (`_process_pool`); interrupted on their own, they hung between tasks
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    try:
        ctypes.CDLL(None, use_errno=True).prctl(1, signal.SIGTERM)  # PR_SET_PDEATHSIG
    except (OSError, AttributeError):
        pass
    if os.getppid() != parent:  # the sweep's process died before the call above
        os._exit(1)
    if groups is None:
        return
    with counter.get_lock():
        k = counter.value
        counter.value += 1
    try:
        os.sched_setaffinity(0, set(groups[k % len(groups)]))
    except OSError:  # a core withdrawn since: run where the system puts us
        pass


class Terminated(KeyboardInterrupt):
    """SIGTERM during a pool (`timeout`, a batch scheduler's cancel, `docker stop`): the
    same clean stop as Ctrl-C (`transient.cli` exits 143)."""


def _on_sigterm_interrupt():
    """In the main thread: SIGTERM raises `Terminated` from now on; returns the previous
    handler (None elsewhere: handlers belong to the main thread)."""
    if threading.current_thread() is not threading.main_thread():
        return None

    def handler(signum, frame):
        raise Terminated()

    return signal.signal(signal.SIGTERM, handler)


def _pool_executor(processes: int):
    """The sweep's pool: a `ProcessPoolExecutor` of ``processes`` spawned workers (no fork
    of a process that may hold JAX's threads), each set up by `_init_worker` on Linux."""
    import multiprocessing as mp
    from concurrent.futures import ProcessPoolExecutor

    ctx = mp.get_context("spawn")
    init = {}
    if hasattr(os, "sched_setaffinity"):  # Linux
        pin = os.environ.get("VISCOROLL_PIN_WORKERS", "").lower() not in ("off", "0", "false", "no")
        groups = _core_groups(sorted(os.sched_getaffinity(0)), processes) if pin else None
        init = dict(initializer=_init_worker, initargs=(ctx.Value("i", 0), groups, os.getpid()))
    return ProcessPoolExecutor(max_workers=processes, mp_context=ctx, **init)


def _process_pool(tasks, processes: int):
    """Run the tasks in a pool of ``processes`` spawned workers (`_init_worker`); yields
    each task's rows as it finishes. Stopped early (Ctrl-C, an error, the caller closing
    it), it ends the workers at once: their batches in flight are lost either way, and
    waiting for them held a Ctrl-C'd sweep for a batch's length."""
    from concurrent.futures import as_completed
    from concurrent.futures.process import BrokenProcessPool

    ex = _pool_executor(processes)
    futs, finished = [], False
    term = _on_sigterm_interrupt()
    try:
        futs = [ex.submit(_run_task, t) for t in tasks]
        for fu in as_completed(futs):
            try:
                rows = fu.result()
            except BrokenProcessPool as exc:
                # (a new user's script: spawn's children re-run the script's module)
                raise WorkersDied(
                    "the sweep's worker processes died (killed, out of memory?, or a script "
                    "that calls run_sweep without `if __name__ == '__main__':`: the workers "
                    "are spawned and import it; processes=1 runs in this process); the file "
                    "keeps the finished points: --resume (resume=True) runs the rest "
                    "(docs/sweep.md)") from exc
            yield rows
        finished = True
    finally:
        main = threading.current_thread() is threading.main_thread()
        if not finished and main:  # a second Ctrl-C would break the teardown (~0.1 s)
            old_int = signal.signal(signal.SIGINT, signal.SIG_IGN)
        try:
            if not finished:
                # the workers ended first, the pending futures cancelled by shutdown:
                # cancelled first, Python 3.11's manager thread could still set an
                # exception on one (InvalidStateError, a thread's traceback: review)
                stop = getattr(ex, "terminate_workers", None)   # Python 3.14
                if stop is not None:
                    stop()
                else:
                    for proc in list((getattr(ex, "_processes", None) or {}).values()):
                        proc.terminate()
            ex.shutdown(wait=True, cancel_futures=True)
            # the counter's semaphore released now, not at the interpreter's end
            # (multiprocessing's resource tracker warned of a "leaked semaphore"
            # where the process ended without its teardown)
            ex = None
            if not finished:
                import gc

                gc.collect()   # (the executor's manager thread holds its queues in a cycle)
        finally:
            if not finished and main:
                signal.signal(signal.SIGINT, old_int)
            if term is not None:
                signal.signal(signal.SIGTERM, term)


def _dask(tasks, client):
    from distributed import as_completed

    futs = [client.submit(_run_task, t, pure=False) for t in tasks]
    try:
        for fu in as_completed(futs):
            yield fu.result()
    finally:
        client.cancel(futs)


def _pool_hint(batches_left: int, batch_s: float) -> None:
    """A transient sweep in this process with batches left that would take more than
    half a minute: say that ``--processes N`` runs them on the machine's N cores (a pool's
    start costs ~2 s: not said for shorter sweeps, measured 2.2 s in-process against 2.3
    s on two workers for a short one, by a new user)."""
    cores = _cores()
    left = batches_left * batch_s
    if cores > 1 and left > 30.0:
        sys.stderr.write(f"\nsweep: {batches_left} batches left, about {left:.0f} s in this "
                         f"process; --processes {cores} runs the batches on {cores} cores, one "
                         "worker a core (the sweep's rate about that many times; docs/sweep.md)\n")
        sys.stderr.flush()


def run_sweep(spec: SweepSpec | str | os.PathLike, out: str | os.PathLike, *,
              workers: int | None = None, scheduler: str | None = None,
              processes: int | None = None, resume: bool = False, overwrite: bool = False,
              progress: bool = False) -> SweepResult:
    """Run a sweep and write its file ``out`` (module docstring); returns the results.

    spec: a `SweepSpec` or a sweep file path. workers: start a local Dask cluster of N
    worker processes (one thread each); scheduler: "tcp://HOST:PORT" of a running Dask
    scheduler; neither: a pool of ``processes`` worker processes on this machine, each on
    its own core or share of the cores (`_core_groups`), when there is more than one task
    (default: steady, the cores this process may use; transient, 1); ``processes=1``: in
    this process. SIGTERM during a pool stops it as Ctrl-C does (`Terminated`). resume: keep the finished points of an
    existing file of the same sweep; overwrite: replace an existing file.
    A point that fails is recorded (status 2, message) and the sweep goes on.
    """
    if not isinstance(spec, SweepSpec):
        spec = load_sweep(spec)
    out = Path(out)
    if workers is not None and scheduler is not None:
        raise ValueError("workers and scheduler: give at most one (a local cluster or a running one)")
    if processes is not None and (workers is not None or scheduler is not None):
        raise ValueError("processes and workers/scheduler: give at most one (this machine's pool, "
                         "or a Dask cluster)")
    if workers is not None:
        workers = int(check_number("--workers", workers, "processes", low=1, high=1024))
    if processes is not None:
        processes = int(check_number("--processes", processes, "processes", low=1, high=1024))
    if resume and overwrite:
        raise ValueError("resume and overwrite: give at most one")
    res = _empty(spec)
    if out.exists() and not overwrite:
        if not resume:
            raise ValueError(f"--out {out}: exists; give --resume to continue it or --overwrite "
                             "to replace it")
        old = read_sweep(out)
        if old.attrs.get("fingerprint") != res.attrs["fingerprint"]:
            raise ValueError(f"--resume: {out} holds another sweep (different scenario, axes, "
                             "operating point or options); use a new --out or --overwrite")
        if spec.mode == "transient" and int(old.attrs.get("transient_layout", 1)) != TRANSIENT_LAYOUT:
            raise ValueError(f"--resume: {out} was written by viscoroll "
                             f"{old.attrs.get('viscoroll_version', '?')}, whose batches shared "
                             "the finest contact's cell; this version gives each point its own "
                             "(its points would not match the file's): use a new --out or "
                             "--overwrite")
        res.variables.update(old.variables)
        res.status, res.message = old.status, old.message
    pending = [int(i) for i in np.flatnonzero(res.status.ravel() == STATUS["pending"])]
    # transient: in this process unless ``processes`` asks for a pool (its workers' start,
    # a JAX import and a program load each, costs ~2 s: the pool pays for long sweeps only,
    # docs/sweep.md); steady: a pool of the cores
    n_par = workers or processes or (1 if spec.mode == "transient" else _cores())
    tasks = _tasks(spec, pending, n_par)
    _write(out, res)
    if not tasks:
        return res
    client = cluster = stream = None
    try:
        if scheduler is not None or workers is not None:
            from distributed import Client, LocalCluster

            if scheduler is not None:
                client = Client(scheduler, timeout=30)
            else:
                cluster = LocalCluster(n_workers=workers, threads_per_worker=1, processes=True,
                                       host="127.0.0.1", dashboard_address=None)
                client = Client(cluster)
            stream = _dask(tasks, client)
        elif n_par > 1 and len(tasks) > 1:
            n_pool = min(n_par, len(tasks))
            if progress and n_pool > _cores():
                sys.stderr.write(f"sweep: warning: {n_pool} worker processes on {_cores()} cores: "
                                 "they share the cores (--processes at most the cores is faster)\n")
            stream = _process_pool(tasks, n_pool)
        else:
            stream = _in_process(tasks)
        t0 = _time.perf_counter()
        done = 0
        hint = (progress and spec.mode == "transient" and processes is None and workers is None
                and scheduler is None and len(tasks) > 1)
        t1 = t0
        for k_task, rows in enumerate(stream):
            for index, status, message, values in rows:
                ix = np.unravel_index(index, spec.shape)
                res.status[ix], res.message[ix] = status, message
                for k, v in values.items():
                    res.variables[k][ix] = v
            _write(out, res)
            done += len(rows)
            if progress:
                nf = int(np.sum(res.status == STATUS["failed"]))
                before = res.status.size - len(pending)   # finished before a --resume
                was = (f" in all; {before} of {res.status.size} were done before" if before
                       else "")
                sys.stderr.write(f"\rsweep: {done}/{len(pending)} points ({nf} failed{was})  "
                                 f"elapsed {_time.perf_counter() - t0:.1f} s ")
                sys.stderr.flush()
            if hint and k_task == 1:   # the second batch's time: its program compiled
                _pool_hint(len(tasks) - 2, _time.perf_counter() - t1)
            t1 = _time.perf_counter()
        if progress:
            sys.stderr.write("\n")
    finally:
        if stream is not None:
            stream.close()   # a stopped pool ends its workers now (`_process_pool`)
        if client is not None:
            client.close()
        if cluster is not None:
            cluster.close()
    return res
