"""The paper's figures (section 5) from the steady solver: PNG plus the data as CSV.

One function per figure; each takes the output folder and returns the paths it
wrote. `FIGURES` maps a figure's name to its function, in the order `write_all`
draws them. All quantities are the paper's dimensionless groups (docs/model.md 3).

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
- mu_R_vs_speed_layers (issue 9, docs/layers.md): rolling friction against speed for
  a Maxwell layer, a standard linear solid and the representative rubber cover at
  20 and 50 degC (WLF), physical inputs (`LAYERS_CASE`): lines from the closed form
  for the rigid roll on the Winkler layer (`reference.rigid_winkler`), markers from
  the solver with the steel bodies' elasticity (`layer_normal`). The solids' bell
  curves against the fluid's monotonic fall.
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
           "fig4a_shear", "fig4b_rolling_friction", "fig2_elasticity_difference",
           "mu_R_vs_speed_layers", "layer_laws", "LAYERS_CASE"]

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


# --- issue 9: rolling friction against speed for several layer laws ---------------------

#: Geometry of the figure (that of scenarios/rubber-roll.toml): steel roll R = 50 mm on a
#: steel base with a 1 mm cover, w = 2000 N/m. The laws share the rubber's equilibrium
#: (5 MPa, solids) and instantaneous (97 MPa) normal moduli.
LAYERS_CASE = dict(radius_m=0.05, thickness_m=1e-3, load_N_per_m=2000.0, steel_E_Pa=210e9,
                   steel_nu=0.3)
LAYERS_SPEEDS = np.logspace(-3, 4, 36)            # V [m/s]
LAYERS_ELASTIC_SPEEDS = np.logspace(-2, 3, 4)     # markers: elastic bodies (n = 6: 4e-8)


def layer_laws():
    """(label, steady.params.Prony normal law at its temperature) for the figure: the
    shared representative rubber (20 degC reference, WLF C1 = 8.86, C2 = 101.6 K; not a
    measured material) at 20 and 50 degC, an SLS (5 MPa + 92 MPa, tau = 1 ms) and a
    Maxwell layer (lambda = 97 MPa, tau = 1 ms)."""
    from .params import Prony, Shift

    rubber = Prony(5e6, (4e6, 8e6, 2e7, 6e7), (1e-2, 1e-3, 1e-4, 1e-5))
    wlf = Shift("WLF", 20.0, C1=8.86, C2=101.6)
    return [("rubber, 20 degC", rubber),
            ("rubber, 50 degC", rubber.shifted(wlf.a_T(50.0))),
            ("SLS (5 + 92 MPa, 1 ms)", Prony(5e6, (9.2e7,), (1e-3,))),
            ("Maxwell (97 MPa, 1 ms)", Prony.maxwell(9.7e7, 9.7e7 * 1e-3))]


def _layers_problem(law):
    from .params import Elastic, Problem, Prony, ViscoLayer

    c = LAYERS_CASE
    steel = Elastic(c["steel_E_Pa"], c["steel_nu"])
    shear = Prony(1.0e6)       # unused by the normal problem
    return Problem(c["radius_m"], steel, steel, ViscoLayer(c["thickness_m"], law, shear), 0.5)


def mu_R_vs_speed_layers(out: Path) -> list[Path]:
    """Rolling friction mu_R = m/(w R) against speed for four layer laws (issue 9).

    CSV rows: law, bodies (rigid: closed form; elastic: solver), V [m/s], mu_R, D, L.
    Points with D = (a+b)/(2R) > 0.1 (beyond the small-contact model: the Maxwell fluid
    at low speed) are left out."""
    from .layer_normal import solve_layer_normal

    plt = _pyplot()
    out = Path(out)
    c = LAYERS_CASE
    fig, ax = plt.subplots(figsize=(6.8, 4.6))
    rows = []
    for (label, law), color in zip(layer_laws(), ("C0", "C1", "C2", "C3")):
        pr = _layers_problem(law)
        normal, _ = pr.scaled_layer()
        W = 2.0 * c["load_N_per_m"] / (math.pi * c["radius_m"] * pr.E_star)
        pts = []
        for V in LAYERS_SPEEDS:
            r = ref.rigid_winkler(normal, V / c["radius_m"], W=W)
            if r.D <= 0.1:
                pts.append((V, r.mu_R))
                rows.append((label, "rigid", V, r.mu_R, r.D, r.L))
        ax.loglog(*np.array(pts).T, color=color, label=label)
        pts = []
        for V in LAYERS_ELASTIC_SPEEDS:
            if ref.rigid_winkler(normal, V / c["radius_m"], W=W).D > 0.1:
                continue
            e = solve_layer_normal(normal, V / c["radius_m"], W=W, n=6)
            pts.append((V, e.mu_R))
            rows.append((label, "elastic", V, e.mu_R, e.D, e.L))
        if pts:
            ax.loglog(*np.array(pts).T, "o", color=color, mfc="none")
    ax.plot([], [], "ko", mfc="none", label="markers: with the steel bodies' elasticity")
    ax.set_xlabel("rolling speed V [m/s]")
    ax.set_ylabel(r"rolling friction $\mu_R = m/(w R)$")
    ax.set_title("steel roll R = 50 mm, 1 mm cover, w = 2000 N/m; lines: rigid roll "
                 "(closed form)", fontsize=9)
    ax.legend(fontsize=8)
    ax.grid(True, which="both", lw=0.3)
    fig.tight_layout()
    png = out / "mu_R_vs_speed_layers.png"
    fig.savefig(png, dpi=120)
    plt.close(fig)
    path = out / "mu_R_vs_speed_layers.csv"
    with open(path, "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(["law", "bodies", "V_m_per_s", "mu_R", "D", "L"])
        for lab, kind, V, mu, D, L in rows:
            w.writerow([lab, kind] + [f"{v:.12g}" for v in (V, mu, D, L)])
    return [png, path]


#: name -> function(out) -> written paths, in drawing order.
FIGURES = {
    "fig2_pressure": fig2_pressure,
    "fig3_contact": fig3_contact,
    "fig4a_shear": fig4a_shear,
    "fig4b_rolling_friction": fig4b_rolling_friction,
    "mu_R_vs_speed_layers": mu_R_vs_speed_layers,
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
