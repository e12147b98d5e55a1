"""The steady reference at an operating point: one home for what a transient run, a check,
a study, a plot or a sweep compares with.

Given a `steady.params.Problem`, a speed V [m/s] (signed: V < 0 is mirrored into the
paper's moving frame, rolling in +x), a load w [N/m] and at most one tangential control
(a force Q [N/m], a force ratio Q/(mu w), a creepage delta = (V - omega R)/V, or a slip
velocity V - omega R [m/s]; none: free rolling), `operating_point` solves the normal
problem (paper eqs. 2.1-2.4, `steady.solve_normal`) and, with friction, the shear problem
(eqs. 3.2-3.5, `steady.solve_shear`), and returns the quantities in the paper's scaled
units (docs/model.md section 3) and in SI. A general layer law (a Prony series per
direction, docs/model.md section 1b; `Problem.is_maxwell` False) goes through the
general-law solvers instead: `steady.layer_normal.solve_layer_normal` for the normal
problem and `steady.solve_shear(..., law=, V_over_R_per_s=)` (the shear law's creep
compliance) for the shear; the paper's groups K, C, K1, C1 do not exist then
(``groups`` is None) and everything else is the same.

Conventions (docs/model.md sections 2-3):
  - scaled: lengths over R, P = 2p/(pi E*), W = 2w/(pi R E*), T = 2Q/(pi R E*),
    M = 2m/(pi E* R^2); the paper's frame (rolling in +x): for V < 0 the problem is
    mirrored, x -> -x, so T_paper = sgn(V) Q/(pi R E*/2) and M in the rolling sense.
  - creepage delta = (V - omega R)/V: the same in both frames (mirror-invariant).
  - the moment with traction: M = D^2 int (xi + L) P dxi - T (eq. 4.1) and the rolling
    friction coefficient mu_R = M/W (eq. 4.2): `rolling_friction`, the one place.
  - the layer's normal penetration v3/R = C P + z_n/R (eq. 1.7, docs/model.md section 3):
    `layer_penetration`, the one place; Delta_max is its maximum over the contact.
    For a general law C is the instantaneous compliance 1/(e_inf + sum e_i) and z_n the
    compression beyond it (what a run file stores as ``dashpot_normal_m``):
    `layer_compliance` gives C for either law.
  - full sliding: |Q| >= mu w under force control (T = mu W sgn Q, creepage undefined:
    NaN) or |delta| >= 1 under slip control (a locked or counter-rotating cylinder;
    T = mu W sgn delta); below |delta| = 1 the shear solver itself finds full sliding
    past the full-sliding creepage.
  - SI outputs are in the fixed sense of a run file: contact edges relative to the
    cylinder's centre [m] (left < right), Q [N/m] positive in +X, m [N m/m] = sgn(V) M
    times pi E* R^2/2, mu_R_fixed = sgn(V) mu_R.

Numpy/scipy only; never imports `transient`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from .layer_normal import LayerNormalSolution, solve_layer_normal
from .normal import NormalSolution, solve_normal
from .params import Groups, Problem, check_number
from .shear import ShearSolution, solve_shear

__all__ = ["OperatingPoint", "operating_point", "rolling_friction", "layer_penetration",
           "max_layer_penetration", "layer_compliance", "CONTROLS"]

# the tangential controls `operating_point` accepts (keyword: meaning [unit])
CONTROLS = {
    "tangential_force_N_per_m": "force Q the cylinder exerts on the base, +X [N/m]",
    "tangential_force_ratio": "Q/(mu w) [-], in [-1, 1] below full sliding",
    "creepage": "(V - omega R)/V [-]",
    "slip_velocity_m_per_s": "V - omega R [m/s]",
}


def rolling_friction(M_pressure: float, T: float, W: float) -> float:
    """mu_R = M/W with M = M_pressure - T (paper eqs. 4.1-4.2), scaled, paper's frame.

    M_pressure = D^2 int (xi + L) P dxi (the pressure's moment about the centre), T the
    scaled tangential force, W > 0 the scaled load.
    """
    return (M_pressure - T) / W


def layer_penetration(C, P, z_n):
    """v3/R = C P + z_n/R (eq. 1.7; docs/model.md section 3): the layer's normal
    compression over R, from the scaled pressure P and the dashpot displacement over R
    (arrays of one shape, or scalars)."""
    return C * np.asarray(P) + np.asarray(z_n)


def layer_compliance(problem: Problem) -> float:
    """C [-] of `layer_penetration` for the problem's layer: the paper's C = h pi E*/(2 R
    lambda_n) (eq. 2.1, `Problem.rates`) for a Maxwell layer, the instantaneous (glassy)
    compliance 1/(e_inf + sum e_i) of the scaled normal law for a general one
    (docs/model.md section 1b: the transient's ``dashpot_normal_m`` is the compression
    beyond it); 0 with a parallel dashpot (no instantaneous response) or no layer."""
    if problem.layer is None:
        return 0.0
    if problem.is_maxwell:
        return problem.rates()["C"]
    law = problem.scaled_layer()[0]
    E = law.e_inf + sum(law.e)
    return 1.0 / E if E > 0 and law.visc == 0 else 0.0


def max_layer_penetration(C, P, z_n, axis=-1):
    """Delta_max = max of `layer_penetration` over the contact (P > 0), along ``axis``;
    -inf where there is no contact."""
    P = np.asarray(P)
    return np.max(np.where(P > 0, layer_penetration(C, P, z_n), -np.inf), axis=axis)


@dataclass(frozen=True)
class OperatingPoint:
    """The steady solution at one operating point (module docstring for conventions).

    Inputs: velocity_m_per_s (signed), normal_load_N_per_m, control ("free", "force",
    "ratio", "creepage" or "slip") and control_value (in its unit).
    law: "none", "maxwell" (the paper's) or "prony" (a general law); W = 2w/(pi R E*),
    mu: the friction coefficient.
    Scaled, paper's frame: D = (a + b)/(2R), L = (b - a)/(a + b), delta_max (max v3/R),
    M_pressure = D^2 int (xi + L) P, T, T_over_muW (NaN when mu = 0), creepage
    (NaN when undefined: full sliding under force control, or mu = 0 without a given
    creepage), M = M_pressure - T, mu_R = M/W. full_sliding: bool.
    SI, fixed sense: contact_left_m, contact_right_m (relative to the centre), pmax_Pa,
    tangential_force_N_per_m, moment_N, slip_velocity_m_per_s (NaN when creepage is).
    groups: the `Groups` used (None for a general law: no K, C, K1, C1); normal: the
    `NormalSolution` (a `LayerNormalSolution` for a general law), shear: the
    `ShearSolution` (None without one);
    notes: what was not computed and why.
    """

    velocity_m_per_s: float
    normal_load_N_per_m: float
    control: str
    control_value: float
    law: str
    W: float
    mu: float
    groups: Groups | None
    D: float
    L: float
    delta_max: float
    M_pressure: float
    T: float
    T_over_muW: float
    creepage: float
    M: float
    mu_R: float
    full_sliding: bool
    contact_left_m: float
    contact_right_m: float
    pmax_Pa: float
    tangential_force_N_per_m: float
    moment_N: float
    slip_velocity_m_per_s: float
    normal: NormalSolution | LayerNormalSolution = field(repr=False)
    shear: ShearSolution | None = field(repr=False, default=None)
    notes: tuple = ()

    @property
    def sign(self) -> float:
        """+1 for V > 0, -1 for V < 0 (the mirror of the paper's frame)."""
        return 1.0 if self.velocity_m_per_s > 0 else -1.0

    def as_dict(self) -> dict:
        """The scalar results (no arrays, no solutions) as a dict of floats/str/bool."""
        skip = {"normal", "shear", "groups", "notes"}
        out = {k: getattr(self, k) for k in self.__dataclass_fields__ if k not in skip}
        out["notes"] = list(self.notes)
        return out


def _control(kw: dict) -> tuple[str, float]:
    given = {k: v for k, v in kw.items() if v is not None}
    if len(given) > 1:
        raise ValueError("operating_point: give at most one tangential control of "
                         f"{', '.join(CONTROLS)}; got {', '.join(given)}")
    if not given:
        return "free", 0.0
    (key, value), = given.items()
    unit = {"tangential_force_N_per_m": "N/m", "slip_velocity_m_per_s": "m/s"}.get(key, "")
    value = check_number(key, value, unit)
    return {"tangential_force_N_per_m": "force", "tangential_force_ratio": "ratio",
            "creepage": "creepage", "slip_velocity_m_per_s": "slip"}[key], value


def operating_point(problem: Problem, velocity_m_per_s: float, normal_load_N_per_m: float, *,
                    tangential_force_N_per_m: float | None = None,
                    tangential_force_ratio: float | None = None,
                    creepage: float | None = None,
                    slip_velocity_m_per_s: float | None = None,
                    shear_n: int | None = None, shear: bool = True) -> OperatingPoint:
    """The steady solution at speed V [m/s] (non-zero, signed), load w > 0 [N/m] and at
    most one tangential control (module docstring; none: free rolling, Q = 0).

    shear_n: cells of the shear solver (default `steady.shear.N_DEFAULT`).
    shear: False skips the shear solve where the force is known without it (free
    rolling or force control; D, L, Delta_max, T and mu_R are the same): creepage NaN.
    Raises ValueError naming the bad input, or when a solver fails.
    """
    V = check_number("velocity_m_per_s", velocity_m_per_s, "m/s")
    if V == 0.0:
        raise ValueError("velocity_m_per_s = 0 m/s: the steady (moving-frame) solution "
                         "needs a non-zero speed")
    w = check_number("normal_load_N_per_m", normal_load_N_per_m, "N/m", low=0.0, low_open=True)
    kind, value = _control(dict(tangential_force_N_per_m=tangential_force_N_per_m,
                                tangential_force_ratio=tangential_force_ratio,
                                creepage=creepage, slip_velocity_m_per_s=slip_velocity_m_per_s))
    sgn = 1.0 if V > 0 else -1.0
    p = problem
    shear_kw = {} if shear_n is None else dict(n=shear_n)
    if p.is_maxwell:
        g = p.groups(velocity_m_per_s=abs(V), normal_load_N_per_m=w)
        W, mu = g.W, g.mu
        law = "none" if p.layer is None else "maxwell"
        sol = solve_normal(g.K, g.C, W)
        shear_kw.update(C1=g.C1, K1=g.K1, beta=g.beta, mu=mu)
    else:  # a general law: docs/model.md section 1b, the general-law solvers
        g, law = None, "prony"
        W, mu = w / p.force_scale_N_per_m, p.friction_coefficient
        law_n, law_s = p.scaled_layer()
        vr = abs(V) / p.radius_m
        sol = solve_layer_normal(law_n, vr, W=W)
        shear_kw.update(law=law_s, V_over_R_per_s=vr, beta=p.beta, mu=mu)
    muW = mu * W
    notes = []
    # the control in the paper's frame: T (scaled force) or delta (creepage)
    T_given = delta = None
    if kind == "force":
        T_given = sgn * value / p.force_scale_N_per_m
    elif kind == "ratio":
        T_given = sgn * value * muW
    elif kind == "creepage":
        delta = value
    elif kind == "slip":
        delta = value / V
    sh = None
    full = False
    if mu == 0.0:
        T = 0.0
        if T_given not in (None, 0.0):
            notes.append("mu = 0: no tangential force can be carried (T = 0)")
            full = True
        delta_out = math.nan if delta is None else delta
    elif kind in ("free", "force", "ratio"):
        T = 0.0 if T_given is None else T_given
        if abs(T) >= muW * (1.0 - 1e-12):
            T, full, delta_out = math.copysign(muW, T), True, math.nan
            notes.append("full sliding (|Q| >= mu w): creepage undefined")
        elif not shear:
            delta_out = math.nan
            notes.append("shear not solved (shear=False): creepage not computed")
        else:
            sh = solve_shear(sol, T=T, **shear_kw)
            delta_out = float(sh.delta)
    else:
        delta_out = delta
        if abs(delta) >= 1.0:  # a locked or counter-rotating cylinder slides fully
            T, full = math.copysign(muW, delta), True
            notes.append("full sliding (|delta| >= 1)")
        else:
            sh = solve_shear(sol, delta=delta, **shear_kw)
            T = float(sh.T)
            full = abs(T) >= muW * (1.0 - 1e-9)
    mu_R = rolling_friction(sol.M, T, W)
    R = p.radius_m
    xi = np.linspace(-1.0, 1.0, 2001)
    pmax = p.stress_scale_Pa * float(max(np.max(sol.pressure(xi)), np.max(sol.P)))
    edges = sorted((sgn * R * sol.x_trailing, sgn * R * sol.x_leading))
    return OperatingPoint(
        velocity_m_per_s=V, normal_load_N_per_m=w, control=kind, control_value=value,
        law=law, W=W, mu=mu, groups=g, D=sol.D, L=sol.L, delta_max=sol.delta_max, M_pressure=sol.M, T=T,
        T_over_muW=T / muW if muW > 0 else math.nan, creepage=delta_out,
        M=sol.M - T, mu_R=mu_R, full_sliding=bool(full),
        contact_left_m=edges[0], contact_right_m=edges[1], pmax_Pa=pmax,
        tangential_force_N_per_m=sgn * T * p.force_scale_N_per_m,
        moment_N=sgn * (sol.M - T) * p.moment_scale_N,
        slip_velocity_m_per_s=delta_out * V, normal=sol, shear=sh, notes=tuple(notes))
