"""Replays the golden vectors (tests/vectors/) through the controller builds and compares (docs/embedded.md §4).

    python embedded/check.py [--qemu] [--out build/embedded/report.md]

Host: the vector runner (embedded/fjc_runner.c) compiled by the host C compiler in double and in float precision.
With ``--qemu``: the cross-compiled runners of embedded/Makefile (``make -C embedded`` first) on QEMU's MPS2 boards,
m4f (Cortex-M4F, float) on mps2-an386, m7 (Cortex-M7, double) and m7f (Cortex-M7, float) on mps2-an500, under
``-icount shift=0`` (one instruction = 1 ns of virtual time) so that the runner's SysTick readings count
instructions. Writes a markdown report (agreement, instructions per step, flash, RAM, stack, the symbol checks)
and ``report.json`` beside it. tests/test_embedded.py uses the same functions.
"""

from __future__ import annotations

import argparse
import json
import os
import re
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
CTRL = ROOT / "csrc" / "ctrl"
VECTORS = ROOT / "tests" / "vectors"
BUILD = ROOT / "build" / "embedded"
try:
    from flexjoint.studies import vectors as V
except ImportError:  # run from a checkout without the package installed: the developer build in src/ (make dev)
    sys.path.insert(0, str(ROOT / "src"))
    from flexjoint.studies import vectors as V

#: target -> (QEMU board, float build, description)
TARGETS = {
    "m4f": ("mps2-an386", True, "Cortex-M4F, single precision (fpv4-sp-d16, hard float), QEMU mps2-an386"),
    "m7": ("mps2-an500", False, "Cortex-M7, double precision (fpv5-d16, hard float), QEMU mps2-an500"),
    "m7f": ("mps2-an500", True, "Cortex-M7, single precision (fpv5-d16, hard float), QEMU mps2-an500"),
}
#: the sources each controller needs (docs/embedded.md §1)
SOURCES = {"pd": ("fjc_pd", "fjc_switching"), "dsmc": ("fjc_dsmc", "fjc_switching"),
           "sme": ("fjc_sme", "fjc_switching"), "diff": ("fjc_diff",)}
STEP_FN = {"pd": "fjc_pd_step", "dsmc": "fjc_dsmc_step", "sme": "fjc_sme_step"}
#: the float libm functions an MCU float build may call (anything else undefined is a defect)
FLOAT_LIBM = {"fabsf", "powf", "sqrtf", "sinf", "cosf", "tanhf", "floorf", "expf", "logf", "atan2f"}
CPI = {"m4f": 1.5, "m7": 1.2, "m7f": 1.2}  # assumed cycles per instruction (docs/embedded.md §2)


def host_runner(float_build: bool, out_dir: Path = BUILD / "host", maxn: int = 1 << 20) -> Path:
    """Compile the vector runner for the host (cc, -O2 -std=c99, no FMA contraction) in one precision."""
    out_dir.mkdir(parents=True, exist_ok=True)
    exe = out_dir / ("fjc_runner_float" if float_build else "fjc_runner_double")
    srcs = [ROOT / "embedded" / "fjc_runner.c"] + [CTRL / f"{s}.c" for s in ("fjc_pd", "fjc_dsmc", "fjc_sme",
                                                                            "fjc_switching")]
    cmd = [os.environ.get("CC", "cc"), "-std=c99", "-O2", "-fno-math-errno", "-Wall", "-Wextra", "-Werror",
           f"-I{CTRL}", f"-DFJC_RUNNER_MAXN={maxn}", *(["-DFJC_SINGLE_PRECISION", "-Wdouble-promotion",
                                                         "-Wfloat-conversion"] if float_build else []),
           *map(str, srcs), "-lm", "-o", str(exe)]
    subprocess.run(cmd, check=True, capture_output=True, text=True)
    return exe


def parse_stats(stdout: str) -> dict:
    line = next((ln for ln in stdout.splitlines() if ln.startswith("fjc_runner ")), "")
    kv = dict(x.split("=", 1) for x in line.split()[1:])
    if "error" in kv or not kv:
        raise RuntimeError(f"runner failed: {stdout!r}")
    return kv


def run_host(exe: Path, inp: Path, out: Path):
    r = subprocess.run([str(exe), str(inp), str(out)], capture_output=True, text=True, check=True)
    return V.read_output(out), parse_stats(r.stdout)


def run_qemu(target: str, inp: Path, timeout: float = 120.0):
    """One vector on the emulated MCU: the runner reads fjc_in.bin and writes fjc_out.bin in QEMU's working
    directory (semihosting). Returns (outputs, stats with instr_per_step)."""
    board = TARGETS[target][0]
    elf = BUILD / target / "fjc_runner.elf"
    with tempfile.TemporaryDirectory(prefix="fjc_qemu_") as d:
        shutil.copyfile(inp, Path(d) / "fjc_in.bin")
        r = subprocess.run(["qemu-system-arm", "-M", board, "-nographic", "-monitor", "none", "-serial", "none",
                            "-semihosting-config", "enable=on,target=native", "-icount", "shift=0",
                            "-kernel", str(elf)], cwd=d, capture_output=True, text=True, timeout=timeout)
        if r.returncode != 0:
            raise RuntimeError(f"qemu {board} {elf.name} exited {r.returncode}: {r.stdout} {r.stderr}")
        stats = parse_stats(r.stdout)
        out = V.read_output(Path(d) / "fjc_out.bin").copy()
    ticks = int(stats["ticks_step"]) - int(stats["ticks_empty"])
    stats["instr_per_tick"] = int(stats["cal_instr"]) / int(stats["ticks_cal"])
    stats["instr_per_step"] = ticks * stats["instr_per_tick"] / int(stats["n"])
    return out, stats


def tool(name: str) -> str:
    return shutil.which(name) or ""


def undefined_symbols(target: str, ctrl: str) -> set:
    objs = [str(BUILD / target / f"{s}.o") for s in SOURCES[ctrl]]
    out = subprocess.run(["arm-none-eabi-nm", "-u", *objs], capture_output=True, text=True, check=True).stdout
    defined = set(defined_symbols(target, ctrl))
    return {ln.split()[-1] for ln in out.splitlines() if ln.strip().startswith("U ")} - defined


def defined_symbols(target: str, ctrl: str) -> list:
    objs = [str(BUILD / target / f"{s}.o") for s in SOURCES[ctrl]]
    out = subprocess.run(["arm-none-eabi-nm", "--defined-only", *objs], capture_output=True, text=True,
                         check=True).stdout
    return [ln.split()[-1] for ln in out.splitlines() if re.match(r"^[0-9a-f]+ [TDRB] ", ln)]


def flash_bytes(target: str, ctrl: str) -> int:
    """text + data of the smallest program using the controller minus that of the empty program."""
    def size(name):
        out = subprocess.run(["arm-none-eabi-size", str(BUILD / target / name)], capture_output=True, text=True,
                             check=True).stdout.splitlines()[1].split()
        return int(out[0]) + int(out[1])
    return size(f"size_{ctrl}.elf") - size("size_none.elf")


def stack_bytes(target: str, ctrl: str) -> int:
    """Stack of one step: the step function's frame plus the switching law's (from -fstack-usage)."""
    total = 0
    for src, fn in ((SOURCES[ctrl][0], STEP_FN[ctrl]), ("fjc_switching", "fjc_switching_law")):
        text = (BUILD / target / f"{src}.su").read_text()
        name = fn.replace("fjc_", "fjcf_") if TARGETS[target][1] else fn
        m = re.search(rf":{name}\t(\d+)\t", text)
        total += int(m.group(1)) if m else 0
    return total


def compare_all(qemu: bool) -> dict:
    idx = V.load_index(VECTORS)
    hosts = {fl: host_runner(fl) for fl in (False, True)}
    rep = dict(cases=[], targets={})
    with tempfile.TemporaryDirectory(prefix="fjc_host_") as d:
        for c in idx["cases"]:
            inp, ref = VECTORS / c["input"], V.read_output(VECTORS / c["reference"])
            h = {fl: run_host(hosts[fl], inp, Path(d) / f"{c['name']}_{int(fl)}.bin")[0] for fl in (False, True)}
            row = dict(name=c["name"], controller=c["controller"],
                       host_double_vs_reference=V.compare(ref, h[False], False),
                       host_float_vs_double=V.compare(ref, h[True], True))
            if qemu:
                for t, (board, fl, _) in TARGETS.items():
                    got, st = run_qemu(t, inp)
                    cmp = V.compare(h[fl][:, :7], got[:, :7], fl)
                    cmp["state_bit_identical"] = bool((h[fl][:, 7:] == got[:, 7:]).all())
                    cmp["outputs_bit_identical"] = bool((h[fl] == got).all())
                    row[t] = dict(vs_host=cmp, instr_per_step=st["instr_per_step"],
                                  state_bytes=int(st["state_bytes"]))
            rep["cases"].append(row)
    if qemu:
        for t, (_, fl, desc) in TARGETS.items():
            tr = dict(description=desc, controllers={})
            for ctrl in ("pd", "dsmc", "sme"):
                undef = sorted(undefined_symbols(t, ctrl))
                rows = [r[t] for r in rep["cases"] if r["controller"] == ctrl]
                ins = max(r["instr_per_step"] for r in rows)
                tr["controllers"][ctrl] = dict(
                    flash=flash_bytes(t, ctrl), ram=rows[0]["state_bytes"], stack=stack_bytes(t, ctrl),
                    instr_per_step_max=ins, instr_per_step_min=min(r["instr_per_step"] for r in rows),
                    undefined=undef, cpi=CPI[t], mhz_1us=ins * CPI[t] / 1e-6 / 1e6, mhz_50us=ins * CPI[t] / 50e-6 / 1e6)
            tr["aeabi_d"] = sorted({s for ctrl in SOURCES for s in undefined_symbols(t, ctrl) if s.startswith("__aeabi_d")})
            rep["targets"][t] = tr
    return rep


def long_agreement(n_samples: int = 100_000) -> dict:
    """Float vs double switching agreement on long windows: the first ``n_samples`` samples of both joints of all 18
    paper runs (cases a, b, c; k = 10 000 and 1 000), replayed through the host builds. Also checks that the host
    double build reproduces the simulator on every one of them. Returns per controller (agree, total) and the runs."""
    hosts = {fl: host_runner(fl) for fl in (False, True)}
    per, runs = {}, []
    with tempfile.TemporaryDirectory(prefix="fjc_long_") as d:
        for ctrl in V.CONTROLLERS:
            for case in V.CASES:
                for k in (10000.0, 1000.0):
                    idx = V.write_vectors(d, n_samples=n_samples, controllers=[ctrl], cases=[case],
                                          stiffness=[k], joints=[1, 2])
                    for c in idx["cases"]:
                        ref = V.read_output(Path(d) / c["reference"])
                        g64 = run_host(hosts[False], Path(d) / c["input"], Path(d) / "o64.bin")[0]
                        g32 = run_host(hosts[True], Path(d) / c["input"], Path(d) / "o32.bin")[0]
                        same = int((g32[:, :3] == ref[:, :3]).sum())
                        a = per.setdefault(ctrl, [0, 0])
                        a[0] += same
                        a[1] += ref[:, :3].size
                        runs.append(dict(name=c["name"], double_bit_identical=bool((g64[:, :7] == ref).all()),
                                         float_agreement=same / ref[:, :3].size))
    return dict(per_controller={c: dict(agree=a, total=n, fraction=a / n) for c, (a, n) in per.items()}, runs=runs)


def markdown(rep: dict) -> str:
    lines = ["| vector | host double = reference | float vs double: switching agreement | "
             + " | ".join(f"{t} vs host: switching, max ulps, bit-identical" for t in rep["targets"]) + " |",
             "|---|---|---|" + "---|" * len(rep["targets"])]
    for r in rep["cases"]:
        hd = r["host_double_vs_reference"]
        ok = hd["switch_agreement"] == 1.0 and max(hd["max_ulps"].values()) == 0.0
        cells = [r["name"], "yes" if ok else "NO", f"{r['host_float_vs_double']['switch_agreement']:.4%}"]
        for t in rep["targets"]:
            c = r[t]["vs_host"]
            cells.append(f"{c['switch_agreement']:.2%}, {max(c['max_ulps'].values()):g}, "
                         f"{'yes' if c['outputs_bit_identical'] else 'no'}")
        lines.append("| " + " | ".join(cells) + " |")
    for t, tr in rep["targets"].items():
        lines += ["", f"**{t}** ({tr['description']}); double helpers called: {tr['aeabi_d'] or 'none'}", "",
                  "| controller | flash [B] | RAM [B] | stack [B] | instructions per step | CPI | MHz for 1 µs | "
                  "MHz for 50 µs | undefined symbols |", "|---|---|---|---|---|---|---|---|---|"]
        for ctrl, v in tr["controllers"].items():
            lines.append(f"| {ctrl} | {v['flash']} | {v['ram']} | {v['stack']} | {v['instr_per_step_min']:.0f}-"
                         f"{v['instr_per_step_max']:.0f} | {v['cpi']} | {v['mhz_1us']:.0f} | {v['mhz_50us']:.1f} | "
                         f"{', '.join(v['undefined']) or '-'} |")
    return "\n".join(lines) + "\n"


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--qemu", action="store_true", help="also run the cross-compiled runners on QEMU")
    p.add_argument("--long", type=int, default=0, metavar="N",
                   help="also the float vs double agreement on the first N samples of the 18 paper runs (host)")
    p.add_argument("--out", default=str(BUILD / "report.md"))
    a = p.parse_args(argv)
    rep = compare_all(a.qemu)
    if a.long:
        rep["long"] = long_agreement(a.long)
        print(json.dumps(rep["long"]["per_controller"], indent=1))
        bad = [r["name"] for r in rep["long"]["runs"] if not r["double_bit_identical"]]
        print("host double build reproduces the simulator on every long window" if not bad else f"DIFFERS: {bad}")
    out = Path(a.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    text = markdown(rep) if a.qemu else json.dumps(rep["cases"], indent=1)
    out.write_text(text)
    out.with_suffix(".json").write_text(json.dumps(rep, indent=1))
    print(text)
    return 0


if __name__ == "__main__":
    sys.exit(main())
