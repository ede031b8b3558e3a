"""The C API under its structured fuzzer (tests/fuzz/fuzz_c_api.c, docs/fuzzing.md), built with AddressSanitizer and
UndefinedBehaviorSanitizer: random values in every scalar field of valid models of each drive, inverter and
reference family, before fj_model_init and after it (a model changed between calls). A short deterministic run
here; a sanitizer finding (out-of-bounds access, signed overflow, ...) aborts the program and fails the test."""

from __future__ import annotations

import os
import shutil
import subprocess
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
SAN = "-fsanitize=address,undefined -fno-sanitize-recover=all"

pytestmark = pytest.mark.skipif(any(shutil.which(t) is None for t in ("cmake", "cc")), reason="needs cmake and cc")


@pytest.fixture(scope="module")
def fuzzer(tmp_path_factory):
    build = tmp_path_factory.mktemp("fuzzbuild")
    cfg = subprocess.run(["cmake", "-S", str(ROOT), "-B", str(build), "-DFJ_BUILD_FUZZ=ON", "-DCMAKE_BUILD_TYPE=Release",
                          f"-DCMAKE_C_FLAGS={SAN} -g -O1", f"-DCMAKE_EXE_LINKER_FLAGS={SAN}",
                          f"-DCMAKE_SHARED_LINKER_FLAGS={SAN}"], capture_output=True, text=True)
    if cfg.returncode != 0:
        pytest.skip(f"cmake failed: {cfg.stderr[-500:]}")
    b = subprocess.run(["cmake", "--build", str(build), "-j", "2", "--target", "fuzz_c_api"], capture_output=True,
                       text=True)
    if b.returncode != 0 and "sanitize" in (b.stderr + b.stdout):
        pytest.skip("the compiler has no AddressSanitizer/UndefinedBehaviorSanitizer runtime")
    assert b.returncode == 0, b.stdout[-3000:] + b.stderr[-3000:]
    return build / "fuzz_c_api"


@pytest.mark.parametrize("seed", [1, 2])
def test_the_c_api_survives_its_fuzzer(fuzzer, seed):
    env = dict(os.environ, ASAN_OPTIONS="detect_leaks=0", UBSAN_OPTIONS="print_stacktrace=1")
    p = subprocess.run([str(fuzzer), "3000", str(seed)], capture_output=True, text=True, env=env, timeout=600)
    assert p.returncode == 0, p.stdout[-3000:] + p.stderr[-3000:]
    assert "runtime error" not in p.stderr and "ERROR: AddressSanitizer" not in p.stderr, p.stderr[-3000:]
    # it did exercise both sides: models refused, runs done, models changed after init refused
    out = p.stdout
    assert "3000 cases" in out and " refused by fj_model_init" in out, out
