"""``flexjoint run SCENARIO.toml --out FILE.nc``: one scenario, written to netCDF with a progress bar."""

from __future__ import annotations

import sys


def add_arguments(p):
    p.add_argument("scenario", help="scenario TOML file (see examples/)")
    p.add_argument("--out", required=True, help="netCDF file to write (written atomically)")
    p.add_argument("--no-progress", action="store_true", help="do not show a progress bar")
    p.add_argument("--yes", action="store_true", help="run even if the run is estimated to take over 10 minutes")


def check_writable(out) -> None:
    """Fail before a long run, not after it, when the output cannot be written: the path must not be a directory
    and its folder must be creatable and writable. Creates nothing (the folder is made after the run)."""
    from .._atomic import check_destination

    check_destination(out, kind="file", what="--out")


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
    from ..sim.runner import long_run_warning

    long = long_run_warning(sc)
    if long and not args.yes:
        raise FlexjointError(f"{long}; pass --yes to run it anyway")
    import warnings

    with warnings.catch_warnings():  # the notes above were printed already; the plausibility findings below
        warnings.simplefilter("ignore", UserWarning)
        res = simulate(sc, progress=not args.no_progress)
    from pathlib import Path

    parent = Path(args.out).parent
    if not parent.exists():
        print(f"flexjoint run: note: creating the folder {parent}", file=sys.stderr)
    from .._atomic import clean_stale

    clean_stale(parent)
    try:
        path = res.to_netcdf(args.out)  # temporary file renamed into place; removed on failure
    except OSError as e:
        raise FlexjointError(f"cannot write {args.out}: {e}") from e
    print(f"wrote {path} ({res.dataset.sizes['time']} records, {sc.settings.n_samples} samples)", file=sys.stderr)
    for finding in res.dataset.attrs.get("plausibility", "ok").splitlines():
        if finding != "ok":
            print(f"flexjoint run: warning: {finding}", file=sys.stderr)
    return 0
