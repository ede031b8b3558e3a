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
