"""Linear prediction of a drive's frequency response (docs/bandwidth.md §5), with python-control.

The plant is linearized at the operating point by the C core's own equations (central differences of
``fj_deriv``, :func:`flexjoint.sim.operating.plant_jacobian`): x_dot = A x + B_d u_d + B_q u_q over the 6 n physical
states (q, q_dot, theta, theta_dot, i_d, i_q). Each joint's drive then closes its loop by a *linear drive model*
from :data:`DRIVE_MODELS`, which says which current states it makes algebraic and how they follow from the state
and the excitation:

- ``pd`` — the PD of docs/controllers.md §2 with an **ideal current loop**: i_d = 0 and
  i_q = s (k_p (tau_d - tau) + k_d (tau_d_dot - tau_dot)), s = 1 - (i_q0 / i_max)^2 the slope of the tanh clip at
  the operating current i_q0; the current states leave the model.
- ``open_dq`` — the voltages are inputs (the excited one) or held; the current states stay.

A drive without an entry (``dsmc``, ``sme``: sliding-mode laws, whose small-signal gain is not defined) raises
:class:`NoLinearModel`. **A field-oriented current loop (FOC) is added by one more entry**: a function that returns
its algebraic currents or, for a PI current loop with its own states, the extra states and their equations (see
:class:`DriveModel`); nothing else here changes.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Callable, Dict, Optional, Sequence

import numpy as np

from ..config.scenario import Scenario
from ..errors import ConfigError
from ..sim.operating import plant_constants, plant_jacobian, static_equilibrium

__all__ = ["DRIVE_MODELS", "DriveModel", "NoLinearModel", "linear_model", "linear_prediction"]


class NoLinearModel(ConfigError):
    """The scenario has a drive with no linear model (a sliding-mode controller)."""


@dataclass
class DriveModel:
    """How one joint's drive closes the loop in the linear model.

    ``algebraic``: the state indices (within the joint's 6: 0 q, 1 q_dot, 2 theta, 3 theta_dot, 4 i_d, 5 i_q) that
    the drive fixes algebraically; ``law(ctx)`` returns, for those, the rows (K, E_ref, E_dref) with
    current = K x + E_ref r + E_dref r_dot, where x is the full physical state (6 n, deviations) and r the excited
    tau_d of this joint (zero rows when the joint is not excited). ``voltage_input``: True when the joint's u_d /
    u_q are plant inputs (open-loop dq drive).
    """

    algebraic: tuple
    law: Optional[Callable] = None
    voltage_input: bool = False


def _pd_law(ctx):
    sc, j, n = ctx["scenario"], ctx["j"], ctx["n"]
    c = sc.controllers[j]
    jp = sc.plant.joints[j]
    gk = jp.gamma * ctx["k_t"][j]
    iq0 = ctx["tau0"][j] / gk
    s = 1.0 - min((iq0 / c.i_max) ** 2, 1.0)  # d/dv i_max tanh(v / i_max) at the operating current
    k = jp.k
    K = np.zeros((2, 6 * n))
    # i_q = s (k_p (tau_d - k (theta - q)) + k_d (tau_d_dot - k (theta_dot - q_dot)))
    K[1, 2 * n + j] = -s * c.k_p * k
    K[1, j] = s * c.k_p * k
    K[1, 3 * n + j] = -s * c.k_d * k
    K[1, n + j] = s * c.k_d * k
    E_ref = np.array([0.0, s * c.k_p])
    E_dref = np.array([0.0, s * c.k_d])
    return K, E_ref, E_dref


#: linear drive models by drive type; add "foc" here when that drive exists
DRIVE_MODELS: Dict[str, DriveModel] = {
    "pd": DriveModel(algebraic=(4, 5), law=_pd_law),
    "open_dq": DriveModel(algebraic=(), voltage_input=True),
}

_OUTPUT_ROWS = {"q": 0, "q_dot": 1, "theta": 2, "theta_dot": 3, "i_d": 4, "i_q": 5}


def linear_model(scenario: Scenario, joint: int = 1, bias=0.0, output: str = "tau", input: Optional[str] = None):
    """The linear model of ``scenario`` at the operating point ``bias`` from the excited ``input`` of ``joint``
    (1-based; 'tau_ref' by default, 'u_q' / 'u_d' for an open_dq drive) to ``output`` (tau, tau_dot, q, q_dot,
    theta, theta_dot, i_d, i_q) as a python-control system (a StateSpace, or a TransferFunction when the output
    has a derivative feedthrough, e.g. i_q of the PD, whose k_d tau_d_dot term makes it improper)."""
    import control

    n = scenario.plant.n
    if isinstance(joint, bool) or not isinstance(joint, (int, np.integer)) or not 1 <= joint <= n:
        raise ConfigError(f"joint = {joint!r}: allowed: 1 .. {n}")
    j = joint - 1
    for jj, c in enumerate(scenario.controllers):
        if c.type not in DRIVE_MODELS:
            raise NoLinearModel(f"controllers[{jj}].type = {c.type!r}: no linear model (a sliding-mode law has no "
                                f"small-signal gain); linear models exist for: {', '.join(DRIVE_MODELS)}")
    exc = scenario.controllers[j]
    inp = input or ("u_q" if DRIVE_MODELS[exc.type].voltage_input else "tau_ref")
    if inp == "tau_ref" and DRIVE_MODELS[exc.type].voltage_input:
        raise ConfigError(f"input = 'tau_ref': joint {joint}'s drive {exc.type!r} does not use the torque reference")
    if inp in ("u_q", "u_d") and not DRIVE_MODELS[exc.type].voltage_input:
        raise ConfigError(f"input = {inp!r}: joint {joint}'s drive {exc.type!r} sets its own voltages")
    if inp not in ("tau_ref", "u_q", "u_d"):
        raise ConfigError(f"input = {inp!r}: allowed: 'tau_ref', 'u_q', 'u_d'")
    biases = [bias] * n if np.isscalar(bias) else list(bias)
    consts = plant_constants(scenario.plant)
    if inp == "tau_ref":
        eq = static_equilibrium(scenario, biases)
        x0 = np.concatenate([eq[k] for k in ("q", "q_dot", "theta", "theta_dot", "i_d", "i_q")])
        tau0 = list(biases)
        u_d0, u_q0 = np.zeros(n), np.zeros(n)
    else:
        x0 = np.asarray(scenario.initial.vector(n), float)
        tau0 = [jp.k * (x0[2 * n + i] - x0[i]) for i, jp in enumerate(scenario.plant.joints)]
        u_d0 = np.array([getattr(c, "u_d", 0.0) for c in scenario.controllers])
        u_q0 = np.array([getattr(c, "u_q", 0.0) for c in scenario.controllers])
        col = 1 if inp == "u_d" else 2
        u_d0[j], u_q0[j] = (biases[j], u_q0[j]) if col == 1 else (u_d0[j], biases[j])
    for jj, c in enumerate(scenario.controllers):
        if DRIVE_MODELS[c.type].voltage_input:
            continue
        u_d0[jj] = u_q0[jj] = 0.0  # a closed current loop: the voltages are not inputs
    A, B_d, B_q = plant_jacobian(scenario.plant, x0, u_d0, u_q0)
    N = 6 * n
    alg = []  # indices (in the full state) of the currents the drives make algebraic
    K = np.zeros((0, N))
    E_r = np.zeros(0)
    E_dr = np.zeros(0)
    ctx = dict(scenario=scenario, n=n, k_t=consts["k_t"], tau0=tau0)
    for jj, c in enumerate(scenario.controllers):
        dm = DRIVE_MODELS[c.type]
        if not dm.algebraic:
            continue
        ctx["j"] = jj
        Kj, Er, Edr = dm.law(ctx)
        if jj != j:
            Er, Edr = 0 * Er, 0 * Edr
        alg.extend(local * n + jj for local in dm.algebraic)
        K = np.vstack([K, Kj])
        E_r = np.concatenate([E_r, Er])
        E_dr = np.concatenate([E_dr, Edr])
    keep = [i for i in range(N) if i not in alg]
    # the algebraic currents depend on kept states only (a law may not use its own currents)
    if alg and np.any(K[:, alg]):
        raise ConfigError("internal: an algebraic current law depends on an algebraic current")
    Kk = K[:, keep] if alg else np.zeros((0, len(keep)))
    Ak = A[np.ix_(keep, keep)] + (A[np.ix_(keep, alg)] @ Kk if alg else 0)
    if inp == "tau_ref":
        Bp = A[np.ix_(keep, alg)] @ E_r
        Bd = A[np.ix_(keep, alg)] @ E_dr
    else:
        Bp = (B_q if inp == "u_q" else B_d)[keep, j]
        Bd = np.zeros(len(keep))
    # output row over the full state, then over the kept states with the algebraic feedthrough
    Cf = np.zeros(N)
    k = scenario.plant.joints[j].k
    if output == "tau":
        Cf[2 * n + j], Cf[j] = k, -k
    elif output == "tau_dot":
        Cf[3 * n + j], Cf[n + j] = k, -k
    elif output in _OUTPUT_ROWS:
        Cf[_OUTPUT_ROWS[output] * n + j] = 1.0
    else:
        raise ConfigError(f"output = {output!r}: allowed: tau, tau_dot, {', '.join(_OUTPUT_ROWS)}")
    C = Cf[keep] + (Cf[alg] @ Kk if alg else 0)
    Dp = float(Cf[alg] @ E_r) if (alg and inp == "tau_ref") else 0.0
    Dd = float(Cf[alg] @ E_dr) if (alg and inp == "tau_ref") else 0.0
    # y = C (sI - A)^-1 (Bp + s Bd) + Dp + s Dd;  s (sI - A)^-1 = I + A (sI - A)^-1
    sys = control.ss(Ak, (Bp + Ak @ Bd).reshape(-1, 1), C.reshape(1, -1), np.array([[Dp + C @ Bd]]))
    if Dd != 0.0:
        sys = control.ss2tf(sys) + control.tf([Dd, 0.0], [1.0])
    return sys


def linear_prediction(scenario: Scenario, frequencies: Sequence[float], joint: int = 1, bias=0.0,
                      output: str = "tau", input: Optional[str] = None) -> np.ndarray:
    """The linear model's complex response at ``frequencies`` [Hz] (see :func:`linear_model`)."""
    sys = linear_model(scenario, joint=joint, bias=bias, output=output, input=input)
    s = 2j * np.pi * np.asarray(frequencies, float)
    return np.array([complex(np.squeeze(sys(si))) for si in s])
