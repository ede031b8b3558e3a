"""Coverage-guided fuzzing of the scenario and URDF readers with atheris (``pip install 'flexjoint[fuzz]'``), for
runs by hand (the test suite runs the same harnesses briefly under hypothesis):

    PYTHONPATH=src .venv/bin/python tests/fuzz/run.py scenario -max_total_time=300
    PYTHONPATH=src .venv/bin/python tests/fuzz/run.py urdf -max_total_time=300 -rss_limit_mb=4096

The seeds (tests/fuzz/harness.py) are written to a fresh corpus folder first; further arguments go to libFuzzer.
A finding is an input that raised anything but a FlexjointError: libFuzzer stops, prints the traceback and saves
the input as crash-*; feed it to the harness to reproduce it. The outcomes are counted as it goes (after 1024,
2048, 4096, ... inputs).
"""

from __future__ import annotations

import collections
import sys
import tempfile
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[2]))  # tests.fuzz.harness

import atheris  # noqa: E402

with atheris.instrument_imports():
    import flexjoint  # noqa: F401
    import flexjoint.config.scenario  # noqa: F401
    import flexjoint.config.urdf  # noqa: F401
    import yourdfpy  # noqa: F401

from tests.fuzz import harness  # noqa: E402

COUNTS = collections.Counter()


def main():
    if len(sys.argv) < 2 or sys.argv[1] not in ("scenario", "urdf"):
        raise SystemExit("usage: run.py scenario|urdf [libFuzzer options]")
    which = sys.argv.pop(1)
    one = harness.one_scenario if which == "scenario" else harness.one_urdf
    seeds = harness.scenario_seeds() if which == "scenario" else harness.urdf_seeds()
    corpus = Path(tempfile.mkdtemp(prefix=f"fj-fuzz-{which}-"))
    for i, s in enumerate(seeds):
        (corpus / f"seed{i}").write_bytes(s)

    def test_one(data: bytes):
        COUNTS[one(data)] += 1
        n = sum(COUNTS.values())
        if n >= 1024 and n & (n - 1) == 0:  # libFuzzer ends with _exit: the counts are printed as it goes
            print(f"outcomes ({which}) after {n} inputs: {dict(COUNTS)}", file=sys.stderr, flush=True)

    print(f"corpus {corpus}", file=sys.stderr)
    atheris.Setup(sys.argv + [str(corpus)], test_one)
    atheris.Fuzz()


if __name__ == "__main__":
    main()
