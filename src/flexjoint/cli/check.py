"""``flexjoint check MOTION (--robot NAME | --urdf PATH) [--drives FILE] [--repeat N | --periodic]
[--simulate CONTROLLER] [--out DIR]``: can the drives do this motion? Per joint the margins (>= 1 feasible) of
torque, torque rate, speed, voltage, peak and continuous current, I2t, winding temperature and gear life, static
and (with --simulate) from the closed-loop run, side by side (docs/check.md). Exit status 0: feasible, 1:
infeasible, 2: bad input."""

from __future__ import annotations


def add_arguments(p):
    from ..analysis.feasibility import DT, LIFE_HOURS
    from ..config.robots import ROBOTS
    from ..studies.check import CONTROLLERS

    p.add_argument("motion", help="the motion: a CSV (t column, one column per joint), an NPZ (t, q) or a TOML file "
                                  "with a [motion] table")
    which = p.add_mutually_exclusive_group(required=True)
    which.add_argument("--robot", choices=sorted(ROBOTS), help="preset robot")
    which.add_argument("--urdf", help="a serial arm's URDF file")
    p.add_argument("--lock", nargs="+", default=[], help="joints of --urdf to freeze at 0")
    p.add_argument("--drives", default=None, help="a drive-set TOML file ([joints.<name>] tables) over the sized drives")
    rep = p.add_mutually_exclusive_group()
    rep.add_argument("--repeat", type=int, default=1, help="repetitions back to back for the thermal margins "
                                                           "(default 1)")
    rep.add_argument("--periodic", action="store_true", help="the thermal margins in the periodic steady state")
    p.add_argument("--simulate", choices=CONTROLLERS, default=None, help="run the motion in closed loop with this "
                                                                           "torque controller and compare")
    p.add_argument("--out", default=None, help="write margins.csv, figures and report.md into this folder")
    p.add_argument("--dt", type=float, default=DT, help=f"the static check's grid [s] (default {DT:g})")
    p.add_argument("--torque-rate", type=float, default=None,
                   help="torque rate limit of every joint [N m/s] (default: the preset's published one)")
    p.add_argument("--life", type=float, default=LIFE_HOURS, help=f"gear life asked [h] (default {LIFE_HOURS:g})")
    p.add_argument("--sample-time", type=float, default=None, help="the closed loop's sample time [s]")
    p.add_argument("--outer-rate", type=float, default=None, help="the closed loop's outer-loop rate [Hz] (1000)")
    p.add_argument("--no-figures", action="store_true", help="write no figures")


def main(args) -> int:
    from ..studies.check import check, margin_summary

    r = check(args.motion, robot=args.robot, urdf=args.urdf, lock=args.lock, drives=args.drives,
              repeat=args.repeat, periodic=args.periodic, simulate=args.simulate, out_dir=args.out, dt=args.dt,
              torque_rate=args.torque_rate, life_hours=args.life, sample_time=args.sample_time,
              outer_rate=args.outer_rate, progress=args.simulate is not None, figures=not args.no_figures)
    st = r.static
    print(f"static check of {args.motion} on {r.settings['robot']} ({st.seconds:.3g} s): margins, limit / demand "
          "(>= 1 feasible)")
    print(margin_summary(st.table))
    if r.simulated is not None:
        print(f"\nsimulated ({r.settings['controller']}, T_s = {r.settings['sample_time']:g} s): margins")
        print(margin_summary(r.simulated))
        tr = r.tracking
        worst = tr.loc[tr["rms_error_pct"].idxmax()]
        print(f"tracking: worst RMS error {worst['rms_error_pct']:.3g} % of peak |tau_d| (joint {int(worst['joint'])}), "
              f"max |q_d - q| = {tr['position_error_max'].max():.3g} rad")
    for f in r.failures:
        print(f"infeasible: {f}")
    print("verdict: " + ("feasible" if r.feasible else "infeasible"))
    if r.files:
        print(f"wrote {', '.join(sorted(r.files))} into {args.out}")
    return r.exit_status
