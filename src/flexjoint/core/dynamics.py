"""Rigid-body dynamics of an arm, link side only, through the C core (``fj_arm_terms``, ``fj_arm_forward``):

    M(q) q_ddot + C(q, q_dot) q_dot + g(q) = tau

no rotor inertia, no friction, one angle per joint (continuous joints too), gravity as the arm gives it ((0, 0,
-9.81) m/s^2 in the world frame by default). Used by users and tests; the simulator calls the same C functions.
"""

from __future__ import annotations

from typing import Union

import numpy as np

from ..config.plant import Arm, SerialArm
from ..errors import ConfigError
from ._core import ffi, lib
from .build import _raise_rejected, code, fill_serial_arm


class _CArm:
    """An initialised C ``fj_arm`` for ``arm``, friction zero."""

    def __init__(self, arm: Union[Arm, SerialArm]):
        self.a = ffi.new("fj_arm *")
        a = self.a
        if isinstance(arm, SerialArm):
            fill_serial_arm(a, arm)
        else:
            a.kind = code("arm", arm.kind)
            a.n = 2
            a.M1, a.M2, a.L1, a.L2, a.g, a.eps_c = arm.M1, arm.M2, arm.L1, arm.L2, arm.g, arm.eps_c
        self.n = a.n
        err = ffi.new("fj_error *")
        st = lib.fj_arm_init(a, err)
        if st != lib.FJ_OK:
            _raise_rejected(err, st, "arm")

    def vec(self, x, name: str) -> np.ndarray:
        v = np.ascontiguousarray(np.asarray(x, dtype=float).reshape(-1))
        if v.shape != (self.n,):
            raise ConfigError(f"{name}: {v.size} values; allowed: {self.n} (one per joint)")
        return v


def _p(v: np.ndarray):
    return ffi.cast("double *", ffi.from_buffer(v))


def _arm(arm) -> _CArm:
    return arm if isinstance(arm, _CArm) else _CArm(arm)


def terms(arm, q, v):
    """(M(q), C(q, v) v, g(q)) of ``arm`` (an :class:`Arm` or :class:`SerialArm`)."""
    c = _arm(arm)
    q, v = c.vec(q, "q"), c.vec(v, "v")
    n = c.n
    M = np.zeros(n * n)
    Cv, G, F = np.zeros(n), np.zeros(n), np.zeros(n)
    st = lib.fj_arm_terms(c.a, _p(q), _p(v), _p(M), _p(Cv), _p(G), _p(F))
    if st != lib.FJ_OK:  # pragma: no cover - the arm was initialised
        raise ConfigError(f"arm: the core refused it (status {st})")
    return M.reshape(n, n), Cv, G


def mass_matrix(arm, q) -> np.ndarray:
    """The joint-space mass matrix M(q) [kg m^2], n x n."""
    return terms(arm, q, np.zeros(_arm(arm).n))[0]


def bias(arm, q, v) -> np.ndarray:
    """C(q, v) v + g(q) [N m]."""
    _, Cv, G = terms(arm, q, v)
    return Cv + G


def forward(arm, q, v, tau) -> np.ndarray:
    """q_ddot = M(q)^-1 (tau - C(q, v) v - g(q)) [rad/s^2], by the arm's algorithm (SerialArm.algo)."""
    c = _arm(arm)
    q, v, tau = c.vec(q, "q"), c.vec(v, "v"), c.vec(tau, "tau")
    qdd = np.zeros(c.n)
    lib.fj_arm_forward(c.a, _p(q), _p(v), _p(tau), _p(qdd))
    return qdd


def inverse(arm, q, v=None, a=None, gravity: bool = True) -> np.ndarray:
    """tau = M(q) a + C(q, v) v + g(q) [N m] (without g(q) when ``gravity`` is false; v, a None: zero), the arm's
    inverse dynamics in C (``fj_arm_inverse``: the RNEA of a serial arm), no friction."""
    c = _arm(arm)
    q = c.vec(q, "q")
    v = c.vec(np.zeros(c.n) if v is None else v, "v")
    a = c.vec(np.zeros(c.n) if a is None else a, "a")
    tau = np.zeros(c.n)
    st = lib.fj_arm_inverse(c.a, _p(q), _p(v), _p(a), int(bool(gravity)), _p(tau))
    if st != lib.FJ_OK:  # pragma: no cover - the arm was initialised
        raise ConfigError(f"arm: the core refused it (status {st})")
    return tau


def gravity(arm, q) -> np.ndarray:
    """The gravity torque g(q) [N m]: the torque that holds the arm at rest at q."""
    return inverse(arm, q)


def potential(arm, q) -> float:
    """Gravity potential V(q) [J]."""
    c = _arm(arm)
    return float(lib.fj_arm_potential(c.a, _p(c.vec(q, "q"))))


def prepared(arm) -> _CArm:
    """The arm in C form, for many calls (pass it instead of the arm to the functions above)."""
    return _CArm(arm)
