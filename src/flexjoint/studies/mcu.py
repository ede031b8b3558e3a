"""``flexjoint embedded --controller FILE --scenario X.toml --out DIR``: a user controller on emulated MCUs
(docs/your-controller.md §7), as ``make embedded`` does for the built-in laws (docs/embedded.md).

1. Golden vectors from the simulation: the scenario runs (double precision) and, for the joint that runs the file,
   every step of the controller is kept: the measurement it saw, what the engine took from it, its state after the
   step (:meth:`flexjoint.Simulator.trace_controller`); written as ``vectors.in.bin`` (format of
   ``embedded/fjc_user_runner.c``) and ``vectors.sim.npz``.
2. The vector runner ``embedded/fjc_user_runner.c`` compiled with the file for the host in double and in float, and
   cross-compiled with the controller library for Cortex-M4F (float, QEMU mps2-an386) and Cortex-M7 (double, QEMU
   mps2-an500) with the flags of ``embedded/Makefile``; each replays the vectors.
3. Compared: the host double build against the simulation, the host float build against the double one, each MCU
   build against the host build of its precision (outputs and state bytes, bit for bit); and measured: instructions
   per step (SysTick under ``-icount shift=0``, docs/embedded.md §2), flash (a program calling init, reset and step
   against an empty one, ``--gc-sections``), RAM (params + coeffs + state), stack of the step (``-fstack-usage``).

Written to DIR atomically: ``report.md``, ``report.json``, the vectors and the runners' outputs. Needs the host C
compiler; the MCU part needs ``arm-none-eabi-gcc`` (with newlib) and ``qemu-system-arm`` (``make embedded-deps``
installs them on Debian), else ``host_only``.
"""

from __future__ import annotations

import json
import math
import re
import shutil
import struct
import subprocess
import tempfile
from pathlib import Path
from typing import Dict, List, Optional, Sequence

import numpy as np

from .._atomic import atomic_path, atomic_write_text
from ..config.controllers import read_source
from ..config.scenario import Scenario
from ..core.usercode import CTRL_DIR, EMBEDDED_DIR, find_compiler
from ..errors import ConfigError, ControllerError, FlexjointError
from ..sim.stepper import Simulator
from ._common import StudyResult, out_folder

#: target -> (QEMU board, float build, description); the flags of embedded/Makefile (tests/test_embedded_user.py
#: checks that they are the Makefile's)
TARGETS = {
    "m4f": ("mps2-an386", True, "Cortex-M4F, single precision (fpv4-sp-d16, hard float), QEMU mps2-an386"),
    "m7": ("mps2-an500", False, "Cortex-M7, double precision (fpv5-d16, hard float), QEMU mps2-an500"),
    "m7f": ("mps2-an500", True, "Cortex-M7, single precision (fpv5-d16, hard float), QEMU mps2-an500"),
}
COMMON = ["-std=c99", "-O2", "-fno-math-errno", "-fno-tree-loop-distribute-patterns", "-ffunction-sections",
          "-fdata-sections", "-fstack-usage", "-Wall", "-Wextra"]
F32 = ["-DFJC_SINGLE_PRECISION", "-Wdouble-promotion", "-Wfloat-conversion"]
CPU = {"m4f": ["-mcpu=cortex-m4", "-mthumb", "-mfpu=fpv4-sp-d16", "-mfloat-abi=hard"],
       "m7": ["-mcpu=cortex-m7", "-mthumb", "-mfpu=fpv5-d16", "-mfloat-abi=hard"],
       "m7f": ["-mcpu=cortex-m7", "-mthumb", "-mfpu=fpv5-d16", "-mfloat-abi=hard"]}
#: the user's file: its float build must not compute in double (as the library's: embedded/Makefile's -Werror)
USER_F32_ERRORS = ["-Werror=double-promotion", "-Werror=float-conversion"]
#: assumed cycles per instruction (docs/embedded.md §2)
CPI = {"m4f": 1.5, "m7": 1.2, "m7f": 1.2}
DEFAULT_TARGETS = ("m4f", "m7")
#: columns of a runner's output row (embedded/fjc_user_runner.c)
OUT_FIELDS = ("s1", "s2", "s3", "clipped", "u_d", "u_q", "duty1", "duty2", "duty3", "sigma_d", "sigma_q",
              "i_q_ref", "aux")
#: the output columns the engine takes from a controller of each output kind (plus the diagnostics)
TAKEN = {"switch": (0, 1, 2), "dq": (4, 5), "duty": (3, 6, 7, 8)}
DIAG = (9, 10, 11, 12)


def embedded_user(out_dir, controller, scenario, joint: Optional[int] = None, samples: int = 2000,
                  targets: Sequence[str] = DEFAULT_TARGETS, host_only: bool = False,
                  timeout: float = 300.0) -> StudyResult:
    """Run the steps of the module docstring and write the report into ``out_dir``; returns a StudyResult (files,
    the table of the report, verdicts ``host_double``, ``<target>`` = 'bit for bit' or what differs)."""
    sc = scenario if isinstance(scenario, Scenario) else Scenario.load(scenario)
    if not (isinstance(samples, int) and not isinstance(samples, bool) and 2 <= samples <= 4096):
        raise ConfigError(f"samples = {samples!r}: the controller steps to replay; allowed: an integer 2 .. 4096 "
                          "(what the MCU runner keeps in RAM)")
    for t in targets:
        if t not in TARGETS:
            raise ConfigError(f"target {t!r}: unknown; allowed: {', '.join(TARGETS)}")
    j = _joint(sc, controller, joint)
    c = sc.controllers[j]
    tools = _cross_tools(host_only)
    out = out_folder(out_dir, create=False)  # checked now, created once everything has run
    # 1. the golden vectors
    trace = Simulator(sc, record=False).trace_controller(j + 1, samples)
    n = len(trace["inputs"])
    if n < 2:
        raise ConfigError(f"scenario {sc.name!r}: the run has {n} step of the controller; lengthen its duration")
    files: Dict[str, Path] = {}
    with tempfile.TemporaryDirectory(prefix="flexjoint-mcu-") as tmp:
        tmp = Path(tmp)
        vin = tmp / "vectors.in.bin"
        write_input(vin, trace)
        # 2. the host builds
        runs = {}
        for prec in ("double", "float"):
            exe = host_runner(c.code, c.label, c.name, prec, tmp / f"host_{prec}")
            runs[f"host_{prec}"] = run_host(exe, vin, tmp / f"host_{prec}.out.bin")
        # 3. the MCU builds
        if tools:
            for t in targets:
                elf = cross_runner(c.code, c.label, c.name, t, tmp / t)
                runs[t] = run_qemu(t, elf, vin, timeout)
                runs[t]["flash"] = flash_bytes(c.code, c.label, c.name, t, tmp / t)
                runs[t]["stack"] = stack_bytes(tmp / t, c.name, TARGETS[t][1])
        rep = compare(trace, runs, c.output, targets if tools else ())
        out.mkdir(parents=True, exist_ok=True)
        with atomic_path(out / "vectors.in.bin") as t_:
            shutil.copyfile(vin, t_)
        files["vectors.in.bin"] = out / "vectors.in.bin"
        with atomic_path(out / "vectors.sim.npz") as t_:
            with open(t_, "wb") as fh:
                np.savez(fh, inputs=trace["inputs"], outputs=trace["outputs"],
                         states=np.frombuffer(b"".join(trace["states"]), np.uint8).reshape(n, -1))
        files["vectors.sim.npz"] = out / "vectors.sim.npz"
        for name, r in runs.items():
            path = out / f"{name}.out.bin"
            with atomic_path(path) as t_:
                shutil.copyfile(r["path"], t_)
            files[f"{name}.out.bin"] = path
    rep.update(controller=c.name, source=c.label, output=c.output, scenario=sc.name, joint=j + 1, steps=n,
               samples_per_step=trace["samples_per_step"], period=trace["env"][0],
               tools=None if not tools else {k: v for k, v in tools.items()})
    files["report.json"] = atomic_write_text(out / "report.json", json.dumps(rep, indent=1, default=float) + "\n")
    files["report.md"] = atomic_write_text(out / "report.md", markdown(rep))
    verdicts = {k: v["verdict"] for k, v in rep["comparisons"].items()}
    return StudyResult(files=files, table=None, verdicts=verdicts, settings=dict(steps=n, joint=j + 1))


# ---------------------------------------------------------------------------------------------- which controller
def _joint(sc: Scenario, controller, joint: Optional[int]) -> int:
    """The 0-based joint whose C controller is the file ``controller`` (its text), or the given 1-based ``joint``."""
    cs = [(i, c) for i, c in enumerate(sc.controllers) if c.type == "c"]
    if not cs:
        raise ConfigError(f"scenario {sc.name!r} runs no C controller (type = \"c\"); give a scenario whose "
                          "controllers include the file")
    if controller is not None:
        try:
            text = read_source(controller)
        except ValueError as e:
            raise ConfigError(f"--controller: {e}") from None
        cs = [(i, c) for i, c in cs if c.code == text]
        if not cs:
            raise ConfigError(f"--controller {controller}: scenario {sc.name!r} has no joint running this file (as "
                              "it is now: the scenario carries the text it was built with)")
    if joint is not None:
        pick = [i for i, _ in cs if i == joint - 1]
        if not pick:
            raise ConfigError(f"--joint {joint}: that joint does not run the controller; joints that do: "
                              f"{', '.join(str(i + 1) for i, _ in cs)}")
        return pick[0]
    return cs[0][0]


def _cross_tools(host_only: bool) -> Optional[dict]:
    if host_only:
        return None
    tools = {t: shutil.which(t) for t in ("arm-none-eabi-gcc", "arm-none-eabi-size", "qemu-system-arm")}
    missing = [t for t, p in tools.items() if p is None]
    if missing:
        raise FlexjointError(f"the MCU builds need {', '.join(missing)} (the Cortex-M toolchain with newlib and "
                             "QEMU: `make embedded-deps`, or apt-get install gcc-arm-none-eabi libnewlib-arm-none-eabi "
                             "qemu-system-arm); --host-only compares the host builds alone")
    v = subprocess.run([tools["arm-none-eabi-gcc"], "--version"], capture_output=True, text=True).stdout
    q = subprocess.run([tools["qemu-system-arm"], "--version"], capture_output=True, text=True).stdout
    return {"arm-none-eabi-gcc": v.splitlines()[0] if v else "?", "qemu": q.splitlines()[0] if q else "?"}


# ---------------------------------------------------------------------------------------------- the vectors
def write_input(path: Path, trace: dict) -> Path:
    """The runner's input file: "FJUI", version 1, n_params, n_steps, 12; env; params; rows of 12 float64."""
    rows = np.ascontiguousarray(trace["inputs"], dtype="<f8")
    params = np.asarray(trace["params"], dtype="<f8")
    head = b"FJUI" + struct.pack("<4I", 1, len(params), rows.shape[0], rows.shape[1])
    Path(path).write_bytes(head + np.asarray(trace["env"], dtype="<f8").tobytes() + params.tobytes()
                           + rows.tobytes())
    return Path(path)


def read_output(path: Path):
    """(rows n x 13 float64, state bytes n x state_bytes) of a runner's output file."""
    b = Path(path).read_bytes()
    if b[:4] != b"FJUO":
        raise FlexjointError(f"{path}: not a user-runner output (magic {b[:4]!r})")
    ver, n, nf, sb = struct.unpack_from("<4I", b, 4)
    rec = nf * 8 + sb + (8 - sb % 8) % 8
    rows, states = np.empty((n, nf)), []
    for k in range(n):
        off = 20 + k * rec
        rows[k] = np.frombuffer(b, "<f8", nf, off)
        states.append(b[off + nf * 8: off + nf * 8 + sb])
    return rows, states


# ---------------------------------------------------------------------------------------------- building, running
def _tu(code: str, label: str, name: str, extra: str = "") -> str:
    lab = label.replace("\\", "\\\\").replace('"', '\\"')
    return f'#line 1 "{lab}"\n{code}\n#line 1 "<flexjoint runner of {name}>"\n#define FJC_USER_NAME {name}\n{extra}'


def _run(cmd: List[str], what: str, cwd: Optional[Path] = None, timeout: float = 600.0):
    p = subprocess.run([str(c) for c in cmd], cwd=cwd, capture_output=True, text=True, timeout=timeout,
                       env=_c_env())
    if p.returncode != 0:
        raise ControllerError(f"{what} failed ({p.returncode}):\n    " + "\n    ".join(
            (p.stderr or p.stdout).strip().splitlines()[:15]))
    return p


def _c_env() -> dict:
    import os

    return dict(os.environ, LC_ALL="C", LANG="C")


def host_runner(code: str, label: str, name: str, precision: str, work: Path) -> Path:
    """The vector runner with the file, for the host (its C compiler, -O2, C99, as embedded/check.py's host
    runners), in ``precision``, linked with the controller library's sources of that precision."""
    work.mkdir(parents=True, exist_ok=True)
    comp = find_compiler()
    tu = work / "runner.c"
    tu.write_text(_tu(code, label, name, f'#include "{EMBEDDED_DIR / "fjc_user_runner.c"}"\n'))
    fl = ["-std=c99", "-O2", "-fno-math-errno", "-Wall", "-Wextra", f"-I{CTRL_DIR}", f"-I{EMBEDDED_DIR}"]
    if precision == "float":
        fl += F32[:1] + USER_F32_ERRORS
    exe = work / "runner"
    _run([comp.path, *fl, str(tu), *sorted(CTRL_DIR.glob("*.c")), "-lm", "-o", str(exe)],
         f"compiling {label} with the vector runner for the host ({precision})")
    return exe


def run_host(exe: Path, vin: Path, vout: Path) -> dict:
    p = _run([exe, vin, vout], f"the host runner {exe.parent.name}")
    return dict(path=vout, stats=parse_stats(p.stdout))


def parse_stats(stdout: str) -> dict:
    line = next((ln for ln in stdout.splitlines() if ln.startswith("fjc_runner ")), "")
    kv = dict(x.split("=", 1) for x in line.split()[1:])
    if "error" in kv or not kv:
        raise FlexjointError(f"the vector runner failed: {stdout.strip()!r}")
    return kv


def _cross_flags(target: str) -> List[str]:
    return COMMON + CPU[target] + (F32 if TARGETS[target][1] else [])


def cross_runner(code: str, label: str, name: str, target: str, work: Path) -> Path:
    """The runner with the file and the controller library for ``target``, bare metal on QEMU's MPS2 board."""
    work.mkdir(parents=True, exist_ok=True)
    fl = _cross_flags(target) + [f"-I{CTRL_DIR}", f"-I{EMBEDDED_DIR}"]
    objs = []
    for src in sorted(CTRL_DIR.glob("*.c")):  # the library as embedded/Makefile builds it (warnings are errors)
        o = work / (src.stem + ".o")
        _run(["arm-none-eabi-gcc", *fl, *(["-Werror"] if TARGETS[target][1] else []), "-c", src, "-o", o],
             f"cross-compiling {src.name} for {target}")
        objs.append(o)
    tu = work / "runner.c"
    tu.write_text(_tu(code, label, name, f'#include "{EMBEDDED_DIR / "fjc_user_runner.c"}"\n'))
    uo = work / "runner.o"
    _run(["arm-none-eabi-gcc", *fl, *(USER_F32_ERRORS if TARGETS[target][1] else []), "-DFJC_RUNNER_MCU", "-c", tu,
          "-o", uo], f"cross-compiling {label} for {target}", cwd=work)
    so = work / "startup.o"
    _run(["arm-none-eabi-gcc", *fl, "-c", EMBEDDED_DIR / "startup.c", "-o", so], f"startup for {target}")
    elf = work / "runner.elf"
    _run(["arm-none-eabi-gcc", *CPU[target], "--specs=nano.specs", "--specs=rdimon.specs", "-nostartfiles", "-T",
          EMBEDDED_DIR / "mps2.ld", "-Wl,--gc-sections", uo, so, *objs, "-lm", "-o", elf],
         f"linking the runner for {target}")
    return elf


def run_qemu(target: str, elf: Path, vin: Path, timeout: float) -> dict:
    """One replay on the emulated MCU (semihosting; -icount shift=0: one instruction per ns of virtual time)."""
    board = TARGETS[target][0]
    with tempfile.TemporaryDirectory(prefix="flexjoint-qemu-") as d:
        shutil.copyfile(vin, Path(d) / "fjc_in.bin")
        try:
            r = subprocess.run(["qemu-system-arm", "-M", board, "-nographic", "-monitor", "none", "-serial", "none",
                                "-semihosting-config", "enable=on,target=native", "-icount", "shift=0", "-kernel",
                                str(elf)], cwd=d, capture_output=True, text=True, timeout=timeout)
        except subprocess.TimeoutExpired:
            raise FlexjointError(f"QEMU {board} did not finish the replay within {timeout:g} s") from None
        if r.returncode != 0:
            raise FlexjointError(f"QEMU {board} exited with {r.returncode}: {r.stdout.strip()} {r.stderr.strip()}")
        stats = parse_stats(r.stdout)
        out = elf.parent / "qemu.out.bin"
        shutil.copyfile(Path(d) / "fjc_out.bin", out)
    ticks = int(stats["ticks_step"]) - int(stats["ticks_empty"])
    per_tick = int(stats["cal_instr"]) / int(stats["ticks_cal"])
    stats["instr_per_step"] = ticks * per_tick / int(stats["n"])
    return dict(path=out, stats=stats)


_SIZE_MAIN = """
static volatile fjc_real fj_v_in = FJC_R(0.25);
static volatile int fj_v_out;
int main(void);
int main(void) {
#ifndef FJ_SIZE_NONE
    static FJC_UR_P p;
    static FJC_UR_C c;
    static FJC_UR_S s;
    static fjc_user_env e;
    fjc_meas m;
    fjc_user_out o;
    fjc_real *f = (fjc_real *)(void *)&m, *pf = (fjc_real *)(void *)&p, *ef = (fjc_real *)(void *)&e;
    for (unsigned i = 0; i < sizeof m / sizeof(fjc_real); ++i) f[i] = fj_v_in;
    for (unsigned i = 0; i < sizeof p / sizeof(fjc_real); ++i) pf[i] = fj_v_in;
    for (unsigned i = 0; i < sizeof e / sizeof(fjc_real); ++i) ef[i] = fj_v_in;
    if (FJC_UR_INIT(&p, &c, &e) != FJC_OK) return 1;
    FJC_UR_RESET(&p, &c, &s, &m);
    memset(&o, 0, sizeof o);
    FJC_UR_STEP(&p, &c, &s, &m, &o);
    fj_v_out = o.s[0] + (int)o.u_q + (int)o.duty[0];
#endif
    return 0;
}
"""


def flash_bytes(code: str, label: str, name: str, target: str, work: Path) -> int:
    """text + data of the smallest program calling init, reset and step minus that of the empty one (the
    controller's code and constants with every library function it pulls in, docs/embedded.md §2)."""
    fl = _cross_flags(target) + [f"-I{CTRL_DIR}", "-DFJC_SIZE_ONLY"]
    objs = sorted(work.glob("fjc_*.o"))
    macros = "".join(f"#define FJC_UR_{k} {name}_{v}\n" for k, v in
                     (("P", "params"), ("C", "coeffs"), ("S", "state"), ("INIT", "init"), ("RESET", "reset"),
                      ("STEP", "step")))
    sizes = {}
    for which in ("none", "ctrl"):
        src = work / f"size_{which}.c"
        body = _tu(code, label, name, "#include <string.h>\n" + macros + _SIZE_MAIN)
        src.write_text(("#define FJ_SIZE_NONE\n" if which == "none" else "") + body)
        elf = work / f"size_{which}.elf"
        _run(["arm-none-eabi-gcc", *fl, "--specs=nano.specs", "--specs=nosys.specs", "-nostartfiles", "-T",
              EMBEDDED_DIR / "mps2.ld", "-Wl,--gc-sections", src, EMBEDDED_DIR / "startup.c", *objs, "-lm", "-o", elf],
             f"the size program of {label} for {target}", cwd=work)
        out = _run(["arm-none-eabi-size", elf], "arm-none-eabi-size").stdout.splitlines()[1].split()
        sizes[which] = int(out[0]) + int(out[1])
    return sizes["ctrl"] - sizes["none"]


def stack_bytes(work: Path, name: str, float_build: bool) -> Optional[int]:
    """The step function's frame (-fstack-usage of the runner's object; the step is its own function there)."""
    su = work / "runner.su"
    if not su.is_file():
        return None
    m = re.search(rf":{name}_step\t(\d+)\t", su.read_text())
    return int(m.group(1)) if m else None


# ---------------------------------------------------------------------------------------------- comparing
def _ulps(a: np.ndarray, b: np.ndarray, float_build: bool) -> float:
    dt = np.float32 if float_build else np.float64
    ra, rb = a.astype(dt), b.astype(dt)
    sp = np.spacing(np.maximum(np.abs(ra), np.finfo(dt).tiny)).astype(np.float64)
    d = np.abs(ra.astype(np.float64) - rb.astype(np.float64)) / sp
    return float(np.max(d)) if d.size else 0.0


def compare_rows(ref, got, output: str, float_build: bool, ref_states=None, got_states=None) -> dict:
    """Agreement of two replays (rows of OUT_FIELDS): bit-identical outputs the engine takes and diagnostics,
    state bytes; the switching agreement; the largest difference in ulps of each taken continuous output."""
    cols = list(TAKEN[output]) + list(DIAG)
    a, b = np.asarray(ref)[:, cols], np.asarray(got)[:, cols]
    same = bool(np.array_equal(a, b, equal_nan=True))
    res = dict(outputs_bit_identical=same,
               max_ulps={OUT_FIELDS[c]: _ulps(np.asarray(ref)[:, c], np.asarray(got)[:, c], float_build)
                         for c in cols if c > 3},
               max_abs={OUT_FIELDS[c]: float(np.max(np.abs(np.asarray(ref)[:, c] - np.asarray(got)[:, c])))
                        for c in cols},
               scale={OUT_FIELDS[c]: float(np.max(np.abs(np.asarray(ref)[:, c]))) for c in cols})
    if output == "switch":
        res["switch_agreement"] = float(np.mean(np.asarray(ref)[:, :3] == np.asarray(got)[:, :3]))
    if ref_states is not None and got_states is not None:
        res["state_bit_identical"] = ref_states == got_states
    ok = same and res.get("state_bit_identical", True)
    res["verdict"] = "bit for bit" if ok else "differs"
    return res


def compare(trace: dict, runs: dict, output: str, targets) -> dict:
    hd, hd_s = read_output(runs["host_double"]["path"])
    hf, hf_s = read_output(runs["host_float"]["path"])
    comps = {"host_double": compare_rows(trace["outputs"], hd, output, False, trace["states"], hd_s),
             "host_float_vs_double": compare_rows(hd, hf, output, True)}
    comps["host_float_vs_double"]["verdict"] = ("bit for bit" if comps["host_float_vs_double"]["outputs_bit_identical"]
                                                else "float rounding")
    costs = {}
    for t in targets:
        fl = TARGETS[t][1]
        ref, ref_s = (hf, hf_s) if fl else (hd, hd_s)
        got, got_s = read_output(runs[t]["path"])
        comps[t] = compare_rows(ref, got, output, fl, ref_s, got_s)
        st = runs[t]["stats"]
        ram = int(st["params_bytes"]) + int(st["coeffs_bytes"]) + int(st["state_bytes"])
        ins = float(st["instr_per_step"])
        costs[t] = dict(description=TARGETS[t][2], instr_per_step=ins, flash=runs[t]["flash"], ram=ram,
                        stack=runs[t]["stack"], cpi=CPI[t], mhz_at_period=None)
    period = trace["env"][0]
    for t, c in costs.items():
        c["mhz_at_period"] = c["instr_per_step"] * c["cpi"] / period / 1e6
    return dict(comparisons=comps, costs=costs)


def markdown(rep: dict) -> str:
    cmp = rep["comparisons"]
    period = rep["period"]
    lines = [f"# {rep['controller']} ({rep['source']}) on emulated MCUs", "",
             f"Scenario {rep['scenario']!r}, joint {rep['joint']}: {rep['steps']} steps of the controller "
             f"({rep['output']} output, period {period * 1e6:g} us = {rep['samples_per_step']} samples), replayed "
             "from the simulation's golden vectors.", "",
             "| comparison | result | largest difference |", "|---|---|---|"]
    names = {"host_double": "host double build vs the simulation",
             "host_float_vs_double": "host float build vs host double build"}
    for t in rep["costs"]:
        names[t] = f"{t} ({'float' if TARGETS[t][1] else 'double'}) on QEMU vs host {'float' if TARGETS[t][1] else 'double'}"
    for k, v in cmp.items():
        if k == "host_float_vs_double":  # float rounding: the difference against each output's range
            extra = [f"{f} {d:.3g} (of max {v['scale'][f]:.3g})" for f, d in v["max_abs"].items() if d]
        else:
            extra = [f"{f} {u:g} ulp" for f, u in v["max_ulps"].items() if u]
        if "switch_agreement" in v:
            extra.insert(0, f"switching agreement {v['switch_agreement']:.4%}")
        state = "" if "state_bit_identical" not in v else (", state bit for bit" if v["state_bit_identical"]
                                                            else ", state differs")
        lines.append(f"| {names.get(k, k)} | {v['verdict']}{state} | {', '.join(extra) or '0'} |")
    if rep["costs"]:
        lines += ["", "| target | instructions per step | flash [B] | RAM [B] | stack [B] | CPI (assumed) | "
                      f"MHz for the period {period * 1e6:g} us |", "|---|---|---|---|---|---|---|"]
        for t, c in rep["costs"].items():
            lines.append(f"| {t}: {c['description']} | {c['instr_per_step']:.0f} | {c['flash']} | {c['ram']} | "
                         f"{c['stack'] if c['stack'] is not None else '?'} | {c['cpi']} | {c['mhz_at_period']:.2f} |")
        lines += ["", f"Tools: {rep['tools']['arm-none-eabi-gcc']}; {rep['tools']['qemu']}. Instructions per step: "
                      "QEMU under -icount shift=0, SysTick around the replay minus the same loop calling an empty "
                      "step (docs/embedded.md §2); the MHz figure assumes the CPI shown."]
    return "\n".join(lines) + "\n"
