"""Fuzz harnesses of the two parsers that read files a user hands over: the scenario TOML reader
(:meth:`flexjoint.Scenario.from_toml`, then the core's validation and a few samples) and the URDF reader
(:meth:`flexjoint.Arm.from_urdf`). Each harness takes raw bytes and returns the outcome; anything but a
``FlexjointError`` is a bug and propagates (the fuzzers report it).

Two drivers use them: ``tests/fuzz/test_fuzz.py`` (hypothesis, a short deterministic run inside ``make test``) and
``tests/fuzz/run.py`` (atheris, coverage-guided, for longer runs by hand; tests/fuzz/README.md).
"""

from __future__ import annotations

import logging
import math
import os
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]

#: outcomes of one input
REFUSED, ACCEPTED, CORE_REFUSED, RAN, STOPPED = "refused", "accepted", "core refused", "ran", "stopped"

#: samples stepped for a scenario that is accepted (its first few: validation in C, the references, the drives)
SAMPLES = 50


def scenario_seeds() -> list:
    """The starting points: the example scenarios and a serial arm's, as bytes."""
    seeds = [p.read_bytes() for p in sorted((ROOT / "examples").glob("*.toml"))]
    seeds.append(_serial_scenario().encode())
    return seeds


def _serial_scenario() -> str:
    import flexjoint as fj

    d = Path(tempfile.mkdtemp(prefix="fj-fuzz-"))
    try:
        arm = fj.Arm.from_urdf(_write(d, urdf_seeds()[0]))
    finally:
        for f in d.iterdir():
            f.unlink()
        d.rmdir()
    sc = fj.Scenario(plant=fj.Plant(arm=arm, joints=[fj.Joint() for _ in range(arm.n)]),
                     controllers=[fj.DSMC() for _ in range(arm.n)], references=[fj.Step(amplitude=1.0)] * arm.n,
                     settings=fj.Settings(duration=1e-3, t_steady=0.0))
    return sc.to_toml()


def one_scenario(data: bytes) -> str:
    """Parse ``data`` as a scenario; if accepted, check that it round-trips through TOML and step its first
    SAMPLES samples without recording. Returns the outcome."""
    import flexjoint as fj
    from flexjoint.core.build import _Built

    try:
        sc = fj.Scenario.from_toml(bytes(data))
    except fj.FlexjointError:
        return REFUSED
    back = fj.Scenario.from_toml(sc.to_toml())  # what was accepted can be saved and read back, unchanged
    if back != sc:
        raise AssertionError("a scenario read back from its own TOML differs from it")
    try:
        b = _Built(sc, record=False)
    except fj.FlexjointError:
        return CORE_REFUSED
    try:
        b.advance(min(SAMPLES, b.n_samples))
    except fj.SimulationDiverged as e:
        if not math.isfinite(e.t):
            raise AssertionError(f"SimulationDiverged with a non-finite time {e.t}") from e
        return STOPPED
    return RAN


def urdf_seeds() -> list:
    """Two small URDFs (a revolute and a continuous joint, a fixed tool link) and, when installed, the Panda's."""
    inertia = 'ixx="0.1" ixy="0" ixz="0" iyy="0.1" iyz="0" izz="0.1"'
    body = ('<link name="base"/>'
            f'<link name="l1"><inertial><origin xyz="0 0 0.1" rpy="0 0 0"/><mass value="2"/><inertia {inertia}/>'
            '</inertial></link>'
            f'<link name="l2"><inertial><mass value="1"/><inertia {inertia}/></inertial></link><link name="tool"/>'
            '<joint name="j1" type="revolute"><parent link="base"/><child link="l1"/><origin xyz="0 0 0.3" '
            'rpy="0 0 0"/><axis xyz="0 0 1"/><limit lower="-2" upper="2" effort="50" velocity="2"/></joint>'
            '<joint name="j2" type="continuous"><parent link="l1"/><child link="l2"/><origin xyz="0 0 0.4" '
            'rpy="1.5708 0 0"/><axis xyz="0 1 0"/><limit effort="20" velocity="3"/></joint>'
            '<joint name="t" type="fixed"><parent link="l2"/><child link="tool"/><origin xyz="0.1 0 0"/></joint>')
    seeds = [f'<?xml version="1.0"?>\n<robot name="two">\n{body}\n</robot>\n'.encode()]
    try:
        from flexjoint.config.robots import robot_urdf

        seeds.append(robot_urdf("panda").read_bytes())
    except Exception:  # noqa: BLE001 - the presets' package is an extra
        pass
    return seeds


def _write(folder: Path, data) -> Path:
    p = folder / "fuzz.urdf"
    p.write_bytes(data if isinstance(data, bytes) else data.encode())
    return p


_TMP = None


class _Fallback(logging.Handler):
    """Notes yourdfpy's 'Using different parsing approach' (its recovering parser, which half-reads a file)."""

    seen = False

    def emit(self, record):
        if "different parsing approach" in record.getMessage():
            _Fallback.seen = True


def one_urdf(data: bytes) -> str:
    """Read ``data`` as a URDF file with Arm.from_urdf; if accepted, build the arm in C (the core's checks). A
    file yourdfpy had to read with its recovering parser is a finding, whatever the outcome."""
    import flexjoint as fj

    global _TMP
    if _TMP is None:
        _TMP = Path(tempfile.mkdtemp(prefix="fj-fuzz-urdf-"))
        logging.getLogger("yourdfpy").addHandler(_Fallback())
        logging.getLogger("yourdfpy").propagate = False  # its messages are counted here, not printed
    p = _write(_TMP, bytes(data))
    _Fallback.seen = False
    try:
        arm = fj.Arm.from_urdf(p)
    except fj.FlexjointError:
        arm = None
    finally:
        os.unlink(p)
    if _Fallback.seen:
        raise AssertionError("yourdfpy read this file with its recovering parser")
    if arm is None:
        return REFUSED
    from flexjoint.core.dynamics import mass_matrix

    try:
        M = mass_matrix(arm, [0.0] * arm.n)
    except fj.FlexjointError:
        return CORE_REFUSED
    import numpy as np

    if not np.all(np.isfinite(M)):
        raise AssertionError(f"an accepted arm has a non-finite mass matrix at q = 0: {M}")
    return ACCEPTED
