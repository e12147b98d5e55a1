"""Influence operators on the uniform grid of base material points (fixed frame).

Scaled units (docs/model.md section 3): lengths over R, stresses P = 2p/(pi E*),
q = 2 tau/(pi E*). In these units the half-plane pair of eqs. 1.10-1.11
(docs/model.md section 2) reads, for tractions that are constant on cells of width dx:

    (v1 + v2)(x_i) =  (G P)_i,      (u1 - u2)(x_i) = -(G q)_i - beta (B P)_i

with the log-kernel matrix (the cell integral of -ln|x - s|/ell)

    G_ij = -int_{x_j - dx/2}^{x_j + dx/2} ln(|x_i - s| / ell) ds
         = -[F(d + dx/2) - F(d - dx/2)] + dx ln(ell),   d = x_i - x_j,
    F(u) = u ln|u| - u,

and B the antisymmetric integral of d(u1-u2)/dx's -beta P term,

    (B P)_i = (dx/2) (sum_{j<i} P_j - sum_{j>i} P_j),

i.e. the tangential surface displacement of a half-plane under normal line loads,
u_x = -(k/2) P sgn(x - s) (Johnson, Contact Mechanics, eq. 2.19), whose rigid part is
fixed by symmetry (unlike the log kernel's constant): a cylinder pressed at rest onto an
unlike base gets an antisymmetric shear with no net force (tested).

The 2D caveat (docs/model.md section 4): displacements are fixed only up to a constant,
here through the reference length ell. Load-controlled pressure and force-controlled
shear do not depend on ell (the constant W ln(ell), T ln(ell) is absorbed into the
approach and the rigid slip); G is positive definite only for ell large compared
with the window, so the default ell is a few window lengths (see `default_reference_length`).
G depends only on i - j: one Toeplitz matrix serves every window position.
"""

from __future__ import annotations

import numpy as np

__all__ = ["log_kernel_matrix", "beta_operator", "default_reference_length"]


def _F(u: np.ndarray) -> np.ndarray:
    """F(u) = u ln|u| - u, with F(0) = 0 (antiderivative of ln|u|)."""
    out = np.zeros_like(u)
    nz = u != 0.0
    out[nz] = u[nz] * np.log(np.abs(u[nz])) - u[nz]
    return out


def log_kernel_matrix(n: int, dx: float, ell: float) -> np.ndarray:
    """G (n, n) of the module docstring: normal displacement at cell centres per unit
    scaled pressure on each cell, lengths over R. Symmetric Toeplitz, float64."""
    if not (n >= 1 and dx > 0 and ell > 0):
        raise ValueError(f"log_kernel_matrix: need n >= 1, dx > 0, ell > 0 (got {n}, {dx}, {ell})")
    d = dx * np.arange(n, dtype=np.float64)
    g = -(_F(d + dx / 2) - _F(d - dx / 2)) + dx * np.log(ell)
    idx = np.abs(np.arange(n)[:, None] - np.arange(n)[None, :])
    return g[idx]


def beta_operator(P, dx):
    """(B P) of the module docstring, (n,) -> (n,), for numpy or jax arrays (O(n):
    cumulative sums, no matrix)."""
    c = P.cumsum()
    return dx * (c - 0.5 * P - 0.5 * c[-1])


def default_reference_length(window_length: float) -> float:
    """ell = 4 window lengths: G is then safely positive definite (docs/model.md 5b asks
    for ell of the order of the window or more)."""
    return 4.0 * window_length
