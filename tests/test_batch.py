"""A vmapped batch (transient.batch, transient.core.batched) against its points run
alone: points of one contact size (the same grid) whose solvers need different
iteration counts, a batch padded with inert lanes, each lane on its sliding local grid
(`transient.batch._LocalGrid`) against `simulate` on the whole grid."""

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
    from transient.runner import simulate

    scn, out = batched
    assert _local_grid_used(scn)
    assert [o[0] for o in out] == list(range(len(CREEPAGES)))
    Ts = []
    for (i, status, msg, vals), c in zip(out, CREEPAGES):
        assert status == STATUS["ok"], msg
        prot, info, op = _point_scenario(scn, dict(speed_m_per_s=V, normal_load_N_per_m=W, creepage=c), 2.0, 0.5)
        se = simulate(prot).series
        R = prot.problem.radius_m
        n = max(8, int(round(1 / prot.numerics.cells_per_step)))
        cl, cr = se["contact_left_m"][-n:].mean() / R, se["contact_right_m"][-n:].mean() / R
        assert vals["D"] == pytest.approx(0.5 * (cr - cl), rel=1e-8), c
        T = se["tangential_force_N_per_m"][-n:].mean()
        scale = prot.problem.friction_coefficient * W
        assert abs(vals["tangential_force_N_per_m"] - T) < 1e-8 * scale, c
        M = se["moment_N"][-n:].mean()
        mu_R = M / (W * R)
        assert abs(vals["mu_R"] - mu_R) < 1e-8 * abs(mu_R), c
        Ts.append(T)
    # the points differ (the test compares different solutions): traction rises with creepage
    assert np.all(np.diff(Ts) > 0.01 * scale)


def _local_grid_used(scn) -> bool:
    """Whether the batch of the fixture runs on sliding local grids (smaller than its grid)."""
    from transient.batch import _LocalGrid, _point_scenario, batch_models

    prot = [_point_scenario(scn, dict(speed_m_per_s=V, normal_load_N_per_m=W, creepage=c), 2.0, 0.5)[0]
            for c in CREEPAGES]
    models, dts, _, _ = batch_models(prot)
    n = len(models)
    return _LocalGrid.fit(models[0], prot[0].output.chunk_steps, np.ones(n), dts,
                          np.full(n, V / prot[0].problem.radius_m)) is not None
