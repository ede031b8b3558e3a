"""The robot-level outer loop of a scenario (docs/task.md §1): its parameters only. The law runs in C
(csrc/task/fj_task.c): every ``1/rate`` seconds, from the measured link positions and velocities,

    tau_d = g(q) [gravity]  +  K (q_d - q) + D (q_dot_d - q_dot)  +  M(q_d) q_ddot_d + C(q_d, q_dot_d) q_dot_d
            [feedforward]

held between updates as every joint's torque reference. ``K`` and ``D`` left out are set by the tuning rule of
docs/task.md §3 when the scenario is completed (:func:`flexjoint.tune`).
"""

from __future__ import annotations

from typing import Annotated, List, Literal, Optional, Union

from pydantic import Field

from ._base import _Strict


class Impedance(_Strict):
    """Joint impedance around a motion, with gravity compensation and computed-torque feed-forward (docs/task.md §1).

    ===============  =========  =======  =======  ==========================================================
    field            unit       default  allowed  meaning
    ===============  =========  =======  =======  ==========================================================
    ``K``            N m/rad    tuned    >= 0     joint stiffness of the impedance, one per joint
    ``D``            N m s/rad  tuned    >= 0     joint damping of the impedance, one per joint
    ``gravity``      -          true              add the gravity torque g(q) at the measured q
    ``feedforward``  -          true              add M(q_d) q_ddot_d + C(q_d, q_dot_d) q_dot_d (the motion's
                                                  rigid-body torque)
    ``rate``         Hz         1000     > 0      update rate; 1 / (rate T_s) must be a whole number of samples
    ===============  =========  =======  =======  ==========================================================

    Its output is every joint's tau_d (the scenario then has no ``references``); the motion it follows is the
    scenario's ``motion`` (none: hold the initial pose).
    """

    type: Literal["impedance"] = "impedance"
    K: Optional[List[Annotated[float, Field(ge=0)]]] = Field(None, description="impedance stiffness [N m/rad]")
    D: Optional[List[Annotated[float, Field(ge=0)]]] = Field(None, description="impedance damping [N m s/rad]")
    gravity: bool = Field(True, description="gravity compensation g(q)")
    feedforward: bool = Field(True, description="computed-torque feed-forward of the motion")
    rate: float = Field(1000.0, gt=0, description="update rate [Hz]")

    def every(self, sample_time: float) -> int:
        """Samples per update: 1 / (rate T_s), which must be a whole number >= 1 (ValueError otherwise)."""
        r = 1.0 / (self.rate * sample_time)
        k = int(round(r))
        if k < 1 or abs(r - k) > 1e-9 * max(1.0, r):
            raise ValueError(f"outer.rate = {self.rate!r} Hz: 1 / (rate sample_time) = {r:.6g} samples at "
                             f"settings.sample_time = {sample_time!r} s; allowed: a rate whose period is a whole "
                             f"number of samples (e.g. {1.0 / (max(1, k) * sample_time):g} Hz)")
        return k


#: the outer loops, by ``type`` (one kind today)
Outer = Annotated[Union[Impedance], Field(discriminator="type")]
