"""Stress maxima that do not overshoot, body stresses apart from contact patches, safety factors.

Why (``docs/stresses.md``): the global L2 projection of the element-wise discontinuous stress onto
continuous P2 (:func:`fem.recovery.nodal_stress`) is fine for pictures but overshoots at a
maximum: at a contact a few µm wide or in a fillet three elements long the projected nodal value
oscillates above the element values. The maxima here come from two recoveries that do not:

- **quadrature points** (``"qp"``): the stress of the displacement field itself, at the Gauss
  points of every element (:func:`fem.elasticity.stress_at_quadrature`); no smoothing at all, a
  little inside the element (the surface value of a steep gradient is approached from below);
- **SPR** (``"spr"``, Zienkiewicz–Zhu superconvergent patch recovery): at every vertex, a complete
  quadratic fitted by least squares to the quadrature-point stresses of the elements around it
  (its patch, widened to the neighbours' elements where fewer than three elements touch a
  boundary vertex), evaluated at the vertex; per body, so that bodies do not mix.

``tests/test_stress_maxima.py`` checks both against Kirsch's hole (Kt = 3) to 2 %.

Contact patches: the body stress of a part is its maximum outside every contact patch, with the
rule :func:`outside_contact_patches`: an element is left out if its centroid lies within
``factor`` (10) contact half-widths of a pressurised contact facet, the element's own size added
(so that the element holding the peak goes even when the patch is narrower than the element).
Why 10: the plane Hertz field (McEwen) decays only like p0·b/z; its von Mises is still 0.31·p0 at
3 half-widths (a third of a 3000 MPa tip contact would pass for body stress) and 0.10·p0 at 10.
10 half-widths of a µm contact are a few tens of µm: far from the root fillet and the rim. The
test checks that the rule removes a Hertz peak and keeps everything else.

Frames and units: global frame (mm), stresses MPa, forces N.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy import sparse

EXCLUSION_FACTOR = 10.0     # contact half-widths around a pressurised facet left out of body stresses
RECOVERY = "spr"            # the recovery whose maxima are reported ("qp" is reported alongside)


# ---------------------------------------------------------------------------- recoveries
def quadrature_points(model) -> np.ndarray:
    """(2, nelements, nqp) global coordinates of the basis' quadrature points (mm)."""
    return np.asarray(model.basis.global_coordinates())


def spr_vertex_stress(model, sq: np.ndarray, elements: np.ndarray | None = None, chunk: int = 4096) -> np.ndarray:
    """Superconvergent patch recovery of the stress at the mesh vertices.

    Parameters
    ----------
    model : the P2 model (:class:`fem.model.Model`)
    sq : (k, nelements, nqp) stress components at the quadrature points (MPa)
    elements : the elements to recover from (one body; default all)
    chunk : vertices per vectorised batch

    Returns
    -------
    (k, nvertices) recovered values; NaN at vertices outside ``elements``.

    Per vertex v the patch is the elements of ``elements`` touching v (if fewer than three touch it,
    the elements touching any vertex of those); the fit is the complete quadratic in
    (x − x_v)/h_v, h_v the patch's largest distance from x_v, least squares over the patch's
    quadrature points, and the value at v is its constant term.
    """
    mesh = model.mesh
    t = mesh.t
    ne, nv = t.shape[1], mesh.nvertices
    el = np.arange(ne) if elements is None else np.asarray(elements)
    k = sq.shape[0]
    X = quadrature_points(model)                     # (2, ne, nq)
    nq = X.shape[2]
    B = sparse.csr_matrix((np.ones(3 * el.size), (t[:, el].ravel(), np.tile(np.arange(el.size), 3))),
                          shape=(nv, el.size))       # vertex × (subset) element incidence
    count = np.diff(B.indptr)
    out = np.full((k, nv), np.nan)
    verts = np.flatnonzero(count > 0)
    small = verts[count[verts] < 3]
    pad = _padded(B)                                 # (nv, max valence) element ids, −1 pad
    if small.size:                                   # widen: elements sharing a vertex with the patch
        B2 = (B[small] @ B.T @ B).tocsr()
        p2 = _padded(B2)
        if p2.shape[1] > pad.shape[1]:
            pad = np.hstack([pad, np.full((nv, p2.shape[1] - pad.shape[1]), -1, dtype=np.int64)])
        pad[small] = -1
        pad[small, :p2.shape[1]] = p2
    pts, vals = X[:, el], sq[:, el]                  # (2, nsub, nq), (k, nsub, nq)
    P = mesh.p
    for s in range(0, verts.size, chunk):
        vv = verts[s:s + chunk]
        ok = pad[vv] >= 0
        e = np.where(ok, pad[vv], 0)
        xq = pts[:, e] - P[:, vv][:, :, None, None]              # (2, nb, kmax, nq)
        m = np.repeat(ok[:, :, None], nq, axis=2)                 # (nb, kmax, nq)
        h = np.max(np.where(m, np.hypot(xq[0], xq[1]), 0.0), axis=(1, 2))
        xi, eta = xq[0] / h[:, None, None], xq[1] / h[:, None, None]
        Pm = np.stack([np.ones_like(xi), xi, eta, xi * xi, xi * eta, eta * eta], -1) * m[..., None]
        Pm = Pm.reshape(vv.size, -1, 6)
        A = np.einsum("bpi,bpj->bij", Pm, Pm)
        rhs = np.einsum("bpi,kbp->bik", Pm, (vals[:, e] * m[None]).reshape(k, vv.size, -1))
        coef = np.linalg.solve(A, rhs)                            # (nb, 6, k)
        out[:, vv] = coef[:, 0, :].T
    return out


def _padded(B: sparse.csr_matrix) -> np.ndarray:
    """Column indices of each row of a CSR matrix, padded with −1 to the longest row."""
    n = np.diff(B.indptr)
    rows = np.repeat(np.arange(B.shape[0]), n)
    pos = np.arange(B.indices.size) - B.indptr[rows]
    out = np.full((B.shape[0], max(int(n.max(initial=0)), 1)), -1, dtype=np.int64)
    out[rows, pos] = B.indices
    return out


def von_mises(s: np.ndarray) -> np.ndarray:
    """Plane-stress von Mises √(σx² − σxσy + σy² + 3τ²) (MPa); s = (σxx, σyy, τxy, ...)."""
    return np.sqrt(s[0] ** 2 - s[0] * s[1] + s[1] ** 2 + 3 * s[2] ** 2)


def max_principal(s: np.ndarray) -> np.ndarray:
    """In-plane σ1 (MPa)."""
    return 0.5 * (s[0] + s[1]) + np.sqrt(0.25 * (s[0] - s[1]) ** 2 + s[2] ** 2)


# ---------------------------------------------------------------------------- contact patches
def outside_contact_patches(centroids: np.ndarray, facet_xy: np.ndarray, half_widths: np.ndarray,
                            element_size: np.ndarray | float = 0.0,
                            factor: float = EXCLUSION_FACTOR) -> np.ndarray:
    """Which elements lie outside every contact patch.

    Parameters
    ----------
    centroids : (2, n) element centroids (mm)
    facet_xy : (2, m) midpoints of the pressurised contact facets (mm)
    half_widths : (m,) contact half-width of each facet's patch (mm), e.g. its pair's Hertz b or the
        measured half extent of the pressurised facets
    element_size : (n,) or scalar: the element's largest centroid-to-vertex distance (mm)
    factor : exclusion radius in half-widths

    Returns
    -------
    (n,) bool: True where ``|centroid − facet| ≥ factor·b + element_size`` for every facet.
    """
    from scipy.spatial import cKDTree

    c = np.asarray(centroids, float)
    f = np.asarray(facet_xy, float)
    keep = np.ones(c.shape[1], bool)
    if f.size == 0:
        return keep
    b = np.asarray(half_widths, float)
    hs = np.broadcast_to(np.asarray(element_size, float), (c.shape[1],))
    tree = cKDTree(c.T)
    for r in np.unique(factor * b):                 # one ball query per distinct radius
        sel = factor * b == r
        rr = r + float(hs.max())
        for fi, idx in zip(np.flatnonzero(sel), tree.query_ball_point(f[:, sel].T, rr)):
            if idx:
                idx = np.asarray(idx)
                d = np.hypot(c[0, idx] - f[0, fi], c[1, idx] - f[1, fi])
                keep[idx[d < r + hs[idx]]] = False
    return keep


def element_geometry(model) -> tuple[np.ndarray, np.ndarray]:
    """(centroids (2, ne), largest centroid-to-vertex distance (ne,)) of the mesh's elements (mm)."""
    p, t = model.mesh.p, model.mesh.t
    c = p[:, t].mean(axis=1)
    r = np.max(np.hypot(p[0, t] - c[0], p[1, t] - c[1]), axis=0)
    return c, r


# ---------------------------------------------------------------------------- body stresses
@dataclass(frozen=True)
class Regions:
    """Element sets of the FS body (indices into the mesh's elements)."""

    rim: np.ndarray          # below the root circle
    fillet: np.ndarray       # within ``fillet_band`` of a root-fillet facet
    fs: np.ndarray           # every FS element


def fs_regions(model, r_root: float, fillet_band: float) -> Regions:
    """The FS rim (centroid radius below the root circle ``r_root``, mm) and the root-fillet zones
    (centroid within ``fillet_band`` mm of a root-fillet facet midpoint)."""
    from scipy.spatial import cKDTree

    fs = model.body_elements("fs")
    c, _ = element_geometry(model)
    rim = fs[np.hypot(*c[:, fs]) < r_root]
    ff = model.facets["fs_root_fillets"]
    mid = model.mesh.doflocs[:, model.mesh.nvertices + ff]
    d, _ = cKDTree(mid.T).query(c[:, fs].T)
    return Regions(rim=rim, fillet=fs[d <= fillet_band], fs=fs)


def _peak(values: np.ndarray, where: np.ndarray, xy: np.ndarray) -> dict:
    if where.size == 0 or not np.any(np.isfinite(values[where])):
        return {"MPa": None}
    i = where[np.nanargmax(values[where])]
    return {"MPa": float(values[i]), "x_mm": float(xy[0, i]), "y_mm": float(xy[1, i]),
            "angle_deg": float(np.degrees(np.arctan2(xy[0, i], xy[1, i])))}


def body_stresses(model, sq: np.ndarray, regions: Regions, keep_el: np.ndarray, zf: int,
                  loaded_teeth, yield_mpa: float) -> dict:
    """Body stresses of the FS outside the contact patches, by both recoveries, with safety factors.

    Parameters
    ----------
    sq : (3, ne, nq) quadrature-point stresses (MPa)
    regions : :func:`fs_regions`
    keep_el : (ne,) bool, :func:`outside_contact_patches`
    zf : FS teeth (the tooth of an element is the nearest tooth axis to its centroid)
    loaded_teeth : teeth whose root σ1 is reported
    yield_mpa : ``fea.yield_fs``; safety factor = yield / max von Mises
    """
    c, _ = element_geometry(model)
    vm_q, s1_q = von_mises(sq).max(axis=1), max_principal(sq).max(axis=1)       # (ne,) element maxima
    sv = spr_vertex_stress(model, sq, regions.fs)
    vm_v, s1_v = von_mises(sv), max_principal(sv)
    t = model.mesh.t
    # an element's SPR value: the largest of its vertices' recovered values
    vm_s, s1_s = np.full(t.shape[1], np.nan), np.full(t.shape[1], np.nan)
    fs = regions.fs
    vm_s[fs], s1_s[fs] = np.max(vm_v[t[:, fs]], axis=0), np.max(s1_v[t[:, fs]], axis=0)
    ang = np.arctan2(c[0], c[1])
    tooth = np.mod(np.rint(ang * zf / (2 * math.pi)).astype(np.int64), zf)
    out = {"recovery": {"reported": RECOVERY, "spr": "superconvergent patch recovery (quadratic per vertex patch)",
                        "qp": "quadrature-point values (max over each element's Gauss points)"},
           "exclusion": {"rule": f"elements whose centroid lies within {EXCLUSION_FACTOR:g} contact half-widths "
                                 "(+ the element's size) of a pressurised contact facet are left out",
                         "factor": EXCLUSION_FACTOR, "elements_excluded": int(np.sum(~keep_el[regions.fs]))}}
    for name, vm, s1 in (("spr", vm_s, s1_s), ("qp", vm_q, s1_q)):
        r = {}
        for part, el in (("rim", regions.rim), ("root_fillet", regions.fillet), ("fs", regions.fs)):
            k = el[keep_el[el]]
            r[part] = {"von_mises": _peak(vm, k, c), "max_principal": _peak(s1, k, c)}
        per = {}
        fk = regions.fillet[keep_el[regions.fillet]]
        for tk in loaded_teeth:
            sel = fk[tooth[fk] == int(tk)]
            per[str(int(tk))] = float(np.nanmax(s1[sel])) if sel.size else None
        r["root_fillet_max_principal_per_loaded_tooth_MPa"] = per
        vmax = r["fs"]["von_mises"]["MPa"]
        r["safety_factor_yield"] = (yield_mpa / vmax) if vmax else None
        out[name] = r
    out["yield_fs_MPa"] = yield_mpa
    return out


def contact_pairs(facet_xy: np.ndarray, facet_len: np.ndarray, p_max: np.ndarray, facet_force: np.ndarray,
                  tooth: np.ndarray, face_width: float, e_star: float, radii) -> dict:
    """Contact quantities per pair with the Hertz check.

    Parameters
    ----------
    facet_xy : (2, nf) slave facet midpoints (mm); facet_len : (nf,) lengths (mm)
    p_max : (nf,) peak pressure on each facet (MPa); facet_force : (nf,) normal force (N)
    tooth : (nf,) FS tooth of each facet
    face_width : mm; e_star : plane-stress contact modulus (MPa)
    radii : callable (tooth, xy) → effective radius R (mm) at the pair's contact centroid
        (1/R = 1/R_fs + 1/R_cs, a concave radius negative; inf for two flat flanks)

    Returns
    -------
    {"pairs": {tooth: {force_N, peak_pressure_MPa, half_width_um (half the extent of the
    pressurised facets), contact_facets, radius_mm, hertz_p0_MPa, hertz_half_width_um}}}
    """
    from .hertz import line_contact

    pairs = {}
    on = p_max > 0
    for tk in np.unique(tooth[on]):
        m = on & (tooth == tk)
        F = float(facet_force[m].sum())
        xy = facet_xy[:, m]
        w = facet_force[m] / F if F > 0 else np.full(m.sum(), 1.0 / m.sum())
        cen = xy @ w
        half = 0.5 * float(facet_len[m].sum())
        R = float(radii(int(tk), cen))
        if math.isfinite(R) and R > 0:
            b, p0 = line_contact(F / face_width, R, e_star)
        else:
            b, p0 = float("nan"), float("nan")
        pairs[str(int(tk))] = {"force_N": F, "peak_pressure_MPa": float(p_max[m].max()),
                               "half_width_um": 1e3 * half, "contact_facets": int(m.sum()),
                               "centroid_mm": cen.tolist(), "radius_mm": R,
                               "hertz_p0_MPa": p0, "hertz_half_width_um": 1e3 * b}
    return {"pairs": pairs}


# ---------------------------------------------------------------------------- the FEA summary
def _fs_radius(flank, zf: int, r_m: float, tooth: int, xy: np.ndarray):
    """(R_fs mm, point on the flank and its inward normal in the global frame) of the FS flank at the
    reference point ``xy`` of tooth ``tooth``: the flank segment's radius (convex +, concave −,
    line inf), found by the nearest of 4001 flank samples (either flank)."""
    th = 2 * math.pi * tooth / zf
    c, s = math.cos(th), math.sin(th)
    # global → S1 of the tooth: rotate by +θ (the tooth axis back onto +Y), shift by r_m
    q = np.array([c * xy[0] - s * xy[1], s * xy[0] + c * xy[1]]) - np.array([0.0, r_m])
    side = 1.0 if q[0] >= 0 else -1.0
    u = np.linspace(0.0, flank.length, 4001)
    r1, n1, _, k = flank.frame(u)
    i = int(np.argmin(np.hypot(r1[:, 0] - side * q[0], r1[:, 1] - q[1])))
    R = 1.0 / k[i] if k[i] != 0 else math.inf
    n_in = -np.array([side * n1[i, 0], n1[i, 1]])
    n_in = np.array([c * n_in[0] + s * n_in[1], -s * n_in[0] + c * n_in[1]])   # back to global
    return R, n_in


def _cs_radius(master_X: np.ndarray, xy: np.ndarray, n_in: np.ndarray) -> float:
    """Signed radius (mm) of the CS surface nearest ``xy``: the circle through the nearest master
    facet's three P2 nodes (gmsh puts the midside node on the curve); negative when its centre
    lies on the FS side (a concave CS flank around a convex FS one); inf when straight."""
    mid = master_X[:, 2]
    j = int(np.argmin(np.hypot(mid[0] - xy[0], mid[1] - xy[1])))
    a, b, m = master_X[:, 0, j], master_X[:, 1, j], master_X[:, 2, j]
    d = 2 * ((a[0] - m[0]) * (b[1] - m[1]) - (a[1] - m[1]) * (b[0] - m[0]))
    if abs(d) < 1e-18:
        return math.inf
    aa, bb = a - m, b - m
    ux = ((aa @ aa) * bb[1] - (bb @ bb) * aa[1]) / d
    uy = ((bb @ bb) * aa[0] - (aa @ aa) * bb[0]) / d
    centre = m + np.array([ux, uy])
    R = float(math.hypot(ux, uy))
    if R > 1e3:
        return math.inf
    return -R if (centre - xy) @ n_in > 0 else R


def fea_summary(case, model, materials: dict, u: np.ndarray, facet_xy: np.ndarray, facet_len: np.ndarray,
                p: np.ndarray, facet_force: np.ndarray, tooth: np.ndarray, master_X: np.ndarray,
                loaded_teeth, stress_q: np.ndarray | None = None) -> dict:
    """``body_stresses`` and ``contact_pairs`` for fea/summary.json (see the module docstring).

    Parameters
    ----------
    case : the case (fea.yield_fs, fea.face_width, fea.E_fs / E_cs / cs_model, dca, gear)
    model, materials, u : the FE model, its materials and the displacement
    facet_xy : (2, nf) FS contact (slave) facet midpoints, reference frame (mm)
    facet_len : (nf,) their lengths (mm); p : (nf, nq) contact pressure at their points (MPa)
    facet_force : (nf,) normal force on each facet (N); tooth : (nf,) FS tooth of each facet
    master_X : (2, 3, nm) CS (master) facet nodes (v0, v1, mid), reference frame (mm)
    loaded_teeth : the teeth whose root σ1 is reported
    stress_q : (3, ne, nq) stresses at the quadrature points if computed already (the nonlinear
        model's Cauchy stresses); default: the linear stresses of u
    """
    from conjugate.geometry.dca import DCAFlank

    from .elasticity import stress_at_quadrature
    from .hertz import e_star_plane_stress

    f, zf = case.fea, case.gear.zf
    e_star = e_star_plane_stress(f.E_fs, f.E_cs if f.cs_model == "elastic" else math.inf)
    flank = DCAFlank.from_case(case)

    def radius(tk, xy):
        r_fs, n_in = _fs_radius(flank, zf, case.r_m, tk, xy)
        r_cs = _cs_radius(master_X, xy, n_in)
        inv = (1.0 / r_fs if math.isfinite(r_fs) else 0.0) + (1.0 / r_cs if math.isfinite(r_cs) else 0.0)
        return 1.0 / inv if inv > 0 else math.inf

    pmax = p.max(axis=1)
    cp = contact_pairs(facet_xy, facet_len, pmax, facet_force, tooth, f.face_width, e_star, radius)
    # each pressurised facet's half-width: its pair's Hertz b or half the pressurised extent, the larger
    on = pmax > 0
    hw = np.array([max(np.nan_to_num(cp["pairs"][str(int(t))]["hertz_half_width_um"]),
                       cp["pairs"][str(int(t))]["half_width_um"]) * 1e-3 for t in tooth[on]])
    cen, size = element_geometry(model)
    keep = outside_contact_patches(cen, facet_xy[:, on], hw, size)
    sq = stress_at_quadrature(model, materials, u) if stress_q is None else stress_q
    fl = DCAFlank.from_case(case)
    regions = fs_regions(model, case.r_m + fl.y_root, fillet_band=2 * case.dca.root_fillet)
    bs = body_stresses(model, sq, regions, keep, zf, loaded_teeth, f.yield_fs)
    return {"body_stresses": bs, "contact_pairs": cp}
