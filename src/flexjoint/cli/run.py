"""``flexjoint run SCENARIO.toml --out FILE.nc``: one scenario, written to netCDF with a progress bar."""

from __future__ import annotations

import sys


def add_arguments(p):
    p.add_argument("scenario", help="scenario TOML file (see examples/)")
    p.add_argument("--out", required=True, help="netCDF file to write (written atomically)")
    p.add_argument("--no-progress", action="store_true", help="do not show a progress bar")


def check_writable(out) -> None:
    """Fail before a long run, not after it, when the output cannot be written: the path must not be a directory
    and its folder must be creatable and writable."""
    import os
    from pathlib import Path

    from ..errors import FlexjointError

    p = Path(out)
    if p.is_dir():
        raise FlexjointError(f"cannot write {out}: it is a directory; give a file name such as {p / 'run.nc'}")
    try:
        p.parent.mkdir(parents=True, exist_ok=True)
    except OSError as e:
        raise FlexjointError(f"cannot write {out}: cannot create its folder ({e.strerror or e})") from None
    if not os.access(p.parent, os.W_OK):
        raise FlexjointError(f"cannot write {out}: its folder {p.parent} is not writable")


def main(args) -> int:
    from ..errors import FlexjointError
    from ..config.scenario import Scenario
    from ..sim.runner import simulate

    sc = Scenario.load(args.scenario)
    check_writable(args.out)
    st = sc.settings
    if st.t_steady >= st.duration:
        print(f"flexjoint run: note: settings.t_steady = {st.t_steady:g} s is not before the end of the run "
              f"(duration = {st.duration:g} s), so the steady-window metrics (rms_error_steady_full, "
              "max_error_steady_full) are empty", file=sys.stderr)
    res = simulate(sc, progress=not args.no_progress)
    try:
        path = res.to_netcdf(args.out)  # temporary file renamed into place; removed on failure
    except OSError as e:
        raise FlexjointError(f"cannot write {args.out}: {e}") from e
    print(f"wrote {path} ({res.dataset.sizes['time']} records, {sc.settings.n_samples} samples)", file=sys.stderr)
    return 0
