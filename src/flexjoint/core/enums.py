"""The C core's enum codes and record names, as Python sees them.

The config layer names every choice by a string (``"pd"``, ``"sine"``, ``"encoders"``, ...); this module turns
those strings into the codes of the C enums in ``include/fj.h`` and ``include/fj_sensor.h``.
"""

from __future__ import annotations

from ._core import NREC

#: controller kind codes of the C core (fj_ctrl_kind)
CTRL_KIND = {"open_switch": 0, "open_dq": 1, "pd": 2, "dsmc": 3, "sme": 4}

#: reference kind codes (fj_ref_kind)
REF_KIND = {"step": 0, "sine": 1, "samples": 2}

#: C enum codes (fj_sensor.h)
TORQUE_CODE = {"ideal": 0, "sensor": 1, "encoders": 2}
CURRENT_CODE = {"ideal": 0, "phase": 1}
ANGLE_CODE = {"ideal": 0, "encoder": 1}
DERIV_CODE = {"ideal": 0, "levant": 1, "linear": 2}
SCHEME_CODE = {"implicit": 0, "euler": 1, "taylor": 2}

STATUS = {0: "FJ_OK", 1: "FJ_EARG", 2: "FJ_ENONFINITE", 3: "FJ_ESIZE", 4: "FJ_EKIND"}

#: names of the recorded variables, in the order of the fj_rec_var enum
REC_VARS = [
    "q", "q_dot", "theta", "theta_dot", "i_d", "i_q",
    "tau", "tau_dot", "tau_ddot", "tau_ref", "tau_ref_dot",
    "u_d", "u_q", "sigma_d", "sigma_q", "i_q_ref", "aux",
    "s1", "s2", "s3", "i_a", "i_b", "i_c", "emf",
    "tau_meas", "tau_dot_meas", "tau_ddot_meas",
]
assert len(REC_VARS) == NREC
