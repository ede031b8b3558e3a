"""Batched lanes (docs/batch.md): runs of models with the same structure stepped side by side by the C core's
``fj_batch`` (csrc/include/fj_batch.h), each lane giving its run exactly the bits of the scalar engine.

This module decides which built runs (:class:`~flexjoint.core.build._Built`) can share a batch -- the C library
itself says whether a model can run in a lane (``fj_batch_supports``, with the reason when not) and gives its
structure as integers (``fj_batch_key``) -- and steps a batch of them in chunks. A lane is an ordinary run: its
``fj_data`` receives the state, accumulators, records and failure report, so :mod:`.records` reads it as after
``fj_step``.
"""

from __future__ import annotations

import os
from typing import Callable, Dict, List, NamedTuple, Optional, Sequence, Tuple

from ..errors import ConfigError, FlexjointError
from ._core import DEFINES, ffi, lib
from .build import CHUNK, _Built, _FAIL_SOURCE
from .enums import STATUS

__all__ = ["MAX_LANES", "ISAS", "BatchNote", "refusal", "structure_key", "best_isa", "lanes_per_vector", "Batch"]

#: most lanes in one batch (FJ_BATCH_MAX)
MAX_LANES = DEFINES["FJ_BATCH_MAX"]

#: instruction sets of the lane kernels by name (fj_isa); "auto": the best the CPU has
ISAS = {"auto": lib.FJ_ISA_AUTO, "portable": lib.FJ_ISA_PORTABLE, "avx2": lib.FJ_ISA_AVX2,
        "avx512": lib.FJ_ISA_AVX512}
_ISA_NAMES = {v: k for k, v in ISAS.items()}

#: the environment variable that picks the lanes' instruction set for every batch of this process (tests, benchmarks)
ISA_ENV = "FLEXJOINT_BATCH_ISA"


class BatchNote(NamedTuple):
    """How a run was stepped: ``batched`` (in a lane of a batch) or not, with ``isa`` (the lanes' instruction set)
    and ``lanes`` (the runs in its batch), or ``note``: why it ran scalar."""

    batched: bool
    note: str
    isa: Optional[str] = None
    lanes: int = 1

    def __str__(self):
        return (f"batched: lane of {self.lanes} on {self.isa}" if self.batched else f"scalar: {self.note}")


def refusal(b: _Built) -> Optional[str]:
    """Why the C core cannot run ``b`` in a lane (``fj_batch_supports``), or None if it can."""
    why = ffi.new("fj_error *")
    if lib.fj_batch_supports(b.m, why):
        return None
    return ffi.string(why.field).decode()


def structure_key(b: _Built) -> Tuple[int, ...]:
    """The structure of ``b``'s model as the C core sees it (``fj_batch_key``): runs with equal keys can share a
    batch."""
    key = ffi.new("int64_t[]", DEFINES["FJ_BATCH_KEY_MAX"])
    n = lib.fj_batch_key(b.m, key, DEFINES["FJ_BATCH_KEY_MAX"])
    if n < 0:  # pragma: no cover - the buffer has the C maximum
        raise FlexjointError("fj_batch_key: key buffer too small")
    return tuple(key[i] for i in range(n))


def best_isa() -> str:
    """The instruction set the lanes use on this CPU (``fj_batch_isa_best``)."""
    return _ISA_NAMES[lib.fj_batch_isa_best()]


def lanes_per_vector(isa: Optional[str] = None) -> int:
    """Lanes per vector of an instruction set (4 for AVX2, 8 for AVX-512, 2 for the portable kernel; None: the one
    a batch would use, FLEXJOINT_BATCH_ISA or the best the CPU has)."""
    code = _isa(isa)
    return int(lib.fj_batch_width(code if code != lib.FJ_ISA_AUTO else lib.fj_batch_isa_best()))


def _isa(isa: Optional[str]) -> int:
    name = isa if isa is not None else os.environ.get(ISA_ENV, "auto")
    if name not in ISAS:
        src = "isa" if isa is not None else f"environment variable {ISA_ENV}"
        raise ConfigError(f"{src} = {name!r}: allowed: {', '.join(ISAS)}")
    return ISAS[name]


class Batch:
    """Up to :data:`MAX_LANES` built runs (``fj_batch``) stepped together. ``isa``: an instruction set of
    :data:`ISAS` (default: the environment variable ``FLEXJOINT_BATCH_ISA``, else the best the CPU has)."""

    def __init__(self, builts: Sequence[_Built], isa: Optional[str] = None):
        builts = list(builts)
        if not 1 <= len(builts) <= MAX_LANES:
            raise ConfigError(f"a batch takes 1 .. {MAX_LANES} runs, not {len(builts)}")
        self.builts = builts
        self.b = ffi.new("fj_batch *")
        self._m = ffi.new("fj_model *[]", [x.m for x in builts])
        self._d = ffi.new("fj_data *[]", [x.d for x in builts])
        err = ffi.new("fj_error *")
        st = lib.fj_batch_init(self.b, self._m, self._d, len(builts), _isa(isa), err)
        if st != lib.FJ_OK:
            raise ConfigError(f"the core refused the batch: {ffi.string(err.field).decode()} = {err.value!r} "
                              f"(status {st}, {STATUS.get(st, 'unknown')})")
        self.isa = _ISA_NAMES[self.b.isa]
        self.width = int(self.b.width)

    def __len__(self):
        return len(self.builts)

    def status(self, lane: int) -> int:
        """``fj_batch.status`` of lane ``lane``: ``lib.FJ_OK``, or ``lib.FJ_ENONFINITE`` once it stopped."""
        return int(self.b.status[lane])

    def step(self, k: int) -> List[int]:
        """``k`` more samples of every lane still running (``fj_batch_step``); returns the lanes that stopped in
        this call (their state went non-finite: :meth:`failure` gives the error)."""
        before = [self.status(i) for i in range(len(self))]
        st = lib.fj_batch_step(self.b, k)
        if st not in (lib.FJ_OK, lib.FJ_ENONFINITE):
            raise FlexjointError(f"fj_batch_step: {ffi.string(self.b.err.field).decode()} (status {st}, "
                                 f"{STATUS.get(st, 'unknown')})")
        return [i for i in range(len(self)) if before[i] == lib.FJ_OK and self.status(i) != lib.FJ_OK]

    def failure(self, lane: int):
        """The :class:`~flexjoint.errors.SimulationDiverged` of a stopped lane, as its scalar run raises it."""
        from ..errors import SimulationDiverged

        x = self.builts[lane]
        d = x.d
        return SimulationDiverged(d.fail_t, x.state_dict(d.fail_x), x.state_dict(d.fail_x_prev),
                                  _FAIL_SOURCE.get(d.fail_src, "state"))

    def reset(self, lanes: Optional[Sequence[int]] = None) -> None:
        """Back to their scenarios' initial states (all lanes, or those listed): each lane's data reset as
        :meth:`_Built.reset` does, then its status cleared (``fj_batch_reset``)."""
        lanes = range(len(self)) if lanes is None else lanes
        mask = 0
        for i in lanes:
            self.builts[i].reset()
            mask |= 1 << i
        st = lib.fj_batch_reset(self.b, mask, ffi.NULL, 0)
        if st != lib.FJ_OK:  # pragma: no cover - the lanes were just reset
            raise FlexjointError(f"fj_batch_reset: {ffi.string(self.b.err.field).decode()}")

    def run(self, n_samples: int, progress: Optional[Callable[[int], None]] = None, chunk: int = CHUNK) -> Dict[
            int, Exception]:
        """Step every lane ``n_samples`` samples in chunks (``progress(k)`` after each with the samples done by the
        running lanes); returns the lanes that diverged, each with its error."""
        failed: Dict[int, Exception] = {}
        done = 0
        while done < n_samples:
            k = min(chunk, n_samples - done)
            running = sum(1 for i in range(len(self)) if self.status(i) == lib.FJ_OK)
            for i in self.step(k):
                failed[i] = self.failure(i)
            done += k
            if progress is not None:
                progress(k * running)
            if len(failed) == len(self):
                break
        return failed
