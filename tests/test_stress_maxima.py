"""Stress maxima (fem/stress_maxima.py) against closed forms: Kirsch's hole and Hertz's contact.

Kirsch: a quarter of a plate with a circular hole (radius a) under remote tension σ0 along x, with
Kirsch's exact stresses applied as tractions on the outer edges (so the exact solution in the
finite domain is Kirsch's for the infinite plate, with no width correction) and symmetry on the
axes; scikit-fem P2 on a gmsh mesh refined towards the hole. σxx at the hole's top (0, a) is
3σ0 (Kt = 3); both recoveries must give it within 2 % (the issue's tolerance).
"""
import math

import numpy as np
import pytest

from fem import elasticity
from fem.material import Material
from fem.model import from_arrays
from fem.stress_maxima import (max_principal, outside_contact_patches, spr_vertex_stress,
                               von_mises)

A, L, S0 = 1.0, 5.0, 100.0       # hole radius (mm), quarter-plate side (mm), remote stress (MPa)


def kirsch(x, y, a=A, s0=S0):
    """Kirsch's stresses (σxx, σyy, τxy) around a hole of radius a, tension s0 along x (MPa)."""
    r2 = x * x + y * y
    th = np.arctan2(y, x)
    q, q2 = a * a / r2, (a * a / r2) ** 2
    c2, s2 = np.cos(2 * th), np.sin(2 * th)
    srr = 0.5 * s0 * (1 - q) + 0.5 * s0 * (1 - 4 * q + 3 * q2) * c2
    stt = 0.5 * s0 * (1 + q) - 0.5 * s0 * (1 + 3 * q2) * c2
    srt = -0.5 * s0 * (1 + 2 * q - 3 * q2) * s2
    c, s = np.cos(th), np.sin(th)
    sxx = srr * c * c + stt * s * s - 2 * srt * s * c
    syy = srr * s * s + stt * c * c + 2 * srt * s * c
    sxy = (srr - stt) * s * c + srt * (c * c - s * s)
    return np.stack([sxx, syy, sxy])


def _mesh(h_hole, h_far):
    import gmsh

    gmsh.initialize()
    try:
        gmsh.option.setNumber("General.Terminal", 0)
        gmsh.model.add("kirsch")
        occ = gmsh.model.occ
        rect = occ.addRectangle(0, 0, 0, L, L)
        disk = occ.addDisk(0, 0, 0, A, A)
        occ.cut([(2, rect)], [(2, disk)])
        occ.synchronize()
        curves = [c for _, c in gmsh.model.getEntities(1)]
        # the quarter arc's centre of mass lies at distance 2√2·a/π < a from the centre
        hole = [c for c in curves if np.hypot(*gmsh.model.occ.getCenterOfMass(1, c)[:2]) < A]
        assert len(hole) == 1
        f = gmsh.model.mesh.field
        d = f.add("Distance")
        f.setNumbers(d, "CurvesList", hole)
        th = f.add("Threshold")
        f.setNumber(th, "InField", d)
        f.setNumber(th, "SizeMin", h_hole)
        f.setNumber(th, "SizeMax", h_far)
        f.setNumber(th, "DistMin", 0.05 * A)
        f.setNumber(th, "DistMax", 2 * A)
        f.setAsBackgroundMesh(th)
        for opt in ("MeshSizeExtendFromBoundary", "MeshSizeFromPoints", "MeshSizeFromCurvature"):
            gmsh.option.setNumber(f"Mesh.{opt}", 0)
        gmsh.model.mesh.generate(2)
        tags, xyz, _ = gmsh.model.mesh.getNodes()
        p = np.zeros((2, int(tags.max()) + 1))
        p[:, tags.astype(int)] = xyz.reshape(-1, 3)[:, :2].T
        _, _, conn = gmsh.model.mesh.getElements(2)
        t = conn[0].reshape(-1, 3).T.astype(np.int64)
        lines = {}
        for c in curves:
            _, _, lc = gmsh.model.mesh.getElements(1, c)
            lines[c] = lc[0].reshape(-1, 2).T.astype(np.int64)
    finally:
        gmsh.finalize()
    used = np.unique(t)
    remap = -np.ones(p.shape[1], dtype=np.int64)
    remap[used] = np.arange(used.size)
    p, t = p[:, used], remap[t]
    a, c = p[:, t[1]] - p[:, t[0]], p[:, t[2]] - p[:, t[0]]
    neg = a[0] * c[1] - a[1] * c[0] < 0
    t[1, neg], t[2, neg] = t[2, neg].copy(), t[1, neg].copy()
    segs = {k: remap[v] for k, v in lines.items()}
    named = {}
    for k, sg in segs.items():
        mid = 0.5 * (p[:, sg[0]] + p[:, sg[1]])
        if np.allclose(mid[0], 0):
            named["x0"] = sg
        elif np.allclose(mid[1], 0):
            named["y0"] = sg
        elif np.allclose(mid[0], L):
            named["xL"] = sg
        elif np.allclose(mid[1], L):
            named["yL"] = sg
        else:
            named["hole"] = sg
    return from_arrays(p, t, np.zeros(t.shape[1], dtype=np.int64), ("plate",), named)


def _solve(model):
    from scipy.sparse.linalg import spsolve
    from skfem import FacetBasis, LinearForm, asm, condense

    mat = {"plate": Material(200e3, 0.3)}
    K = elasticity.stiffness(model, mat, 1.0)
    f = np.zeros(model.ndof)
    for name in ("xL", "yL"):
        fb = FacetBasis(model.mesh, model.basis.elem, facets=model.facets[name])

        @LinearForm
        def trac(v, w):
            s = kirsch(w.x[0], w.x[1])
            tx = s[0] * w.n[0] + s[2] * w.n[1]
            ty = s[2] * w.n[0] + s[1] * w.n[1]
            return tx * v[0] + ty * v[1]
        f += asm(trac, fb)
    fix = []
    for name, comp in (("x0", 0), ("y0", 1)):
        nodes = model.facet_nodes(name)
        fix.append(model.node_dofs(nodes)[comp])
    D = np.unique(np.concatenate(fix))
    u = np.zeros(model.ndof)
    Kc, fc, _, I = condense(K, f, D=D)
    u[I] = spsolve(Kc.tocsc(), fc)
    return elasticity.stress_at_quadrature(model, mat, u)


@pytest.fixture(scope="module")
def kirsch_fe():
    model = _mesh(A / 30, A / 3)
    return model, _solve(model)


def test_kirsch_stress_concentration_both_recoveries(kirsch_fe):
    model, sq = kirsch_fe
    # quadrature points: the largest σxx of any element, near the hole's top (a little inside)
    qp_max = float(sq[0].max())
    assert abs(qp_max / S0 - 3.0) / 3.0 < 0.02, qp_max / S0
    # SPR at the vertex on the hole's top
    sv = spr_vertex_stress(model, sq)
    pv = model.mesh.p[:, :model.mesh.nvertices]
    top = int(np.argmin(np.hypot(pv[0], pv[1] - A)))
    assert np.hypot(pv[0, top], pv[1, top] - A) < 1e-12
    kt_spr = sv[0, top] / S0
    assert abs(kt_spr - 3.0) / 3.0 < 0.02, kt_spr
    # and its max over the mesh is that vertex's value: no overshoot anywhere else
    assert np.nanmax(sv[0]) / S0 == pytest.approx(kt_spr, rel=0.005)
    assert np.nanmax(sv[0]) / S0 < 3.0 * 1.02


def test_spr_field_matches_kirsch_everywhere(kirsch_fe):
    """SPR vertex stresses against the closed form over the whole plate (relative to σ0)."""
    model, sq = kirsch_fe
    sv = spr_vertex_stress(model, sq)
    pv = model.mesh.p[:, :model.mesh.nvertices]
    err = np.abs(sv - kirsch(pv[0], pv[1])).max() / S0
    assert err < 0.005, err          # measured 0.25 % at h = a/30
    # quadrature-point stresses against the closed form at the points themselves
    x = np.asarray(model.basis.global_coordinates())
    eq = kirsch(x[0], x[1])
    assert np.abs(sq - eq).max() / S0 < 0.01   # measured 0.46 %


def test_spr_recovers_a_quadratic_field_exactly():
    """A complete quadratic stress sampled at the quadrature points is reproduced at every vertex
    (the patch fit's consistency), boundary vertices included."""
    from skfem import MeshTri1

    m = MeshTri1.init_tensor(np.linspace(0, 1, 7), np.linspace(0, 2, 9))
    model = from_arrays(m.p, m.t, np.zeros(m.t.shape[1], dtype=np.int64), ("b",), {}, curved=False)
    x = np.asarray(model.basis.global_coordinates())
    f = lambda x, y: np.stack([1 + 2 * x - y + 3 * x * y, x * x - 4 * y * y, 0.5 + x * y])  # noqa: E731
    sv = spr_vertex_stress(model, f(x[0], x[1]))
    pv = model.mesh.p[:, :model.mesh.nvertices]
    assert np.abs(sv - f(pv[0], pv[1])).max() < 1e-10


# ---------------------------------------------------------------------------- contact patches
def mcewen(x, z, b, p0):
    """Plane Hertz line-contact stresses below the surface (z ≥ 0 depth), (σx, σz, τxz) (MPa),
    Johnson, Contact Mechanics, eq. (4.49)."""
    A_ = b * b - x * x + z * z
    root = np.sqrt(A_ * A_ + 4 * x * x * z * z)
    m = np.sqrt(0.5 * (root + A_))
    n = np.sign(x) * np.sqrt(np.maximum(0.5 * (root - A_), 0.0))
    mn = m * m + n * n
    sx = -(p0 / b) * (m * (1 + (z * z + n * n) / mn) - 2 * z)
    sz = -(p0 / b) * m * (1 - (z * z + n * n) / mn)
    txz = (p0 / b) * n * (m * m - z * z) / mn
    return np.stack([sx, sz, txz])


def test_mcewen_field_is_hertz():
    """The field used below: surface pressure p0·√(1 − x²/b²), σz = −p0/√(1 + z²/b²) on the axis."""
    b, p0 = 0.004, 2000.0
    x = np.linspace(-0.9, 0.9, 7) * b
    assert np.allclose(mcewen(x, np.zeros_like(x), b, p0)[1], -p0 * np.sqrt(1 - (x / b) ** 2), rtol=1e-9)
    z = np.linspace(0, 5, 11) * b
    assert np.allclose(mcewen(np.zeros_like(z), z, b, p0)[1], -p0 / np.sqrt(1 + (z / b) ** 2), rtol=1e-9)


def test_exclusion_removes_the_hertz_peak_and_nothing_else():
    """A body with a Hertz contact (a 0.03 mm round on a rigid flat, 2 N/mm: b = 0.6 µm,
    p0 ≈ 2060 MPa) on its top edge and a smooth bending stress peaking at 300 MPa elsewhere: the
    rule leaves out exactly the elements within 10 b (+ their size) of the pressurised facets; the
    kept maximum is the bending peak; the Hertz stress left is ≤ 0.1·p0 (McEwen: ≈ p0·b/z far down)."""
    from fem.stress_maxima import EXCLUSION_FACTOR

    import gmsh

    from fem.hertz import line_contact

    P, R, E = 2.0, 0.03, 200e3            # N/mm, mm, MPa (a 0.03 mm round on a rigid flat)
    b, p0 = line_contact(P, R, E)
    W, H = 0.4, 0.2
    gmsh.initialize()
    try:
        gmsh.option.setNumber("General.Terminal", 0)
        gmsh.model.add("hz")
        occ = gmsh.model.occ
        occ.addRectangle(-W / 2, -H, 0, W, H)
        pt = occ.addPoint(0, 0, 0)
        occ.synchronize()
        f = gmsh.model.mesh.field
        d = f.add("Distance")
        f.setNumbers(d, "PointsList", [pt])
        th = f.add("Threshold")
        f.setNumber(th, "InField", d)
        f.setNumber(th, "SizeMin", b / 4)
        f.setNumber(th, "SizeMax", 0.02)
        f.setNumber(th, "DistMin", 2 * b)
        f.setNumber(th, "DistMax", 0.1)
        f.setAsBackgroundMesh(th)
        for opt in ("MeshSizeExtendFromBoundary", "MeshSizeFromPoints", "MeshSizeFromCurvature"):
            gmsh.option.setNumber(f"Mesh.{opt}", 0)
        gmsh.model.mesh.generate(2)
        tags, xyz, _ = gmsh.model.mesh.getNodes()
        p = np.zeros((2, int(tags.max()) + 1))
        p[:, tags.astype(int)] = xyz.reshape(-1, 3)[:, :2].T
        _, _, conn = gmsh.model.mesh.getElements(2)
        t = conn[0].reshape(-1, 3).T.astype(np.int64)
    finally:
        gmsh.finalize()
    c = p[:, t].mean(axis=1)
    size = np.max(np.hypot(p[0, t] - c[0], p[1, t] - c[1]), axis=0)
    # pressurised facets: the top edge inside |x| < b, at facet midpoints every b/8
    fx = np.arange(-b + b / 16, b, b / 8)
    facets = np.stack([fx, np.zeros_like(fx)])
    hertz = von_mises(mcewen(c[0], -c[1], b, p0))
    bend = 300.0 * np.exp(-((c[0] - 0.15) ** 2 + (c[1] + 0.15) ** 2) / 0.002)   # peak away from the contact
    total = np.maximum(hertz, bend)
    keep = outside_contact_patches(c, facets, np.full(fx.size, b), size)
    # exactly the elements within 3b + size of a facet are out (brute force over all pairs)
    d = np.hypot(c[0][:, None] - fx[None], c[1][:, None])
    assert np.array_equal(~keep, np.any(d < EXCLUSION_FACTOR * b + size[:, None], axis=1))
    assert total.max() == pytest.approx(hertz.max()) and hertz.max() > 0.8 * p0     # the peak is Hertz's
    assert not keep[np.argmax(total)]                                              # ... and it goes
    assert total[keep].max() == pytest.approx(bend.max())                          # the body peak stays
    assert keep[np.argmax(bend)]
    assert hertz[keep].max() <= 0.1 * p0
    area = 0.5 * np.abs((p[0, t[1]] - p[0, t[0]]) * (p[1, t[2]] - p[1, t[0]])
                        - (p[0, t[2]] - p[0, t[0]]) * (p[1, t[1]] - p[1, t[0]]))
    r_cut = EXCLUSION_FACTOR * b + b + 2 * size[~keep].max()      # the patch's half-width b included
    assert area[~keep].sum() <= 0.5 * math.pi * r_cut**2          # a local cut only: a half disc
    assert max_principal(mcewen(np.array([0.0]), np.array([0.0]), b, p0))[0] == pytest.approx(-p0)


def test_why_ten_half_widths():
    """McEwen's von Mises on the axis at depth z: 0.31·p0 at 3b (the rule the issue suggested would
    leave a third of the contact peak in the "body" maxima), 0.10·p0 at 10b."""
    b, p0 = 1.0, 1.0
    at = lambda z: float(von_mises(mcewen(np.array([0.0]), np.array([z]), b, p0))[0])  # noqa: E731
    assert at(3.0) == pytest.approx(0.312, abs=0.002)
    assert at(10.0) == pytest.approx(0.0995, abs=0.001)
