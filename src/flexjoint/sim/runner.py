"""Running scenarios in the C core.

``simulate(scenario)`` builds the C model (``fj_model``) once from the validated scenario, runs the fixed-step
engine in chunks (so a progress bar can advance and Ctrl-C is honoured between chunks) and returns a
:class:`~flexjoint.sim.result.Result` around an ``xarray.Dataset``. ``simulate_many`` runs several scenarios in
parallel threads: cffi releases the GIL during each C call, so the runs use all cores without extra processes.
"""

from __future__ import annotations

import os
import threading
from concurrent.futures import ThreadPoolExecutor
from typing import Callable, List, Optional, Sequence

from .. import _checks
from ..config.scenario import Scenario
from ..core.build import _Built
from ..core.complete import complete
from ..core.records import run_outputs
from .plausibility import RatingWarning, check  # noqa: F401 (RatingWarning: part of this module's API)
from ..errors import ConfigError
from .result import Result, _dataset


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


def record_bytes(rows: int, n_joints: int) -> int:
    """Memory of ``rows`` record rows of a run of ``n_joints`` joints [bytes] (every recorded variable, double)."""
    from ..core.build import NREC

    return int(rows) * NREC * int(n_joints) * 8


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


class _Cancelled(Exception):
    """Raised inside a worker of simulate_many when the batch is being abandoned (Ctrl-C or another run's error)."""


def prepare(scenario: Scenario) -> None:
    """Build the scenario's C model without running it: its C controllers compiled (or taken from the cache) and
    their parameters checked, every field validated by the core. Raises what :func:`simulate` would raise before
    its first sample (a sweep checks its runs' controllers so before it writes anything)."""
    _Built(scenario.validated(), record=False)


def simulate(scenario: Scenario, progress: bool | Callable[[int], None] = False, record: bool = True) -> Result:
    """Run one scenario. ``progress``: True for a tqdm bar on stderr, or a callable receiving the number of
    samples just done. Raises :class:`~flexjoint.errors.SimulationDiverged` if the state goes non-finite."""
    if not isinstance(scenario, Scenario):
        raise TypeError(f"simulate() takes a flexjoint.Scenario, not {type(scenario).__name__}")
    # lists changed in place since construction are checked here; what a serial arm's scenario left out is filled in
    # (flexjoint.complete), and the result carries the completed scenario
    scenario = complete(scenario.validated())
    for j, c in enumerate(scenario.controllers):
        if c.type == "external":
            raise ConfigError(f"controllers[{j}] is an external drive: its command comes from a Python controller, "
                              "which simulate() has none of; run it with flexjoint.Simulator(scenario, "
                              f"controllers={{{j + 1}: flexjoint.PyController(...)}}) (docs/your-controller.md)")
    import warnings

    for note in (_steady_note(scenario), long_run_warning(scenario)):
        if note:
            warnings.warn(note, UserWarning, stacklevel=2)
    b = _Built(scenario, record=record)
    if progress is True:
        from tqdm import tqdm

        with tqdm(total=b.n_samples, unit="sample", unit_scale=True, desc=scenario.name) as bar:
            b.run(bar.update)
    else:
        b.run(progress if callable(progress) else None)
    return check(Result(_dataset(run_outputs(b), scenario), scenario))


def simulate_many(scenarios: Sequence[Scenario], jobs: Optional[int] = None, progress: bool = False,
                  return_exceptions: bool = False) -> List:
    """Run scenarios in parallel threads (the C engine releases the GIL). Results keep the input order.

    ``jobs``: number of threads (default: the number of cores). ``progress``: a tqdm bar over all samples.
    ``return_exceptions``: put a run's exception in its slot instead of raising it.
    """
    scenarios = list(scenarios)
    jobs = _checks.jobs(jobs) or os.cpu_count() or 1
    for i, sc in enumerate(scenarios):
        if not isinstance(sc, Scenario):
            raise TypeError(f"simulate_many(): scenarios[{i}] is a {type(sc).__name__}, not a flexjoint.Scenario")
    bar = None
    if progress:
        from tqdm import tqdm

        bar = tqdm(total=sum(s.settings.n_samples for s in scenarios), unit="sample", unit_scale=True,
                   desc=f"{len(scenarios)} runs")
    lock = threading.Lock()
    stop = threading.Event()  # set on Ctrl-C or a run's error: running workers stop at their next chunk

    def tick(k):
        if stop.is_set():
            raise _Cancelled()
        if bar is not None:
            with lock:
                bar.update(k)

    def one(sc):
        if stop.is_set():
            raise _Cancelled()
        try:
            return simulate(sc, progress=tick)
        except _Cancelled:
            raise
        except Exception as e:  # noqa: BLE001
            if return_exceptions:
                return e
            stop.set()
            raise

    ex = ThreadPoolExecutor(max_workers=jobs)
    futures = [ex.submit(one, sc) for sc in scenarios]
    try:
        return [f.result() for f in futures]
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
        if bar is not None:
            bar.close()
