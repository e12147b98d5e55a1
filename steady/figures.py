"""The paper's figures (section 5) from the steady solver: PNG plus the data as CSV.

One function per figure; each takes the output folder and returns the paths it
wrote. `FIGURES` maps a figure's name to its function, in the order `write_all`
draws them. All quantities are the paper's dimensionless groups (MODEL.md 3).

- fig2_pressure: p/p0 against xi for C = 0.1, D = 0.1, K in {0.1, 1, 10}; solid:
  elastic bodies (eq. 2.1), dashed: rigid bodies (eq. 2.5). p0 is the Hertz peak
  pressure of a contact of the SAME SIZE (half-width R D): P0 = D/pi. The paper
  says only "the Hertz maximum contact pressure"; at fixed D (the paper's choice
  for this figure) the same-size Hertz peak is the one scale common to all six
  curves, so they compare directly. (At the same load W instead, each curve would
  have its own scale.)
- fig3_contact: D/D0, L and Delta_max against C/K in [1e-2, 1e2], W = 0.001,
  C in {0.1, 1} (the paper's curves 2 and 1).
- fig4a_shear: q/(mu P0) against xi for the five shear curves of Fig. 4 (C = 0.1,
  K = 1, W = 0.01, mu = 0.1, C1 = 0.1), stick zones as bars (steady.shear).
- fig4b_rolling_friction: mu_R = M/W against C/K, W = 0.001, T = 0, same C values.
"""

from __future__ import annotations

import csv
import functools
import math
from pathlib import Path

import numpy as np

from . import reference as ref
from .normal import solve_normal

__all__ = ["FIGURES", "write_all", "fig2_pressure", "fig3_contact",
           "fig4a_shear", "fig4b_rolling_friction", "fig2_elasticity_difference"]

FIG2_C, FIG2_D, FIG2_K = 0.1, 0.1, (0.1, 1.0, 10.0)
FIG3_W, FIG3_C = 1e-3, (1.0, 0.1)
FIG3_RATIO = np.logspace(-2, 2, 33)          # C/K


def _pyplot():
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    return plt


def _write_csv(path: Path, header: list[str], columns) -> Path:
    rows = np.column_stack([np.asarray(c, float) for c in columns])
    with open(path, "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(header)
        for r in rows:
            w.writerow([f"{v:.12g}" for v in r])
    return path


def fig2_elasticity_difference(K: float, C: float = FIG2_C, D: float = FIG2_D,
                               xi=np.linspace(-1.0, 1.0, 2001)) -> float:
    """max |P_elastic - P_rigid| / max P_elastic at fixed (K, C, D): how much the
    bodies' elasticity changes the pressure (the paper's Fig. 2 claim for K = 10)."""
    P = solve_normal(K, C, D=D).pressure(xi)
    Pr = ref.rigid_pressure(xi, K, C, D)
    return float(np.max(np.abs(P - Pr)) / np.max(P))


def fig2_pressure(out: Path) -> list[Path]:
    """Paper Fig. 2: pressure p/p0 (p0 = Hertz peak at the same size, P0 = D/pi)."""
    plt = _pyplot()
    out = Path(out)
    xi = np.linspace(-1.0, 1.0, 401)
    P0 = FIG2_D / math.pi
    cols, header = [xi], ["xi"]
    fig, ax = plt.subplots(figsize=(6.4, 4.4))
    for K, color in zip(FIG2_K, ("C0", "C1", "C2")):
        pe = solve_normal(K, FIG2_C, D=FIG2_D).pressure(xi) / P0
        pr = ref.rigid_pressure(xi, K, FIG2_C, FIG2_D) / P0
        ax.plot(xi, pe, color=color, label=f"K = {K:g}, elastic bodies (2.1)")
        ax.plot(xi, pr, color=color, ls="--", label=f"K = {K:g}, rigid bodies (2.5)")
        cols += [pe, pr]
        header += [f"p_over_p0_K{K:g}_elastic", f"p_over_p0_K{K:g}_rigid"]
    ax.set_xlabel(r"$\xi$ (trailing edge $-1$, leading edge $+1$)")
    ax.set_ylabel(r"$p/p_0$  ($p_0$: Hertz peak at the same contact size)")
    ax.set_title(f"Fig. 2: C = {FIG2_C:g}, D = {FIG2_D:g}")
    ax.set_xlim(-1, 1)
    ax.set_ylim(bottom=0)
    ax.legend(fontsize=8)
    fig.tight_layout()
    png = out / "fig2_pressure.png"
    fig.savefig(png, dpi=120)
    plt.close(fig)
    return [png, _write_csv(out / "fig2_pressure.csv", header, cols)]


@functools.lru_cache(maxsize=1)
def _fig3_data():
    """Solutions along C/K for each C of Fig. 3 (shared by Figs. 3 and 4b)."""
    data = {}
    for C in FIG3_C:
        sols = [solve_normal(C / r, C, W=FIG3_W) for r in FIG3_RATIO]
        data[C] = dict(D_over_D0=np.array([s.D_over_D0 for s in sols]),
                       L=np.array([s.L for s in sols]),
                       delta_max=np.array([s.delta_max for s in sols]),
                       mu_R=np.array([s.mu_R for s in sols]))
    return data


def fig3_contact(out: Path) -> list[Path]:
    """Paper Fig. 3: D/D0, L and Delta_max against C/K at W = 0.001."""
    plt = _pyplot()
    out = Path(out)
    data = _fig3_data()
    fig, axes = plt.subplots(1, 3, figsize=(12, 3.8))
    keys = (("D_over_D0", r"$D/D_0$"), ("L", r"$L$ (contact shift)"),
            ("delta_max", r"$\Delta_{max}$ (max layer penetration $v_3/R$)"))
    cols, header = [FIG3_RATIO], ["C_over_K"]
    for ax, (key, label) in zip(axes, keys):
        for C in FIG3_C:
            ax.semilogx(FIG3_RATIO, data[C][key], marker=".", label=f"C = {C:g}")
        ax.set_xlabel("C/K")
        ax.set_ylabel(label)
        ax.grid(True, which="both", alpha=0.3)
        ax.legend()
    for C in FIG3_C:
        for key, _ in keys:
            cols.append(data[C][key])
            header.append(f"{key}_C{C:g}")
    fig.suptitle(f"Fig. 3: W = {FIG3_W:g}")
    fig.tight_layout()
    png = out / "fig3_contact.png"
    fig.savefig(png, dpi=120)
    plt.close(fig)
    return [png, _write_csv(out / "fig3_contact.csv", header, cols)]


def fig4b_rolling_friction(out: Path) -> list[Path]:
    """Paper Fig. 4 (rolling friction): mu_R = M/W against C/K, W = 0.001, T = 0."""
    plt = _pyplot()
    out = Path(out)
    data = _fig3_data()
    fig, ax = plt.subplots(figsize=(6.4, 4.4))
    cols, header = [FIG3_RATIO], ["C_over_K"]
    for C in FIG3_C:
        ax.loglog(FIG3_RATIO, data[C]["mu_R"], marker=".", label=f"C = {C:g}")
        cols.append(data[C]["mu_R"])
        header.append(f"mu_R_C{C:g}")
    ax.set_xlabel("C/K")
    ax.set_ylabel(r"$\mu_R = M/W$ (free rolling, T = 0)")
    ax.set_title(f"Rolling friction, W = {FIG3_W:g}")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend()
    fig.tight_layout()
    png = out / "fig4b_rolling_friction.png"
    fig.savefig(png, dpi=120)
    plt.close(fig)
    return [png, _write_csv(out / "fig4b_rolling_friction.csv", header, cols)]


FIG4_SHEAR = dict(K=1.0, C=0.1, W=0.01, mu=0.1, C1=0.1)
#: the paper's Fig. 4 curves: (T/(mu W), theta, beta)
FIG4_CURVES = ((0.6, 0.1, -0.4), (0.8, 1.0, -0.4), (0.8, 0.1, -0.4), (0.8, 0.1, 0.4),
               (1.0, 0.1, -0.4))


def fig4a_shear(out: Path) -> list[Path]:
    """Paper Fig. 4 (shear): q/(mu P0) against xi for the five curves (C = 0.1, K = 1,
    W = 0.01, mu = 0.1, C1 = 0.1), P0 = sqrt(2W)/pi the Hertz peak at the same load;
    the bound mu P dotted, stick zones marked by a bar under each curve
    (steady.shear.solve_shear; docs/shear.md)."""
    from .shear import solve_shear

    plt = _pyplot()
    out = Path(out)
    f = FIG4_SHEAR
    ns = solve_normal(f["K"], f["C"], W=f["W"])
    P0 = math.sqrt(2.0 * f["W"]) / math.pi
    sols = [solve_shear(ns, C1=f["C1"], theta=th, beta=be, mu=f["mu"], T=tr * f["mu"] * f["W"])
            for tr, th, be in FIG4_CURVES]
    xi = sols[0].xi
    fig, ax = plt.subplots(figsize=(7.0, 4.6))
    ax.plot(xi, f["mu"] * sols[0].P / (f["mu"] * P0), color="0.5", ls=":", label=r"$\mu P$")
    cols, header = [xi, sols[0].P / P0], ["xi", "mu_P_over_mu_P0"]
    for i, ((tr, th, be), s) in enumerate(zip(FIG4_CURVES, sols), start=1):
        line, = ax.plot(s.xi, s.q / (f["mu"] * P0),
                        label=f"{i}: T = {tr:g} $\\mu W$, $\\theta$ = {th:g}, $\\beta$ = {be:g}")
        for a, b, k in s.zones:
            if k == "stick":
                ax.plot([a, b], [-0.04 * i] * 2, color=line.get_color(), lw=3)
        cols.append(s.q / (f["mu"] * P0))
        header.append(f"q_over_mu_P0_curve{i}")
    ax.set_xlabel(r"$\xi$ (trailing edge $-1$, leading edge $+1$)")
    ax.set_ylabel(r"$q/(\mu P_0)$ = $\tau/(\mu p_0)$  (bars: stick zones)")
    ax.set_title("Fig. 4: shear, C = 0.1, K = 1, W = 0.01, $\\mu$ = 0.1, $C_1$ = 0.1")
    ax.set_xlim(-1, 1)
    ax.set_ylim(-0.25, None)
    ax.axhline(0.0, color="k", lw=0.5)
    ax.legend(fontsize=7, loc="lower center", bbox_to_anchor=(0.5, 0.2))
    fig.tight_layout()
    png = out / "fig4a_shear.png"
    fig.savefig(png, dpi=120)
    plt.close(fig)
    return [png, _write_csv(out / "fig4a_shear.csv", header, cols)]


#: name -> function(out) -> written paths, in drawing order.
FIGURES = {
    "fig2_pressure": fig2_pressure,
    "fig3_contact": fig3_contact,
    "fig4a_shear": fig4a_shear,
    "fig4b_rolling_friction": fig4b_rolling_friction,
}


def write_all(out, names=None) -> list[Path]:
    """Draw the figures `names` (default: all of `FIGURES`) into folder `out`."""
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    names = list(FIGURES) if names is None else names
    unknown = [n for n in names if n not in FIGURES]
    if unknown:
        raise ValueError(f"figure = {unknown[0]!r}: must be one of {', '.join(FIGURES)}")
    paths = []
    for n in names:
        paths += FIGURES[n](out)
    return paths
