"""Two designs of the paper's gear from Python: the radial deformation w0* = 1.0 and 1.005.

Runs the conjugate, CS-profile and backlash stages (seconds, no mesh or FEA) of the precise design
for each value and prints the conjugate zones, the fitted CS radii and the no-load backlash:

    PYTHONPATH=. .venv/bin/python examples/w0_from_python.py [OUT]      (OUT: results root, default results)

The same calls work in a notebook. ``stages=["fea"]`` would run the whole pipeline (≈ 17 min and
≈ 8 GB per design at the default mesh).
"""
from __future__ import annotations

import sys
from pathlib import Path

from casefile import load_case, with_overrides
from pipeline import api

ROOT = Path(__file__).resolve().parent.parent


def main(out: str = "results") -> list[dict]:
    base = load_case(ROOT / "cases" / "dca160.toml")
    rows = []
    for w0 in (1.0, 1.005):
        case = with_overrides(base, {"name": f"example_w0_{w0:g}".replace(".", "p"), "gear.w0_star": w0,
                                     "conjugate.methods": ["precise"],
                                     "backlash.step_deg": 1.0})        # a quick look: 1° WG steps
        r = api.run(case, stages=["conjugate", "profile", "backlash"], out=out)
        conj, prof, bl = (r.summaries[s]["precise"] for s in ("conjugate", "profile", "backlash"))
        zones = [z["phi1_deg"] for z in conj["zones"] if z["flank"] == "right"]
        rows.append({"w0_star": w0, "zones_phi1_deg": zones,
                     "rho_concave_mm": prof["fit"]["rho_concave_mm"], "rho_convex_mm": prof["fit"]["rho_convex_mm"],
                     "backlash_mean_um": bl["stats"]["mean_um"], "backlash_std_um": bl["stats"]["std_um"],
                     "seconds": sum(r.seconds.values())})
    print(f"{'w0*':>6}  {'conjugate zones, φ1 (deg)':<34} {'ρ concave/convex (mm)':>22} {'backlash mean/std (µm)':>23}")
    for w in rows:
        z = " ∪ ".join(f"[{a:.3f}, {b:.3f}]" for a, b in w["zones_phi1_deg"])
        print(f"{w['w0_star']:6.3f}  {z:<34} {w['rho_concave_mm']:10.4f} / {w['rho_convex_mm']:.4f} "
              f"{w['backlash_mean_um']:11.3f} / {w['backlash_std_um']:.3f}")
    return rows


if __name__ == "__main__":
    main(*sys.argv[1:2])
