"""The discrete model of a transient run: grid, active window, operators, controls.

Everything here is in the scaled units of `transient.core.kernels` (lengths over R,
stresses over pi E*/2, loads and forces per length over pi R E*/2), time in seconds.
Built once per run from a `steady.Problem` and the control tables; the time step
(`transient.core.stepper`) only reads it.

Grid (fixed frame, docs/model.md section 4): n_grid cells of width dx centred at
x_j = x0 + j dx. The active window is n_win consecutive cells around the cylinder;
its operators are the same Toeplitz matrices at every position. `Grid` is the one
home of these numbers and of the time step (with SI views); `grid_layout`,
`widen_window`, `time_step` and `reference_length` are the rules that choose them (also
for a batch of points sharing one grid's cell counts, `transient.batch`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from steady.params import Problem
from steady import reference as ref

from .compiled import bucket, window_bucket
from .core.kernels import default_reference_length, log_kernel_matrix
from .core.layer import LayerLaw, creep_compliance, instantaneous_compliance
from .core.model import Model
from .scenario import Scenario

__all__ = ["Model", "Grid", "Discretisation", "build_model", "estimate_half_width", "grid_layout",
           "widen_window", "time_step", "reference_length"]


def _steady_half_width(problem: Problem, W: float, V: float, elastic: bool) -> float:
    """Half-width (b + a)/(2R) = D of the steady rolling contact at the peak load and
    speed, from `steady.solve_normal` (it sizes the grid so that `cells_per_contact`
    means what it says); the Hertz/Winkler estimate at rest or if the solve fails;
    Hertz's exact half-width without a layer.
    A general law (not the paper's Maxwell element): the static contact with the
    creep compliance J over the passage time 2 D R/V (a fixed point, a few sweeps
    from the instantaneous compliance; an estimate for sizing); at rest, a solid's
    equilibrium contact (compliance 1/e_inf), a fluid's instantaneous one."""
    from steady import solve_normal

    if problem.layer is None and elastic and V > 0:
        # bare half-planes rolling: the steady contact is Hertz's at every speed
        # (docs/model.md 5.1; steady.solve_normal gives it to 1e-9 at 0.15 s of
        # factorisations); at rest the estimate below, as before
        return ref.hertz_half_width(W)
    if not problem.is_maxwell:
        n = problem.scaled_layer()[0]
        D = estimate_half_width(problem, W)
        if V == 0 and n.e_inf > 0:  # a solid at rest: its steady state is the equilibrium
            return _static_half_width(problem, W, 1.0 / n.e_inf, elastic)
        if V > 0:
            for _ in range(4):
                J = creep_compliance(n, 2 * D * problem.radius_m / V)
                D = _static_half_width(problem, W, J, elastic)
        return D
    r = problem.rates()
    if V > 0 and (r["C"] > 0 or elastic):
        try:
            return solve_normal(r["k_n"] * problem.radius_m / V, r["C"], W, elastic=elastic).D
        except (ValueError, ArithmeticError, RuntimeError, np.linalg.LinAlgError):
            pass
    return estimate_half_width(problem, W)


def _static_half_width(problem: Problem, W: float, compliance: float, elastic: bool) -> float:
    """Half-width over R of the static contact with the layer compliance given
    (`steady.solve_normal` with K = 0); Hertz/Winkler estimate if that fails."""
    from steady import solve_normal

    if compliance > 0:
        try:
            return solve_normal(0.0, compliance, W, elastic=elastic).D
        except (ValueError, ArithmeticError, RuntimeError, np.linalg.LinAlgError):
            pass
    aH = ref.hertz_half_width(W) if elastic else 0.0
    return 1.1 * max(aH, ref.winkler_half_width(compliance, W) if compliance > 0 else 0.0)


def _rest_time_s(time_s: np.ndarray, velocity_m_per_s: np.ndarray) -> float:
    """Total time spent at rest (table segments with V = 0 at both ends) [s]."""
    V = np.asarray(velocity_m_per_s, float)
    still = (V[1:] == 0) & (V[:-1] == 0)
    return float(np.sum(np.diff(np.asarray(time_s, float))[still]))


def _slow_time_s(time_s: np.ndarray, velocity_m_per_s: np.ndarray) -> float:
    """Time spent at or near rest [s]: table segments with V = 0 at both ends, and half
    of those that start or end at rest (ramps), where the layer creeps under the load."""
    V = np.asarray(velocity_m_per_s, float)
    dt = np.diff(np.asarray(time_s, float))
    z0, z1 = V[:-1] == 0, V[1:] == 0
    return float(np.sum(dt[z0 & z1]) + 0.5 * np.sum(dt[z0 ^ z1]))


def _creep_half_width(problem: Problem, W: float, t_slow: float, elastic: bool) -> float:
    """Largest contact half-width over R while the cylinder is at (or near) rest: the
    static contact with the layer's creep compliance J(t_slow) (Maxwell: C + k_n t_slow)
    (an upper bound: creep under a constant pressure; the pressure at a point only
    falls as the contact spreads), from `steady.solve_normal` with K = 0."""
    from steady import solve_normal

    if problem.is_maxwell:
        r = problem.rates()
        Ceff, extra = r["C"] + r["k_n"] * t_slow, r["k_n"] * t_slow
    else:
        Ceff = creep_compliance(problem.scaled_layer()[0], t_slow)
        extra = Ceff - instantaneous_compliance(problem.scaled_layer()[0])
    if Ceff > 0:
        try:
            return solve_normal(0.0, Ceff, W, elastic=elastic).D
        except (ValueError, ArithmeticError, RuntimeError, np.linalg.LinAlgError):
            pass
    return estimate_half_width(problem, W, extra)


def estimate_half_width(problem: Problem, W: float, extra_compliance: float = 0.0) -> float:
    """A cheap upper-ish estimate of the contact half-width a/R at scaled load W:
    the larger of Hertz (docs/model.md 5.1) and Winkler (5.3) with the layer's compliance
    C + extra_compliance (dashpot creep; a general law: its instantaneous compliance);
    used only to size the grid and window."""
    aH = ref.hertz_half_width(W)
    from steady.operating import layer_compliance

    Ceff = layer_compliance(problem) + extra_compliance
    aW = ref.winkler_half_width(Ceff, W) if Ceff > 0 else 0.0
    return 1.1 * max(aH, aW)


@dataclass(frozen=True)
class Grid:
    """The run's grid and time step: what `build_model` chose, the one home of the
    discretisation's numbers (docs/model.md section 4).

    Scaled units of `transient.core.kernels` (lengths over R), time in seconds:
    dx: cell width; x0: first cell centre (fixed frame; x_j = x0 + j dx);
    n_grid: cells of the grid; n_win: cells of the active window (even);
    dt_s: time step [s]; n_steps: steps to the end time;
    a_est: estimated contact half-width at the peak load and speed (sizes dx);
    a_max: the largest estimated half-width, creep at rest included (sizes the window
    and the margins); reference_length: the log kernel's reference length;
    radius_m: the cylinder radius R [m], the length scale of the SI views
    (``dx_m``, ``x0_m``, ``a_est_m``, ``a_max_m``, ``reference_length_m``, ``x_m``).
    `transient.core.model.Model` carries dx, x0, n_grid, n_win copied from it.
    """

    dx: float
    x0: float
    n_grid: int
    n_win: int
    dt_s: float
    n_steps: int
    a_est: float
    a_max: float
    reference_length: float
    radius_m: float

    @property
    def dx_m(self) -> float:
        """Cell width [m]."""
        return self.dx * self.radius_m

    @property
    def x0_m(self) -> float:
        """First cell centre, fixed frame [m]."""
        return self.x0 * self.radius_m

    @property
    def a_est_m(self) -> float:
        """Estimated contact half-width at the peak load and speed [m]."""
        return self.a_est * self.radius_m

    @property
    def a_max_m(self) -> float:
        """Largest estimated contact half-width (creep at rest included) [m]."""
        return self.a_max * self.radius_m

    @property
    def reference_length_m(self) -> float:
        """The log kernel's reference length [m]."""
        return self.reference_length * self.radius_m

    @property
    def x(self) -> np.ndarray:
        """Cell centres over R, fixed frame (n_grid,) (as `Model.x_grid`)."""
        return self.x0 + self.dx * np.arange(self.n_grid)

    @property
    def x_m(self) -> np.ndarray:
        """Cell centres [m], fixed frame (n_grid,): the run file's ``x_m``."""
        return self.x * self.radius_m


# The former name of `Grid` (its SI attributes dx_m, dt_s, ... are Grid's views).
Discretisation = Grid


def grid_layout(numerics, a_est, a_max, position_range,
                min_window: int = 0) -> tuple[float, int, float, int]:
    """(dx, n_win, x0, n_grid) of the grid (scaled, over R; docs/model.md section 4) for
    one point or several sharing it (`transient.batch`): a_est, a_max: the estimated
    contact half-widths over R (scalars or (n,)); position_range: the travel's
    (min, max) of X_c over R, (2,) or (n, 2); min_window: at least this many window
    cells (a batch's common window, `transient.batch.batch_models`).

    The cell dx = 2 min(a_est)/cells_per_contact; the window n_win (even) spans
    window_contact_widths x the largest contact 2 max(a_max); the grid covers every
    travel with a margin of grid_margin_contact_widths x 2 a_max plus half the window
    on each side; x0 is its first cell centre."""
    a_est, a_max = np.atleast_1d(a_est), np.atleast_1d(a_max)
    rng = np.atleast_2d(position_range)
    dx = 2 * float(a_est.min()) / numerics.cells_per_contact
    # a cell count within 1e-9 (relative) of a whole number is that number (as `time_step`'s
    # step count): a contact of a_max = a_est spans exactly window_contact_widths
    # cells_per_contact cells, which the division's round-off made 2 cells more (98 instead
    # of 96 for some 6 % of contacts, measured), and the next window bucket up
    n_win = int(math.ceil(numerics.window_contact_widths * 2 * float(a_max.max()) / dx * (1.0 - 1e-9)))
    n_win = max(n_win + n_win % 2, int(min_window) + int(min_window) % 2)
    margin = numerics.grid_margin_contact_widths * 2 * a_max + 0.5 * n_win * dx
    x0 = float(np.min(rng[:, 0] - margin))
    n_grid = int(math.ceil(float(np.max(rng[:, 1] + margin) - x0) / dx)) + 1
    return dx, n_win, x0, n_grid


def widen_window(n_win: int, x0: float, n_grid: int, dx: float, to: int) -> tuple[int, float, int]:
    """(n_win, x0, n_grid) with the window widened to ``to`` >= n_win cells (a shape
    bucket): the extra cells split over both ends (the window stays centred on the
    contact), the grid extended by as many cells, half of them before x0 (the cell
    centres x0 + j dx stay on the same lattice). The extra window cells lie outside the
    contact (P = 0 there): the solution is the same to the solvers' tolerance. Used by
    `build_model` (`transient.compiled.window_bucket`) and a batch
    (`transient.batch`, its coarser buckets)."""
    extra = int(to) - int(n_win)
    if extra < 0:
        raise ValueError(f"widen_window: to = {to} < n_win = {n_win}")
    return int(to), x0 - (extra // 2) * dx, int(n_grid) + extra


def time_step(numerics, dx: float, radius_m: float, V_peak: float,
              t_end: float) -> tuple[float, int]:
    """(dt [s], n_steps): `numerics.dt_s`, else cells_per_step cells of dx (over R) at the
    peak speed V_peak [m/s] > 0, shortened (or lengthened by at most 1e-9 of itself) so
    that n_steps whole steps end at t_end [s]."""
    dt = (float(numerics.dt_s) if numerics.dt_s is not None
          else numerics.cells_per_step * dx * radius_m / V_peak)
    # a step count within 1e-9 (relative) of a whole number is that number: the sizing
    # estimates are kept to 10 digits (build_model), which moves a travel of exactly N
    # cells of the unrounded dx (the tests' rolling cases) by up to 5e-10 of N; the step
    # then grows by at most 1e-9, the tolerance of `transient.validity`'s step check
    n_steps = max(1, int(math.ceil(t_end / dt * (1.0 - 1e-9))))
    return t_end / n_steps, n_steps


def reference_length(numerics, radius_m: float, n_win: int, dx: float) -> float:
    """The log kernel's reference length over R: `numerics.reference_length_m`, else
    `transient.core.kernels.default_reference_length` of the window n_win dx."""
    return (numerics.reference_length_m / radius_m if numerics.reference_length_m is not None
            else default_reference_length(n_win * dx))


def build_model(scenario: Scenario, *, elastic: bool = True,
                half_width: float | None = None) -> tuple[Model, Grid]:
    """Discretise a scenario for the transient simulator.

    The cell width follows from `numerics.cells_per_contact` over the estimated
    contact width at the peak load (the creep of one passage at the peak speed
    included); the window from the largest estimated contact (creep over the time
    at rest included); the grid from the travel and margins, its cell count rounded
    up to a shape bucket (`transient.compiled.bucket`); the time step from `cells_per_step` at the peak speed, or
    `dt_s`. ``elastic=False`` switches off the bodies' elasticity (G = 0: rigid
    bodies on the layer, the setting of paper eq. 2.5; a reference mode, not a
    scenario key). Returns the model and its `Grid` (the model's dx, x0, n_grid,
    n_win are the grid's).

    half_width: the steady contact half-width D = (a + b)/(2R) at the peak load and
    speed, where the caller has solved it already (a sweep's steady reference: the same
    `steady.solve_normal` problem); it replaces the sizing solve. None: solved here.
    """
    from . import configure_jax

    configure_jax()  # float64 arrays below
    problem, numerics = scenario.problem, scenario.numerics
    R = problem.radius_m
    Fs = problem.force_scale_N_per_m
    t = np.asarray(scenario.time_s, dtype=np.float64)
    Wt = np.asarray(scenario.normal_load_N_per_m, dtype=np.float64) / Fs
    Vt = np.asarray(scenario.velocity_m_per_s, dtype=np.float64)
    W_peak = float(Wt.max())
    V_peak = float(np.abs(Vt).max())
    if half_width is None:
        a_est = _steady_half_width(problem, W_peak, V_peak, elastic)
    else:
        a_est = float(half_width)
        if not (math.isfinite(a_est) and a_est > 0):
            raise ValueError(f"half_width = {half_width!r}: the contact half-width over R "
                             "must be a finite number > 0")
    t_slow = _slow_time_s(t, Vt)
    a_max = max(a_est, _creep_half_width(problem, W_peak, t_slow, elastic)) if t_slow > 0 else a_est
    # the sizing estimates to 10 significant digits: the steady solves' last bits follow
    # the BLAS's thread count (LU's order of operations), and the grid, hence every float
    # of the run, followed them (measured: a run in a process with two OpenBLAS threads
    # and its resumption in one with one thread differed by 4e-14 in the approach)
    a_est, a_max = (float(f"{a:.10g}") for a in (a_est, a_max))
    dx, n_win_raw, x0, n_grid = grid_layout(numerics, a_est, a_max,
                                            np.asarray(scenario.position_range_m, float) / R)
    t_end = float(t[-1] - t[0])
    # the log kernel's reference length from the window as laid out (the approach's
    # datum does not move with the bucket below)
    ell = reference_length(numerics, R, n_win_raw, dx)
    # the window's and the grid's cell counts rounded up to shape buckets (at most 12.5 %
    # and 25 % more: `window_bucket`, `bucket`; extra window cells outside the contact,
    # virgin layer beyond the travel: the same results to the solvers' tolerance), so
    # that another radius, load, layer or travel of the same resolution mostly finds its
    # compiled chunk (`transient.compiled`; the window's cell count follows the ratio of
    # the largest to the peak contact, which changes with the load and the layer's creep)
    n_win, x0, n_grid = widen_window(n_win_raw, x0, n_grid, dx, window_bucket(n_win_raw))
    n_grid = bucket(n_grid)
    if numerics.dt_s is None and V_peak == 0:
        raise ValueError("numerics.dt_s: required when velocity_m_per_s is zero throughout")
    dt, n_steps = time_step(numerics, dx, R, V_peak, t_end)
    grid = Grid(dx=dx, x0=x0, n_grid=n_grid, n_win=n_win, dt_s=dt, n_steps=n_steps,
                a_est=a_est, a_max=a_max, reference_length=ell, radius_m=R)
    G = (log_kernel_matrix(grid.n_win, grid.dx, grid.reference_length) if elastic
         else np.zeros((grid.n_win, grid.n_win)))
    force_control = scenario.tangential_force_N_per_m is not None
    if force_control:
        Tc = np.asarray(scenario.tangential_force_N_per_m, float) / Fs
    else:
        Tc = np.asarray(scenario.slip_velocity_m_per_s, float) / R
    laws = problem.scaled_layer() or (None, None)
    model = Model(
        # host (numpy) arrays: every eager JAX operation would cost a compilation
        G=np.asarray(G, np.float64), G_scale=None, G_shift=None,
        t_tab=t - t[0], W_tab=Wt, V_tab=Vt / R,
        Tc_tab=np.asarray(Tc, np.float64), coupled=numerics.coupling == "coupled",
        normal=LayerLaw.from_scaled(laws[0], numerics.dashpot_rule),
        shear=LayerLaw.from_scaled(laws[1], numerics.dashpot_rule),
        # scalars as arrays: one compiled step serves every parameter set of a shape
        **{k: np.asarray(v, dtype=np.float64) for k, v in dict(
            dx=grid.dx, x0=grid.x0, beta=problem.beta, mu=problem.friction_coefficient).items()},
        n_grid=grid.n_grid, n_win=grid.n_win, force_control=force_control,
        tol=float(numerics.tolerance), max_iter=int(numerics.max_iterations),
    )
    return model, grid
