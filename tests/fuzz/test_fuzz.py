"""A short, deterministic fuzz run of the scenario and URDF readers inside the test suite (hypothesis,
derandomized): mutations of the seeds of tests/fuzz/harness.py (tokens replaced by extreme numbers, lines dropped
or repeated, bytes flipped, garbage inserted). Every input must end in a FlexjointError or be accepted and then
behave; the longer coverage-guided runs are tests/fuzz/run.py (atheris). FJ_FUZZ_EXAMPLES sets the number of
inputs per harness (default 150)."""

from __future__ import annotations

import collections
import os
import re

import pytest

hypothesis = pytest.importorskip("hypothesis")
from hypothesis import HealthCheck, given, settings, strategies as st  # noqa: E402

from . import harness  # noqa: E402

N = int(os.environ.get("FJ_FUZZ_EXAMPLES", "150"))
SETTINGS = settings(max_examples=N, derandomize=True, deadline=None, database=None, print_blob=True,
                    suppress_health_check=list(HealthCheck))

EXTREMES = ["0", "-0.0", "1e308", "-1e308", "1e-308", "5e-324", "inf", "-inf", "nan", "1e400", "9223372036854775808",
            "-1", "1e15", "true", '"x"', "[]", "{}", '""', "0x10", "1_000"]


@st.composite
def mutated(draw, seeds):
    data = draw(st.sampled_from(seeds)).decode("utf-8", "replace")
    for _ in range(draw(st.integers(1, 4))):
        kind = draw(st.sampled_from(["number", "number", "line_drop", "line_dup", "flip", "insert", "truncate"]))
        if kind == "number":
            spans = [m.span() for m in re.finditer(r"-?\d+(?:\.\d+)?(?:e[-+]?\d+)?|true|false", data)]
            if spans:
                a, b = draw(st.sampled_from(spans))
                data = data[:a] + draw(st.sampled_from(EXTREMES)) + data[b:]
        elif kind in ("line_drop", "line_dup"):
            lines = data.splitlines(keepends=True)
            if lines:
                i = draw(st.integers(0, len(lines) - 1))
                lines[i:i + 1] = [] if kind == "line_drop" else [lines[i], lines[i]]
                data = "".join(lines)
        elif kind == "flip" and data:
            i = draw(st.integers(0, len(data) - 1))
            data = data[:i] + chr(draw(st.integers(0, 127))) + data[i + 1:]
        elif kind == "insert":
            i = draw(st.integers(0, len(data)))
            data = data[:i] + draw(st.text(max_size=12)) + data[i:]
        elif data:
            data = data[:draw(st.integers(0, len(data) - 1))]
    return data.encode("utf-8", "surrogatepass")


SCENARIO_SEEDS = harness.scenario_seeds()
OUTCOMES = collections.Counter()


@SETTINGS
@given(mutated(SCENARIO_SEEDS))
def test_scenario_reader_never_leaks_an_exception(data):
    OUTCOMES["scenario: " + harness.one_scenario(data)] += 1


@SETTINGS
@given(st.binary(max_size=300))
def test_scenario_reader_takes_any_bytes(data):
    OUTCOMES["scenario bytes: " + harness.one_scenario(data)] += 1


@pytest.fixture(scope="module")
def urdf_seeds():
    pytest.importorskip("yourdfpy")
    return harness.urdf_seeds()


def test_urdf_reader_never_leaks_an_exception(urdf_seeds):
    @SETTINGS
    @given(mutated(urdf_seeds))
    def run(data):
        OUTCOMES["urdf: " + harness.one_urdf(data)] += 1

    run()


def test_the_harnesses_can_tell_outcomes_apart():
    """The harness is not a catch-all: valid seeds are accepted, an invalid value is refused, a foreign exception
    propagates."""
    assert harness.one_scenario(SCENARIO_SEEDS[0]) in (harness.RAN, harness.STOPPED)
    assert harness.one_scenario(b"[settings]\nduration = -1\n") == harness.REFUSED
    with pytest.raises(TypeError):
        harness.one_scenario(None)
