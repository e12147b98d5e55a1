"""The layer law of the transient simulator: a Prony series per direction, one
internal variable per branch and base point, integrated exactly for a strain that is
linear over the step (docs/model.md section 1b; the paper's Maxwell element, eq. 1.7,
is the one-branch case and goes through the same code).

Frame and units: fixed (base) frame, the scaled units of `transient.core.kernels`
(`steady.params.ScaledProny`): at a base point, with eps = v3/R (normal; shear alike
with u3/R and q),

    P = e_inf eps + sum_i S_i + visc d(eps)/dt,   dS_i/dt + S_i/tau_i = e_i d(eps)/dt,

P = 2p/(pi E*), e = E/s, visc = eta_par/s [s], s = h pi E*/(2R), tau [s].

One step dt, the strain linear over the step (rate r = (eps^{n+1} - eps^n)/dt):

    S_i^{n+1} = a_i S_i^n + e_i g_i (eps^{n+1} - eps^n),

rule "exponential" (the exact solution of the branch equation for that strain):
a = exp(-dt/tau), g = tau (1 - a)/dt: second order, and 0 < a, g <= 1 for every
tau/dt (no ringing when tau << dt, no loss when tau >> dt). The theta rules
(the dashpot of branch i integrated with the weight theta on the new stress):
a = (1 - (1 - theta) dt/tau)/(1 + theta dt/tau), g = 1/(1 + theta dt/tau);
"trapezoidal" theta = 1/2 (second order, a -> -1 as tau/dt -> 0: it rings),
"backward_euler" theta = 1 (first order). For one Maxwell branch (e_inf = 0, C = 1/e,
k = C/tau) the theta rules are exactly the paper's v3 = C P + z, z' = k P with
z^{n+1} = z^n + k dt [(1 - theta) P^n + theta P^{n+1}] (docs/model.md section 5b).
The parallel dashpot is the tau -> 0 limit of a branch with e tau = visc, for every
rule integrated as that limit of the exponential update: the stress visc r at the
step's end (the exact mean of a strain linear over the step; no history).

So the new stress is P^{n+1} = E_step eps^{n+1} + H^n with the step modulus
E_step = e_inf + sum_i e_i g_i + visc/dt and the history
H^n = sum_i (a_i S_i^n - e_i g_i eps^n) - visc eps^n/dt, i.e.

    eps^{n+1} = c P^{n+1} + z^n,   c = 1/E_step,   z^n = -H^n/E_step,

a local compliance plus a known offset: the structure of the per-step contact
problems (`transient.core.contact`: diagonal + known vector), for any number of branches.
Without a layer (E_step = 0) c = z = 0 and eps stays 0.

Energy densities per unit base length (scaled P times eps; times dx: units of
pi E* R^2/2 per unit length):
stored = e_inf eps^2/2 + sum_i S_i^2/(2 e_i); dissipation over a step =
(1/(e_i tau_i)) int S_i^2 dt per branch (exact for the exponential rule's S(t); for the
theta rules the booked S_bar dz_i with dz_i = dt [theta S^{n+1} + (1-theta) S^n]/(e tau))
plus visc r^2 dt. Their sum equals the work int P d(eps) up to the scheme's
discretisation, which the step books separately.

The number of branches is a static shape: `LayerLaw.from_scaled` pads with inert
branches (e = 0) to at least one, so that the paper's Maxwell layer, an elastic layer
and a standard linear solid share one compiled step.
"""

from __future__ import annotations

import dataclasses

import jax
import jax.numpy as jnp
import numpy as np

__all__ = ["LayerLaw", "RULES", "creep_compliance", "instantaneous_compliance", "layer_rates"]

RULES = ("exponential", "trapezoidal", "backward_euler")

# Gauss-Legendre nodes and weights on [0, 1] (4 points): the branch dissipation of a
# slow branch (dt/tau <= 1/2), where S(t) is smooth over the step
_GL_X = 0.5 * (1 + np.array([-0.8611363115940526, -0.3399810435848563,
                             0.3399810435848563, 0.8611363115940526]))
_GL_W = 0.5 * np.array([0.3478548451374538, 0.6521451548625461,
                        0.6521451548625461, 0.3478548451374538])


@jax.tree_util.register_dataclass
@dataclasses.dataclass(frozen=True, eq=False)
class LayerLaw:
    """One direction of the layer (module docstring), scaled units.

    e_inf [-], visc [s]: scalars (arrays); e (nb,) [-], tau (nb,) [s]: the branches
    (inert padding: e = 0, tau = 1); rule (static): one of RULES. All methods act
    elementwise on cells: S (nb, n), eps (n,), P (n,). A JAX pytree (frozen dataclass,
    `jax.tree_util.register_dataclass`; rule a meta field).
    """

    e_inf: jax.Array
    e: jax.Array
    tau: jax.Array
    visc: jax.Array
    rule: str = dataclasses.field(default="exponential", metadata=dict(static=True))

    @classmethod
    def from_scaled(cls, law, rule: str = "exponential", n_branches: int | None = None) -> "LayerLaw":
        """From a `steady.params.ScaledProny` (or None: no layer), padded to
        n_branches (default max(1, the law's))."""
        if rule not in RULES:
            raise ValueError(f"numerics.dashpot_rule = {rule!r}: must be one of {', '.join(RULES)}")
        e = [] if law is None else list(law.e)
        tau = [] if law is None else list(law.tau)
        nb = max(1, len(e)) if n_branches is None else n_branches
        if nb < len(e):
            raise ValueError(f"n_branches = {nb} < the law's {len(e)} branches")
        e += [0.0] * (nb - len(e))
        tau += [1.0] * (nb - len(tau))
        f8 = np.float64  # host arrays: no eager JAX operation (each would compile)
        return cls(e_inf=np.asarray(0.0 if law is None else law.e_inf, f8),
                   e=np.asarray(e, f8), tau=np.asarray(tau, f8),
                   visc=np.asarray(0.0 if law is None else law.visc, f8), rule=rule)

    @property
    def n_branches(self) -> int:
        return self.e.shape[0]

    # --- the step's linear structure ------------------------------------------------
    def weights(self, dt):
        """(a, g) (nb,) of S^{n+1} = a S^n + e g (eps^{n+1} - eps^n) (module docstring)."""
        x = dt / self.tau
        if self.rule == "exponential":
            a = jnp.exp(-x)
            g = jnp.where(x > 1e-12, -jnp.expm1(-x) / jnp.where(x > 1e-12, x, 1.0), 1.0 - 0.5 * x)
        else:
            th = 0.5 if self.rule == "trapezoidal" else 1.0
            a = (1 - (1 - th) * x) / (1 + th * x)
            g = 1.0 / (1 + th * x)
        return a, g

    def step_modulus(self, dt):
        """E_step = e_inf + sum e g + visc/dt (scalar): dP^{n+1}/d(eps^{n+1})."""
        a, g = self.weights(dt)
        return self.e_inf + jnp.sum(self.e * g) + self.visc / dt

    def compliance(self, dt):
        """c = 1/E_step, the layer's compliance for one step (0 without a layer)."""
        E = self.step_modulus(dt)
        return jnp.where(E > 0, 1.0 / jnp.where(E > 0, E, 1.0), 0.0)

    def offset(self, dt, S, eps):
        """z^n (n,) of eps^{n+1} = c P^{n+1} + z^n: the history's share."""
        a, g = self.weights(dt)
        H = (jnp.sum(a[:, None] * S, axis=0) - jnp.sum(self.e * g) * eps - self.visc / dt * eps)
        return -self.compliance(dt) * H

    def advance(self, dt, S, eps, P1):
        """(S^{n+1}, eps^{n+1}) of every cell under the new stress P1 (n,) (0 outside the
        contact: the layer keeps relaxing there)."""
        a, g = self.weights(dt)
        eps1 = self.compliance(dt) * P1 + self.offset(dt, S, eps)
        S1 = a[:, None] * S + (self.e * g)[:, None] * (eps1 - eps)[None, :]
        return S1, eps1

    # --- derived quantities ---------------------------------------------------------
    def instantaneous_compliance(self):
        """1/(e_inf + sum e) (0 with a parallel dashpot or without a layer)."""
        E = self.e_inf + jnp.sum(self.e)
        return jnp.where((E > 0) & (self.visc == 0), 1.0 / jnp.where(E > 0, E, 1.0), 0.0)

    def viscous_displacement(self, eps, P):
        """eps - P/(e_inf + sum e) (n,): the layer's displacement beyond its instantaneous
        elastic part (the paper's dashpot displacement z for a Maxwell layer)."""
        return eps - self.instantaneous_compliance() * P

    def stored(self, S, eps):
        """Stored energy density (n,): e_inf eps^2/2 + sum S^2/(2 e)."""
        live = self.e > 0
        inv = jnp.where(live, 1.0 / jnp.where(live, self.e, 1.0), 0.0)
        return 0.5 * self.e_inf * eps**2 + 0.5 * jnp.sum(inv[:, None] * S**2, axis=0)

    def _dissipation_coefficients(self, dt):
        """(c, b, k) (nb, 1) of the exponential rule's branch dissipation per cell as a
        sum of squares, D_i = c (d + b S_inf)^2 + k S_inf^2 >= 0 (module docstring):
        over the step S(t) = d A(t) + S_inf with A = e^{-t/tau}, S_inf = e tau r and
        d = S^n - S_inf, so that D_i = (1/(e tau)) int_0^dt S^2 dt
        = (dt/(e tau)) [m2 d^2 + 2 m1 d S_inf + S_inf^2], m_j = mean of A^j over the step.
        Fast branch (dt/tau > 1/2): the exact means, dt m1 = tau (1 - a), dt m2 =
        tau (1 - a^2)/2 (a = e^{-dt/tau}), i.e. c = tau (1 - a^2)/2, b = 2/(1 + a),
        k = tau (x - 2 tanh(x/2)), x = dt/tau. Slow branch: 4-point Gauss-Legendre on
        the smooth A(t) (m_j = sum w_k A_k^j), k = dt sum w_k (A_k - m1)^2/m2.
        Per-branch constants (the exponentials once per step, not per cell); inert
        branches (e = 0) get zeros."""
        live = self.e > 0
        tau = self.tau
        x = dt / tau
        a = jnp.exp(-x)
        A = jnp.exp(-jnp.asarray(_GL_X)[:, None] * x[None, :])          # (4, nb)
        W = jnp.asarray(_GL_W)[:, None]
        m1, m2 = jnp.sum(W * A, axis=0), jnp.sum(W * A * A, axis=0)
        var = jnp.sum(W * (A - m1) ** 2, axis=0)
        fast = x > 0.5
        c = jnp.where(fast, tau * 0.5 * (1 - a * a), dt * m2)
        b = jnp.where(fast, 2.0 / (1 + a), m1 / m2)
        k = jnp.where(fast, tau * (x - 2 * jnp.tanh(0.5 * x)), dt * var / m2)
        inv_et = jnp.where(live, 1.0 / jnp.where(live, self.e * tau, 1.0), 0.0)
        return (c * inv_et)[:, None], b[:, None], (k * inv_et)[:, None]

    def dissipation(self, dt, S0, eps0, S1, eps1):
        """Energy dissipated over the step per cell (n,) (module docstring)."""
        r = (eps1 - eps0) / dt
        if self.rule == "exponential":
            c, b, k = self._dissipation_coefficients(dt)
            Sinf = self.e[:, None] * self.tau[:, None] * r[None, :]
            D = jnp.sum(c * (S0 - Sinf + b * Sinf) ** 2 + k * Sinf * Sinf, axis=0)
        else:
            live = (self.e > 0)[:, None]
            et = jnp.where(live, (self.e * self.tau)[:, None], 1.0)  # branch viscosity e tau
            th = 0.5 if self.rule == "trapezoidal" else 1.0
            dz = dt * (th * S1 + (1 - th) * S0) / et
            D = jnp.sum(jnp.where(live, 0.5 * (S0 + S1) * dz, 0.0), axis=0)
        return D + self.visc * r * r * dt


# --- numpy helpers (no tracing): grid sizing and warnings --------------------------

def instantaneous_compliance(law) -> float:
    """1/(e_inf + sum e) of a `ScaledProny` (0 with a parallel dashpot or for None)."""
    if law is None or law.visc > 0:
        return 0.0
    E = law.e_inf + sum(law.e)
    return 1.0 / E if E > 0 else 0.0


def creep_compliance(law, t_s: float, n_steps: int = 2000) -> float:
    """Creep compliance J(t) of a `ScaledProny` (strain eps = v3/R under a unit scaled
    stress P = 1 applied at t = 0, held to t_s [s]); 0 for None. Computed with the
    exponential update on geometric steps from t_s 1e-9 (exact for the Maxwell
    element: J = C + t/(e tau); at t -> inf a solid tends to 1/e_inf)."""
    if law is None:
        return 0.0
    t_s = float(t_s)
    eps = instantaneous_compliance(law)
    if t_s <= 0:
        return eps
    e, tau = np.asarray(law.e, float), np.asarray(law.tau, float)
    S = e * eps  # the instantaneous response: every branch's spring takes e eps
    ts = np.concatenate([[0.0], t_s * np.geomspace(1e-9, 1.0, n_steps)])
    for dt in np.diff(ts):
        x = dt / tau
        a = np.exp(-x)
        g = np.where(x > 1e-12, -np.expm1(-x) / np.where(x > 1e-12, x, 1.0), 1.0)
        E_step = law.e_inf + np.sum(e * g) + law.visc / dt
        H = np.sum(a * S) - np.sum(e * g) * eps - law.visc / dt * eps
        eps1 = (1.0 - H) / E_step
        S = a * S + e * g * (eps1 - eps)
        eps = eps1
    return float(eps)


def layer_rates(problem) -> dict[str, float]:
    """The paper's scaled layer constants C, C1 [-], k_n, k_tau [1/s] for a Maxwell
    layer (`Problem.rates`); for a general law their stand-ins for estimates: C, C1 the
    instantaneous compliances and k_n, k_tau the late creep rates (a fluid's
    1/(visc + sum e tau); 0 for a solid)."""
    if problem.is_maxwell:
        return problem.rates()
    n, s = problem.scaled_layer()

    def rate(law):  # a fluid flows with the viscosity visc + sum e tau at late times
        if law.e_inf > 0:
            return 0.0
        return 1.0 / (law.visc + sum(e * t for e, t in zip(law.e, law.tau)))

    return dict(C=instantaneous_compliance(n), C1=instantaneous_compliance(s),
                k_n=rate(n), k_tau=rate(s))
