"""Environment I/O on the C core (``csrc/include/fj_env.h``, docs/envs.md §6): many runs stepped by one C call per
environment step, each run's action written where its drive or reference reads it, its observation, reward and end
read back into numpy arrays. The runs that can share a batch are lanes of one (``fj_batch``), the others run scalar
(``fj_step``); either way the same bits.

This module knows the C structs; :mod:`flexjoint.envs` above it builds the spec (which channels, which actions)
and the Gymnasium semantics.
"""

from __future__ import annotations

from typing import Dict, List, Optional, Sequence

import numpy as np

from ..errors import ConfigError, FlexjointError
from ._core import DEFINES, ffi, lib
from .batch import MAX_LANES, Batch, refusal, structure_key
from .build import STATE_NAMES, _Built

__all__ = ["ACT_KINDS", "MOTION_FIELDS", "SOURCES", "REF_KINDS", "TERM_KINDS", "EnvRuns", "data_offset", "meas_offset",
           "check_spec", "ref_preview", "EnvRefused", "CODES"]

for _i, _name in enumerate(("fj_env_spec", "fj_env_run", "fj_env_set")):
    if lib.fj_env_sizeof(_i) != ffi.sizeof(_name):  # pragma: no cover - a stale build
        raise ImportError(f"flexjoint: {_name} is {ffi.sizeof(_name)} bytes in the headers but "
                          f"{lib.fj_env_sizeof(_i)} in the library; rebuild the core (make dev)")



def _names(ctype: str, prefix: str, rename: dict = None) -> dict:
    """The constants of the C enum ``ctype`` by their lower-case names without ``prefix`` (renamed by ``rename``)."""
    rename = rename or {}
    return {rename.get(k[len(prefix):].lower(), k[len(prefix):].lower()): v
            for k, v in sorted(ffi.typeof(ctype).relements.items(), key=lambda kv: kv[1])}


ACT_KINDS = _names("fj_env_act_kind", "FJ_ENV_ACT_", {"residual": "tau_res"})
SOURCES = _names("fj_env_src", "FJ_ENV_SRC_")
REF_KINDS = _names("fj_env_ref_kind", "FJ_ENV_REF_")
TERM_KINDS = _names("fj_env_term_kind", "FJ_ENV_TERM_")
MAX = {"act": DEFINES["FJ_ENV_MAX_ACT"], "chan": DEFINES["FJ_ENV_MAX_CHAN"], "term": DEFINES["FJ_ENV_MAX_TERMS"],
       "limit": DEFINES["FJ_ENV_MAX_LIMITS"], "ref": DEFINES["FJ_ENV_MAX_REF"]}
DIVERGED = DEFINES["FJ_ENV_DIVERGED"]
#: what fj_env_step / fj_env_reset refused (fj_env_err), by name
CODES = {k: v for k, v in _names("fj_env_err", "FJ_ENV_E_", {"act_nonfinite": "nonfinite", "act_range": "range"})
         .items() if k != "none"}

#: the fields of fjc_meas a MEAS channel may read (fj_sense_now: what the drive sees at the next sample)
MEAS_FIELDS = tuple(f for f, _ in ffi.typeof("fjc_meas").fields if f != "ref")
#: where each per-joint field of fj_data that is not in the state vector sits: (struct field, index, sub-field)
_DATA_PATHS = {"u_d": ("u_d",), "u_q": ("u_q",), "tau_d": ("outer", "tau_d"), "tau_res": ("outer", "tau_res"),
               "T_w": ("th", None, "T_w"), "T_h": ("th", None, "T_h"), "peak_i": ("inv", None, "peak_i")}
#: the physical state (fj_plant.h's layout) and the energies E_in, E_loss, then the applied dq voltages, the outer
#: loop's output and residual, the thermal network's winding and housing temperatures, the inverter's peak phase
#: current so far (its over-current check, fj_inverter.h)
DATA_FIELDS = tuple(STATE_NAMES) + ("E_in", "E_loss") + tuple(_DATA_PATHS)
#: the motion of the outer loop (MOTION channels): the derivative index by name
MOTION_FIELDS = {"q_d": 0, "q_dot_d": 1, "q_ddot_d": 2}


class EnvRefused(FlexjointError):
    """The C layer refused a step or a reset: ``code`` (fj_env_err), ``run``, ``index`` (an action element or -1),
    ``value``."""

    def __init__(self, msg, code, run, index, value):
        super().__init__(msg)
        self.code, self.run, self.index, self.value = code, run, index, value


def data_offset(name: str, j: int, n: int) -> int:
    """The byte offset in ``fj_data`` of joint ``j``'s ``name`` (one of :data:`DATA_FIELDS`) in an ``n``-joint
    run."""
    if name in _DATA_PATHS:
        p = _DATA_PATHS[name]
        if len(p) == 3:
            return ffi.offsetof("fj_data", p[0], j, p[2])
        return ffi.offsetof("fj_data", *p, j)
    if name in ("E_in", "E_loss"):
        i = 6 if name == "E_in" else 7
    elif name in STATE_NAMES:
        i = list(STATE_NAMES).index(name)
    else:
        raise ConfigError(f"data channel {name!r}: allowed: {', '.join(DATA_FIELDS)}")
    return ffi.offsetof("fj_data", "x") + 8 * (i * n + j)


def meas_offset(name: str) -> int:
    """The byte offset in ``fjc_meas`` of ``name`` (one of :data:`MEAS_FIELDS`)."""
    if name not in MEAS_FIELDS:
        raise ConfigError(f"measurement channel {name!r}: allowed: {', '.join(MEAS_FIELDS)}")
    return ffi.offsetof("fjc_meas", name)


def _spec(spec: dict):
    """A C ``fj_env_spec`` from its dict: lists ``act``, ``chan``, ``term``, ``limit``, ``ref`` of dicts with the C
    fields (kinds by name), and ``samples``, ``max_steps``, ``T_step``, ``r_end``, ``clip``, ``n_obs``."""
    s = ffi.new("fj_env_spec *")
    for key, kinds in (("act", ACT_KINDS), ("chan", SOURCES), ("term", TERM_KINDS), ("limit", None),
                       ("ref", REF_KINDS)):
        items = spec.get(key, [])
        if len(items) > MAX[key]:
            raise ConfigError(f"environment spec: {len(items)} {key} entries; allowed at most {MAX[key]}")
        arr = getattr(s, key)
        for i, it in enumerate(items):
            for f, v in it.items():
                if f in ("kind", "src") and kinds is not None:
                    v = kinds[v]
                setattr(arr[i], f, v)
    s.n_act, s.n_chan, s.n_terms = len(spec.get("act", [])), len(spec.get("chan", [])), len(spec.get("term", []))
    s.n_limits, s.n_ref = len(spec.get("limit", [])), len(spec.get("ref", []))
    s.n_obs = spec["n_obs"]
    s.samples, s.max_steps, s.T_step = spec["samples"], spec["max_steps"], spec["T_step"]
    s.r_end, s.clip = spec.get("r_end", 0.0), int(spec.get("clip", 0))
    return s


def check_spec(spec: dict):
    """The C spec of ``spec``, checked by ``fj_env_check`` (a ConfigError naming the field otherwise)."""
    s = _spec(spec)
    err = ffi.new("fj_error *")
    if lib.fj_env_check(s, err) != lib.FJ_OK:
        raise ConfigError(f"environment spec: {ffi.string(err.field).decode()} = {err.value!r}")
    return s


def ref_preview(spec: dict, seed: int, steps: int) -> np.ndarray:
    """The reference columns a run with ``seed`` gets, ``steps`` rows (``fj_env_ref_preview``)."""
    s = check_spec(spec)
    out = np.zeros((steps, max(int(s.n_ref), 1)))
    lib.fj_env_ref_preview(s, seed, steps, ffi.cast("double *", ffi.from_buffer(out)))
    return out[:, : int(s.n_ref)]


class EnvRuns:
    """Built runs (:class:`~flexjoint.core.build._Built`) stepped together by ``fj_env_step``. ``lanes``: put the
    runs that can share a batch into batches of up to 16 (the rest, and all with ``lanes=False``, run scalar).

    Arrays (rows: runs): :attr:`obs` (n_runs x n_obs), :attr:`rew`, :attr:`term`, :attr:`trunc`, updated in place
    by :meth:`reset` and :meth:`step`."""

    def __init__(self, builts: Sequence[_Built], spec: dict, lanes: bool = True, isa: Optional[str] = None):
        self.builts = list(builts)
        self.spec_dict = spec
        self.s = check_spec(spec)
        n = len(self.builts)
        self.n = n
        self.n_obs, self.n_act = int(self.s.n_obs), int(self.s.n_act)
        self._runs = ffi.new("fj_env_run[]", n)
        self.batches: List[Batch] = []
        self.notes: List[str] = ["scalar: lanes=False"] * n
        lane_of: Dict[int, tuple] = {}
        if lanes:
            groups: Dict[tuple, List[int]] = {}
            for i, b in enumerate(self.builts):
                why = refusal(b)
                if why is not None:
                    self.notes[i] = f"scalar: {why}"
                    continue
                groups.setdefault(structure_key(b), []).append(i)
            for idx in groups.values():
                if len(idx) == 1:
                    self.notes[idx[0]] = "scalar: no other run of its structure"
                    continue
                for k in range(0, len(idx), MAX_LANES):
                    part = idx[k:k + MAX_LANES]
                    bt = Batch([self.builts[i] for i in part], isa=isa)
                    self.batches.append(bt)
                    for l, i in enumerate(part):
                        lane_of[i] = (bt, l)
                        self.notes[i] = f"batched: lane of {len(part)} on {bt.isa}"
        for i, b in enumerate(self.builts):
            r = self._runs[i]
            r.m, r.d = b.m, b.d
            r.x0 = ffi.cast("double *", ffi.from_buffer(b.x0))
            if i in lane_of:
                r.b, r.lane = lane_of[i][0].b, lane_of[i][1]
            else:
                r.b, r.lane = ffi.NULL, 0
        self._bptr = ffi.new("fj_batch *[]", [bt.b for bt in self.batches] or [ffi.NULL])
        self.e = ffi.new("fj_env_set *")
        self.e.n_runs, self.e.run = n, self._runs
        self.e.n_batches, self.e.batch = len(self.batches), self._bptr
        self.obs = np.zeros((n, self.n_obs))
        self.rew = np.zeros(n)
        self.term = np.zeros(n, dtype=np.uint8)
        self.trunc = np.zeros(n, dtype=np.uint8)
        self._act = np.zeros((n, max(self.n_act, 1)))
        self._mask = np.zeros(n, dtype=np.uint8)
        self._p_obs = ffi.cast("double *", ffi.from_buffer(self.obs))
        self._p_rew = ffi.cast("double *", ffi.from_buffer(self.rew))
        self._p_term = ffi.cast("uint8_t *", ffi.from_buffer(self.term))
        self._p_trunc = ffi.cast("uint8_t *", ffi.from_buffer(self.trunc))
        self._p_act = ffi.cast("double *", ffi.from_buffer(self._act))
        self._p_mask = ffi.cast("uint8_t *", ffi.from_buffer(self._mask))

    # ------------------------------------------------------------------ per-run state
    def set_seeds(self, seeds, mask=None) -> None:
        """The reference generators' seeds of the runs (read at their next reset)."""
        for i in range(self.n):
            if mask is None or mask[i]:
                self._runs[i].seed = int(seeds[i]) & 0xFFFFFFFFFFFFFFFF

    def episode(self, i: int) -> dict:
        """Run ``i``'s episode so far: steps, done ('running', 'terminated', 'truncated'), why (the limit's name from
        the spec's ``limit_names``, else its index; 'diverged'; or None), the clipped counts and the return."""
        r = self._runs[i]
        names = self.spec_dict.get("limit_names") or []
        why = None if r.why == -1 else ("diverged" if r.why == DIVERGED else
                                        (names[r.why] if r.why < len(names) else int(r.why)))
        return dict(steps=int(r.steps), done=("running", "terminated", "truncated")[r.done], why=why,
                    actions_clipped=int(r.n_act_clipped), observations_clipped=int(r.n_obs_clipped),
                    episode_return=float(r.ret))

    def done(self) -> np.ndarray:
        return np.array([self._runs[i].done != 0 for i in range(self.n)])

    def failure(self, i: int):
        """The divergence of run ``i`` (a SimulationDiverged) or None."""
        from ..errors import SimulationDiverged
        from .build import _FAIL_SOURCE

        r = self._runs[i]
        if r.why != DIVERGED:
            return None
        b = self.builts[i]
        d = b.d
        return SimulationDiverged(d.fail_t, b.state_dict(d.fail_x), b.state_dict(d.fail_x_prev),
                                  _FAIL_SOURCE.get(d.fail_src, "state"))

    # ------------------------------------------------------------------ reset and step
    def reset(self, mask: Optional[np.ndarray] = None) -> np.ndarray:
        """Reset the runs of ``mask`` (bool per run; None: all); returns :attr:`obs`."""
        if mask is None:
            p = ffi.NULL
        else:
            self._mask[:] = mask
            p = self._p_mask
        st = lib.fj_env_reset(self.s, self.e, p, self._p_obs)
        if st != lib.FJ_OK:
            self._raise(st)
        return self.obs

    def step(self, act: np.ndarray, reset: Optional[np.ndarray] = None) -> int:
        """One step of every run with ``act`` (n_runs x n_act); the runs of ``reset`` are reset instead. Results in
        :attr:`obs`, :attr:`rew`, :attr:`term`, :attr:`trunc`; returns how many episodes ended in this step."""
        if self.n_act:
            self._act[:] = act
        if reset is None:
            p = ffi.NULL
        else:
            self._mask[:] = reset
            p = self._p_mask
        st = lib.fj_env_step(self.s, self.e, self._p_act, p, self._p_obs, self._p_rew, self._p_term, self._p_trunc)
        if st != lib.FJ_OK:
            self._raise(st)
        return self.e.n_ended

    def _raise(self, st) -> None:
        e = self.e
        code, run, idx, val = int(e.e), int(e.e_run), int(e.e_index), float(e.e_value)
        field = ffi.string(e.err.field).decode()
        if code == lib.FJ_ENV_E_ACT_NONFINITE:
            msg = f"action[{idx}] of run {run} = {val!r}; allowed: a finite number in [-1, 1]"
        elif code == lib.FJ_ENV_E_ACT_RANGE:
            msg = (f"action[{idx}] of run {run} = {val!r}: outside the action space; allowed: [-1, 1] (or build the "
                   "environment with clip_actions=True to clip, counted in info)")
        elif code == lib.FJ_ENV_E_ENDED:
            msg = f"run {run}: its episode ended ({field}); call reset() before step()"
        elif code == lib.FJ_ENV_E_NOT_READY:
            msg = f"run {run}: never reset; call reset() before step()"
        else:
            msg = f"the core refused run {run}: {field} = {float(e.err.value)!r} (status {st})"
        raise EnvRefused(msg, code, run, idx, val)
