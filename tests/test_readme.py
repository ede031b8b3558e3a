"""The README's quick start runs as written (with a shorter duration), so the front page stays true to the code."""

import re
from pathlib import Path

import matplotlib

matplotlib.use("Agg")

README = Path(__file__).resolve().parents[1] / "README.md"


def test_readme_quick_start_runs(tmp_path, monkeypatch):
    text = README.read_text()
    blocks = re.findall(r"```python\n(.*?)```", text, flags=re.S)
    assert blocks, "README.md has no python block"
    code = blocks[0]
    # same code, a shorter run: the paper_scenario call gets duration=0.25 (the record is sampled at t = 0.2 s)
    assert 'fj.paper_scenario("a", "dsmc", stiffness=10_000)' in code
    code = code.replace('fj.paper_scenario("a", "dsmc", stiffness=10_000)',
                        'fj.paper_scenario("a", "dsmc", stiffness=10_000, duration=0.25)')
    monkeypatch.chdir(tmp_path)
    ns = {}
    exec(compile(code, "README.md", "exec"), ns)
    assert (tmp_path / "step.png").stat().st_size > 0
    assert (tmp_path / "step.nc").stat().st_size > 0
    ds = ns["ds"]
    assert abs(float(ds.tau.sel(time=0.2, method="nearest").mean()) - 10.0) < 0.2


def test_readme_commands_are_the_makefile_targets():
    text = README.read_text()
    make = (README.parent / "Makefile").read_text()
    for target in ("run", "test", "bench"):
        assert f"make {target}" in text
        assert re.search(rf"^{target}:", make, flags=re.M), target
    assert "make test" in (README.parent / ".ci" / "run").read_text()


def test_readme_stepping_example_runs():
    blocks = re.findall(r"```python\n(.*?)```", README.read_text(), flags=re.S)
    code = [b for b in blocks if "fj.Simulator(" in b]
    assert code, "README.md has no Simulator example"
    ns = {"fj": __import__("flexjoint")}
    exec(compile(code[0], "README.md", "exec"), ns)
    assert abs(ns["sim"].time - 0.02) < 1e-12
    ds = ns["res"].dataset
    assert float(ds.tau_ref.sel(joint=2).values[-1]) == -5.0 and float(ds.tau_ref.sel(joint=1).values[-1]) == 10.0
