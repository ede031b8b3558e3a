"""Per-joint drive configurations: the three joint-torque controllers of the seed paper, the PWM drives and the
open-loop drives.

The control laws themselves live in the C core (``csrc/ctrl/``, behind one adapter file per kind in
``csrc/engine/drives/``); these models only carry and validate their parameters. Every class here is a
:class:`Drive` whose ``type`` tag names its C drive kind; the TOML union :data:`Controller` is built from them, and a
class with ``float_twin`` gets its single-precision twin class (``pd`` -> ``pd_f32``, docs/embedded.md) generated.
The sample time is not a controller field: every drive runs at the scenario's ``settings.sample_time`` (a PWM drive
at its inverter's update period). Defaults are the seed paper's gains (docs/controllers.md).
"""

from __future__ import annotations

import functools
import math
import os
import re
from pathlib import Path
from typing import Annotated, Any, ClassVar, Dict, List, Literal, Optional, Union

from pydantic import Field, PrivateAttr, create_model, model_validator

from ._base import _Strict


#: every drive configuration class, in definition order (the members of the Controller union)
DRIVES: List[type] = []


class Drive(_Strict):
    """The base of every drive configuration. A subclass with a ``type: Literal["<kind>"]`` field is a drive kind
    (registered in :data:`DRIVES`); ``c_params()`` gives the values of its C params struct (the struct the C drive
    table names for the kind, filled by ``flexjoint.core``); ``float_twin`` names its single-precision twin kind."""

    #: the name of the single-precision twin kind (a class is generated for it), or None
    float_twin: ClassVar[Optional[str]] = None
    #: the C drive kinds this class runs as (default: its ``type``); see :attr:`c_kind`
    c_kinds: ClassVar[Optional[tuple]] = None

    @property
    def c_kind(self) -> str:
        """The C drive kind (the drive table's name) this configuration runs as: its ``type``, or, for a class with
        one kind per output (``c``, ``external``), the kind of its output."""
        return self.type

    @classmethod
    def __pydantic_init_subclass__(cls, **kwargs):
        super().__pydantic_init_subclass__(**kwargs)
        f = cls.model_fields.get("type")
        if f is not None and isinstance(f.default, str):
            DRIVES[:] = [d for d in DRIVES if d.model_fields["type"].default != f.default] + [cls]

    def c_params(self) -> dict:
        """The values of the C params struct (nested dicts for nested structs; lists of rows for tables)."""
        return {}


class PD(Drive):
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
    float_twin: ClassVar[Optional[str]] = "pd_f32"
    k_p: float = Field(4.0, ge=0, description="proportional gain [A/(N m)]")
    k_d: float = Field(0.05, ge=0, description="derivative gain [A s/(N m)]")
    i_max: float = Field(60.0, gt=0, description="current limit [A]")

    def c_params(self) -> dict:
        """The values of the C params struct (``fjc_pd_params``; T_s comes from the settings)."""
        return dict(k_p=self.k_p, k_d=self.k_d, i_max=self.i_max)


class DSMC(Drive):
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
    float_twin: ClassVar[Optional[str]] = "dsmc_f32"
    c0: float = Field(20000.0, gt=0, description="error stiffness [1/s^2]")
    c1: float = Field(200.0, gt=0, description="error damping [1/s]")
    kappa: float = Field(3.84e5, gt=0, description="d-axis surface scale")

    def c_params(self) -> dict:
        """The values of the C params struct (``fjc_dsmc_params``; T_s comes from the settings)."""
        return dict(c0=self.c0, c1=self.c1, kappa=self.kappa)


class SME(Drive):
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
    float_twin: ClassVar[Optional[str]] = "sme_f32"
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


class OpenSwitch(Drive):
    """Open-loop drive: phase switch states from a table.

    ``table``: rows ``[t, s1, s2, s3]`` (t in s, ascending; s_k > 0 means +U0, otherwise -U0). Each row holds from
    its time until the next row's; the first row also holds before its time.
    """

    type: Literal["open_switch"] = "open_switch"
    table: List[List[float]] = Field(default_factory=lambda: [[0.0, 1.0, 1.0, 1.0]])

    @model_validator(mode="after")
    def _check(self):
        _check_table(self.table, 4, "table", "[t, s1, s2, s3]")
        return self

    def c_params(self) -> dict:
        """``fj_open_params``: the table, rows (t, s1, s2, s3)."""
        return dict(table=[list(r) for r in self.table])


class OpenDQ(Drive):
    """Open-loop drive: dq voltages through the averaged inverter (clipped to the switching hexagon).

    Either constant ``u_d``, ``u_q`` [V], or a piecewise-linear ``profile`` of rows ``[t, u_d, u_q]``
    (t ascending, held constant outside the table). ``profile`` wins when given.
    """

    type: Literal["open_dq"] = "open_dq"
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


class Short(Drive):
    """Zero voltage: u_d = u_q = 0, all three phases on the same rail (short-circuit braking: the back-EMF drives
    the current through R and L only). No parameters."""

    type: Literal["short"] = "short"


#: modulation names -> the constant of the C enum fjc_modulation (FJC_MOD_<NAME>)
MODULATIONS = ("sine", "svpwm", "duty")


#: the inverter's fields a PWM drive used to carry (the carrier belongs to the inverter: plant.joints[j].inverter)
_CARRIER_FIELDS = ("f_pwm", "dead_time", "updates", "averaged")


class _Modulated(Drive):
    """What the firmware of a drive on a PWM inverter adds to its law (docs/drives.md §1-2): the modulator and the
    dead-time compensation. The carrier itself (frequency, duty loads per period, dead time, exact or averaged
    model) is the inverter's: ``plant.joints[j].inverter``.

    ==============  ====  =======  ============  =============================================================
    field           unit  default  allowed       meaning
    ==============  ====  =======  ============  =============================================================
    ``modulation``  -     svpwm    sine, svpwm   sine-triangle or min-max zero-sequence injection
    ``dt_comp``     -     false                  dead-time compensation of the duties (sign(i_k) t_d f_pwm)
    ==============  ====  =======  ============  =============================================================
    """

    modulation: Literal["sine", "svpwm"] = "svpwm"
    dt_comp: bool = False

    @model_validator(mode="before")
    @classmethod
    def _carrier_moved(cls, data):
        if isinstance(data, dict):
            moved = [k for k in _CARRIER_FIELDS if k in data]
            if moved:
                hint = ", ".join(f"{k} = {data[k]!r}" for k in moved)
                raise ValueError(
                    f"{hint}: the PWM carrier is the inverter's, not the drive's; set it in plant.joints[j].inverter "
                    "(f_pwm, updates, dead_time; averaged = true is kind = 'pwm_averaged', docs/drives.md)")
        return data


class OpenPWM(_Modulated):
    """Open-loop PWM drive: a constant dq voltage (u_d, u_q) [V], modulated at the measured rotor angle of each
    update instant, or constant leg duties ``duty = [d_a, d_b, d_c]`` in [0, 1] (then u_d, u_q are unused)."""

    type: Literal["open_pwm"] = "open_pwm"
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
        """``fj_open_pwm_params``."""
        da, db, dc = self.duty if self.duty is not None else (0.5, 0.5, 0.5)
        mod = "duty" if self.duty is not None else self.modulation
        return dict(u_d=self.u_d, u_q=self.u_q, duty_a=da, duty_b=db, duty_c=dc, modulation=MODULATIONS.index(mod),
                    dt_comp=int(self.dt_comp))


class FOC(_Modulated):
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
    ``torque_ff``   -      false    true with outer = pd          add tau_d / (gamma k_t) to the PD law's i_q*
                                                                  (the sum clipped to +-pd.i_max): the torque
                                                                  feed-forward that holds a torque without error
    ==============  =====  =======  ============================  ============================================

    The drive starts with its current loops' integrators at R i (the measured currents at rest): a joint started
    in equilibrium stays there.
    """

    type: Literal["foc"] = "foc"
    outer: Literal["pd", "sme", "ff"] = "pd"
    bandwidth: float = Field(2000.0 * math.pi, gt=0, description="current-loop bandwidth [rad/s]")
    u_lim: Optional[float] = Field(None, gt=0)
    R: Optional[float] = Field(None, ge=0)
    L: Optional[float] = Field(None, gt=0)
    lambda0: Optional[float] = Field(None, ge=0)
    pd: PD = Field(default_factory=PD)
    sme: SME = Field(default_factory=SME)
    torque_ff: bool = Field(False, description="torque feed-forward tau_d / (gamma k_t) added to the PD law's i_q*")

    @model_validator(mode="after")
    def _ff(self):
        if self.torque_ff and self.outer != "pd":
            raise ValueError(f"torque_ff = true with outer = {self.outer!r}: allowed with outer = 'pd' only (the SME "
                             "law has its own feed-forward, 'ff' is the feed-forward alone)")
        return self

    def c_params(self) -> dict:
        """``fj_foc_drive_params`` without the plant data (R, L, lambda0 and the SME's model: the core's resolver,
        ``flexjoint.core.build.foc_params``)."""
        return dict(outer=("pd", "sme", "ff").index(self.outer), modulation=MODULATIONS.index(self.modulation),
                    dt_comp=int(self.dt_comp), torque_ff=int(self.torque_ff), pd=self.pd.c_params(),
                    foc=dict(R=self.R, L=self.L, lambda0=self.lambda0, bandwidth=self.bandwidth,
                             u_lim=self.u_lim or 0.0))


class Ideal(Drive):
    """Ideal joint-torque tracking: the joint torque is tau_d exactly (docs/task.md §5). Not a drive one can build:
    the rigid-limit reference against which the task layer is checked. The joint becomes an ideal torque source
    (its motor side moves with the link at theta = q + tau_d / k; motor and electrics take no part: zero currents,
    no motor losses; the energy balance of docs/model.md does not hold for it). No parameters."""

    type: Literal["ideal"] = "ideal"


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


#: the output kinds of a user controller (fjc_user_output of csrc/ctrl/fjc_user.h) and of an external drive, by name
USER_OUTPUTS = {"FJC_USER_SWITCH": "switch", "FJC_USER_DQ": "dq", "FJC_USER_DUTY": "duty"}
_DECLARATION = re.compile(r"^[ \t]*FJC_USER_CONTROLLER[ \t]*\([ \t]*([A-Za-z_]\w*)[ \t]*,[ \t]*(\w+)[ \t]*\)", re.M)


def user_declaration(code: str, label: str = "the controller") -> tuple:
    """The name and output kind (``"switch"``, ``"dq"``, ``"duty"``) a user controller's C text declares with its
    line ``FJC_USER_CONTROLLER(name, output);`` (csrc/ctrl/fjc_user.h); ValueError naming what is wrong."""
    text = re.sub(r"/\*.*?\*/", lambda m: "\n" * m.group(0).count("\n"), code, flags=re.S)
    text = re.sub(r"//[^\n]*", "", text)
    found = _DECLARATION.findall(text)
    if not found:
        raise ValueError(f"{label}: no line FJC_USER_CONTROLLER(name, output); found: a controller file declares "
                         "its name and output kind with it after its definitions, e.g. FJC_USER_CONTROLLER(pi, "
                         "FJC_USER_DQ); (csrc/ctrl/fjc_user.h, docs/your-controller.md)")
    if len(found) > 1:
        raise ValueError(f"{label}: {len(found)} FJC_USER_CONTROLLER lines ({', '.join(n for n, _ in found)}); a "
                         "file holds one controller")
    name, out = found[0]
    if out not in USER_OUTPUTS:
        raise ValueError(f"{label}: FJC_USER_CONTROLLER({name}, {out}): unknown output kind {out!r}; allowed: "
                         f"{', '.join(USER_OUTPUTS)}")
    return name, USER_OUTPUTS[out]


@functools.lru_cache(maxsize=256)
def _read_source(path: str, mtime_ns: int, size: int) -> str:
    with open(path, encoding="utf-8") as f:
        return f.read()


def read_source(path: str | os.PathLike) -> str:
    """The text of the C file ``path`` (cached by path, modification time and size); ValueError if it cannot be
    read."""
    p = Path(path)
    try:
        st = p.stat()
    except FileNotFoundError:
        raise ValueError(f"source = {str(path)!r}: no such file") from None
    except OSError as e:
        raise ValueError(f"source = {str(path)!r}: cannot read it ({e.strerror or e})") from None
    if not p.is_file():
        raise ValueError(f"source = {str(path)!r}: not a file; give the controller's C file")
    try:
        return _read_source(str(p), st.st_mtime_ns, st.st_size)
    except UnicodeDecodeError as e:
        raise ValueError(f"source = {str(path)!r}: not a UTF-8 text file ({e.reason} at byte {e.start})") from None
    except OSError as e:
        raise ValueError(f"source = {str(path)!r}: cannot read it ({e.strerror or e})") from None


def resolve_sources(data, base_dir) -> object:
    """``data`` (a scenario, sweep spec or controller table as plain data) with the relative ``source`` path of
    every C controller table (``type = "c"``) made absolute against ``base_dir``: a scenario file's paths are
    relative to its own folder. Other values are returned as they are."""
    if isinstance(data, dict):
        out = {k: resolve_sources(v, base_dir) for k, v in data.items()}
        src = out.get("source")
        if out.get("type") == "c" and isinstance(src, str) and src and not Path(src).is_absolute():
            out["source"] = str(Path(base_dir) / src)
        return out
    if isinstance(data, list):
        return [resolve_sources(v, base_dir) for v in data]
    return data


def _param_value(v, where: str):
    """A parameter value: a finite number, or a (nested) list of them; ValueError otherwise."""
    if isinstance(v, (list, tuple)):
        if not v:
            raise ValueError(f"{where} = []: an array parameter needs its values")
        return [_param_value(x, f"{where}[{i}]") for i, x in enumerate(v)]
    if isinstance(v, bool) or not isinstance(v, (int, float)):
        raise ValueError(f"{where} = {v!r}: must be a number (or a list of numbers for an array field)")
    if not math.isfinite(v):
        raise ValueError(f"{where} = {v!r}: NaN and Inf are not allowed; allowed: a finite number")
    return float(v)


class CController(Drive):
    """A controller of your own, in C (docs/your-controller.md): one C99 file written to the interface of
    ``csrc/ctrl/fjc_user.h``, compiled at run time with the machine's C compiler (cached by content) and run as this
    joint's drive, at full speed in the switched simulation.

    ==============  ====  =========  ================  ======================================================
    field           unit  default    allowed           meaning
    ==============  ====  =========  ================  ======================================================
    ``source``      -     -          a C file          the controller's file; in a TOML file relative to the
                                                       file's folder, from Python relative to the working folder
    ``code``        -     the file's                   its text; read from ``source`` when the scenario is
                          text                         built, and carried with the scenario from then on (a
                                                       saved scenario, a result's attributes, a sweep's
                                                       workers); given alone, the controller needs no file
    ``params``      -     -          every field       the values of its params struct, by field name (a list
                                                       for an array field); every field, no other
    ``period``      s     every      a whole multiple  it steps at every period and its output is held in
                          update     of the update     between (the update period is the sample time, or a
                                     period            PWM inverter's 1/(updates f_pwm))
    ``precision``   -     double     double, float     float: its float build (-DFJC_SINGLE_PRECISION), the
                                                       code an MCU with a single-precision FPU runs
    ==============  ====  =========  ================  ======================================================

    The output kind (switch states, dq voltages or leg duties) is the one its ``FJC_USER_CONTROLLER`` line
    declares; a duty controller needs a PWM inverter (``plant.joints[j].inverter``).
    """

    type: Literal["c"] = "c"
    #: the C drive kinds a controller of this class runs as: one per output kind
    c_kinds: ClassVar[tuple] = ("c_switch", "c_dq", "c_duty")
    source: Optional[str] = Field(None, description="the controller's C file (relative to the scenario file)")
    code: Optional[str] = Field(None, description="the controller's C text (default: read from source)")
    params: Dict[str, Any] = Field(default_factory=dict, description="values of its params struct, by field")
    period: Optional[float] = Field(None, gt=0, description="its period [s] (default: every update of its drive)")
    precision: Literal["double", "float"] = Field("double", description="double, or its float build")
    _name: str = PrivateAttr("")
    _output: str = PrivateAttr("")

    @model_validator(mode="after")
    def _read(self):
        if self.code is None:
            if not self.source:
                raise ValueError("give source (the controller's C file) or code (its text)")
            src = Path(self.source)
            if not src.is_absolute():
                src = Path.cwd() / src
            text = read_source(src)
            object.__setattr__(self, "source", str(src))
            object.__setattr__(self, "code", text)
        self._name, self._output = user_declaration(self.code, self.label)
        object.__setattr__(self, "params", {str(k): _param_value(v, f"params.{k}") for k, v in self.params.items()})
        return self

    @property
    def label(self) -> str:
        """How messages name the controller's file: its source path, or ``<code>``."""
        return self.source or "<code>"

    @property
    def name(self) -> str:
        """The controller's name (its ``FJC_USER_CONTROLLER`` line)."""
        return self._name

    @property
    def output(self) -> str:
        """Its output kind: ``"switch"``, ``"dq"`` or ``"duty"``."""
        return self._output

    @property
    def c_kind(self) -> str:
        return f"c_{self._output}"


class External(Drive):
    """A drive whose command the caller sets between steps: the joint of a Python controller
    (:class:`flexjoint.PyController` given to :class:`flexjoint.Simulator`, docs/your-controller.md §6). The
    Simulator puts one in the scenario for every joint it runs a Python controller on; ``simulate`` refuses it (it
    has no controller to call).

    ==========  ====  ======  ===================  ============================================
    field       unit  default allowed              meaning
    ==========  ====  ======  ===================  ============================================
    ``output``  -     dq      switch, dq, duty     what the controller commands
    ``period``  s     every   a whole multiple of  how often the controller is called
                      update  the update period
    ``name``    -     python                       the controller's name (in messages, results)
    ==========  ====  ======  ===================  ============================================
    """

    type: Literal["external"] = "external"
    c_kinds: ClassVar[tuple] = ("external_switch", "external_dq", "external_duty")
    output: Literal["switch", "dq", "duty"] = Field("dq", description="the command's kind")
    period: Optional[float] = Field(None, gt=0, description="the controller's period [s] (default: every update)")
    name: str = Field("python", description="the controller's name")

    @property
    def c_kind(self) -> str:
        return f"external_{self.output}"


# ---- every drive class defined above this line joins the Controller union below (docs/developing.md) ----


def _float_twin(cls) -> type:
    """The single-precision twin of drive class ``cls``: the same fields, ``type`` = its ``float_twin``."""
    tag = cls.float_twin
    twin = create_model(f"{cls.__name__}F32", __base__=cls, __module__=__name__,
                        type=(Literal[tag], tag))  # type: ignore[valid-type]
    twin.float_twin = None
    twin.__doc__ = (f":class:`{cls.__name__}` computed in single precision: the float build of the same C source (the "
                    "code an MCU with a single-precision FPU runs; docs/embedded.md). Same fields; parameters and "
                    "measurements are rounded to float, the outputs widened back.")
    return twin


for _cls in [c for c in DRIVES if c.float_twin]:
    globals()[f"{_cls.__name__}F32"] = _float_twin(_cls)

#: the single-precision kind of each drive kind that has one, and back
F32_OF: Dict[str, str] = {c.model_fields["type"].default: c.float_twin for c in DRIVES if c.float_twin}
DOUBLE_OF: Dict[str, str] = {v: k for k, v in F32_OF.items()}

#: the TOML union of every drive kind, chosen by its ``type`` tag
Controller = Annotated[Union[tuple(DRIVES)], Field(discriminator="type")]  # type: ignore[valid-type]
