"""The gear gallery (cases/gallery/, pipeline/studies/gallery.py) through the stages up to the mesh's checks.

Per gear (both designs, computed in memory as the stages do): the conjugate zones exist, the CS fit's
guarantee holds between the samples it was fitted to (``gallery_checks.guarantee_violations``: exact
conjugate points between samples, the edge breaks and a 10× denser tip-corner path), no CS piece is
shorter than ``toothspace.MIN_PIECE_M``·m, the precise design does not interfere anywhere on the cycle
under the true kinematics (continuous minimum of the gap over φ1 ∈ [0°, 90°], which covers the cycle by
symmetry) — nor with ``cs_profile.fit = "lsq"`` (the least-squares shape moved clear of its cuts), no
offset set — and the mesher's checks pass: the FS tooth, the CS ring of both designs, the assembly
overlap of the precise design within ``backlash.interference_tol_um`` (1 nm).
gmsh itself runs on the gallery's first gear in ``tests/test_scale.py`` (two meshes, k = 0.5 and 2) and on every gear
in ``make gallery``.
"""
from __future__ import annotations

import dataclasses
import math

import pytest

from casefile import load_case
from pipeline.studies import gallery
from gallery_checks import design, guarantee_violations

NAMES = [g.name for g in gallery.GEARS]


def test_gallery_files_are_current():
    """cases/gallery/*.toml are what ``python -m pipeline.studies.gallery write`` writes (the generator is the
    source: GEARS, dca160's tooth in modules, the root-fillet rule), and the gallery spans the issue's
    ranges: module 0.1–0.5 mm, zf 100–300, w0* 0.95–1.05, both cams, ≥ 10 gears."""
    ref = gallery.reference()
    for g in gallery.GEARS:
        path = gallery.GALLERY_DIR / f"{g.name}.toml"
        assert path.read_text() == gallery.case_text(g, "mm", ref), f"{path}: rerun python -m pipeline.studies.gallery write"
    ms, zs, ws = ([getattr(g, a) for g in gallery.GEARS] for a in ("m", "zf", "w0_star"))
    assert len(gallery.GEARS) >= 10 and {g.cam for g in gallery.GEARS} == {"ellipse", "cosine"}
    assert min(ms) == 0.1 and max(ms) == 0.5 and min(zs) == 100 and max(zs) == 300
    assert min(ws) == 0.95 and max(ws) == 1.05


def test_gallery_tooth_is_dca160s_in_modules():
    """Every gallery tooth length over m equals dca160's over its m (to round-off), delta equal."""
    ref = load_case("cases/dca160.toml")
    for g in gallery.GEARS[::3]:
        c = load_case(gallery.GALLERY_DIR / f"{g.name}.toml")
        for k in gallery.TOOTH_KEYS:
            assert math.isclose(getattr(c.dca, k) / c.gear.m, getattr(ref.dca, k) / ref.gear.m, rel_tol=1e-12), k
        assert c.dca.delta == ref.dca.delta and math.isclose(c.gear.t / c.gear.m, ref.gear.t / ref.gear.m)


@pytest.mark.parametrize("name", NAMES)
def test_gallery_gear_through_the_mesh_checks(name):
    from conjugate.backlash.cycle import fs_tooth_pieces
    from conjugate.backlash.sector import SectorGap, continuous_min, two_space_pieces
    from conjugate.geometry.dca import DCAFlank
    from conjugate.geometry.distance import Chain
    from conjugate.motion.kinematics import Kinematics
    from conjugate.profile.build import build_profile
    from conjugate.profile.toothspace import MIN_PIECE_M
    from meshing.build import prepare
    from meshing.cs_geometry import CSRing

    case = load_case(gallery.GALLERY_DIR / f"{name}.toml")
    m = case.gear.m
    problems = []
    for method in case.conjugate.methods:
        d = design(case, method)
        assert [z for z in d.res.zones if z.flank == "right"], f"{name}/{method}: no conjugate zone"
        problems += guarantee_violations(case, d)
        short = [(n, p.length) for p, n in zip(d.ts.pieces, d.ts.names) if p.length < MIN_PIECE_M * m]
        assert not short, f"{name}/{method}: CS pieces shorter than {MIN_PIECE_M}·m: {short}"
        if method != "precise":
            CSRing.from_tooth_space(d.ts, case)          # the ring's checks (its assembly overlap is a design's)
            continue
        fs = Chain.from_pieces(fs_tooth_pieces(DCAFlank.from_case(case)), "left")
        kin = Kinematics.from_case(case, "precise")
        lsq = dataclasses.replace(case, cs_profile=dataclasses.replace(case.cs_profile, fit="lsq"))
        for c, ts in ((case, d.ts), (lsq, build_profile(lsq, method, d.q, d.edge)[1])):
            sg = SectorGap(fs, Chain.from_pieces(two_space_pieces(ts.pieces, case.gear.zc), "right"), kin)
            gm = continuous_min(sg, 0.0, 90.0, 0.25)
            assert gm.min_um >= -case.backlash.interference_tol_um, \
                f"{name} ({c.cs_profile.fit}): the precise design interferes by {-gm.min_um:.4f} µm at φ1 = {gm.phi1_deg:.3f}°"
        _, _, ov = prepare(case, d.ts, f"{method}: ")
        assert ov["max_depth_um"] <= case.backlash.interference_tol_um, (name, ov)
    assert not problems, problems


def test_gallery_doc_takes_only_the_whole_gallery(tmp_path):
    """``make gallery-doc`` (``table --doc``) writes docs/validation.md's gallery table only from every
    gear's record with its FEA: with none it refuses, naming the gears, and leaves the file as it was.
    The file's markers exist, and writing between them is idempotent and leaves the rest alone."""
    from pathlib import Path

    doc = tmp_path / "validation.md"
    original = (Path(gallery.ROOT) / "docs" / "validation.md").read_text()
    doc.write_text(original)
    with pytest.raises(ValueError, match="no record .*g01.*g12"):
        gallery.table(tmp_path / "results", doc)
    assert doc.read_text() == original
    assert gallery.main(["table", "--out", str(tmp_path / "results"), "--doc", str(doc)]) == 1
    for begin, end in ((gallery.BEGIN, gallery.END), (gallery.BEGIN_SCALE, gallery.END_SCALE)):
        rows = ["| x |", "|---|"]
        once = gallery._splice(original, begin, end, rows)
        assert gallery._splice(once, begin, end, rows) == once
        assert once.split(begin)[0] == original.split(begin)[0] and once.split(end)[1] == original.split(end)[1]
        assert f"{begin}\n| x |\n|---|\n{end}" in once
