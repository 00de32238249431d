"""The gmsh meshes: areas, nodes on the exact curves, scikit-fem loading, tags, quality, determinism.

The CS is the test fixture of ``tests/cs_fixture.py`` (not the conjugate profile), so these
tests do not depend on the profile stage; ``test_real_profiles`` checks the real designs when
``results/<case>/<method>/mesh/quality.json`` exist (written by ``make mesh``).
"""
from __future__ import annotations

import hashlib
import json
import math
from pathlib import Path

import numpy as np
import pytest

from casefile import load_case
from meshing import load
from meshing.build import cam_points, engaged_predicate, mesh_design, prepare
from meshing.fs_geometry import fs_tooth
from meshing.model import PHYSICAL_CURVES, PHYSICAL_SURFACES, build_and_mesh
from meshing.quality import boundary_nodes, node_distance_to_ring
from meshing.sizes import sizes_for

from cs_fixture import fixture_tooth_space

ROOT = Path(__file__).resolve().parent.parent
CASE = ROOT / "cases" / "dca160.toml"


@pytest.fixture(scope="module")
def case():
    return load_case(CASE)


@pytest.fixture(scope="module")
def default_mesh(case, tmp_path_factory):
    out = tmp_path_factory.mktemp("mesh_default")
    summary = mesh_design(case, fixture_tooth_space(case), out, "fixture", "default", pictures=True)
    mesh, info = load(out / "model.msh")
    return out, summary, mesh, info


def test_areas_match_exact_curves(default_mesh):
    """Meshed (linear-triangle) area of each body vs the exact area from the curves: ≤ 1e-4 relative.

    The exact areas (Green's theorem on the exact pieces; Steiner for the cam) are checked
    against dense polygons in test_meshing_geometry.py."""
    _, s, mesh, _ = default_mesh
    for body in ("fs", "cs", "cam"):
        b = s["bodies"][body]
        assert abs(b["area_rel_error"]) <= 1e-4, (body, b["area_rel_error"])
        # recomputed here from the loaded mesh, not taken from the summary
        x = mesh.p[:, mesh.t[:, mesh.subdomains[body]]]
        a = 0.5 * np.abs((x[0, 1] - x[0, 0]) * (x[1, 2] - x[1, 0]) - (x[0, 2] - x[0, 0]) * (x[1, 1] - x[1, 0]))
        assert abs(a.sum() - b["area_mm2"]) < 1e-9 * b["area_mm2"]


def test_boundary_nodes_on_exact_curves(case, default_mesh):
    """Every node of the flank/fillet/tip/root groups within 1e-9 mm of the exact pieces."""
    from meshing.cs_geometry import CSRing

    _, _, mesh, _ = default_mesh
    fs = fs_tooth(case)
    cs = CSRing.from_tooth_space(fixture_tooth_space(case), case)
    fs_pitch = [p for p, _, _ in fs.pitch()]
    for grp in ("fs_flanks", "fs_root_fillets", "fs_tips", "fs_roots"):
        n = boundary_nodes(mesh, grp)
        assert node_distance_to_ring(mesh.p[:, n].T, fs_pitch, case.gear.zf).max() <= 1e-9, grp
    for grp in ("cs_flanks", "cs_fillets", "cs_tips", "cs_bottoms"):
        n = boundary_nodes(mesh, grp)
        assert node_distance_to_ring(mesh.p[:, n].T, cs.pieces, case.gear.zc).max() <= 1e-9, grp
    r = np.hypot(*mesh.p[:, boundary_nodes(mesh, "fs_bore")])
    assert np.abs(r - fs.r_bore).max() <= 1e-9


def test_skfem_loading_all_tags(default_mesh):
    """MeshTri1 with every physical group non-empty; subdomains partition the elements; the
    tagged facets are boundary facets; P2 bases work on them."""
    from skfem import Basis, ElementTriP2, ElementVector, FacetBasis, MeshTri1, Functional

    _, _, mesh, info = default_mesh
    assert isinstance(mesh, MeshTri1)
    for name in PHYSICAL_SURFACES:
        assert len(mesh.subdomains[name]) > 0, name
    allsd = np.sort(np.concatenate([mesh.subdomains[n] for n in PHYSICAL_SURFACES]))
    assert np.array_equal(allsd, np.arange(mesh.t.shape[1]))
    bf = set(mesh.boundary_facets().tolist())
    for name in PHYSICAL_CURVES:
        f = mesh.boundaries[name]
        assert len(f) > 0, name
        assert set(f.tolist()) <= bf, name
    # no facet in two groups
    tot = sum(len(mesh.boundaries[n]) for n in PHYSICAL_CURVES)
    assert len(np.unique(np.concatenate([mesh.boundaries[n] for n in PHYSICAL_CURVES]))) == tot
    e = ElementVector(ElementTriP2())
    Basis(mesh, e, elements=mesh.subdomains["fs"])
    fb = FacetBasis(mesh, e, facets=mesh.boundaries["fs_bore"])
    length = Functional(lambda w: 1.0 + 0.0 * w.x[0]).assemble(fb)

    r_b = fs_tooth(load_case(CASE)).r_bore
    assert abs(length - 2 * math.pi * r_b) / (2 * math.pi * r_b) < 1e-5


def independent_quality(mesh, body: str) -> tuple[float, float]:
    """(min angle in degrees, max aspect R/(2r)) of a body's triangles, computed here from the loaded
    mesh by another route than meshing.quality (angles from atan2(|cross|, dot) at each vertex instead
    of the law of cosines; R = abc/4A and r = 2A/(a + b + c) instead of the closed product form)."""
    x = mesh.p[:, mesh.t[:, mesh.subdomains[body]]]                 # (2, 3, M)
    amin = np.full(x.shape[2], 180.0)
    for i in range(3):
        a, b = x[:, (i + 1) % 3] - x[:, i], x[:, (i + 2) % 3] - x[:, i]
        amin = np.minimum(amin, np.degrees(np.arctan2(np.abs(a[0] * b[1] - a[1] * b[0]), (a * b).sum(0))))
    L = np.array([np.hypot(*(x[:, (i + 1) % 3] - x[:, i])) for i in range(3)])
    e1, e2 = x[:, 1] - x[:, 0], x[:, 2] - x[:, 0]
    A = 0.5 * np.abs(e1[0] * e2[1] - e1[1] * e2[0])
    R, r = L.prod(0) / (4 * A), 2 * A / L.sum(0)
    return float(amin.min()), float((R / (2 * r)).max())


def rim_counts(mesh, case, n_lines: int = 48, n_pts: int = 3000) -> np.ndarray:
    """FS triangles crossed by radial lines from the bore to the root circle, found by scikit-fem's
    element finder on dense points of each line (not meshing.quality.rim_elements' own walk; 3000
    points on the 0.55 mm rim: 0.2 µm apart, below any rim element's size)."""
    fs = fs_tooth(case)
    r = np.linspace(fs.r_bore, fs.r_root, n_pts)[1:-1]
    fs_mesh = mesh.restrict(mesh.subdomains["fs"])            # the cam's polygon overlaps the bore
    find = fs_mesh.element_finder()
    out = []
    for a in np.linspace(0.0, 2 * math.pi, n_lines, endpoint=False) + 1e-3:
        out.append(len(np.unique(find(r * math.sin(a), r * math.cos(a)))))
    return np.array(out)


def test_quality_thresholds_and_rim(case, default_mesh):
    """The quality thresholds and the rim's element count, recomputed from the loaded mesh (the mesh
    stage refuses a mesh that fails its own check, so its summary passing is no test): the minimum
    angle and maximum aspect by another formula, equal to the summary's to round-off and within the
    thresholds; ≥ 4 elements through the rim on 48 radial lines of other angles than the stage's 720
    (the stage's count is a minimum over its sampled lines: a line between them can cross one
    element fewer, measured 9 against its 10 at default)."""
    _, s, mesh, _ = default_mesh
    for body, b in s["bodies"].items():
        amin, asp = independent_quality(mesh, body)
        assert amin == pytest.approx(b["min_angle_deg"], abs=1e-7) and asp == pytest.approx(b["max_aspect"], rel=1e-9)
        assert amin >= case.mesh.min_angle_deg and asp <= case.mesh.max_aspect, body
    n = rim_counts(mesh, case)
    assert n.min() >= 4 and abs(n.min() - s["rim_min_elements"]) <= 2, (n, s["rim_min_elements"])


def test_refined_where_engaged(case, default_mesh):
    """Flank facets are shorter inside the engagement sectors than outside."""
    _, s, mesh, _ = default_mesh
    inside, outside = _facet_lengths_by_sector(mesh, "fs_flanks", case.mesh.engagement_deg)
    assert inside.max() <= s["sizes_mm"]["h_flank"] * 1.05
    assert np.median(outside) > 1.3 * np.median(inside)


def test_engaged_fillets_resolved(case, default_mesh):
    """The engaged FS root fillets carry facets of h_fillet (≈ 1.35 µm at default: the root-stress
    peak sits low in the 16 µm fillet, and 3–4 elements along it scattered the most loaded tooth's
    root σ1 by ±3 %, docs/fem.md "Mesh convergence"), the other teeth's fillets stay coarse.
    Facet lengths are chords of the exact arc, so ≤ h (+5 %: gmsh's size field is a target)."""
    _, s, mesh, _ = default_mesh
    h = s["sizes_mm"]["h_fillet"]
    assert h == pytest.approx(sizes_for(case, _fillet_length(case), "default").h_fillet)
    inside, outside = _facet_lengths_by_sector(mesh, "fs_root_fillets", case.mesh.engagement_deg)
    assert inside.max() <= 1.05 * h
    # each fillet of the teeth wholly inside the cut (a tooth's fillets lie within half a pitch of
    # its axis) is split into ≥ length/h facets, 2 fillets per tooth
    half_pitch = 180.0 / case.gear.zf
    a = np.abs((np.arange(case.gear.zf) * 2 * half_pitch + 180) % 360 - 180)
    n_inside = 2 * np.count_nonzero(np.minimum(a, 180 - a) < case.mesh.engagement_deg - 2 - half_pitch)
    assert n_inside > 0 and inside.size >= n_inside * math.floor(0.95 * _fillet_length(case) / h)
    assert np.median(outside) > 3 * np.median(inside)     # 5.2 vs 1.35 µm at default


def _facet_lengths_by_sector(mesh, group: str, engagement_deg: float):
    """Lengths (mm) of the facets of a boundary group well inside / well outside (±2°) the
    engagement sectors around both major axes (the y axis)."""
    f = mesh.facets[:, mesh.boundaries[group]]
    mid = 0.5 * (mesh.p[:, f[0]] + mesh.p[:, f[1]])
    L = np.linalg.norm(mesh.p[:, f[0]] - mesh.p[:, f[1]], axis=0)
    ang = np.abs(np.degrees(np.arctan2(mid[0], mid[1])))
    d = np.minimum(ang, 180 - ang)
    return L[d < engagement_deg - 2], L[d > engagement_deg + 2]


def _fillet_length(case) -> float:
    return fs_tooth(case).root_fillet.length


def test_teeth_json(case, default_mesh):
    out, _, mesh, info = default_mesh
    teeth = json.loads((out / "teeth.json").read_text())
    assert info["teeth"] == teeth
    assert len(teeth["fs"]["teeth"]) == case.gear.zf and len(teeth["cs"]["spaces"]) == case.gear.zc
    t5 = teeth["fs"]["teeth"][5]
    assert t5["angle_deg"] == pytest.approx(360 * 5 / case.gear.zf)
    assert set(t5["curves"]) == {"left_fillet", "left_concave", "left_line", "left_convex", "left_tip_round", "tip",
                                 "right_tip_round", "right_convex", "right_line", "right_concave", "right_fillet",
                                 "root"}                      # dca160 has a tip round
    # the right flank of tooth 5 lies at larger polar angle than its axis (sense: +Y towards +X)
    import meshio

    m = meshio.read(out / "model.msh")
    tag = t5["curves"]["right_line"]["tag"]
    ents = m.cell_data_dict["gmsh:geometrical"]["line"]
    lines = m.cells_dict["line"][ents == tag]
    ang = np.degrees(np.arctan2(m.points[lines, 0], m.points[lines, 1]))
    assert np.all(ang > t5["angle_deg"]) and np.all(ang < t5["angle_deg"] + 180 / case.gear.zf)


def test_pictures_written(default_mesh):
    """The pictures are images with something drawn (not one colour), and quality.json holds the element
    count of each body of the model.msh the fixture loaded (counted from the mesh, not the summary)."""
    import json

    import matplotlib.image as mpimg

    out, _, mesh, _ = default_mesh
    for name in ("assembly.png", "closeup.png"):
        img = mpimg.imread(out / name)
        assert img.shape[0] >= 200 and img.shape[1] >= 200, name
        assert len(np.unique(img[::7, ::7, :3].reshape(-1, 3), axis=0)) > 10, name
    q = json.loads((out / "quality.json").read_text())
    for body in ("fs", "cs", "cam"):
        assert q["bodies"][body]["elements"] == len(mesh.subdomains[body]), body
    assert not list(out.glob(".*tmp*"))


def test_deterministic_coarse(case, tmp_path):
    """Two runs of the same case give byte-identical .msh files."""
    fs, cs, _ = prepare(case, fixture_tooth_space(case))
    sizes = sizes_for(case, fs.root_fillet.length, "coarse")
    digests = []
    for k in range(2):
        p = tmp_path / f"run{k}.msh"
        build_and_mesh(str(p), fs.ring(), fs.r_bore, cs.ring(), cs.outer_radius, cam_points(case, sizes.sag), sizes,
                       engaged_predicate(case))
        digests.append(hashlib.sha256(p.read_bytes()).hexdigest())
    assert digests[0] == digests[1]
    # quality thresholds at the coarse level too (default: above; fine: test_meshing_fine.py)
    _check_level(case, tmp_path / "run0.msh")


def _check_level(case, path):
    from meshing.quality import body_stats

    mesh, _ = load(path)
    for body in PHYSICAL_SURFACES:
        b = body_stats(mesh, body)
        assert b["min_angle_deg"] >= case.mesh.min_angle_deg, (body, b)
        assert b["max_aspect"] <= case.mesh.max_aspect, (body, b)


@pytest.mark.parametrize("method", ["precise", "approximate"])
def test_real_profiles(case, method):
    """The real designs' meshes written by `make mesh` (skipped when absent)."""
    q = ROOT / "results" / case.name / method / "mesh" / "quality.json"
    if not q.is_file():
        pytest.skip(f"{q} not built (make mesh)")
    s = json.loads(q.read_text())
    for body, b in s["bodies"].items():
        assert b["min_angle_deg"] >= s["thresholds"]["min_angle_deg"]
        assert b["max_aspect"] <= s["thresholds"]["max_aspect"]
        if s["level"] == "default":
            assert abs(b["area_rel_error"]) <= 1e-4
    for grp, d in s["boundary_on_exact_curves"].items():
        assert d["max_node_distance_mm"] <= 1e-9, grp
    mesh, _ = load(q.parent / "model.msh")
    assert all(len(mesh.boundaries[n]) for n in PHYSICAL_CURVES)
    assert all(len(mesh.subdomains[n]) for n in PHYSICAL_SURFACES)


def test_contact_patch_refinement(case, tmp_path):
    """A contact patch (gmsh Ball field) refines the flank facets inside it to its size and leaves
    the mesh away from it as it was (pipeline/studies/refine.py's second pass)."""
    fs, cs, _ = prepare(case, fixture_tooth_space(case))
    sizes = sizes_for(case, fs.root_fillet.length, "coarse")
    base = tmp_path / "base.msh"
    build_and_mesh(str(base), fs.ring(), fs.r_bore, cs.ring(), cs.outer_radius, cam_points(case, sizes.sag), sizes,
                   engaged_predicate(case))
    m0, _ = load(base)
    # a patch on the right flank of FS tooth 0: the flank facet midpoint nearest to (0.25, 25.5)
    f = m0.facets[:, m0.boundaries["fs_flanks"]]
    mid = 0.5 * (m0.p[:, f[0]] + m0.p[:, f[1]])
    c = mid[:, np.argmin(np.hypot(mid[0] - 0.25, mid[1] - 25.5))]
    h, rad = 0.004, 0.03
    pat = tmp_path / "patch.msh"
    build_and_mesh(str(pat), fs.ring(), fs.r_bore, cs.ring(), cs.outer_radius, cam_points(case, sizes.sag), sizes,
                   engaged_predicate(case), patches={"fs": [(float(c[0]), float(c[1]), rad, h)], "cs": []})
    m1, _ = load(pat)

    def flank_lengths(m, near: bool):
        ff = m.facets[:, m.boundaries["fs_flanks"]]
        md = 0.5 * (m.p[:, ff[0]] + m.p[:, ff[1]])
        L = np.linalg.norm(m.p[:, ff[0]] - m.p[:, ff[1]], axis=0)
        d = np.hypot(md[0] - c[0], md[1] - c[1])
        return L[d < rad - h] if near else L[d > 1.0]

    # measured: 13 edges of 0.997–0.998 h where 2(rad − h)/h = 13; the 5 % allowance is gmsh rounding
    # the edge count of a curve to an integer (the same 1.05 as test_refined_where_engaged)
    inside = flank_lengths(m1, True)
    assert inside.size >= 0.95 * 2 * (rad - h) / h and inside.max() <= 1.05 * h   # ≈ h inside the ball
    assert flank_lengths(m0, True).min() > 5 * h                                 # it was coarse there
    far0, far1 = np.sort(flank_lengths(m0, False)), np.sort(flank_lengths(m1, False))
    assert far0.size == far1.size and np.allclose(far0, far1, rtol=1e-6)         # nothing else moved
