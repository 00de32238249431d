"""Case loading: the reference case resolves; malformed or unphysical cases fail clearly."""
import re
import tomllib
from pathlib import Path

import pytest

from casefile import CaseError, case_hash, load_case, load_case_dict

ROOT = Path(__file__).resolve().parent.parent
BASE = tomllib.loads((ROOT / "cases" / "dca160.toml").read_text())


def variant(edit):
    import copy

    d = copy.deepcopy(BASE)
    edit(d)
    return d


def setk(section, key, value):
    def f(d):
        d[section][key] = value
    return f


def delk(section, key):
    def f(d):
        del d[section][key]
    return f


BAD = [
    # (id, edit, key named in the message, words of the rule)
    ("unknown-top", lambda d: d.update(gears={}), "gears", "unknown top-level key"),
    ("unknown-key", setk("gear", "module", 0.3), "gear.module", "unknown key"),
    ("missing-section", lambda d: d.pop("dca"), "dca", "required"),
    ("missing-key", delk("gear", "zf"), "gear.zf", "required"),
    ("type-str", setk("gear", "m", "0.3175"), "gear.m", "must be a number"),
    ("type-bool", setk("gear", "zf", True), "gear.zf", "must be an integer"),
    ("type-float-for-int", setk("gear", "zf", 160.0), "gear.zf", "must be an integer"),
    ("negative-module", setk("gear", "m", -0.3), "gear.m", "> 0"),
    ("zc-not-greater", setk("gear", "zc", 158), "gear.zc", "greater than gear.zf"),
    ("zc-odd-difference", setk("gear", "zc", 161), "gear.zc", "even"),
    ("w0-zero", setk("gear", "w0_star", 0.0), "gear.w0_star", "> 0"),
    ("rim-zero", setk("gear", "t", 0), "gear.t", "> 0"),
    ("delta-range", setk("dca", "delta", 50.0), "dca.delta", "[0, 45)"),
    ("convex-too-small", setk("dca", "rho_a", 0.1), "dca.rho_a", "reach the tip line"),
    ("concave-too-small", setk("dca", "rho_f", 0.1), "dca.rho_f", "reach the root line"),
    ("A-above-tip", setk("dca", "hla", 0.4), "dca.hla", "below the tip line"),
    ("F-below-root", setk("dca", "hlf", 0.5), "dca.hlf", "above the root line"),
    ("teeth-overlap", setk("dca", "sp", 0.75), "dca.sp", "overlap at the root circle"),
    ("pointed-tip", lambda d: d["dca"].update(sp=0.2, delta=30.0, hla=0.0, rho_a=0.35), "dca.", "tip"),
    ("bad-method", lambda d: d.setdefault("conjugate", {}).update(methods=["exact"]), "conjugate.methods",
     "precise"),
    ("bad-name", lambda d: d.update(name="dca 160/x"), "name", "letters, digits"),
    ("nan", setk("gear", "m", float("nan")), "gear.m", "finite"),
    ("huge-deformation", setk("gear", "w0_star", 20.0), "gear.w0_star", "0.2·r_m"),
    ("section-not-table", lambda d: d.update(backlash=3), "backlash", "must be a table"),
    ("tip-core-gap-zero", lambda d: d.setdefault("mesh", {}).update(tip_core_gap_um=0.0), "mesh.tip_core_gap_um",
     "> 0"),
    ("h-tip-negative", lambda d: d.setdefault("mesh", {}).update(h_tip=-1e-4), "mesh.h_tip", ">= 0"),
    ("flank-core-gap-zero", lambda d: d.setdefault("mesh", {}).update(flank_core_gap_um=0.0),
     "mesh.flank_core_gap_um", "> 0"),
    ("h-flank-core-negative", lambda d: d.setdefault("mesh", {}).update(h_flank_core=-1e-3), "mesh.h_flank_core",
     ">= 0"),
    ("flank-core-radius-negative", lambda d: d.setdefault("mesh", {}).update(flank_core_radius=-0.01),
     "mesh.flank_core_radius", ">= 0"),
    # checked by the loader, before any stage: sizes that would make gmsh run until killed, a torque
    # beyond the rim's yield, a tip round / root fillet / CS outer circle that the mesh stage cannot build
    ("mesh-size-absurd", lambda d: d.setdefault("mesh", {}).update(h_flank=1e-9), "mesh.h_flank",
     "above the limit of 10,000,000"),
    ("mesh-rim-absurd", lambda d: d.setdefault("mesh", {}).update(h_rim=1e-6), "mesh.h_rim", "triangles"),
    ("mesh-sagitta-absurd", lambda d: d.setdefault("mesh", {}).update(sag_um=1e-9), "mesh.sag_um", "triangles"),
    ("torque-beyond-yield", lambda d: d.setdefault("fea", {}).update(torque=1e9), "fea.torque",
     "rim's shear yield torque"),
    ("tip-round-too-big", setk("dca", "tip_round", 0.5), "dca.tip_round", "must lie above A"),
    ("root-fillet-too-big", setk("dca", "root_fillet", 1.0), "dca.root_fillet",
     "smaller than the concave arc radius"),
    ("root-fillet-overlap", setk("dca", "root_fillet", 0.03), "dca.root_fillet", "largest that fits"),
    ("cs-outer-too-small", lambda d: d.setdefault("mesh", {}).update(cs_outer_radius=25.0), "mesh.cs_outer_radius",
     "by at least 4·t"),
]


@pytest.mark.parametrize("cid,edit,key,rule", BAD, ids=[b[0] for b in BAD])
def test_bad_case_rejected_with_clear_message(cid, edit, key, rule):
    with pytest.raises(CaseError) as ei:
        load_case_dict(variant(edit), source=f"{cid}.toml")
    msg = str(ei.value)
    assert f"'{key}" in msg, msg            # names the key ...
    assert rule in msg, msg                 # ... and the rule it breaks
    assert msg.startswith(f"{cid}.toml: case key")
    assert re.search(r"= .+:", msg)          # ... and shows the value


def test_at_least_fifteen_bad_cases():
    assert len(BAD) >= 15


def test_reference_case_resolves(case160):
    assert case160.name == "dca160"
    assert case160.a == pytest.approx(25.0625)
    assert case160.cs_profile.c_tip == pytest.approx(0.05 * 0.3175)     # "0.05*m" default resolved


def test_bad_toml_and_missing_file(tmp_path):
    p = tmp_path / "x.toml"
    p.write_text("name = 'x'\n[gear\n")
    with pytest.raises(CaseError, match="not valid TOML"):
        load_case(p)
    with pytest.raises(CaseError, match="does not exist"):
        load_case(tmp_path / "nope.toml")


def test_hash_is_stable_and_sensitive():
    a = load_case_dict(variant(lambda d: None))
    b = load_case_dict(variant(lambda d: None))
    c = load_case_dict(variant(setk("dca", "sp", 0.6101)))
    assert case_hash(a) == case_hash(b) != case_hash(c)


def test_source_hash_moves_with_code_only(tmp_path):
    """The study cache key's code part: a copy of the source packages hashes like the checkout;
    editing a README, a test or a case file keeps it, editing one source line changes it."""
    import shutil

    from casefile.output import SOURCE_PACKAGES, source_hash

    for pkg in SOURCE_PACKAGES:
        shutil.copytree(ROOT / pkg, tmp_path / pkg, ignore=shutil.ignore_patterns("__pycache__"))
    shutil.copy(ROOT / "requirements.lock", tmp_path / "requirements.lock")
    h0 = source_hash(tmp_path)
    assert h0 == source_hash(ROOT) and len(h0) == 16
    (tmp_path / "README.md").write_text("docs only\n")
    (tmp_path / "tests").mkdir()
    (tmp_path / "tests" / "test_x.py").write_text("def test_x():\n    pass\n")
    (tmp_path / "cases").mkdir()
    (tmp_path / "cases" / "x.toml").write_text('name = "x"\n')
    assert source_hash(tmp_path) == h0
    f = tmp_path / "fem" / "contact.py"
    f.write_text(f.read_text() + "\n# one more line\n")
    assert source_hash(tmp_path) != h0
    f.unlink()
    assert source_hash(tmp_path) != h0


def test_mesh_budget_is_a_lower_bound_of_the_default_mesh(case160):
    """The per-key triangle bounds stay below the default mesh's own count (precise design,
    FS + CS + cam ≈ 0.53 M triangles, docs/meshing.md), each key set to its default-level value;
    so a bound above the limit means a mesh at least that large."""
    import dataclasses

    from casefile.budget import MAX_TRIANGLES, mesh_lower_bounds

    t = case160.gear.t
    sizes = dict(h_flank=0.025, h_tooth=0.06, h_rim=t / 5, h_cs_max=0.8, h_cam=1.0, sag_um=0.1, h_patch=0.006,
                 h_tip=0.0002, h_flank_core=0.001, h_fillet=0.00135)
    mesh = dataclasses.replace(case160.mesh, **sizes)
    bounds = mesh_lower_bounds(dataclasses.replace(case160, mesh=mesh))
    assert set(bounds) == {f"mesh.{k}" for k in sizes}     # every explicit size has its bound
    assert max(bounds.values()) < 530_000 < MAX_TRIANGLES
    # each bound is the key's own: halving that size alone raises it (by 2× for a length along a curve,
    # 4× for an area's element size), so none is a constant that would pass by being small
    for k, v in sizes.items():
        if k == "sag_um":
            continue   # sag: elements ∝ 1/√sag
        b2 = mesh_lower_bounds(dataclasses.replace(case160, mesh=dataclasses.replace(mesh, **{k: v / 2})))
        assert b2[f"mesh.{k}"] >= 1.99 * bounds[f"mesh.{k}"], k


def test_torque_bound_is_the_thin_tube_shear_yield(case160):
    """T_y = τ_y·2π·r²·t·b for a thin tube in torsion (τ = T / (2π r² t b)), τ_y = σ_y/√3."""
    import math

    from casefile.budget import rim_yield_torque

    tau = rim_yield_torque(case160) * 1e3 / (2 * math.pi * case160.r_m ** 2 * case160.gear.t * 10.0)
    assert tau == pytest.approx(835.0 / math.sqrt(3), rel=1e-12)


def test_design_without_conjugate_stops_the_conjugate_stage(tmp_path, capsys):
    """dca.rho_a = 1e6 passes the loader (a valid, nearly straight flank) but no point of it is
    conjugate: the stage exits with status 2 and a message, and writes nothing for the profile stage."""
    import tomli_w

    from conjugate.__main__ import main

    d = variant(setk("dca", "rho_a", 1e6))
    path = tmp_path / "flat.toml"
    path.write_text(tomli_w.dumps(d))
    assert main([str(path), "--out", str(tmp_path / "res"), "--method", "precise"]) == 2
    err = capsys.readouterr().err
    assert "no usable conjugate" in err and "0 valid of" in err and "rho_a = 1000000.0" in err
    assert not (tmp_path / "res" / "dca160" / "precise" / "conjugate.json").exists()
    assert not (tmp_path / "res" / "dca160" / "precise" / "cs_conjugate.csv").exists()


def test_key_reference_is_generated_from_the_schema():
    """docs/case_keys.md is what casefile.keys generates (rewrite: python -m casefile keys > docs/case_keys.md)."""
    from casefile.keys import reference

    assert (ROOT / "docs" / "case_keys.md").read_text() == reference()


def test_advanced_keys_are_schema_fields_and_not_designer_keys():
    import dataclasses

    from casefile.keys import counts
    from casefile.schema import ADVANCED, SECTIONS

    for sec, names in ADVANCED.items():
        assert set(names) <= {f.name for f in dataclasses.fields(SECTIONS[sec])}, sec
    assert counts()["designer"] == 39 and counts()["advanced"] == 38


@pytest.mark.parametrize("path", sorted((ROOT / "cases").glob("*.toml")), ids=lambda p: p.stem)
def test_written_case_loads_to_the_same_case(path):
    """to_toml writes every key (advanced ones under [advanced]); reading it back gives the same hash."""
    from casefile import to_toml

    case = load_case(path)
    again = load_case_dict(tomllib.loads(to_toml(case)))
    assert case_hash(again) == case_hash(case)
    assert "[advanced.fea]" in to_toml(case)


def test_advanced_key_in_either_place_but_not_both():
    a = variant(lambda d: d.update(advanced={"fea": {"newton_rtol": 1e-9}}))
    b = variant(lambda d: d.update(fea={"newton_rtol": 1e-9}))
    assert case_hash(load_case_dict(a)) == case_hash(load_case_dict(b))
    both = variant(lambda d: d.update(fea={"newton_rtol": 1e-9}, advanced={"fea": {"newton_rtol": 1e-10}}))
    with pytest.raises(CaseError, match="'fea.newton_rtol' = 1e-09: is given twice"):
        load_case_dict(both)
    user = variant(lambda d: d.update(advanced={"fea": {"torque": 5.0}}))
    with pytest.raises(CaseError, match="'advanced.fea.torque' = 5.0: is a designer's key: set it in \\[fea\\]"):
        load_case_dict(user)
    sec = variant(lambda d: d.update(advanced={"gear": {"m": 1.0}}))
    with pytest.raises(CaseError, match="'advanced.gear'.*unknown section of \\[advanced\\]"):
        load_case_dict(sec)


def test_with_overrides_reresolves_defaults_and_rechecks(case160):
    from casefile import with_overrides

    c = with_overrides(case160, {"gear.w0_star": 1.01, "fea.newton_rtol": 1e-9, "mesh.level": "coarse"})
    assert (c.gear.w0_star, c.fea.newton_rtol, c.mesh.level) == (1.01, 1e-9, "coarse")
    assert c.dca == case160.dca and case160.gear.w0_star == 1.0          # the original is unchanged
    # a default written as a multiple of the module follows a new module, as in a study variant
    m = with_overrides(case160, {"gear.m": 0.33, "mesh.cs_outer_radius": 40.0})
    assert m.cs_profile.c_tip == pytest.approx(0.05 * 0.33)
    with pytest.raises(CaseError, match="'fea.torque' = -1.0"):
        with_overrides(case160, {"fea.torque": -1.0})
    with pytest.raises(CaseError, match="'gears.m'"):
        with_overrides(case160, {"gears.m": 1.0})


def test_show_prints_every_default(capsys):
    from casefile.__main__ import main

    assert main(["show", str(ROOT / "cases" / "dca160.toml")]) == 0
    out = tomllib.loads(capsys.readouterr().out)
    assert out["fea"]["torque"] == 20.0 and out["advanced"]["fea"]["newton_rtol"] == 1e-8
    assert out["cs_profile"]["c_tip"] == pytest.approx(0.05 * 0.3175)
    assert main(["methods", str(ROOT / "cases" / "dca160.toml")]) == 0
    assert capsys.readouterr().out.split() == ["precise", "approximate"]


def test_readme_case_file_loads():
    """The minimal case file of the README is a valid case (the first ```toml block)."""
    text = (ROOT / "README.md").read_text()
    block = text.split("```toml\n", 1)[1].split("```", 1)[0]
    case = load_case_dict(tomllib.loads(block), source="README.md")
    assert case.name == "mygear" and case.fea.torque == 20.0


def test_set_key_moves_an_advanced_key_wherever_the_file_had_it():
    """A study override (or with_overrides) of an [advanced] knob replaces it wherever the base file
    put it, so the two places never clash."""
    from casefile.write import set_key

    for base in (variant(lambda d: d.update(advanced={"fea": {"newton_rtol": 1e-7}})),
                 variant(lambda d: d.update(fea={"newton_rtol": 1e-7}))):
        set_key(base, "fea.newton_rtol", 1e-9)
        assert base["advanced"]["fea"] == {"newton_rtol": 1e-9} and "newton_rtol" not in base.get("fea", {})
        assert load_case_dict(base).fea.newton_rtol == 1e-9
    with pytest.raises(CaseError, match="section.key"):
        set_key(variant(lambda d: None), "fea.newton.rtol", 1.0)
