"""Shared checks of the gallery and scale tests: a design in memory, the fit's guarantee between samples.

Not a test module: ``tests/test_gallery.py`` and ``tests/test_scale.py`` import it.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from conjugate.profile.arcfit import continuity_margins
from conjugate.envelope.branches import project
from conjugate.profile.build import EDGE_SEGMENTS, build_profile, corner_trace, fit_input, near_flank
from conjugate.envelope.meshing import Meshing, to_s2
from conjugate.envelope.solver import solve


@dataclass(frozen=True)
class Design:
    """One design of a case, computed in memory as the conjugate and profile stages do."""

    method: str
    res: object        # conjugate.envelope.solver.ConjugateResult
    q: np.ndarray      # the fitted (flank) conjugate points
    edge: list         # the edge breaks' paths
    fit: object        # conjugate.profile.arcfit.FitResult
    ts: object         # conjugate.profile.toothspace.CSToothSpace


def design(case, method: str) -> Design:
    res = solve(case, method)
    q, edge = fit_input(res)
    fr, ts = build_profile(case, method, q, edge)
    return Design(method, res, q, edge, fr, ts)


def between_samples(res, n_sub: int = 3) -> tuple[np.ndarray, np.ndarray]:
    """Exact conjugate points between consecutive valid samples of every branch: ``n_sub`` points evenly
    between each pair (u, x interpolated, then moved onto f = 0 by ``conjugate.envelope.branches.project``), in
    S2 (mm); and whether each lies on an edge break (tip round, root fillet) rather than the flank."""
    mesh = Meshing(res.flank, res.kinematics, +1)
    names = res.flank.segment_names
    pts, edge = [], []
    for b in res.branches:
        ok = b.valid[:-1] & b.valid[1:]
        i = np.nonzero(ok)[0]
        if len(i) == 0:
            continue
        for j in range(1, n_sub + 1):
            t = j / (n_sub + 1)
            u = (1 - t) * b.u[i] + t * b.u[i + 1]
            x = (1 - t) * b.x[i] + t * b.x[i + 1]
            u, x, f = project(mesh, u, x)
            good = f < 1e-10
            seg = res.flank.segment(u[good])
            pts.append(to_s2(res.kinematics(x[good]), mesh.geometry(u[good])[0]))
            edge.append(np.isin(np.array([names[int(s)] for s in seg], dtype=object), EDGE_SEGMENTS))
    return np.concatenate(pts), np.concatenate(edge)


def guarantee_violations(case, d: Design) -> list[str]:
    """The clearance fit's guarantee, checked between the samples it was fitted to: every exact
    conjugate point of the flank between two samples clears the fitted chain (deviation ≥ 0) by no more
    than the largest sampled deviation plus the largest continuity margin; every edge-break point and
    the FS tip-corner path sampled 10× denser than the fit's keep-out points (near the flank) clear it.
    Returns what fails (empty: the guarantee holds)."""
    fit, fr = d.fit.fit, d.fit
    out = []
    pts, on_edge = between_samples(d.res)
    m = case.gear.m
    flank = pts[~on_edge]
    dev = fit.deviation(flank) * 1e3
    k_chain = 1.0 / min(fit.rho_c, fit.rho_v)
    bound = fr.max_um + float(continuity_margins(d.q, k_chain).max()) * 1e3
    tol = 1e-6    # µm: the clearance floor (1e-5 µm) less round-off of the deviation (1e-13 mm)
    if dev.min() < -tol:
        out.append(f"{d.method}: a flank point between samples cuts the CS by {-dev.min():.3g} µm")
    if dev.max() > bound + tol:
        out.append(f"{d.method}: a flank point between samples deviates {dev.max():.4g} µm > bound {bound:.4g} µm")
    near = near_flank(pts[on_edge], d.q, m)
    if len(near) and (fit.deviation(near) * 1e3).min() < -tol:
        out.append(f"{d.method}: an edge-break point between samples cuts the CS by "
                   f"{-(fit.deviation(near) * 1e3).min():.3g} µm")
    tr = near_flank(corner_trace(case, d.method, n=90001), d.q, m)
    if len(tr) and (fit.deviation(tr) * 1e3).min() < -tol:
        out.append(f"{d.method}: the tip-corner path cuts the CS by {-(fit.deviation(tr) * 1e3).min():.3g} µm")
    return out
