"""steady: the paper's moving-frame (steady-state) solution, numpy/scipy only.

The independent reference that the transient simulator is checked against; it never
imports `transient`. Also the one home of the problem's parameters and their
nondimensionalisation (`steady.params`).

The public names below are imported on first use (PEP 562), so that
`import steady.params` (the scenario reader) or `viscoroll steady` loads only the
modules it needs: numpy always, scipy only where a function needs it.
"""

from importlib import import_module

_LAZY = {
    "Elastic": "params", "Groups": "params", "Layer": "params", "Problem": "params",
    "Prony": "params", "ScaledProny": "params", "Shift": "params", "ViscoLayer": "params",
    "check_number": "params", "effective_modulus": "params",
    "NormalSolution": "normal", "solve_normal": "normal", "DEFAULT_N": "normal",
    "LayerNormalSolution": "layer_normal", "solve_layer_normal": "layer_normal",
    "PressureProfile": "shear", "ShearSolution": "shear", "hertz_profile": "shear",
    "rigid_profile": "shear", "solve_shear": "shear", "solve_shear_simplified": "shear",
    "OperatingPoint": "operating", "operating_point": "operating",
}
_MODULES = ("reference", "fit")  # public submodules, also `steady.<name>` attributes

__all__ = [*_LAZY, *_MODULES]


def __getattr__(name):
    if name in _LAZY:
        value = getattr(import_module(f".{_LAZY[name]}", __name__), name)
    elif name in _MODULES:
        value = import_module(f".{name}", __name__)
    else:
        raise AttributeError(f"module 'steady' has no attribute {name!r}")
    globals()[name] = value  # found once; later look-ups do not come here
    return value


def __dir__():
    return sorted({*globals(), *__all__})
