"""Per-joint drive configurations: the three joint-torque controllers of the seed paper and two open-loop drives.

The control laws themselves live in the C core (``csrc/ctrl/fjc_pd.c``, ``fjc_dsmc.c``, ``fjc_sme.c``,
``fjc_switching.c``); these models only carry and validate their parameters. Defaults are the paper's gains
(``docs/controllers.md``). The sample time is not a controller field: every controller runs at the
scenario's ``settings.sample_time``.

A controller is chosen by its ``type`` tag: ``pd``, ``dsmc``, ``sme``, ``open_switch``, ``open_dq``, ``short``, the
PWM drives ``open_pwm`` and ``foc`` (carrier, dead time, field-oriented control: docs/drives.md); ``pd_f32``,
``dsmc_f32``, ``sme_f32`` are the single-precision builds of the first three (docs/embedded.md).
"""

from __future__ import annotations

import math
from typing import Annotated, ClassVar, List, Literal, Optional, Union

from pydantic import Field, model_validator

from ._base import _Strict


class PD(_Strict):
    """PD torque controller with the sliding-mode current loop (docs/controllers.md §1-2, paper eq. 8).

    v = k_p e + k_d e_dot,  i_q* = i_max tanh(v / i_max),  then the SM current loop on (i_d - 0, i_q - i_q*).

    =========  ========  =======  =======  ===================
    field      unit      default  allowed  meaning
    =========  ========  =======  =======  ===================
    ``k_p``    A/(N m)   4.0      >= 0     proportional gain
    ``k_d``    A s/(N m) 0.05     >= 0     derivative gain
    ``i_max``  A         60.0     > 0      current saturation
    =========  ========  =======  =======  ===================
    """

    type: Literal["pd"] = "pd"
    #: the member of the C union fj_drive_params this drive fills (see c_params)
    c_union: ClassVar[str] = "pd"
    k_p: float = Field(4.0, ge=0, description="proportional gain [A/(N m)]")
    k_d: float = Field(0.05, ge=0, description="derivative gain [A s/(N m)]")
    i_max: float = Field(60.0, gt=0, description="current limit [A]")

    def c_params(self) -> dict:
        """The values of the C params struct (``fjc_pd_params``; T_s comes from the settings)."""
        return dict(k_p=self.k_p, k_d=self.k_d, i_max=self.i_max)


class DSMC(_Strict):
    """Direct sliding-mode control of the inverter switches (docs/controllers.md §3, paper eq. 15, 30-32).

    s_tau = (tau_ddot - tau_d_ddot) + c1 (tau_dot - tau_d_dot) + c0 (tau - tau_d),  s_d = kappa i_d.

    =========  ===========  =======  =======  ===================================================
    field      unit         default  allowed  meaning
    =========  ===========  =======  =======  ===================================================
    ``c0``     1/s^2        20000    > 0      error dynamics e'' + c1 e' + c0 e = 0 on s_tau = 0
    ``c1``     1/s          200      > 0      (poles -100 +/- 100j for the defaults)
    ``kappa``  N m/(A s^2)  3.84e5   > 0      scale of s_d = kappa i_d; the paper's A^-1 L = k gamma k_t / J
                                              (equal to it at k = 10 000 N m/rad only)
    =========  ===========  =======  =======  ===================================================
    """

    type: Literal["dsmc"] = "dsmc"
    c_union: ClassVar[str] = "dsmc"
    c0: float = Field(20000.0, gt=0, description="error stiffness [1/s^2]")
    c1: float = Field(200.0, gt=0, description="error damping [1/s]")
    kappa: float = Field(3.84e5, gt=0, description="d-axis surface scale")

    def c_params(self) -> dict:
        """The values of the C params struct (``fjc_dsmc_params``; T_s comes from the settings)."""
        return dict(c0=self.c0, c1=self.c1, kappa=self.kappa)


class SME(_Strict):
    """Sliding-mode estimator with the SM current loop (docs/controllers.md §4, paper eq. 33-34, 39-41).

    ==========  ===========  ========  =======  ==========================================================
    field       unit         default   allowed  meaning
    ==========  ===========  ========  =======  ==========================================================
    ``c0``      1/s^2        20000     > 0      pole placement
    ``c1``      1/s          200       > 0      pole placement
    ``M_s``     N m/s^2      2e6       > 0      observer switching gain
    ``mu``      s            1e-3      > 0      low-pass time constant of w
    ``i_max``   A            60        > 0      current reference clip
    ``k_t``     N m/A        plant's   > 0      torque constant used for i_q* = tau_m / k_t (default: the
                                                joint motor's (3/2) P lambda0)
    ``k_n``     N m/rad      5000      > 0      nominal stiffness of the design model (paper: 0.5 x 10 000)
    ``a_hat``   1/s^2        derived   >= 0     nominal a; default from the paper's nominal model (eq. 39)
    ``b_hat``   1/s^2        derived   > 0      nominal b; default from eq. 40 with the erratum (carries gamma)
    ==========  ===========  ========  =======  ==========================================================
    """

    type: Literal["sme"] = "sme"
    c_union: ClassVar[str] = "sme"
    c0: float = Field(20000.0, gt=0)
    c1: float = Field(200.0, gt=0)
    M_s: float = Field(2e6, gt=0)
    mu: float = Field(1e-3, gt=0)
    i_max: float = Field(60.0, gt=0)
    k_t: Optional[float] = Field(None, gt=0)
    k_n: float = Field(5000.0, gt=0)
    a_hat: Optional[float] = Field(None, ge=0)
    b_hat: Optional[float] = Field(None, gt=0)

    def c_params(self) -> dict:
        """The values of the C params struct (``fjc_sme_params``) that need no plant data; k_t, a_hat and b_hat,
        when not given, come from the plant: k_t as the core derives it, a_hat and b_hat from the paper's nominal
        model (``flexjoint.config.presets.sme_nominal_planar2``, by ``flexjoint.core.build.sme_params``)."""
        return dict(c0=self.c0, c1=self.c1, M_s=self.M_s, mu=self.mu, i_max=self.i_max)


class OpenSwitch(_Strict):
    """Open-loop drive: phase switch states from a table.

    ``table``: rows ``[t, s1, s2, s3]`` (t in s, ascending; s_k > 0 means +U0, otherwise -U0). Each row holds from
    its time until the next row's; the first row also holds before its time.
    """

    type: Literal["open_switch"] = "open_switch"
    c_union: ClassVar[str] = "open"
    table: List[List[float]] = Field(default_factory=lambda: [[0.0, 1.0, 1.0, 1.0]])

    @model_validator(mode="after")
    def _check(self):
        _check_table(self.table, 4, "table", "[t, s1, s2, s3]")
        return self

    def c_params(self) -> dict:
        """``fj_open_params``: the table, rows (t, s1, s2, s3)."""
        return dict(table=[list(r) for r in self.table])


class OpenDQ(_Strict):
    """Open-loop drive: dq voltages through the averaged inverter (clipped to the switching hexagon).

    Either constant ``u_d``, ``u_q`` [V], or a piecewise-linear ``profile`` of rows ``[t, u_d, u_q]``
    (t ascending, held constant outside the table). ``profile`` wins when given.
    """

    type: Literal["open_dq"] = "open_dq"
    c_union: ClassVar[str] = "open"
    u_d: float = Field(0.0, description="constant d-axis voltage [V]")
    u_q: float = Field(0.0, description="constant q-axis voltage [V]")
    profile: Optional[List[List[float]]] = None

    @model_validator(mode="after")
    def _check(self):
        if self.profile is not None:
            _check_table(self.profile, 3, "profile", "[t, u_d, u_q]")
        return self

    def rows(self) -> list:
        if self.profile is None:
            return [[0.0, self.u_d, self.u_q, 0.0]]
        return [list(r) + [0.0] for r in self.profile]

    def c_params(self) -> dict:
        """``fj_open_params``: the table, rows (t, u_d, u_q, 0)."""
        return dict(table=self.rows())


class Short(_Strict):
    """Zero voltage: u_d = u_q = 0, all three phases on the same rail (short-circuit braking: the back-EMF drives
    the current through R and L only). No parameters."""

    type: Literal["short"] = "short"
    c_union: ClassVar[str] = ""

    def c_params(self) -> dict:
        return {}


class PDF32(PD):
    """:class:`PD` computed in single precision: the float build of the same C source (``fjc_pd.c`` compiled with
    ``FJC_SINGLE_PRECISION``, the code a Cortex-M4F runs; docs/embedded.md). Same fields; parameters and
    measurements are rounded to float, the outputs widened back."""

    type: Literal["pd_f32"] = "pd_f32"


class DSMCF32(DSMC):
    """:class:`DSMC` computed in single precision (``fjc_dsmc.c`` in float; docs/embedded.md). Same fields."""

    type: Literal["dsmc_f32"] = "dsmc_f32"


class SMEF32(SME):
    """:class:`SME` computed in single precision (``fjc_sme.c`` in float; docs/embedded.md). Same fields; the
    nominal model (a_hat, b_hat) is derived in double, as for ``sme``, then rounded."""

    type: Literal["sme_f32"] = "sme_f32"


#: the single-precision kind of each controller that has one, and back
F32_OF = {"pd": "pd_f32", "dsmc": "dsmc_f32", "sme": "sme_f32"}
DOUBLE_OF = {v: k for k, v in F32_OF.items()}


#: modulation names -> the constant of the C enum fjc_modulation (FJC_MOD_<NAME>)
MODULATIONS = ("sine", "svpwm", "duty")


class _PWM(_Strict):
    """The PWM carrier of a drive (docs/drives.md §1-2).

    ==============  ====  =======  =====================  =====================================================
    field           unit  default  allowed                meaning
    ==============  ====  =======  =====================  =====================================================
    ``f_pwm``       Hz    20000    > 0                    carrier frequency; 1/f_pwm must be a whole (even, in
                                                          the exact mode) number of samples
    ``dead_time``   s     0        0 <= t_d < 1/(2 f_pwm)  dead time per leg (current-direction dependent)
    ``dt_comp``     -     false                           dead-time compensation of the duties
    ``modulation``  -     svpwm    sine, svpwm            sine-triangle or min-max zero-sequence injection
    ``updates``     -     2        1, 2                   duty updates per carrier period (one period of delay)
    ``averaged``    -     false                           mean leg voltages per sample instead of the switching
                                                          instants (fast; the engine may run at T_s = T_c / 2)
    ==============  ====  =======  =====================  =====================================================
    """

    f_pwm: float = Field(20000.0, gt=0, description="carrier frequency [Hz]")
    dead_time: float = Field(0.0, ge=0, description="dead time per leg [s]")
    dt_comp: bool = False
    modulation: Literal["sine", "svpwm"] = "svpwm"
    updates: Literal[1, 2] = 2
    averaged: bool = False

    @model_validator(mode="after")
    def _check_dead_time(self):
        if self.dead_time >= 0.5 / self.f_pwm:
            raise ValueError(f"dead_time = {self.dead_time!r} s: allowed 0 <= dead_time < 1/(2 f_pwm) = "
                             f"{0.5 / self.f_pwm:g} s (half the carrier period)")
        return self

    def pwm_params(self, modulation: str | None = None) -> dict:
        return dict(f_pwm=self.f_pwm, dead_time=self.dead_time, dt_comp=int(self.dt_comp),
                    modulation=MODULATIONS.index(modulation or self.modulation), updates=self.updates,
                    averaged=int(self.averaged))


class OpenPWM(_PWM):
    """Open-loop PWM drive: a constant dq voltage (u_d, u_q) [V], modulated at the measured rotor angle of each
    update instant, or constant leg duties ``duty = [d_a, d_b, d_c]`` in [0, 1] (then u_d, u_q are unused)."""

    type: Literal["open_pwm"] = "open_pwm"
    c_union: ClassVar[str] = "open_pwm"
    u_d: float = Field(0.0, description="d-axis voltage [V]")
    u_q: float = Field(0.0, description="q-axis voltage [V]")
    duty: Optional[List[float]] = None

    @model_validator(mode="after")
    def _check_duty(self):
        if self.duty is not None:
            if len(self.duty) != 3:
                raise ValueError(f"duty has {len(self.duty)} entries; give three leg duties [d_a, d_b, d_c]")
            for k, v in enumerate(self.duty):
                if not (0.0 <= v <= 1.0):
                    raise ValueError(f"duty[{k}] = {v!r}: allowed 0 <= duty <= 1")
        return self

    def c_params(self) -> dict:
        da, db, dc = self.duty if self.duty is not None else (0.5, 0.5, 0.5)
        return dict(pwm=self.pwm_params("duty" if self.duty is not None else None), u_d=self.u_d, u_q=self.u_q,
                    duty_a=da, duty_b=db, duty_c=dc)


class FOC(_PWM):
    """Field-oriented control on a PWM carrier (docs/drives.md §4): synchronous-frame PI current loops (i_d* = 0)
    with decoupling and back-EMF feed-forward, anti-windup (conditional integration), a voltage limit; gains designed in
    discrete time from R, L and ``bandwidth`` with the one-update-period delay; i_q* from the ``outer`` loop.

    ==============  =====  =======  ============================  ============================================
    field           unit   default  allowed                       meaning
    ==============  =====  =======  ============================  ============================================
    ``outer``       -      pd       pd, sme, ff                   i_q* from the PD law (``pd`` fields), SME's
                                                                  torque law (``sme`` fields) or tau_d/(gamma
                                                                  k_t) (``ff``: the inner loop alone)
    ``bandwidth``   rad/s  2π·1000  0 < . <= 0.4591 / T_u         closed current-loop -3 dB bandwidth; T_u =
                                                                  1/(updates f_pwm) the update period
    ``u_lim``       V      linear   > 0                           voltage limit (default: the modulation's
                                                                  linear range, U0 or (2/sqrt3) U0)
    ``R``, ``L``    ohm,H  plant's  >= 0, > 0                     the design model (default: the motor's)
    ``lambda0``     Wb     plant's  >= 0                          back-EMF feed-forward flux (default: motor's)
    ``pd``          -      PD()                                   gains of the PD outer loop
    ``sme``         -      SME()                                  parameters of the SME outer loop
    ==============  =====  =======  ============================  ============================================
    """

    type: Literal["foc"] = "foc"
    c_union: ClassVar[str] = "foc"
    outer: Literal["pd", "sme", "ff"] = "pd"
    bandwidth: float = Field(2000.0 * math.pi, gt=0, description="current-loop bandwidth [rad/s]")
    u_lim: Optional[float] = Field(None, gt=0)
    R: Optional[float] = Field(None, ge=0)
    L: Optional[float] = Field(None, gt=0)
    lambda0: Optional[float] = Field(None, ge=0)
    pd: PD = Field(default_factory=PD)
    sme: SME = Field(default_factory=SME)

    def c_params(self) -> dict:
        """``fj_foc_drive_params`` without the plant data (R, L, lambda0 and the SME's model: the core's resolver,
        ``flexjoint.core.build.foc_params``)."""
        return dict(pwm=self.pwm_params(), outer=("pd", "sme", "ff").index(self.outer),
                    pd=self.pd.c_params(),
                    foc=dict(R=self.R, L=self.L, lambda0=self.lambda0, bandwidth=self.bandwidth,
                             u_lim=self.u_lim or 0.0))


def _check_table(rows, width, name, shape):
    if len(rows) == 0:
        raise ValueError(f"{name} is empty; give at least one row {shape}")
    for i, r in enumerate(rows):
        if len(r) != width:
            raise ValueError(f"{name}[{i}] has {len(r)} entries; each row is {shape}")
    for i in range(1, len(rows)):
        if rows[i][0] < rows[i - 1][0]:
            raise ValueError(f"{name}[{i}] time {rows[i][0]} is before the previous row's {rows[i - 1][0]}; "
                             "times must be ascending")


Controller = Annotated[Union[PD, DSMC, SME, OpenSwitch, OpenDQ, Short, PDF32, DSMCF32, SMEF32, OpenPWM, FOC],
                       Field(discriminator="type")]
