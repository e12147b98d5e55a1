"""A vmapped batch (transient.batch, transient.core.batched) against its points run
alone: points of one contact size (the same grid) whose solvers need different
iteration counts, a batch padded with inert lanes; points of different contacts (each on
cells of its own width), of both speed signs, with the default and a fixed reference
length, each lane on its sliding local grid (`transient.batch._LocalGrid`, moved between
short chunks) against `simulate` on the whole grid."""

from __future__ import annotations

import numpy as np
import pytest

from test_sweep import LAYER
from transient.sweep import STATUS

CREEPAGES = (-2e-3, 0.0, 5e-4, 3e-3)   # stick-slip to full sliding at mu = 0.3
V, W = 0.1, 90623.0


@pytest.fixture(scope="module")
def batched():
    """The creepage points as one batch of 4 padded to 6 lanes (2 inert)."""
    from transient.batch import run_batch
    from transient.scenario import parse_scenario

    scn = parse_scenario(LAYER.format(mu=0.3))
    pts = [(i, dict(speed_m_per_s=V, normal_load_N_per_m=W, creepage=c)) for i, c in enumerate(CREEPAGES)]
    return scn, run_batch(scn, pts, widths=2.0, ramp_widths=0.5, pad_to=6)


@pytest.mark.slow
def test_batched_points_equal_their_runs_alone(batched):
    """Each point of the batch equals `simulate` of its protocol (its own grid: the
    same cells, the window narrower: the batch rounds it up to its bucket) to the
    solvers' tolerance: end-state D, Q, the moment (mu_R) and the iteration-dependent
    stick/slip split, although the lanes' while-loops ran to the batch's largest count."""
    from transient.batch import _point_scenario

    scn, out = batched
    assert _local_grid_used(scn)
    assert [o[0] for o in out] == list(range(len(CREEPAGES)))
    Ts = []
    for (i, status, msg, vals), c in zip(out, CREEPAGES):
        assert status == STATUS["ok"], msg
        prot, info, op = _point_scenario(scn, dict(speed_m_per_s=V, normal_load_N_per_m=W, creepage=c), 2.0, 0.5)
        D, T, mu_R, _ = _alone(prot)
        assert vals["D"] == pytest.approx(D, rel=1e-8), c
        scale = prot.problem.friction_coefficient * W
        assert abs(vals["tangential_force_N_per_m"] - T) < 1e-8 * scale, c
        assert abs(vals["mu_R"] - mu_R) < 1e-8 * abs(mu_R), c
        Ts.append(T)
    # the points differ (the test compares different solutions): traction rises with creepage
    assert np.all(np.diff(Ts) > 0.01 * scale)


def _alone(prot):
    """(D, Q [N/m], mu_R, n_steps) of `simulate` of a protocol scenario, the end state as
    the batch takes it (the mean over the last max(8, 1/cells_per_step) steps)."""
    from transient.runner import simulate

    se = simulate(prot).series
    R, W = prot.problem.radius_m, float(prot.normal_load_N_per_m[-1])
    n = max(8, int(round(1 / prot.numerics.cells_per_step)))
    cl, cr = se["contact_left_m"][-n:].mean() / R, se["contact_right_m"][-n:].mean() / R
    M = se["moment_N"][-n:].mean()
    return 0.5 * (cr - cl), se["tangential_force_N_per_m"][-n:].mean(), M / (W * R), se["normal_load_N_per_m"].size


# speeds, loads and creepages (one control: a sweep's points share it) whose contacts differ by
# a third: each point on cells of its own width (its run's alone), the batch's window and grid
# the largest in cells
DIFFERENT = ((0.02, 9e4, 0.0), (0.1, 5e4, 1e-3), (-0.3, 9e4, -5e-4))


@pytest.mark.parametrize("ell", [None, 0.05])
def test_points_of_different_contacts_equal_their_runs_alone(ell):
    """A batch of points whose contacts (so cells and steps) differ equals `simulate` of
    each point alone to the solvers' tolerance, step count included: one by one and
    batched are the same discretisation (`batch_models`: per-point cells and reference
    lengths, one kernel scaled to each: G_scale, and G_shift where ell/dx differ, as with
    a reference_length_m of 0.05 m). Chunks of 16 steps: every lane's local grid follows
    its window several times. The contacts differ (the test compares different grids)."""
    from transient.batch import _point_scenario, batch_models, run_batch
    from transient.model import build_model
    from transient.scenario import parse_scenario

    text = LAYER.format(mu=0.3)
    if ell is not None:
        text = text.replace("cells_per_contact = 16", f"cells_per_contact = 16\nreference_length_m = {ell}")
    scn = parse_scenario(text)
    pts = [(i, dict(speed_m_per_s=v, normal_load_N_per_m=w, creepage=c))
           for i, (v, w, c) in enumerate(DIFFERENT)]
    models = batch_models([_point_scenario(scn, v, 2.0, 0.5)[0] for _, v in pts])[0]
    assert (models[0].G_shift is None) == (ell is None)   # the shift only for a fixed ell
    out = run_batch(scn, pts, widths=2.0, ramp_widths=0.5, chunk_steps=16)
    dxs = []
    for (i, status, msg, vals), (_, values) in zip(out, pts):
        assert status == STATUS["ok"], msg
        prot = _point_scenario(scn, values, 2.0, 0.5)[0]
        dxs.append(build_model(prot)[1].dx)
        D, T, mu_R, n = _alone(prot)
        assert vals["n_steps"] == n
        assert vals["D"] == pytest.approx(D, rel=1e-9), i
        assert abs(vals["tangential_force_N_per_m"] - T) < 1e-9 * 0.3 * values["normal_load_N_per_m"], i
        mu_R = np.sign(values["speed_m_per_s"]) * mu_R       # the batch's: the paper's frame
        assert abs(vals["mu_R"] - mu_R) < 1e-8 * abs(mu_R), i
    assert max(dxs) > 1.3 * min(dxs)


def _local_grid_used(scn) -> bool:
    """Whether the batch of the fixture runs on sliding local grids (smaller than its grid)."""
    from transient.batch import _LocalGrid, _point_scenario, batch_models

    prot = [_point_scenario(scn, dict(speed_m_per_s=V, normal_load_N_per_m=W, creepage=c), 2.0, 0.5)[0]
            for c in CREEPAGES]
    models, dts, _, _ = batch_models(prot)
    n = len(models)
    return _LocalGrid.fit(models, prot[0].output.chunk_steps, np.ones(n), dts,
                          np.full(n, V / prot[0].problem.radius_m)) is not None
