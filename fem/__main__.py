"""``python -m fem CASEFILE --out results [--method precise|approximate ...]``: contact FEA of each
design from ``<out>/<case>/<method>/mesh/model.msh`` into ``<out>/<case>/<method>/fea/``."""
from __future__ import annotations

import sys

from casefile import CaseError, load_case
from casefile.cli import stage_parser

from .run import run_design
from .solver import StepFailed


def main(argv: list[str] | None = None) -> int:
    ap = stage_parser("python -m fem", __doc__.splitlines()[0])
    ap.add_argument("--method", action="append", choices=("precise", "approximate"),
                    help="design(s) (repeatable; default: the case's conjugate.methods)")
    ap.add_argument("--no-pictures", action="store_true")
    ap.add_argument("-v", "--verbose", action="store_true", help="log every Newton iteration")
    args = ap.parse_args(argv)
    if args.verbose:
        import logging

        logging.basicConfig(level=logging.INFO, format="%(message)s", stream=sys.stdout)
    try:
        case = load_case(args.case)
        for method in args.method or list(case.conjugate.methods):
            s = run_design(case, method, args.out, pictures=not args.no_pictures)
            h = s["steps"]["load"]["metrics"]
            print(f"fem {case.name}/{method}: {s['model']['mesh_stats']['dofs']} DOFs, "
                  f"FS max von Mises {h['fs_von_mises_max']['value']:.1f} MPa, "
                  f"{h['loaded_pairs']} loaded pairs, torque balance {h['torque_balance_rel']:.2e}, "
                  f"{s['timings_s']['total_s']:.1f} s")
    except (CaseError, FileNotFoundError, ValueError) as exc:
        print(f"fem: error: {exc}", file=sys.stderr)
        return 2
    except StepFailed as exc:
        print(f"fem: error: {exc}", file=sys.stderr)
        return 3
    return 0


if __name__ == "__main__":
    sys.exit(main())
