"""Joint drives as data sheets give them, and the sizing rule that picks one from a URDF joint's limits
(docs/task.md §2).

A :class:`DriveSheet` holds what a motor and drive data sheet states: terminal (phase-to-phase) resistance and
inductance, torque constant, pole pairs, rotor inertia, rated (continuous) and peak current, the DC bus voltage, and
the gear ratio of the joint. :meth:`DriveSheet.model_fields_of` turns it into the fields of the simulator's
:class:`~flexjoint.config.plant.Joint` (its motor, the reflected inertia, the inverter's bus and current rating):

    R = R_terminal / 2,   L = L_terminal / 2          (star-connected, non-salient: L_d = L_q)
    lambda0 = k_t / (1.5 P)                           (k_t per ampere of phase-current amplitude: the dq model's)
    J = gamma^2 J_rotor,   U0 = U_bus / 2,   inverter.i_peak = I_peak

:func:`size_drive` is the sizing rule: a real motor family (:data:`EC45_FLAT`, maxon's EC 45 flat 70 W, three
windings of one frame) scaled in stack length to the joint's torque and rewound for the bus so that the joint
reaches its URDF velocity limit at its effort limit with 15 % voltage to spare (the rule is spelled out in
docs/task.md §2 and in the function). Pure data and arithmetic: no physics is simulated here.
"""

from __future__ import annotations

import math
from typing import Dict, List, Optional

from pydantic import Field, model_validator

from ..errors import ConfigError
from ._base import _Strict

#: standard DC bus voltages of robot joint drives [V] (SELV 24 V and 48 V; 48 V is the cobot bus, e.g. UR's)
STANDARD_BUSES = (24.0, 48.0)


class DriveSheet(_Strict):
    """One joint's motor and drive as their data sheets give them (docs/task.md §2).

    ================  ======  =======================================================================
    field             unit    meaning
    ================  ======  =======================================================================
    ``R_terminal``    ohm     terminal resistance, phase to phase (> 0)
    ``L_terminal``    H       terminal inductance, phase to phase (> 0)
    ``k_t``           N m/A   torque constant, per ampere of phase-current amplitude (> 0)
    ``pole_pairs``    -       pole pairs P (> 0)
    ``J_rotor``       kg m^2  rotor inertia, motor side (> 0)
    ``I_rated``       A       rated (maximum continuous) current (> 0)
    ``I_peak``        A       peak current: the drive's over-current limit (>= I_rated)
    ``U_bus``         V       DC bus voltage U_dc = 2 U0 (> 0)
    ``gear_ratio``    -       gear ratio gamma of the joint (> 0)
    ``R_th1``         K/W     thermal resistance winding-housing (> 0; optional, with the rest of the
                              thermal lines: docs/thermal.md)
    ``R_th2``         K/W     thermal resistance housing-ambient (> 0; optional: one node without it)
    ``tau_w``         s       thermal time constant of the winding (> 0)
    ``tau_m``         s       thermal time constant of the motor (> 0; with R_th2)
    ``T_max``         C       maximum winding temperature
    ``gear_torque``   N m     the gear's rated output torque at its rated input speed (> 0; optional:
                              the life estimate of docs/check.md §4)
    ``gear_speed``    rad/s   the gear's rated input speed (> 0)
    ``gear_life``     h       the gear's rated life L10 at rated torque and speed (> 0)
    ``gear_peak``     N m     the gear's limit for repeated peak torque (> 0)
    ``source``        -       where the numbers come from
    ================  ======  =======================================================================

    The simulator's joint takes them as R = R_terminal / 2, L = L_terminal / 2 (star, non-salient), lambda0 =
    k_t / (1.5 P), J = gamma^2 J_rotor, U0 = U_bus / 2, the inverter's i_peak = I_peak and, when the sheet has its
    thermal lines, the motor's ``thermal`` network (R_th1, R_th2, tau_w, tau_m, T_max). Data sheets that give
    k_t for block commutation (maxon's) are taken as they are: for sinusoidal commutation the torque per ampere of
    amplitude differs by a few per cent.
    """

    R_terminal: float = Field(..., gt=0, description="terminal resistance, phase to phase [ohm]")
    L_terminal: float = Field(..., gt=0, description="terminal inductance, phase to phase [H]")
    k_t: float = Field(..., gt=0, description="torque constant [N m/A]")
    pole_pairs: float = Field(..., gt=0, description="pole pairs [-]")
    J_rotor: float = Field(..., gt=0, description="rotor inertia [kg m^2]")
    I_rated: float = Field(..., gt=0, description="rated (continuous) current [A]")
    I_peak: float = Field(..., gt=0, description="peak current, the drive's over-current limit [A]")
    U_bus: float = Field(..., gt=0, description="DC bus voltage [V]")
    gear_ratio: float = Field(..., gt=0, description="gear ratio [-]")
    R_th1: Optional[float] = Field(None, gt=0, description="thermal resistance winding-housing [K/W]")
    R_th2: Optional[float] = Field(None, gt=0, description="thermal resistance housing-ambient [K/W]")
    tau_w: Optional[float] = Field(None, gt=0, description="thermal time constant of the winding [s]")
    tau_m: Optional[float] = Field(None, gt=0, description="thermal time constant of the motor [s]")
    T_max: Optional[float] = Field(None, description="maximum winding temperature [C]")
    gear_torque: Optional[float] = Field(None, gt=0, description="gear rated output torque at rated speed [N m]")
    gear_speed: Optional[float] = Field(None, gt=0, description="gear rated input speed [rad/s]")
    gear_life: Optional[float] = Field(None, gt=0, description="gear rated life L10 [h]")
    gear_peak: Optional[float] = Field(None, gt=0, description="gear limit for repeated peak torque [N m]")
    source: str = Field("", description="where the numbers come from")

    @model_validator(mode="after")
    def _peak(self):
        if self.I_peak < self.I_rated:
            raise ValueError(f"sheet.I_peak = {self.I_peak!r} A is below I_rated = {self.I_rated!r} A; allowed: "
                             "I_peak >= I_rated")
        given = [f for f in THERMAL_LINES if getattr(self, f) is not None]
        if given and any(getattr(self, f) is None for f in ("R_th1", "tau_w", "T_max")):
            missing = [f for f in ("R_th1", "tau_w", "T_max") if getattr(self, f) is None]
            raise ValueError(f"sheet: thermal lines {given} without {missing}; allowed: R_th1, tau_w and T_max "
                             "(and R_th2 with tau_m for the housing node), or none")
        gear = [f for f in GEAR_LINES if getattr(self, f) is not None]
        if gear and len(gear) != len(GEAR_LINES):
            raise ValueError(f"sheet: gear lines {gear} without {[f for f in GEAR_LINES if f not in gear]}; allowed: "
                             f"all of {list(GEAR_LINES)}, or none")
        return self

    @property
    def thermal(self) -> Optional[dict]:
        """The motor's thermal network as the sheet gives it (``Thermal`` fields), None without thermal lines."""
        if self.R_th1 is None:
            return None
        return {f: getattr(self, f) for f in THERMAL_LINES if getattr(self, f) is not None}

    @property
    def has_gear(self) -> bool:
        return self.gear_torque is not None

    def joint_fields(self) -> Dict[str, object]:
        """The :class:`~flexjoint.config.plant.Joint` fields this sheet sets (nested ``motor`` and ``inverter``)."""
        motor = dict(R=0.5 * self.R_terminal, L=0.5 * self.L_terminal, lambda0=self.k_t / (1.5 * self.pole_pairs),
                     P=self.pole_pairs)
        if self.thermal is not None:
            motor["thermal"] = self.thermal
        return dict(J=self.gear_ratio ** 2 * self.J_rotor, gamma=self.gear_ratio, motor=motor,
                    inverter=dict(U0=0.5 * self.U_bus, i_peak=self.I_peak))

    def rows(self) -> List[tuple]:
        """(field, value, unit) rows, for printing (the thermal and gear lines as NaN where the sheet has none)."""
        nan = math.nan
        v = (lambda f: nan if getattr(self, f) is None else getattr(self, f))  # noqa: E731
        return [("R_terminal", self.R_terminal, "ohm"), ("L_terminal", self.L_terminal * 1e3, "mH"),
                ("k_t", self.k_t, "N m/A"), ("pole_pairs", self.pole_pairs, "-"),
                ("J_rotor", self.J_rotor * 1e4, "kg cm^2"), ("I_rated", self.I_rated, "A"),
                ("I_peak", self.I_peak, "A"), ("U_bus", self.U_bus, "V"), ("gear_ratio", self.gear_ratio, "-"),
                ("R_th1", v("R_th1"), "K/W"), ("R_th2", v("R_th2"), "K/W"), ("tau_w", v("tau_w"), "s"),
                ("tau_m", v("tau_m"), "s"), ("T_max", v("T_max"), "C"), ("gear_torque", v("gear_torque"), "N m"),
                ("gear_speed", v("gear_speed"), "rad/s"), ("gear_life", v("gear_life"), "h"),
                ("gear_peak", v("gear_peak"), "N m")]


#: the thermal lines of a data sheet (DriveSheet fields, the names of config.plant.Thermal's)
THERMAL_LINES = ("R_th1", "R_th2", "tau_w", "tau_m", "T_max")
#: the gear lines of a data sheet
GEAR_LINES = ("gear_torque", "gear_speed", "gear_life", "gear_peak")


#: maxon EC 45 flat, 43.5 mm, brushless, 70 W (part numbers 651614-651621): values at nominal voltage of its 24, 36
#: and 48 V windings (maxon catalogue, "EC 45 flat 70 W", motor data lines 1-16; thermal lines 17-22: R_th
#: housing-ambient 2.55 K/W, winding-housing 6.64 K/W, thermal time constants 43.1 s winding / 127 s motor, max.
#: winding temperature 125 C). Terminal values are phase to phase. Pole pairs: 8 (the EC flat family's).
EC45_FLAT_SOURCE = ("maxon catalogue, EC 45 flat 43.5 mm brushless 70 W, parts 651614-651621, motor data at nominal "
                    "voltage (online.flippingbook.com/view/1042987/324)")
EC45_FLAT = {
    24: dict(U_n=24.0, R_terminal=0.573, L_terminal=0.301e-3, k_t=40.4e-3, I_n=3.29, T_n=134e-3, T_stall=1.69,
             n_0=5600.0),
    36: dict(U_n=36.0, R_terminal=1.56, L_terminal=0.601e-3, k_t=57.0e-3, I_n=1.97, T_n=110e-3, T_stall=1.32,
             n_0=5930.0),
    48: dict(U_n=48.0, R_terminal=3.07, L_terminal=1.21e-3, k_t=80.8e-3, I_n=1.41, T_n=112e-3, T_stall=1.26,
             n_0=5580.0),
}
EC45_FLAT_J_ROTOR = 181e-7   # 181 g cm^2 [kg m^2]
EC45_FLAT_POLE_PAIRS = 8.0
#: thermal data of the same frame (catalogue lines 17-22): R_th1 winding-housing [K/W], R_th2 housing-ambient [K/W],
#: tau_w winding [s], tau_m motor [s], T_max [C]; the same for every winding (the copper volume is the frame's)
EC45_FLAT_THERMAL = dict(R_th1=6.64, R_th2=2.55, tau_w=43.1, tau_m=127.0, T_max=125.0)

#: the strain-wave gear of the sizing rule (docs/check.md §4). The life equation and its constants are the Harmonic
#: Drive CSF/CSG catalogue's ("Cup Type Component Sets & Housed Units, CSF & CSG Series", Technical Terms, Life:
#: L_h = L_n (T_r / T_av)^3 (N_r / N_av), rated life L10 = 7 000 h (CSF) and 10 000 h (CSG, the high-torque series
#: taken here), rated input speed 2 000 r/min). The ratio of the limit for repeated peak torque to the rated torque
#: is an assumption (about that of the catalogue's ratio-100 sizes).
GEAR_RATED_SPEED = 2000.0 * 2.0 * math.pi / 60.0   # [rad/s] at the input (the motor)
GEAR_RATED_LIFE = 10000.0                           # L10 [h]
GEAR_PEAK_TO_RATED = 2.5                            # limit for repeated peak torque / rated torque (assumption)
GEAR_SOURCE = ("Harmonic Drive CSF/CSG catalogue, life of the wave generator (L10 = 10 000 h for CSG at rated "
               "torque and 2 000 r/min input); repeated-peak to rated torque 2.5: an assumption")


def ec45_flat_sheet(winding: int = 48, gear_ratio: float = 100.0) -> DriveSheet:
    """The data sheet of one EC 45 flat 70 W winding (24, 36 or 48 V) as it is (no scaling), on its nominal voltage
    as the bus, behind a gear of ``gear_ratio``; I_peak = 3 I_rated (the rule's peak-to-continuous ratio)."""
    if winding not in EC45_FLAT:
        raise ConfigError(f"winding = {winding!r}: the EC 45 flat 70 W has the windings {sorted(EC45_FLAT)} (V)")
    w = EC45_FLAT[winding]
    return DriveSheet(R_terminal=w["R_terminal"], L_terminal=w["L_terminal"], k_t=w["k_t"],
                      pole_pairs=EC45_FLAT_POLE_PAIRS, J_rotor=EC45_FLAT_J_ROTOR, I_rated=w["I_n"],
                      I_peak=PEAK_TO_RATED * w["I_n"], U_bus=w["U_n"], gear_ratio=gear_ratio, **EC45_FLAT_THERMAL,
                      source=f"{EC45_FLAT_SOURCE}, {winding} V winding")


# ------------------------------------------------------------------------------------------- the sizing rule
#: the joint's effort limit is PEAK_TO_RATED times its continuous torque (a common servo peak-to-continuous ratio)
PEAK_TO_RATED = 3.0
#: the drive's peak current above the current at the effort limit (headroom for ripple and overshoot)
PEAK_HEADROOM = 1.25
#: share of the modulator's linear range (U_bus / sqrt 3 with SVPWM) the winding needs at the velocity limit and
#: effort limit
VOLTAGE_SHARE = 0.85
#: the gear: a strain-wave gear of this ratio
GEAR_RATIO = 100.0
#: the default bus [V]
BUS = 48.0


def size_drive(effort: float, velocity: float, name: str = "joint", bus: float = BUS,
               gear_ratio: float = GEAR_RATIO) -> DriveSheet:
    """The drive of a joint with effort limit ``effort`` [N m] and velocity limit ``velocity`` [rad/s]
    (docs/task.md §2):

    1. gear gamma = ``gear_ratio``; motor torque at the effort limit T_pk = effort / gamma, continuous torque
       T_c = T_pk / 3 (:data:`PEAK_TO_RATED`);
    2. the frame: the EC 45 flat 70 W (48 V winding, :data:`EC45_FLAT`) scaled in stack length by
       s = T_c / T_n,ref, so that its continuous torque is T_c: k_t, R, L and J_rotor in proportion to s (flux per
       turn, wire length and inductance grow with the stack; the end turns neglected), the rated current unchanged;
    3. the winding: turns scaled by w (k_t ~ w, R and L ~ w^2, currents ~ 1/w) so that at the motor speed
       omega_m = gamma velocity and the current at the effort limit I = T_pk / k_t the dq voltage
       |u| = |(R I + (k_t / 1.5) omega_m, P omega_m L I)| (R, L per phase) is 85 % (:data:`VOLTAGE_SHARE`) of the
       SVPWM linear range U_bus / sqrt 3; every term of |u| is proportional to w, so w = 0.85 (U_bus / sqrt 3) / |u|
       at w = 1;
    4. the ratings: I_rated = T_c / k_t, I_peak = 1.25 I (:data:`PEAK_HEADROOM`), the bus ``bus`` (a standard 24 or
       48 V bus);
    5. the thermal lines (docs/thermal.md §6): the frame's (:data:`EC45_FLAT_THERMAL`) with both thermal
       resistances divided by s (the areas through which the heat leaves grow with the stack, the heat capacities
       too, so the time constants stay) and the turns left out (the copper volume is the same);
    6. the gear's lines (docs/check.md §4): its limit for repeated peak torque the effort limit, its rated torque
       that over :data:`GEAR_PEAK_TO_RATED`, rated at 2 000 r/min input for L10 = 10 000 h.

    Raises ConfigError for a limit that is missing, not finite or not > 0."""
    for what, v in (("effort", effort), ("velocity", velocity)):
        if v is None or not (math.isfinite(v) and v > 0):
            raise ConfigError(f"joint {name!r}: URDF {what} limit = {v!r}; sizing its drive needs a finite limit > 0 "
                              "(give the joint's parameters explicitly)")
    if bus not in STANDARD_BUSES:
        raise ConfigError(f"bus = {bus!r} V: allowed the standard buses {list(STANDARD_BUSES)} V")
    if not (math.isfinite(gear_ratio) and gear_ratio > 0):
        raise ConfigError(f"gear_ratio = {gear_ratio!r}: must be a finite number > 0")
    ref = EC45_FLAT[48]
    T_pk = effort / gear_ratio
    T_c = T_pk / PEAK_TO_RATED
    s = T_c / ref["T_n"]
    # the scaled frame at the reference winding (w = 1); R and L per phase (half the terminal values)
    k1, R1, L1 = s * ref["k_t"], 0.5 * s * ref["R_terminal"], 0.5 * s * ref["L_terminal"]
    I1 = T_pk / k1
    w_m = gear_ratio * velocity
    u1 = math.hypot(R1 * I1 + (k1 / 1.5) * w_m, EC45_FLAT_POLE_PAIRS * w_m * L1 * I1)
    w = VOLTAGE_SHARE * (bus / math.sqrt(3.0)) / u1
    k_t = w * k1
    I_eff = T_pk / k_t
    th = EC45_FLAT_THERMAL
    return DriveSheet(R_terminal=2.0 * w * w * R1, L_terminal=2.0 * w * w * L1, k_t=k_t,
                      pole_pairs=EC45_FLAT_POLE_PAIRS, J_rotor=s * EC45_FLAT_J_ROTOR, I_rated=T_c / k_t,
                      I_peak=PEAK_HEADROOM * I_eff, U_bus=bus, gear_ratio=gear_ratio,
                      R_th1=th["R_th1"] / s, R_th2=th["R_th2"] / s, tau_w=th["tau_w"], tau_m=th["tau_m"],
                      T_max=th["T_max"], gear_torque=effort / GEAR_PEAK_TO_RATED, gear_speed=GEAR_RATED_SPEED,
                      gear_life=GEAR_RATED_LIFE, gear_peak=effort,
                      source=f"sizing rule (docs/task.md §2): {EC45_FLAT_SOURCE}, 48 V winding, stack x {s:.3g}, "
                             f"turns x {w:.3g}; gear: {GEAR_SOURCE}")


#: the other joint data of the sizing rule (docs/task.md §2): stiffness and losses from the URDF limits
def joint_mechanics(effort: float, velocity: float) -> Dict[str, float]:
    """Stiffness k = effort / 0.01 rad (1 % of a radian of wind-up at the effort limit: strain-wave gear and torque
    sensor), no joint damping, motor-side and link viscous losses k_omega = k_v = 0.01 effort / velocity, Coulomb
    link friction k_c = 0.005 effort."""
    loss = 0.01 * effort / velocity
    return dict(k=effort / 0.01, k_omega=loss, k_v=loss, k_c=0.005 * effort)


#: the inverter of a sized drive: a 20 kHz carrier with two duty loads per period, MOSFET devices of a 48 V bridge
#: (assumption: threshold 0, 10 mOhm on-state, 5 uJ per transition at 48 V and 10 A), the over-current trip
SIZED_INVERTER = dict(f_pwm=20000.0, updates=2, V0=0.0, r_on=0.01, E_sw=5e-6, U_ref=48.0, I_ref=10.0,
                      protection="trip")


def sized_joint(effort: Optional[float], velocity: Optional[float], name: str = "joint", bus: float = BUS,
                gear_ratio: float = GEAR_RATIO) -> dict:
    """The :class:`~flexjoint.config.plant.Joint` fields of a joint sized by :func:`size_drive` and
    :func:`joint_mechanics` (the sheet kept in ``sheet``)."""
    sheet = size_drive(effort, velocity, name, bus=bus, gear_ratio=gear_ratio)
    return dict(joint_mechanics(effort, velocity), sheet=sheet.model_dump(), inverter=dict(SIZED_INVERTER))


def sheet_table(names: List[str], sheets: List[DriveSheet]) -> str:
    """The sheets as a text table, one column per joint (a line no sheet has is left out)."""
    rows = sheets[0].rows() if sheets else []
    width = max([len(n) for n in names] + [10])
    head = f"{'':<18}" + "".join(f"{n:>{width + 2}}" for n in names)
    lines = [head]
    for i, (field, _, unit) in enumerate(rows):
        if all(math.isnan(s.rows()[i][1]) for s in sheets):
            continue
        cells = "".join(f"{s.rows()[i][1]:>{width + 2}.4g}" for s in sheets)
        lines.append(f"{field + ' [' + unit + ']':<18}{cells}")
    return "\n".join(lines)
