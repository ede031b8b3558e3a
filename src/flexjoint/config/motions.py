"""Joint motions q_d(t) for the outer loop (docs/task.md §1): minimum-jerk segments through points, or a table of
q(t) read from a CSV or NPZ file. A motion is configuration: it is sampled here, in Python, into the table of
(q_d, q_dot_d, q_ddot_d) rows that the C outer loop interpolates (csrc/task/fj_task.h); the control law that follows
it is in C.

Every motion gives q, q_dot and q_ddot that are consistent (the derivatives of one C2 function of time):

* :class:`MinJerk`: one quintic polynomial per segment between consecutive points, with the boundary positions,
  velocities and accelerations of the segment (the minimum-jerk trajectory for them). With ``via = "stop"`` the arm
  is at rest at every point; with ``via = "smooth"`` it passes the inner points with the weighted mean of the
  adjacent segments' slopes (0 where they change sign), acceleration 0.
* :class:`TableMotion`: a cubic spline through the rows (not-a-knot; a line through two rows), its first and second
  derivatives as q_dot and q_ddot.

Before its start and after its end a motion holds its first and last position at rest. :func:`check_limits` checks
a motion against a serial arm's URDF position and velocity limits; :func:`load_motion` reads a file, with errors
naming the file, the row and the column.
"""

from __future__ import annotations

import csv
import math
from pathlib import Path
from typing import Annotated, List, Literal, Optional, Sequence, Tuple, Union

import numpy as np
from pydantic import Field, ValidationInfo, model_validator

from ..errors import ConfigError
from ._base import _Strict


class MinJerk(_Strict):
    """Minimum-jerk (quintic) segments through ``points`` (docs/task.md §1).

    ===============  ====  =======  ===========  =============================================================
    field            unit  default  allowed      meaning
    ===============  ====  =======  ===========  =============================================================
    ``points``       rad   required >= 2 rows    joint angles of the start, the via points and the end (one
                                                 value per joint in each row)
    ``durations``    s     required > 0          duration of each segment (one fewer than points)
    ``via``          -     stop     stop,        at rest at every point, or through the inner points with the
                                    smooth       weighted mean slope of the adjacent segments
    ``t_start``      s     0        >= 0         the motion starts here (the first point held before)
    ``time_scale``   -     1        > 0          every duration times this (2: the same path at half the speed;
                                                 a sweep's axis for the fastest feasible motion)
    ===============  ====  =======  ===========  =============================================================
    """

    type: Literal["minjerk"] = "minjerk"
    points: List[List[float]] = Field(..., description="joint angles of each point [rad]")
    durations: List[Annotated[float, Field(gt=0)]] = Field(..., description="segment durations [s]")
    via: Literal["stop", "smooth"] = Field("stop", description="at rest at each point, or smooth through them")
    t_start: float = Field(0.0, ge=0, description="start time [s]")
    time_scale: float = Field(1.0, gt=0, description="every duration times this [-]")

    @model_validator(mode="after")
    def _shapes(self):
        if len(self.points) < 2:
            raise ValueError(f"motion.points has {len(self.points)} rows; allowed: at least 2 (start and end)")
        n = len(self.points[0])
        for i, p in enumerate(self.points):
            if len(p) != n or n == 0:
                raise ValueError(f"motion.points[{i}] has {len(p)} values; every point needs one per joint ({n})")
        if len(self.durations) != len(self.points) - 1:
            raise ValueError(f"motion.durations has {len(self.durations)} entries; allowed: one per segment, "
                             f"{len(self.points) - 1} for {len(self.points)} points")
        return self

    @property
    def n(self) -> int:
        return len(self.points[0])

    def _durations(self) -> np.ndarray:
        """The segments' durations as played (times ``time_scale``) [s]."""
        return self.time_scale * np.asarray(self.durations, float)

    @property
    def end(self) -> float:
        """The time the motion ends [s]."""
        return self.t_start + float(sum(self._durations().tolist()))

    def knots(self) -> np.ndarray:
        """The times of the points [s]."""
        return self.t_start + np.concatenate([[0.0], np.cumsum(self._durations())])

    def _velocities(self) -> np.ndarray:
        P = np.asarray(self.points, float)
        V = np.zeros_like(P)
        if self.via == "smooth" and len(P) > 2:
            T = self._durations()
            m = np.diff(P, axis=0) / T[:, None]
            for i in range(1, len(P) - 1):
                w = (m[i - 1] * T[i] + m[i] * T[i - 1]) / (T[i - 1] + T[i])
                V[i] = np.where(np.sign(m[i - 1]) * np.sign(m[i]) > 0, w, 0.0)
        return V

    def sample(self, t) -> Tuple[np.ndarray, np.ndarray, np.ndarray]:
        """q, q_dot, q_ddot at the times ``t`` [s]: arrays of shape (len(t), n)."""
        t = np.atleast_1d(np.asarray(t, float))
        P = np.asarray(self.points, float)
        V = self._velocities()
        tk = self.knots()
        q, qd, qdd = np.empty((len(t), self.n)), np.zeros((len(t), self.n)), np.zeros((len(t), self.n))
        i = np.clip(np.searchsorted(tk, t, side="right") - 1, 0, len(P) - 2)
        for seg in np.unique(i):
            sel = i == seg
            h = tk[seg + 1] - tk[seg]
            s = np.clip((t[sel] - tk[seg]) / h, 0.0, 1.0)[:, None]
            inside = ((t[sel] >= tk[0]) & (t[sel] <= tk[-1]))[:, None]
            c = _quintic(P[seg], h * V[seg], P[seg + 1], h * V[seg + 1])
            q[sel] = c[0] + s * (c[1] + s * (c[2] + s * (c[3] + s * (c[4] + s * c[5]))))
            qd[sel] = inside * (c[1] + s * (2 * c[2] + s * (3 * c[3] + s * (4 * c[4] + s * 5 * c[5])))) / h
            qdd[sel] = inside * (2 * c[2] + s * (6 * c[3] + s * (12 * c[4] + s * 20 * c[5]))) / h ** 2
        return q, qd, qdd


def _quintic(p0, v0, p1, v1):
    """Coefficients c0..c5 in s in [0, 1] of the quintic with p, h*v at both ends and zero accelerations (the
    minimum-jerk polynomial for those boundary conditions)."""
    dp = p1 - p0
    return (p0, v0, np.zeros_like(p0), 10 * dp - 6 * v0 - 4 * v1, -15 * dp + 8 * v0 + 7 * v1, 6 * dp - 3 * v0 - 3 * v1)


class TableMotion(_Strict):
    """A motion given as q(t) at times ``t`` (docs/task.md §1): from a CSV file with a ``t`` column and one column
    per joint, or an NPZ file with arrays ``t`` and ``q`` (``file``, relative to the scenario file's folder; the
    rows are read into ``t`` and ``q``), or given inline. Times strictly increasing, values finite, at least two
    rows. Interpolated by a cubic spline (not-a-knot; a line through two rows): q_dot and q_ddot are its
    derivatives.

    ===========  ====  ========  ============================================================================
    field        unit  default   meaning
    ===========  ====  ========  ============================================================================
    ``file``     -     none      the CSV or NPZ file the rows were read from
    ``t``        s     required  the times of the rows
    ``q``        rad   required  one row of joint angles per time
    ``columns``  -     none      the joint names of the file's columns (matched to the arm's joints)
    ``time_scale`` -   1         every time after the first times this (> 0; 2: the same path at half the
                                 speed)
    ===========  ====  ========  ============================================================================
    """

    type: Literal["table"] = "table"
    file: Optional[str] = Field(None, description="the CSV or NPZ file the rows come from")
    t: List[float] = Field(..., description="times of the rows [s]")
    q: List[List[float]] = Field(..., description="joint angles, one row per time [rad]")
    columns: Optional[List[str]] = Field(None, description="joint names of the columns")
    time_scale: float = Field(1.0, gt=0, description="every time after the first times this [-]")

    @model_validator(mode="before")
    @classmethod
    def _read(cls, data, info: ValidationInfo):
        if isinstance(data, dict) and data.get("file") is not None and "t" not in data and "q" not in data:
            base = (info.context or {}).get("base_dir")
            p = Path(str(data["file"])).expanduser()
            if not p.is_absolute() and base is not None:
                p = Path(base) / p
            t, q, cols = read_motion_file(p, field="motion.file")
            data = dict(data, t=t.tolist(), q=q.tolist(), columns=cols)
        return data

    @model_validator(mode="after")
    def _check(self):
        check_rows(np.asarray(self.t, float), self.q, where="motion")
        return self

    @property
    def n(self) -> int:
        return len(self.q[0])

    @property
    def t_start(self) -> float:
        return float(self.t[0])

    @property
    def end(self) -> float:
        return float(self.knots()[-1])

    def knots(self) -> np.ndarray:
        """The rows' times as played (``time_scale`` about the first) [s]."""
        T = np.asarray(self.t, float)
        return T[0] + self.time_scale * (T - T[0])

    def sample(self, t) -> Tuple[np.ndarray, np.ndarray, np.ndarray]:
        """q, q_dot, q_ddot at the times ``t`` [s]: arrays of shape (len(t), n)."""
        from scipy.interpolate import CubicSpline

        t = np.atleast_1d(np.asarray(t, float))
        s = self.time_scale
        T, Q = np.asarray(self.t, float), np.asarray(self.q, float)
        sp = CubicSpline(T, Q, axis=0, bc_type="not-a-knot")
        u = T[0] + (t - T[0]) / s if s != 1.0 else t  # the time of the table played at this one
        tc = np.clip(u, T[0], T[-1])
        inside = ((u >= T[0]) & (u <= T[-1]))[:, None]
        return sp(tc), inside * sp(tc, 1) / s, inside * sp(tc, 2) / (s * s)


#: a motion, chosen by its ``type``
Motion = Annotated[Union[MinJerk, TableMotion], Field(discriminator="type")]


def check_rows(t: np.ndarray, q, where: str = "motion") -> None:
    """Times strictly increasing, at least two rows, every row one value per joint, everything finite; ConfigError
    naming the row otherwise (rows counted from 0)."""
    if len(t) < 2:
        raise ConfigError(f"{where}: {len(t)} rows; allowed: at least 2 (times with joint angles)")
    if len(q) != len(t):
        raise ConfigError(f"{where}: {len(t)} times and {len(q)} rows of joint angles; give one row per time")
    n = len(q[0]) if len(q) else 0
    for i, row in enumerate(q):
        if len(row) != n or n == 0:
            raise ConfigError(f"{where}: row {i} has {len(row)} joint angles; every row needs {n} (one per joint)")
    Q = np.asarray(q, float)
    for i in range(len(t)):
        if not math.isfinite(t[i]):
            raise ConfigError(f"{where}: row {i}: t = {t[i]!r}; allowed: finite times [s]")
        bad = np.flatnonzero(~np.isfinite(Q[i]))
        if bad.size:
            raise ConfigError(f"{where}: row {i} (t = {t[i]:g} s), joint {bad[0] + 1}: q = {Q[i, bad[0]]!r}; "
                              "allowed: finite angles [rad]")
        if i and not t[i] > t[i - 1]:
            raise ConfigError(f"{where}: row {i}: t = {t[i]:g} s is not after row {i - 1}'s t = {t[i - 1]:g} s; "
                              "allowed: strictly increasing times (sorted, no repeats)")


def read_motion_file(path, field: str = "motion") -> Tuple[np.ndarray, np.ndarray, Optional[List[str]]]:
    """(t, q, column names) of a motion file: CSV with a header row, a ``t`` column [s] and one column per joint
    [rad]; or NPZ with arrays ``t`` (N) and ``q`` (N x n) and optionally ``joints`` (the column names)."""
    p = Path(path)
    where = f"{field} {str(p)!r}"
    if not p.is_file():
        raise ConfigError(f"{where}: no such file; give a CSV (t column and one column per joint) or an NPZ file")
    if p.suffix.lower() == ".npz":
        with np.load(p, allow_pickle=False) as z:
            if "t" not in z or "q" not in z:
                raise ConfigError(f"{where}: arrays {sorted(z.files)}; an NPZ motion needs 't' (N) and 'q' (N x n)")
            t, q = np.asarray(z["t"], float).reshape(-1), np.asarray(z["q"], float)
            cols = [str(c) for c in z["joints"]] if "joints" in z else None
        if q.ndim == 1:
            q = q[:, None]
        check_rows(t, q.tolist(), where)
        return t, q, cols
    try:
        with open(p, newline="") as f:
            rows = [r for r in csv.reader(f) if r and any(c.strip() for c in r)]
    except (OSError, UnicodeDecodeError) as e:
        raise ConfigError(f"{where}: cannot be read ({e})") from None
    if not rows:
        raise ConfigError(f"{where}: empty; a motion CSV has a header row (t, then one column per joint) and rows")
    head = [c.strip() for c in rows[0]]
    if "t" not in head:
        raise ConfigError(f"{where}: the header {head} has no 't' column; allowed: a header row with 't' [s] and one "
                          "column per joint [rad]")
    it = head.index("t")
    cols = [c for k, c in enumerate(head) if k != it]
    if not cols:
        raise ConfigError(f"{where}: no joint columns besides 't'")
    t, q = [], []
    for i, r in enumerate(rows[1:]):
        if len(r) != len(head):
            raise ConfigError(f"{where}: row {i} (line {i + 2}) has {len(r)} values; the header has {len(head)}")
        vals = []
        for k, c in enumerate(r):
            try:
                v = float(c)
            except ValueError:
                raise ConfigError(f"{where}: row {i} (line {i + 2}), column {head[k]!r}: {c!r} is not a number") \
                    from None
            if not math.isfinite(v):
                raise ConfigError(f"{where}: row {i} (line {i + 2}), column {head[k]!r}: {c.strip()!r}; allowed: "
                                  "finite numbers (no NaN or Inf)")
            vals.append(v)
        t.append(vals[it])
        q.append([v for k, v in enumerate(vals) if k != it])
    t_arr = np.asarray(t, float)
    check_rows(t_arr, q, where)
    return t_arr, np.asarray(q, float), cols


def load_motion(path, joint_names: Optional[Sequence[str]] = None) -> TableMotion:
    """The motion of a CSV or NPZ file (:func:`read_motion_file`), its columns put in the order of ``joint_names``
    when they name them."""
    t, q, cols = read_motion_file(path)
    m = TableMotion(file=str(path), t=t.tolist(), q=q.tolist(), columns=cols)
    return order_columns(m, joint_names) if joint_names is not None else m


def order_columns(m: TableMotion, joint_names: Sequence[str]) -> TableMotion:
    """``m`` with its columns in the order of ``joint_names`` when its columns are named by them (any order); a
    motion whose columns are named otherwise (q1, q2, ...) is taken in column order."""
    names = list(joint_names)
    if m.n != len(names):
        raise ConfigError(f"motion: {m.n} joint columns ({m.columns or 'unnamed'}); the arm has {len(names)} joints "
                          f"{names}")
    if m.columns and set(m.columns) == set(names) and m.columns != names:
        idx = [m.columns.index(nm) for nm in names]
        q = np.asarray(m.q, float)[:, idx]
        return m.model_copy(update=dict(q=q.tolist(), columns=names))
    if m.columns and set(m.columns) & set(names) and set(m.columns) != set(names):
        raise ConfigError(f"motion: columns {m.columns} name some of the arm's joints but not all of {names}; name "
                          "every joint, or none (then the columns are taken in order)")
    return m


def check_limits(motion, names: Sequence[str], lower, upper, velocity, dt: float = 1e-3) -> None:
    """The motion within the joints' position limits [``lower``, ``upper``] [rad] and velocity limits [rad/s]
    (None: no limit), sampled every ``dt`` and at its knots; ConfigError naming the joint, the time, the value and
    the limit otherwise."""
    t0, t1 = float(motion.t_start), float(motion.end)
    t = np.unique(np.concatenate([np.arange(t0, t1, dt), motion.knots(), [t1]]))
    q, qd, _ = motion.sample(t)
    tol = 1e-9
    for j, name in enumerate(names):
        lo, hi, vmax = lower[j], upper[j], velocity[j]
        if lo is not None and np.min(q[:, j]) < lo - tol:
            k = int(np.argmin(q[:, j]))
            raise ConfigError(f"motion: joint {j + 1} ({name!r}) reaches q = {q[k, j]:.6g} rad at t = {t[k]:.6g} s, "
                              f"below its lower limit {lo:.6g} rad (URDF limits [{lo:.6g}, {hi:.6g}] rad)")
        if hi is not None and np.max(q[:, j]) > hi + tol:
            k = int(np.argmax(q[:, j]))
            raise ConfigError(f"motion: joint {j + 1} ({name!r}) reaches q = {q[k, j]:.6g} rad at t = {t[k]:.6g} s, "
                              f"above its upper limit {hi:.6g} rad (URDF limits [{lo:.6g}, {hi:.6g}] rad)")
        if vmax is not None and np.max(np.abs(qd[:, j])) > vmax * (1 + tol):
            k = int(np.argmax(np.abs(qd[:, j])))
            raise ConfigError(f"motion: joint {j + 1} ({name!r}) reaches |q_dot| = {abs(qd[k, j]):.6g} rad/s at "
                              f"t = {t[k]:.6g} s, above its velocity limit {vmax:.6g} rad/s (URDF)")


def motion_table(motion, n: int, dt: float, end: Optional[float] = None) -> Tuple[np.ndarray, float]:
    """The rows (q_d, q_dot_d, q_ddot_d) of ``motion`` at 0, dt, 2 dt, ... up to its end (at least to ``end``):
    an array (rows, 3 n) for the C outer loop, and its t0 (0)."""
    t_end = max(float(motion.end), float(end or 0.0))
    rows = int(math.ceil(t_end / dt - 1e-9)) + 1
    t = np.arange(rows) * dt
    q, qd, qdd = motion.sample(t)
    return np.ascontiguousarray(np.concatenate([q, qd, qdd], axis=1)), 0.0


def hold_table(q0: Sequence[float]) -> np.ndarray:
    """A motion that holds ``q0``: one row (q0, 0, 0)."""
    q0 = np.asarray(q0, float)
    return np.ascontiguousarray(np.concatenate([q0, np.zeros_like(q0), np.zeros_like(q0)])[None, :])


def default_pose(lower, upper) -> List[float]:
    """A pose inside every joint's limits: 0 where 0 is inside them (or there are none: None or +-inf), else the
    middle, else 0.5 rad inside the one limit there is."""
    out = []
    for lo, hi in zip(lower, upper):
        lo = lo if lo is not None and math.isfinite(lo) else None
        hi = hi if hi is not None and math.isfinite(hi) else None
        if (lo is None or lo <= 0.0) and (hi is None or hi >= 0.0):
            out.append(0.0)
        elif lo is not None and hi is not None:
            out.append(0.5 * (lo + hi))
        else:
            out.append(lo + 0.5 if lo is not None else hi - 0.5)
    return out


# ---------------------------------------------------------------------------------------------- pick and place
#: home pose of each preset [rad] (Panda: its "ready" pose; UR5: upper arm up, forearm horizontal)
POSES = {"panda": [0.0, -0.785, 0.0, -2.356, 0.0, 1.571, 0.785], "ur5": [0.0, -1.571, 1.571, 0.0, 0.0, 0.0]}
#: the pick and place offsets from home, per joint in turn [rad] (a pattern repeated over the joints), the lift
#: above them, and the durations of the five segments [s] (2.5 s)
PICK = (0.30, 0.25, 0.30, 0.30, 0.30, 0.30, 0.40)
PLACE = (-0.30, 0.10, -0.30, 0.20, -0.30, -0.20, -0.40)
LIFT = 0.10
DURATIONS = (0.5, 0.3, 0.8, 0.3, 0.6)


def pick_and_place(plant, home: Sequence[float]) -> dict:
    """The arm study's motion (``flexjoint study arm``, docs/task.md §6, and the arm environment's, docs/envs.md
    §1), a ``minjerk`` table: home, above the pick, the pick, above the place, the place, home, through the inner
    points smoothly. The offsets :data:`PICK`, :data:`PLACE` (and :data:`LIFT` on the second and fourth joints, away
    from the surface) are clipped to stay 0.05 rad inside the joint limits; checked against the URDF's limits when
    the scenario is built."""
    arm = plant.arm
    n = plant.n
    h = np.asarray(home, float)

    def inside(q):
        out = q.copy()
        for j in range(n):
            lo, hi = arm.lower[j], arm.upper[j]
            if lo is not None:
                out[j] = max(out[j], lo + 0.05)
            if hi is not None:
                out[j] = min(out[j], hi - 0.05)
        return out

    pat = lambda v: np.array([v[j % len(v)] for j in range(n)])  # noqa: E731
    lift = np.zeros(n)
    lift[1 % n] = -LIFT
    if n > 3:
        lift[3] = -LIFT
    pick, place = inside(h + pat(PICK)), inside(h + pat(PLACE))
    pts = [h, inside(pick + lift), pick, inside(place + lift), place, h]
    pts = [inside(p) for p in pts]
    return dict(type="minjerk", points=[p.tolist() for p in pts], durations=list(DURATIONS), via="smooth")
