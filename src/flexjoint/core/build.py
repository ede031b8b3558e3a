"""Marshalling a validated scenario into the C core's structs (``fj_model``, ``fj_data``) and running it.

:class:`_Built` fills ``fj_model`` from a :class:`~flexjoint.config.scenario.Scenario` (arm, joints, one drive slot
and one reference per joint, the sensing of each joint), lets ``fj_model_init`` validate and derive it, resets
``fj_data`` to the scenario's initial state and runs the engine in chunks. The numpy buffers the structs point into
(tables, the record buffer) are kept alive with it. Everything that turns configuration into C data is here:
:func:`sme_params` (the SME's k_t from the core, its default nominal model from the presets' rule) and
:func:`fill_sensing` (``fj_sensing``). What a run produced is read back by :mod:`.records`.
"""

from __future__ import annotations

import math
import struct
from typing import Callable, Optional

import numpy as np

from ..config.controllers import FOC, SME, CController, External
from ..config.plant import Arm, ExternalArm, Plant, SerialArm
from ..config.presets import sme_nominal_planar2
from ..config.scenario import Scenario
from ..config.sensing import Sensing
from ..errors import ConfigError, FlexjointError, SimulationDiverged
from ._core import MAX_JOINTS, NREC, ffi, lib
from .enums import DRIVE_KINDS, STATUS, code, drive_kind

#: names of the physical state, in the order of the state layout x[i n + j] (docs/model.md §1)
STATE_NAMES = ["q", "q_dot", "theta", "theta_dot", "i_d", "i_q"]

#: samples per C call between progress updates (and checks for cancellation)
CHUNK = 100_000

#: fj_data.fail_src (fj_fail_src) -> SimulationDiverged.source
_FAIL_SOURCE = {lib.FJ_FAIL_STATE: "state", lib.FJ_FAIL_REF: "reference", lib.FJ_FAIL_MEAS: "measurement",
                lib.FJ_FAIL_OUT: "controller output"}

#: largest record buffer one run may allocate [bytes]
MAX_RECORD_BYTES = 4 * 2**30


def sme_params(c: SME, plant: Plant, j: int, k_t: Optional[float] = None) -> dict:
    """Concrete parameters of the SME ``c`` for joint ``j`` of ``plant``: k_t defaults to the joint motor's (``k_t``,
    as the core derives it), a_hat and b_hat to the paper's nominal model (:func:`~flexjoint.config.presets.
    sme_nominal_planar2`, the paper's tuning rule for its planar arm)."""
    jp = plant.joints[j]
    a_hat, b_hat = c.a_hat, c.b_hat
    if (a_hat is None or b_hat is None) and not isinstance(plant.arm, Arm):
        raise ConfigError(f"controllers[{j}] (sme): the paper's nominal model (a_hat, b_hat) exists for the planar "
                          f"arm only; give a_hat and b_hat explicitly for the {plant.arm.kind} arm")
    if a_hat is None or b_hat is None:
        arm = plant.arm
        na, nb = sme_nominal_planar2(c.k_n, jp.J, jp.gamma, arm.L1, arm.L2, arm.M1, arm.M2, j)
        a_hat = na if a_hat is None else a_hat
        b_hat = nb if b_hat is None else b_hat
    if c.k_t is not None:
        k_t = c.k_t
    elif k_t is None:
        k_t = derived_plant(plant)["k_t"][j]
    return dict(c.c_params(), k_t=k_t, a_hat=a_hat, b_hat=b_hat)


def foc_params(c: FOC, plant: Plant, j: int, k_t: Optional[float] = None) -> dict:
    """Concrete parameters of the FOC drive ``c`` for joint ``j``: the design model's R, L, lambda0 default to the
    joint motor's, the SME outer loop's model to :func:`sme_params`'."""
    mo = plant.joints[j].motor
    p = c.c_params()
    f = p["foc"]
    f["R"] = mo.R if c.R is None else c.R
    f["L"] = mo.L if c.L is None else c.L
    f["lambda0"] = mo.lambda0 if c.lambda0 is None else c.lambda0
    if c.outer == "sme":
        p["sme"] = sme_params(c.sme, plant, j, k_t)
    return p


#: drive types whose C parameters need plant data (the rest come from the config class's c_params())
RESOLVE = {"sme": sme_params, "sme_f32": sme_params, "foc": foc_params}


def drive_params(slot, kind: str):
    """The params of the C drive slot ``slot`` (``fj_drive``) as the struct of drive kind ``kind`` (the type the
    drive table names, e.g. ``fjc_pd_params *``): the slot's storage is opaque in C."""
    ptype = DRIVE_KINDS[kind].params_type
    if ptype is None:
        raise FlexjointError(f"controller type {kind!r}: the C drive has no parameters to set")
    return ffi.cast(f"{ptype} *", ffi.addressof(slot, "p"))


def fill_serial_arm(a, arm: SerialArm) -> None:
    """Write the serial arm ``arm`` into the C struct ``fj_arm`` ``a`` (kind, chain arrays, gravity, algorithm;
    friction zero: the caller sets it per joint)."""
    if arm.n > MAX_JOINTS:
        raise ConfigError(f"arm {arm.name!r}: {arm.n} movable joints; allowed: at most {MAX_JOINTS} (FJ_MAX_JOINTS)")
    c = arm.chain()
    a.kind = code("arm", "serial")
    a.n = arm.n
    a.eps_c = arm.eps_c
    a.algo = lib.FJ_SERIAL_CRBA if arm.algo == "crba" else lib.FJ_SERIAL_ABA
    for i in range(arm.n):
        for k in range(9):
            a.R0[i][k] = c["R0"][i, k]
        for k in range(3):
            a.p0[i][k] = c["p0"][i, k]
            a.axis[i][k] = c["axis"][i, k]
            a.com[i][k] = c["com"][i, k]
        for k in range(6):
            a.inertia[i][k] = c["inertia"][i, k]
        a.mass[i] = c["mass"][i]
    for k in range(3):
        a.gravity[k] = c["gravity"][k]


def fill_plant(cp, plant: Plant) -> None:
    """Write ``plant`` into the C struct ``fj_plant`` ``cp``."""
    n = plant.n
    cp.n = n
    arm = plant.arm
    a = cp.arm
    if isinstance(arm, SerialArm):
        fill_serial_arm(a, arm)
    elif isinstance(arm, ExternalArm):
        a.kind = code("arm", "external")
        a.n = n
        a.eps_c = 1.0  # no link friction with this arm (k_v = k_c = 0): the smoothing rate is unused
        for j, v in enumerate(arm.accelerations()):
            a.qdd_ext[j] = v
    else:
        a.kind = code("arm", arm.kind)
        a.n = n
        a.M1, a.M2, a.L1, a.L2, a.g, a.eps_c = arm.M1, arm.M2, arm.L1, arm.L2, arm.g, arm.eps_c
    for j, jp in enumerate(plant.joints):
        a.k_v[j] = jp.k_v
        a.k_c[j] = jp.k_c
        cj = cp.joint[j]
        cj.k, cj.d, cj.J, cj.gamma, cj.k_omega = jp.k, jp.d, jp.J, jp.gamma, jp.k_omega
        mo = jp.motor
        cj.R, cj.L, cj.lambda0, cj.P, cj.theta_e0 = mo.R, mo.L, mo.lambda0, mo.P, mo.theta_e0
        fill_inverter(cp.inverter[j], jp.inverter)
        fill_thermal(cp.thermal[j], mo.thermal)


def fill_thermal(ct, th) -> None:
    """Write the motor's thermal network ``th`` (config.plant.Thermal, or None: none) into ``fj_thermal`` ``ct``
    (docs/thermal.md)."""
    if th is None:
        ct.kind = lib.FJ_THERMAL_NONE
        return
    f = th.c_fields()
    ct.kind = code("thermal", f.pop("kind"))
    for k, v in f.items():
        setattr(ct, k, v)


def fill_inverter(ci, inv) -> None:
    """Write the inverter config ``inv`` into the C struct ``fj_inverter`` ``ci`` (docs/drives.md §1-3; its
    over-current protection: docs/task.md §4)."""
    ci.kind = code("inverter", inv.kind)
    ci.U0, ci.f_pwm, ci.updates, ci.dead_time = inv.U0, inv.f_pwm, inv.updates, inv.dead_time
    lo = ci.loss
    lo.V0, lo.r_on, lo.E_sw, lo.U_ref, lo.I_ref = inv.V0, inv.r_on, inv.E_sw, inv.U_ref, inv.I_ref
    ci.i_peak = inv.i_peak
    ci.protection = code("protection", inv.protection)


def fill_outer(co, outer, motion, q0, n: int, sample_time: float, duration: float, keep: list) -> None:
    """Write the outer loop ``outer`` (config.task) and its ``motion`` (None: hold ``q0``) into the C struct
    ``fj_outer`` ``co``: the motion sampled at the loop's update period (config.motions.motion_table), the table
    kept alive in ``keep``. K and D must be given (a completed scenario: flexjoint.complete)."""
    from ..config.motions import hold_table, motion_table

    if outer.K is None or outer.D is None:
        raise ConfigError("outer.K and outer.D: not set; complete the scenario first (flexjoint.complete, which "
                          "simulate() calls) or give them")
    every = outer.every(sample_time)
    co.kind = code("outer", outer.type)
    co.every = every
    co.gravity, co.feedforward = int(outer.gravity), int(outer.feedforward)
    for j in range(n):
        co.K[j], co.D[j] = outer.K[j], outer.D[j]
    dt = every * sample_time
    if motion is None:
        tab, t0 = hold_table(q0), 0.0
    else:
        tab, t0 = motion_table(motion, n, dt, end=duration)
    keep.append(tab)
    co.motion = ffi.cast("double *", ffi.from_buffer(tab))
    co.n_motion = tab.shape[0]
    co.t0, co.dt = t0, dt


def _raise_rejected(err, st, what="scenario") -> None:
    field = ffi.string(err.field).decode()
    raise ConfigError(f"invalid {what}: the core rejected {field} = {err.value!r} (status {st}, "
                      f"{STATUS.get(st, 'unknown')})")


def derived_plant(plant: Plant) -> dict:
    """What the core derives from ``plant`` (``fj_plant_init``): per joint the torque constant ``k_t`` = (3/2) P
    lambda0 [N m/A] and the largest dq voltage of an active switching vector ``u_max`` = (4/3) U0 [V]."""
    cp = _c_plant(plant)
    return {"k_t": [cp.k_t[j] for j in range(plant.n)], "u_max": [cp.u_max[j] for j in range(plant.n)]}


def _c_plant(plant: Plant):
    """``plant`` as an initialised C ``fj_plant`` (validated, k_t and u_max derived by ``fj_plant_init``)."""
    cp = ffi.new("fj_plant *")
    fill_plant(cp, plant)
    err = ffi.new("fj_error *")
    st = lib.fj_plant_init(cp, err)
    if st != lib.FJ_OK:
        _raise_rejected(err, st, "plant")
    return cp


def levant_L(dv, plant: Plant, j: int) -> float:
    """The Lipschitz constant of joint ``j``'s Levant differentiator [N m/s^(n+1)]: ``dv.L`` if given, else
    ``dv.L_factor`` times the bound of |tau'''| the inverter can cause, k gamma k_t (4/3) U0 / (J L_motor), as the
    core computes it (``fj_levant_bound``)."""
    if dv.L is not None:
        return dv.L
    return dv.L_factor * lib.fj_levant_bound(_c_plant(plant), j)


def fill_sensing(cs, s: Sensing, plant: Plant, j: int) -> None:
    """Write the sensing configuration ``s`` into the C struct ``fj_sensing`` ``cs`` for joint ``j`` of ``plant``."""
    if s.is_ideal:
        cs.kind = code("sensing", "ideal")
        cs.seed = s.seed
        return
    cs.kind = code("sensing", "model")
    cs.seed = s.seed
    t = s.torque
    cs.torque = code("torque", t.source)
    cs.tau_std, cs.tau_bias, cs.tau_res = t.noise_std, t.bias, t.resolution
    cs.link_bits, cs.motor_bits = s.encoders.link_bits, s.encoders.motor_bits
    c = s.currents
    cs.current = code("current", c.source)
    cs.i_std, cs.i_range, cs.i_bits = c.noise_std, c.range, c.bits
    for k in range(3):
        cs.i_offset[k] = c.offset[k]
        cs.i_gain[k] = c.gain_error[k]
    cs.angle = code("angle", s.angle)
    cs.delay = s.delay
    dv = s.derivatives
    cs.deriv = code("deriv", dv.source)
    cs.diff.kind = code("deriv", dv.source)
    cs.diff.order = dv.order
    cs.diff.scheme = code("scheme", dv.scheme)
    cs.diff.L = levant_L(dv, plant, j) if dv.source == "levant" else 0.0
    cs.diff.T_f = dv.T_f


class _Built:
    """The C model and data for one scenario, with the numpy buffers they point into kept alive."""

    def __init__(self, sc: Scenario, record: bool = True):
        from .complete import complete  # what a serial arm's scenario may leave out (unchanged if nothing)

        sc = complete(sc)
        self.sc = sc
        n = sc.plant.n
        self.n = n
        self.keep = []
        self.users = {}  # joint -> the compiled C controller it runs (usercode.Compiled)
        self._meas = None
        m = ffi.new("fj_model *")
        d = ffi.new("fj_data *")
        s = sc.settings
        fill_plant(m.plant, sc.plant)
        st = lib.fj_plant_init(ffi.addressof(m.plant), ffi.addressof(d.err))
        if st != lib.FJ_OK:
            _raise_rejected(d.err, st)
        m.T_s = s.sample_time
        m.n_sub = s.n_sub
        m.record_every = s.record_every
        m.t_steady = s.t_steady
        for j in range(n):
            self._set_drive(m.drive[j], sc.controllers[j], j, m.plant.k_t[j])
            self._set_ref(m.ref[j], sc.references[j] if sc.references is not None else None)
            if sc.sensing is not None:
                fill_sensing(m.sensing[j], sc.sensing[j], sc.plant, j)
        if sc.outer is not None:
            fill_outer(m.outer, sc.outer, sc.motion, sc.initial.vector(n)[:n], n, s.sample_time, s.duration,
                       self.keep)
        self.n_samples = s.n_samples
        self.n_rec = (self.n_samples + s.record_every - 1) // s.record_every if record else 0
        nbytes = max(self.n_rec, 1) * NREC * n * 8
        if nbytes > MAX_RECORD_BYTES:
            raise ConfigError(
                f"settings: duration = {s.duration:g} s recorded at record_rate = {s.record_rate:g} Hz gives "
                f"{self.n_rec} record rows ({nbytes / 2**30:.3g} GiB); allowed at most {MAX_RECORD_BYTES / 2**30:g} GiB "
                "of records per run: lower settings.record_rate or settings.duration")
        self.record = record
        self.rec = np.zeros((max(self.n_rec, 1), NREC, n))
        if record:
            d.rec = ffi.cast("double *", ffi.from_buffer(self.rec))
            d.rec_capacity = self.n_rec
        st = lib.fj_model_init(m, d)
        if st != lib.FJ_OK:
            self._user_rejected(d.err)
            _raise_rejected(d.err, st)
        self.m, self.d = m, d
        self.x0 = np.asarray(sc.initial.vector(n), dtype=float)
        self.reset()

    def reset(self) -> None:
        """Back to the scenario's initial state (``fj_data_reset``; the record buffer is kept and rewritten)."""
        x0 = self.x0
        st = lib.fj_data_reset(self.m, self.d, ffi.cast("double *", ffi.from_buffer(x0)), len(x0))
        if st != lib.FJ_OK:
            raise ConfigError(f"invalid initial state: {ffi.string(self.d.err.field).decode()} = "
                              f"{self.d.err.value!r}")

    def advance(self, k: int) -> None:
        """``k`` more samples (``fj_step``); raises SimulationDiverged with the time and state where the run went
        non-finite."""
        st = lib.fj_step(self.m, self.d, k)
        if st == lib.FJ_ENONFINITE:
            who = ""
            if self.d.fail_src == lib.FJ_FAIL_OUT:
                who = "; ".join(self.controller_label(j) for j in range(self.n) if not self._output_finite(j))
            raise SimulationDiverged(self.d.fail_t, self.state_dict(self.d.fail_x),
                                     self.state_dict(self.d.fail_x_prev), _FAIL_SOURCE.get(self.d.fail_src, "state"),
                                     who)
        if st != lib.FJ_OK:
            # the model or the data was changed after fj_model_init in a way the core refuses (it names the field)
            raise FlexjointError(f"the core refused to step (status {st}, {STATUS.get(st, 'unknown')}): "
                                 f"{ffi.string(self.d.err.field).decode()} = {self.d.err.value!r}")

    def _set_drive(self, slot, c, j, k_t):
        """Fill drive slot ``j`` from the controller config ``c``: its table index by name, then the members of its
        params struct, the C type the drive table names for the kind (``c_params()``, or the resolver of
        :data:`RESOLVE` where plant data is needed). A list of rows becomes a table pointer plus ``n_<name>``, kept
        alive with this object. A C controller (``type = "c"``) is compiled or taken from the cache
        (:mod:`.usercode`), its params and coeffs structs are memory kept alive with this object."""
        slot.kind = drive_kind(c.c_kind)
        if isinstance(c, CController):
            self._set_user(slot, c, j)
            return
        params = RESOLVE[c.type](c, self.sc.plant, j, k_t) if c.type in RESOLVE else c.c_params()
        if params:
            self._fill(drive_params(slot, c.type), params)

    def _set_user(self, slot, c, j) -> None:
        from . import usercode

        where = f"controllers[{j}]"
        ctl = usercode.load(c.code, c.label, c.precision,
                            check=lambda fields: usercode.check_params(fields, c.params, c.name, c.label, where))
        pb = ctl.params_buffer(c.params, where)
        cb = ctl.coeffs_buffer()
        self.keep += [ctl, pb, cb]
        self.users[j] = ctl
        p = ffi.cast("fj_drive_user_params *", ffi.addressof(slot, "p"))
        p.entry = ctl.entry
        p.params = pb
        p.coeffs = cb
        p.period = c.period or 0.0

    def _user_rejected(self, err) -> None:
        """A C controller's own init refused its parameters (fj_drive_user.c): say so with the values given."""
        import re

        from ..errors import ControllerError

        field = ffi.string(err.field).decode()
        p = re.match(r"ctrl\[(\d+)\]\.(?:c|external)_\w+\.period \(must be (.*)\)$", field)
        if p:
            raise ControllerError(f"controllers[{p.group(1)}].period = {err.value!r} s: allowed: {p.group(2)}")
        m = re.match(r"ctrl\[(\d+)\]\.c_\w+\.params \(rejected by ", field)
        if not m:
            return
        j = int(m.group(1))
        c = self.sc.controllers[j]
        vals = ", ".join(f"{k} = {v!r}" for k, v in c.params.items())
        raise ControllerError(f"controllers[{j}] ({c.label}): {c.name}_init rejected its parameters (it returned "
                              f"FJC_EARG): {vals or 'no parameters'}; see the ranges its init checks")

    def controller_label(self, j: int) -> str:
        """How messages name joint ``j``'s controller (0-based j): "joint 1: c controller 'pi' (pi.c)"."""
        c = self.sc.controllers[j]
        if isinstance(c, CController):
            return f"joint {j + 1}: c controller {c.name!r} ({c.label})"
        if isinstance(c, External):
            return f"joint {j + 1}: Python controller {c.name!r}"
        return f"joint {j + 1}: {c.type} controller"

    def _fill(self, target, params: dict) -> None:
        for k, v in params.items():
            if isinstance(v, dict):
                self._fill(getattr(target, k), v)
                continue
            if isinstance(v, (list, tuple, np.ndarray)):
                tab = np.ascontiguousarray(np.asarray(v, dtype=float).reshape(-1, 4))
                self.keep.append(tab)
                setattr(target, k, ffi.cast("double *", ffi.from_buffer(tab)))
                setattr(target, f"n_{k}", tab.shape[0])
            else:
                setattr(target, k, v)

    def _output_finite(self, j: int) -> bool:
        o, c = self.d.out[j], self.d.cmd[j]
        vals = [o.sigma_d, o.sigma_q, o.i_q_ref, o.aux, c.u_d, c.u_q, *[c.duty[i] for i in range(3)]]
        return all(math.isfinite(v) for v in vals)

    def _set_ref(self, r, ref):
        if ref is None:  # under an outer loop (fj_model_init makes it the loop's external reference)
            r.kind = code("reference", "step")
            r.a = r.b = 0.0
            return
        r.kind = code("reference", ref.type)
        if ref.type == "step":
            r.a, r.b = ref.amplitude, ref.t_step
        elif ref.type == "sine":
            r.a, r.b, r.c, r.d = ref.amplitude, ref.frequency, ref.phase, ref.offset
        else:
            tab = ref.table()
            self.keep.append(tab)
            r.table = ffi.cast("double *", ffi.from_buffer(tab))
            r.n_table = tab.shape[0]
            r.t0, r.dt = ref.t0, ref.dt

    def set_external(self, j: int, tau_d: float, tau_d_dot: float, tau_d_ddot: float, tau_d_dddot: float) -> None:
        """From the next sample on, joint ``j``'s reference is this value (``FJ_REF_EXTERNAL``), held until set
        again."""
        self.m.ref[j].kind = lib.FJ_REF_EXTERNAL
        e = self.d.ref_ext[j]
        e.tau_d, e.tau_d_dot, e.tau_d_ddot, e.tau_d_dddot = tau_d, tau_d_dot, tau_d_ddot, tau_d_dddot

    # ------------------------------------------------------------------ external drives (Python controllers)
    def sense_now(self) -> list:
        """What each joint's drive sees at the next sample (``fj_sense_now``): per joint the 12 values of
        ``fjc_meas`` (tau, tau_dot, tau_ddot, i_d, i_q, theta_e, cos_e, sin_e, tau_d, tau_d_dot, tau_d_ddot,
        tau_d_dddot), as plain floats."""
        if self._meas is None:
            self._meas = ffi.new("fjc_meas[]", self.n)
        st = lib.fj_sense_now(self.m, self.d, self._meas, self.n)
        if st != lib.FJ_OK:  # pragma: no cover - the model and data are the ones this object built
            _raise_rejected(self.d.err, st, "stepping state")
        flat = struct.unpack_from(f"{12 * self.n}d", ffi.buffer(self._meas))
        return [flat[12 * j:12 * j + 12] for j in range(self.n)]

    def update_samples(self, j: int) -> int:
        """Samples per update of joint ``j``'s drive: a PWM inverter's update period, else 1."""
        return max(1, int(self.m.inv_c[j].n_u))

    def update_period(self, j: int) -> float:
        """Joint ``j``'s drive update period T_u [s] (fj_inverter_coeffs.T_u)."""
        return float(self.m.inv_c[j].T_u)

    def derived_constants(self, j: int) -> dict:
        """Joint ``j``'s ``k_t`` and ``u_max`` as fj_model_init derived them."""
        return dict(k_t=float(self.m.plant.k_t[j]), u_max=float(self.m.plant.u_max[j]))

    def set_external_command(self, j: int, output: str, command, diagnostics) -> None:
        """Joint ``j``'s external drive applies ``command`` from the next sample on (``fj_drive_external_state``,
        written between steps): ``output`` 'dq' (u_d, u_q [V]), 'switch' (s1, s2, s3 in {-1, +1}) or 'duty' (three
        leg duties), with the four diagnostics sigma_d, sigma_q, i_q_ref, aux."""
        c = ffi.cast("fj_drive_external_state *", ffi.addressof(self.d.drive[j]))
        if output == "dq":
            c.u_d, c.u_q = command[0], command[1]
        elif output == "switch":
            for i in range(3):
                c.s[i] = int(command[i])
        else:
            for i in range(3):
                c.duty[i] = command[i]
        c.sigma_d, c.sigma_q, c.i_q_ref, c.aux = diagnostics

    def trace_user(self, j: int, n_steps: int) -> dict:
        """Joint ``j``'s C controller step by step from the initial state: for each of its first ``n_steps`` steps
        (fewer if the run ends first) the 12 values of the measurement it saw, the 13 outputs of its fjc_user_out
        (s1, s2, s3, clipped, u_d, u_q, duty1..3, sigma_d, sigma_q, i_q_ref, aux; for a switch controller u_d ..
        duty3 are 0, for a dq controller the duties 0.5 and so on: what the engine took) and its state struct's
        bytes after the step; with the env its init got (13 values) and its params as the simulator wrote them."""
        ctl = self.users.get(j)
        if ctl is None:
            raise FlexjointError(f"joint {j + 1} runs no C controller")
        self.reset()
        p = ffi.cast("fj_drive_user_params *", ffi.addressof(self.m.drive[j], "p"))
        st = ffi.cast("fj_drive_user_state *", ffi.addressof(self.d.drive[j]))
        every = int(p.every) * self.update_samples(j)
        jp, inv = self.m.plant.joint[j], self.m.plant.inverter[j]
        env = [p.T_s, self.update_period(j), inv.U0, self.m.plant.u_max[j], inv.f_pwm, jp.R, jp.L, jp.lambda0, jp.P,
               self.m.plant.k_t[j], jp.k, jp.J, jp.gamma]
        nb = int(ctl.entry.state_bytes)
        params = list(ffi.unpack(ffi.cast("double *" if ctl.precision == "double" else "float *", p.params),
                                 ctl.n_params))
        ins, outs, states = [], [], []
        k = 0
        while len(ins) < n_steps and k < self.n_samples:
            meas = self.sense_now()[j]
            calls = st.calls
            self.advance(every)
            k += every
            if st.calls != calls + 1:  # pragma: no cover - the engine's own timing
                raise FlexjointError(f"joint {j + 1}: its controller stepped {st.calls - calls} times in {every} "
                                     "samples")
            o, c = self.d.out[j], self.d.cmd[j]
            ins.append(meas)
            outs.append([o.s[0], o.s[1], o.s[2], c.clipped, c.u_d, c.u_q, c.duty[0], c.duty[1], c.duty[2],
                         o.sigma_d, o.sigma_q, o.i_q_ref, o.aux])
            states.append(bytes(ffi.buffer(st.user, nb)))
        self.reset()
        return dict(inputs=np.array(ins, dtype=float), outputs=np.array(outs, dtype=float), states=states,
                    env=[float(v) for v in env], params=[float(v) for v in params], samples_per_step=every)

    def restore_references(self) -> None:
        """The scenario's references again on every joint (under an outer loop: its output)."""
        if self.sc.outer is not None:
            return
        for j in range(self.n):
            self._set_ref(self.m.ref[j], self.sc.references[j])

    def ensure_record_room(self, rows: int) -> Optional[np.ndarray]:
        """Make room for ``rows`` more record rows: if the buffer cannot take them, return the filled part and
        continue in a new buffer (of at least ``rows`` rows). Returns None when the buffer had room."""
        d = self.d
        if not self.record or d.rec_count + rows <= d.rec_capacity:
            return None
        done = self.rec[: d.rec_count].copy()
        cap = max(rows, self.rec.shape[0], 1)
        self.rec = np.zeros((cap, NREC, self.n))
        d.rec = ffi.cast("double *", ffi.from_buffer(self.rec))
        d.rec_capacity = cap
        d.rec_count = 0
        return done

    @property
    def state(self) -> dict:
        """The physical state now, by name, one entry per joint."""
        return self.state_dict(self.d.x)

    def state_dict(self, x) -> dict:
        n = self.n
        return {name: np.array([x[i * n + j] for j in range(n)]) for i, name in enumerate(STATE_NAMES)}

    def run(self, progress: Optional[Callable[[int], None]] = None, chunk: int = CHUNK) -> None:
        done = 0
        while done < self.n_samples:
            k = min(chunk, self.n_samples - done)
            self.advance(k)
            done += k
            if progress is not None:
                progress(k)
