"""``flexjoint vectors --out DIR``: the golden vectors of the controllers (:mod:`flexjoint.studies.vectors`,
docs/embedded.md §3): per controller and paper case, the measurements and references the controller saw and the
outputs it produced in a closed-loop run, one ``.in.bin`` and one ``.out.bin`` file per case, plus ``index.json``.
The repository's copy is ``tests/vectors/`` (``flexjoint vectors --out tests/vectors`` regenerates it)."""

from __future__ import annotations

import sys

from ..studies import vectors as V


def add_arguments(p):
    p.add_argument("--out", required=True, help="output directory (the repository's vectors: tests/vectors)")
    p.add_argument("--samples", type=int, default=2000, help="samples per case, from t = 0 (default 2000)")
    p.add_argument("--controllers", nargs="+", default=list(V.CONTROLLERS), choices=V.CONTROLLERS,
                   help="controllers (default pd dsmc sme)")
    p.add_argument("--cases", nargs="+", default=list(V.CASES), choices=V.CASES, help="paper cases (default a b c)")
    p.add_argument("--stiffness", type=float, nargs="+", default=list(V.STIFFNESSES),
                   help="joint stiffness values [N m/rad] (default 10000)")
    p.add_argument("--joints", type=int, nargs="+", default=list(V.JOINTS), choices=(1, 2),
                   help="joints (default 1)")


def main(args) -> int:
    idx = V.write_vectors(args.out, n_samples=args.samples, controllers=args.controllers, cases=args.cases,
                          stiffness=args.stiffness, joints=args.joints)
    print(f"wrote {len(idx['cases'])} cases ({2 * len(idx['cases'])} files and index.json) to {args.out}",
          file=sys.stderr)
    return 0
