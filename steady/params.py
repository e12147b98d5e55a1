"""The problem's parameters and their nondimensionalisation: the one home of both.

Dimensional inputs are SI (Pa, m, Pa s, N/m, m/s). The paper's groups
(MODEL.md section 3, paper eqs. 2.1, 3.1, 3.3) are computed here and nowhere else;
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
    "Problem",
    "Groups",
    "check_number",
    "effective_modulus",
]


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


@dataclass(frozen=True)
class Problem:
    """A dimensional problem: cylinder on a coated base, in SI units.

    radius_m: R > 0 [m]; cylinder, base: `Elastic`; layer: `Layer` or None (bare
    half-plane); friction_coefficient: mu >= 0 [-]; normal_load_N_per_m: w > 0
    [N/m] and velocity_m_per_s: V > 0 [m/s], the steady load and rolling speed
    (optional: transient runs carry their own w(t), V(t) and pass them to `groups`).
    """

    radius_m: float
    cylinder: Elastic
    base: Elastic
    layer: Layer | None
    friction_coefficient: float
    normal_load_N_per_m: float | None = None
    velocity_m_per_s: float | None = None

    def __post_init__(self):
        for key, kind in (("cylinder", Elastic), ("base", Elastic)):
            if not isinstance(getattr(self, key), kind):
                raise ValueError(f"{key} = {getattr(self, key)!r}: must be a steady.params.Elastic")
        if self.layer is not None and not isinstance(self.layer, Layer):
            raise ValueError(f"layer = {self.layer!r}: must be a steady.params.Layer or None")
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
        s = lay.thickness_m * math.pi * self.E_star / 2.0
        R = self.radius_m
        return dict(
            C=s / (R * lay.normal_modulus_Pa),
            C1=s / (R * lay.shear_modulus_Pa),
            k_n=s / (R * lay.normal_viscosity_Pa_s),
            k_tau=s / (R * lay.shear_viscosity_Pa_s),
        )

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

    # Scales back to SI (MODEL.md section 3).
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
    """The paper's dimensionless groups (MODEL.md section 3).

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
