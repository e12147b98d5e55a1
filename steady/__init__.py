"""steady: the paper's moving-frame (steady-state) solution, numpy/scipy only.

The independent reference that the transient simulator is checked against; it never
imports `transient`. Also the one home of the problem's parameters and their
nondimensionalisation (`steady.params`).
"""

from .params import (Elastic, Groups, Layer, Problem, Prony, ScaledProny, Shift, ViscoLayer,
                     check_number, effective_modulus)
from . import reference
from .shear import (PressureProfile, ShearSolution, hertz_profile, rigid_profile,
                    solve_shear, solve_shear_simplified)
from .normal import DEFAULT_N, NormalSolution, solve_normal
from .layer_normal import LayerNormalSolution, solve_layer_normal

__all__ = [
    "Elastic",
    "Groups",
    "Layer",
    "Problem",
    "Prony",
    "ScaledProny",
    "Shift",
    "ViscoLayer",
    "check_number",
    "effective_modulus",
    "reference",
    "NormalSolution",
    "solve_normal",
    "DEFAULT_N",
    "LayerNormalSolution",
    "solve_layer_normal",
    "PressureProfile",
    "ShearSolution",
    "hertz_profile",
    "rigid_profile",
    "solve_shear",
    "solve_shear_simplified",
]
