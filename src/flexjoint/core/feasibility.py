"""The C core's static-check building blocks as numpy functions (docs/check.md, docs/thermal.md): the plant run
backwards along a link motion (``fj_static_motion``), the dq voltage a current needs (``fj_static_voltage``), a
motor's thermal network over a sequence of current squares (``fj_thermal_run``) and its periodic steady state
(``fj_thermal_periodic``). The physics is the C code the plant runs; these functions only move arrays.
"""

from __future__ import annotations

from typing import Optional

import numpy as np

from ..config.plant import Plant, Thermal
from ..errors import ConfigError
from ._core import DEFINES, ffi, lib
from .build import fill_thermal
from .plant import CPlant
from .plant import _ptr as _p

#: the variables of fj_static_motion's output, in the order of the fj_static_var enum (FJ_STATIC_TAU -> "tau")
STATIC_VARS = [name[len("FJ_STATIC_"):].lower() for _, name in sorted(ffi.typeof("fj_static_var").elements.items())]


def _rejected(err, st, what: str):
    raise ConfigError(f"{what}: the core rejected {ffi.string(err.field).decode()} = {err.value!r} (status {st})")


def static_motion(plant, dt: float, q, qd, qdd, T_w=None, T_h=None) -> dict:
    """The plant run backwards along the motion sampled at spacing ``dt`` [s] (``q``, ``qd``, ``qdd``: N x n):
    name -> N x n array for every variable of :data:`STATIC_VARS` (tau [N m], tau_dot [N m/s], theta_dot [rad/s],
    theta_ddot [rad/s^2], i_q [A], di_q [A/s], u_d, u_q [V], p_cu [W]), with the motors at ``T_w``, ``T_h`` [C]
    (N x n; None: nominal R and k_t). ``plant``: a Plant or a :class:`CPlant`."""
    cp = plant if isinstance(plant, CPlant) else CPlant(plant)
    n = cp.n
    arrs = [np.ascontiguousarray(np.asarray(a, dtype=float).reshape(-1, n)) for a in (q, qd, qdd)]
    N = arrs[0].shape[0]
    if any(a.shape != (N, n) for a in arrs):
        raise ConfigError(f"static_motion: q, qd, qdd must all be N x {n}")
    temps = []
    for T in (T_w, T_h):
        temps.append(None if T is None else np.ascontiguousarray(np.asarray(T, dtype=float).reshape(N, n)))
    out = np.zeros((N, DEFINES["FJ_STATIC_NVAR"], n))
    err = ffi.new("fj_error *")
    st = lib.fj_static_motion(cp.c, N, float(dt), _p(arrs[0]), _p(arrs[1]), _p(arrs[2]),
                              _p(temps[0]) if temps[0] is not None else ffi.NULL,
                              _p(temps[1]) if temps[1] is not None else ffi.NULL, _p(out), err)
    if st != lib.FJ_OK:
        _rejected(err, st, "static check")
    return {v: out[:, i, :].copy() for i, v in enumerate(STATIC_VARS)}


def static_voltage(plant, j: int, dt: float, theta_dot, i_d, i_q, T_w=None, T_h=None) -> tuple:
    """(u_d, u_q) [V] joint ``j``'s motor needs for the currents ``i_d``, ``i_q`` [A] at motor rate ``theta_dot``
    [rad/s] (N samples at spacing ``dt``), at the temperatures ``T_w``, ``T_h`` [C] (None: nominal)."""
    cp = plant if isinstance(plant, CPlant) else CPlant(plant)
    a = [np.ascontiguousarray(np.asarray(x, dtype=float).reshape(-1)) for x in (theta_dot, i_d, i_q)]
    N = a[0].size
    T = [None if x is None else np.ascontiguousarray(np.asarray(x, dtype=float).reshape(N)) for x in (T_w, T_h)]
    ud, uq = np.zeros(N), np.zeros(N)
    err = ffi.new("fj_error *")
    st = lib.fj_static_voltage(cp.c, int(j), N, float(dt), 1, _p(a[0]), _p(a[1]), _p(a[2]),
                               _p(T[0]) if T[0] is not None else ffi.NULL, _p(T[1]) if T[1] is not None else ffi.NULL,
                               _p(ud), _p(uq), err)
    if st != lib.FJ_OK:
        _rejected(err, st, "needed voltage")
    return ud, uq


def _state_dict(s) -> dict:
    """An ``fj_thermal_state`` as a plain dict (field -> number)."""
    return {name: (int(getattr(s, name)) if f.type.cname == "int" else float(getattr(s, name)))
            for name, f in ffi.typeof("fj_thermal_state").fields}


class CThermal:
    """One motor's thermal network in C (``fj_thermal``, its step of ``dt`` seconds derived by ``fj_thermal_init``)
    for a winding of nominal phase resistance ``R`` [ohm]."""

    def __init__(self, thermal: Thermal, R: float, dt: float):
        self.p = ffi.new("fj_thermal *")
        fill_thermal(self.p, thermal)
        err = ffi.new("fj_error *")
        st = lib.fj_thermal_check(self.p, 0, err)
        if st != lib.FJ_OK:
            _rejected(err, st, "thermal network")
        if not (dt > 0 and np.isfinite(dt)):
            raise ConfigError(f"thermal step dt = {dt!r}: must be a finite number > 0 [s]")
        self.c = ffi.new("fj_thermal_coeffs *")
        lib.fj_thermal_init(self.p, float(dt), self.c)
        self.R, self.dt, self.thermal = float(R), float(dt), thermal

    def start(self, T_w0: Optional[float] = None, T_h0: Optional[float] = None) -> dict:
        """A state at the network's initial temperatures, or at ``T_w0``, ``T_h0`` [C] (``fj_thermal_reset``), as a
        dict of the ``fj_thermal_state`` fields (T_w, T_h, T_w_peak, over, t_over, P, E, R, kappa, ...)."""
        p = ffi.new("fj_thermal *", self.p[0])
        if T_w0 is not None:
            p.T_w0 = float(T_w0)
        if T_h0 is not None:
            p.T_h0 = float(T_h0)
        s = ffi.new("fj_thermal_state *")
        lib.fj_thermal_reset(p, self.R, s)
        return _state_dict(s)

    def run(self, i2, state: Optional[dict] = None, t0: float = 0.0, derate: bool = False) -> tuple:
        """The network over the steps of mean current square ``i2`` [A^2] from ``state`` (a dict of
        :meth:`start` or of an earlier run; None: :meth:`start`), the time of the state ``t0`` [s]: (T_w, T_h) at
        the start of each step [C] and the state at the end (a dict). ``derate``: the currents are those at the
        nominal torque constant (scaled by 1 / kappa^2)."""
        q = np.ascontiguousarray(np.asarray(i2, dtype=float).reshape(-1))
        s = ffi.new("fj_thermal_state *", self.start() if state is None else state)
        Tw, Th = np.zeros(q.size), np.zeros(q.size)
        lib.fj_thermal_run(self.p, self.c, self.R, q.size, _p(q), 1, int(bool(derate)), float(t0), s, _p(Tw), _p(Th))
        return Tw, Th, _state_dict(s)

    def periodic(self, i2, derate: bool = False) -> tuple:
        """(T_w0, T_h0) [C]: the start of a period of ``i2`` that the period brings back (the periodic steady
        state). Raises ConfigError with the reason when there is none (a thermal runaway)."""
        q = np.ascontiguousarray(np.asarray(i2, dtype=float).reshape(-1))
        Tw, Th = ffi.new("double *"), ffi.new("double *")
        err = ffi.new("fj_error *")
        st = lib.fj_thermal_periodic(self.p, self.c, self.R, q.size, _p(q), 1, int(bool(derate)), Tw, Th, err)
        if st != lib.FJ_OK:
            raise ConfigError(f"{ffi.string(err.field).decode()}: the winding's loss grows with its temperature "
                              f"faster than the network sheds it ({err.value:.6g})")
        return float(Tw[0]), float(Th[0])


def voltage_envelope(plant, j: int, theta_dot, u_lim: float, T_w: float = float("nan"),
                     T_h: float = float("nan")) -> tuple:
    """(tau_max, tau_min) [N m]: the joint torques joint ``j``'s motor holds at the steady motor rates
    ``theta_dot`` [rad/s] within the dq voltage ``u_lim`` [V] (``fj_static_envelope``), at the temperatures
    ``T_w``, ``T_h`` [C] (NaN: nominal); NaN where the back-EMF alone is beyond ``u_lim``."""
    cp = plant if isinstance(plant, CPlant) else CPlant(plant)
    w = np.ascontiguousarray(np.asarray(theta_dot, dtype=float).reshape(-1))
    hi, lo = np.zeros(w.size), np.zeros(w.size)
    err = ffi.new("fj_error *")
    st = lib.fj_static_envelope(cp.c, int(j), w.size, _p(w), float(u_lim), float(T_w), float(T_h), _p(hi), _p(lo),
                                err)
    if st != lib.FJ_OK:
        _rejected(err, st, "voltage envelope")
    return hi, lo
