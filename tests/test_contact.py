"""The per-step contact solvers (`transient.core.contact`) against exact and independent
solutions of their quadratic programs (docs/model.md section 5b).

With A = c I (rigid bodies on a layer: the layer's step compliance alone) both problems
have closed forms up to one scalar found by bisection: the normal problem
P = max(gamma - h, 0)/c with dx sum P = W, the tangential one q = clip((k + r)/c, -b, b)
with dx sum q = T. Thousands of warm-started cases, as the time stepper poses them (the
last step's solution moved a little), find the rare round-off breakdown of the
conjugate gradients: once the first step has solved the problem to round-off, a
conjugate step along the remaining noise (curvature ~1e-55, step length ~1e16) wrecked
the solution about once in 2000 solves, and the next zero-length step read as
convergence (seen as a uniform pressure over the contact in a rigid rolling run).
With the dense log kernel the results are compared with an active-set solve (normal)
and with scipy's bounded quasi-Newton minimiser (tangential)."""

from __future__ import annotations

import numpy as np
import pytest
import scipy.optimize

import jax
import jax.numpy as jnp

from transient.core.contact import solve_normal_lcp, solve_tangential_box
from transient.core.kernels import default_reference_length, log_kernel_matrix

N_CELLS, DX, C = 24, 0.0031, 0.103
X = (np.arange(N_CELLS) - N_CELLS / 2 + 0.5) * DX


def bisect(f, lo, hi, target):
    """The roots s (m,) of the increasing f(s) = target (m,) in [lo, hi] (200 halvings;
    f maps (m, 1) to (m,))."""
    lo, hi = np.broadcast_to(lo, target.shape).copy(), np.broadcast_to(hi, target.shape).copy()
    for _ in range(200):
        mid = 0.5 * (lo + hi)
        below = f(mid[:, None]) < target
        lo, hi = np.where(below, mid, lo), np.where(below, hi, mid)
    return 0.5 * (lo + hi)


@pytest.fixture(scope="module")
def diagonal_normal_cases():
    """Parabolic profiles with a random offset and dent, loads, exact P and warm starts
    (the exact P with relative noise of 1e-3, 1e-6 and 1e-9)."""
    rng = np.random.default_rng(0)
    m = 6000
    s = rng.uniform(-0.5, 0.5, (m, 1)) * DX
    dent = rng.uniform(0, 2e-4, (m, 1)) * np.exp(-((X - rng.uniform(-0.02, 0.02, (m, 1))) / 0.01) ** 2)
    H = 0.5 * (X - s) ** 2 + dent
    W = 6.4e-5 * rng.uniform(0.5, 2, m)
    gamma = bisect(lambda g: DX * np.sum(np.maximum(g - H, 0), axis=1) / C, H.min(1), H.min(1) + 1.0, W)
    P_ex = np.maximum(gamma[:, None] - H, 0) / C
    noise = np.array([1e-3, 1e-6, 1e-9])[np.arange(m) % 3, None]
    P0 = P_ex * (1 + noise * rng.standard_normal((m, N_CELLS)))
    return H, W, P_ex, P0


def test_normal_solver_is_exact_on_a_diagonal_operator(diagonal_normal_cases):
    H, W, P_ex, P0 = diagonal_normal_cases
    solve = jax.jit(jax.vmap(lambda h, w, p0: solve_normal_lcp(lambda p: C * p, C, h, w, DX, p0)))
    res = solve(H, W, P0)
    err = np.max(np.abs(np.asarray(res.P) - P_ex), axis=1) / P_ex.max(axis=1)
    bad = np.flatnonzero(err > 1e-12)
    assert bad.size == 0, f"{bad.size} of {len(W)} solves wrong (worst {err.max():.3g}), cases {bad[:5]}"
    assert np.all(np.asarray(res.converged))
    gamma_ex = np.max(np.where(P_ex > 0, C * P_ex + H, -np.inf), axis=1)
    assert np.max(np.abs(np.asarray(res.gamma) - gamma_ex) / gamma_ex) < 1e-12


def test_tangential_solver_is_exact_on_a_diagonal_operator():
    rng = np.random.default_rng(1)
    b = 0.3 * 0.003 * np.maximum(1 - (X / 0.025) ** 2, 0)
    m = 6000
    R = 1e-4 * X / 0.025 + rng.uniform(-1, 1, (m, 1)) * 1e-5
    T = rng.uniform(-0.9, 0.9, m) * DX * b.sum()
    kk = bisect(lambda c: DX * np.sum(np.clip((c + R) / C, -b, b), axis=1), -10.0, 10.0, T)
    Q_ex = np.clip((kk[:, None] + R) / C, -b, b)
    noise = np.array([1e-3, 1e-6, 1e-9])[np.arange(m) % 3, None]
    Q0 = Q_ex * (1 + noise * rng.standard_normal((m, N_CELLS)))
    bj = jnp.asarray(b)
    force = jax.jit(jax.vmap(lambda r, t, q0: solve_tangential_box(lambda q: C * q, C, r, bj, DX, q0, T=t)))
    res = force(R, T, Q0)
    err = np.max(np.abs(np.asarray(res.q) - Q_ex), axis=1) / b.max()
    bad = np.flatnonzero(err > 1e-12)
    assert bad.size == 0, f"force control: {bad.size} of {len(T)} solves wrong (worst {err.max():.3g})"
    assert np.all(np.asarray(res.converged))
    # creepage control: the slip c given, q = clip((c + r)/C, -b, b) directly
    creep = jax.jit(jax.vmap(lambda r, c, q0: solve_tangential_box(lambda q: C * q, C, r, bj, DX, q0, c=c)))
    cs = rng.uniform(-2e-4, 2e-4, len(T))
    ex = np.clip((cs[:, None] + R) / C, -b, b)
    res = creep(R, cs, ex * (1 + 1e-6 * rng.standard_normal(ex.shape)))
    assert np.max(np.abs(np.asarray(res.q) - ex)) / b.max() < 1e-12


@pytest.fixture(scope="module")
def dense_operator():
    """The half-plane's log kernel on 48 cells plus a layer compliance (SPD)."""
    n, dx = 48, 0.05
    G = log_kernel_matrix(n, dx, default_reference_length(n * dx))
    A = G + 0.02 * np.eye(n)
    assert np.linalg.eigvalsh(0.5 * (A + A.T)).min() > 0
    x = (np.arange(n) - n / 2 + 0.5) * dx
    return A, x, dx


def active_set_normal(A, h, W, dx):
    """The normal problem by a primal active-set method (numpy): solve the equalities on
    the set, drop cells with P < 0, add cells that penetrate, until it holds."""
    n = len(h)
    S = h <= np.sort(h)[n // 4]
    for _ in range(200):
        idx = np.flatnonzero(S)
        k = idx.size
        M = np.zeros((k + 1, k + 1))
        M[:k, :k], M[:k, k], M[k, :k] = A[np.ix_(idx, idx)], -1.0, dx
        sol = np.linalg.solve(M, np.concatenate([-h[idx], [W]]))
        P = np.zeros(n)
        P[idx] = sol[:k]
        gap = A @ P + h - sol[k]
        if P.min() < 0:
            S = S & (P > 0)          # drop the cells pulled into tension first
        elif gap.min() < -1e-13 * np.abs(h).max():
            S = S | (gap < 0)        # then admit the cells that penetrate
        else:
            return P, sol[k]
    raise RuntimeError("active set did not settle")


def test_normal_solver_matches_an_active_set_solve(dense_operator):
    A, x, dx = dense_operator
    Aj = jnp.asarray(A)
    solve = jax.jit(lambda h, W: solve_normal_lcp(lambda p: Aj @ p, A[0, 0], h, W, dx, jnp.zeros(len(h)),
                                                  tol=1e-13, max_iter=2000))
    rng = np.random.default_rng(2)
    for k in range(8):
        h = 0.5 * (x - rng.uniform(-0.2, 0.2)) ** 2 + 0.02 * np.sin(rng.uniform(2, 6) * x) ** 2
        W = rng.uniform(0.02, 0.2)
        P_ref, g_ref = active_set_normal(A, h, W, dx)
        res = solve(h, W)
        assert bool(res.converged)
        assert np.max(np.abs(np.asarray(res.P) - P_ref)) < 1e-9 * P_ref.max(), k
        assert abs(float(res.gamma) - g_ref) < 1e-9 * abs(g_ref), k


def test_tangential_solver_matches_a_bounded_minimiser(dense_operator):
    A, x, dx = dense_operator
    Aj = jnp.asarray(A)
    b = 0.3 * np.maximum(1 - (x / 0.8) ** 2, 0)
    solve = jax.jit(lambda r, c: solve_tangential_box(lambda q: Aj @ q, A[0, 0], r, jnp.asarray(b), dx,
                                                      jnp.zeros(len(x)), c=c, tol=1e-13, max_iter=5000))
    rng = np.random.default_rng(3)
    for k in range(6):
        r = 0.05 * x + 0.01 * rng.standard_normal(len(x))
        c = rng.uniform(-0.02, 0.02)
        ref = scipy.optimize.minimize(lambda q: 0.5 * q @ A @ q - (c + r) @ q, np.zeros(len(x)),
                                      jac=lambda q: A @ q - (c + r), method="L-BFGS-B",
                                      bounds=list(zip(-b, b)), options=dict(ftol=1e-16, gtol=1e-13, maxiter=20000))
        res = solve(r, c)
        assert bool(res.converged)
        assert np.max(np.abs(np.asarray(res.q) - ref.x)) < 1e-6 * b.max(), k


def _kkt_box(A, q, c, b, r):
    """The largest violation of the box problem's optimality conditions, relative to
    max |r|: |gradient| on free cells, the gradient pointing out of the box on bound ones
    (gradient g = A q - r - c)."""
    g = A @ q - r - c
    free = (q > -b) & (q < b)
    v = np.where(free, np.abs(g), 0.0)
    v = np.maximum(v, np.where((q >= b) & (b > 0), np.maximum(g, 0.0), 0.0))
    v = np.maximum(v, np.where((q <= -b) & (b > 0), np.maximum(-g, 0.0), 0.0))
    return v.max() / np.abs(r).max()


def _cold_cases(m, layer=0.0):
    """m parabolic profiles with random offsets and loads on 100 cells, the dense log
    kernel (plus ``layer`` times I); returns (n, dx, A, x, H, W, rng)."""
    n, dx = 100, 0.002
    A = log_kernel_matrix(n, dx, default_reference_length(n * dx)) + layer * np.eye(n)
    x = (np.arange(n) - n / 2 + 0.5) * dx
    rng = np.random.default_rng(5)
    H = 0.5 * (x - rng.uniform(-0.1, 0.1, (m, 1)) * x.max()) ** 2
    W = rng.uniform(0.2, 1.0, m) * 1e-4
    return n, dx, A, x, H, W, rng


def test_force_controlled_box_solves_stop_only_at_the_solution():
    """Warm-started force-controlled solves on the bare log kernel (100 cells, Carter's
    operator): each returns the cold solve's traction and meets the optimality
    conditions. The conjugation used to carry on over a free set a clip had changed:
    the next step was ~1e-13 long and read as convergence, in 49 of 400 of these solves
    2.2 % of mu p off the solution (found by an independent review)."""
    n, dx, A, x, H, W, rng = _cold_cases(m := 400)
    Aj = jnp.asarray(A)
    normal = jax.jit(jax.vmap(lambda h, w, p0: solve_normal_lcp(lambda p: Aj @ p, A[0, 0], h, w, dx, p0)))
    P = np.asarray(normal(H, W, jnp.zeros((m, n))).P)
    b = 0.3 * P
    R = 1e-3 * x / x.max() * A[0, 0] * b.max(axis=1, keepdims=True)
    T = rng.uniform(-0.8, 0.8, m) * dx * b.sum(1)
    box = jax.jit(jax.vmap(lambda r, bb, t, q0: solve_tangential_box(lambda q: Aj @ q, A[0, 0], r, bb, dx, q0, T=t)))
    cold = box(R, b, T, jnp.zeros((m, n)))
    Q = np.asarray(cold.q)
    warm = box(R, b, T, Q * (1 + 1e-10 * rng.standard_normal(Q.shape)))
    assert np.all(np.asarray(cold.converged)) and np.all(np.asarray(warm.converged))
    off = np.max(np.abs(np.asarray(warm.q) - Q), axis=1) / b.max(axis=1)
    assert off.max() < 1e-7, f"{int((off > 1e-7).sum())} of {m} warm solves off, worst {off.max():.3g}"
    for res in (cold, warm):
        q, c = np.asarray(res.q), np.asarray(res.c)
        worst = max(_kkt_box(A, q[k], c[k], b[k], R[k]) for k in range(m))
        assert worst < 1e-6, worst


def test_a_breakdown_is_not_convergence():
    """A zero operator (no curvature: t.A t = 0 off the round-off floor) is a breakdown:
    the solvers report non-convergence. Before, alpha = 0 made a zero step that read as
    converged, at the warm start."""
    h = jnp.asarray(0.5 * X ** 2)
    P0 = jnp.asarray(np.maximum(1e-3 - 0.5 * X ** 2 * 10, 0.0) + 1e-4)
    res = solve_normal_lcp(lambda p: 0.0 * p, 1.0, h, 1e-5, DX, P0, max_iter=20)
    assert not bool(res.converged) and int(res.iterations) == 20
    b = jnp.asarray(0.3 * 0.003 * np.maximum(1 - (X / 0.025) ** 2, 0))
    r = jnp.asarray(1e-4 * X / 0.025)
    res = solve_tangential_box(lambda q: 0.0 * q, 1.0, r, b, DX, 0.1 * b, c=0.0, max_iter=20)
    assert not bool(res.converged) and int(res.iterations) == 20


def test_the_returned_products_are_the_operator_applied_to_the_result():
    """`NormalResult.AP` and `TangentialResult.Aq` are the products the iterations carry
    (the step reuses them for the slip, full sliding and the energy: four products fewer
    a step); they must be A P and A q to round-off, whichever way the loop ended
    (converged, capped, warm or cold; force and creepage control)."""
    n, dx = 120, 0.002
    rng = np.random.default_rng(11)
    x = (np.arange(n) - n / 2 + 0.5) * dx
    m = 60
    worst = 0.0
    for c_layer in (0.0, 0.02):   # the bare log kernel, and a layer's compliance on it
        A = log_kernel_matrix(n, dx, default_reference_length(n * dx)) + c_layer * np.eye(n)
        Aj = jnp.asarray(A)
        H = 0.5 * (x - rng.uniform(-0.1, 0.1, (m, 1)) * x.max()) ** 2
        W = rng.uniform(0.2, 1.0, m) * 1e-4
        b = None
        for cap in (500, 3):   # converged, and stopped by the iteration cap
            normal = jax.jit(jax.vmap(lambda h, w, p0: solve_normal_lcp(
                lambda p: Aj @ p, A[0, 0], h, w, dx, p0, max_iter=cap)))
            res = normal(H, W, jnp.zeros((m, n)))
            P, AP = np.asarray(res.P), np.asarray(res.AP)
            worst = max(worst, np.max(np.abs(AP - P @ A.T) / np.max(np.abs(P @ A.T), axis=1,
                                                                     keepdims=True)))
            if b is None:
                b = 0.3 * P
        R = 1e-3 * x / x.max() * A[0, 0] * b.max(axis=1, keepdims=True)
        T = rng.uniform(-0.8, 0.8, m) * dx * b.sum(1)
        cr = rng.uniform(-1, 1, m) * 1e-3 * A[0, 0] * b.max(axis=1)
        force = jax.jit(jax.vmap(lambda r, bb, t, q0: solve_tangential_box(
            lambda q: Aj @ q, A[0, 0], r, bb, dx, q0, T=t)))
        creep = jax.jit(jax.vmap(lambda r, bb, k, q0: solve_tangential_box(
            lambda q: Aj @ q, A[0, 0], r, bb, dx, q0, c=k)))
        for res in (force(R, b, T, jnp.zeros((m, n))), creep(R, b, cr, jnp.zeros((m, n))),
                    force(R, b, T, 0.5 * b)):
            q, Aq = np.asarray(res.q), np.asarray(res.Aq)
            ref = q @ A.T
            scale = np.maximum(np.max(np.abs(ref), axis=1, keepdims=True), 1e-300)
            worst = max(worst, np.max(np.abs(Aq - ref) / scale))
    assert worst < 1e-13, worst


def test_a_batch_of_solves_takes_each_lanes_own_branch():
    """Vmapped over a batch with the lanes' axis named (`lanes=`, as
    `transient.core.batched` runs the step), the solvers reduce their one-product branch
    over the batch (`contact.cheap_or_costly`); each lane must still take its own branch: the
    results equal, bitwise, those of a per-lane `lax.cond` (vmapped with lanes=None,
    which JAX runs as a select over both branches). Cold starts (the first iterations
    clip and admit cells, so lanes need the fresh product at different iterations),
    unloaded and negative-load lanes included. A stale product in the batched branch
    (measured by an independent review) fails this."""
    n, dx, A, x, H, W, rng = _cold_cases(m := 24, layer=0.01)
    Aj = jnp.asarray(A)
    W[3], W[7] = 0.0, -1.0
    mv = lambda p: p @ Aj

    def same(a, b):
        return all(np.array_equal(np.asarray(u), np.asarray(v)) for u, v in zip(a, b))

    normal = lambda lanes: lambda h, w, p0: solve_normal_lcp(mv, A[0, 0], h, w, dx, p0, lanes=lanes)
    P0 = np.zeros((m, n))
    per_lane = jax.jit(jax.vmap(normal(None)))(H, W, P0)
    batched = jax.jit(jax.vmap(normal("lanes"), axis_name="lanes"))(H, W, P0)
    assert same(per_lane, batched)
    its = np.asarray(batched.iterations)
    assert len(set(its[W > 0].tolist())) > 1 and np.all(its[W <= 0] == 0)
    b = 0.3 * np.asarray(batched.P)
    R = 1e-3 * x / x.max() * A[0, 0] * np.maximum(b.max(axis=1, keepdims=True), 1e-12)
    T = rng.uniform(-0.8, 0.8, m) * dx * b.sum(1)
    for kind in ("force", "creepage"):
        def box(lanes):
            if kind == "force":
                return lambda r, bb, t, q0: solve_tangential_box(mv, A[0, 0], r, bb, dx, q0, T=t, lanes=lanes)
            return lambda r, bb, t, q0: solve_tangential_box(mv, A[0, 0], r, bb, dx, q0, c=1e2 * t,
                                                             lanes=lanes)
        a = jax.jit(jax.vmap(box(None)))(R, b, T, np.zeros((m, n)))
        c = jax.jit(jax.vmap(box("lanes"), axis_name="lanes"))(R, b, T, np.zeros((m, n)))
        assert same(a, c), kind
        assert len(set(np.asarray(c.iterations).tolist())) > 1, kind
