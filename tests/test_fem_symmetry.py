"""The half-turn reduction (fem.symmetry): solving on one half of a point-symmetric mesh gives the
full model's solution, with half the unknowns; the half-turn mesh (meshing.halfturn) is symmetric."""
import math

import numpy as np
import pytest

from conjugate.geometry.curves import Arc
from fem import elasticity, meshes
from fem.constraints import ConstraintBuilder, mean_motion_rows
from fem.contact import ContactPair
from fem.material import Material
from fem.model import from_arrays
from fem.rigid import CamContour
from fem.solver import Problem, Settings, Step
from fem.surface import Surface
from fem.symmetry import half_turn_pairs
from meshing.chain import Labelled
from meshing.halfturn import SymmetryError, half_chain, polar

R_M, A, T = 24.745, 24.745 + 0.3175, 0.55
E = 206000.0


def _assemble(m, half: bool):
    K = elasticity.stiffness(m, {"fs": Material(E, 0.3)}, 10.0)
    bore = Surface.from_model(m, "fs_in")
    cb = ConstraintBuilder(m.ndof)
    if half:
        sl, ms = half_turn_pairs(m.node_coords(), [np.arange(m.node_coords().shape[1])])
        cb.tie(m.node_dofs(sl), m.node_dofs(ms), -1.0)
        mean_motion_rows(cb, bore, "bore", translation=False)
    else:
        mean_motion_rows(cb, bore, "bore")
    dm = cb.build()
    pair = ContactPair("cam", bore, CamContour.grown(R_M, A, T / 2, 0.0), 10.0, m.ndof, eps=E / R_M)

    def grow(t):
        pair.master = CamContour.grown(R_M, A, T / 2, t)
        return np.zeros(dm.nq)

    pr = Problem(K, dm, [pair], Settings(max_penetration=0.05e-3))
    pr.run_step(Step("assembly", 2, apply=grow))
    return pr, pair, dm


def test_half_turn_ties_give_the_full_solution_on_a_ring_on_the_cam():
    """A ring (the FS rim) assembled on the two-lobe cam, once with the three mean-motion rows on
    the whole ring and once on one half (every node tied to its partner at −X, the bore's mean
    rotation row): the same displacement field to 1e-6 of its largest value (both are converged
    contact solutions, 1e-8 Newton tolerance and 0.05 µm penetration: the Uzawa passes of the two
    may stop at different multipliers within those bounds; measured 7e-11), the same contact
    force (measured 1e-9), half the unknowns, and the reduced field is exactly point-symmetric."""
    m = meshes.polar_ring(R_M - T / 2, R_M + T / 2, 3, 720)
    pr_f, pair_f, dm_f = _assemble(m, half=False)
    pr_h, pair_h, dm_h = _assemble(m, half=True)
    assert dm_h.nq == m.ndof // 2
    u_f, u_h = pr_f.u(), pr_h.u()
    assert np.abs(u_h - u_f).max() < 1e-6 * np.abs(u_f).max()
    F_f = np.sum(pair_f.w * pair_f.evaluate(u_f).p)
    F_h = np.sum(pair_h.w * pair_h.evaluate(u_h).p)
    assert F_f > 0 and abs(F_h / F_f - 1) < 1e-5
    X = m.node_coords()
    sl, ms = half_turn_pairs(X, [np.arange(X.shape[1])])
    d_s, d_m = m.node_dofs(sl), m.node_dofs(ms)
    assert np.array_equal(u_h[d_s], -u_h[d_m])


def test_half_turn_pairs_reject_an_unsymmetric_mesh():
    m = meshes.polar_ring(10.0, 12.0, 2, 40)
    X = m.node_coords().copy()
    assert half_turn_pairs(X, [np.arange(X.shape[1])]) is not None
    X[0, 5] += 1e-4   # one node moved by 0.1 µm: no partner within 1e-9 of the size
    assert half_turn_pairs(X, [np.arange(X.shape[1])]) is None


def test_cam_point_symmetry(case160):
    """The case's elliptic cam is point-symmetric; a circle 1 µm off the centre is not."""
    from conjugate.geometry.neutral import NeutralCurve

    assert case160.neutral.is_point_symmetric(case160.gear.t / 2)

    class OffCentre:
        def contour(self, phi, offset=0.0):
            return np.stack([25.0 * np.sin(phi) + 1e-3, 25.0 * np.cos(phi)], -1)

    assert not NeutralCurve.is_point_symmetric(OffCentre(), 0.0)


def _arc_ring(z: int, r: float):
    """A ring chain of z identical pitches, each one arc about the origin (increasing polar angle)."""
    out = []
    for k in range(z):
        a0, a1 = 2 * math.pi * k / z, 2 * math.pi * (k + 1) / z
        out.append(Labelled(Arc((0.0, 0.0), r, math.pi / 2 - a0, math.pi / 2 - a1), "g", "root", k))
    return out


def test_half_chain_splits_the_cut_arc_and_spans_half_the_ring():
    """Half of a 10-pitch ring cut inside a pitch: the end pieces are the split arc's parts, the
    length is half the circumference, the ends at the cut angles (and antipodal)."""
    z, r = 10, 5.0
    ring = _arc_ring(z, r)
    a = 2 * math.pi * 2.3 / z
    h = half_chain(ring, a, z)
    assert len(h) == z // 2 + 1
    assert abs(sum(lp.piece.length for lp in h) - math.pi * r) < 1e-12
    p0, p1 = np.array(h[0].piece.p0), np.array(h[-1].piece.p1)
    assert abs(polar(p0) - a) < 1e-12 and np.abs(p0 + p1).max() < 1e-12
    # a cut at a vertex keeps whole pitches
    h = half_chain(ring, 2 * math.pi * 2 / z, z)
    assert len(h) == z // 2 and h[0].tooth == 2
    with pytest.raises(SymmetryError):
        half_chain(_arc_ring(9, r), a, 9)


def test_symmetry_key_falls_back_to_the_full_ring_for_odd_tooth_counts():
    import tomllib
    from pathlib import Path

    from casefile import CaseError, load_case_dict
    from meshing.halfturn import use_half

    raw = tomllib.loads((Path(__file__).resolve().parent.parent / "cases" / "dca160.toml").read_text())
    assert use_half(load_case_dict(raw))            # 'auto', zf = 160, zc = 162, elliptic cam
    raw["gear"].update(zf=161, zc=163)
    assert not use_half(load_case_dict(raw))        # 'auto' with odd counts: the whole ring
    raw.setdefault("advanced", {})["mesh"] = {"symmetry": "half"}
    with pytest.raises(CaseError, match="mesh.symmetry"):
        load_case_dict(raw)


def test_half_flank_pair_with_its_turned_image_equals_the_whole_pair():
    """Two structured rings with 2 µm of radial interference, a deformable-master contact pair on
    eight separate arcs of the slave circle against one on the half of them (``ContactPair.mirror``: the other half's forces
    and tangent are the turned ones), at a point-symmetric displacement: the same contact force
    vector and tangent (1e-10 relative: the structured mesh is point-symmetric only to sin/cos
    round-off, which leaves the whole pair's own state symmetric to 1e-12, measured 1.1e-12) and
    the same potential pattern; the half evaluates half the points."""
    n_t = 96
    r_in = np.linspace(10.0, 12.002, 3)
    r_out = np.linspace(12.0, 14.0, 3)
    t = 2 * np.pi * (np.arange(n_t) + 0.5) / n_t
    pts, tris, body, lines = [], [], [], {}
    off = 0
    for b, (r, name) in enumerate(((r_in, "inner"), (r_out, "outer"))):
        R, TH = np.meshgrid(r, t, indexing="ij")
        pts.append(np.stack([R.ravel() * np.sin(TH.ravel()), R.ravel() * np.cos(TH.ravel())]))
        idx = lambda i, k: off + i * n_t + k % n_t   # noqa: E731
        for i in range(r.size - 1):
            for k in range(n_t):
                a, bb, c, d = idx(i, k), idx(i, k + 1), idx(i + 1, k + 1), idx(i + 1, k)
                tris += [(a, bb, c), (a, c, d)]
                body += [b, b]
        lines[f"{name}_in"] = np.array([[idx(0, k), idx(0, k + 1)] for k in range(n_t)]).T
        lines[f"{name}_out"] = np.array([[idx(r.size - 1, k), idx(r.size - 1, k + 1)] for k in range(n_t)]).T
        off += r.size * n_t
    m = from_arrays(np.hstack(pts), np.array(tris).T, np.array(body), ("inner", "outer"), lines)
    X = m.node_coords()
    sl_n, ms_n = half_turn_pairs(X, [np.arange(X.shape[1])])
    mirror = np.arange(m.ndof)
    di, dj = m.node_dofs(sl_n), m.node_dofs(ms_n)
    mirror[di.ravel()], mirror[dj.ravel()] = dj.ravel(), di.ravel()
    slave, master = Surface.from_model(m, "inner_out"), Surface.from_model(m, "outer_in")
    ang = np.arctan2(slave.X[0, 2], slave.X[1, 2])
    # eight "teeth" of slave facets (±14° about 22.5° + k·45°): no slave node on the halves' border,
    # as on the gear, whose flank curves end at every tooth
    slave = slave.subset(np.abs(np.mod(ang, np.pi / 4) - np.pi / 8) < np.radians(14))
    keep = np.cos(np.arctan2(slave.X[0, 2], slave.X[1, 2])) > 0     # the half with y > 0
    whole = ContactPair("w", slave, master, 10.0, m.ndof, eps=1e5, search_radius=0.05)
    half = ContactPair("h", slave.subset(keep), master, 10.0, m.ndof, eps=1e5, search_radius=0.05, mirror=mirror)
    rng = np.random.default_rng(2)
    u = np.zeros(m.ndof)
    u[di.ravel()] = 1e-4 * rng.standard_normal(di.size)
    u[dj.ravel()] = -u[di.ravel()]                                   # point-symmetric
    f_w, K_w = whole.forces_and_tangent(whole.evaluate(u))
    st_h = half.evaluate(u)
    f_h, K_h = half.forces_and_tangent(st_h)
    assert st_h.p.size * 2 == whole.evaluate(u).p.size and np.abs(f_w).max() > 0
    assert np.abs(f_h - f_w).max() <= 1e-10 * np.abs(f_w).max()
    assert abs(K_h - K_w).max() <= 1e-10 * abs(K_w).max()
    P_w, P_h = whole.potential_pattern(whole.evaluate(u)), half.potential_pattern(st_h)
    assert (P_w != 0).nnz == (P_h != 0).nnz and ((P_w != 0) != (P_h != 0)).nnz == 0
