"""The add-a-drive recipe of docs/developing.md, followed by a program: a copy of the repository gets exactly the
files the recipe shows (the law, the adapter, the config class, the test), is built with `make dev`, runs the
recipe's scenario with `flexjoint run` and the drive's own test, and afterwards differs from the original by those
files and the regenerated docs/scenario.md only. Needs git, CMake and a C compiler (skipped otherwise)."""

from __future__ import annotations

import os
import re
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[1]
MARKER = "# ---- every drive class defined above this line joins the Controller union below"

pytestmark = pytest.mark.skipif(any(shutil.which(t) is None for t in ("git", "cmake", "make", "cc")),
                                reason="needs git, cmake, make and a C compiler")


def recipe_blocks() -> dict:
    """The code blocks of the recipe section: path (their first line's comment) -> text (without that line)."""
    text = (ROOT / "docs" / "developing.md").read_text()
    section = text[text.index("## Adding a drive"):text.index("## Adding an arm kind")]
    blocks = {}
    for lang, body in re.findall(r"```(c|python|toml)\n(.*?)```", section, flags=re.S):
        first, rest = body.split("\n", 1)
        path = re.match(r"(?:/\*|#)\s*(\S+)", first).group(1)
        blocks[path] = rest
    return blocks


def _run(cmd, cwd, env=None):
    p = subprocess.run(cmd, cwd=cwd, env=env, capture_output=True, text=True)
    assert p.returncode == 0, f"{' '.join(map(str, cmd))} failed ({p.returncode}):\n{p.stdout[-3000:]}\n{p.stderr[-3000:]}"
    return p


def test_the_recipe_shows_a_whole_drive():
    assert set(recipe_blocks()) == {"csrc/ctrl/fjc_ptau.h", "csrc/ctrl/fjc_ptau.c",
                                    "csrc/engine/drives/fj_drive_ptau.c", "src/flexjoint/config/controllers.py",
                                    "tests/test_drive_ptau.py", "ptau.toml"}


def test_a_new_drive_by_the_recipe_alone_touches_five_files(tmp_path):
    tree = tmp_path / "tree"
    files = _run(["git", "ls-files", "-z"], ROOT).stdout.split("\0")
    for f in filter(None, files):
        src = ROOT / f
        if src.is_file():
            (tree / f).parent.mkdir(parents=True, exist_ok=True)
            shutil.copy2(src, tree / f)
    git = ["git", "-c", "user.name=t", "-c", "user.email=t@t"]
    _run(git + ["init", "-q"], tree)
    _run(git + ["add", "-A"], tree)
    _run(git + ["commit", "-q", "-m", "copy"], tree)
    # follow the recipe: write its files
    blocks = recipe_blocks()
    scenario = tmp_path / "ptau.toml"
    for path, text in blocks.items():
        if path == "ptau.toml":
            scenario.write_text(text)
        elif path.endswith("controllers.py"):
            p = tree / path
            src = p.read_text()
            assert MARKER in src
            p.write_text(src.replace(MARKER, text + "\n\n" + MARKER, 1))
        else:
            (tree / path).write_text(text)
    # build it as the recipe says (the running interpreter's environment is the project's)
    env = dict(os.environ, PYTHONPATH=str(tree / "src"))
    _run(["make", "-s", "dev", f"VENV={Path(sys.executable).parent.parent}", f"PY={sys.executable}"], tree, env)
    # run it from TOML, then its own test
    out = tmp_path / "ptau.nc"
    _run([sys.executable, "-m", "flexjoint.cli", "run", str(scenario), "--out", str(out)], tmp_path, env)
    import xarray as xr

    with xr.open_dataset(out) as ds:
        assert np.allclose(ds.u_q.values, 2.0 * (ds.tau_ref.values - ds.tau_meas.values), rtol=1e-12, atol=1e-12)
        assert ds.attrs["controllers"] == "ptau,ptau"
    _run([sys.executable, "-m", "pytest", "-q", "-p", "no:cacheprovider", "tests/test_drive_ptau.py"], tree, env)
    # what changed: the recipe's files, and the reference make dev regenerated
    status = _run(git + ["status", "--porcelain", "--untracked-files=all"], tree).stdout.splitlines()
    touched = sorted(line[3:] for line in status)
    hand = sorted(p for p in blocks if p != "ptau.toml")
    assert len(hand) <= 5
    assert touched == sorted(hand + ["docs/scenario.md"]), touched
    assert "ptau" in (tree / "docs" / "scenario.md").read_text()
