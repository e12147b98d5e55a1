"""Write the example data files of docs/fit.md (deterministic: seeded noise).

    python scenarios/data/make_examples.py

dma-example.csv: the representative rubber cover's normal (tensile) Prony series at
T_ref = 20 degC, E_inf = 5 MPa, E_i = 4, 8, 20, 60 MPa at tau_i = 1e-2 .. 1e-5 s, WLF
C1 = 8.86, C2 = 101.6 K (representative numbers, not a measured material), "measured"
at -10 .. 50 degC in steps of 10 K over 0.1 .. 100 Hz (4 points per decade), with 1 %
multiplicative Gaussian noise on E' and E'' (numpy seed 9).

rolling-friction-example.csv: mu_R and contact width against speed from
steady.solve_normal for scenarios/fig2.toml's rig and Maxwell layer (lambda_n =
3.6249e9 Pa, eta_n = 1.8125e8 Pa s, w = 2.4298e7 N/m, elastic bodies), 0.003 .. 3 m/s,
with 1 % multiplicative Gaussian noise (numpy seed 9).
"""

from pathlib import Path

import numpy as np

HERE = Path(__file__).parent
RUBBER = dict(equilibrium_modulus_Pa=5e6, moduli_Pa=(4e6, 8e6, 2e7, 6e7),
              relaxation_times_s=(1e-2, 1e-3, 1e-4, 1e-5))


def dma(rng):
    from steady.params import Prony, Shift

    law, shift = Prony(**RUBBER), Shift("WLF", 20.0, C1=8.86, C2=101.6)
    f = np.logspace(-1, 2, 13)
    rows = ["temperature_C,frequency_Hz,storage_modulus_Pa,loss_modulus_Pa"]
    for T in range(-10, 51, 10):
        Es, El = law.shifted(shift.a_T(T)).complex_modulus(2 * np.pi * f)
        Es = Es * (1 + 0.01 * rng.standard_normal(f.size))
        El = El * (1 + 0.01 * rng.standard_normal(f.size))
        rows += [f"{T},{fi:.6g},{a:.6g},{b:.6g}" for fi, a, b in zip(f, Es, El)]
    head = ["# Synthetic DMA data (tension) of the representative rubber cover, made by",
            "# scenarios/data/make_examples.py (see its docstring and docs/fit.md): not a",
            "# measured material. 1 % noise."]
    (HERE / "dma-example.csv").write_text("\n".join(head + rows) + "\n")


def rolling(rng):
    from steady.fit import maxwell_rolling_model
    from transient.scenario import load_scenario

    scn = load_scenario(HERE.parent / "fig2.toml")
    lay = scn.problem.layer
    model = maxwell_rolling_model(scn.problem, float(scn.normal_load_N_per_m[-1]))
    V = np.logspace(np.log10(0.003), np.log10(3.0), 10)
    mu, width = model(dict(normal_modulus_Pa=lay.normal_modulus_Pa,
                           normal_viscosity_Pa_s=lay.normal_viscosity_Pa_s), V)
    mu = mu * (1 + 0.01 * rng.standard_normal(V.size))
    width = width * (1 + 0.01 * rng.standard_normal(V.size))
    head = ["# Synthetic rolling-rig data: scenarios/fig2.toml's Maxwell layer through",
            "# steady.solve_normal, 1 % noise (scenarios/data/make_examples.py, docs/fit.md).",
            "speed_m_per_s,mu_R,contact_width_m"]
    (HERE / "rolling-friction-example.csv").write_text("\n".join(
        head + [f"{v:.6g},{m:.6g},{w:.6g}" for v, m, w in zip(V, mu, width)]) + "\n")


if __name__ == "__main__":
    rng = np.random.default_rng(9)
    dma(rng)
    rolling(rng)
