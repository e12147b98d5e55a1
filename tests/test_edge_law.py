"""The sub-cell contact-edge estimate (`transient.core.stepper._interval`) across the layer's
spring, from very stiff (C = 1e-4: the edge's boundary layer ell = C/pi is far
thinner than a cell, a square-root edge) to soft (C = 1: a linear, Winkler edge).

The pressures are the discrete contact solutions themselves (the transient's log
kernel and layer spring on its grid, at rest: an elastic layer, no dashpot), solved
here exactly by an active set at 8 offsets of the grid against the cylinder; the
reference is the steady solver's continuous contact width (`steady.solve_normal`,
K = 0). The grid is the default resolution (64 cells per contact width)."""

from __future__ import annotations

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from steady import solve_normal
from transient.core.kernels import log_kernel_matrix
from transient.core.stepper import _interval

jax.config.update("jax_enable_x64", True)

CELLS = 64
N = CELLS + 40
OFFSETS = np.linspace(0.0, 1.0, 8, endpoint=False)


def _static_contact(c, W, dx, off):
    """The discrete contact at rest: (G + c I) P - gamma = -x^2/2 on the contact,
    dx sum P = W, P >= 0, gap >= 0 outside (active set). Returns (x, P)."""
    x = (np.arange(N) - N // 2 + off) * dx
    A = log_kernel_matrix(N, dx, 4 * N * dx) + c * np.eye(N)
    S = np.abs(x) < 0.25 * N * dx
    for _ in range(200):
        i = np.flatnonzero(S)
        m = len(i)
        M = np.zeros((m + 1, m + 1))
        M[:m, :m], M[:m, m], M[m, :m] = A[np.ix_(i, i)], -1.0, dx
        sol = np.linalg.solve(M, np.concatenate([-0.5 * x[i] ** 2, [W]]))
        P = np.zeros(N)
        P[i] = sol[:m]
        gap = A @ P + 0.5 * x**2 - sol[m]
        if (P >= 0).all() and (gap[~S] >= -1e-14).all():
            return x, P
        S = (S & (P >= 0)) if (P < 0).any() else (S | (gap < -1e-14))
    raise AssertionError("active set did not settle")


@pytest.fixture(scope="module")
def edges():
    """One compiled `_interval` (ell traced) for every case."""
    return jax.jit(lambda P, x, dx, ell: _interval(P > 0, P, x, dx, ell)[:2])


@pytest.mark.parametrize("W", [1e-3, 1e-2])
@pytest.mark.parametrize("C", [1e-4, 1e-3, 1e-2, 0.1, 1.0])
def test_contact_width_lands_on_steady_across_the_layer_spring(edges, C, W):
    # the half-width averaged over grid offsets (a rolling contact sweeps them all);
    # the old linear-zero estimate was off by 4e-3 to 7e-3 at C <= 1e-3 here
    D = solve_normal(0.0, C, W).D
    dx = 2 * D / CELLS
    widths = []
    for off in OFFSETS:
        x, P = _static_contact(C, W, dx, off)
        left, right = edges(jnp.asarray(P), jnp.asarray(x), dx, C / np.pi)
        widths.append(0.5 * (float(right) - float(left)))
    assert abs(np.mean(widths) / D - 1) < 1e-3


def test_a_pressure_jump_is_placed_at_the_cell_boundary(edges):
    # a pressure that does not vanish at its edges (a parallel dashpot's inlet): a
    # plateau with a gentle slope, the jump on the faces between cells 20|21 and 60|61
    n, dx = 80, 0.01
    x = dx * np.arange(n)
    P = np.where((np.arange(n) > 20) & (np.arange(n) <= 60), 1.0 + 0.02 * (x - x[20]), 0.0)
    for ell in (0.0, 0.3 * dx):
        left, right = edges(jnp.asarray(P), jnp.asarray(x), dx, ell)
        assert float(left) == pytest.approx(x[20] + 0.5 * dx, abs=0.05 * dx)
        assert float(right) == pytest.approx(x[60] + 0.5 * dx, abs=0.05 * dx)
