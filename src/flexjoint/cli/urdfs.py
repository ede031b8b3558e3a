"""``flexjoint urdfs``: the URDFs the robots extra installs (example-robot-data), one path a line; any serial arm
among them runs with ``flexjoint study arm --urdf PATH`` (:func:`flexjoint.config.robots.shipped_urdfs`)."""

from __future__ import annotations


def add_arguments(p):
    p.add_argument("--names", action="store_true", help="print the names inside the package only, not the paths")


def main(args) -> int:
    from ..config.robots import ROBOTS, shipped_urdfs

    preset = {v[0]: k for k, v in ROBOTS.items()}
    for rel, path in shipped_urdfs().items():
        mark = f"   (preset {preset[rel]!r})" if rel in preset else ""
        print((rel if args.names else str(path)) + mark)
    return 0
