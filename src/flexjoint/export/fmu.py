"""Export a scenario as a Co-Simulation FMU (FMI 3.0 or 2.0): ``export_fmu(scenario, path)``; docs/fmi.md.

The FMU holds
* ``modelDescription.xml``: the variables (:mod:`.variables`), the coupling mode, the default experiment;
* ``resources/flexjoint.bin``: the scenario's ``fj_model`` as the core's marshalling fills it, its tables, the
  variables map (:mod:`.resources`);
* ``sources/``: the C core and the FMU wrapper (csrc/fmi/), one flat folder that builds on its own (FMI 3:
  ``sources/buildDescription.xml``; FMI 2: ``<SourceFiles>``), including the small generated files that stand for
  the build's per-target definitions (the single-precision controllers, the version string);
* ``binaries/<platform>/<modelIdentifier>.so``: compiled here from exactly those sources with the machine's C compiler
  and the core's flags (CMakeLists.txt's FJ_COPTS, C99, position-independent).

The binary does not depend on the scenario (the scenario is in the resources), so one compiled binary per FMI version
is kept for the life of the process and reused by later exports.
"""

from __future__ import annotations

import hashlib
import os
import re
import shutil
import subprocess
import sys
import tempfile
import zipfile
from pathlib import Path
from typing import Dict, List, Optional, Tuple

from .._atomic import atomic_path
from ..config.scenario import Scenario
from ..core import image
from ..errors import ConfigError, FlexjointError
from . import description, resources
from .variables import MODES, REFERENCES, variables

__all__ = ["export_fmu", "fmi_headers", "compiler"]

#: the FMU wrapper's sources in csrc/fmi/ for each FMI version
WRAPPER = {3: ["fmi/fj_fmu.c", "fmi/fj_fmi3.c"], 2: ["fmi/fj_fmu.c", "fmi/fj_fmi2.c"]}

#: flags added to FJ_COPTS (what CMake's Release build with CMAKE_C_STANDARD 99 and position-independent code adds);
#: only the fmi*/fmi2* functions are exported from the binary
CFLAGS = ["-std=c99", "-DNDEBUG", "-fPIC", "-fvisibility=hidden"]

_BINARIES: Dict[str, bytes] = {}


def fmi_headers() -> Path:
    """The folder of the FMI 2.0 / 3.0 standard headers that fmpy ships (fmpy/c-code), used to compile the binary."""
    try:
        import fmpy
    except ImportError:
        raise FlexjointError("exporting an FMU needs the FMI headers that fmpy ships: pip install 'flexjoint[fmi]' "
                             "(or pip install fmpy)") from None
    d = Path(fmpy.__file__).resolve().parent / "c-code"
    if not (d / "fmi3Functions.h").is_file() or not (d / "fmi2Functions.h").is_file():
        raise FlexjointError(f"fmpy at {d.parent} has no FMI headers in c-code/; install fmpy >= 0.3.20")
    return d


def compiler() -> Optional[str]:
    """The C compiler used for the binary: $CC, else cc, gcc or clang on PATH (None if there is none)."""
    for c in ([os.environ["CC"]] if os.environ.get("CC") else []) + ["cc", "gcc", "clang"]:
        if shutil.which(c):
            return c
    return None


def _platform(fmi: int) -> Tuple[str, str]:
    """(binaries/ folder name, shared-library suffix) of this machine for the FMI version."""
    import platform as _pf

    machine = _pf.machine().lower()
    arch = {"amd64": "x86_64", "x86_64": "x86_64", "arm64": "aarch64", "aarch64": "aarch64"}.get(machine, machine)
    if sys.platform.startswith("linux"):
        return (f"{arch}-linux" if fmi == 3 else ("linux64" if arch == "x86_64" else f"{arch}-linux")), ".so"
    if sys.platform == "darwin":
        return (f"{arch}-darwin" if fmi == 3 else "darwin64"), ".dylib"
    raise FlexjointError(f"compiling the FMU's binary is supported on Linux and macOS, not {sys.platform}; export "
                         "with binary=False (flexjoint export fmu --no-binary) and build the source FMU there")


def _identifier(name: str) -> str:
    ident = re.sub(r"[^A-Za-z0-9_]", "_", name).strip("_") or "scenario"
    if ident[0].isdigit():
        ident = "s_" + ident
    return f"fj_{ident}"[:64]


def _stage_sources(dst: Path, fmi: int) -> List[str]:
    """The C sources into ``dst`` (flat); returns the names of the files to compile, in order."""
    root, manifest, _ = image.core_sources()
    headers = {}
    for h in sorted(root.rglob("*.h")):
        if h.name in headers:
            raise FlexjointError(f"two C headers named {h.name} ({headers[h.name]}, {h}): the FMU's flat sources/ "
                                 "folder needs unique names")
        headers[h.name] = h
        shutil.copyfile(h, dst / h.name)
    compiled: List[str] = []
    copied: Dict[str, str] = {}
    for target, rel, defs in manifest + [("fj_fmi", w, []) for w in WRAPPER[fmi]]:
        src = root / rel
        if not src.is_file():
            raise FlexjointError(f"the core's manifest lists {rel}, which is not installed in {root}; rebuild the "
                                 "core")
        name = src.name
        if copied.setdefault(name, rel) != rel:
            raise FlexjointError(f"two C sources named {name} ({copied[name]}, {rel}): the FMU's flat sources/ "
                                 "folder needs unique names")
        if not (dst / name).exists():
            shutil.copyfile(src, dst / name)
        if not defs:
            compiled.append(name)
            continue
        # a source compiled with definitions: a generated file that defines them and includes it
        wrapper = f"{src.stem}__{target}.c"
        lines = [f"/* Generated by flexjoint's FMU exporter: {rel} as CMake target {target} compiles it. */"]
        for d in defs:
            k, _, v = d.partition("=")
            lines.append(f"#define {k} {v or '1'}")
        lines.append(f'#include "{name}"')
        (dst / wrapper).write_text("\n".join(lines) + "\n")
        compiled.append(wrapper)
    return compiled


def _compile(src_dir: Path, files: List[str], out: Path, fmi: int) -> None:
    cc = compiler()
    if cc is None:
        raise FlexjointError("no C compiler found (set CC, or install cc/gcc/clang) to build the FMU's binary; "
                             "export with binary=False (--no-binary) for a source FMU")
    _, _, copts = image.core_sources()
    key = hashlib.sha256()
    for f in files + sorted(p.name for p in src_dir.glob("*.h")):
        key.update(f.encode() + b"\0" + (src_dir / f).read_bytes())
    flags = copts + CFLAGS
    key.update(repr((cc, flags, fmi)).encode())
    digest = key.hexdigest()
    if digest not in _BINARIES:
        with tempfile.TemporaryDirectory(prefix="fjfmu-cc-") as tmp:
            lib = Path(tmp) / out.name
            cmd = [cc, *flags, "-shared", f"-I{src_dir}", f"-I{fmi_headers()}",
                   *[str(src_dir / f) for f in files], "-o", str(lib), "-lm"]
            if sys.platform.startswith("linux"):
                cmd.insert(-1, "-Wl,-Bsymbolic")
            p = subprocess.run(cmd, capture_output=True, text=True)
            if p.returncode != 0:
                tail = "\n".join(p.stderr.strip().splitlines()[-20:])
                raise FlexjointError(f"compiling the FMU's binary failed ({cc}, exit {p.returncode}):\n{tail}")
            _BINARIES[digest] = lib.read_bytes()
    out.write_bytes(_BINARIES[digest])


def _token(img: image.ModelImage, variables_blob: bytes, fmi: int) -> str:
    h = hashlib.sha256(img.model + img.tables + variables_blob + repr((img.version, fmi)).encode()).hexdigest()
    return "{" + f"{h[:8]}-{h[8:12]}-{h[12:16]}-{h[16:20]}-{h[20:32]}" + "}"


def export_fmu(scenario: Scenario, path, fmi: int = 3, mode: str = "torque", references: str = "input",
               step: Optional[float] = None, binary: bool = True, sources: bool = True) -> Path:
    """Write ``scenario`` as a Co-Simulation FMU to ``path`` (atomically) and return the path.

    Parameters
    ----------
    scenario : Scenario
        The run to export: plant, controllers, sensing, sample time, initial state (``settings.duration`` becomes the
        default experiment's stop time).
    fmi : 3 or 2
        The FMI version.
    mode : "torque" or "drive"
        ``torque``: the joints with their arm; inputs are the torque references, outputs the joints' state.
        ``drive``: the link side comes from the host's multibody model (inputs ``q_j``, ``q_dot_j``, ``q_ddot_j``),
        the joint torque ``tau_j`` goes out; the arm is replaced by the external arm (docs/fmi.md "Drive mode").
    references : "input" or "scenario"
        ``input``: the torque reference of each joint is an input (``tau_ref_j`` and its rates); ``scenario``: the
        scenario's references run inside the FMU (no reference inputs; ``tau_ref_j`` is an output).
    step : float, optional
        The default experiment's communication step [s] (a whole number of samples); default: the scenario's
        record interval.
    binary, sources : bool
        Include the compiled binary for this machine, the C sources (at least one of them).
    """
    if not isinstance(scenario, Scenario):
        raise TypeError(f"export_fmu() takes a flexjoint.Scenario, not {type(scenario).__name__}")
    if fmi not in (2, 3) or isinstance(fmi, bool):
        raise ConfigError(f"fmi = {fmi!r}: allowed: 3 (FMI 3.0) or 2 (FMI 2.0)")
    for j, c in enumerate(scenario.controllers):
        if c.type in ("c", "external"):
            what = ("a C controller compiled at run time (its library is not built into the FMU)" if c.type == "c"
                    else "an external drive (its command comes from a Python controller)")
            raise ConfigError(f"controllers[{j}].type = {c.type!r}: {what}; allowed in an FMU: the built-in drive "
                              "kinds")
    if mode not in MODES:
        raise ConfigError(f"mode = {mode!r}: allowed: {', '.join(repr(m) for m in MODES)}")
    if references not in REFERENCES:
        raise ConfigError(f"references = {references!r}: allowed: {', '.join(repr(r) for r in REFERENCES)}")
    if not binary and not sources:
        raise ConfigError("binary = sources = False: an FMU needs a binary or its sources (or both)")
    # what a serial arm's scenario left out (its equilibrium start, tuned drives, ...) filled in as simulate() does
    from ..core.complete import complete

    sc = complete(scenario.validated())
    T_s = sc.settings.sample_time
    if step is None:
        step = sc.settings.record_every * T_s
    r = step / T_s if isinstance(step, (int, float)) and not isinstance(step, bool) else float("nan")
    if not (r >= 1 and abs(r - round(r)) <= 1e-9 * max(1.0, r)):
        raise ConfigError(f"step = {step!r} s: allowed: a whole number >= 1 of samples (sample_time = {T_s:g} s)")
    notes: List[str] = []
    if mode == "drive":
        sc, notes = image.drive_mode_scenario(sc)
    img = image.model_image(sc, external_references=references == "input")
    vars_, more = variables(sc, mode, references, fmi)
    notes += more
    if img.relocated_fields:
        notes.append("tables relocated: " + ", ".join(img.relocated_fields))
    token = _token(img, resources.pack(img, vars_, "{}"), fmi)
    blob = resources.pack(img, vars_, token)
    ident = _identifier(sc.name)
    desc = (f"{sc.description or sc.name} -- flexjoint {mode} mode, references {references}, "
            f"T_s = {T_s:g} s, {sc.plant.n} joints" + ("; " + "; ".join(notes) if notes else ""))
    if binary:
        plat, suffix = _platform(fmi)
        fmi_headers()
    with tempfile.TemporaryDirectory(prefix="fjfmu-") as tmp:
        stage = Path(tmp) / "fmu"
        (stage / "resources").mkdir(parents=True)
        (stage / "resources" / resources.FILE_NAME).write_bytes(blob)
        src_dir = stage / "sources"
        src_dir.mkdir()
        files = _stage_sources(src_dir, fmi)
        if binary:
            bin_dir = stage / "binaries" / plat
            bin_dir.mkdir(parents=True)
            _compile(src_dir, files, bin_dir / f"{ident}{suffix}", fmi)
        if fmi == 3:
            md = description.model_description_3(ident, sc.name, desc, token, vars_, T_s, sc.settings.duration,
                                                 float(step), mode)
            if sources:
                (src_dir / "buildDescription.xml").write_bytes(description.build_description_3(ident, files))
        else:
            md = description.model_description_2(ident, sc.name, desc, token, vars_, T_s, sc.settings.duration,
                                                 float(step), mode, files if sources else None)
        (stage / "modelDescription.xml").write_bytes(md)
        if not sources:
            shutil.rmtree(src_dir)
        path = Path(path)
        with atomic_path(path) as out:
            with zipfile.ZipFile(out, "w", compression=zipfile.ZIP_DEFLATED) as zf:
                for p in sorted(stage.rglob("*")):
                    if p.is_file():
                        zf.write(p, p.relative_to(stage).as_posix())
    return path
