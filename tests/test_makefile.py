"""The Makefile installs only when the package's inputs changed: a stamp in the environment records the last
install (every target reinstalled the package before, 24 s with nothing changed). Checked with make's dry run on
a stand-in environment, so nothing is installed."""

from __future__ import annotations

import shutil
import subprocess
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]

pytestmark = pytest.mark.skipif(shutil.which("make") is None, reason="needs make")


def _dry(venv, *targets, what_if=()):
    cmd = ["make", "-n", "-C", str(ROOT), f"VENV={venv}", *targets]
    for f in what_if:
        cmd += ["-W", f]
    return subprocess.run(cmd, capture_output=True, text=True, check=True).stdout


def test_install_only_when_an_input_changed(tmp_path):
    venv = tmp_path / "venv"
    (venv / "bin").mkdir(parents=True)
    (venv / "bin" / "python").touch()  # the environment exists
    first = _dry(venv, "install")
    assert 'pip install ".[test,sweep,robots,fmi,gym]"' in first  # no stamp yet: a fresh environment installs
    (venv / ".flexjoint-installed-all").touch()
    (venv / ".flexjoint-installed-run").touch()
    assert "pip install" not in _dry(venv, "install", "install-run")
    for changed in ("src/flexjoint/errors.py", "csrc/include/fj.h", "pyproject.toml", "CMakeLists.txt"):
        assert "pip install" in _dry(venv, "install-run", what_if=[changed]), changed
    # the core that `make dev` copies next to the sources is an output, not an input
    if (ROOT / "src" / "flexjoint" / "include" / "fj.h").exists():
        assert "pip install" not in _dry(venv, "install", what_if=["src/flexjoint/include/fj.h"])
    made = sorted((ROOT / "src" / "flexjoint" / "csrc").rglob("*.c"))  # the FMU exporter's copy of the sources
    if made:
        assert "pip install" not in _dry(venv, "install", what_if=[str(made[0].relative_to(ROOT))])


def test_make_test_lists_the_skipped_tests(tmp_path):
    """`make test` hid which tests were skipped and why (3 when the Cortex-M toolchain is missing)."""
    venv = tmp_path / "venv"
    (venv / "bin").mkdir(parents=True)
    (venv / "bin" / "python").touch()
    (venv / ".flexjoint-installed-all").touch()
    (venv / ".flexjoint-installed-run").touch()
    assert "-m pytest -q -rs" in _dry(venv, "test")
