"""Pictures of a sweep file (`viscoroll sweep` output), drawn by `viscoroll plot SWEEP.nc`.

One axis: each variable against it (log x for a speed axis with one sign, as the
rolling-friction curve mu_R(V) is drawn; traction T/(mu w) against creepage for a creepage
axis; mu_R, Delta_max, D on a log scale where they span a decade); with a transient
sweep the steady values are drawn as a wide light line under the end states (their
largest deviation in the legend), and the distances rolled to within 1 % of steady (widths_to_1pct_D, _L, _mu_R) on one
plot. Two or more axes: a map (pcolormesh) of each of D, mu_R, T/(mu w) and, transient,
widths_to_1pct_mu_R over the first two, the other axes at their first value (a positive
quantity over more than a decade on a log colour scale). Variables that are zero or NaN
everywhere are not drawn. Failed points are blank (NaN).
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

__all__ = ["is_sweep_file", "plot_sweep_file", "maybe_plot_sweep"]

_CURVES = ("mu_R", "D", "L", "delta_max", "T_over_muW", "pmax_Pa", "creepage")
_MAPS = ("mu_R", "D", "T_over_muW", "widths_to_1pct_mu_R")
# transient mode: how far each point rolled (contact widths, from full load) before D, L
# and mu_R stayed within 1 % of steady: one plot of the three against a single axis
_APPROACH = ("widths_to_1pct_D", "widths_to_1pct_L", "widths_to_1pct_mu_R")


def is_sweep_file(path) -> bool:
    """True for an HDF5 file written by `transient.sweep` (attribute viscoroll_kind)."""
    import h5py

    try:
        with h5py.File(path, "r") as f:
            kind = f.attrs.get("viscoroll_kind")
    except (OSError, ValueError):
        return False
    return (kind.decode() if isinstance(kind, bytes) else kind) == "sweep"


def _label(key: str, units: str) -> str:
    """An axis label: the variable's key and unit ("[1]" for a number, as the approach
    plot's); a stress in MPa (`_scale`)."""
    if units == "1":
        return f"{key} [1]"
    return f"{key.removesuffix('_Pa')} [MPa]" if units == "Pa" else f"{key} [{units}]"


def _scale(units: str) -> float:
    """The factor from the file's SI values to `_label`'s unit (Pa -> MPa)."""
    return 1e-6 if units == "Pa" else 1.0


# the operating axes by name and symbol (the file's keys are for programs)
_AXIS_NAMES = {"speed_m_per_s": "speed V", "normal_load_N_per_m": "normal load w",
               "creepage": "creepage (V - omega R)/V", "tangential_force_ratio": "Q/(mu w)",
               "tangential_force_N_per_m": "tangential force Q"}


def _axis_name(key: str) -> str:
    """An axis key as a reader names it: 'speed V', or the dotted scenario key."""
    return _AXIS_NAMES.get(key, key)


def _axis_label(key: str, absolute: bool = False) -> str:
    """The axis label with its unit, e.g. 'speed |V| [m/s]', 'layer.thickness_m [m]'."""
    from .sweep import _axis_meta

    name = _axis_name(key)
    if absolute:
        name = name.replace(" V", " |V|")
    return _label(name, _axis_meta(key)[0])


def _edges(x, log: bool) -> np.ndarray:
    """Cell edges (n + 1,) around sorted points x (n,): midpoints, on a log scale where
    log (all x > 0), the end cells as wide as their neighbours (half a unit for one point)."""
    x = np.asarray(x, float)
    u = np.log(x) if log else x
    if u.size == 1:
        e = np.array([u[0] - 0.5, u[0] + 0.5]) if not log else np.array([u[0] - 0.25, u[0] + 0.25])
    else:
        mid = 0.5 * (u[1:] + u[:-1])
        e = np.concatenate([[u[0] - (mid[0] - u[0])], mid, [u[-1] + (u[-1] - mid[-1])]])
    return np.exp(e) if log else e


def _log_axis(key: str, x) -> bool:
    """Whether an axis is drawn on a log scale: a speed of one sign (|V| drawn), or any
    positive axis spanning 30 times or more (a viscosity axis over 1e6..1e8 Pa s was
    linear, its lowest values squeezed into one column: seen on a map)."""
    x = np.asarray(x, float)
    if key == "speed_m_per_s":
        return bool(np.all(x > 0) or np.all(x < 0))
    return bool(x.size > 1 and np.all(x > 0) and x.max() >= 30 * x.min())


def _log_labels(ax) -> None:
    """Tick labels of the figure's log axes spanning a few decades at 1, 2, 3 and 5 times
    a power of ten, as plain numbers, the minor ticks unlabelled (matplotlib labelled
    every minor tick of a one-decade speed axis, overlapping: "3x10^-2 4x10^-2", a new
    user). Wider axes keep matplotlib's decades."""
    from matplotlib.ticker import FixedLocator, FuncFormatter, NullFormatter

    for axis, scale in ((ax.xaxis, ax.get_xscale()), (ax.yaxis, ax.get_yscale())):
        if scale != "log":
            continue
        lo, hi = sorted(axis.get_view_interval())
        if not (lo > 0 and np.log10(hi / lo) < 2.5):
            continue
        # fewer multiples the wider the axis (1, 2, 3, 5 over 1.9 decades of loads,
        # labelled "2e+04 3e+04 5e+04", ran together on a map: a new user)
        decades = np.log10(hi / lo)
        mults = (1, 2, 3, 5) if decades < 1.0 else (1, 2, 5) if decades < 1.5 else (1, 3)
        ticks = [m * 10.0 ** k for k in range(int(np.floor(np.log10(lo))), int(np.ceil(np.log10(hi))) + 1)
                 for m in mults if lo <= m * 10.0 ** k <= hi]
        if len(ticks) < 2:
            continue
        axis.set_major_locator(FixedLocator(ticks))
        axis.set_major_formatter(FuncFormatter(lambda v, _: f"{v:.3g}"))
        axis.set_minor_formatter(NullFormatter())


def _save(plt, fig, path: Path) -> Path:
    """Lay out, write (PNG, 110 dpi) and close one figure; returns its path."""
    for ax in fig.axes:
        if not hasattr(ax, "get_xscale") or ax.get_label() == "<colorbar>":
            continue
        _log_labels(ax)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def _informative(v) -> bool:
    """Whether a variable's finished values say anything: not all NaN, not all zero (a
    free-rolling sweep's T/(mu w) and creepage are drawn no more)."""
    f = np.asarray(v)[np.isfinite(v)]
    return f.size > 0 and bool(np.any(f != 0.0))


def _roundoff_of_zero(v, steady) -> bool:
    """Whether a transient curve is the round-off of a zero: its steady values all zero
    to 1e-12 and its own below 1e-9 (L and mu_R of a bare contact: 1e-9 and 5e-13 drawn
    as curves, an independent review)."""
    if steady is None:
        return False
    s, f = np.asarray(steady)[np.isfinite(steady)], np.asarray(v)[np.isfinite(v)]
    return bool(s.size and np.all(np.abs(s) <= 1e-12) and np.all(np.abs(f) <= 1e-9))


def plot_sweep_file(path, out) -> list[Path]:
    """Write the PNGs of a sweep file into folder ``out`` (created); returns their paths."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from .sweep import SWEEP_VARIABLES, _axis_meta, read_sweep

    res = read_sweep(path)
    n_done = int(np.sum(res.status == 1))
    if n_done < res.status.size:  # a sweep in progress, killed, or with failed points
        print(f"viscoroll plot: warning: {path}: {n_done} of {res.status.size} points "
              f"finished ok ({int(np.sum(res.status == 2))} failed, "
              f"{int(np.sum(res.status == 0))} pending); the others are left blank",
              file=sys.stderr)
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    meta = SWEEP_VARIABLES[res.mode]
    ok = res.status == 1
    var = {k: np.where(ok, v, np.nan) for k, v in res.variables.items()}
    written = []
    keys = [k for k, _ in res.axes]
    if len(keys) == 0:
        return written
    if len(keys) == 1:
        key, x = res.axes[0]
        logx = _log_axis(key, x)
        names = [n for n in _CURVES if n in var and n != key and _informative(var[n])
                 and not _roundoff_of_zero(var[n], var.get(f"{n}_steady"))]
        for name in names:
            fig, ax = plt.subplots(figsize=(6.5, 4.2))
            f = _scale(meta[name][0])
            y = var[name] * f
            xs = np.abs(x) if logx else x
            label = "transient end state" if res.mode == "transient" else "steady"
            if f"{name}_steady" in var:
                # the steady curve under the end states, wide and light: the two agree to a
                # percent, and a dashed line drawn over them was hidden (a new user)
                ys = var[f"{name}_steady"] * f
                ax.plot(xs, ys, "-", color="0.6", lw=4, alpha=0.6, label="steady (moving frame)")
                # the largest deviation against the curve's size (a point-wise ratio is
                # meaningless where the steady value is near zero: L of a bare contact)
                both = np.isfinite(y) & np.isfinite(ys)
                size = np.max(np.abs(ys[both])) if both.any() else 0.0
                if size > 0:
                    dev = np.max(np.abs(y[both] - ys[both])) / size
                    label += f" (largest deviation {100 * dev:.2g} % of its largest value)"
            ax.plot(xs, y, "o-", ms=4, lw=1, label=label)
            if logx:
                ax.set_xscale("log")
            pos = y[np.isfinite(y)]
            if name in ("mu_R", "delta_max", "D") and pos.size and np.all(pos > 0) and pos.max() >= 10 * pos.min():
                ax.set_yscale("log")   # over a decade or more (Delta_max: 50 times, squashed)
            ax.set_xlabel(_axis_label(key, absolute=logx))
            ax.set_ylabel(_label(name, meta[name][0]))
            ax.set_title(f"{meta[name][1]} against {_axis_name(key)}")
            ax.grid(True, which="both", alpha=0.3)
            ax.legend(fontsize=8)
            written.append(_save(plt, fig, out / f"sweep_{name}_vs_{key}.png"))
        approach = [n for n in _APPROACH if n in var and _informative(var[n])]
        if approach:  # the start-up's distance to steady (a headline question of sweeps)
            fig, ax = plt.subplots(figsize=(6.5, 4.2))
            xs = np.abs(x) if logx else x
            for n, mark in zip(approach, "osd"):
                q = n.replace("widths_to_1pct_", "")
                ax.plot(xs, var[n], f"{mark}-", label=q + (" (within 0.01)" if q == "L" else " (within 1 %)"))
            if logx:
                ax.set_xscale("log")
            ax.set_xlabel(_axis_label(key, absolute=logx))
            ax.set_ylabel("contact widths rolled [1]")
            ax.set_title(f"distance rolled from full load to steady (D, mu_R: 1 %; L: 0.01), "
                         f"against {_axis_name(key)}", fontsize=10)
            ax.grid(True, which="both", alpha=0.3)
            ax.legend(fontsize=8)
            written.append(_save(plt, fig, out / f"sweep_widths_to_1pct_vs_{key}.png"))
        return written
    (k1, x1), (k2, x2) = res.axes[0], res.axes[1]
    sel = (slice(None), slice(None)) + (0,) * (len(keys) - 2)
    log1 = _log_axis(k1, x1) and np.all(x1 > 0)
    log2 = _log_axis(k2, x2) and np.all(x2 > 0)
    for name in _MAPS:
        if name not in var or not _informative(var[name][sel]):
            continue
        z = var[name][sel] * _scale(meta[name][0])
        fig, ax = plt.subplots(figsize=(6.5, 4.8))
        # a positive quantity spanning more than a decade on a log colour scale (a new
        # user's mu_R map over 5e-4..0.09 was one dark colour on a linear one)
        zf = z[np.isfinite(z)]
        norm = (matplotlib.colors.LogNorm(vmin=zf.min(), vmax=zf.max())
                if zf.size and zf.min() > 0 and zf.max() > 10 * zf.min() else None)
        # cell edges midway between the points, on the axis' own scale (geometric means
        # on a log axis: linear midpoints squeezed the lowest speed's row to a sliver)
        mesh = ax.pcolormesh(_edges(x2, log2), _edges(x1, log1), z, shading="flat", norm=norm)
        fig.colorbar(mesh, ax=ax, label=_label(name, meta[name][0]))
        if log1:
            ax.set_yscale("log")
        if log2:
            ax.set_xscale("log")
        ax.set_xlabel(_axis_label(k2))
        ax.set_ylabel(_axis_label(k1))
        rest = ", ".join(f"{_axis_name(k)} = {v[0]:g}" for k, v in res.axes[2:])
        ax.set_title(f"{meta[name][1]}" + (f" ({rest})" if rest else ""))
        written.append(_save(plt, fig, out / f"sweep_{name}_map_{k1}_{k2}.png"))
    if "creepage" in keys and "T_over_muW" in var:  # traction curves, one per other value
        j = keys.index("creepage")
        other = [i for i in range(len(keys)) if i != j][0]
        fig, ax = plt.subplots(figsize=(6.5, 4.2))
        for i, v in enumerate(res.axes[other][1]):
            idx = [0] * len(keys)
            idx[other] = i
            idx[j] = slice(None)
            ax.plot(res.axes[j][1], var["T_over_muW"][tuple(idx)], "o-",
                    label=f"{_axis_name(keys[other])} = {v:g} {_axis_meta(keys[other])[0]}")
        ax.set_xlabel("creepage (V - omega R)/V [1]")
        ax.set_ylabel("Q/(mu w) [1]")
        ax.set_title("traction against creepage")
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize=7)
        written.append(_save(plt, fig, out / "sweep_traction_vs_creepage.png"))
    return written


def maybe_plot_sweep(path, out) -> bool:
    """`viscoroll plot`'s hook: for a sweep file, draw it, print the paths and return
    True; False for anything else (a run file)."""
    if not is_sweep_file(path):
        return False
    for p in plot_sweep_file(path, out):
        print(p)
    return True
