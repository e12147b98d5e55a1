"""The numpy transcription of the step in benchmarks/ (`benchmarks/numpy_step.py`,
used to time the step's parts) against the JAX step it copies (issue 12.7): the same
states (the layer's strains and branch stresses included), diagnostics and energy,
step by step, so that the copy cannot drift unnoticed. Cases: force- and
creepage-controlled rolling with the paper's Maxwell layer and friction, and a
multi-branch solid layer (equilibrium modulus and three Prony branches, docs/model.md
section 1b, one branch faster than the step and two slower ones, so that both of
`LayerLaw.dissipation`'s exponential forms are used) under creepage with the default
exponential rule and with the backward-Euler rule."""

from __future__ import annotations

import sys
from pathlib import Path

import equinox as eqx
import jax.numpy as jnp
import numpy as np
import pytest

from transient.model import build_model
from transient.scenario import parse_scenario
from transient.core.stepper import Diagnostics, Failure, initial_state, step
from layer_cases import Law, general_text
from transient_cases import scenario_text

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "benchmarks"))
import numpy_step  # noqa: E402

N_STEPS = 60
TIMES = [0.0, 0.002, 0.006]
NUMERICS = dict(cells_per_contact=24, cells_per_step=1.0)
MAXWELL = dict(time_s=TIMES, load_W=[0.0, 1e-5, 1e-5], velocity=[0.1, 0.1, 0.1],
               C=0.1, K=10.0, C1=0.26, K1=26.0, V_ref=0.1)
# a solid: e_inf and three branches (scaled); at dt = 0.46 ms dt/tau = 4.6, 0.03, 5e-4
SOLID = Law(e_inf=5.0, e=(50.0, 10.0, 2.0), tau=(1e-4, 0.015, 1.0))
CASES = {
    # load ramp, then a tangential force rising into partial slip
    "force": lambda: scenario_text(**MAXWELL, numerics=NUMERICS, tangential=[0.0, 0.0, 0.6]),
    # load ramp while rolling with a creepage (V - omega R = 2e-4 m/s)
    "creepage": lambda: scenario_text(**MAXWELL, numerics=NUMERICS, slip=[0.0, 2e-4, 2e-4]),
    # the multi-branch solid, exponential rule, rolling with a creepage
    "solid_creepage": lambda: general_text(SOLID, time_s=TIMES, load_W=[0.0, 1e-5, 1e-5],
                                           velocity=[0.1, 0.1, 0.1], slip=[0.0, 2e-4, 2e-4],
                                           mu=0.3, numerics=NUMERICS),
    # the same solid, backward-Euler rule, a braking creepage
    "solid_backward_euler": lambda: general_text(SOLID, time_s=TIMES, load_W=[0.0, 1e-5, 1e-5],
                                                 velocity=[0.1, 0.1, 0.1], slip=[0.0, -3e-4, -3e-4],
                                                 mu=0.3, numerics=dict(NUMERICS, dashpot_rule="backward_euler")),
}


@pytest.fixture(scope="module")
def jit_step():
    return eqx.filter_jit(step)


@pytest.mark.parametrize("case", sorted(CASES))
def test_numpy_step_follows_the_jax_step(case, jit_step):
    model, disc = build_model(parse_scenario(CASES[case](), source=case))
    nm = numpy_step.numpy_model(model)
    yj = initial_state(model)
    yn = numpy_step.to_numpy_state(yj)
    dt = disc.dt_s
    contact_steps = 0
    for i in range(N_STEPS):
        # times as float64 arrays: traced, one compilation (a Python float would be static)
        yj = jit_step(model, jnp.asarray(i * dt), jnp.asarray((i + 1) * dt), yj)
        yn, _ = numpy_step.step(nm, i * dt, (i + 1) * dt, yn)
        assert Failure(int(yj.diag.failed)) == Failure.NONE
        contact_steps += bool(np.any(np.asarray(yj.P) > 0))
        for name in ("P", "q", "zn", "zt", "en", "et", "Sn", "St"):
            a, b = np.asarray(getattr(yj, name)), getattr(yn, name)
            scale = max(float(np.max(np.abs(a))), 1e-300)
            assert np.max(np.abs(a - b)) <= 1e-9 * scale, (case, i, name)
        for name in Diagnostics._fields:
            np.testing.assert_allclose(getattr(yn.diag, name), np.asarray(getattr(yj.diag, name)),
                                       rtol=1e-8, atol=1e-12, err_msg=f"{case} step {i}: diag {name}")
        np.testing.assert_allclose(yn.energy, np.asarray(yj.energy), rtol=1e-8, atol=1e-15,
                                   err_msg=f"{case} step {i}: energy")
        assert yn.diag.iterations_normal == int(yj.diag.iterations_normal)
    assert contact_steps > N_STEPS // 2  # the comparison covered the contact, not just zeros
