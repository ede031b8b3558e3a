"""Marshalling a validated scenario into the C core's structs (``fj_model``, ``fj_data``) and running it.

:class:`_Built` fills ``fj_model`` from a :class:`~flexjoint.config.scenario.Scenario` (arm, joints, one drive slot
and one reference per joint, the sensing of each joint), lets ``fj_model_init`` validate and derive it, resets
``fj_data`` to the scenario's initial state and runs the engine in chunks. The numpy buffers the structs point into
(tables, the record buffer) are kept alive with it. Everything that turns configuration into C data is here:
:func:`sme_params` (the SME's nominal model, computed by the core) and :func:`fill_sensing` (``fj_sensing``).
"""

from __future__ import annotations

from typing import Callable, Optional

import numpy as np

from ..config.controllers import SME
from ..config.plant import Plant
from ..config.scenario import Scenario
from ..config.sensing import Sensing
from ..errors import ConfigError, FlexjointError, SimulationDiverged
from ._core import NREC, ffi, lib
from .enums import CTRL_KIND, STATUS, code

#: names of the physical state, in the order of the state layout x[i n + j] (docs/model.md §1)
STATE_NAMES = ["q", "q_dot", "theta", "theta_dot", "i_d", "i_q"]

#: samples per C call between progress updates (and checks for cancellation)
CHUNK = 100_000

#: largest record buffer one run may allocate [bytes]
MAX_RECORD_BYTES = 4 * 2**30


def sme_params(c: SME, plant: Plant, j: int) -> dict:
    """Concrete parameters of the SME ``c`` for joint ``j`` of ``plant`` (fills k_t, a_hat, b_hat from the nominal
    model)."""
    jp = plant.joints[j]
    a_hat, b_hat = c.a_hat, c.b_hat
    if a_hat is None or b_hat is None:
        pa, pb = ffi.new("double *"), ffi.new("double *")
        arm = plant.arm
        st = lib.fj_sme_paper_nominal(c.k_n, jp.J, jp.gamma, arm.L1, arm.L2, arm.M1, arm.M2, j, pa, pb)
        if st != lib.FJ_OK:
            raise ConfigError(f"controllers[{j}] (sme): the paper's nominal model (a_hat, b_hat) exists for joints 0 "
                              "and 1 of the planar arm only; give a_hat and b_hat explicitly")
        a_hat = pa[0] if a_hat is None else a_hat
        b_hat = pb[0] if b_hat is None else b_hat
    k_t = c.k_t if c.k_t is not None else jp.motor.k_t
    return dict(c0=c.c0, c1=c.c1, M_s=c.M_s, mu=c.mu, i_max=c.i_max, k_t=k_t, a_hat=a_hat, b_hat=b_hat)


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
    cs.diff.L = dv.resolved_L(plant, j) if dv.source == "levant" else 0.0
    cs.diff.T_f = dv.T_f


class _Built:
    """The C model and data for one scenario, with the numpy buffers they point into kept alive."""

    def __init__(self, sc: Scenario, record: bool = True):
        self.sc = sc
        n = sc.plant.n
        self.n = n
        self.keep = []
        m = ffi.new("fj_model *")
        d = ffi.new("fj_data *")
        s = sc.settings
        m.n = n
        arm = sc.plant.arm
        m.arm.kind = code("arm", arm.kind)
        m.arm.n = n
        m.arm.M1, m.arm.M2, m.arm.L1, m.arm.L2, m.arm.g, m.arm.eps_c = arm.M1, arm.M2, arm.L1, arm.L2, arm.g, arm.eps_c
        m.T_s = s.sample_time
        m.n_sub = s.n_sub
        m.record_every = s.record_every
        m.t_steady = s.t_steady
        for j, jp in enumerate(sc.plant.joints):
            m.arm.k_v[j] = jp.k_v
            m.arm.k_c[j] = jp.k_c
            cj = m.joint[j]
            cj.k, cj.J, cj.gamma, cj.k_omega = jp.k, jp.J, jp.gamma, jp.k_omega
            mo = jp.motor
            cj.R, cj.L, cj.lambda0, cj.P, cj.theta_e0 = mo.R, mo.L, mo.lambda0, mo.P, mo.theta_e0
            cj.U0 = jp.inverter.U0
            self._set_ctrl(m.ctrl[j], sc.controllers[j], j)
            self._set_ref(m.ref[j], sc.references[j])
            if sc.sensing is not None:
                fill_sensing(m.sensing[j], sc.sensing[j], sc.plant, j)
        self.n_samples = s.n_samples
        self.n_rec = (self.n_samples + s.record_every - 1) // s.record_every if record else 0
        nbytes = max(self.n_rec, 1) * NREC * n * 8
        if nbytes > MAX_RECORD_BYTES:
            raise ConfigError(
                f"settings: duration = {s.duration:g} s recorded at record_rate = {s.record_rate:g} Hz gives "
                f"{self.n_rec} record rows ({nbytes / 2**30:.3g} GiB); allowed at most {MAX_RECORD_BYTES / 2**30:g} GiB "
                "of records per run: lower settings.record_rate or settings.duration")
        self.rec = np.zeros((max(self.n_rec, 1), NREC, n))
        if record:
            d.rec = ffi.cast("double *", ffi.from_buffer(self.rec))
            d.rec_capacity = self.n_rec
        st = lib.fj_model_init(m, d)
        if st != lib.FJ_OK:
            field = ffi.string(d.err_field).decode()
            raise ConfigError(f"invalid scenario: the core rejected {field} = {d.err_value!r} (status {st})")
        x0 = np.asarray(sc.initial.vector(n), dtype=float)
        st = lib.fj_data_reset(m, d, ffi.cast("double *", ffi.from_buffer(x0)), len(x0))
        if st != lib.FJ_OK:
            raise ConfigError(f"invalid initial state: {ffi.string(d.err_field).decode()} = {d.err_value!r}")
        self.m, self.d = m, d

    def _set_ctrl(self, slot, c, j):
        slot.kind = CTRL_KIND[c.type]
        if c.type == "pd":
            slot.pd.k_p, slot.pd.k_d, slot.pd.i_max = c.k_p, c.k_d, c.i_max
        elif c.type == "dsmc":
            slot.dsmc.c0, slot.dsmc.c1, slot.dsmc.kappa = c.c0, c.c1, c.kappa
        elif c.type == "sme":
            for k, v in sme_params(c, self.sc.plant, j).items():
                setattr(slot.sme, k, v)
        else:
            rows = c.table if c.type == "open_switch" else c.rows()
            tab = np.ascontiguousarray(np.asarray(rows, dtype=float).reshape(-1, 4))
            self.keep.append(tab)
            slot.table = ffi.cast("double *", ffi.from_buffer(tab))
            slot.n_table = tab.shape[0]

    def _set_ref(self, r, ref):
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

    def state_dict(self, x) -> dict:
        n = self.n
        return {name: np.array([x[i * n + j] for j in range(n)]) for i, name in enumerate(STATE_NAMES)}

    def run(self, progress: Optional[Callable[[int], None]] = None, chunk: int = CHUNK) -> None:
        done = 0
        while done < self.n_samples:
            k = min(chunk, self.n_samples - done)
            st = lib.fj_run(self.m, self.d, k)
            if st == lib.FJ_ENONFINITE:
                raise SimulationDiverged(self.d.fail_t, self.state_dict(self.d.fail_x),
                                         self.state_dict(self.d.fail_x_prev))
            if st != lib.FJ_OK:  # pragma: no cover
                raise FlexjointError(f"core returned status {st} ({STATUS.get(st, 'unknown')})")
            done += k
            if progress is not None:
                progress(k)
