"""The package and the command line load what they use, when they use it (PEP 562 in flexjoint/__init__.py, one
module per command in flexjoint/cli/): submodules are attributes of ``flexjoint`` without an import by hand, and
``flexjoint --help`` reaches neither numpy, pydantic, xarray, matplotlib nor the C core. Start-up times are
measured by bench/bench_startup.py, not asserted here."""

from __future__ import annotations

import json
import subprocess
import sys

import pytest

HEAVY = ["numpy", "pydantic", "xarray", "pandas", "matplotlib", "cffi", "flexjoint.core", "flexjoint.config",
         "flexjoint.sim", "flexjoint.analysis", "flexjoint.studies", "flexjoint.sweep"]


def _modules_after(code: str) -> list:
    """The heavy modules a fresh interpreter has loaded after running ``code``."""
    probe = f"{code}\nimport sys, json\nprint(json.dumps([m for m in {HEAVY!r} if m in sys.modules]))"
    out = subprocess.run([sys.executable, "-c", probe], capture_output=True, text=True, check=True)
    return json.loads(out.stdout.strip().splitlines()[-1])


@pytest.mark.parametrize("name", ["dynamics", "presets", "analysis", "sweep", "studies", "config", "sim"])
def test_submodules_are_attributes_after_import_flexjoint(name):
    """fj.dynamics and fj.presets were AttributeErrors until imported by hand."""
    code = f"import flexjoint as fj\nm = fj.{name}\nassert m.__name__ == 'flexjoint.{name}'"
    subprocess.run([sys.executable, "-c", code], check=True)


def test_import_flexjoint_loads_nothing_heavy():
    assert _modules_after("import flexjoint") == []


def test_flexjoint_help_loads_nothing_heavy():
    """It imported every command's module, the studies and matplotlib behind them (2-3 s)."""
    code = "from flexjoint.cli import main\ntry:\n    main(['--help'])\nexcept SystemExit:\n    pass"
    assert _modules_after(code) == []


def test_one_commands_help_loads_only_what_it_needs():
    code = "from flexjoint.cli import main\ntry:\n    main(['run', '--help'])\nexcept SystemExit:\n    pass"
    assert _modules_after(code) == []
    code = "from flexjoint.cli import main\ntry:\n    main(['study', 'sensing', '--help'])\nexcept SystemExit:\n    pass"
    assert "flexjoint.sweep" not in _modules_after(code)


def test_top_level_names_and_star_import_still_work():
    import flexjoint as fj

    ns = {}
    exec("from flexjoint import *", ns)
    for name in fj.__all__:
        assert name in ns and getattr(fj, name) is ns[name]
    assert set(fj.__all__) <= set(dir(fj))
    res = fj.simulate(fj.paper_scenario("a", "pd", duration=1e-4, t_steady=0.0))
    assert res.metrics() is not None  # Result.metrics() is registered when the simulation names are first used
    with pytest.raises(AttributeError, match="no attribute 'nope'"):
        fj.nope


def test_full_parser_still_lists_every_option():
    from flexjoint.cli import build_parser

    p = build_parser()
    help_text = p._subparsers._group_actions[0].choices["study"].format_help()
    assert "bandwidth" in help_text and "arm" in help_text
