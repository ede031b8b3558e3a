"""Golden vectors of the controllers (docs/embedded.md §3): what each controller of the seed paper saw and did in a
closed-loop run of the simulator, written as one input file and one reference-output file per case (CMSIS-DSP
style), for the bare-metal runner (``embedded/fjc_runner.c``) and its host build to replay.

A case is (controller, paper case, stiffness, joint): the double-precision run of
:func:`flexjoint.paper_scenario` recorded every sample; the first ``n_samples`` samples (from t = 0, so that the
controller's reset sees the run's first measurement) of one joint are kept.

File formats (little endian):

``<name>.in.bin``   header ``b"FJVI"``, u32 version (1), u32 controller (1 pd, 2 dsmc, 3 sme), u32 n_params,
                    u32 n_samples, u32 n_fields (= len(IN_FIELDS)); then n_params float64 (the fields of
                    ``fjc_<ctrl>_params`` in order, T_s last); then n_samples rows of n_fields float64 (IN_FIELDS).
``<name>.out.bin``  header ``b"FJVO"``, u32 version (1), u32 n_samples, u32 n_fields; then n_samples rows of
                    n_fields float64: :data:`OUT_FIELDS` for the reference outputs (the simulator's record), and
                    OUT_FIELDS + the controller's state after the step (:data:`STATE_FIELDS`) for a runner's output.
``index.json``      the cases: file names, scenario, controller, case, stiffness, joint, sample time, sizes.

The reference outputs are the simulator's own (double precision); a replay of the inputs by the double build of the
controller reproduces them bit for bit (tests/test_embedded.py), the float build to within its rounding.
"""

from __future__ import annotations

import json
import struct
from pathlib import Path
from typing import Dict, List, Optional, Sequence

import numpy as np

from .._atomic import atomic_path
from ..config import presets

VERSION = 1
#: controller codes of the input header (embedded/fjc_runner.c switches on them)
CTRL_CODE = {"pd": 1, "dsmc": 2, "sme": 3}
#: the params struct of each controller, in order (fjc_<ctrl>_params; T_s last)
PARAM_FIELDS = {
    "pd": ("k_p", "k_d", "i_max", "T_s"),
    "dsmc": ("c0", "c1", "kappa", "T_s"),
    "sme": ("c0", "c1", "M_s", "mu", "i_max", "k_t", "a_hat", "b_hat", "T_s"),
}
#: columns of an input row (fields of fjc_meas; theta_e and tau_d_dddot are read by none of the three controllers
#: and not stored) and the record variables they come from
IN_FIELDS = ("tau", "tau_dot", "tau_ddot", "i_d", "i_q", "cos_e", "sin_e", "tau_d", "tau_d_dot", "tau_d_ddot")
IN_RECORD = ("tau_meas", "tau_dot_meas", "tau_ddot_meas", "i_d_meas", "i_q_meas", "cos_e_meas", "sin_e_meas",
             "tau_ref", "tau_ref_dot", "tau_ref_ddot")
#: columns of an output row (fjc_out) and, for a runner's output, the state after the step
OUT_FIELDS = ("s1", "s2", "s3", "sigma_d", "sigma_q", "i_q_ref", "aux")
STATE_FIELDS = {"pd": ("i_q_ref",), "dsmc": ("sigma_q",), "sme": ("z", "w")}

CONTROLLERS = tuple(CTRL_CODE)
CASES = tuple(presets.CASES)
STIFFNESSES = presets.PAPER_STIFFNESSES[:1]
JOINTS = (1,)


def case_name(ctrl: str, case: str, k: float, joint: int) -> str:
    return f"{ctrl}_{case}_k{k:g}_j{joint}"


def _params(sc, ctrl: str, j: int) -> List[float]:
    """The double params the simulator's controller of joint j (0-based) runs with: the config's ``c_params()``
    (the SME's nominal model resolved by the core, as the simulator does) and T_s."""
    from ..core.build import RESOLVE

    c = sc.controllers[j]
    p = RESOLVE[c.type](c, sc.plant, j) if c.type in RESOLVE else c.c_params()
    p = dict(p, T_s=sc.settings.sample_time)
    return [float(p[f]) for f in PARAM_FIELDS[ctrl]]


def _write(path: Path, data: bytes) -> None:
    with atomic_path(path) as tmp:
        Path(tmp).write_bytes(data)


def write_input(path, ctrl: str, params: Sequence[float], rows: np.ndarray) -> Path:
    rows = np.ascontiguousarray(rows, dtype="<f8")
    head = b"FJVI" + struct.pack("<5I", VERSION, CTRL_CODE[ctrl], len(params), rows.shape[0], rows.shape[1])
    _write(Path(path), head + np.asarray(params, dtype="<f8").tobytes() + rows.tobytes())
    return Path(path)


def write_output(path, rows: np.ndarray) -> Path:
    rows = np.ascontiguousarray(rows, dtype="<f8")
    _write(Path(path), b"FJVO" + struct.pack("<3I", VERSION, rows.shape[0], rows.shape[1]) + rows.tobytes())
    return Path(path)


def read_input(path) -> Dict:
    """``{"ctrl", "params", "rows"}`` of an input file."""
    b = Path(path).read_bytes()
    if b[:4] != b"FJVI":
        raise ValueError(f"{path}: not a flexjoint vector input file (magic {b[:4]!r})")
    ver, code, npar, n, nf = struct.unpack_from("<5I", b, 4)
    if ver != VERSION:
        raise ValueError(f"{path}: version {ver}, expected {VERSION}")
    off = 24
    params = np.frombuffer(b, "<f8", npar, off)
    rows = np.frombuffer(b, "<f8", n * nf, off + 8 * npar).reshape(n, nf)
    ctrl = {v: k for k, v in CTRL_CODE.items()}[code]
    return dict(ctrl=ctrl, params=params, rows=rows)


def read_output(path) -> np.ndarray:
    """The rows of an output file (reference or runner)."""
    b = Path(path).read_bytes()
    if b[:4] != b"FJVO":
        raise ValueError(f"{path}: not a flexjoint vector output file (magic {b[:4]!r})")
    ver, n, nf = struct.unpack_from("<3I", b, 4)
    if ver != VERSION:
        raise ValueError(f"{path}: version {ver}, expected {VERSION}")
    return np.frombuffer(b, "<f8", n * nf, 16).reshape(n, nf)


def vector_cases(controllers=CONTROLLERS, cases=CASES, stiffness=STIFFNESSES, joints=JOINTS):
    return [(c, case, float(k), j) for c in controllers for case in cases for k in stiffness for j in joints]


def write_vectors(out, n_samples: int = 2000, controllers: Sequence[str] = CONTROLLERS,
                  cases: Sequence[str] = CASES, stiffness: Sequence[float] = STIFFNESSES,
                  joints: Sequence[int] = JOINTS, sample_time: float = 1e-6) -> Dict:
    """Run the cases and write their vectors and ``index.json`` into ``out``; returns the index."""
    from ..errors import ConfigError
    from ..sim import simulate

    if not (isinstance(n_samples, int) and 2 <= n_samples <= 1_000_000):
        raise ConfigError(f"n_samples = {n_samples!r}: must be an integer in 2 .. 1000000")
    for c in controllers:
        if c not in CTRL_CODE:
            raise ConfigError(f"controller = {c!r}: allowed: {', '.join(CTRL_CODE)}")
    for j in joints:
        if j not in (1, 2):
            raise ConfigError(f"joint = {j!r}: allowed: 1, 2")
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    index: Dict = dict(version=VERSION, in_fields=list(IN_FIELDS), out_fields=list(OUT_FIELDS),
                       state_fields={k: list(v) for k, v in STATE_FIELDS.items()}, param_fields=
                       {k: list(v) for k, v in PARAM_FIELDS.items()}, cases=[])
    runs: Dict = {}
    for ctrl, case, k, joint in vector_cases(controllers, cases, stiffness, joints):
        key = (ctrl, case, k)
        if key not in runs:
            sc = presets.paper_scenario(case, ctrl, stiffness=k, sample_time=sample_time,
                                        duration=n_samples * sample_time, record_rate=1.0 / sample_time)
            runs[key] = (sc, simulate(sc))
        sc, res = runs[key]
        ds = res.dataset
        j = joint - 1
        n = min(n_samples, ds.sizes["time"])
        rows_in = np.stack([ds[v].values[:n, j] for v in IN_RECORD], axis=1)
        sw = ds["switch"].values[:n, j, :].astype(float)
        rows_out = np.concatenate([sw] + [ds[v].values[:n, j, None] for v in OUT_FIELDS[3:]], axis=1)
        name = case_name(ctrl, case, k, joint)
        params = _params(sc, ctrl, j)
        write_input(out / f"{name}.in.bin", ctrl, params, rows_in)
        write_output(out / f"{name}.out.bin", rows_out)
        index["cases"].append(dict(name=name, input=f"{name}.in.bin", reference=f"{name}.out.bin",
                                   scenario=sc.name, controller=ctrl, case=case, stiffness=k, joint=joint,
                                   sample_time=sample_time, n_samples=int(n),
                                   params=dict(zip(PARAM_FIELDS[ctrl], params))))
    with atomic_path(out / "index.json") as tmp:
        Path(tmp).write_text(json.dumps(index, indent=1) + "\n")
    return index


def load_index(directory) -> Dict:
    return json.loads((Path(directory) / "index.json").read_text())


def compare(ref: np.ndarray, got: np.ndarray, float_build: bool) -> Dict:
    """Agreement of a runner's outputs ``got`` with ``ref`` (both output rows): the fraction of equal switching
    decisions (all three phases), and the largest difference of each continuous output in units in the last place
    of the build's precision (ulps of ``ref`` rounded to that precision)."""
    n = min(len(ref), len(got))
    ref, got = ref[:n], got[:n]
    same = float(np.mean(ref[:, :3] == got[:, :3]))
    dt = np.float32 if float_build else np.float64
    ulps = {}
    for i, f in enumerate(OUT_FIELDS[3:], start=3):
        r = ref[:, i].astype(dt)
        g = got[:, i].astype(dt)
        sp = np.spacing(np.maximum(np.abs(r), np.finfo(dt).tiny)).astype(np.float64)
        d = np.abs(r.astype(np.float64) - g.astype(np.float64)) / sp
        ulps[f] = float(np.max(d)) if n else 0.0
    return dict(switch_agreement=same, n_samples=n, max_ulps=ulps)
