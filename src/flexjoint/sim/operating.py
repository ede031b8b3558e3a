"""The plant around an operating point, evaluated by the C core's own equations (``fj_deriv``, docs/model.md §2-4):
the static equilibrium that holds a given joint torque (:func:`static_equilibrium`), the Jacobian of the plant's
state derivative (:func:`plant_jacobian`, for linear models) and what the core derives from the plant
(:func:`plant_constants`). Nothing here re-derives the physics in Python: every number comes from the core.
"""

from __future__ import annotations

import math
from typing import Sequence

import numpy as np

from ..config.plant import Plant
from ..config.scenario import Scenario
from ..core.plant import CPlant
from ..errors import ConfigError

__all__ = ["plant_constants", "plant_derivative", "plant_jacobian", "static_equilibrium"]


def plant_constants(plant: Plant) -> dict:
    """Per joint, as the core derives them: ``k_t`` = (3/2) P lambda0 [N m/A], ``u_max`` = (4/3) U0 [V]."""
    cp = CPlant(plant)
    return {"k_t": cp.k_t.tolist(), "u_max": cp.u_max.tolist()}


def plant_derivative(plant: Plant, x: Sequence[float], u_d: Sequence[float], u_q: Sequence[float]) -> np.ndarray:
    """dx/dt of the 6 n physical states (q, q_dot, theta, theta_dot, i_d, i_q; docs/model.md §1) at ``x`` with the
    dq voltages held, from the core's ``fj_deriv``."""
    return CPlant(plant).deriv(x, u_d, u_q)


def plant_jacobian(plant: Plant, x: Sequence[float], u_d: Sequence[float], u_q: Sequence[float]):
    """Jacobians of the plant's state derivative at (x, u): ``A`` = d(dx/dt)/dx (6 n x 6 n), ``B_d`` and ``B_q`` =
    d(dx/dt)/du_d and /du_q (6 n x n), by central differences of the core's ``fj_deriv`` (step 1e-6 (1 + |x_i|);
    the model is smooth, its tanh friction has the slope k_c / eps_c at zero speed)."""
    cp = CPlant(plant)
    n = plant.n
    x = np.asarray(x, float)
    ud, uq = np.asarray(u_d, float), np.asarray(u_q, float)
    A = np.zeros((6 * n, 6 * n))
    for i in range(6 * n):
        h = 1e-6 * (1.0 + abs(x[i]))
        xp, xm = x.copy(), x.copy()
        xp[i] += h
        xm[i] -= h
        A[:, i] = (cp.deriv(xp, ud, uq) - cp.deriv(xm, ud, uq)) / (2 * h)
    B = []
    for u, other, first in ((ud, uq, True), (uq, ud, False)):
        Bu = np.zeros((6 * n, n))
        for j in range(n):
            h = 1e-6 * (1.0 + abs(u[j]))
            up, um = u.copy(), u.copy()
            up[j] += h
            um[j] -= h
            if first:
                Bu[:, j] = (cp.deriv(x, up, other) - cp.deriv(x, um, other)) / (2 * h)
            else:
                Bu[:, j] = (cp.deriv(x, other, up) - cp.deriv(x, other, um)) / (2 * h)
        B.append(Bu)
    return A, B[0], B[1]


def static_equilibrium(scenario: Scenario, tau: Sequence[float]) -> dict:
    """The state at rest in which every joint holds the joint torque ``tau[j]`` [N m]: link angles q with
    q_ddot = 0 (gravity balances tau; found by Newton's method on the core's q_ddot from the scenario's initial q),
    theta = q + tau / k, i_q = tau / (gamma k_t) (so theta_ddot = 0), i_d = 0, all rates zero. Returns the fields
    of :class:`~flexjoint.config.settings.InitialState`. Raises ConfigError when gravity cannot balance ``tau``."""
    plant = scenario.plant
    n = plant.n
    tau = np.asarray(tau, float)
    cp = CPlant(plant)
    k = np.array([jp.k for jp in plant.joints])
    gk = np.array([jp.gamma * cp.k_t[j] for j, jp in enumerate(plant.joints)])
    zero = np.zeros(n)
    q = np.asarray(scenario.initial.vector(n)[:n], float)

    def state(q):
        x = np.zeros(6 * n)
        x[:n] = q
        x[2 * n: 3 * n] = q + tau / k
        x[5 * n: 6 * n] = tau / gk
        return x

    def qdd(q):
        return cp.deriv(state(q), zero, zero)[n: 2 * n]

    for _ in range(100):
        r = qdd(q)
        if np.max(np.abs(r)) < 1e-12:
            break
        Jm = np.zeros((n, n))
        for i in range(n):
            h = 1e-7
            qp, qm = q.copy(), q.copy()
            qp[i] += h
            qm[i] -= h
            Jm[:, i] = (qdd(qp) - qdd(qm)) / (2 * h)
        try:
            step = np.linalg.solve(Jm, -r)
        except np.linalg.LinAlgError:
            break
        # damped step: the gravity torque is bounded, so a full step can overshoot past the maximum
        scale = min(1.0, 0.5 / max(np.max(np.abs(step)), 1e-300))
        q = q + scale * step
    r = qdd(q)
    if not np.all(np.isfinite(r)) or np.max(np.abs(r)) > 1e-8:
        raise ConfigError(f"bias = {tau.tolist()} N m: no static equilibrium (gravity cannot hold this joint torque "
                          f"at rest; residual link acceleration {np.max(np.abs(r)):.3g} rad/s^2); allowed: a bias "
                          "within the gravity torque the arm can balance")
    x = state(q)
    names = ["q", "q_dot", "theta", "theta_dot", "i_d", "i_q"]
    out = {name: [float(v) for v in x[i * n: (i + 1) * n]] for i, name in enumerate(names)}
    if not all(math.isfinite(v) for vs in out.values() for v in vs):  # pragma: no cover
        raise ConfigError(f"bias = {tau.tolist()}: equilibrium not finite")
    return out
