"""Running scenarios in the C core.

``simulate(scenario)`` builds the C model (``fj_model``) once from the validated scenario, runs the fixed-step
engine in chunks (so a progress bar can advance and Ctrl-C is honoured between chunks) and returns a
:class:`~flexjoint.sim.result.Result` around an ``xarray.Dataset``. ``simulate_many`` runs several scenarios: it
groups the scenarios of one structure and length into batches whose runs the core steps side by side on the vector
units (docs/batch.md; every lane the bits of its scalar run) and runs the batches and the other scenarios in
parallel threads: cffi releases the GIL during each C call, so the runs use all cores without extra processes.
"""

from __future__ import annotations

import os
import threading
from concurrent.futures import ThreadPoolExecutor
from typing import Callable, List, Optional, Sequence

from .. import _checks
from ..config.scenario import Scenario
from ..core.batch import MAX_LANES, Batch, BatchNote, lanes_per_vector, refusal, structure_key
from ..core.build import _Built
from ..core.complete import complete
from ..core.records import run_outputs
from ..errors import ConfigError
from .plausibility import RatingWarning, check  # noqa: F401 (RatingWarning: part of this module's API)
from .result import Result


#: simulate() warns (and ``flexjoint run`` asks for --yes) when a run is estimated to take longer than this [s]
#: (10 min: the paper's robot runs about 2.4e6 samples/s on the development machine, so 10 min are about 1.4e9
#: samples and 1e10 samples take over an hour)
LONG_RUN_SECONDS = 600.0
#: runs of fewer samples are not timed beforehand (at the planar robot's speed they take minutes at most)
_ESTIMATE_ABOVE = 50_000_000


def estimate_run_time(scenario: Scenario, samples: int = 20_000) -> float:
    """The wall time [s] the run would take on this machine, from the measured speed of ``samples`` samples of
    the same scenario (without recording; threads and other load make the real time differ, so this is an
    order of magnitude)."""
    import time

    b = _Built(scenario, record=False)
    k = max(1, min(samples, b.n_samples))
    t0 = time.perf_counter()
    try:
        b.advance(k)
    except Exception:  # noqa: BLE001 - a run that fails early is not long
        return 0.0
    dt = time.perf_counter() - t0
    return dt / k * b.n_samples


def _human(seconds: float) -> str:
    return f"{seconds / 3600:.1f} h" if seconds >= 3600 else f"{seconds / 60:.0f} min"


def long_run_warning(scenario: Scenario) -> Optional[str]:
    """A sentence when the run is estimated to take longer than LONG_RUN_SECONDS, else None."""
    n = scenario.settings.n_samples
    if n <= _ESTIMATE_ABOVE:
        return None
    est = estimate_run_time(scenario)
    if est <= LONG_RUN_SECONDS:
        return None
    return (f"scenario {scenario.name!r}: {n:.3g} samples would take about {_human(est)} here (measured "
            f"{n / est:.3g} samples/s on a short part of it); shorten settings.duration or raise "
            "settings.sample_time if that is not intended")


def _steady_note(scenario: Scenario, end: Optional[float] = None, what: str = "duration") -> Optional[str]:
    """The warning of an empty steady window: ``settings.t_steady`` not before the end of the run (``end``,
    default ``settings.duration``; ``what`` names it in the sentence)."""
    st = scenario.settings
    end = st.duration if end is None else end
    if st.t_steady >= end:
        return (f"settings.t_steady = {st.t_steady:g} s is not before the end of the run ({what} = "
                f"{end:g} s): the steady-window metrics (rms_error_steady_full, max_error_steady_full, "
                "rms_error_steady, max_error_steady) are empty (NaN)")
    return None


def record_bytes(rows: int, n_joints: int) -> int:
    """Memory of ``rows`` record rows of a run of ``n_joints`` joints [bytes] (every recorded variable, double)."""
    from ..core.build import NREC

    return int(rows) * NREC * int(n_joints) * 8


class _Cancelled(Exception):
    """Raised inside a worker of simulate_many when the batch is being abandoned (Ctrl-C or another run's error)."""


def prepare(scenario: Scenario) -> None:
    """Build the scenario's C model without running it: its C controllers compiled (or taken from the cache) and
    their parameters checked, every field validated by the core. Raises what :func:`simulate` would raise before
    its first sample (a sweep checks its runs' controllers so before it writes anything)."""
    _Built(scenario.validated(), record=False)


def _ready(scenario: Scenario) -> Scenario:
    """A validated scenario made ready to run: what a serial arm's scenario left out filled in
    (:func:`flexjoint.complete`; the result carries the completed scenario), refused if a drive needs a Python
    controller."""
    scenario = complete(scenario)
    for j, c in enumerate(scenario.controllers):
        if c.type == "external":
            raise ConfigError(f"controllers[{j}] is an external drive: its command comes from a Python controller, "
                              "which simulate() has none of; run it with flexjoint.Simulator(scenario, "
                              f"controllers={{{j + 1}: flexjoint.PyController(...)}}) (docs/your-controller.md)")
    return scenario


def _warn_notes(scenario: Scenario, stacklevel: int) -> None:
    import warnings

    for note in (_steady_note(scenario), long_run_warning(scenario)):
        if note:
            warnings.warn(note, UserWarning, stacklevel=stacklevel + 1)


def _run_scalar(scenario: Scenario, progress, record: bool, note: str) -> Result:
    b = _Built(scenario, record=record)
    if progress is True:
        from tqdm import tqdm

        with tqdm(total=b.n_samples, unit="sample", unit_scale=True, desc=scenario.name) as bar:
            b.run(bar.update)
    else:
        b.run(progress if callable(progress) else None)
    return check(Result(None, scenario, batch=BatchNote(False, note), outputs=run_outputs(b)), stacklevel=4)


def simulate(scenario: Scenario, progress: bool | Callable[[int], None] = False, record: bool = True) -> Result:
    """Run one scenario. ``progress``: True for a tqdm bar on stderr, or a callable receiving the number of
    samples just done. Raises :class:`~flexjoint.errors.SimulationDiverged` if the state goes non-finite."""
    if not isinstance(scenario, Scenario):
        raise TypeError(f"simulate() takes a flexjoint.Scenario, not {type(scenario).__name__}")
    # lists changed in place since construction are checked here; what a serial arm's scenario left out is filled in
    scenario = _ready(scenario.validated())
    _warn_notes(scenario, stacklevel=2)
    return _run_scalar(scenario, progress, record, "simulate() runs one scenario")


def lane_width(isa: Optional[str] = None) -> int:
    """Lanes per vector of the batched lanes on this CPU (8 with AVX-512, 4 with AVX2, 2 otherwise; ``isa``: one
    of "auto", "avx512", "avx2", "portable", default FLEXJOINT_BATCH_ISA or "auto"): batches fill their vectors best
    in multiples of it."""
    return lanes_per_vector(isa)


#: why a scenario that the lanes could take ran scalar anyway
_ALONE = "no other scenario of its structure and length in this call"


def _plan(scenarios: List[Scenario], jobs: int, record: bool, batch: bool, isa: Optional[str], skip=frozenset()):
    """The work of simulate_many: ("scalar", index, note) and ("batch", [indices], [built runs]) items. A scenario
    whose model cannot be built gets ("error", index, exception). Batches group runs of equal structure (the C
    core's key) and sample count, at most MAX_LANES each, split so that the threads share them."""
    if not batch:
        return [("scalar", i, "batch=False") for i in range(len(scenarios)) if i not in skip]
    items, groups = [], {}
    for i, sc in enumerate(scenarios):
        if i in skip:
            continue
        try:
            b = _Built(sc, record=record)
        except Exception as e:  # noqa: BLE001 - reported in its slot as simulate() would raise it
            items.append(("error", i, e))
            continue
        why = refusal(b)
        if why is not None:
            items.append(("scalar", i, f"the lanes do not take it: {why}"))
            continue
        groups.setdefault((structure_key(b), b.n_samples), []).append((i, b))
    width = lanes_per_vector(isa)
    for members in groups.values():
        if len(members) == 1:
            items.append(("scalar", members[0][0], _ALONE))
            continue
        # batches of whole vectors of lanes where the threads can share them (at most MAX_LANES in one), the runs
        # split evenly among as many batches as that takes (no run left alone)
        per = -(-len(members) // max(1, jobs))
        size = min(MAX_LANES, max(width, -(-per // width) * width))
        k = -(-len(members) // size)
        start = 0
        for part_i in range(k):
            end = start + len(members) // k + (part_i < len(members) % k)
            part = members[start:end]
            start = end
            items.append(("batch", [i for i, _ in part], [b for _, b in part]))
    return items


def simulate_many(scenarios: Sequence[Scenario], jobs: Optional[int] = None, progress: bool = False,
                  return_exceptions: bool = False, batch: bool = True, record: bool = True,
                  isa: Optional[str] = None) -> List:
    """Run scenarios in parallel threads (the C engine releases the GIL). Results keep the input order.

    ``jobs``: number of threads (default: the number of cores). ``progress``: a tqdm bar over all samples.
    ``return_exceptions``: put a run's exception in its slot instead of raising it. ``batch``: group the scenarios
    of one structure (joint count, arm and its dynamics path, substeps, drive, inverter and sensing kinds: the C
    core's key) and sample count into batched lanes, up to 16 runs stepped side by side on the vector units
    (docs/batch.md); each result equals ``simulate`` of its scenario bit for bit, and its ``batch`` attribute says
    whether it ran in a lane or scalar and why (a kind the lanes do not take, e.g. exact PWM switching instants, or
    no other scenario of its kind). ``batch=False``: every scenario scalar. ``record``: keep the recorded time
    series (as :func:`simulate`). ``isa``: the lanes' instruction set ("auto", "avx512", "avx2", "portable";
    default: the environment variable FLEXJOINT_BATCH_ISA, else the best the CPU has).
    """
    scenarios = list(scenarios)
    jobs = _checks.jobs(jobs) or os.cpu_count() or 1
    for i, sc in enumerate(scenarios):
        if not isinstance(sc, Scenario):
            raise TypeError(f"simulate_many(): scenarios[{i}] is a {type(sc).__name__}, not a flexjoint.Scenario")
    if isa is not None:
        from ..core.batch import ISAS

        if isa not in ISAS:
            from ..errors import ConfigError

            raise ConfigError(f"simulate_many(): isa = {isa!r}; allowed: {', '.join(ISAS)}")
    bar = None
    if progress:
        from tqdm import tqdm

        bar = tqdm(total=sum(s.settings.n_samples for s in scenarios), unit="sample", unit_scale=True,
                   desc=f"{len(scenarios)} runs")
    lock = threading.Lock()
    stop = threading.Event()  # set on Ctrl-C or a run's error: running workers stop at their next chunk
    out: List = [None] * len(scenarios)

    def tick(k):
        if stop.is_set():
            raise _Cancelled()
        if bar is not None:
            with lock:
                bar.update(k)

    def fail(i, e):
        if return_exceptions:
            out[i] = e
            return
        stop.set()
        raise e

    def scalar(i, note):
        if stop.is_set():
            raise _Cancelled()
        try:
            r = simulate(scenarios[i], progress=tick, record=record)
            r.batch = BatchNote(False, note)
            out[i] = r
        except _Cancelled:
            raise
        except Exception as e:  # noqa: BLE001
            fail(i, e)

    def lanes(idx, builts):
        if stop.is_set():
            raise _Cancelled()
        bt = Batch(builts, isa=isa)
        note = BatchNote(True, "", bt.isa, len(builts))
        failed = bt.run(builts[0].n_samples, progress=tick)
        for lane, (i, b) in enumerate(zip(idx, builts)):
            if lane in failed:
                fail(i, failed[lane])
            else:
                out[i] = check(Result(None, b.sc, batch=note, outputs=run_outputs(b)), stacklevel=5)

    try:
        items, ready = [], []
        for i, sc in enumerate(scenarios):  # a scenario that cannot run is an error in its slot, as simulate() raises
            try:
                ready.append(_ready(sc.validated()))
            except Exception as e:  # noqa: BLE001
                ready.append(sc)
                items.append(("error", i, e))
        scenarios = ready
        bad = {item[1] for item in items}
        items += _plan(scenarios, jobs, record, batch, isa, skip=bad)
        for item in items:  # the notes simulate() gives (a scalar run's, by simulate() itself), pointing at the caller
            if item[0] == "batch":
                for i in item[1]:
                    _warn_notes(scenarios[i], stacklevel=2)
        work = []
        for item in items:
            if item[0] == "error":
                fail(item[1], item[2])
            elif item[0] == "scalar":
                work.append((scalar, item[1], item[2]))
            else:
                work.append((lanes, item[1], item[2]))
        # the batches first (the longest pieces of work), then the single runs
        work.sort(key=lambda w: w[0] is scalar)
        if jobs == 1 or len(work) <= 1:
            for f, a, b in work:
                f(a, b)
            return out
        ex = ThreadPoolExecutor(max_workers=jobs)
        futures = [ex.submit(f, a, b) for f, a, b in work]
        try:
            for f in futures:
                f.result()
            return out
        except _Cancelled:
            # an earlier run in the list was stopped because a later one failed: raise that failure
            ex.shutdown(wait=True, cancel_futures=True)
            for f in futures:
                if f.done() and not f.cancelled() and not isinstance(f.exception(), (type(None), _Cancelled)):
                    raise f.exception() from None
            raise
        except BaseException:
            stop.set()
            raise
        finally:
            ex.shutdown(wait=True, cancel_futures=True)
    finally:
        if bar is not None:
            bar.close()
