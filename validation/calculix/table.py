"""Collect figures and wall times of all runs into a table (markdown)."""
import re, sys, os
sys.argv = ["x"]; sys.path.insert(0, __import__("os").path.dirname(__import__("os").path.abspath(__file__)))
from post import figures
runs = [("q_lin", "q_cam_lin", "linear (no NLGEOM), K=1e6, cam 2000"),
        ("q_nl4", "q_cam_nl", "NLGEOM K=1e4, cam 2000"),
        ("q_nl5", "q_cam_nl", "NLGEOM K=1e5, cam 2000"),
        ("q_nl6", "q_cam_nl", "NLGEOM K=1e6, cam 2000"),
        ("q_nl7", "q_cam_nl", "NLGEOM K=1e7, cam 2000"),
        ("q_nl6_c8", "q_cam8_nl", "NLGEOM K=1e6, cam 8000")]
print("| run | gap_minor µm | gap_45 µm | u_r mm | extent ° | hoop maj/min MPa | force N | max pen (analytic / ccx COPEN) nm | max p MPa | incs | wall |")
print("|---|---|---|---|---|---|---|---|---|---|---|")
for r, c, lab in runs:
    if not os.path.exists(r + ".time") or "real" not in open(r + ".time").read() or not os.path.exists(r + ".frd"):
        continue
    f = figures(r, c)
    wall = re.search(r"real\s+(\S+)", open(r + ".time").read()).group(1)
    sta = [l for l in open(r + ".sta").read().splitlines() if re.match(r"\s+1\s+\d+\s+\d+", l)]
    print(f"| {lab} | {f['gap_minor_um']:.3f} | {f['gap_45_um']:.4f} | {f['u_r_minor_mm']:.5f} | {f['extent_deg']:.2f} | "
          f"{f['hoop_major_MPa']:.2f} / {f['hoop_minor_MPa']:.2f} | {f['force_N']:.2f} | {f['max_pen_analytic_nm']:.2f} / {f['max_pen_facet_nm']:.3f} | "
          f"{f['max_p_MPa']:.4f} | {len(sta)} | {wall} ({f['u_source']}) |")
