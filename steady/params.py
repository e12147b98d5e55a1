"""The problem's parameters and their nondimensionalisation: the one home of both.

Dimensional inputs are SI (Pa, m, Pa s, N/m, m/s). The paper's groups
(docs/model.md section 3, paper eqs. 2.1, 3.1, 3.3) are computed here and nowhere else;
`transient` imports them.

    1/E*  = (1-nu1^2)/E1 + (1-nu2^2)/E2                         [1/Pa]
    k_i   = (1-2 nu_i)(1+nu_i)/E_i                              [1/Pa]
    beta  = pi E* (k1 - k2)/2                                   (eq. 3.1)  [-]
    K     = h pi E*/(2 V eta_n),   C  = h pi E*/(2 R lambda_n)   (eq. 2.1)  [-]
    K1    = h pi E*/(2 V eta_tau), C1 = h pi E*/(2 R lambda_tau) (eq. 3.3)  [-]
    W     = 2 w/(pi R E*)                                       (eq. 2.3)  [-]
    theta = C1 K/(C K1) = eta_tau lambda_n/(eta_n lambda_tau)   (section 5)

Scales used to go back to SI: lengths by R, stresses by pi E*/2 (P = 2p/(pi E*)),
forces per length by pi R E*/2, moments per length by pi E* R^2/2.

Validation happens here, once, at the boundary: a `ValueError` names the
parameter, its value, its unit and the allowed range.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

__all__ = [
    "Elastic",
    "Layer",
    "Prony",
    "Shift",
    "ViscoLayer",
    "ScaledProny",
    "Problem",
    "Groups",
    "check_number",
    "effective_modulus",
    "SolveError",
    "check_groups",
    "A_OVER_R_MAX",
    "H_OVER_A_MAX",
    "STRAIN_MAX",
    "limit_warnings",
]


class SolveError(RuntimeError):
    """A steady solver found no solution for inputs that are individually valid: the
    groups lie beyond what it resolves (e.g. K ~ 1e18 from a layer viscosity of
    1e-10 Pa s: an edge layer of width ~C/(D K) no mesh resolves). The command line
    reports it in one line, exit 2."""


# the layer key each scaled group comes from (paper eqs. 1.7, 2.1, 3.3; docs/model.md
# section 3): K = h pi E*/(2 V eta_n), C = h pi E*/(2 R lambda_n), k = h pi E*/(2 R eta)
_GROUP_KEYS = {"K": ("normal_viscosity_Pa_s", "Pa s"), "k_n": ("normal_viscosity_Pa_s", "Pa s"),
               "C": ("normal_modulus_Pa", "Pa"), "K1": ("shear_viscosity_Pa_s", "Pa s"),
               "k_tau": ("shear_viscosity_Pa_s", "Pa s"), "C1": ("shear_modulus_Pa", "Pa")}


def check_groups(problem, groups: dict) -> None:
    """Raise ValueError (its ``problems``: one line each) for the scaled layer groups
    (name -> value, e.g. `Problem.rates`) that are not finite floats >= 0 (individually
    valid but extreme inputs: a viscosity of 5e-324 Pa s makes K = inf), each naming the
    scenario key it comes from where there is one (a new user was told "K = inf" of a K
    never entered)."""
    lay = getattr(problem, "layer", None)
    problems = []
    for name, value in groups.items():
        if math.isfinite(value) and value >= 0:
            continue
        key, unit = _GROUP_KEYS.get(name, (None, ""))
        v = getattr(lay, key, None) if key else None
        where = f"layer.{key} = {v:g} {unit}" if isinstance(v, (int, float)) else "layer"
        problems.append(f"{where}: gives the scaled group {name} = {value:.3g} (docs/model.md "
                        "section 3: K = h pi E*/(2 V eta_n), C = h pi E*/(2 R lambda_n)), which "
                        "must be a finite float >= 0; the layer's moduli or viscosities are out "
                        "of a physical range")
    if problems:
        exc = ValueError(problems[0])
        exc.problems = problems
        raise exc


# Where the model's assumptions end (docs/model.md section 1; warned, not refused, by
# `viscoroll steady` and `viscoroll run`, transient.validity):
A_OVER_R_MAX = 0.1   # line contact: the contact half-width a small against the radius R
H_OVER_A_MAX = 0.5   # thin (Winkler) layer, eq. 1.7: the thickness h small against a
STRAIN_MAX = 0.1     # small-strain layer: its penetration v3 small against h


def limit_warnings(D: float, h_over_R: float | None = None, delta_max: float | None = None,
                   L: float = 0.0) -> list[str]:
    """Where a solution leaves the model's assumptions (A_OVER_R_MAX, H_OVER_A_MAX,
    STRAIN_MAX above), one line each with its numbers, its kind before the first ':'
    (what a sweep counts them by); [] inside them. D = (a+b)/(2R),
    L its shift: the farther edge lies D (1 + |L|) R from the centre; h_over_R: the
    layer's thickness over R (None: no layer); delta_max: the largest penetration v3/R.
    `viscoroll steady` prints them, a sweep records them with each point
    (`transient.sweep`); `viscoroll run` checks the same limits before a run
    (`transient.validity`)."""
    out = []
    edge = D * (1.0 + abs(L))   # the farther contact edge over R (a new user: b/R = 0.14, D 0.07)
    if edge > A_OVER_R_MAX:
        out.append(f"contact not small against the radius: its farther edge lies at "
                   f"D (1 + |L|) = {edge:.3g} R (D = (a+b)/(2R) = {D:.3g}, L = {L:.3g}) > "
                   f"{A_OVER_R_MAX:g} R: beyond the small-contact (half-plane, f = x^2/2R) "
                   "assumption of the model")
    if h_over_R and D > 0 and h_over_R / D > H_OVER_A_MAX:
        out.append(f"layer not thin against the contact (the Winkler layer model, eq. 1.7, "
                   f"needs h << a): h/a = {h_over_R / D:.3g} > {H_OVER_A_MAX:g}")
    if h_over_R and delta_max is not None and delta_max / h_over_R > STRAIN_MAX:
        strain = delta_max / h_over_R
        out.append(f"layer penetration beyond small strain: v3/h = {strain:.3g} > "
                   f"{STRAIN_MAX:g}; the linear layer law assumes small strains"
                   + ("; v3 > h: the layer would be compressed by more than its thickness, "
                      "the model does not hold there" if strain > 1.0 else ""))
    return out


def check_number(
    name: str,
    value,
    unit: str,
    *,
    low: float = -math.inf,
    high: float = math.inf,
    low_open: bool = False,
    high_open: bool = False,
    allow_inf: bool = False,
) -> float:
    """Return ``value`` as a float, or raise ``ValueError`` naming it.

    The allowed range is ``low <= value <= high`` (``<`` where ``*_open``);
    NaN is never allowed, and +-inf only where ``allow_inf`` (then +inf passes the
    range check when ``high`` is inf).
    """
    lo_b = "(" if (low_open or math.isinf(low)) else "["
    hi_b = ")" if (high_open or (math.isinf(high) and not allow_inf)) else "]"
    rng = f"{lo_b}{low:g}, {high:g}{hi_b}"
    unit_s = f" {unit}" if unit else ""
    if isinstance(value, (bool, str, bytes)):
        raise ValueError(f"{name} = {value!r}{unit_s}: must be a number in {rng}")
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise ValueError(
            f"{name} = {value!r}{unit_s}: must be a number in {rng}"
        ) from None
    if math.isnan(v):
        raise ValueError(f"{name} = nan{unit_s}: must be a number in {rng}")
    if math.isinf(v) and not allow_inf:
        raise ValueError(
            f"{name} = {v}{unit_s}: must be finite, in {rng}"
        )
    too_low = v <= low if low_open else v < low
    too_high = v >= high if high_open else v > high
    if math.isinf(v) and v > 0 and allow_inf and math.isinf(high):
        too_high = False
    if too_low or too_high:
        raise ValueError(f"{name} = {v:g}{unit_s}: outside the allowed range {rng}")
    return v


def effective_modulus(E1: float, nu1: float, E2: float, nu2: float) -> float:
    """Plane-strain contact modulus E* [Pa]: 1/E* = (1-nu1^2)/E1 + (1-nu2^2)/E2."""
    return 1.0 / ((1.0 - nu1**2) / E1 + (1.0 - nu2**2) / E2)


@dataclass(frozen=True)
class Elastic:
    """An isotropic elastic body (plane strain).

    youngs_modulus_Pa: E > 0 [Pa]; poisson_ratio: nu in (-1, 0.5] [-].
    """

    youngs_modulus_Pa: float
    poisson_ratio: float
    name: str = field(default="body", compare=False)

    def __post_init__(self):
        n = self.name
        object.__setattr__(
            self,
            "youngs_modulus_Pa",
            check_number(f"{n}.youngs_modulus_Pa", self.youngs_modulus_Pa, "Pa",
                         low=0.0, low_open=True),
        )
        object.__setattr__(
            self,
            "poisson_ratio",
            check_number(f"{n}.poisson_ratio", self.poisson_ratio, "",
                         low=-1.0, high=0.5, low_open=True),
        )

    @property
    def k(self) -> float:
        """(1-2 nu)(1+nu)/E [1/Pa]: the normal-tangential coupling compliance (eq. 1.10)."""
        nu = self.poisson_ratio
        return (1.0 - 2.0 * nu) * (1.0 + nu) / self.youngs_modulus_Pa


@dataclass(frozen=True)
class Layer:
    """The thin Maxwell coating of eq. 1.7, one Winkler element per base point.

    thickness_m: h > 0 [m].
    normal_modulus_Pa, shear_modulus_Pa: lambda_n, lambda_tau > 0 [Pa] (springs).
    normal_viscosity_Pa_s, shear_viscosity_Pa_s: eta_n, eta_tau > 0 [Pa s]
    (dashpots); ``inf`` means no dashpot (a purely elastic layer).
    """

    thickness_m: float
    normal_modulus_Pa: float
    normal_viscosity_Pa_s: float
    shear_modulus_Pa: float
    shear_viscosity_Pa_s: float

    def __post_init__(self):
        pos = dict(low=0.0, low_open=True)
        for key, unit, inf_ok in (
            ("thickness_m", "m", False),
            ("normal_modulus_Pa", "Pa", False),
            ("normal_viscosity_Pa_s", "Pa s", True),
            ("shear_modulus_Pa", "Pa", False),
            ("shear_viscosity_Pa_s", "Pa s", True),
        ):
            object.__setattr__(
                self, key,
                check_number(f"layer.{key}", getattr(self, key), unit,
                             allow_inf=inf_ok, **pos),
            )

    def visco(self) -> "ViscoLayer":
        """The same layer as a `ViscoLayer`: one Maxwell branch per direction (or an
        equilibrium spring where the viscosity is inf)."""
        return ViscoLayer(self.thickness_m,
                          Prony.maxwell(self.normal_modulus_Pa, self.normal_viscosity_Pa_s, "layer.normal"),
                          Prony.maxwell(self.shear_modulus_Pa, self.shear_viscosity_Pa_s, "layer.shear"))


@dataclass(frozen=True)
class Prony:
    """The layer's law in one direction (normal or shear) as a Prony series of the
    relaxation modulus (generalised Maxwell / Wiechert model) with an optional dashpot
    in parallel (docs/model.md section 1b). At a fixed base material point, with the
    strain eps = v3/h (normal; shear alike with u3 and tau):

        p = E_inf eps + sum_i sigma_i + eta_par d(eps)/dt,
        d(sigma_i)/dt + sigma_i/tau_i = E_i d(eps)/dt        (one branch per i)

    so the relaxation modulus is E(t) = E_inf + sum_i E_i exp(-t/tau_i) (+ eta_par
    delta(t)). Special cases: the paper's Maxwell element (eq. 1.7: E_inf = 0, one
    branch E_1 = lambda, tau_1 = eta/lambda), a purely elastic layer (E_inf only), the
    standard linear solid (E_inf and one branch), Kelvin-Voigt (E_inf and eta_par).

    equilibrium_modulus_Pa: E_inf >= 0 [Pa]; moduli_Pa: E_i > 0 [Pa];
    relaxation_times_s: tau_i > 0 [s] (same length as moduli_Pa; both may be empty);
    viscosity_Pa_s: eta_par >= 0 [Pa s] (the parallel dashpot; 0: none).
    At least one of E_inf, E_i, eta_par must be positive. All finite.
    """

    equilibrium_modulus_Pa: float = 0.0
    moduli_Pa: tuple = ()
    relaxation_times_s: tuple = ()
    viscosity_Pa_s: float = 0.0
    name: str = field(default="layer.normal", compare=False)

    def __post_init__(self):
        n = self.name
        set_ = lambda k, v: object.__setattr__(self, k, v)
        set_("equilibrium_modulus_Pa", check_number(
            f"{n}.equilibrium_modulus_Pa", self.equilibrium_modulus_Pa, "Pa", low=0.0))
        set_("viscosity_Pa_s", check_number(f"{n}.viscosity_Pa_s", self.viscosity_Pa_s,
                                            "Pa s", low=0.0))
        for key, unit in (("moduli_Pa", "Pa"), ("relaxation_times_s", "s")):
            vals = getattr(self, key)
            if isinstance(vals, (str, bytes)) or not hasattr(vals, "__len__"):
                raise ValueError(f"{n}.{key} = {vals!r}: must be a list of numbers > 0 [{unit}]")
            set_(key, tuple(check_number(f"{n}.{key}[{i}]", v, unit, low=0.0, low_open=True)
                            for i, v in enumerate(vals)))
        if len(self.moduli_Pa) != len(self.relaxation_times_s):
            raise ValueError(
                f"{n}.moduli_Pa has {len(self.moduli_Pa)} entries and {n}.relaxation_times_s "
                f"{len(self.relaxation_times_s)}: one relaxation time per modulus")
        if self.equilibrium_modulus_Pa == 0 and not self.moduli_Pa and self.viscosity_Pa_s == 0:
            raise ValueError(f"{n}: no stiffness (equilibrium_modulus_Pa = 0, no branches, "
                             "viscosity_Pa_s = 0): give at least one of them > 0")

    @classmethod
    def maxwell(cls, modulus_Pa: float, viscosity_Pa_s: float, name: str = "layer.normal") -> "Prony":
        """The paper's Maxwell element (eq. 1.7): spring lambda [Pa] in series with a
        dashpot eta [Pa s]; eta = inf is the purely elastic layer (no branch)."""
        lam = check_number(f"{name}.modulus_Pa", modulus_Pa, "Pa", low=0.0, low_open=True)
        eta = check_number(f"{name}.viscosity_Pa_s", viscosity_Pa_s, "Pa s", low=0.0,
                           low_open=True, allow_inf=True)
        if math.isinf(eta):
            return cls(equilibrium_modulus_Pa=lam, name=name)
        tau = eta / lam
        if not (0.0 < tau < math.inf):   # each valid, their ratio under- or overflows
            raise ValueError(f"{name}.viscosity_Pa_s / modulus_Pa = {eta:g} Pa s / {lam:g} Pa: "
                             f"the relaxation time is {tau:g} s in floating point, outside (0, inf)")
        return cls(moduli_Pa=(lam,), relaxation_times_s=(tau,), name=name)

    @property
    def n_branches(self) -> int:
        return len(self.moduli_Pa)

    @property
    def instantaneous_modulus_Pa(self) -> float:
        """E_inf + sum E_i [Pa] (the parallel dashpot excluded; inf when eta_par > 0)."""
        if self.viscosity_Pa_s > 0:
            return math.inf
        return self.equilibrium_modulus_Pa + sum(self.moduli_Pa)

    @property
    def is_solid(self) -> bool:
        """True when the layer has an equilibrium modulus (bounded creep at rest)."""
        return self.equilibrium_modulus_Pa > 0

    def as_maxwell(self):
        """(lambda [Pa], eta [Pa s]) when this law is the paper's Maxwell element
        (eta = inf for a purely elastic layer), else None."""
        if self.viscosity_Pa_s != 0:
            return None
        if self.n_branches == 0:
            return (self.equilibrium_modulus_Pa, math.inf)
        if self.n_branches == 1 and self.equilibrium_modulus_Pa == 0:
            lam = self.moduli_Pa[0]
            return (lam, lam * self.relaxation_times_s[0])
        return None

    def shifted(self, a_T: float) -> "Prony":
        """Time-temperature superposition: every relaxation time (and the parallel
        dashpot's viscosity, a modulus times a time) multiplied by a_T > 0."""
        a_T = check_number(f"{self.name} shift factor a_T", a_T, "", low=0.0, low_open=True)
        return Prony(self.equilibrium_modulus_Pa, self.moduli_Pa,
                     tuple(t * a_T for t in self.relaxation_times_s),
                     self.viscosity_Pa_s * a_T, name=self.name)

    def relaxation_modulus(self, t_s):
        """E(t) [Pa] at times t >= 0 [s] (without the parallel dashpot's delta)."""
        import numpy as np

        t = np.asarray(t_s, float)
        out = np.full_like(t, self.equilibrium_modulus_Pa)
        for E, tau in zip(self.moduli_Pa, self.relaxation_times_s):
            out = out + E * np.exp(-t / tau)
        return out

    def complex_modulus(self, omega_rad_s):
        """(E'(omega), E''(omega)) [Pa], storage and loss moduli at angular
        frequencies omega [rad/s]: E' = E_inf + sum E_i w^2 tau^2/(1 + w^2 tau^2),
        E'' = sum E_i w tau/(1 + w^2 tau^2) + eta_par w."""
        import numpy as np

        w = np.asarray(omega_rad_s, float)
        Es = np.full_like(w, self.equilibrium_modulus_Pa)
        El = self.viscosity_Pa_s * w
        for E, tau in zip(self.moduli_Pa, self.relaxation_times_s):
            wt = w * tau
            Es = Es + E * wt**2 / (1 + wt**2)
            El = El + E * wt / (1 + wt**2)
        return Es, El


_R_GAS = 8.314462618  # J/(mol K)
_ZERO_C_K = 273.15


@dataclass(frozen=True)
class Shift:
    """Time-temperature superposition (docs/model.md section 1b): every relaxation
    time at temperature T is its value at the reference temperature times a_T(T).

    model "WLF":       log10 a_T = -C1 (T - T_ref)/(C2 + T - T_ref)   (C1 [-], C2 [K])
    model "arrhenius": ln a_T = (E_a/R_gas) (1/T - 1/T_ref), T in kelvin (E_a [J/mol])
    reference_temperature_C: T_ref [degC].
    """

    model: str
    reference_temperature_C: float
    C1: float | None = None
    C2: float | None = None
    activation_energy_J_per_mol: float | None = None

    def __post_init__(self):
        models = ("WLF", "arrhenius")
        if self.model not in models:
            raise ValueError(f"layer.shift.model = {self.model!r}: must be one of {', '.join(models)}")
        object.__setattr__(self, "reference_temperature_C", check_number(
            "layer.shift.reference_temperature_C", self.reference_temperature_C, "degC",
            low=-_ZERO_C_K, low_open=True))
        need = ("C1", "C2") if self.model == "WLF" else ("activation_energy_J_per_mol",)
        other = ("activation_energy_J_per_mol",) if self.model == "WLF" else ("C1", "C2")
        for k in need:
            if getattr(self, k) is None:
                raise ValueError(f"layer.shift.{k}: required with model = {self.model!r}")
        for k in other:
            if getattr(self, k) is not None:
                raise ValueError(f"layer.shift.{k} = {getattr(self, k)!r}: not a parameter of "
                                 f"model = {self.model!r}")
        if self.model == "WLF":
            object.__setattr__(self, "C1", check_number("layer.shift.C1", self.C1, "", low=0.0))
            object.__setattr__(self, "C2", check_number("layer.shift.C2", self.C2, "K",
                                                        low=0.0, low_open=True))
        else:
            object.__setattr__(self, "activation_energy_J_per_mol", check_number(
                "layer.shift.activation_energy_J_per_mol", self.activation_energy_J_per_mol,
                "J/mol", low=0.0))

    def a_T(self, temperature_C: float) -> float:
        """The shift factor a_T > 0 at temperature T [degC]; ValueError outside the
        model's range (WLF: T > T_ref - C2)."""
        T = check_number("layer.temperature_C", temperature_C, "degC", low=-_ZERO_C_K, low_open=True)
        dT = T - self.reference_temperature_C
        if self.model == "WLF":
            if self.C2 + dT <= 0:
                raise ValueError(
                    f"layer.temperature_C = {T:g} degC: outside the WLF range (T > T_ref - C2 = "
                    f"{self.reference_temperature_C - self.C2:g} degC)")
            log10a = -self.C1 * dT / (self.C2 + dT)
            a = 10.0**log10a
        else:
            a = math.exp(self.activation_energy_J_per_mol / _R_GAS
                         * (1.0 / (T + _ZERO_C_K) - 1.0 / (self.reference_temperature_C + _ZERO_C_K)))
        if not (0.0 < a < math.inf):
            raise ValueError(f"layer.temperature_C = {T:g} degC: the shift factor a_T = {a:g} "
                             "under- or overflows; the temperature is too far from the reference")
        return a


@dataclass(frozen=True)
class ViscoLayer:
    """A thin coating with a general visco-elastic law per direction (docs/model.md
    section 1b), one Winkler element per base point, as `Layer` is for the paper's
    Maxwell law (which `Layer.visco()` maps onto this class).

    thickness_m: h > 0 [m]; normal, shear: `Prony` laws at the reference temperature;
    shift: `Shift` or None; temperature_C: the layer's temperature [degC] (required
    with a shift, not allowed without one).
    """

    thickness_m: float
    normal: Prony
    shear: Prony
    shift: Shift | None = None
    temperature_C: float | None = None

    def __post_init__(self):
        object.__setattr__(self, "thickness_m", check_number(
            "layer.thickness_m", self.thickness_m, "m", low=0.0, low_open=True))
        for key in ("normal", "shear"):
            if not isinstance(getattr(self, key), Prony):
                raise ValueError(f"layer.{key} = {getattr(self, key)!r}: must be a steady.params.Prony")
        if self.shift is not None and not isinstance(self.shift, Shift):
            raise ValueError(f"layer.shift = {self.shift!r}: must be a steady.params.Shift or None")
        if self.shift is not None and self.temperature_C is None:
            raise ValueError("layer.temperature_C: required with [layer.shift] (the layer's "
                             "temperature in degC)")
        if self.shift is None and self.temperature_C is not None:
            raise ValueError(f"layer.temperature_C = {self.temperature_C!r} degC: has no effect "
                             "without a [layer.shift] table (WLF or arrhenius)")
        if self.shift is not None:
            self.shift.a_T(self.temperature_C)  # validates the temperature's range

    @property
    def a_T(self) -> float:
        """Shift factor at the layer's temperature (1 without a shift)."""
        return 1.0 if self.shift is None else self.shift.a_T(self.temperature_C)

    def effective(self) -> "ViscoLayer":
        """The layer at its temperature: relaxation times times a_T, no shift left."""
        if self.shift is None:
            return self
        a = self.a_T
        return ViscoLayer(self.thickness_m, self.normal.shifted(a), self.shear.shifted(a))

    def as_maxwell(self) -> "Layer | None":
        """The equivalent paper `Layer` (Maxwell in both directions, at the layer's
        temperature), or None."""
        eff = self.effective()
        n, s = eff.normal.as_maxwell(), eff.shear.as_maxwell()
        if n is None or s is None:
            return None
        return Layer(eff.thickness_m, n[0], n[1], s[0], s[1])


@dataclass(frozen=True)
class ScaledProny:
    """A `Prony` law in the simulators' scaled units (docs/model.md section 1b):
    P = e_inf (v3/R) + sum_i S_i + visc d(v3/R)/dt, dS_i/dt + S_i/tau_i = e_i d(v3/R)/dt,
    with P = 2p/(pi E*) (q likewise in shear), e = E/s and visc = eta_par/s, where
    s = h pi E*/(2R) [Pa]. So the paper's Maxwell constants are C = 1/e_1 and
    k_n = 1/(e_1 tau_1) = C/tau_1 [1/s] (and K = k_n R/V).

    e_inf [-], e (n,) [-], tau (n,) [s] (temperature shift applied), visc [s].
    """

    e_inf: float
    e: tuple
    tau: tuple
    visc: float


@dataclass(frozen=True)
class Problem:
    """A dimensional problem: cylinder on a coated base, in SI units.

    radius_m: R > 0 [m]; cylinder, base: `Elastic`; layer: `Layer` (the paper's
    Maxwell law), `ViscoLayer` (a general Prony law per direction) or None (bare
    half-plane); friction_coefficient: mu >= 0 [-]; normal_load_N_per_m: w > 0
    [N/m] and velocity_m_per_s: V > 0 [m/s], the steady load and rolling speed
    (optional: transient runs carry their own w(t), V(t) and pass them to `groups`).
    """

    radius_m: float
    cylinder: Elastic
    base: Elastic
    layer: "Layer | ViscoLayer | None"
    friction_coefficient: float
    normal_load_N_per_m: float | None = None
    velocity_m_per_s: float | None = None

    def __post_init__(self):
        for key, kind in (("cylinder", Elastic), ("base", Elastic)):
            if not isinstance(getattr(self, key), kind):
                raise ValueError(f"{key} = {getattr(self, key)!r}: must be a steady.params.Elastic")
        if self.layer is not None and not isinstance(self.layer, (Layer, ViscoLayer)):
            raise ValueError(f"layer = {self.layer!r}: must be a steady.params.Layer, "
                             "ViscoLayer or None")
        object.__setattr__(self, "radius_m", check_number(
            "cylinder.radius_m", self.radius_m, "m", low=0.0, low_open=True))
        object.__setattr__(self, "friction_coefficient", check_number(
            "friction.coefficient", self.friction_coefficient, "", low=0.0))
        if self.normal_load_N_per_m is not None:
            object.__setattr__(self, "normal_load_N_per_m", check_number(
                "normal_load_N_per_m", self.normal_load_N_per_m, "N/m",
                low=0.0, low_open=True))
        if self.velocity_m_per_s is not None:
            object.__setattr__(self, "velocity_m_per_s", check_number(
                "velocity_m_per_s", self.velocity_m_per_s, "m/s",
                low=0.0, low_open=True))

    @property
    def E_star(self) -> float:
        """Plane-strain contact modulus E* [Pa]."""
        return effective_modulus(
            self.cylinder.youngs_modulus_Pa, self.cylinder.poisson_ratio,
            self.base.youngs_modulus_Pa, self.base.poisson_ratio,
        )

    @property
    def beta(self) -> float:
        """beta = pi E* (k1 - k2)/2 (eq. 3.1) [-]; 0 for like materials."""
        return math.pi * self.E_star * (self.cylinder.k - self.base.k) / 2.0

    def rates(self) -> dict[str, float]:
        """Layer constants in the scaled units the simulators use.

        Returns C, C1 [-] (spring compliances over R) and k_n, k_tau [1/s]
        (dashpot rates, k = h pi E*/(2 R eta), so that K = k_n R/V). All zero
        without a layer; a viscosity of inf gives a rate of 0.
        """
        lay = self.layer
        if lay is None:
            return dict(C=0.0, C1=0.0, k_n=0.0, k_tau=0.0)
        if isinstance(lay, ViscoLayer):
            lay = lay.as_maxwell()
            if lay is None:
                raise ValueError("layer: a general visco-elastic law has no Maxwell groups "
                                 "(C, K, C1, K1); use Problem.scaled_layer()")
        s = lay.thickness_m * math.pi * self.E_star / 2.0
        R = self.radius_m

        def ratio(den):  # extreme but valid inputs can underflow R x modulus to 0: inf, not
            return s / den if den != 0 else (math.inf if s != 0 else math.nan)  # a crash
        return dict(
            C=ratio(R * lay.normal_modulus_Pa),
            C1=ratio(R * lay.shear_modulus_Pa),
            k_n=ratio(R * lay.normal_viscosity_Pa_s),
            k_tau=ratio(R * lay.shear_viscosity_Pa_s),
        )

    @property
    def is_maxwell(self) -> bool:
        """True when the layer is absent or the paper's Maxwell law (in both
        directions, at its temperature): the paper's groups K, C, K1, C1 apply."""
        lay = self.layer
        return not isinstance(lay, ViscoLayer) or lay.as_maxwell() is not None

    def visco_layer(self) -> "ViscoLayer | None":
        """The layer as a `ViscoLayer` at its temperature (shift applied), or None."""
        lay = self.layer
        if lay is None:
            return None
        return (lay.visco() if isinstance(lay, Layer) else lay).effective()

    def scaled_layer(self) -> "tuple[ScaledProny, ScaledProny] | None":
        """(normal, shear) laws in scaled units (`ScaledProny`, docs/model.md section
        1b), the temperature shift applied; None without a layer."""
        lay = self.visco_layer()
        if lay is None:
            return None
        s = lay.thickness_m * math.pi * self.E_star / (2.0 * self.radius_m)  # [Pa]: P = (E/s) (v3/R)

        def one(pr: Prony) -> ScaledProny:
            return ScaledProny(e_inf=pr.equilibrium_modulus_Pa / s,
                               e=tuple(E / s for E in pr.moduli_Pa),
                               tau=tuple(pr.relaxation_times_s), visc=pr.viscosity_Pa_s / s)

        return one(lay.normal), one(lay.shear)

    def groups(self, velocity_m_per_s: float | None = None,
               normal_load_N_per_m: float | None = None) -> "Groups":
        """The paper's dimensionless groups at speed V and load w (defaults: own)."""
        V = self.velocity_m_per_s if velocity_m_per_s is None else velocity_m_per_s
        w = self.normal_load_N_per_m if normal_load_N_per_m is None else normal_load_N_per_m
        V = check_number("velocity_m_per_s", V, "m/s", low=0.0, low_open=True)
        w = check_number("normal_load_N_per_m", w, "N/m", low=0.0, low_open=True)
        r = self.rates()
        R = self.radius_m
        return Groups(
            K=r["k_n"] * R / V,
            C=r["C"],
            W=2.0 * w / (math.pi * R * self.E_star),
            K1=r["k_tau"] * R / V,
            C1=r["C1"],
            beta=self.beta,
            mu=self.friction_coefficient,
        )

    # Scales back to SI (docs/model.md section 3).
    @property
    def stress_scale_Pa(self) -> float:
        """p = stress_scale_Pa * P, with P = 2p/(pi E*)."""
        return math.pi * self.E_star / 2.0

    @property
    def force_scale_N_per_m(self) -> float:
        """w = force_scale * W, Q = force_scale * T (pi R E*/2)."""
        return math.pi * self.radius_m * self.E_star / 2.0

    @property
    def moment_scale_N(self) -> float:
        """m = moment_scale * M (pi E* R^2/2) [N m/m]."""
        return math.pi * self.E_star * self.radius_m**2 / 2.0


@dataclass(frozen=True)
class Groups:
    """The paper's dimensionless groups (docs/model.md section 3).

    K  = h pi E*/(2 V eta_n) >= 0,  C  = h pi E*/(2 R lambda_n) >= 0  (eq. 2.1)
    W  = 2 w/(pi R E*) > 0                                           (eq. 2.3)
    K1 = h pi E*/(2 V eta_tau) >= 0, C1 = h pi E*/(2 R lambda_tau) >= 0 (eq. 3.3)
    beta in (-inf, inf) (eq. 3.1), mu >= 0 (friction coefficient).
    K = C = 0 is the bare half-plane (Hertz); all finite.
    """

    K: float
    C: float
    W: float
    K1: float = 0.0
    C1: float = 0.0
    beta: float = 0.0
    mu: float = 0.0

    def __post_init__(self):
        for key, lo, lo_open in (("K", 0.0, False), ("C", 0.0, False),
                                 ("W", 0.0, True), ("K1", 0.0, False),
                                 ("C1", 0.0, False), ("mu", 0.0, False)):
            object.__setattr__(self, key, check_number(
                key, getattr(self, key), "", low=lo, low_open=lo_open))
        object.__setattr__(self, "beta", check_number("beta", self.beta, ""))

    @property
    def theta(self) -> float:
        """theta = C1 K/(C K1) (ratio of relaxation times; nan when undefined)."""
        den = self.C * self.K1
        return self.C1 * self.K / den if den > 0 else math.nan

    @property
    def D0(self) -> float:
        """Hertz half-width over R: D0 = sqrt(2W)."""
        return math.sqrt(2.0 * self.W)
