"""Closed forms and scenario texts for the general layer law (issue 9) in the tests.

Rigid cylinder rolling on a Winkler layer of a general Prony law (docs/model.md
section 1b), steady, in the moving frame x = X - X_c (scaled by R, rolling in +x:
material enters at the leading edge b and leaves at -a), scaled units of
`steady.params.ScaledProny`. Inside the contact the layer's strain is
eps = delta - x^2/2 with eps(b) = 0 (virgin material enters), so delta = b^2/2, and
the strain rate at a material point is d/dt = -v d/dx (v = V/R [1/s]). Each branch
dS/dt + S/tau = e d(eps)/dt becomes S' - S/l = e eps' (l = v tau, a length over R)
with S(b) = 0, whose solution is

    S(x) = e l [x + l - (b + l) exp(-(b - x)/l)],

and the parallel dashpot gives visc d(eps)/dt = visc v x (a jump visc v b at the
inlet). So

    P(x) = e_inf (b^2 - x^2)/2 + sum_i S_i(x) + visc v x   on [-a, b],

with the trailing edge where the pressure vanishes, P(-a) = 0, and the load
W = int P dx fixing b; mu_R = M/W with M = int x P dx (paper eq. 4.1 with T = 0).
Maxwell (e_inf = 0, one branch e = 1/C, l = C/K): the paper's eq. 2.5
(tested against `steady.reference.rigid_pressure`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.optimize import brentq

from transient_cases import E, E_STAR, H, NU, R, load_of, toml_value


@dataclass(frozen=True)
class Law:
    """A scaled law: e_inf [-], e, tau [s] (tuples), visc [s]."""

    e_inf: float = 0.0
    e: tuple = ()
    tau: tuple = ()
    visc: float = 0.0


def branch_stress(x, b, e, ell):
    """S(x) = e l [x + l - (b + l) exp(-(b - x)/l)], written without cancellation
    for l >> b: x - b + (b + l)(1 - exp(-u)), u = (b - x)/l."""
    u = (b - x) / ell
    return e * ell * ((x - b) - (b + ell) * np.expm1(-u))


def rigid_pressure(x, law: Law, v: float, b: float):
    """P(x) of the module docstring (no cut at -a), x scaled by R; v = V/R [1/s]."""
    x = np.asarray(x, float)
    P = 0.5 * law.e_inf * (b * b - x * x) + law.visc * v * x
    for e, tau in zip(law.e, law.tau):
        P = P + branch_stress(x, b, e, v * tau)
    return P


@dataclass(frozen=True)
class Rolling:
    b: float
    a: float
    W: float
    M: float

    @property
    def D(self) -> float:
        return 0.5 * (self.a + self.b)

    @property
    def mu_R(self) -> float:
        return self.M / self.W


def _moments(law: Law, v: float, b: float, a: float):
    """(int P dx, int x P dx) over [-a, b], in closed form: with E = exp(-(a+b)/l),
    int exp(-(b-x)/l) dx = l (1 - E), int x exp(-(b-x)/l) dx = l b - l^2 + (l a + l^2) E."""
    W = law.e_inf * (b * b * (a + b) / 2 - (b**3 + a**3) / 6) + law.visc * v * (b * b - a * a) / 2
    M = (law.e_inf * (b * b * (b * b - a * a) / 4 - (b**4 - a**4) / 8)
         + law.visc * v * (b**3 + a**3) / 3)
    for e, tau in zip(law.e, law.tau):
        ell = v * tau
        one_m_E = -math.expm1(-(a + b) / ell)
        E = 1.0 - one_m_E
        W += e * ell * ((b * b - a * a) / 2 + ell * (a + b) - (b + ell) * ell * one_m_E)
        J1 = ell * b - ell * ell + (ell * a + ell * ell) * E
        M += e * ell * ((b**3 + a**3) / 3 + ell * (b * b - a * a) / 2 - (b + ell) * J1)
    return W, M


def rigid_rolling(law: Law, v: float, W: float) -> Rolling:
    """The steady rigid rolling contact at load W (module docstring)."""

    def trailing(b):
        f = lambda a: float(rigid_pressure(-a, law, v, b))
        if f(1e-12 * b) <= 0:
            return 0.0
        hi = b
        while f(hi) > 0:
            hi *= 2
        return brentq(f, 1e-12 * b, hi, xtol=1e-15 * b, rtol=1e-15)

    load = lambda b: _moments(law, v, b, trailing(b))[0]
    lo, hi = 1e-6, 1e-3
    while load(hi) < W:
        hi *= 2
    b = brentq(lambda b: load(b) - W, lo, hi, xtol=1e-16, rtol=1e-14)
    a = trailing(b)
    Wb, M = _moments(law, v, b, a)
    return Rolling(b=b, a=a, W=Wb, M=M)


def layer_scale_Pa() -> float:
    """s = h pi E*/(2R) [Pa]: E = e s (steady.params.ScaledProny)."""
    return 0.5 * H * math.pi * E_STAR / R


def law_tables(law: Law) -> list[str]:
    """The [layer.normal] and [layer.shear] TOML tables of a scaled law (the same in both
    directions)."""
    s = layer_scale_Pa()
    out = []
    for d in ("normal", "shear"):
        out += [f"[layer.{d}]", f"equilibrium_modulus_Pa = {toml_value(law.e_inf * s)}",
                f"moduli_Pa = {toml_value([x * s for x in law.e])}",
                f"relaxation_times_s = {toml_value([float(t) for t in law.tau])}",
                f"viscosity_Pa_s = {toml_value(law.visc * s)}"]
    return out


def general_text(law: Law, *, time_s, load_W, velocity, slip, numerics=None, output=None,
                 mu=0.0, extra_layer=()) -> str:
    """A scenario with the general law in both directions (steel-like bodies and the
    thickness of tests/transient_cases.py)."""
    lines = ["[cylinder]", f"radius_m = {R}", f"youngs_modulus_Pa = {E}", f"poisson_ratio = {NU}",
             "[base]", f"youngs_modulus_Pa = {E}", f"poisson_ratio = {NU}",
             "[layer]", f"thickness_m = {H}", *extra_layer, *law_tables(law),
             "[friction]", f"coefficient = {mu}", "[motion]",
             f"time_s = {toml_value([float(t) for t in time_s])}",
             f"normal_load_N_per_m = {toml_value([load_of(w) for w in load_W])}",
             f"velocity_m_per_s = {toml_value([float(v) for v in velocity])}",
             f"slip_velocity_m_per_s = {toml_value([float(c) for c in slip])}"]
    output = dict(chunk_steps=64, field_interval_s=float(time_s[-1])) if output is None else output
    for name, table in (("numerics", numerics), ("output", output)):
        if table:
            lines.append(f"[{name}]")
            lines += [f"{k} = {toml_value(v)}" for k, v in table.items()]
    return "\n".join(lines) + "\n"


def rolling_general_text(law: Law, W: float, *, widths: float, D_guess: float, V: float = 0.1,
                         ramp_widths: float = 1.0, **kw) -> str:
    """Constant speed V from t = 0; the load ramps up over ramp_widths contact widths
    of travel, then the cylinder rolls `widths` contact widths (2a = 2 D_guess R)."""
    t1 = ramp_widths * 2 * D_guess * R / V
    t2 = t1 + widths * 2 * D_guess * R / V
    kw.setdefault("output", dict(chunk_steps=64, field_interval_s=t2))
    return general_text(law, time_s=[0.0, t1, t2], load_W=[0.0, W, W], velocity=[V, V, V],
                        slip=[0.0, 0.0, 0.0], **kw)
