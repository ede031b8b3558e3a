"""The controller library compiles for a bare-metal target, and each C layer builds with only the include paths it
is allowed (docs/developing.md "Layers"; docs/controllers.md "Embedded use").

Every source of ``csrc/ctrl/`` must compile alone with ``cc -std=c99 -Wall -Wextra -Werror -pedantic -ffreestanding
-c -Icsrc/ctrl``, in double precision and with ``-DFJC_SINGLE_PRECISION``, and the relocatable object linked from
them (``cc -r``) may leave undefined only libm functions: no allocator, no clock, no stdio, no other part of the
simulator. Checked at -O0 and -O2 (an optimizer may introduce memcpy/memset calls). Skipped when no C compiler or
no ``nm`` is available.
"""

from __future__ import annotations

import os
import re
import shutil
import subprocess
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
CSRC = ROOT / "csrc"
CTRL_SOURCES = sorted((CSRC / "ctrl").glob("*.c"))
#: C99 <math.h> functions a bare-metal libm provides (the allowed undefined symbols), double and float
_LIBM = {
    "acos", "asin", "atan", "atan2", "cos", "sin", "tan", "cosh", "sinh", "tanh", "exp", "exp2", "expm1", "log",
    "log2", "log10", "log1p", "pow", "sqrt", "cbrt", "hypot", "fabs", "floor", "ceil", "round", "trunc", "fmod",
    "fmin", "fmax", "copysign", "nan", "sincos",
}
LIBM = _LIBM | {f + "f" for f in _LIBM}
FORBIDDEN = {"malloc", "calloc", "realloc", "free", "clock", "time", "gettimeofday", "clock_gettime", "printf",
             "fprintf", "snprintf", "abort", "exit"}
STRICT = ["-std=c99", "-Wall", "-Wextra", "-Werror", "-pedantic"]

#: each layer's folder and the folders its sources may include (the CMake targets enforce the same)
LAYERS = {
    "base": ["base"],
    "ctrl": ["ctrl"],
    "dyn": ["dyn", "base"],
    "plant": ["plant", "dyn", "base", "ctrl"],
    "sense": ["sense", "plant", "dyn", "base", "ctrl"],
    "task": ["task", "dyn", "base"],
    "engine": ["engine", "engine/drives", "engine/lanes", "include", "sense", "task", "plant", "dyn", "base", "ctrl"],
}
#: the folders of a layer's sources (the engine's drive adapters and lane kernel are its sub-folders)
SOURCES = {"engine": ["engine", "engine/drives", "engine/lanes"]}
#: the lane pass (docs/batch.md): the lane kernel and the adapters' lane parts, at the portable width
LANE_PASS = ["-DFJ_LANES=2", "-DFJ_LANE_ISA=portable"]

CC = os.environ.get("CC", "cc")
pytestmark = pytest.mark.skipif(shutil.which(CC) is None or shutil.which("nm") is None,
                                reason="no C compiler or nm on PATH")


def _cc(*args, cwd, ok=True):
    p = subprocess.run([CC, *args], cwd=cwd, capture_output=True, text=True)
    if ok:
        assert p.returncode == 0, f"{CC} {' '.join(map(str, args))} failed:\n{p.stderr}"
    return p


def _undefined(obj: Path) -> set:
    p = subprocess.run(["nm", "-u", str(obj)], capture_output=True, text=True, check=True)
    return {ln.split()[-1] for ln in p.stdout.splitlines() if ln.strip()}


def _defined(obj: Path) -> set:
    p = subprocess.run(["nm", "--defined-only", str(obj)], capture_output=True, text=True, check=True)
    return {ln.split()[-1] for ln in p.stdout.splitlines() if ln.strip()}


@pytest.fixture(scope="module", params=[("-O0", ""), ("-O2", ""), ("-O2", "-DFJC_SINGLE_PRECISION")],
                ids=["O0-double", "O2-double", "O2-float"])
def objects(request, tmp_path_factory):
    opt, prec = request.param
    out = tmp_path_factory.mktemp("freestanding")
    objs = []
    for src in CTRL_SOURCES:
        obj = out / src.name.replace(".c", ".o")
        _cc(*STRICT, "-ffreestanding", opt, *([prec] if prec else []), f"-I{CSRC / 'ctrl'}", "-c", str(src),
            "-o", str(obj), cwd=out)
        objs.append(obj)
    combined = out / "fjc.o"
    _cc("-r", "-nostdlib", "-o", str(combined), *map(str, objs), cwd=out)
    return objs, combined, prec


def test_the_library_has_sources():
    names = {p.name for p in CTRL_SOURCES}
    assert {"fjc_switching.c", "fjc_pd.c", "fjc_dsmc.c", "fjc_sme.c", "fjc_diff.c"} <= names


def test_only_libm_is_needed(objects):
    """After linking the controller objects together, only libm symbols remain undefined."""
    _, combined, prec = objects
    und = _undefined(combined)
    assert und <= LIBM, f"controllers need non-libm symbols: {sorted(und - LIBM)}"
    if prec:  # the float build calls the float functions
        assert not (und & _LIBM), f"the float build calls double libm functions: {sorted(und & _LIBM)}"


def test_no_allocation_no_clock(objects):
    objs, combined, _ = objects
    for o in [*objs, combined]:
        bad = _undefined(o) & FORBIDDEN
        assert not bad, f"{o.name} calls {sorted(bad)}"


def test_controllers_are_defined(objects):
    """The object really contains the controllers (so an empty object cannot pass the checks above)."""
    _, combined, prec = objects
    defined = _defined(combined)
    # the float build links as fjcf_* (csrc/ctrl/fjc_f32_names_impl.h), so that both builds fit in one library
    pre = "fjcf_" if prec else "fjc_"
    for name in ["fjc_switching_law", "fjc_pd_init", "fjc_pd_reset", "fjc_pd_step", "fjc_dsmc_init",
                 "fjc_dsmc_reset", "fjc_dsmc_step", "fjc_sme_init", "fjc_sme_reset", "fjc_sme_step",
                 "fjc_diff_init", "fjc_diff_reset", "fjc_diff_step"]:
        assert pre + name[len("fjc_"):] in defined


@pytest.mark.parametrize("layer", list(LAYERS))
def test_each_layer_builds_with_only_its_allowed_includes(layer, tmp_path):
    """A layer's sources compile with the include paths of the layers below it that it may use, and no others."""
    incs = [f"-I{CSRC / d}" for d in LAYERS[layer]]
    srcs = sorted(p for d in SOURCES.get(layer, [layer]) for p in (CSRC / d).glob("*.c"))
    assert srcs, f"csrc/{layer} has no sources"
    for src in srcs:
        # the drive adapters are also compiled in float (their single-precision twins' float side) and in the lane
        # pass (their lanes, if any); the lane kernel only in the lane pass
        precs = ([[], ["-DFJC_SINGLE_PRECISION"], LANE_PASS] if src.parent.name == "drives" else
                 [LANE_PASS] if src.parent.name == "lanes" else [[]])
        for prec in precs:
            _cc(*STRICT, "-DFJ_VERSION_STRING=\"0\"", *prec, *incs, "-c", str(src),
                "-o", str(tmp_path / (src.stem + ".o")), cwd=tmp_path)


def test_a_wrong_include_is_caught(tmp_path):
    """The check above can fail: a dyn/ source that includes a plant header does not compile with dyn's paths."""
    bad = tmp_path / "bad.c"
    bad.write_text('#include "fj_dyn.h"\n#include "fj_plant.h"\nint fj_bad(void) { return FJ_NX_PER_JOINT; }\n')
    p = _cc(*STRICT, f"-I{CSRC / 'dyn'}", f"-I{CSRC / 'base'}", "-c", str(bad), "-o", str(tmp_path / "bad.o"),
            cwd=tmp_path, ok=False)
    assert p.returncode != 0 and "fj_plant.h" in p.stderr


@pytest.mark.parametrize("prec", ["", "-DFJC_SINGLE_PRECISION"], ids=["double", "float"])
def test_the_embedded_example_in_the_docs_compiles_freestanding(prec, tmp_path):
    """docs/controllers.md shows an MCU integration (setup + ISR); it must compile with the freestanding flags and
    link against the controller objects alone (plus libm), as the text says, in both precisions."""
    text = (ROOT / "docs" / "controllers.md").read_text()
    blocks = re.findall(r"```c\n(.*?)```", text, flags=re.S)
    example = [b for b in blocks if "controller_isr" in b]
    assert example, "docs/controllers.md has no embedded example"
    src = tmp_path / "example.c"
    src.write_text(example[0])
    extra = [prec] if prec else []
    obj = tmp_path / "example.o"
    _cc(*STRICT, "-ffreestanding", "-O2", *extra, f"-I{CSRC / 'ctrl'}", "-c", str(src), "-o", str(obj),
        cwd=tmp_path)
    objs = []
    for s in CTRL_SOURCES:
        o = tmp_path / (s.stem + ".o")
        _cc("-std=c99", "-ffreestanding", "-O2", *extra, f"-I{CSRC / 'ctrl'}", "-c", str(s), "-o", str(o),
            cwd=tmp_path)
        objs.append(str(o))
    linked = tmp_path / "firmware.o"
    _cc("-r", "-nostdlib", "-o", str(linked), str(obj), *objs, cwd=tmp_path)
    assert _undefined(linked) <= LIBM
