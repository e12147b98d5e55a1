"""Bringing data: identify the layer's law from measurements (numpy/scipy only).

Two problems (docs/fit.md):

1. DMA data -> a Prony series (`steady.params.Prony`, docs/model.md section 1b).
   Storage and loss moduli E'(omega), E''(omega) over frequency, or the relaxation
   modulus E(t) over time, at one temperature or several. Several temperatures are
   first shifted horizontally onto a master curve at a reference temperature
   (time-temperature superposition, pairwise between neighbouring temperatures), the
   shift factors log10 a_T are fitted by WLF (`steady.params.Shift`), and the series is
   identified on the master curve. Identification: non-negative least squares
   (scipy.optimize.nnls) for E_inf and the E_i on relaxation times log-spaced over the
   data's range, a few per decade, in relative residuals; branches whose contribution
   to every data point is below a fraction `prune` are dropped and the rest refitted.
   The law is, for a Prony series E(t) = E_inf + sum_i E_i exp(-t/tau_i):
       E'(w)  = E_inf + sum_i E_i w^2 tau_i^2/(1 + w^2 tau_i^2),
       E''(w) = sum_i E_i w tau_i/(1 + w^2 tau_i^2),        w = 2 pi f [rad/s].
   Time-temperature superposition: tau_i(T) = a_T tau_i(T_ref), so a curve measured at T
   lies on the master curve at reduced frequency w a_T (reduced time t/a_T).

2. A measured rolling-friction curve mu_R(V) (and contact width, when given) -> the
   layer's constants, fitted through a model function (pluggable; `maxwell_rolling_model`
   wraps `steady.solve_normal` for the paper's Maxwell law) by
   scipy.optimize.least_squares in log parameters, with standard errors from the
   Jacobian and the residual variance, correlations and the Jacobian's condition
   number (`fit_rolling_friction`).

Bad input raises `FitInputError` (a ValueError) whose `.problems` lists every problem,
one line each, naming the column (or key), the value, the unit and the allowed range.
"""

from __future__ import annotations

import csv
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable

import numpy as np

from .params import Problem, Prony, Shift, check_number

__all__ = [
    "FitInputError",
    "DMACurve",
    "DMAFit",
    "read_dma_csv",
    "prony_from_dma",
    "shift_factors",
    "fit_wlf",
    "fit_dma",
    "RollingData",
    "RollingFit",
    "read_rolling_csv",
    "maxwell_rolling_model",
    "prony_rolling_model",
    "fit_rolling_friction",
    "layer_toml",
    "MIN_POINTS",
]

MIN_POINTS = 5       # data points per DMA curve (per temperature)
MIN_ROLLING_POINTS = 3
_ZERO_C_K = 273.15


class FitInputError(ValueError):
    """Bad fit input: `.problems` holds one line per problem."""

    MAX_LINES = 20

    def __init__(self, problems: list[str]):
        problems = list(problems)
        if len(problems) > self.MAX_LINES:
            problems = problems[:self.MAX_LINES] + [f"... and {len(problems) - self.MAX_LINES} "
                                                    "more problems"]
        self.problems = problems
        super().__init__("\n".join(self.problems))


# --- reading CSV ---------------------------------------------------------------------

FREQ_COLUMNS = ("frequency_Hz", "storage_modulus_Pa", "loss_modulus_Pa")
TIME_COLUMNS = ("time_s", "relaxation_modulus_Pa")
_UNITS = dict(frequency_Hz="Hz", storage_modulus_Pa="Pa", loss_modulus_Pa="Pa", time_s="s",
              relaxation_modulus_Pa="Pa", temperature_C="degC", speed_m_per_s="m/s",
              mu_R="", contact_width_m="m")


def _read_table(path, allowed: tuple[str, ...]) -> tuple[list[str], list[tuple[int, list[str]]]]:
    """(header, [(line number, cells)]) of a CSV file; '#' lines and blank lines skipped."""
    p = Path(path)
    try:
        text = p.read_text()
    except (FileNotFoundError, IsADirectoryError):
        raise
    except OSError as exc:
        raise FitInputError([f"{p}: cannot read ({exc})"]) from None
    rows = []
    for lineno, cells in enumerate(csv.reader(text.splitlines()), start=1):
        if not cells or not "".join(cells).strip() or cells[0].lstrip().startswith("#"):
            continue
        rows.append((lineno, [c.strip() for c in cells]))
    if not rows:
        raise FitInputError([f"{p}: no header row (expected columns from: {', '.join(allowed)})"])
    (_, header), body = rows[0], rows[1:]
    problems = [f"{p}: unknown column {h!r} (allowed: {', '.join(allowed)})"
                for h in header if h not in allowed]
    dup = sorted({h for h in header if header.count(h) > 1})
    problems += [f"{p}: column {h!r} appears more than once" for h in dup]
    if problems:
        raise FitInputError(problems)
    return header, body


def _columns(path, header, body, names, problems, positive=()) -> dict[str, np.ndarray]:
    """The named columns as float arrays; every bad cell is added to `problems`."""
    idx = {h: i for i, h in enumerate(header)}
    out = {}
    for name in names:
        vals = np.full(len(body), np.nan)
        for k, (lineno, cells) in enumerate(body):
            cell = cells[idx[name]] if idx[name] < len(cells) else ""
            unit = f" {_UNITS[name]}" if _UNITS[name] else ""
            try:
                v = float(cell)
            except ValueError:
                problems.append(f"{path} line {lineno}: {name} = {cell!r}: not a number")
                continue
            if not math.isfinite(v):
                problems.append(f"{path} line {lineno}: {name} = {cell}{unit}: must be finite")
            elif name in positive and v <= 0:
                problems.append(f"{path} line {lineno}: {name} = {v:g}{unit}: must be > 0")
            elif name == "temperature_C" and v <= -_ZERO_C_K:
                problems.append(f"{path} line {lineno}: {name} = {v:g}{unit}: must be > "
                                f"{-_ZERO_C_K:g} degC")
            vals[k] = v
        out[name] = vals
    return out


@dataclass(frozen=True)
class DMACurve:
    """One isothermal curve of DMA data.

    temperature_C: T [degC] or None (no temperature column); kind: "frequency" or
    "time"; x (n,): frequency f [Hz] or time t [s], strictly increasing; storage (n,):
    E'(f) or E(t) [Pa] > 0; loss (n,): E''(f) [Pa] > 0 (None for "time");
    lines (n,): the CSV line of each point (for messages).
    """

    temperature_C: float | None
    kind: str
    x: np.ndarray
    storage: np.ndarray
    loss: np.ndarray | None
    lines: tuple = field(default=(), compare=False)

    @property
    def log_x(self) -> np.ndarray:
        """log10 of the angular frequency w = 2 pi f [rad/s], or of t [s]."""
        return np.log10(2 * np.pi * self.x) if self.kind == "frequency" else np.log10(self.x)


def read_dma_csv(path) -> list[DMACurve]:
    """DMA data from a CSV file with a header row (docs/fit.md): either
    `frequency_Hz, storage_modulus_Pa, loss_modulus_Pa` or `time_s,
    relaxation_modulus_Pa`, with an optional `temperature_C` column (one curve per
    temperature, in the order of the file; within a curve the frequency or time is
    strictly increasing). Returns the curves sorted by temperature. Raises
    `FitInputError` naming every bad column, line and value.
    """
    allowed = FREQ_COLUMNS + TIME_COLUMNS + ("temperature_C",)
    header, body = _read_table(path, allowed)
    has_f = [c for c in FREQ_COLUMNS if c in header]
    has_t = [c for c in TIME_COLUMNS if c in header]
    if has_f and has_t:
        raise FitInputError([f"{path}: columns {', '.join(has_f + has_t)}: give either "
                             f"{', '.join(FREQ_COLUMNS)} or {', '.join(TIME_COLUMNS)}, not both"])
    names = FREQ_COLUMNS if (has_f or not has_t) else TIME_COLUMNS
    missing = [c for c in names if c not in header]
    if missing:
        raise FitInputError([f"{path}: missing column {c!r} (needed: {', '.join(names)}; "
                             f"optional: temperature_C)" for c in missing])
    kind = "frequency" if names is FREQ_COLUMNS else "time"
    problems: list[str] = []
    wanted = names + (("temperature_C",) if "temperature_C" in header else ())
    cols = _columns(path, header, body, wanted, problems, positive=names)
    if problems:
        raise FitInputError(problems)
    lines = np.array([ln for ln, _ in body])
    T = cols.get("temperature_C", np.full(len(body), np.nan))
    temps = list(dict.fromkeys(T.tolist())) if "temperature_C" in header else [None]
    curves = []
    for temp in temps:
        sel = np.ones(len(body), bool) if temp is None else (T == temp)
        x = cols[names[0]][sel]
        ln = lines[sel]
        where = "" if temp is None else f" (temperature_C = {temp:g})"
        if x.size < MIN_POINTS:
            problems.append(f"{path}: {x.size} points{where}: too few to fit, need at least "
                            f"{MIN_POINTS} per temperature")
        for k in np.nonzero(np.diff(x) <= 0)[0]:
            what = "duplicate" if x[k + 1] == x[k] else "not increasing"
            problems.append(f"{path} line {ln[k + 1]}: {names[0]} = {x[k + 1]:g} "
                            f"{_UNITS[names[0]]}{where}: {what} (previous {x[k]:g} at line "
                            f"{ln[k]}); sort the rows, one per {names[0]}")
        curves.append(DMACurve(temp, kind, x, cols[names[1]][sel],
                               cols[names[2]][sel] if kind == "frequency" else None,
                               tuple(int(v) for v in ln)))
    if problems:
        raise FitInputError(problems)
    return sorted(curves, key=lambda c: -math.inf if c.temperature_C is None else c.temperature_C)


# --- Prony identification (NNLS) -------------------------------------------------------

def _tau_grid(log_x: np.ndarray, kind: str, per_decade: float) -> np.ndarray:
    """Relaxation times [s] log-spaced over the data's range: tau from 1/w_max to
    1/w_min (frequency) or t_min to t_max (time), `per_decade` per decade, ends included."""
    if kind == "frequency":
        lo, hi = -log_x.max(), -log_x.min()
    else:
        lo, hi = log_x.min(), log_x.max()
    n = max(int(math.ceil((hi - lo) * per_decade)) + 1, 2)
    return 10.0 ** np.linspace(lo, hi, n)


def _design(x_rad_or_s, kind, taus):
    """Rows of the model, linear in (E_inf, E_1..E_n): storage/E(t) rows and loss rows."""
    if kind == "frequency":
        wt = x_rad_or_s[:, None] * taus[None, :]
        st = np.hstack([np.ones((wt.shape[0], 1)), wt**2 / (1 + wt**2)])
        lo = np.hstack([np.zeros((wt.shape[0], 1)), wt / (1 + wt**2)])
        return st, lo
    st = np.hstack([np.ones((x_rad_or_s.size, 1)), np.exp(-x_rad_or_s[:, None] / taus[None, :])])
    return st, None


def prony_from_dma(kind: str, x, storage, loss=None, *, per_decade: float = 2.0,
                   prune: float = 1e-4, name: str = "layer.normal") -> Prony:
    """Identify a Prony series (no parallel dashpot) from one curve.

    kind "frequency": x = angular frequency w [rad/s], storage E'(w), loss E''(w) [Pa];
    kind "time": x = time t [s], storage = E(t) [Pa], loss None. Non-negative least
    squares in relative residuals (each row divided by its measured value) for E_inf
    and E_i on `_tau_grid` (per_decade times per decade); then the branches whose
    largest relative contribution to any data point is below `prune` are dropped and
    the rest refitted. Returns a `Prony` named `name`.
    """
    from scipy.optimize import nnls

    x = np.asarray(x, float)
    per_decade = check_number("per_decade", per_decade, "1/decade", low=0.0, low_open=True,
                              high=20.0)
    prune = check_number("prune", prune, "", low=0.0, high=0.1)
    log_x = np.log10(x)
    taus = _tau_grid(log_x, kind, per_decade)
    meas = [np.asarray(storage, float)] + ([np.asarray(loss, float)] if kind == "frequency" else [])
    n_data = sum(m.size for m in meas)
    if n_data <= taus.size + 1:
        raise FitInputError([f"too few data: {n_data} values for {taus.size + 1} unknowns "
                             f"(E_inf and {taus.size} relaxation times at per_decade = "
                             f"{per_decade:g}); give more points or a smaller --per-decade"])

    def solve(keep):
        st, lo = _design(x, kind, taus[keep])
        blocks = [st / meas[0][:, None]] + ([lo / meas[1][:, None]] if lo is not None else [])
        A = np.vstack(blocks)
        b = np.ones(A.shape[0])
        scale = np.linalg.norm(A, axis=0)
        scale[scale == 0] = 1.0
        c, _ = nnls(A / scale, b, maxiter=50 * A.shape[1])
        c = c / scale
        contrib = (np.abs(A[:, 1:]) * c[1:]).max(axis=0) if A.shape[1] > 1 else np.zeros(0)
        return c, contrib

    keep = np.arange(taus.size)
    c, contrib = solve(keep)
    small = contrib < prune
    if small.any():
        keep = keep[~small]
        c, _ = solve(keep)
    pos = c[1:] > 0
    E_inf, moduli, tk = _refine(kind, x, meas, c[0], c[1:][pos], taus[keep][pos],
                                (taus[0], taus[-1]))
    merged = _merge(moduli, tk)
    if merged[0].size < moduli.size:   # branches that converged onto one time: one branch
        E_inf, moduli, tk = _refine(kind, x, meas, E_inf, *merged, (taus[0], taus[-1]))
    return Prony(float(E_inf), tuple(float(v) for v in moduli), tuple(float(v) for v in tk),
                 name=name)


MERGE_DECADES = 0.05   # branches closer than this in log10 tau are merged after refining


def _merge(moduli, taus):
    """Adjacent branches (sorted by tau) within MERGE_DECADES merged into one: the
    moduli summed, log tau averaged with the moduli as weights."""
    E, lt = list(moduli), list(np.log10(taus))
    k = 0
    while k < len(E) - 1:
        if lt[k + 1] - lt[k] < MERGE_DECADES:
            s = E[k] + E[k + 1]
            lt[k] = (E[k] * lt[k] + E[k + 1] * lt[k + 1]) / s
            E[k] = s
            del E[k + 1], lt[k + 1]
        else:
            k += 1
    return np.array(E), 10.0 ** np.array(lt)


def _refine(kind, x, meas, E_inf, moduli, taus, tau_range):
    """Nonlinear least squares from the NNLS solution, in ln E_inf (kept 0 when the
    NNLS gave 0), ln E_i and ln tau_i (tau within the grid's range): the grid's
    relaxation times are where the spectrum lies, not where its branches are; a
    branch between two grid times costs an O(grid spacing^2) misfit otherwise.
    Returns (E_inf, E_i, tau_i) sorted by tau, the refinement kept only when it
    lowers the relative misfit."""
    from scipy.optimize import least_squares

    n = taus.size
    if n == 0:
        return E_inf, moduli, taus
    free_inf = E_inf > 0

    def unpack(u):
        Ei = math.exp(u[0]) if free_inf else 0.0
        k = 1 if free_inf else 0
        return Ei, np.exp(u[k:k + n]), np.exp(u[k + n:])

    def resid(u):
        Ei, Em, tm = unpack(u)
        st, lo = _design(x, kind, tm)
        c = np.concatenate([[Ei], Em])
        r = [st @ c / meas[0] - 1]
        if lo is not None:
            r.append(lo @ c / meas[1] - 1)
        return np.concatenate(r)

    head = [np.array([math.log(E_inf) if free_inf else 0.0])][:int(free_inf)]
    u0 = np.concatenate(head + [np.log(moduli), np.log(taus)])
    lo_b = np.concatenate([np.full(int(free_inf) + n, -np.inf), np.full(n, math.log(tau_range[0]))])
    hi_b = np.concatenate([np.full(int(free_inf) + n, np.inf), np.full(n, math.log(tau_range[1]))])
    u0 = np.clip(u0, lo_b + 1e-12, hi_b - 1e-12)
    res = least_squares(resid, u0, bounds=(lo_b, hi_b), method="trf", xtol=1e-12,
                        ftol=1e-12, gtol=1e-12, max_nfev=200 * (2 * n + 1))
    if np.sum(res.fun**2) >= np.sum(resid(u0) ** 2):
        return E_inf, moduli, taus
    Ei, Em, tm = unpack(res.x)
    o = np.argsort(tm)
    return Ei, Em[o], tm[o]


# --- master curve and WLF ------------------------------------------------------------

def _pair_shift(a: DMACurve, b: DMACurve, span: float) -> float:
    """d such that curve b moved by d along log10 x lies on curve a (log moduli vs log
    x, both ways: b's points on a's spline and a's points on b's spline)."""
    from scipy.interpolate import CubicSpline
    from scipy.optimize import minimize_scalar

    def logs(c):
        ys = [np.log10(c.storage)] + ([np.log10(c.loss)] if c.loss is not None else [])
        return [CubicSpline(c.log_x, y) for y in ys], ys

    sa, ya = logs(a)
    sb, yb = logs(b)
    xa, xb = a.log_x, b.log_x

    def cost(d):
        tot, cnt = 0.0, 0
        inb = (xb + d >= xa[0]) & (xb + d <= xa[-1])          # b's points on a's curve
        ina = (xa - d >= xb[0]) & (xa - d <= xb[-1])          # a's points on b's curve
        if inb.sum() < 3 or ina.sum() < 3:
            return math.inf
        for s, y in zip(sa, yb):
            tot += np.sum((s(xb[inb] + d) - y[inb]) ** 2)
            cnt += inb.sum()
        for s, y in zip(sb, ya):
            tot += np.sum((s(xa[ina] - d) - y[ina]) ** 2)
            cnt += ina.sum()
        return tot / cnt

    grid = np.arange(-span, span + 1e-12, 0.02)
    costs = np.array([cost(d) for d in grid])
    if not np.isfinite(costs).any():
        raise FitInputError([f"temperature_C = {a.temperature_C:g} and {b.temperature_C:g}: the "
                             "curves do not overlap (need 3 points of each in the other's "
                             "range at some shift); measure a wider range or closer temperatures"])
    k = int(np.nanargmin(costs))
    lo, hi = grid[max(k - 1, 0)], grid[min(k + 1, grid.size - 1)]
    res = minimize_scalar(cost, bounds=(lo, hi), method="bounded",
                          options=dict(xatol=1e-7))
    return float(res.x) if res.fun <= costs[k] else float(grid[k])


def shift_factors(curves: list[DMACurve], reference_temperature_C: float) -> dict[float, float]:
    """log10 a_T per curve temperature [degC -> -], relative to the curve at the
    reference temperature (which must be one of the curves' temperatures): neighbours
    are shifted onto each other, outward from the reference, and the shifts chained.
    Frequency data: log10 a_T = d (reduced frequency w a_T); time data: log10 a_T = -d."""
    temps = [c.temperature_C for c in curves]
    if reference_temperature_C not in temps:
        raise FitInputError([f"reference_temperature_C = {reference_temperature_C:g} degC: must be "
                             f"one of the data's temperatures ({', '.join(f'{t:g}' for t in temps)})"])
    i0 = temps.index(reference_temperature_C)
    span = max(c.log_x[-1] - c.log_x[0] for c in curves)
    sign = 1.0 if curves[0].kind == "frequency" else -1.0
    d = {i0: 0.0}
    for i in range(i0 + 1, len(curves)):
        d[i] = d[i - 1] + _pair_shift(curves[i - 1], curves[i], span)
    for i in range(i0 - 1, -1, -1):
        d[i] = d[i + 1] + _pair_shift(curves[i + 1], curves[i], span)
    return {temps[i]: sign * d[i] for i in sorted(d)}


def fit_wlf(temperatures_C, log10_a_T, reference_temperature_C: float) -> Shift:
    """WLF constants by least squares on log10 a_T = -C1 dT/(C2 + dT), dT = T - T_ref
    (docs/model.md section 1b); needs at least 3 temperatures. Returns a `Shift`."""
    from scipy.optimize import least_squares

    T = np.asarray(temperatures_C, float)
    y = np.asarray(log10_a_T, float)
    if T.size < 3:
        raise FitInputError([f"{T.size} temperatures: a WLF fit needs at least 3 (or give one "
                             "temperature for a fit without a shift)"])
    dT = T - reference_temperature_C
    c2_min = max(0.0, -dT.min()) + 1e-6
    # start from the linear form -dT/log a = C2/C1 + dT/C1 where it is usable
    nz = np.abs(y) > 1e-9
    x0 = np.array([8.86, max(101.6, c2_min + 1.0)])
    if nz.sum() >= 2:
        slope, icpt = np.polyfit(dT[nz], -dT[nz] / y[nz], 1)
        if slope > 0 and icpt / slope > c2_min:
            x0 = np.array([1 / slope, icpt / slope])
    res = least_squares(lambda p: -p[0] * dT / (p[1] + dT) - y, x0,
                        bounds=([0.0, c2_min], [np.inf, np.inf]), xtol=1e-14, ftol=1e-14,
                        gtol=1e-14)
    return Shift("WLF", reference_temperature_C, C1=float(res.x[0]), C2=float(res.x[1]))


@dataclass(frozen=True)
class DMAFit:
    """The result of `fit_dma`.

    prony: the identified law at the reference temperature; shift: the WLF `Shift` or
    None (one temperature); reference_temperature_C: T_ref or None; log10_a_T: dict
    temperature [degC] -> measured (master-curve) shift log10 a_T; curves: the input;
    rms_rel_error, max_rel_error: relative misfit of the series on the master curve,
    over all points and both moduli [-].
    """

    prony: Prony
    shift: Shift | None
    reference_temperature_C: float | None
    log10_a_T: dict
    curves: tuple
    rms_rel_error: float
    max_rel_error: float

    def master(self):
        """(x_reduced, storage, loss) of all points on the master curve: reduced
        angular frequency w a_T [rad/s] (or reduced time t/a_T [s]), sorted."""
        return _master(self.curves, self.log10_a_T)


def _master(curves, log10_a_T: dict):
    """All curves' points moved onto the master curve (see `DMAFit.master`)."""
    xs, st, lo = [], [], []
    for c in curves:
        la = log10_a_T.get(c.temperature_C, 0.0)
        xs.append(c.log_x + (la if c.kind == "frequency" else -la))
        st.append(c.storage)
        lo.append(c.loss if c.loss is not None else np.full(c.x.size, np.nan))
    x, s, l_ = (np.concatenate(v) for v in (xs, st, lo))
    o = np.argsort(x, kind="stable")
    return 10.0 ** x[o], s[o], l_[o]


def fit_dma(curves: list[DMACurve], *, reference_temperature_C: float | None = None,
            per_decade: float = 2.0, prune: float = 1e-4, name: str = "layer.normal") -> DMAFit:
    """Master curve (several temperatures: horizontal shifts + WLF), then the Prony
    series on it (`prony_from_dma`). The reference temperature defaults to the median
    of the measured temperatures (the nearest measured one)."""
    curves = list(curves)
    temps = [c.temperature_C for c in curves]
    shift, T_ref, logs = None, None, {}
    if len(curves) == 2:
        fit_wlf(temps, [0.0, 0.0], temps[0])      # raises: a WLF fit needs 3 temperatures
    if len(curves) > 1:
        if reference_temperature_C is None:
            med = float(np.median(temps))
            reference_temperature_C = min(temps, key=lambda t: abs(t - med))
        T_ref = float(reference_temperature_C)
        logs = shift_factors(curves, T_ref)
        shift = fit_wlf(list(logs), list(logs.values()), T_ref)
    elif reference_temperature_C is not None and temps[0] is not None \
            and reference_temperature_C != temps[0]:
        raise FitInputError([f"reference_temperature_C = {reference_temperature_C:g} degC: with one "
                             f"temperature ({temps[0]:g} degC) the fit is at that temperature"])
    x, st, lo = _master(curves, logs)
    kind = curves[0].kind
    pr = prony_from_dma(kind, x, st, lo if kind == "frequency" else None,
                        per_decade=per_decade, prune=prune, name=name)
    if kind == "frequency":
        Es, El = pr.complex_modulus(x)
        rel = np.concatenate([Es / st - 1, El / lo - 1])
    else:
        rel = pr.relaxation_modulus(x) / st - 1
    return DMAFit(pr, shift, T_ref, logs, tuple(curves), float(np.sqrt(np.mean(rel**2))),
                  float(np.abs(rel).max()))


# --- TOML ------------------------------------------------------------------------------

def _fmt(v: float) -> str:
    return repr(float(v))


def _prony_table(pr: Prony, key: str) -> list[str]:
    lines = [f"[{key}]", f"equilibrium_modulus_Pa = {_fmt(pr.equilibrium_modulus_Pa)}",
             "moduli_Pa = [" + ", ".join(_fmt(v) for v in pr.moduli_Pa) + "]",
             "relaxation_times_s = [" + ", ".join(_fmt(v) for v in pr.relaxation_times_s) + "]"]
    if pr.viscosity_Pa_s:
        lines.append(f"viscosity_Pa_s = {_fmt(pr.viscosity_Pa_s)}")
    return lines


def layer_toml(normal: Prony | None, shear: Prony | None, shift: Shift | None = None,
               temperature_C: float | None = None, thickness_m: float | None = None,
               comments: tuple[str, ...] = ()) -> str:
    """The scenario's `[layer]`, `[layer.normal]`, `[layer.shear]` and `[layer.shift]`
    tables as TOML text (docs/formats.md), to paste into a scenario."""
    out = [f"# {c}" for c in comments]
    out.append("[layer]")
    if thickness_m is not None:
        out.append(f"thickness_m = {_fmt(thickness_m)}")
    else:
        out.append("# thickness_m = ...  (the coating's thickness [m]: add yours)")
    if shift is not None:
        T = shift.reference_temperature_C if temperature_C is None else temperature_C
        out.append(f"temperature_C = {_fmt(T)}")
    for pr, key in ((normal, "layer.normal"), (shear, "layer.shear")):
        if pr is not None:
            out += [""] + _prony_table(pr, key)
    if shift is not None:
        out += ["", "[layer.shift]", f'model = "{shift.model}"',
                f"reference_temperature_C = {_fmt(shift.reference_temperature_C)}"]
        if shift.model == "WLF":
            out += [f"C1 = {_fmt(shift.C1)}", f"C2 = {_fmt(shift.C2)}"]
        else:
            out.append(f"activation_energy_J_per_mol = {_fmt(shift.activation_energy_J_per_mol)}")
    return "\n".join(out) + "\n"


# --- the inverse problem: rolling friction against speed ---------------------------------

@dataclass(frozen=True)
class RollingData:
    """A measured rolling-friction curve: speed V (n,) [m/s] increasing; mu_R (n,) [-]
    > 0, the rolling friction coefficient m/(w R) (rolling moment per length over load
    times radius, docs/model.md section 3, paper eq. 4.2); contact_width_m (n,) [m]
    (a + b) or None."""

    speed_m_per_s: np.ndarray
    mu_R: np.ndarray
    contact_width_m: np.ndarray | None = None


def read_rolling_csv(path) -> RollingData:
    """A rolling-friction curve from CSV: columns `speed_m_per_s, mu_R` and optionally
    `contact_width_m` (docs/fit.md). Raises `FitInputError` naming every problem."""
    allowed = ("speed_m_per_s", "mu_R", "contact_width_m")
    header, body = _read_table(path, allowed)
    missing = [c for c in allowed[:2] if c not in header]
    if missing:
        raise FitInputError([f"{path}: missing column {c!r} (needed: speed_m_per_s, mu_R; "
                             "optional: contact_width_m)" for c in missing])
    names = tuple(c for c in allowed if c in header)
    problems: list[str] = []
    cols = _columns(path, header, body, names, problems, positive=names)
    if problems:
        raise FitInputError(problems)
    V = cols["speed_m_per_s"]
    if V.size < MIN_ROLLING_POINTS:
        problems.append(f"{path}: {V.size} points: too few to fit two constants with an "
                        f"uncertainty, need at least {MIN_ROLLING_POINTS}")
    lines = [ln for ln, _ in body]
    for k in np.nonzero(np.diff(V) <= 0)[0]:
        what = "duplicate" if V[k + 1] == V[k] else "not increasing"
        problems.append(f"{path} line {lines[k + 1]}: speed_m_per_s = {V[k + 1]:g} m/s: {what} "
                        f"(previous {V[k]:g} at line {lines[k]})")
    if problems:
        raise FitInputError(problems)
    return RollingData(V, cols["mu_R"], cols.get("contact_width_m"))


Model = Callable[[dict, np.ndarray], "tuple[np.ndarray, np.ndarray]"]


def maxwell_rolling_model(problem: Problem, load_N_per_m: float, *, elastic: bool = True,
                          n: int | None = None) -> Model:
    """The paper's Maxwell law as a model for `fit_rolling_friction`.

    Returns model(params, V) -> (mu_R (n,), contact width a + b (n,) [m]) with params
    {"normal_modulus_Pa": lambda_n, "normal_viscosity_Pa_s": eta_n}, through
    `steady.solve_normal` at the groups of eq. 2.1 and 2.3: C = h pi E*/(2 R lambda_n),
    K = h pi E*/(2 V eta_n), W = 2 w/(pi R E*); width = 2 D R. The problem's geometry,
    bodies and layer thickness are used; its layer constants are not (they are the
    start of the fit). elastic=False: rigid bodies, paper eq. 2.5 in closed form
    (`_rigid_mu_R`, which `solve_normal(elastic=False)` reproduces, tested).
    """
    from .normal import DEFAULT_N, solve_normal

    lay = problem.layer           # a Layer or ViscoLayer: only its thickness is used
    if lay is None:
        raise FitInputError(["layer: the base scenario has no layer to fit"])
    w = check_number("normal_load_N_per_m", load_N_per_m, "N/m", low=0.0, low_open=True)
    s = lay.thickness_m * math.pi * problem.E_star / 2.0
    R = problem.radius_m
    W = 2.0 * w / (math.pi * R * problem.E_star)
    n = DEFAULT_N if n is None else n

    def model(params: dict, V: np.ndarray):
        lam, eta = params["normal_modulus_Pa"], params["normal_viscosity_Pa_s"]
        C = s / (R * lam)
        mu, width = [], []
        for v in np.asarray(V, float):
            K = s / (v * eta)
            if elastic:
                sol = solve_normal(K, C, W=W, elastic=True, n=n)
                m, D = sol.mu_R, sol.D
            else:
                m, D = _rigid_mu_R(K, C, W)
            mu.append(m)
            width.append(2.0 * D * R)
        return np.array(mu), np.array(width)

    def diagnose(params: dict, V, mu, width) -> list[str]:
        """The regime of the data: the Deborah number De = C/(K D) = V tau/a (eq. 2.5,
        tau = eta_n/lambda_n, a = width/2) over the speeds. The law acts as a dashpot
        for De << 1 (mu_R depends on eta_n only) and as a spring with a small loss for
        De >> 1 (mu_R fixes a combination of both; the width fixes lambda_n)."""
        tau = params["normal_viscosity_Pa_s"] / params["normal_modulus_Pa"]
        De = np.asarray(V) * tau / (0.5 * np.asarray(width))
        if De.max() < DE_LOW:
            return [f"every speed is in the viscous regime (De = V tau/a from {De.min():.3g} to "
                    f"{De.max():.3g} < {DE_LOW:g}, tau = eta_n/lambda_n = {tau:.3g} s): mu_R "
                    "depends on normal_viscosity_Pa_s only; measure faster, up to De ~ 1 "
                    "(the contact shrinks as the speed rises)"]
        if De.min() > DE_HIGH:
            return [f"every speed is in the elastic regime (De = V tau/a from {De.min():.3g} to "
                    f"{De.max():.3g} > {DE_HIGH:g}, tau = eta_n/lambda_n = {tau:.3g} s): mu_R "
                    "fixes one combination of the constants; give the contact width or measure "
                    f"slower, down to De ~ 1 (V ~ {V[0] / De[0]:.3g} m/s)"]
        return []

    model.diagnose = diagnose
    return model


def _rigid_mu_R(K: float, C: float, W: float) -> tuple[float, float]:
    """(mu_R, D) of the rigid cylinder on the Maxwell layer (paper eq. 2.5) at load W.

    With De = C/(K D), c = coth(1/De) and L = c - De (paper eq. 2.5, docs/model.md
    section 5 item 2),
    P = (D/K)[c + xi - exp(xi/De)/sinh(1/De)] on xi in [-1, 1], so
        I0 = int P dxi = 2 (D/K) L,   I1 = int xi P dxi = 2 (D/K)(1/3 - De c + De^2),
    W = D I0 and M = D^2 (I1 + L I0) (the moment of `solve_normal`), hence
        mu_R = M/W = D (L + (1/3 - De c + De^2)/L).
    For De > 10 the bracket cancels; its series in x = 1/De is used there:
    1/3 - De c + De^2 = x^2/45 - 2 x^4/945 + x^6/4725 - ... . D from W = 2 D^2 L/K by
    brentq in ln D, bracketed below by the viscous and Winkler limits (L <= 1 and
    L <= 1/(3 De) give D >= sqrt(K W/2) and D >= (3 C W/2)^(1/3)).
    """
    from scipy.optimize import brentq

    from .reference import rigid_shift

    def lnW(lnD):
        D = math.exp(lnD)
        return math.log(2.0 * D * D * rigid_shift(K, C, D) / K) - math.log(W)

    lo = math.log(max(math.sqrt(K * W / 2.0), (1.5 * C * W) ** (1.0 / 3.0)))
    hi = lo + 0.5
    while lnW(hi) < 0:
        hi += 0.5
    D = math.exp(brentq(lnW, lo, hi, xtol=1e-15, rtol=1e-14))
    De = C / (K * D)
    L = rigid_shift(K, C, D)
    if De > 10.0:
        x2 = 1.0 / De**2
        bracket = x2 / 45.0 - 2.0 * x2**2 / 945.0 + x2**3 / 4725.0
    else:
        bracket = 1.0 / 3.0 - De / math.tanh(1.0 / De) + De**2
    return D * (L + bracket / L), D


def prony_rolling_model(problem: Problem, load_N_per_m: float, *, elastic: bool = True,
                        n: int | None = None) -> Model:
    """A general (Prony) normal law as a model for `fit_rolling_friction`.

    The base layer's normal law at its temperature (shift applied) keeps its shape; the
    fit scales it: params {"shift_factor": a (every relaxation time, and the parallel
    dashpot's viscosity, times a: time-temperature superposition, e.g. the rig's
    unknown effective temperature), "modulus_scale": k (E_inf, every E_i and the
    parallel viscosity times k)}. Start both at 1. Solved by the general-law steady
    solver `steady.layer_normal.solve_layer_normal` (elastic bodies; elastic=False: the
    rigid cylinder on the Winkler layer in closed form, `steady.reference.rigid_winkler`)
    at V/R and W = 2 w/(pi R E*); width = 2 D R. `law_at(params)` gives the scaled
    `Prony`. The diagnose warns when the measured mu_R is largest at an end of the
    speed range (a solid's mu_R has a peak where the passage time meets a relaxation
    time; on one side of it a and k act nearly as one).
    """
    import dataclasses

    from .layer_normal import solve_layer_normal   # the general-law steady solver
    from .reference import rigid_winkler
    from .normal import DEFAULT_N
    from .params import ViscoLayer

    lay = problem.visco_layer()
    if lay is None:
        raise FitInputError(["layer: the base scenario has no layer to fit"])
    w = check_number("normal_load_N_per_m", load_N_per_m, "N/m", low=0.0, low_open=True)
    R = problem.radius_m
    W = 2.0 * w / (math.pi * R * problem.E_star)
    n = DEFAULT_N if n is None else n
    base = lay.normal

    def law_at(params: dict) -> Prony:
        a, k = params["shift_factor"], params["modulus_scale"]
        return Prony(base.equilibrium_modulus_Pa * k, tuple(E * k for E in base.moduli_Pa),
                     tuple(t * a for t in base.relaxation_times_s),
                     base.viscosity_Pa_s * k * a, name="layer.normal")

    def model(params: dict, V: np.ndarray):
        pr = dataclasses.replace(problem, layer=ViscoLayer(lay.thickness_m, law_at(params),
                                                           lay.shear))
        scaled = pr.scaled_layer()[0]
        mu, width = [], []
        for v in np.asarray(V, float):
            sol = (solve_layer_normal(scaled, v / R, W=W, elastic=True, n=n) if elastic
                   else rigid_winkler(scaled, v / R, W=W))
            mu.append(sol.mu_R)
            width.append(2.0 * sol.D * R)
        return np.array(mu), np.array(width)

    def diagnose(params: dict, V, mu, width) -> list[str]:
        k = int(np.argmax(mu))
        if k in (0, len(V) - 1):
            return [f"the fitted mu_R is largest at the {'lowest' if k == 0 else 'highest'} speed "
                    f"({V[k]:g} m/s): the speed range lies on one side of the mu_R peak, where "
                    "shift_factor and modulus_scale act nearly as one"]
        return []

    model.diagnose = diagnose
    model.law_at = law_at
    return model


DE_LOW, DE_HIGH = 0.1, 10.0   # Deborah numbers bounding the Maxwell law's transition


@dataclass(frozen=True)
class RollingFit:
    """The result of `fit_rolling_friction`.

    names: the fitted parameters; values: dict name -> fitted value (SI);
    rel_std_error: dict name -> standard error of ln(value) (a relative error) [-];
    ci95: dict name -> (low, high), the 95 % confidence interval (Student t on ln value);
    correlation (p, p): of the ln parameters; condition_number: of the Jacobian of the
    residuals with respect to the ln parameters [-]; determined: the best-determined
    combination, exponents per name (sum ln(p_i) e_i is what the data fix best);
    rms_residual: of the residuals ln(model/measured) [-]; dof: data minus parameters;
    mu_R_model, width_model_m: the fitted curves at the data's speeds; warnings.
    """

    names: tuple
    values: dict
    rel_std_error: dict
    ci95: dict
    correlation: np.ndarray
    condition_number: float
    determined: dict
    rms_residual: float
    dof: int
    mu_R_model: np.ndarray
    width_model_m: np.ndarray
    warnings: tuple


COND_LIMIT = 1e3      # Jacobian condition number above which the data cannot separate
CORR_LIMIT = 0.99
REL_SE_LIMIT = 0.5


def fit_rolling_friction(data: RollingData, model: Model, start: dict, *,
                         use_width: bool = True, bounds_decades: float = 6.0) -> RollingFit:
    """Fit the parameters of `model` (pluggable: any model(params, V) -> (mu_R,
    width_m), e.g. `maxwell_rolling_model`) to a measured curve.

    Residuals ln(mu_R model/measured) (and ln(width model/measured) when the data have a
    width and use_width), least squares (scipy.optimize.least_squares, trf) in
    x_i = ln(p_i/start_i), each bounded to +-bounds_decades decades. At the optimum the
    Jacobian J is recomputed by central differences; covariance s^2 (J^T J)^-1 with
    s^2 = SSR/(m - p); standard errors, 95 % intervals (Student t, m - p dof),
    correlations and cond(J). Warnings when the data do not determine the parameters
    (cond(J) > COND_LIMIT, |correlation| > CORR_LIMIT, a relative standard error above
    REL_SE_LIMIT, a parameter at its bound) and those of `model.diagnose(params, V, mu_R,
    width)` when the model has one (the regime of the data, e.g. a speed range on one
    side of the transition).
    """
    from scipy.optimize import least_squares
    from scipy.stats import t as student_t

    names = tuple(start)
    p0 = np.array([check_number(f"start {k}", start[k], "", low=0.0, low_open=True)
                   for k in names])
    V = np.asarray(data.speed_m_per_s, float)
    with_w = use_width and data.contact_width_m is not None
    meas = np.log(data.mu_R)
    if with_w:
        meas = np.concatenate([meas, np.log(data.contact_width_m)])
    m, p = meas.size, len(names)
    if m <= p:
        raise FitInputError([f"too few data: {m} values for {p} parameters ({', '.join(names)}); "
                             "need more speeds"])

    def curves(x):
        mu, wd = model(dict(zip(names, p0 * np.exp(x))), V)
        return mu, wd

    def resid(x):
        mu, wd = curves(x)
        r = np.log(mu)
        if with_w:
            r = np.concatenate([r, np.log(wd)])
        return r - meas

    b = bounds_decades * math.log(10.0)
    res = least_squares(resid, np.zeros(p), bounds=(-b * np.ones(p), b * np.ones(p)),
                        method="trf", diff_step=1e-3, x_scale=1.0, xtol=1e-10, ftol=1e-12,
                        gtol=1e-12, max_nfev=200)
    x = res.x
    h = 1e-3
    J = np.empty((m, p))
    for j in range(p):
        e = np.zeros(p)
        e[j] = h
        J[:, j] = (resid(x + e) - resid(x - e)) / (2 * h)
    r = resid(x)
    dof = m - p
    s2 = float(r @ r) / dof
    U, sv, Vt = np.linalg.svd(J, full_matrices=False)
    cond = float(sv[0] / sv[-1]) if sv[-1] > 0 else math.inf
    warnings = []
    if np.isfinite(cond):
        cov = s2 * (Vt.T / sv**2) @ Vt
        se = np.sqrt(np.diag(cov))
        with np.errstate(invalid="ignore", divide="ignore"):
            corr = cov / np.outer(se, se)
    else:
        se = np.full(p, math.inf)
        corr = np.full((p, p), np.nan)
    tq = float(student_t.ppf(0.975, dof))
    vals = p0 * np.exp(x)
    determined = {k: float(v) for k, v in zip(names, Vt[0] / np.abs(Vt[0]).max())}
    if not res.success:
        warnings.append(f"least squares did not converge: {res.message}")
    if np.any(np.abs(x) > 0.999 * b):
        warnings.append(f"a parameter reached its bound ({bounds_decades:g} decades from the "
                        "start): the data do not determine it")
    if not np.isfinite(cond) or cond > COND_LIMIT:
        comb = " * ".join(f"{k}^{e:.3g}" for k, e in determined.items())
        warnings.append(f"the data cannot separate {', '.join(names)}: cond(J) = {cond:.3g} > "
                        f"{COND_LIMIT:g}; only the combination {comb} is determined")
    offd = np.abs(corr[~np.eye(p, dtype=bool)]) if p > 1 else np.zeros(0)
    if offd.size and (np.nanmax(offd) > CORR_LIMIT or np.isnan(offd).any()):
        warnings.append(f"parameters strongly correlated: |correlation| = {np.nanmax(offd):.4f} > "
                        f"{CORR_LIMIT:g}")
    for k, e in zip(names, se):
        if e > REL_SE_LIMIT:
            warnings.append(f"{k}: relative standard error {e:.3g} > {REL_SE_LIMIT:g}: poorly "
                            "determined")
    mu, wd = curves(x)
    diagnose = getattr(model, "diagnose", None)
    if diagnose is not None:
        warnings += list(diagnose(dict(zip(names, vals)), V, mu, wd))
    return RollingFit(
        names=names, values={k: float(v) for k, v in zip(names, vals)},
        rel_std_error={k: float(e) for k, e in zip(names, se)},
        ci95={k: (float(v * math.exp(-tq * e)), float(v * math.exp(tq * e)))
              for k, v, e in zip(names, vals, se)},
        correlation=corr, condition_number=cond, determined=determined,
        rms_residual=float(np.sqrt(np.mean(r**2))), dof=dof, mu_R_model=mu,
        width_model_m=wd, warnings=tuple(warnings))
