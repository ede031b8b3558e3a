"""Memory grows with the recorded samples only (issue 4).

The C engine allocates nothing while it runs (fj_data has a fixed size; the record buffer is allocated once, by the
caller, with one row per recorded sample). So the Python-side memory of a run, measured with tracemalloc (numpy
registers its buffers with it), must depend on the number of records and not on the number of simulated samples.
No timing is asserted here.
"""

from __future__ import annotations

import tracemalloc

import pytest

import flexjoint as fj
from flexjoint.core._core import NREC


def _peak(duration: float, record_rate: float, record: bool = True):
    """Peak traced memory [bytes] of one simulate() call, and the dataset's record count and size [bytes]."""
    sc = fj.paper_scenario("c", "dsmc", duration=duration, record_rate=record_rate)
    tracemalloc.start()
    try:
        tracemalloc.reset_peak()
        res = fj.simulate(sc, record=record)
        peak = tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()
    return peak, res.dataset.sizes["time"], res.dataset.nbytes


@pytest.fixture(scope="module", autouse=True)
def _warm():
    _peak(0.005, 1e5)  # first-call imports and caches stay out of the measurements


def test_more_samples_same_records_same_memory():
    # 20 000 and 80 000 samples, 2 000 records each
    p1, n1, b1 = _peak(0.02, 1e5)
    p4, n4, b4 = _peak(0.08, 2.5e4)
    assert n1 == n4 == 2000
    assert b1 == b4
    assert abs(p4 - p1) < 0.05 * p1, f"peak {p1} B for 2e4 samples, {p4} B for 8e4 samples (same records)"


def test_no_recording_memory_independent_of_duration():
    p1, n1, _ = _peak(0.02, 1e5, record=False)
    p4, n4, _ = _peak(0.08, 1e5, record=False)
    assert n1 == n4 == 0
    assert abs(p4 - p1) < 0.1 * p1 + 4096, f"peak {p1} B vs {p4} B without recording"


def test_memory_grows_with_records():
    # 2 000 vs 8 000 records: the peak grows by about the recording buffer's extra size (one row of NREC x 2
    # doubles per record) plus the dataset built from it, and by no more than a few copies of it
    p1, n1, b1 = _peak(0.02, 1e5)
    p4, n4, b4 = _peak(0.08, 1e5)
    p2, n2, b2 = _peak(0.04, 1e5)
    assert (n1, n2, n4) == (2000, 4000, 8000)
    extra_buffer = (n4 - n1) * NREC * 2 * 8
    assert 0.9 * extra_buffer <= p4 - p1 <= 3.0 * extra_buffer, (p1, p4, extra_buffer)
    # the dataset size is exactly affine in the record count
    assert b4 - b1 == 3 * (b2 - b1)
    assert b2 > b1
