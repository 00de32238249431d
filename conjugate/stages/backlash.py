"""``python -m conjugate.stages.backlash CASE.toml --out results``: no-load backlash map, both designs.

Reads ``results/<case>/<method>/cs_profile.json`` (the fitted tooth space of each design) and
places every FS tooth with the exact (precise) kinematics over a full WG cycle. Writes per
design ``backlash.json`` (statistics, provenance) and ``backlash_map.csv``; and for the case
``backlash_map.png`` and ``backlash_hist.png``. Statistics are over the pairs in engagement
on one side of one major axis: the tooth's φ1 lies in a conjugate zone of the precise
kinematics (the true motion); the other three quarter-cycles are reported as a symmetry check.
"""
from __future__ import annotations

import sys
import time
from pathlib import Path

import numpy as np

from casefile.cli import case_or_exit, stage_parser
from casefile.output import provenance, save_figure, write_csv, write_json

from conjugate.backlash.cycle import backlash_map, engaged_mask, fs_tooth_pieces, statistics, tooth_poses
from conjugate.geometry.dca import DCAFlank
from conjugate.geometry.distance import Chain, chain_gap
from conjugate.profile.toothspace import CSToothSpace


def precise_zones(case) -> list[tuple[float, float]]:
    """Right-flank conjugate zones (φ1, deg) of the precise kinematics."""
    from conjugate.envelope.solver import solve

    return [tuple(z.phi1_deg) for z in solve(case, "precise").zones if z.flank == "right"]


def run_design(case, ts: CSToothSpace, zones):
    fs = Chain.from_pieces(fs_tooth_pieces(DCAFlank.from_case(case)), "left")
    cs = Chain.from_pieces(ts.pieces, "right")
    ell = case.neutral
    t0 = time.perf_counter()
    bm = backlash_map(fs, cs, ell, case.gear.zf, case.gear.zc, case.backlash.step_deg)
    dt = time.perf_counter() - t0
    tol, itol = case.backlash.contact_tol_um, case.backlash.interference_tol_um
    quarters = {f"axis{ax}_{'plus' if sd > 0 else 'minus'}":
                statistics(bm.backlash_um[engaged_mask(bm.phi1_deg, zones, sd, ax)], tol, itol)
                for ax in (0, 1) for sd in (1, -1)}
    return bm, quarters, dt


def join_events(case, ts: CSToothSpace, zones) -> list[dict]:
    """Backlash at the instants a tooth passes a cam join (φ1 = ±φj of a four-arc cam), exactly:
    there the tooth's angular velocity jumps, the backlash has a kink, and the map's φ2 grid
    generally straddles it. Tooth 0 on the first major axis; empty for a smooth cam."""
    cv = case.neutral
    if not cv.joins:
        return []
    fs = Chain.from_pieces(fs_tooth_pieces(DCAFlank.from_case(case)), "left")
    cs = Chain.from_pieces(ts.pieces, "right")
    zf, zc = case.gear.zf, case.gear.zc
    out = []
    for pj in cv.joins:
        for sg in (1.0, -1.0):
            phi1 = sg * pj
            phi2 = (zf / zc) * float(cv.arc_length(np.array(phi1))) / cv.r_m
            ps = tooth_poses(cv, zf, zc, np.array([0]), np.array([phi2]))
            g = chain_gap(fs, cs, ps.beta.ravel(), ps.p.reshape(-1, 2))
            d = float(np.degrees(phi1))
            out.append({"phi1_deg": d, "phi2_deg": float(np.degrees(phi2)), "backlash_um": float(g.gap[0] * 1e3),
                        "in_zone": any(lo <= abs(d) <= hi for lo, hi in zones)})
    return out


def colour_range(bm, zones) -> tuple[float, float]:
    """The backlash map's colour range (µm): from the smallest backlash of the map (interference, < 0)
    to the largest of the engaged pairs (φ1 in a conjugate zone, either side of either major axis);
    the teeth out of engagement are far larger and shown above the range. 0 stays the centre: with no
    interference the range starts at −1/10 of its top."""
    b = bm.backlash_um
    eng = np.zeros(b.shape, bool)
    for ax in (0, 1):
        for sd in (1, -1):
            eng |= engaged_mask(bm.phi1_deg, zones, sd, ax)
    hi = float(b[eng].max()) if eng.any() else float(np.percentile(b, 5))
    lo = min(float(b.min()), 0.0)
    hi = max(hi, 1e-6 * max(1.0, abs(lo)))
    if lo >= 0.0:
        lo = -0.1 * hi
    return lo, hi


def map_figure(case, maps: dict, zones):
    """The backlash map of each design (tooth × WG angle), its colour range from its own data
    (:func:`colour_range`)."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.colors import TwoSlopeNorm

    itol = case.backlash.interference_tol_um
    fig, axs = plt.subplots(len(maps), 1, figsize=(12, 4.4 * len(maps)), squeeze=False)
    cmap = plt.get_cmap("RdYlBu").copy()
    cmap.set_over("0.85")
    for ax, (method, bm) in zip(axs[:, 0], maps.items()):
        lo, hi = colour_range(bm, zones)
        im = ax.pcolormesh(bm.phi2_deg, bm.k, bm.backlash_um, shading="nearest", cmap=cmap,
                           norm=TwoSlopeNorm(vmin=lo, vcenter=0.0, vmax=hi))
        if (bm.backlash_um < -itol).any():
            ax.contour(bm.phi2_deg, bm.k, bm.backlash_um, levels=[-itol], colors="k", linewidths=0.6)
        ax.set_xlabel("wave-generator angle φ2 (deg)")
        ax.set_ylabel("FS tooth index k")
        ax.set_title(f"{case.name}, {method} CS design under the precise kinematics: no-load backlash "
                     f"(grey > {hi:.3g} µm, the engaged pairs' largest; black contour: interference deeper "
                     f"than {itol:g} µm)", fontsize=9)
        fig.colorbar(im, ax=ax, label="backlash (µm, < 0 interference)", extend="max")
    return fig


def plots(case, maps: dict, zones, root: Path) -> None:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    save_figure(map_figure(case, maps, zones), root / "backlash_map.png")
    fig, ax = plt.subplots(figsize=(8, 5))
    for method, bm in maps.items():
        b = bm.backlash_um[engaged_mask(bm.phi1_deg, zones, 1, 0)]
        ax.hist(b, bins=80, alpha=0.55, label=f"{method} design (mean {b.mean():.3f} µm, std {b.std():.3f} µm)")
    ax.axvline(0, color="k", lw=0.8)
    ax.set_xlabel("backlash of engaged pairs, one side of the major axis (µm; < 0 interference)")
    ax.set_ylabel("pairs (tooth × WG angle)")
    ax.legend()
    save_figure(fig, root / "backlash_hist.png")


def main(argv: list[str] | None = None) -> int:
    args = stage_parser("python -m conjugate.stages.backlash", __doc__.splitlines()[0]).parse_args(argv)
    case = case_or_exit(args.case)
    root = Path(args.out) / case.name
    missing = [m for m in case.conjugate.methods if not (root / m / "cs_profile.json").is_file()]
    if missing:
        print(f"error: {case.name}: no CS profile of {', '.join(missing)} in {root} (run the profile stage first: "
              f"make profile case={case.name}, or python -m conjugate.stages.profile {args.case} --out {args.out})",
              file=sys.stderr)
        return 2
    zones = precise_zones(case)
    maps = {}
    for method in case.conjugate.methods:
        ts = CSToothSpace.from_json(root / method / "cs_profile.json")
        bm, quarters, dt = run_design(case, ts, zones)
        maps[method] = bm
        st = quarters["axis0_plus"]
        write_json(root / method / "backlash.json", {
            **provenance(case), "design": method, "kinematics": "precise",
            "step_deg": case.backlash.step_deg, "contact_tol_um": case.backlash.contact_tol_um,
            "engagement": {"rule": "tooth φ1 inside a precise-kinematics conjugate zone, one side of one major axis",
                           "zones_phi1_deg": zones},
            "stats": st, "symmetry": quarters,
            "all_pairs": {"min_um": float(bm.backlash_um.min()), "n_interference": int((bm.backlash_um < 0).sum()),
                          "n_upper_bound_only": int((~bm.exact).sum())},
            "cam_joins": join_events(case, ts, zones),
            "rejected_candidates": bm.rejected, "seconds": dt})
        kk, jj = np.meshgrid(bm.k, np.arange(len(bm.phi2_deg)), indexing="ij")
        write_csv(root / method / "backlash_map.csv", ["k", "phi2_deg", "phi1_deg", "cs_space", "backlash_um", "exact"],
                  [kk.ravel(), bm.phi2_deg[jj.ravel()], bm.phi1_deg.ravel(), bm.space.ravel(),
                   bm.backlash_um.ravel(), bm.exact.ravel().astype(int)])
        print(f"[backlash] {case.name}/{method} design: mean {st['mean_um']:.3f} max {st['max_um']:.3f} "
              f"min {st['min_um']:.3f} std {st['std_um']:.3f} µm, contact {st['n_contact']}/{st['n_pairs']}, "
              f"interference {st['n_interference']} ({dt:.2f} s)")
    plots(case, maps, zones, root)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
