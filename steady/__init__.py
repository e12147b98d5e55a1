"""steady: the paper's moving-frame (steady-state) solution, numpy/scipy only.

The independent reference that the transient simulator is checked against; it never
imports `transient`. Also the one home of the problem's parameters and their
nondimensionalisation (`steady.params`).
"""

from .params import Elastic, Groups, Layer, Problem, check_number, effective_modulus
from . import reference

__all__ = [
    "Elastic",
    "Groups",
    "Layer",
    "Problem",
    "check_number",
    "effective_modulus",
    "reference",
]
