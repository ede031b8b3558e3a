"""Sensing of each joint: what the controller measures (pydantic models; the sensor models run in C,
``csrc/sense/fj_sensor.c``, the differentiators in ``csrc/ctrl/fjc_diff.c``; see ``docs/sensing.md``).

A scenario's optional ``sensing`` list holds one :class:`Sensing` per joint; without it every joint has ideal
sensing (docs/model.md §8), exactly as before the sensing layer existed. Two presets: :func:`preset` ``("ideal")`` and
``("realistic")``.

Every model rejects unknown fields, NaN and Inf; each field's docstring row gives unit, default and allowed range.
"""

from __future__ import annotations

from typing import List, Literal, Optional

from pydantic import Field, field_validator, model_validator

from ._base import _Strict

class TorqueSensing(_Strict):
    """Where the joint torque tau comes from.

    ==============  =====  =======  ========  =============================================================
    field           unit   default  allowed   meaning
    ==============  =====  =======  ========  =============================================================
    ``source``      -      ideal    ideal,    ``ideal``: tau = k (theta - q) exactly; ``sensor``: a torque
                                    sensor,   sensor, tau_m = Q(tau + bias + noise_std n), n ~ N(0, 1),
                                    encoders  Q(x) = resolution round(x / resolution); ``encoders``: spring
                                              deflection from the two encoders of ``Sensing.encoders``,
                                              tau_m = k (Q_motor(theta) - Q_link(q)), resolution
                                              k 2 pi / 2^bits
    ``noise_std``   N m    0.0      0 .. 1e6  sensor: standard deviation of the Gaussian noise
    ``bias``        N m    0.0      +/- 1e6   sensor: constant bias
    ``resolution``  N m    0.0      0, 1e-12  sensor: quantization step (0: none)
                                    .. 1e6
    ==============  =====  =======  ========  =============================================================
    """

    source: Literal["ideal", "sensor", "encoders"] = "ideal"
    noise_std: float = Field(0.0, ge=0, le=1e6, description="torque sensor noise standard deviation [N m]")
    bias: float = Field(0.0, ge=-1e6, le=1e6, description="torque sensor bias [N m]")
    resolution: float = Field(0.0, ge=0, le=1e6, description="torque sensor quantization step [N m] (0: none)")

    @field_validator("resolution")
    @classmethod
    def _resolution(cls, v):
        # a step below 1e-12 N m quantizes nothing and, near the smallest doubles, x / step overflows to Inf
        if v != 0.0 and v < 1e-12:
            raise ValueError(f"torque.resolution = {v!r}: allowed: 0 (none) or 1e-12 .. 1e6 N m")
        return v


class EncoderSensing(_Strict):
    """The two position encoders of a joint, both on the link side of the gear (so that their difference is the
    spring deflection theta - q). Readings are Q(x) = floor(x / s) s with s = 2 pi / 2^bits [rad].

    ==============  ====  =======  =======  =================================================================
    field           unit  default  allowed  meaning
    ==============  ====  =======  =======  =================================================================
    ``link_bits``   bit   19       1 .. 40  link-side encoder (q): 2^bits counts per revolution
    ``motor_bits``  bit   19       1 .. 40  motor-side encoder (theta): 2^bits counts per revolution; also
                                            gives the rotor angle theta_e = P gamma Q(theta) + theta_e0 when
                                            ``Sensing.angle = "encoder"``
    ==============  ====  =======  =======  =================================================================
    """

    link_bits: int = Field(19, ge=1, le=40, description="link-side encoder resolution [bits per revolution]")
    motor_bits: int = Field(19, ge=1, le=40, description="motor-side encoder resolution [bits per revolution]")


class CurrentSensing(_Strict):
    """Where i_d, i_q come from.

    ``phase``: three phase-current sensors read i_k = i_d cos theta_k - i_q sin theta_k (true angle) as
    x = (1 + gain_error_k) i_k + offset_k + noise_std n, clipped to +/- range and quantized by a ``bits``-bit ADC
    (step 2 range / 2^bits, reading at the bin centre); then i_d = (2/3) sum_k i_k,m cos theta_k,m and
    i_q = -(2/3) sum_k i_k,m sin theta_k,m with the **measured** angle (amplitude-invariant Park/Clarke).

    ==============  ====  ===========  ==========  ==========================================================
    field           unit  default      allowed     meaning
    ==============  ====  ===========  ==========  ==========================================================
    ``source``      -     ideal        ideal,      ``ideal``: the state's i_d, i_q
                                       phase
    ``range``       A     60.0         1e-6 .. 1e6 ADC full scale +/- range; readings clip to it
    ``bits``        bit   12           1 .. 32     ADC resolution
    ``noise_std``   A     0.06         0 .. 1e6    Gaussian noise standard deviation (default 0.1 % of
                                                   ``range``)
    ``offset``      A     [0, 0, 0]    +/- 1e6     per-phase offset
    ``gain_error``  -     [0, 0, 0]    > -1, <=1e3 per-phase relative gain error (reading (1 + g) i)
    ==============  ====  ===========  ==========  ==========================================================
    """

    source: Literal["ideal", "phase"] = "ideal"
    range: float = Field(60.0, ge=1e-6, le=1e6, description="ADC range +/- [A]")
    bits: int = Field(12, ge=1, le=32, description="ADC resolution [bits]")
    noise_std: float = Field(0.06, ge=0, le=1e6, description="noise standard deviation [A]")
    offset: List[float] = Field(default_factory=lambda: [0.0, 0.0, 0.0], description="per-phase offset [A]")
    gain_error: List[float] = Field(default_factory=lambda: [0.0, 0.0, 0.0], description="per-phase gain error")

    @field_validator("offset", "gain_error")
    @classmethod
    def _three(cls, v, info):
        if len(v) != 3:
            raise ValueError(f"{info.field_name} has {len(v)} entries; give one per phase (3)")
        if info.field_name == "gain_error" and any(g <= -1.0 or g > 1e3 for g in v):
            raise ValueError(f"gain_error = {v}: each entry must be > -1 and <= 1000 (reading (1 + g) i)")
        if info.field_name == "offset" and any(abs(o) > 1e6 for o in v):
            raise ValueError(f"offset = {v}: each entry must be within +/- 1e6 A")
        return v


class DerivativeSensing(_Strict):
    """Where the controllers' tau_dot and tau_ddot come from.

    ``levant``: Levant's robust exact differentiator of order ``order`` (recursive form, gains lambda =
    1.1, 1.5, 2, 3, 5, 8) fed with the measured torque; ``linear``: backward differences, each followed by a
    first-order low-pass of time constant ``T_f``. An order-1 differentiator estimates tau_dot only
    (tau_ddot = 0), so DSMC, which needs tau_ddot, requires order >= 2.

    ============  ==========  ========  ==============  ===================================================
    field         unit        default   allowed         meaning
    ============  ==========  ========  ==============  ===================================================
    ``source``    -           ideal     ideal, levant,  ``ideal``: exact from the plant state
                                        linear
    ``order``     -           2         1 .. 5          differentiator order n (estimates up to f^(n))
    ``L``         N m/s^(n+1) None      1e-6 .. 1e30    Levant: bound of |tau^(n+1)|; None (order 2 only):
                                                        derived from the plant, L = ``L_factor`` k gamma k_t
                                                        (4/3) U0 / (J L), the largest |tau'''| the inverter
                                                        can cause (docs/sensing.md §4.3); other orders need L
                                        or None         (the derived L must be in the same range)
    ``L_factor``  -           2.0       1e-6 .. 1e6     safety factor of the derived L
    ``scheme``    -           implicit  implicit,       Levant discretization (docs/sensing.md §4.2); only
                                        euler, taylor   ``implicit`` is exact on polynomials
    ``T_f``       s           2e-5      >= 0            linear: low-pass time constant of each stage
    ============  ==========  ========  ==============  ===================================================
    """

    source: Literal["ideal", "levant", "linear"] = "ideal"
    order: int = Field(2, ge=1, le=5, description="differentiator order")
    L: Optional[float] = Field(None, ge=1e-6, le=1e30, description="Levant Lipschitz constant [N m/s^(n+1)]")
    L_factor: float = Field(2.0, ge=1e-6, le=1e6, description="safety factor of the derived L")
    scheme: Literal["implicit", "euler", "taylor"] = "implicit"
    T_f: float = Field(2e-5, ge=0, description="linear low-pass time constant [s]")

    @model_validator(mode="after")
    def _L_for_order(self):
        # the derived bound is one of |tau'''| (the inverter's authority over tau_dddot); for another order it would be
        # a number in the wrong unit, so an explicit L is required there
        if self.source == "levant" and self.L is None and self.order != 2:
            raise ValueError(f"derivatives.L is not given and order = {self.order}: L can be derived from the plant "
                             "for order 2 only (a bound of |tau'''|); give derivatives.L, the bound of "
                             f"|tau^({self.order + 1})| [N m/s^{self.order + 1}]")
        return self

class Sensing(_Strict):
    """Sensing of one joint: the sensors and the differentiator between the plant and its controller.

    =================  ====  ====================  ==========  ================================================
    field              unit  default               allowed     meaning
    =================  ====  ====================  ==========  ================================================
    ``seed``           -     0                     0 .. 2^63-1 noise seed (the joint index is mixed in)
    ``torque``         -     TorqueSensing()                   torque source (ideal)
    ``encoders``       -     EncoderSensing()                  the two encoders (19 bits each)
    ``currents``       -     CurrentSensing()                  current source (ideal)
    ``angle``          -     ideal                 ideal,      rotor angle theta_e: exact or from the
                                                   encoder     motor-side encoder
    ``delay``          smp   0                     0, 1        computation delay: 1 = the controller sees the
                                                               measurement of t_{k-1}
    ``derivatives``    -     DerivativeSensing()               tau_dot, tau_ddot source (ideal)
    =================  ====  ====================  ==========  ================================================

    With every source ideal and no delay the C core takes the exact ideal path (bit-identical to no sensing).
    """

    seed: int = Field(0, ge=0, le=2**63 - 1, description="noise seed")
    torque: TorqueSensing = Field(default_factory=TorqueSensing)
    encoders: EncoderSensing = Field(default_factory=EncoderSensing)
    currents: CurrentSensing = Field(default_factory=CurrentSensing)
    angle: Literal["ideal", "encoder"] = "ideal"
    delay: int = Field(0, ge=0, le=1, description="computation delay [samples]")
    derivatives: DerivativeSensing = Field(default_factory=DerivativeSensing)

    @property
    def is_ideal(self) -> bool:
        return (self.torque.source == "ideal" and self.currents.source == "ideal" and self.angle == "ideal"
                and self.delay == 0 and self.derivatives.source == "ideal")


def preset(name: str, seed: int = 0) -> Sensing:
    """A built-in sensing configuration.

    - ``"ideal"``: the paper's assumption (docs/model.md §8).
    - ``"realistic"``: two 19-bit encoders give the torque (resolution k 2 pi / 2^19 = 0.12 N m at
      k = 10 000) and the rotor angle; three +/-60 A, 12-bit phase-current ADCs with Gaussian noise of 0.1 % of
      the range (0.06 A standard deviation); a one-sample computation delay; tau_dot and tau_ddot from a
      second-order Levant differentiator (implicit scheme) with L derived from the plant (L_factor = 2,
      2.76e9 N m/s^3 at k = 10 000).
    """
    if isinstance(seed, bool) or not isinstance(seed, int) or not 0 <= seed <= 2**63 - 1:
        from ..errors import ConfigError

        raise ConfigError(f"sensing seed = {seed!r}: must be an integer from 0 to 2^63 - 1")
    if name == "ideal":
        return Sensing(seed=seed)
    if name == "realistic":
        return Sensing(
            seed=seed,
            torque=TorqueSensing(source="encoders"),
            encoders=EncoderSensing(link_bits=19, motor_bits=19),
            currents=CurrentSensing(source="phase", range=60.0, bits=12, noise_std=0.001 * 60.0),
            angle="encoder",
            delay=1,
            derivatives=DerivativeSensing(source="levant", order=2, scheme="implicit"),
        )
    from ..errors import ConfigError

    raise ConfigError(f"sensing preset = {name!r}: unknown; allowed: 'ideal', 'realistic'")


def check_controllers(sensing: List[Sensing], controllers) -> None:
    """Cross-checks against the drives: DSMC needs tau_ddot, so an estimated one needs order >= 2."""
    for j, (s, c) in enumerate(zip(sensing, controllers)):
        if c.type in ("dsmc", "dsmc_f32") and s.derivatives.source != "ideal" and s.derivatives.order < 2:
            raise ValueError(f"sensing[{j}].derivatives.order = {s.derivatives.order}: DSMC uses tau_ddot, "
                             "which an order-1 differentiator does not estimate; allowed: 2 .. 5")


__all__ = ["TorqueSensing", "EncoderSensing", "CurrentSensing", "DerivativeSensing", "Sensing", "preset",
           "check_controllers"]
