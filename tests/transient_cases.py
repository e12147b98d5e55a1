"""Scenario texts for the transient tests, written from the paper's groups.

Steel-like bodies (E = 210 GPa, nu = 0.3 both: beta = 0), R = 0.05 m, layer thickness
h = 1e-4 m; the layer constants follow from the groups at the speed V (docs/model.md 3):
lambda = h pi E*/(2 R C), eta = h pi E*/(2 V K), and the load from W = 2w/(pi R E*).
"""

from __future__ import annotations

import math

R = 0.05
E = 210e9
NU = 0.3
H = 1e-4
E_STAR = E / (2 * (1 - NU**2))


def load_of(W: float) -> float:
    """w [N/m] for the scaled load W."""
    return W * math.pi * R * E_STAR / 2


def toml_value(v) -> str:
    """A TOML literal for a test value (bool, str, list, float incl. nan/inf, int)."""
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, str):
        return '"' + v.replace("\\", "\\\\").replace('"', '\\"') + '"'
    if isinstance(v, (list, tuple)):
        return "[" + ", ".join(toml_value(x) for x in v) + "]"
    if isinstance(v, float):
        if math.isnan(v):
            return "nan"
        if math.isinf(v):
            return "inf" if v > 0 else "-inf"
        return repr(v)
    return str(v)


def toml_dump(doc: dict) -> str:
    """A minimal TOML document: top-level scalars first, then one table per dict."""
    lines = [f"{k} = {toml_value(v)}" for k, v in doc.items() if not isinstance(v, dict)]
    for k, v in doc.items():
        if isinstance(v, dict):
            lines.append(f"[{k}]")
            lines += [f"{kk} = {toml_value(vv)}" for kk, vv in v.items()]
    return "\n".join(lines) + "\n"


_fmt = toml_value


# A small SI scenario document for the command-line tests (tables of `toml_dump`): a
# Maxwell layer with an elastic shear layer, a load ramp and a tangential force step.
CLI_DOC = {
    "cylinder": {"radius_m": 0.05, "youngs_modulus_Pa": 210e9, "poisson_ratio": 0.3},
    "base": {"youngs_modulus_Pa": 210e9, "poisson_ratio": 0.3},
    "layer": {"thickness_m": 1e-4, "normal_modulus_Pa": 3.6e9, "normal_viscosity_Pa_s": 9e7,
              "shear_modulus_Pa": 1.4e9, "shear_viscosity_Pa_s": math.inf},
    "friction": {"coefficient": 0.3},
    "motion": {"time_s": [0.0, 0.005, 0.02], "normal_load_N_per_m": [0.0, 9e4, 9e4],
               "velocity_m_per_s": [0.1, 0.1, 0.1],
               "tangential_force_N_per_m": [0.0, 0.0, 1e3]},
    "numerics": {"cells_per_contact": 12},
    "output": {"chunk_steps": 20},
}


def doc_with(base: dict | None = None, **changes) -> dict:
    """A copy of the document `base` (default `CLI_DOC`) with changes given as
    ``section__key=value`` (None removes the key)."""
    doc = {k: dict(v) for k, v in (CLI_DOC if base is None else base).items()}
    for path, v in changes.items():
        sec, key = path.split("__")
        if v is None:
            doc[sec].pop(key)
        else:
            doc[sec][key] = v
    return doc


def write_scenario(folder, doc_or_text, name: str = "s.toml"):
    """Write a scenario (a TOML text, or a document for `toml_dump`) to folder/name;
    returns the path."""
    from pathlib import Path

    path = Path(folder) / name
    path.write_text(doc_or_text if isinstance(doc_or_text, str) else toml_dump(doc_or_text))
    return path


def scenario_text(*, time_s, load_W, velocity, tangential=None, slip=None, C=None, K=None,
                  C1=None, K1=None, V_ref=0.1, mu=0.3, numerics=None, output=None,
                  base=None) -> str:
    """A scenario from groups: load_W is the table of scaled loads; C, K (and C1, K1)
    the layer's groups at the speed V_ref (K = 0 or None: no dashpot; C None: no layer);
    tangential: table of T/(mu W_peak) (force control) or slip: table of V - omega R [m/s].
    base: (E2, nu2) for an unlike base (beta != 0; the scales then use this file's E*
    only approximately: callers compare with Problem's own groups)."""
    s = 0.5 * H * math.pi * E_STAR
    lines = [
        "[cylinder]", f"radius_m = {R}", f"youngs_modulus_Pa = {E}", f"poisson_ratio = {NU}",
        "[base]", f"youngs_modulus_Pa = {E if base is None else base[0]}",
        f"poisson_ratio = {NU if base is None else base[1]}",
    ]
    if C is not None:
        eta = lambda k: math.inf if not k else s / (V_ref * k)
        C1_ = C if C1 is None else C1
        lines += ["[layer]", f"thickness_m = {H}",
                  f"normal_modulus_Pa = {s / (R * C)!r}", f"normal_viscosity_Pa_s = {_fmt(eta(K))}",
                  f"shear_modulus_Pa = {s / (R * C1_)!r}", f"shear_viscosity_Pa_s = {_fmt(eta(K1))}"]
    lines += ["[friction]", f"coefficient = {mu}", "[motion]",
              f"time_s = {_fmt(list(map(float, time_s)))}",
              f"normal_load_N_per_m = {_fmt([load_of(W) for W in load_W])}",
              f"velocity_m_per_s = {_fmt(list(map(float, velocity)))}"]
    if tangential is not None:
        Wp = max(load_W)
        lines.append(f"tangential_force_N_per_m = {_fmt([load_of(r * mu * Wp) for r in tangential])}")
    else:
        lines.append(f"slip_velocity_m_per_s = {_fmt(list(map(float, slip)))}")
    output = dict(chunk_steps=64, field_interval_s=float(time_s[-1])) if output is None else output
    for name, table in (("numerics", numerics), ("output", output)):
        if table:
            lines.append(f"[{name}]")
            lines += [f"{k} = {_fmt(v)}" for k, v in table.items()]
    return "\n".join(lines) + "\n"


def rolling_text(W, *, widths, D_guess, V=0.1, ramp_widths=1.0, **kw) -> str:
    """Constant speed V from t = 0; the load ramps up over `ramp_widths` contact widths
    of travel, then the cylinder rolls `widths` contact widths (2a = 2 D_guess R)."""
    a = D_guess * R
    t1 = ramp_widths * 2 * a / V
    t2 = t1 + widths * 2 * a / V
    kw.setdefault("tangential", [0.0, 0.0, 0.0])
    kw.setdefault("output", dict(chunk_steps=64, field_interval_s=t2))
    return scenario_text(time_s=[0.0, t1, t2], load_W=[0.0, W, W], velocity=[V, V, V],
                         V_ref=V, **kw)
