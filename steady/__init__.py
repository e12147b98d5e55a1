"""steady: the paper's moving-frame (steady-state) solution, numpy/scipy only.

The independent reference that the transient simulator is checked against; it never
imports `transient`. Also the one home of the problem's parameters and their
nondimensionalisation (`steady.params`).
"""

from .params import Elastic, Groups, Layer, Problem, check_number, effective_modulus
from . import reference
from .shear import (PressureProfile, ShearSolution, hertz_profile, rigid_profile,
                    solve_shear, solve_shear_simplified)
from .normal import DEFAULT_N, NormalSolution, solve_normal
from .operating import OperatingPoint, operating_point

__all__ = [
    "Elastic",
    "Groups",
    "Layer",
    "Problem",
    "check_number",
    "effective_modulus",
    "reference",
    "NormalSolution",
    "solve_normal",
    "DEFAULT_N",
    "PressureProfile",
    "ShearSolution",
    "hertz_profile",
    "rigid_profile",
    "solve_shear",
    "solve_shear_simplified",
    "OperatingPoint",
    "operating_point",
]
