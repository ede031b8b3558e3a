"""Options every study-like command shares, defined once: the output folder, the run length, the sample time, the
parallel jobs and the progress bar."""

from __future__ import annotations

from typing import Optional


def add_common(p, duration: Optional[float] = None, sample_time: bool = False, out_help: str = "output directory"):
    """Add ``--out`` (required), ``--duration`` (when a default is given) [s], ``--sample-time`` (when asked) [s],
    ``--jobs`` and ``--no-progress`` to the parser ``p``."""
    p.add_argument("--out", required=True, help=out_help)
    if duration is not None:
        p.add_argument("--duration", type=float, default=duration,
                       help=f"simulated time per run [s] (default {duration:g})")
    if sample_time:
        p.add_argument("--sample-time", type=float, default=1e-6,
                       help="controller sample time T_s [s] (default 1e-6)")
    p.add_argument("--jobs", type=int, default=None, help="parallel runs (default: the number of cores)")
    p.add_argument("--no-progress", action="store_true", help="do not show a progress bar")
