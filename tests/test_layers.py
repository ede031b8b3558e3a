"""The import contracts of the package (pyproject.toml, [tool.importlinter]: the layers cli > studies > sweep >
analysis > sim > core > config, a config layer that reaches neither cffi nor the core, ...) hold on the package
under test, and the check can fail: on a copy of the package with one forbidden import injected it reports the
broken contracts."""

import os
import shutil
import subprocess
import sys
from pathlib import Path

import flexjoint

ROOT = Path(__file__).resolve().parents[1]
PKG = Path(flexjoint.__file__).resolve().parent
# lint-imports (import-linter's command), run by the interpreter of the tests
LINT = ["-c", "import sys; from importlinter.cli import lint_imports_command; "
              "sys.exit(lint_imports_command(sys.argv[1:]))"]


def _lint(path_entry: Path, tmp_path: Path) -> subprocess.CompletedProcess:
    """lint-imports with the repository's contracts on the flexjoint found in ``path_entry``."""
    config = tmp_path / "pyproject.toml"
    shutil.copy(ROOT / "pyproject.toml", config)
    env = dict(os.environ, PYTHONPATH=str(path_entry))
    return subprocess.run([sys.executable, *LINT, str(config), "--no-cache"], cwd=tmp_path, env=env,
                          capture_output=True, text=True, timeout=300)


def _copy(tmp_path: Path) -> Path:
    """The package's Python sources, copied to tmp_path/src/flexjoint (no compiled core: nothing is imported)."""
    dst = tmp_path / "src" / "flexjoint"
    shutil.copytree(PKG, dst, ignore=shutil.ignore_patterns("__pycache__", "*.so", "*.dylib", "*.dll", "include"))
    return dst


def test_the_package_keeps_its_import_contracts(tmp_path):
    p = _lint(PKG.parent, tmp_path)
    assert p.returncode == 0, p.stdout + p.stderr
    assert "0 broken" in p.stdout


def test_a_config_module_importing_the_core_breaks_the_contracts(tmp_path):
    pkg = _copy(tmp_path)
    assert _lint(pkg.parent, tmp_path).returncode == 0  # the copy itself is clean
    params = pkg / "config" / "plant.py"
    params.write_text(params.read_text() + "\nfrom flexjoint import core  # noqa: E402,F401  (injected violation)\n")
    p = _lint(pkg.parent, tmp_path)
    assert p.returncode != 0, p.stdout
    out = p.stdout
    assert "A layer imports only the layers below it BROKEN" in out
    assert "The config layer is pure data: it reaches neither cffi nor the C core BROKEN" in out
    assert "flexjoint.config.plant -> flexjoint.core" in out
    assert "2 broken" in out


def test_a_sim_module_importing_the_loaded_library_breaks_the_core_boundary(tmp_path):
    pkg = _copy(tmp_path)
    mod = pkg / "sim" / "result.py"
    mod.write_text(mod.read_text() + "\nfrom flexjoint.core._core import ffi  # noqa: E402,F401  (injected violation)\n")
    p = _lint(pkg.parent, tmp_path)
    assert p.returncode != 0, p.stdout
    assert "Only core reaches the loaded C library (flexjoint.core._core: ffi, lib) BROKEN" in p.stdout
    assert "flexjoint.sim.result -> flexjoint.core._core" in p.stdout


# ---------------------------------------------------------------------------------------------- ffi and lib
def _cffi_uses(path: Path) -> list:
    """Where the module at ``path`` imports or reads cffi's objects by name: ``ffi`` or ``lib`` imported from
    anywhere (a core module may re-export them), or an attribute ``.ffi`` / ``.lib`` of a module."""
    import ast

    tree = ast.parse(path.read_text(), str(path))
    hits = []
    for node in ast.walk(tree):
        if isinstance(node, ast.ImportFrom):
            hits += [f"{path.name}:{node.lineno}: from {node.module} import {a.name}" for a in node.names
                     if a.name in ("ffi", "lib")]
        elif isinstance(node, ast.Attribute) and node.attr in ("ffi", "lib"):
            hits.append(f"{path.name}:{node.lineno}: .{node.attr}")
    return hits


def test_nothing_outside_core_touches_ffi_or_lib():
    outside = [p for p in PKG.rglob("*.py") if "core" not in p.relative_to(PKG).parts[:1]]
    assert len(outside) > 50  # the whole package but core/
    hits = [h for p in outside for h in _cffi_uses(p)]
    assert hits == [], "cffi objects used outside flexjoint.core:\n" + "\n".join(hits)


def test_the_ffi_check_finds_a_re_exported_lib(tmp_path):
    bad = tmp_path / "m.py"
    bad.write_text("from flexjoint.core.build import lib\nfrom flexjoint.core import _core\nx = _core.ffi.new('int *')\n")
    assert _cffi_uses(bad) == ["m.py:1: from flexjoint.core.build import lib", "m.py:3: .ffi"]
