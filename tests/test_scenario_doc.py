"""docs/scenario.md: its field reference is generated from the models and up to date, lists every field of every
model a scenario can hold, and its recipes do what they say."""

from __future__ import annotations

import re
import typing
from pathlib import Path

import numpy as np
import pytest

import flexjoint as fj
from flexjoint.config import docgen

PAGE = Path(__file__).resolve().parents[1] / "docs" / "scenario.md"


def test_generated_reference_is_up_to_date():
    """Fails when a model gains or changes a field without `python -m flexjoint.config.docgen`."""
    assert docgen.update(PAGE.read_text()) == PAGE.read_text()


def test_every_field_of_every_model_is_listed():
    from flexjoint.config import controllers, plant, references, sensing, settings

    text = PAGE.read_text()
    models = [fj.Scenario, plant.Plant, plant.Arm, plant.Joint, plant.Motor, plant.Inverter, settings.Settings,
              settings.InitialState, sensing.Sensing, sensing.TorqueSensing, sensing.EncoderSensing,
              sensing.CurrentSensing, sensing.DerivativeSensing]
    models += list(typing.get_args(typing.get_args(controllers.Controller)[0]))
    models += list(typing.get_args(typing.get_args(references.Reference)[0]))
    for m in models:
        sections = re.findall(rf"### `[^`]*` — {m.__name__}\n(.*?)(?=\n### |\Z)", text, re.S)
        assert sections, f"no section for {m.__name__}"
        for name in m.model_fields:
            assert f"| `{name}` |" in sections[0], f"{m.__name__}.{name} missing"
    for path in ("controllers[] (type = 'open_dq')", "initial", "sensing[].currents"):
        assert f"### `{path}`" in text
    assert "`profile`" in text


def test_kappa_recipe_gives_the_papers_value_at_the_papers_stiffness():
    sc = fj.paper_scenario("a", "dsmc")
    jp = sc.plant.joints[0]
    kappa = 10000.0 * jp.gamma * 1.5 * jp.motor.P * jp.motor.lambda0 / jp.J
    assert kappa == pytest.approx(sc.controllers[0].kappa, rel=1e-12)


def test_locked_rotor_recipe_keeps_the_motor_speed():
    d = fj.paper_scenario("a", "pd", duration=0.005, t_steady=0.001).to_dict()
    for jd in d["plant"]["joints"]:
        jd["J"] = 1e12
    d["controllers"] = [dict(type="open_dq", profile=[[0.0, 0.0, 10.0], [0.01, 0.0, 40.0]]),
                        dict(type="open_dq", u_q=20.0)]
    d["initial"] = dict(theta_dot=[0.0, 2.0])
    r = fj.simulate(fj.Scenario.build(d))
    td = r.dataset["theta_dot"].values  # (time, joint)
    np.testing.assert_allclose(td[:, 0], 0.0, atol=1e-6)
    np.testing.assert_allclose(td[:, 1], 2.0, atol=1e-6)
    assert np.max(np.abs(r.dataset["i_q"].values)) > 0.01  # the electrics do respond


def test_docgen_outside_a_source_tree_says_what_to_do(tmp_path, monkeypatch, capsys):
    """In an installed package (the Makefile's .venv) docgen crashed with FileNotFoundError on
    lib/python3.11/docs/scenario.md. It now finds the page from the current folder, says what to do when there
    is none, and can print the reference."""
    fake = tmp_path / "venv" / "lib" / "python3.11" / "site-packages" / "flexjoint" / "config" / "docgen.py"
    monkeypatch.setattr(docgen, "__file__", str(fake))
    monkeypatch.chdir(tmp_path)
    assert docgen.main(["--check"]) == 2
    err = capsys.readouterr().err
    assert "no docs/scenario.md" in err and "--page PATH" in err and "Traceback" not in err
    assert docgen.main(["--stdout"]) == 0
    assert capsys.readouterr().out == docgen.render()
    monkeypatch.chdir(PAGE.parent.parent / "src")  # inside the repository: its page is found from there
    assert docgen.main(["--check"]) == 0
    assert docgen.main(["--check", "--page", str(tmp_path / "nope.md")]) == 2
