"""Physical parameters of the plant: arm, elastic joints, motors, inverters (pydantic models).

Each model's docstring is its parameter sheet: symbol, unit, default, allowed range, source. A default marked
``paper`` is the seed paper's robot (Tables 1-3 as corrected in ``docs/model.md`` §6 and §13: the inductance
erratum), one marked ``assumption`` a value the paper does not give (friction, ``docs/model.md`` §13); both are
named constants of :mod:`flexjoint.config.paper`. They describe that one robot: set them for another. Every model
rejects unknown fields, NaN and Inf.
"""

from __future__ import annotations

import math
from typing import List, Literal, Optional, Union

import numpy as np
from pydantic import AllowInfNan, Discriminator, Field, Tag, ValidationInfo, field_validator, model_validator
from typing_extensions import Annotated

from . import paper
from ._base import _Strict
from .drives import DriveSheet


class Arm(_Strict):
    """Planar two-link rigid arm with point masses at the distal link ends (docs/model.md §2 "Rigid arm", paper eq. 36).

    ============  ======  ========  ============  ===========================================
    field         unit    default   allowed       meaning
    ============  ======  ========  ============  ===========================================
    ``M1``        kg      4.0       > 0           point mass at the end of link 1 (paper, Table 1)
    ``M2``        kg      2.0       > 0           point mass at the end of link 2 (paper, Table 1)
    ``L1``        m       0.5       > 0           length of link 1 (paper, Table 1)
    ``L2``        m       0.5       > 0           length of link 2 (paper, Table 1)
    ``g``         m/s^2   9.81      >= 0          gravity, in the plane of motion (standard gravity)
    ``eps_c``     rad/s   0.01      > 0           smoothing rate of the tanh Coulomb friction (numerical)
    ============  ======  ========  ============  ===========================================

    Angles are measured from the horizontal; q = (-pi/2, 0) hangs straight down.
    """

    kind: str = Field("planar2", description="arm kind: 'planar2' (a serial arm is a SerialArm, kind 'serial')")
    M1: float = Field(paper.M1, gt=0, description="point mass at the end of link 1 [kg]")
    M2: float = Field(paper.M2, gt=0, description="point mass at the end of link 2 [kg]")
    L1: float = Field(paper.L1, gt=0, description="length of link 1 [m]")
    L2: float = Field(paper.L2, gt=0, description="length of link 2 [m]")
    g: float = Field(9.81, ge=0, description="gravity [m/s^2]")
    eps_c: float = Field(0.01, gt=0, description="Coulomb friction smoothing rate [rad/s]")

    @model_validator(mode="after")
    def _kind(self):
        if self.kind != "planar2":
            raise ValueError(f"arm.kind = {self.kind!r}: unknown arm; allowed: 'planar2' (a serial arm is a "
                             "SerialArm, from Arm.from_urdf)")
        return self

    @staticmethod
    def from_urdf(path, lock=None, **fields) -> "SerialArm":
        """The serial arm of a URDF (:func:`flexjoint.config.urdf.parse_urdf`): revolute and continuous joints,
        fixed joints and the joints in ``lock`` (names, or a dict name -> position) folded into their parent link.
        ``fields`` set the other :class:`SerialArm` fields (gravity, base_xyz, base_rpy, eps_c, algo)."""
        from .scenario import validate
        from .urdf import parse_urdf
        from ..errors import ConfigError

        data = parse_urdf(path, lock)
        clash = sorted(set(fields) & (set(data) | {"urdf"}))
        if clash:
            raise ConfigError(f"Arm.from_urdf(): {', '.join(clash)} come from the URDF; allowed keyword fields: "
                              "gravity, base_xyz, base_rpy, eps_c, algo, align_axes, name")
        try:
            return validate(SerialArm, dict(data, urdf=str(path), **fields))
        except ConfigError as e:
            raise ConfigError(str(e).replace("invalid scenario:", f"invalid serial arm from URDF {str(path)!r}:", 1)) \
                from None


Vec3 = List[float]
#: a joint limit: a number, +-inf where there is none (a continuous joint's position, a limit the URDF does not
#: give); NaN is refused by SerialArm's check
Limit = Annotated[float, AllowInfNan(True)]


class SerialArm(_Strict):
    """A serial chain of n revolute joints with arbitrary axes, rigid bodies (docs/serial.md), usually from
    :meth:`Arm.from_urdf`. Per joint i: the joint frame in the parent body's frame at q_i = 0 (``R0`` row-major,
    ``p0`` [m]), the unit ``axis`` in the joint frame, the body's ``mass`` [kg], ``com`` [m] and ``inertia`` about
    the com (xx, xy, xz, yy, yz, zz) [kg m^2] in the body frame, and the URDF's limits (``lower``, ``upper`` [rad],
    ``velocity`` [rad/s], ``effort`` [N m]; -inf / inf where the URDF gives none, and for the position of a
    continuous joint), kept for sizing and diagnostics.

    ============  ======  ==============  ==================================================================
    field         unit    default         meaning
    ============  ======  ==============  ==================================================================
    ``gravity``   m/s^2   (0, 0, -9.81)   gravity in the world frame
    ``base_xyz``  m       (0, 0, 0)       position of the URDF's root link in the world
    ``base_rpy``  rad     (0, 0, 0)       orientation of the root link (URDF roll-pitch-yaw, fixed axes x-y-z)
    ``eps_c``     rad/s   0.01            smoothing rate of the tanh Coulomb link friction
    ``algo``      -       "aba"           forward dynamics: "aba" or "crba" (docs/serial.md §3: measured)
    ``align_axes`` -      true            turn the body frames so every axis is +z (the fast form; same dynamics)
    ============  ======  ==============  ==================================================================
    """

    kind: Literal["serial"] = "serial"
    name: str = "serial"
    urdf: Optional[str] = None
    joint_names: List[str]
    link_names: List[str]
    R0: List[List[float]]
    p0: List[Vec3]
    axis: List[Vec3]
    mass: List[float]
    com: List[Vec3]
    inertia: List[List[float]]
    lower: List[Limit]
    upper: List[Limit]
    velocity: List[Limit]
    effort: List[Limit]
    continuous: List[bool]
    gravity: Vec3 = Field(default_factory=lambda: [0.0, 0.0, -9.81])
    base_xyz: Vec3 = Field(default_factory=lambda: [0.0, 0.0, 0.0])
    base_rpy: Vec3 = Field(default_factory=lambda: [0.0, 0.0, 0.0])
    eps_c: float = Field(0.01, gt=0, description="Coulomb friction smoothing rate [rad/s]")
    algo: Literal["aba", "crba"] = "aba"
    align_axes: bool = True

    @field_validator("lower", "upper", "velocity", "effort", mode="before")
    @classmethod
    def _no_limit_is_inf(cls, v, info):
        # None (no limit; what older versions kept, which TOML cannot write) is an infinite limit
        if isinstance(v, (list, tuple)):
            none = -math.inf if info.field_name == "lower" else math.inf
            return [none if x is None else x for x in v]
        return v

    @model_validator(mode="after")
    def _shapes(self):
        n = len(self.joint_names)
        for name, width in (("R0", 9), ("p0", 3), ("axis", 3), ("com", 3), ("inertia", 6)):
            v = getattr(self, name)
            if len(v) != n or any(len(r) != width for r in v):
                raise ValueError(f"arm.{name}: {len(v)} rows; allowed: {n} rows of {width} numbers (one per joint)")
        for name in ("link_names", "mass", "lower", "upper", "velocity", "effort", "continuous"):
            if len(getattr(self, name)) != n:
                raise ValueError(f"arm.{name}: {len(getattr(self, name))} entries; allowed: {n} (one per joint)")
        for name in ("gravity", "base_xyz", "base_rpy"):
            if len(getattr(self, name)) != 3:
                raise ValueError(f"arm.{name}: allowed: 3 numbers")
        for i, jn in enumerate(self.joint_names):
            for name in ("lower", "upper", "velocity", "effort"):
                v = getattr(self, name)[i]
                if math.isnan(v) or (name in ("velocity", "effort") and v < 0):
                    raise ValueError(f"arm.{name}[{i}] ({jn}) = {v!r}; allowed: a number"
                                     f"{' >= 0' if name in ('velocity', 'effort') else ''}, inf for no limit")
            if self.lower[i] > self.upper[i]:
                raise ValueError(f"arm.lower[{i}] = {self.lower[i]!r} > arm.upper[{i}] = {self.upper[i]!r} ({jn}); "
                                 "allowed: lower <= upper")
        if len(set(self.joint_names)) != n:
            raise ValueError(f"arm.joint_names = {self.joint_names}: a name appears twice; allowed: unique names")
        return self

    @property
    def n(self) -> int:
        return len(self.joint_names)

    def base_rotation(self) -> np.ndarray:
        """World rotation of the root link: Rz(yaw) Ry(pitch) Rx(roll) (URDF rpy)."""
        r, p, y = self.base_rpy
        cr, sr, cp, sp, cy, sy = np.cos(r), np.sin(r), np.cos(p), np.sin(p), np.cos(y), np.sin(y)
        Rz = np.array([[cy, -sy, 0], [sy, cy, 0], [0, 0, 1.0]])
        Ry = np.array([[cp, 0, sp], [0, 1.0, 0], [-sp, 0, cp]])
        Rx = np.array([[1.0, 0, 0], [0, cr, -sr], [0, sr, cr]])
        return Rz @ Ry @ Rx

    def chain(self, align: Optional[bool] = None) -> dict:
        """The arrays the C arm takes: the base pose folded into joint 0's frame, body frames turned so that every
        axis is +z when ``align`` (the fast form; the dynamics in joint coordinates are the same)."""
        from .urdf import align_z, snap_permutation

        n = self.n
        R0 = np.array(self.R0, dtype=float).reshape(n, 3, 3)
        p0 = np.array(self.p0, dtype=float)
        Rb = self.base_rotation()
        R0[0] = Rb @ R0[0]
        p0[0] = Rb @ p0[0] + np.asarray(self.base_xyz, dtype=float)
        ax = np.array(self.axis, dtype=float)
        ax /= np.linalg.norm(ax, axis=1)[:, None]
        com = np.array(self.com, dtype=float)
        I6 = np.array(self.inertia, dtype=float)
        I = np.array([[[a[0], a[1], a[2]], [a[1], a[3], a[4]], [a[2], a[4], a[5]]] for a in I6])
        if self.align_axes if align is None else align:
            R0, p0, ax, com, I = align_z(R0, p0, ax, com, I)
            R0 = np.array([snap_permutation(R) for R in R0])
        return dict(R0=R0.reshape(n, 9), p0=p0, axis=ax, mass=np.array(self.mass, dtype=float), com=com,
                    inertia=np.array([[M[0, 0], M[0, 1], M[0, 2], M[1, 1], M[1, 2], M[2, 2]] for M in I]),
                    gravity=np.array(self.gravity, dtype=float))


class ExternalArm(_Strict):
    """The link side of another model: a co-simulation host's multibody model (the drive mode of an exported FMU,
    docs/fmi.md), or a prescribed link motion. The arm has no dynamics of its own: over a run (or, in an FMU, over
    each communication step) the link accelerations are held, q_ddot = ``q_ddot``, so the links move as
    q(t) = q0 + q_dot0 t + (1/2) q_ddot t^2 from the initial state, whatever torque the joints apply; with the
    defaults (``q_ddot`` zero, ``initial.q_dot`` zero) the links are blocked, the locked-output test bench of a drive.

    ===========  =======  ========  =======  =============================================================
    field        unit     default   allowed  meaning
    ===========  =======  ========  =======  =============================================================
    ``n``        -        2         1 .. 12  number of joints (one ``plant.joints`` entry each)
    ``q_ddot``   rad/s^2  zeros     finite   the held link accelerations, one per joint
    ===========  =======  ========  =======  =============================================================

    Link friction belongs to the other model: the joints' ``k_v`` and ``k_c`` must be 0 with this arm.
    """

    kind: Literal["external"] = "external"
    n: int = Field(2, ge=1, le=12, description="number of joints")
    q_ddot: Optional[List[float]] = Field(None, description="held link accelerations [rad/s^2] (default: zeros)")

    @model_validator(mode="after")
    def _length(self):
        if self.q_ddot is not None and len(self.q_ddot) != self.n:
            raise ValueError(f"arm.q_ddot: {len(self.q_ddot)} entries; allowed: {self.n} (one per joint)")
        return self

    def accelerations(self) -> List[float]:
        return list(self.q_ddot) if self.q_ddot is not None else [0.0] * self.n


#: absolute zero [C]
ABSOLUTE_ZERO = -273.15
#: temperature coefficient of copper's resistance near room temperature [1/K] (0.0039: the value data sheets use,
#: e.g. maxon's "resistance of copper at 25 C, alpha_Cu = 0.0039 1/K")
ALPHA_COPPER = 0.0039


class Thermal(_Strict):
    """The motor's thermal network (docs/thermal.md): the winding node and, when the housing is given, the housing
    node between the copper loss and the ambient air, as a data sheet gives them; the winding resistance rises with
    its temperature, R(T) = R (1 + alpha_R (T - T_ref)), R the motor's ``R`` at ``T_ref``:

        C_w dT_w/dt = P - (T_w - T_h) / R_th1,   C_h dT_h/dt = (T_w - T_h) / R_th1 - (T_h - T_a) / R_th2
        C_w = tau_w / R_th1,  C_h = tau_m / R_th2,   P = (3/2) R(T_w) (i_d^2 + i_q^2)

    One node (``R_th2`` and ``tau_m`` left out): T_h = T_a, the winding against the ambient through ``R_th1``.

    =============  ====  =========  ==================  ==========================================================
    field          unit  default    allowed             meaning
    =============  ====  =========  ==================  ==========================================================
    ``R_th1``      K/W   required   > 0                 thermal resistance winding-housing (one node: winding-ambient)
    ``R_th2``      K/W   none       > 0                 thermal resistance housing-ambient (with ``tau_m``: two nodes)
    ``tau_w``      s     required   > 0                 thermal time constant of the winding, C_w R_th1
    ``tau_m``      s     none       > 0                 thermal time constant of the motor (housing), C_h R_th2
    ``T_max``      C     required   > T_ambient         the winding's maximum temperature (insulation class)
    ``T_ambient``  C     25         > -273.15           ambient temperature T_a
    ``alpha_R``    1/K   0.0039     0 .. 0.01           temperature coefficient of the resistance (copper's)
    ``T_ref``      C     25         > -273.15           temperature of the motor's R (data sheets: 25 C)
    ``alpha_k``    1/K   0          -0.01 .. 0          temperature coefficient of the torque constant, at the
                                                        housing node (one node: the winding); 0: no derating
                                                        (NdFeB magnets: about -0.001)
    ``T_w0``       C     T_ambient  > -273.15           the winding's temperature at t = 0
    ``T_h0``       C     T_ambient  > -273.15           the housing's temperature at t = 0 (two nodes)
    =============  ====  =========  ==================  ==========================================================

    Without a ``thermal`` table a motor has no thermal state: R and k_t are constant (every run before the network).
    """

    R_th1: float = Field(..., gt=0, description="thermal resistance winding-housing (one node: winding-ambient) [K/W]")
    R_th2: Optional[float] = Field(None, gt=0, description="thermal resistance housing-ambient [K/W]")
    tau_w: float = Field(..., gt=0, description="thermal time constant of the winding [s]")
    tau_m: Optional[float] = Field(None, gt=0, description="thermal time constant of the motor (housing) [s]")
    T_max: float = Field(..., description="maximum winding temperature [C]")
    T_ambient: float = Field(25.0, gt=ABSOLUTE_ZERO, description="ambient temperature [C]")
    alpha_R: float = Field(ALPHA_COPPER, ge=0, le=0.01, description="temperature coefficient of R [1/K]")
    T_ref: float = Field(25.0, gt=ABSOLUTE_ZERO, description="temperature of the nominal R and k_t [C]")
    alpha_k: float = Field(0.0, ge=-0.01, le=0.0, description="temperature coefficient of k_t [1/K]")
    T_w0: Optional[float] = Field(None, gt=ABSOLUTE_ZERO, description="initial winding temperature [C]")
    T_h0: Optional[float] = Field(None, gt=ABSOLUTE_ZERO, description="initial housing temperature [C]")

    @model_validator(mode="after")
    def _nodes(self):
        if (self.R_th2 is None) != (self.tau_m is None):
            given, missing = ("R_th2", "tau_m") if self.tau_m is None else ("tau_m", "R_th2")
            raise ValueError(f"thermal.{given} = {getattr(self, given)!r} without thermal.{missing}: the housing node "
                             f"needs both (two nodes: R_th2 [K/W] and tau_m [s]); allowed: both, or neither (one node)")
        if not self.T_max > self.T_ambient:
            raise ValueError(f"thermal.T_max = {self.T_max!r} C: out of range; allowed: > T_ambient = "
                             f"{self.T_ambient!r} C (the winding's maximum temperature [C])")
        if self.T_h0 is not None and self.R_th2 is None:
            raise ValueError(f"thermal.T_h0 = {self.T_h0!r} C: a one-node network has no housing temperature; "
                             "allowed: T_h0 with R_th2 and tau_m (two nodes)")
        lo = min(self.T_ambient, self.T_w0 if self.T_w0 is not None else self.T_ambient,
                 self.T_h0 if self.T_h0 is not None else self.T_ambient)
        if not 1.0 + self.alpha_R * (lo - self.T_ref) > 0.0:
            raise ValueError(f"thermal.alpha_R = {self.alpha_R!r} 1/K: R(T) = R (1 + alpha_R (T - T_ref)) is not > 0 "
                             f"at T = {lo!r} C; allowed: alpha_R < 1 / (T_ref - T) there")
        return self

    @property
    def two_nodes(self) -> bool:
        return self.R_th2 is not None

    def c_fields(self) -> dict:
        """The fields of the C struct ``fj_thermal`` (kind by the name of its constant: FJ_THERMAL_ONE, _TWO)."""
        T_w0 = self.T_ambient if self.T_w0 is None else self.T_w0
        T_h0 = self.T_ambient if self.T_h0 is None else self.T_h0
        return dict(kind="two" if self.two_nodes else "one", R_th1=self.R_th1, R_th2=self.R_th2 or 0.0,
                    tau_w=self.tau_w, tau_m=self.tau_m or 0.0, T_max=self.T_max, T_ambient=self.T_ambient,
                    T_ref=self.T_ref, alpha_R=self.alpha_R, alpha_k=self.alpha_k, T_w0=T_w0,
                    T_h0=T_h0 if self.two_nodes else self.T_ambient)

    def continuous_current(self, R: float) -> float:
        """The largest constant dq current amplitude the winding takes for ever [A] (docs/thermal.md §4): in steady
        state T_w - T_a = (R_th1 + R_th2) P with P = (3/2) R (1 + alpha_R (T_w - T_ref)) I^2, so at T_w = T_max

            I_c^2 = (T_max - T_a) / [(R_th1 + R_th2) (3/2) R (1 + alpha_R (T_max - T_ref))]

        (R the motor's phase resistance at T_ref [ohm]; the housing term only with two nodes)."""
        R_th = self.R_th1 + (self.R_th2 or 0.0)
        return math.sqrt((self.T_max - self.T_ambient) /
                         (R_th * 1.5 * R * (1.0 + self.alpha_R * (self.T_max - self.T_ref))))


class Motor(_Strict):
    """Non-salient PMSM in the rotor dq frame (docs/model.md §4 "PMSM electrical dynamics", paper eq. 9-11, Table 2).

    =============  ======  =========  =========  ==================================================
    field          unit    default    allowed    meaning
    =============  ======  =========  =========  ==================================================
    ``R``          ohm     0.68       >= 0       stator resistance (paper)
    ``L``          H       44.5e-3    > 0        stator inductance L_d = L_q (paper; erratum: printed 44.5e3)
    ``lambda0``    Wb      0.24       >= 0       permanent-magnet flux linkage (paper)
    ``P``          -       4          > 0        pole pairs (paper)
    ``theta_e0``   rad     0.0        finite     electrical angle offset
    ``thermal``    -       none                  the thermal network (:class:`Thermal`, docs/thermal.md);
                                                 none: no thermal state, R and k_t constant
    =============  ======  =========  =========  ==================================================

    Derived by the core (and stored in every result as ``k_t``): torque constant k_t = (3/2) P lambda0 [N m/A]
    (1.44 for the defaults).
    """

    R: float = Field(paper.R, ge=0, description="stator resistance [ohm]")
    L: float = Field(paper.L, gt=0, description="stator inductance [H]")
    lambda0: float = Field(paper.LAMBDA0, ge=0, description="flux linkage [Wb]")
    P: float = Field(paper.P, gt=0, description="pole pairs [-]")
    theta_e0: float = Field(0.0, description="electrical angle offset [rad]")
    thermal: Optional[Thermal] = Field(None, description="the motor's thermal network (none: R and k_t constant)")


class Inverter(_Strict):
    """The two-level three-phase inverter of one joint (docs/model.md §5 "Inverter and Park transform",
    docs/drives.md §1-3): one home for the physical object, its bus voltage, the carrier of a PWM bridge, the dead
    time of its legs and the loss model of its devices.

    An active switching vector has |u_dq| = (4/3) U0; the averaged model clips commands to that hexagon. The loss
    model's defaults are an assumption (a 600 V, 50 A IGBT module class); they do not act on the dynamics.

    ==============  ====  =======  ======================  ===============================================
    field           unit  default  allowed                 meaning
    ==============  ====  =======  ======================  ===============================================
    ``i_peak``      A     0        >= 0                    rated peak phase current (amplitude); 0: no rating
    ``protection``  -     trip     trip, clamp, off        what the inverter does above i_peak (docs/task.md
                                                           §4): trip (latched zero vector), clamp (the zero
                                                           vector for each sample above it), off (counted only)
    ==============  ====  =======  ======================  ===============================================

    A run whose phase currents pass ``i_peak`` is never silent: the result has ``fault``, ``fault_time`` and
    ``over_rating_samples`` per joint, ``simulate`` warns and ``flexjoint run`` prints a line.
    """

    U0: float = Field(paper.U0, gt=0, description="phase voltage amplitude [V]")
    #: the model, by the name of its C constant (FJ_INV_<NAME>, fj_inverter.h)
    kind: Literal["auto", "switched", "averaged", "pwm", "pwm_averaged"] = Field(
        "auto", description="inverter model (auto: the one the drive's output needs)")
    f_pwm: float = Field(20000.0, gt=0, description="PWM carrier frequency [Hz]")
    updates: Literal[1, 2] = Field(2, description="PWM duty loads per carrier period")
    dead_time: float = Field(0.0, ge=0, description="PWM dead time per leg [s]")
    V0: float = Field(1.0, ge=0, description="device threshold voltage [V]")
    r_on: float = Field(0.01, ge=0, description="device on-state resistance [ohm]")
    E_sw: float = Field(1e-3, ge=0, description="switching energy per transition at U_ref, I_ref [J]")
    U_ref: float = Field(300.0, gt=0, description="DC-link voltage of E_sw [V]")
    I_ref: float = Field(50.0, gt=0, description="current of E_sw [A]")
    i_peak: float = Field(0.0, ge=0, description="rated peak phase current, the over-current limit [A] (0: none)")
    #: what the protection does above i_peak, by the name of its C constant (FJ_PROTECT_<NAME>, fj_inverter.h)
    protection: Literal["trip", "clamp", "off"] = Field("trip", description="over-current reaction")

    @model_validator(mode="after")
    def _check_dead_time(self):
        if self.dead_time >= 0.5 / self.f_pwm:
            raise ValueError(f"dead_time = {self.dead_time!r} s: allowed 0 <= dead_time < 1/(2 f_pwm) = "
                             f"{0.5 / self.f_pwm:g} s (half the carrier period)")
        if self.dead_time > 0 and self.kind in ("switched", "averaged"):
            raise ValueError(f"dead_time = {self.dead_time!r} s with kind = {self.kind!r}: the switched and averaged "
                             "models have no dead time; allowed: dead_time = 0, or a PWM kind ('pwm', 'pwm_averaged')")
        return self


class Joint(_Strict):
    """One elastic joint with its motor and inverter (docs/model.md §3 "Elastic joint and motor side", paper eq. 1,
    3, Table 3).

    =============  =========  ========  =======  ===============================================
    field          unit       default   allowed  meaning
    =============  =========  ========  =======  ===============================================
    ``k``          N m/rad    10000     > 0      joint stiffness (paper; its robustness case: 1000)
    ``d``          N m s/rad  0         >= 0     joint damping (spring-damper joint; 0 in the paper)
    ``J``          kg m^2     1.5       > 0      motor + gear inertia reflected to the link side (paper)
    ``gamma``      -          40        > 0      gear ratio (paper)
    ``k_omega``    N m s/rad  1.0       >= 0     motor-side disturbance tau_ds = k_omega theta_dot (paper)
    ``k_v``        N m s/rad  1.0       >= 0     viscous link friction (assumption, docs/model.md §13)
    ``k_c``        N m        0.5       >= 0     Coulomb link friction (assumption, docs/model.md §13)
    ``motor``      -          Motor()            PMSM parameters
    ``inverter``   -          Inverter()         inverter parameters
    ``sheet``      -          none               the motor and drive as data sheets give them
                                                 (:class:`~flexjoint.config.drives.DriveSheet`): sets J, gamma,
                                                 the motor and the inverter's U0 and i_peak (docs/task.md §2)
    =============  =========  ========  =======  ===============================================
    """

    k: float = Field(paper.STIFFNESS, gt=0, description="joint stiffness [N m/rad]")
    J: float = Field(paper.J, gt=0, description="reflected motor inertia [kg m^2]")
    gamma: float = Field(paper.GAMMA, gt=0, description="gear ratio [-]")
    k_omega: float = Field(paper.K_OMEGA, ge=0, description="motor-side viscous coefficient [N m s/rad]")
    k_v: float = Field(paper.K_V, ge=0, description="viscous link friction [N m s/rad]")
    k_c: float = Field(paper.K_C, ge=0, description="Coulomb link friction [N m]")
    d: float = Field(0.0, ge=0, description="joint damping, tau = k (theta - q) + d (theta_dot - q_dot) [N m s/rad]")
    motor: Motor = Field(default_factory=Motor)
    inverter: Inverter = Field(default_factory=Inverter)
    sheet: Optional[DriveSheet] = Field(None, description="the motor and drive as data sheets give them: sets J, gamma, "
                                                          "the motor and the inverter's U0 and i_peak")

    @model_validator(mode="before")
    @classmethod
    def _from_sheet(cls, data):
        """A joint given by its data sheet (``sheet``): the fields the sheet sets are filled in from it
        (:meth:`~flexjoint.config.drives.DriveSheet.joint_fields`); one given as well must equal the sheet's."""
        if not isinstance(data, dict) or data.get("sheet") is None:
            return data
        sheet = data["sheet"]
        sheet = sheet if isinstance(sheet, DriveSheet) else DriveSheet.model_validate(sheet)
        out = dict(data)

        def merge(path, given, val):
            # the sheet's values into the given table; a value given as well (not None) must equal the sheet's
            given = given.model_dump() if hasattr(given, "model_dump") else dict(given or {})
            for k, v in val.items():
                if isinstance(v, dict):
                    given[k] = merge(f"{path}.{k}", given.get(k), v)
                    continue
                if given.get(k) is not None and given[k] != v:
                    raise ValueError(f"{path}.{k} = {given[k]!r} and the joint's sheet gives {v!r}: set it in one "
                                     "place (change the sheet, or remove `sheet` to set the field yourself)")
                given[k] = v
            return given

        for key, val in sheet.joint_fields().items():
            if isinstance(val, dict):
                out[key] = merge(key, out.get(key), val)
            else:
                if key in out and out[key] != val:
                    raise ValueError(f"{key} = {out[key]!r} and the joint's sheet gives {val!r}: set it in one place "
                                     "(change the sheet, or remove `sheet` to set the field yourself)")
                out[key] = val
        return out


def _arm_tag(v) -> str:
    kind = v.get("kind", "planar2") if isinstance(v, dict) else getattr(v, "kind", "planar2")
    return kind if kind in ("serial", "external") else "planar2"


#: the arm of a plant: the planar two-link arm, a serial arm or the link side of another model, chosen by ``kind``
AnyArm = Annotated[Union[Annotated[Arm, Tag("planar2")], Annotated[SerialArm, Tag("serial")],
                         Annotated[ExternalArm, Tag("external")]],
                   Discriminator(_arm_tag)]
#: the tags of AnyArm (error locations drop them)
ARM_TAGS = {"planar2": Arm, "serial": SerialArm, "external": ExternalArm}


class Plant(_Strict):
    """The robot: an arm and one elastic joint + PMSM + inverter per link (two for the planar arm, ``arm.n`` for a
    serial or an external arm). Default: the seed paper's robot (``Arm()`` and two ``Joint()``, every default of
    theirs the paper's).

    A serial arm may be given by its URDF: ``[plant.arm]`` with ``urdf = "robot.urdf"`` (relative to the scenario
    file's folder), ``lock = [...]`` (joints frozen at 0, or a table name -> position) and any other
    :class:`SerialArm` field (``gravity``, ``base_xyz``, ...); the chain is read from the file
    (:meth:`Arm.from_urdf`) and, without ``joints``, every joint's drive is sized from the URDF's limits
    (:func:`~flexjoint.config.drives.sized_joint`, docs/task.md §2).
    """

    arm: AnyArm = Field(default_factory=Arm)
    joints: List[Joint] = Field(default_factory=lambda: [Joint(), Joint()])

    @model_validator(mode="before")
    @classmethod
    def _from_urdf(cls, data, info: ValidationInfo):
        if not isinstance(data, dict) or not isinstance(data.get("arm"), dict):
            return data
        arm = dict(data["arm"])
        if "urdf" not in arm or "joint_names" in arm:
            if "lock" in arm:
                raise ValueError("arm.lock is read with arm.urdf only (the joints to freeze when the chain is read "
                                 "from a URDF); a chain given in full has no locked joints")
            return data
        from .urdf import resolve_urdf

        path = resolve_urdf(arm.pop("urdf"), (info.context or {}).get("base_dir"), "plant.arm.urdf")
        lock = arm.pop("lock", None)
        serial = Arm.from_urdf(path, lock=lock, **arm)
        out = dict(data, arm=serial.model_dump())
        if "joints" not in data:
            from .drives import sized_joint

            out["joints"] = [sized_joint(serial.effort[i], serial.velocity[i], name)
                             for i, name in enumerate(serial.joint_names)]
        return out

    @model_validator(mode="after")
    def _two_joints(self):
        if isinstance(self.arm, ExternalArm):
            if len(self.joints) != self.arm.n:
                raise ValueError(f"plant.joints has {len(self.joints)} entries; the external arm has n = "
                                 f"{self.arm.n} joints")
            for j, jp in enumerate(self.joints):
                for name in ("k_v", "k_c"):
                    if getattr(jp, name) != 0.0:
                        raise ValueError(f"plant.joints[{j}].{name} = {getattr(jp, name)!r}: allowed: 0 with an "
                                         "external arm (link friction is part of the other model)")
            return self
        if isinstance(self.arm, SerialArm):
            if len(self.joints) != self.arm.n:
                raise ValueError(f"plant.joints has {len(self.joints)} entries; the serial arm {self.arm.name!r} has "
                                 f"{self.arm.n} joints")
            return self
        if len(self.joints) != 2:
            raise ValueError(f"plant.joints has {len(self.joints)} entries; the planar2 arm needs exactly 2")
        return self

    @property
    def n(self) -> int:
        return len(self.joints)
