"""The study report (``report.md`` and a self-contained ``report.html``), generated from the metrics table alone.

Nothing in the report is typed in: every verdict on the seed paper's six claims (docs/study.md, "Verdict rules",
claims 1-6) is computed by :func:`claims` from the metrics with the explicit rules below, and the overall
summary and the physical-limit section are generated from the same numbers. The rules and their thresholds are
documented in ``docs/study.md``; they are module constants so that a reader can see (and change) them in one place.

A failed run (diverged) counts as an infinite error in the rules and as a missing value for the shape metrics,
so a claim that needs it to track "differs" and a claim that it is unusable "agrees".
"""

from __future__ import annotations

import base64
import html
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Dict, List, Mapping, Optional, Sequence

import numpy as np

import pandas as pd

from .._atomic import atomic_write_text
from ..config import presets

# ---------------------------------------------------------------------------------------------- verdict rules
#: "tracks" / "acceptable" / "alike at the figure's scale": steady RMS error <= TRACK x reference amplitude
TRACK = 0.05
#: "unusable": steady RMS error > UNUSABLE x reference amplitude on at least one joint (or the run failed)
UNUSABLE = 0.20
#: a delay is "visible" when it is at least this long [s] (1.4 degrees of a 4 Hz sine; it shifts a 100 N m
#: sine by up to 2.5 N m)
DELAY_VISIBLE = 1e-3
#: a delay "grows" when it increases by at least this much [s] (one record interval at 10 kHz)
DELAY_GROWTH = 1e-4
#: a step response rises "smoothly" when its rise_roughness is at most this (one S-shaped slope profile)
SMOOTH = 2.0
#: two step responses are "alike" / "unchanged" when their rise and settling times differ by at most this ratio
TIME_RATIO = 1.25
#: ... and their overshoots by at most this many percentage points
OVERSHOOT_POINTS = 2.0
#: "no remarkable change" of a sine response: steady RMS error changes by at most CHANGE x amplitude
CHANGE = 0.02
#: "much better": steady RMS error at k = 1000 at most MUCH_BETTER x its value at k = 10000, on both joints
MUCH_BETTER = 0.5
#: "as good as": steady RMS error at k = 1000 at most AS_GOOD x its value at k = 10000, on both joints
AS_GOOD = 1.5
#: physical limit: a drive is "at its voltage limit" when its peak back-EMF is at least this fraction of (4/3) U0
EMF_LIMIT = 0.9

#: the reference amplitude of each case [N m] (docs/study.md); c600 is case c at U0 = 600 V
AMPLITUDE = {**{c: abs(ref["amplitude"]) for c, ref in presets.CASES.items()},
             "c600": abs(presets.CASES["c"]["amplitude"])}
CONTROLLERS = tuple(presets.CONTROLLERS)
NAMES = {c: c.upper() for c in CONTROLLERS}
K_HI, K_LO = presets.PAPER_STIFFNESSES

#: the six claims of the paper (docs/study.md)
CLAIM_TEXT = {
    1: "k = 10 000, step: DSMC and SME converge fast and smoothly and look alike; PD is a little slower and not "
       "smooth during the transition.",
    2: "k = 10 000, small sine: all three perform alike.",
    3: "k = 10 000, large sine: PD is unusable; SME shows a time delay (joint 2); DSMC tracks best.",
    4: "k = 1 000, step: PD and DSMC unchanged; SME overshoots (joint 2).",
    5: "k = 1 000, small sine: all acceptable, no remarkable change.",
    6: "k = 1 000, large sine: PD becomes much better; DSMC as good as at k = 10 000; SME's delay grows somewhat.",
}

_ERROR_COLS = {"rms_error", "rms_error_steady", "max_error_steady"}


@dataclass
class Check:
    """One tested part of a claim: what was tested, whether it holds, and the numbers behind it."""

    text: str
    passed: bool
    numbers: str


@dataclass
class Claim:
    number: int
    statement: str
    checks: List[Check] = field(default_factory=list)
    notes: List[str] = field(default_factory=list)

    @property
    def verdict(self) -> str:
        """'agrees' when every check holds, else 'differs'."""
        return "agrees" if self.checks and all(c.passed for c in self.checks) else "differs"


# ---------------------------------------------------------------------------------------------- table access
class _Table:
    def __init__(self, df: pd.DataFrame):
        self.df = df
        self._rows = {}
        for _, r in df.iterrows():
            key = (r["case"], r["controller"], float(r["stiffness"]), int(r["joint"]))
            self._rows.setdefault(key, r)  # the first row of a key wins

    def row(self, case, ctrl, k, joint):
        return self._rows.get((case, ctrl, float(k), int(joint)))

    def v(self, col, case, ctrl, k, joint) -> float:
        r = self.row(case, ctrl, k, joint)
        if r is None:
            return math.nan
        if r["status"] != "ok":
            return math.inf if col in _ERROR_COLS else math.nan
        x = r[col]
        return float(x) if x is not None and not (isinstance(x, float) and math.isnan(x)) else math.nan

    def failed(self, case, ctrl, k) -> bool:
        r = self.row(case, ctrl, k, 1)
        return r is not None and r["status"] != "ok"


def _f(x, unit="", scale=1.0, digits=3) -> str:
    if x is None or (isinstance(x, float) and math.isnan(x)):
        return "n/a"
    if math.isinf(x):
        return "failed"
    y = x * scale
    s = f"{y:.{digits}g}" if abs(y) >= 1e-3 or y == 0 else f"{y:.2e}"
    return f"{s} {unit}".strip()


def _ms(x) -> str:
    return _f(x, "ms", 1e3)


def _ratio(a, b) -> float:
    if not (np.isfinite(a) and np.isfinite(b)) or min(a, b) <= 0:
        return math.nan
    return max(a, b) / min(a, b)


# ---------------------------------------------------------------------------------------------- the claims
def _claim1(T: _Table) -> Claim:
    c = Claim(1, CLAIM_TEXT[1])
    k = K_HI
    rough = {(m, j): T.v("rise_roughness", "a", m, k, j) for m in CONTROLLERS for j in (1, 2)}
    smooth = all(rough[(m, j)] <= SMOOTH for m in ("dsmc", "sme") for j in (1, 2))
    c.checks.append(Check(
        f"DSMC and SME rise smoothly (rise_roughness <= {SMOOTH:g} on both joints)", smooth,
        "; ".join(f"{NAMES[m]} j{j}: {_f(rough[(m, j)])}" for m in ("dsmc", "sme") for j in (1, 2))))
    parts, ok = [], True
    for j in (1, 2):
        for col, lab in (("rise_time", "rise"), ("settling_time", "settling")):
            a, b = T.v(col, "a", "dsmc", k, j), T.v(col, "a", "sme", k, j)
            r = _ratio(a, b)
            ok &= bool(r <= TIME_RATIO)
            parts.append(f"j{j} {lab} {_ms(a)} vs {_ms(b)}")
    c.checks.append(Check(f"DSMC and SME alike (rise and settling times within a factor {TIME_RATIO:g})", ok,
                          "; ".join(parts)))
    parts, ok = [], True
    for j in (1, 2):
        p = T.v("rise_time", "a", "pd", k, j)
        o = max(T.v("rise_time", "a", "dsmc", k, j), T.v("rise_time", "a", "sme", k, j))
        ok &= bool(p > o)
        parts.append(f"j{j}: PD {_ms(p)} vs slowest of DSMC/SME {_ms(o)}")
    c.checks.append(Check("PD slower (its 10-90 % rise time longer than DSMC's and SME's on both joints)", ok,
                          "; ".join(parts)))
    notsmooth = any(rough[("pd", j)] > SMOOTH for j in (1, 2))
    c.checks.append(Check(f"PD not smooth (rise_roughness > {SMOOTH:g} on at least one joint)", notsmooth,
                          "; ".join(f"PD j{j}: {_f(rough[('pd', j)])}" for j in (1, 2))))
    return c


def _alike_sine(T: _Table, case, k) -> Check:
    a = AMPLITUDE[case]
    rms = {(m, j): T.v("rms_error_steady", case, m, k, j) for m in CONTROLLERS for j in (1, 2)}
    dl = {(m, j): T.v("delay", case, m, k, j) for m in CONTROLLERS for j in (1, 2)}
    ok = all(rms[x] <= TRACK * a for x in rms) and all(abs(dl[x]) <= DELAY_VISIBLE for x in dl)
    spread = ""
    for j in (1, 2):
        finite = [rms[(m, j)] for m in CONTROLLERS if np.isfinite(rms[(m, j)]) and rms[(m, j)] > 0]
        if finite:
            spread += f"; j{j}: best to worst RMS differ by a factor {max(finite) / min(finite):.3g}"
    nums = "; ".join(f"{NAMES[m]} j{j}: RMS {_f(rms[(m, j)], 'N m')}, delay {_ms(dl[(m, j)])}"
                     for m in CONTROLLERS for j in (1, 2))
    return Check(f"all three track alike at the figure's scale (steady RMS error <= {TRACK:.0%} of the "
                 f"{a:g} N m amplitude and |delay| <= {DELAY_VISIBLE * 1e3:g} ms, both joints)", ok, nums + spread)


def _claim2(T: _Table) -> Claim:
    c = Claim(2, CLAIM_TEXT[2])
    c.checks.append(_alike_sine(T, "b", K_HI))
    return c


def _claim3_checks(T: _Table, case) -> List[Check]:
    k, a = K_HI, AMPLITUDE[case]
    out = []
    pr = [T.v("rms_error_steady", case, "pd", k, j) for j in (1, 2)]
    out.append(Check(f"PD unusable (steady RMS error > {UNUSABLE:.0%} of the amplitude on a joint, or failed)",
                     any(x > UNUSABLE * a for x in pr),
                     "; ".join(f"PD j{j}: {_f(x, 'N m')}" for j, x in zip((1, 2), pr))))
    d = T.v("delay", case, "sme", k, 2)
    out.append(Check(f"SME delayed on joint 2 (delay >= {DELAY_VISIBLE * 1e3:g} ms)", bool(d >= DELAY_VISIBLE),
                     f"SME j2 delay {_ms(d)} (DSMC j2 {_ms(T.v('delay', case, 'dsmc', k, 2))}, "
                     f"PD j2 {_ms(T.v('delay', case, 'pd', k, 2))})"))
    best, parts = True, []
    for j in (1, 2):
        r = {m: T.v("rms_error_steady", case, m, k, j) for m in CONTROLLERS}
        best &= all(r["dsmc"] < r[m] for m in ("pd", "sme"))
        parts.append(f"j{j}: " + ", ".join(f"{NAMES[m]} {_f(r[m], 'N m')}" for m in CONTROLLERS))
    out.append(Check("DSMC best (lowest steady RMS error on both joints)", best, "; ".join(parts)))
    dr = [T.v("rms_error_steady", case, "dsmc", k, j) for j in (1, 2)]
    out.append(Check(f"DSMC tracks (steady RMS error <= {TRACK:.0%} of the amplitude on both joints)",
                     all(x <= TRACK * a for x in dr),
                     "; ".join(f"DSMC j{j}: {_f(x, 'N m')}" for j, x in zip((1, 2), dr))))
    return out


def _claim3(T: _Table) -> Claim:
    c = Claim(3, CLAIM_TEXT[3])
    c.checks = _claim3_checks(T, "c")
    if T.row("c600", "dsmc", K_HI, 1) is not None:
        alt = _claim3_checks(T, "c600")
        res = ", ".join(f"{'holds' if x.passed else 'fails'}: {x.text.split(' (')[0]}" for x in alt)
        verdict = "agrees" if all(x.passed for x in alt) else "differs"
        c.notes.append(f"Same rules with U0 = 600 V (case c600, not the paper's setting): {verdict} ({res}). "
                       + " | ".join(x.numbers for x in alt))
    return c


def _claim4(T: _Table) -> Claim:
    c = Claim(4, CLAIM_TEXT[4])
    for m in ("pd", "dsmc"):
        ok, parts = True, []
        for j in (1, 2):
            for col, lab in (("rise_time", "rise"), ("settling_time", "settling")):
                hi, lo = T.v(col, "a", m, K_HI, j), T.v(col, "a", m, K_LO, j)
                ok &= bool(_ratio(hi, lo) <= TIME_RATIO)
                parts.append(f"j{j} {lab} {_ms(hi)} -> {_ms(lo)}")
            hi, lo = T.v("overshoot", "a", m, K_HI, j), T.v("overshoot", "a", m, K_LO, j)
            ok &= bool(abs(lo - hi) <= OVERSHOOT_POINTS)
            parts.append(f"j{j} overshoot {_f(hi, '%')} -> {_f(lo, '%')}")
        c.checks.append(Check(f"{NAMES[m]} unchanged from k = 10 000 (rise and settling times within a factor "
                              f"{TIME_RATIO:g}, overshoot within {OVERSHOOT_POINTS:g} points, both joints)", ok,
                              "; ".join(parts)))
    hi, lo = T.v("overshoot", "a", "sme", K_HI, 2), T.v("overshoot", "a", "sme", K_LO, 2)
    c.checks.append(Check(f"SME overshoots on joint 2 (overshoot at least {OVERSHOOT_POINTS:g} points above its "
                          f"k = 10 000 value)", bool(lo - hi >= OVERSHOOT_POINTS),
                          f"SME j2 overshoot {_f(hi, '%')} -> {_f(lo, '%')} (j1 "
                          f"{_f(T.v('overshoot', 'a', 'sme', K_HI, 1), '%')} -> "
                          f"{_f(T.v('overshoot', 'a', 'sme', K_LO, 1), '%')})"))
    return c


def _claim5(T: _Table) -> Claim:
    c = Claim(5, CLAIM_TEXT[5])
    a = AMPLITUDE["b"]
    rms = {(m, j): T.v("rms_error_steady", "b", m, K_LO, j) for m in CONTROLLERS for j in (1, 2)}
    c.checks.append(Check(f"all acceptable (steady RMS error <= {TRACK:.0%} of the {a:g} N m amplitude)",
                          all(v <= TRACK * a for v in rms.values()),
                          "; ".join(f"{NAMES[m]} j{j}: {_f(v, 'N m')}" for (m, j), v in rms.items())))
    ok, parts = True, []
    for m in CONTROLLERS:
        for j in (1, 2):
            hi, lo = T.v("rms_error_steady", "b", m, K_HI, j), rms[(m, j)]
            ok &= bool(abs(lo - hi) <= CHANGE * a)
            parts.append(f"{NAMES[m]} j{j} {_f(hi, 'N m')} -> {_f(lo, 'N m')}")
    c.checks.append(Check(f"no remarkable change from k = 10 000 (steady RMS error changes by <= {CHANGE:.0%} of "
                          f"the amplitude)", ok, "; ".join(parts)))
    return c


def _claim6(T: _Table) -> Claim:
    c = Claim(6, CLAIM_TEXT[6])
    for m, factor, text in (("pd", MUCH_BETTER, "PD much better"), ("dsmc", AS_GOOD, "DSMC as good as at k = 10 000")):
        hi = [T.v("rms_error_steady", "c", m, K_HI, j) for j in (1, 2)]
        lo = [T.v("rms_error_steady", "c", m, K_LO, j) for j in (1, 2)]
        ok = all(np.isfinite(b) and b <= factor * a for a, b in zip(hi, lo))
        c.checks.append(Check(f"{text} (steady RMS error at k = 1 000 <= {factor:g} x its k = 10 000 value, both "
                              f"joints)", ok,
                              "; ".join(f"j{j} {_f(a, 'N m')} -> {_f(b, 'N m')}"
                                        for j, a, b in zip((1, 2), hi, lo))))
    hi, lo = T.v("delay", "c", "sme", K_HI, 2), T.v("delay", "c", "sme", K_LO, 2)
    c.checks.append(Check(f"SME's delay grows (joint 2 delay larger by >= {DELAY_GROWTH * 1e3:g} ms)",
                          bool(lo - hi >= DELAY_GROWTH), f"SME j2 delay {_ms(hi)} -> {_ms(lo)}"))
    return c


def claims(df: pd.DataFrame) -> List[Claim]:
    """The paper's six claims, each with its checks evaluated on the metrics table ``df``."""
    T = _Table(df)
    out = [_claim1(T), _claim2(T), _claim3(T), _claim4(T), _claim5(T), _claim6(T)]
    lim = physical_limit(df)
    if lim["confirmed"]:
        for c in out:
            if c.number in (3, 6):
                c.notes.append("Joint 2 is at the drive's voltage limit in case c at U0 = 120 V (see 'A physical "
                               "limit'); its errors there say little about the control laws.")
    return out


# ---------------------------------------------------------------------------------------------- physical limit
def physical_limit(df: pd.DataFrame) -> Dict:
    """The back-EMF margin of every case-c run (120 V and 600 V), and whether the study confirms that joint 2's
    drive is voltage-limited at 120 V. Rule (``confirmed``): at k = 10 000 and U0 = 120 V joint 2's peak back-EMF
    reaches at least EMF_LIMIT x (4/3) U0 under DSMC and SME, and for every controller joint 2's steady RMS error
    at U0 = 600 V is at most half of that at 120 V (more voltage, same control law, much better tracking)."""
    T = _Table(df)
    rows = df[df["case"].isin(["c", "c600"])].copy()
    at_limit = all(T.v("emf_ratio", "c", m, K_HI, 2) >= EMF_LIMIT for m in ("dsmc", "sme"))
    have600 = T.row("c600", "dsmc", K_HI, 2) is not None
    improved = have600 and all(
        T.v("rms_error_steady", "c600", m, K_HI, 2) <= 0.5 * T.v("rms_error_steady", "c", m, K_HI, 2)
        for m in CONTROLLERS)
    return dict(rows=rows, at_limit=at_limit, improved=improved, confirmed=bool(at_limit and improved),
                have600=have600)


def _limit_text(df: pd.DataFrame) -> List[str]:
    T = _Table(df)
    lim = physical_limit(df)
    out = []
    r2 = [T.v("emf_ratio", "c", m, k, 2) for m in CONTROLLERS for k in (K_HI, K_LO)]
    r1 = [T.v("emf_ratio", "c", m, k, 1) for m in CONTROLLERS for k in (K_HI, K_LO)]
    f2 = [T.v("emf_over_fraction", "c", m, k, 2) for m in CONTROLLERS for k in (K_HI, K_LO)]
    fin = lambda xs: [x for x in xs if np.isfinite(x)]  # noqa: E731
    if fin(r2):
        out.append(
            f"In case c at U0 = 120 V (available |u_dq| = (4/3) U0 = 160 V), joint 2's peak back-EMF is "
            f"{min(fin(r2)):.0%}-{max(fin(r2)):.0%} of the available voltage (joint 1: "
            f"{min(fin(r1)):.0%}-{max(fin(r1)):.0%}); the back-EMF alone exceeds it in up to "
            f"{max(fin(f2)):.1%} of the samples (joint 2), and near the limit too little voltage is left for "
            f"R i_q + L di_q/dt to follow the current the torque loop asks for.")
    e2 = [T.v("rms_error_steady", "c", m, K_HI, 2) for m in CONTROLLERS]
    e1 = [T.v("rms_error_steady", "c", m, K_HI, 1) for m in ("dsmc", "sme")]
    if lim["have600"]:
        e600 = [T.v("rms_error_steady", "c600", m, K_HI, 2) for m in CONTROLLERS]
        r600 = [T.v("emf_ratio", "c600", m, K_HI, 2) for m in CONTROLLERS]
        out.append(
            "At k = 10 000, joint 2's steady RMS error is " + ", ".join(
                f"{NAMES[m]} {_f(x, 'N m')}" for m, x in zip(CONTROLLERS, e2))
            + f" at 120 V (joint 1 under DSMC/SME: {', '.join(_f(x, 'N m') for x in e1)}); with U0 = 600 V "
            f"(800 V available, back-EMF ratio {', '.join(_f(x) for x in r600)}) it is "
            + ", ".join(f"{NAMES[m]} {_f(x, 'N m')}" for m, x in zip(CONTROLLERS, e600)) + ".")
    if lim["confirmed"]:
        out.append(f"Verdict: joint 2's drive is voltage-limited in case c at 120 V (peak back-EMF >= "
                   f"{EMF_LIMIT:.0%} of 160 V under DSMC and SME, and every controller's joint-2 error at least "
                   f"halves at 600 V): with the corrected voltage transformation (model.md §5) the paper's case (c) "
                   f"cannot be tracked on joint 2 with its 120 V supply, whatever the controller; the comparison "
                   f"of the control laws there is meaningful only at the higher voltage.")
    else:
        out.append("Verdict: this run does not confirm a voltage limit on joint 2 by the rule of docs/study.md "
                   f"(peak back-EMF at the limit under DSMC and SME: {lim['at_limit']}; joint-2 error halved at "
                   f"600 V for every controller: {lim['improved']}).")
    return out


# ---------------------------------------------------------------------------------------------- summary
def _and(items: Sequence[str]) -> str:
    return items[0] if len(items) == 1 else ", ".join(items[:-1]) + " and " + items[-1]


def claims_sentence(cl: Sequence[Claim]) -> str:
    """The claim count in plain words: 'This simulation agrees with 5 of the paper's 6 claims; it differs on
    claim 3 (k = 10 000, large sine: ...).' ("differs on 3" read as three claims, not claim 3)."""
    ok = [c for c in cl if c.verdict == "agrees"]
    bad = [c for c in cl if c.verdict != "agrees"]
    head = f"This simulation agrees with {len(ok)} of the paper's {len(cl)} claims"
    if not bad:
        return head + "."
    if len(bad) == 1:
        c = bad[0]
        return f"{head}; it differs on claim {c.number} ({c.statement.rstrip('.')})."
    return f"{head}; it differs on claims {_and([str(c.number) for c in bad])}."


def summary(df: pd.DataFrame, cl: Sequence[Claim]) -> List[str]:
    """A few sentences generated from the numbers: claim count, where DSMC is best, SME's delays, PD's failures."""
    T = _Table(df)
    out = []
    out.append(claims_sentence(cl))
    wins, total, where = 0, 0, []
    for case in ("a", "b", "c", "c600"):
        for k in (K_HI, K_LO):
            for j in (1, 2):
                r = {m: T.v("rms_error_steady", case, m, k, j) for m in CONTROLLERS}
                if not any(np.isfinite(x) for x in r.values()):
                    continue
                total += 1
                best = min(r, key=lambda m: r[m] if not math.isnan(r[m]) else math.inf)
                wins += best == "dsmc"
                if best != "dsmc":
                    where.append(f"{case}, k = {k:g}, joint {j}: {NAMES[best]}")
    if total:
        out.append(f"DSMC has the lowest steady RMS error in {wins} of {total} (case, stiffness, joint) "
                   f"combinations" + (f"; the exceptions: {'; '.join(where)}." if where else "."))
    d = [(case, k, T.v("delay", case, "sme", k, j), j) for case in ("b", "c", "c600") for k in (K_HI, K_LO)
         for j in (1, 2)]
    d = [x for x in d if np.isfinite(x[2])]
    if d:
        big = [x for x in d if x[2] >= DELAY_VISIBLE]
        out.append(f"SME's delay behind sine references ranges over {_ms(min(x[2] for x in d))} to "
                   f"{_ms(max(x[2] for x in d))}; it is visible (>= {DELAY_VISIBLE * 1e3:g} ms) in "
                   + (", ".join(f"{c}/k={k:g}/j{j}" for c, k, _, j in big) if big else "no run") + ".")
    pd_bad = [(case, k) for case in ("a", "b", "c", "c600") for k in (K_HI, K_LO)
              if T.row(case, "pd", k, 1) is not None
              and (T.failed(case, "pd", k)
                   or max(T.v("rms_error_steady", case, "pd", k, j) for j in (1, 2)) > UNUSABLE * AMPLITUDE[case])]
    out.append("PD is unusable (error > 20 % of the amplitude, or diverged) in "
               + (", ".join(f"case {c} at k = {k:g}" for c, k in pd_bad) if pd_bad else "no run") + ".")
    failed = df[df["status"] != "ok"]["run"].unique()
    if len(failed):
        out.append(f"{len(failed)} run(s) failed: {', '.join(failed)}.")
    lim = physical_limit(df)
    if lim["confirmed"]:
        out.append("Joint 2's drive is voltage-limited in case c at the paper's 120 V (its back-EMF reaches the "
                   "available voltage); with 600 V the controllers can be compared there (see 'A physical limit').")
    return out


# ---------------------------------------------------------------------------------------------- rendering
#: columns of the report's table: (column, header, scale, digits)
TABLE = [
    ("case", "case", None, None), ("controller", "ctrl", None, None), ("stiffness", "k [N m/rad]", None, None),
    ("supply_voltage", "U0 [V]", None, None), ("joint", "joint", None, None),
    ("rms_error", "RMS e [N m]", 1, 3), ("rms_error_steady", "RMS e, t>=t_s [N m]", 1, 3),
    ("max_error_steady", "max abs e, t>=t_s [N m]", 1, 3), ("rise_time", "rise [ms]", 1e3, 3),
    ("overshoot", "overshoot [%]", 1, 3), ("settling_time", "settling 2% [ms]", 1e3, 3),
    ("rise_roughness", "roughness", 1, 3), ("delay", "delay [ms]", 1e3, 3), ("peak_iq", "peak abs i_q [A]", 1, 3),
    ("emf_ratio", "EMF ratio", 1, 3), ("emf_over_fraction", "EMF over", 1, 3),
    ("sliding_lost_fraction", "sliding lost", 1, 3), ("switching_rate", "switching [kHz]", 1e-3, 4),
    ("inverter_loss", "inverter loss [W]", 1, 3),
]


def _cell(row, col, scale, digits) -> str:
    x = row[col]
    if scale is None:
        if col in ("stiffness", "supply_voltage"):
            return f"{float(x):g}"
        return str(int(x)) if col == "joint" else str(x).upper() if col == "controller" else str(x)
    if row["status"] != "ok":
        return "failed"
    if x is None or (isinstance(x, float) and math.isnan(x)):
        return "–"
    y = float(x) * scale
    return f"{y:.{digits}g}" if abs(y) >= 1e-3 or y == 0 else f"{y:.2e}"


def _rows(df):
    order = {"a": 0, "b": 1, "c": 2}
    d = df.copy()
    d["_o"] = d["case"].map(lambda c: order.get(c, 3))
    d["_c"] = d["controller"].map(lambda c: CONTROLLERS.index(c) if c in CONTROLLERS else 9)
    return d.sort_values(["_o", "case", "stiffness", "_c", "joint"], ascending=[True, True, False, True, True])


def _md_table(df, cols) -> str:
    head = "| " + " | ".join(h for _, h, _, _ in cols) + " |"
    sep = "|" + "|".join("---" for _ in cols) + "|"
    lines = [head, sep]
    for _, r in _rows(df).iterrows():
        lines.append("| " + " | ".join(_cell(r, c, s, d) for c, _, s, d in cols) + " |")
    return "\n".join(lines)


def _html_table(df, cols) -> str:
    out = ["<table><thead><tr>" + "".join(f"<th>{html.escape(h)}</th>" for _, h, _, _ in cols) + "</tr></thead>",
           "<tbody>"]
    for _, r in _rows(df).iterrows():
        cls = ' class="failed"' if r["status"] != "ok" else ""
        out.append(f"<tr{cls}>" + "".join(f"<td>{html.escape(_cell(r, c, s, d))}</td>" for c, _, s, d in cols)
                   + "</tr>")
    out.append("</tbody></table>")
    return "\n".join(out)


#: the runs each claim is about: (case, stiffness) pairs; claims 4-6 compare k = 1 000 with k = 10 000
CLAIM_RUNS = {1: (("a", K_HI),), 2: (("b", K_HI),), 3: (("c", K_HI),), 4: (("a", K_HI), ("a", K_LO)),
              5: (("b", K_HI), ("b", K_LO)), 6: (("c", K_HI), ("c", K_LO))}
_KEY_COLS = [("controller", "ctrl", None, None), ("stiffness", "k [N m/rad]", None, None), ("joint", "joint", None, None)]
STEP_CLAIM_TABLE = _KEY_COLS + [("rise_time", "rise [ms]", 1e3, 3), ("overshoot", "overshoot [%]", 1, 3),
                                ("settling_time", "settling 2% [ms]", 1e3, 3), ("rise_roughness", "roughness", 1, 3)]
SINE_CLAIM_TABLE = _KEY_COLS + [("rms_error_steady", "RMS e, t>=t_s [N m]", 1, 3),
                                ("max_error_steady", "max abs e, t>=t_s [N m]", 1, 3), ("delay", "delay [ms]", 1e3, 3)]


def claim_rows(df: pd.DataFrame, number: int):
    """The metrics rows claim ``number`` is about, and the table columns that show its numbers."""
    runs = CLAIM_RUNS[number]
    mask = np.zeros(len(df), bool)
    for case, k in runs:
        mask |= ((df["case"] == case) & (df["stiffness"].astype(float) == float(k))).to_numpy()
    return df[mask], (STEP_CLAIM_TABLE if runs[0][0] == "a" else SINE_CLAIM_TABLE)


LIMIT_TABLE = [
    ("case", "case", None, None), ("controller", "ctrl", None, None), ("stiffness", "k [N m/rad]", None, None),
    ("supply_voltage", "U0 [V]", None, None), ("joint", "joint", None, None),
    ("peak_abs_emf", "peak back-EMF [V]", 1, 4), ("emf_ratio", "EMF ratio", 1, 3),
    ("emf_over_fraction", "EMF over (4/3)U0, fraction", 1, 3), ("sliding_lost_fraction", "sliding lost", 1, 3),
    ("rms_error_steady", "RMS e, t>=t_s [N m]", 1, 3),
]

_SETTING_TEXT = [
    ("duration", "simulated duration [s]"), ("sample_time", "controller sample time T_s [s]"),
    ("n_sub", "RK4 substeps per sample"), ("record_rate", "recording rate [Hz]"),
    ("t_steady", "start of the steady window t_s [s]"), ("runs", "runs"), ("failed", "failed runs"),
    ("jobs", "parallel jobs"), ("wall_time", "wall time [s]"), ("version", "flexjoint version"),
]

_CAVEAT = ("Note on 'sliding lost': the band is twice the largest change the switching can make to the surface in "
           "one sample for a constant reference. SME's current reference i_q* moves by about T_s M_s / (mu b_hat "
           "k_t) = 0.0135 A per sample (its observer's switching term through the low-pass w), twice the 0.0072 A "
           "band, so SME shows about 0.5 even where it tracks well: compare this column within a controller across "
           "cases, not across controllers.")


def settings_note(settings: Mapping) -> List[str]:
    """A warning line when the run's settings are not the study's (0.5 s at T_s = 1 us, docs/study.md): the
    verdicts of a short or coarse check run are not the study's verdicts."""
    try:
        d, ts = float(settings.get("duration", 0.5)), float(settings.get("sample_time", 1e-6))
    except (TypeError, ValueError):
        return []
    if abs(d - 0.5) < 1e-12 and abs(ts - 1e-6) < 1e-15:
        return []
    return [f"These settings are not the study's (duration {d:g} s, T_s = {ts:g} s instead of 0.5 s and 1e-06 s): the"
            " numbers and verdicts below describe this check run, not the reproduction of the paper."]


def baseline_text(df: pd.DataFrame) -> List[str]:
    """Lines on the FOC baseline's rows (docs/drives.md §5), if the table has them: what it is, and per case and
    joint its steady RMS error next to the best of the paper's controllers, the switching rates and losses."""
    foc = df[(df["controller"] == "foc") & (df["status"] == "ok")]
    if not len(foc):
        return []
    paper = df[df["controller"].isin(CONTROLLERS) & (df["status"] == "ok")]
    out = ["FOC (PI current loops designed for 1 kHz bandwidth on a 20 kHz SVPWM carrier, two duty updates per "
           "period, the PD law with gains retuned for it as the outer loop; docs/drives.md §5) is run on the same "
           "cases. It switches each leg 2 f_pwm = 40 000 times per second; the paper's controllers up to about "
           "900 000 (their switching rate and inverter losses are in the metrics table). The verdicts above use "
           "the paper's controllers only."]
    for r in foc.sort_values(["case", "stiffness", "joint"], ascending=[True, False, True]).itertuples():
        p = paper[(paper["case"] == r.case) & (paper["stiffness"] == r.stiffness) & (paper["joint"] == r.joint)]
        best = p.loc[p["rms_error_steady"].idxmin()] if len(p) else None
        text = (f"case {r.case}, k = {r.stiffness:g}, joint {r.joint}: FOC {r.rms_error_steady:.3g} N m, "
                f"{r.switching_rate:.3g} /s, {r.inverter_loss:.3g} W")
        if best is not None:
            text += (f"; best of the paper's: {str(best['controller']).upper()} {best['rms_error_steady']:.3g} N m, "
                     f"{best['switching_rate']:.3g} /s, {best['inverter_loss']:.3g} W")
        out.append(text)
    return out


def render_markdown(df: pd.DataFrame, settings: Mapping, figures: Sequence[tuple], cl: Sequence[Claim]) -> str:
    """report.md: settings, summary, the six claims with their verdicts and numbers, the physical-limit section,
    the figures (linked, next to the report) and the metrics table."""
    L = ["# Reproduction of the seed paper's simulation study", "",
         "Xiong, Chen, Shi, Liang (2019), *Joint torque control of flexible joint robots based on sliding mode "
         "technique*. Generated by `flexjoint reproduce` from the metrics in `metrics.csv`; the verdict rules are "
         "in docs/study.md.", "", "## Settings", ""]
    for key, text in _SETTING_TEXT:
        if key in settings:
            L.append(f"- {text}: {settings[key]}")
    L += ["", "## Summary", ""] + [f"- {s}" for s in (settings_note(settings) + summary(df, cl))]
    L += ["", "## The paper's claims", ""]
    for c in cl:
        L.append(f"### Claim {c.number}: {c.verdict}")
        L.append("")
        L.append(f"*{c.statement}*")
        L.append("")
        for ch in c.checks:
            L.append(f"- [{'holds' if ch.passed else 'fails'}] {ch.text}: {ch.numbers}")
        for n in c.notes:
            L.append(f"- Note: {n}")
        L.append("")
        rows, cols = claim_rows(df, c.number)
        if len(rows):
            L += [_md_table(rows, cols), ""]
    L += ["## A physical limit the paper does not discuss", ""]
    for para in _limit_text(df):
        L += [para, ""]
    lim = physical_limit(df)
    L += [_md_table(lim["rows"], LIMIT_TABLE), "", _CAVEAT, ""]
    base = baseline_text(df)
    if base:
        L += ["## A fourth controller: the FOC baseline", "", base[0], ""] + [f"- {t}" for t in base[1:]] + [""]
    L += ["## Figures", ""]
    for name, caption in figures:
        L += [f"![{caption}]({name}.png)", "", f"*{caption}* ([SVG]({name}.svg))", ""]
    L += ["## Metrics (one row per run and joint)", "",
          "Definitions in docs/metrics.md. '–': not applicable (step metrics for steps, delay for sines).", ""]
    L += [_md_table(df, TABLE), ""]
    failed = df[df["status"] != "ok"].drop_duplicates("run")
    if len(failed):
        L += ["## Failed runs", ""] + [f"- {r['run']}: {r['message']}" for _, r in failed.iterrows()] + [""]
    return "\n".join(L)


_CSS = """body{font-family:sans-serif;max-width:1200px;margin:2em auto;padding:0 1em;line-height:1.4}
table{border-collapse:collapse;font-size:12px;margin:1em 0}th,td{border:1px solid #ccc;padding:2px 6px;
text-align:right}th{background:#eee}tr.failed td{background:#fdd}.agrees{color:#060}.differs{color:#a00}
img{max-width:100%;border:1px solid #ddd}figure{margin:1em 0}figcaption{font-style:italic}
li.fails{color:#a00}"""


def render_html(df: pd.DataFrame, settings: Mapping, figures: Sequence[tuple], cl: Sequence[Claim],
                out_dir: Optional[Path] = None) -> str:
    """report.html: the same content as report.md, self-contained (the PNGs are embedded as base64 when they
    exist in ``out_dir``, else linked)."""
    e = html.escape
    H = ["<!DOCTYPE html><html><head><meta charset='utf-8'><title>flexjoint: reproduction of the seed paper"
         f"</title><style>{_CSS}</style></head><body>",
         "<h1>Reproduction of the seed paper's simulation study</h1>",
         "<p>Xiong, Chen, Shi, Liang (2019), <i>Joint torque control of flexible joint robots based on sliding mode "
         "technique</i>. Generated by <code>flexjoint reproduce</code> from <code>metrics.csv</code>; the verdict "
         "rules are in docs/study.md.</p>", "<h2>Settings</h2><ul>"]
    for key, text in _SETTING_TEXT:
        if key in settings:
            H.append(f"<li>{e(text)}: {e(str(settings[key]))}</li>")
    lines = settings_note(settings) + summary(df, cl)
    H.append("</ul><h2>Summary</h2><ul>" + "".join(f"<li>{e(s)}</li>" for s in lines) + "</ul>")
    H.append("<h2>The paper's claims</h2>")
    for c in cl:
        H.append(f"<h3>Claim {c.number}: <span class='{c.verdict}'>{c.verdict}</span></h3>"
                 f"<p><i>{e(c.statement)}</i></p><ul>")
        for ch in c.checks:
            H.append(f"<li class='{'holds' if ch.passed else 'fails'}'>[{'holds' if ch.passed else 'fails'}] "
                     f"{e(ch.text)}: {e(ch.numbers)}</li>")
        for n in c.notes:
            H.append(f"<li>Note: {e(n)}</li>")
        H.append("</ul>")
        rows, cols = claim_rows(df, c.number)
        if len(rows):
            H.append(_html_table(rows, cols))
    H.append("<h2>A physical limit the paper does not discuss</h2>"
             + "".join(f"<p>{e(s)}</p>" for s in _limit_text(df)))
    H.append(_html_table(physical_limit(df)["rows"], LIMIT_TABLE) + f"<p>{e(_CAVEAT)}</p>")
    base = baseline_text(df)
    if base:
        H.append("<h2>A fourth controller: the FOC baseline</h2>" + f"<p>{e(base[0])}</p><ul>"
                 + "".join(f"<li>{e(t)}</li>" for t in base[1:]) + "</ul>")
    H.append("<h2>Figures</h2>")
    for name, caption in figures:
        png = Path(out_dir) / f"{name}.png" if out_dir is not None else None
        if png is not None and png.exists():
            src = "data:image/png;base64," + base64.b64encode(png.read_bytes()).decode("ascii")
        else:
            src = f"{name}.png"
        H.append(f"<figure><img src='{src}' alt='{e(caption)}'><figcaption>{e(caption)} "
                 f"(<a href='{name}.svg'>SVG</a>)</figcaption></figure>")
    H.append("<h2>Metrics (one row per run and joint)</h2><p>Definitions in docs/metrics.md. '–': not applicable."
             "</p>" + _html_table(df, TABLE))
    failed = df[df["status"] != "ok"].drop_duplicates("run")
    if len(failed):
        H.append("<h2>Failed runs</h2><ul>" + "".join(f"<li>{e(r['run'])}: {e(str(r['message']))}</li>"
                                                       for _, r in failed.iterrows()) + "</ul>")
    H.append("</body></html>")
    return "\n".join(H)


def write_report(df: pd.DataFrame, out_dir, settings: Mapping, figures: Sequence[tuple]) -> Dict[str, Path]:
    """Write DIR/report.md and DIR/report.html (atomically). ``figures``: (file stem, caption) pairs of figures
    already written to DIR. Returns the paths."""
    out_dir = Path(out_dir)
    cl = claims(df)
    md = out_dir / "report.md"
    ht = out_dir / "report.html"
    atomic_write_text(md, render_markdown(df, settings, figures, cl))
    atomic_write_text(ht, render_html(df, settings, figures, cl, out_dir))
    return {"report.md": md, "report.html": ht}


