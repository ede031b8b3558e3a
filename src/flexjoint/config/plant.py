"""Physical parameters of the plant: arm, elastic joints, motors, inverters (pydantic models).

Each model's docstring is its parameter sheet: symbol, unit, default, allowed range, source. Defaults are the
seed paper's Tables 1-3 as corrected in ``docs/model.md`` (§7: the inductance erratum); friction values, which the
paper does not give, are an assumption (``docs/model.md`` §7). Every model rejects unknown fields, NaN and Inf.
"""

from __future__ import annotations

from typing import List

from pydantic import Field, model_validator

from ._base import _Strict


class Arm(_Strict):
    """Planar two-link rigid arm with point masses at the distal link ends (docs/model.md §2 "Rigid arm", paper eq. 36).

    ============  ======  ========  ============  ===========================================
    field         unit    default   allowed       meaning
    ============  ======  ========  ============  ===========================================
    ``M1``        kg      4.0       > 0           point mass at the end of link 1 (Table 1)
    ``M2``        kg      2.0       > 0           point mass at the end of link 2 (Table 1)
    ``L1``        m       0.5       > 0           length of link 1 (Table 1)
    ``L2``        m       0.5       > 0           length of link 2 (Table 1)
    ``g``         m/s^2   9.81      >= 0          gravity, in the plane of motion
    ``eps_c``     rad/s   0.01      > 0           smoothing rate of the tanh Coulomb friction
    ============  ======  ========  ============  ===========================================

    Angles are measured from the horizontal; q = (-pi/2, 0) hangs straight down.
    """

    kind: str = Field("planar2", description="arm kind; only 'planar2' exists")
    M1: float = Field(4.0, gt=0, description="point mass at the end of link 1 [kg]")
    M2: float = Field(2.0, gt=0, description="point mass at the end of link 2 [kg]")
    L1: float = Field(0.5, gt=0, description="length of link 1 [m]")
    L2: float = Field(0.5, gt=0, description="length of link 2 [m]")
    g: float = Field(9.81, ge=0, description="gravity [m/s^2]")
    eps_c: float = Field(0.01, gt=0, description="Coulomb friction smoothing rate [rad/s]")

    @model_validator(mode="after")
    def _kind(self):
        if self.kind != "planar2":
            raise ValueError(f"arm.kind = {self.kind!r}: unknown arm; allowed: 'planar2'")
        return self


class Motor(_Strict):
    """Non-salient PMSM in the rotor dq frame (docs/model.md §2 "PMSM", paper eq. 9-11, Table 2).

    =============  ======  =========  =========  ==================================================
    field          unit    default    allowed    meaning
    =============  ======  =========  =========  ==================================================
    ``R``          ohm     0.68       >= 0       stator resistance
    ``L``          H       44.5e-3    > 0        stator inductance L_d = L_q (erratum: printed 44.5e3)
    ``lambda0``    Wb      0.24       >= 0       permanent-magnet flux linkage
    ``P``          -       4          > 0        pole pairs
    ``theta_e0``   rad     0.0        finite     electrical angle offset
    =============  ======  =========  =========  ==================================================

    Derived by the core (and stored in every result as ``k_t``): torque constant k_t = (3/2) P lambda0 [N m/A]
    (1.44 for the defaults).
    """

    R: float = Field(0.68, ge=0, description="stator resistance [ohm]")
    L: float = Field(44.5e-3, gt=0, description="stator inductance [H]")
    lambda0: float = Field(0.24, ge=0, description="flux linkage [Wb]")
    P: float = Field(4.0, gt=0, description="pole pairs [-]")
    theta_e0: float = Field(0.0, description="electrical angle offset [rad]")


class Inverter(_Strict):
    """Two-level three-phase inverter (docs/model.md §2 "Inverter and Park transform").

    =========  =====  =======  =======  ======================================================
    field      unit   default  allowed  meaning
    =========  =====  =======  =======  ======================================================
    ``U0``     V      120.0    > 0      each phase terminal is switched to -U0 or +U0 (Table 2)
    ``V0``     V      1.0      >= 0     device threshold voltage (loss model, docs/drives.md §3)
    ``r_on``   ohm    0.01     >= 0     device on-state resistance
    ``E_sw``   J      1e-3     >= 0     switching energy per leg transition at U_ref, I_ref
    ``U_ref``  V      300      > 0      DC-link voltage of E_sw
    ``I_ref``  A      50       > 0      current of E_sw
    =========  =====  =======  =======  ======================================================

    An active switching vector has |u_dq| = (4/3) U0; the averaged inverter clips commands to that hexagon. The loss
    model's defaults are an assumption (a 600 V, 50 A IGBT module class); they do not act on the dynamics.
    """

    U0: float = Field(120.0, gt=0, description="phase voltage amplitude [V]")
    V0: float = Field(1.0, ge=0, description="device threshold voltage [V]")
    r_on: float = Field(0.01, ge=0, description="device on-state resistance [ohm]")
    E_sw: float = Field(1e-3, ge=0, description="switching energy per transition at U_ref, I_ref [J]")
    U_ref: float = Field(300.0, gt=0, description="DC-link voltage of E_sw [V]")
    I_ref: float = Field(50.0, gt=0, description="current of E_sw [A]")


class Joint(_Strict):
    """One elastic joint with its motor and inverter (docs/model.md §2 "Elastic joint", paper eq. 1, 3, Table 3).

    =============  =========  ========  =======  ===============================================
    field          unit       default   allowed  meaning
    =============  =========  ========  =======  ===============================================
    ``k``          N m/rad    10000     > 0      joint stiffness (robustness case: 1000)
    ``J``          kg m^2     1.5       > 0      motor + gear inertia reflected to the link side
    ``gamma``      -          40        > 0      gear ratio
    ``k_omega``    N m s/rad  1.0       >= 0     motor-side disturbance tau_ds = k_omega theta_dot
    ``k_v``        N m s/rad  1.0       >= 0     viscous link friction (assumption, docs/model.md §7)
    ``k_c``        N m        0.5       >= 0     Coulomb link friction (assumption, docs/model.md §7)
    ``motor``      -          Motor()            PMSM parameters
    ``inverter``   -          Inverter()         inverter parameters
    =============  =========  ========  =======  ===============================================
    """

    k: float = Field(10000.0, gt=0, description="joint stiffness [N m/rad]")
    J: float = Field(1.5, gt=0, description="reflected motor inertia [kg m^2]")
    gamma: float = Field(40.0, gt=0, description="gear ratio [-]")
    k_omega: float = Field(1.0, ge=0, description="motor-side viscous coefficient [N m s/rad]")
    k_v: float = Field(1.0, ge=0, description="viscous link friction [N m s/rad]")
    k_c: float = Field(0.5, ge=0, description="Coulomb link friction [N m]")
    motor: Motor = Field(default_factory=Motor)
    inverter: Inverter = Field(default_factory=Inverter)


class Plant(_Strict):
    """The robot: an arm and one elastic joint + PMSM + inverter per link (two for the planar arm)."""

    arm: Arm = Field(default_factory=Arm)
    joints: List[Joint] = Field(default_factory=lambda: [Joint(), Joint()])

    @model_validator(mode="after")
    def _two_joints(self):
        if len(self.joints) != 2:
            raise ValueError(f"plant.joints has {len(self.joints)} entries; the planar2 arm needs exactly 2")
        return self

    @property
    def n(self) -> int:
        return len(self.joints)
