"""``python -m meshing CASEFILE --out results [--method M ...] [--level L]``

Meshes each design (default: the case's ``conjugate.methods``) from its fitted CS tooth space
``<out>/<case>/<method>/cs_profile.json`` into ``<out>/<case>/<method>/mesh/``.
"""
from __future__ import annotations

import sys
import time
from pathlib import Path

from casefile import CaseError, load_case
from casefile.cli import stage_parser

from .build import MeshQualityError, mesh_design
from .interference import InterferenceError
from .source import load_tooth_space


def main(argv: list[str] | None = None) -> int:
    ap = stage_parser("python -m meshing", __doc__.splitlines()[0])
    ap.add_argument("--method", action="append", choices=("precise", "approximate"),
                    help="design(s) to mesh (repeatable; default: the case's conjugate.methods)")
    ap.add_argument("--level", choices=("coarse", "default", "fine"), help="override mesh.level")
    ap.add_argument("--no-pictures", action="store_true", help="skip the PNGs")
    args = ap.parse_args(argv)
    try:
        case = load_case(args.case)
        methods = args.method or list(case.conjugate.methods)
        for method in methods:
            t = time.perf_counter()
            d = Path(args.out) / case.name / method
            ts = load_tooth_space(d / "cs_profile.json", case, method)
            s = mesh_design(case, ts, d / "mesh", method, args.level, pictures=not args.no_pictures)
            b = s["bodies"]
            print(f"meshing {case.name}/{method} [{s['level']}]: FS {b['fs']['elements']} / CS {b['cs']['elements']}"
                  f" / cam {b['cam']['elements']} triangles, min angle "
                  f"{min(x['min_angle_deg'] for x in b.values()):.1f}°, {time.perf_counter() - t:.1f} s")
    except (CaseError, InterferenceError, MeshQualityError, FileNotFoundError, ValueError) as exc:
        print(f"meshing: error: {exc}", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    sys.exit(main())
