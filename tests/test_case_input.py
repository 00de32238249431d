"""What a designer hands the loader: case files that are not cases, a tooth in module units, defaults
that follow the gear, refusals that say what to change (and whose suggestion is accepted), and
sizes that would exhaust the memory."""
import copy
import dataclasses
import math
import os
import re
import tomllib
from pathlib import Path

import pytest

from casefile import CaseError, load_case, load_case_dict
from casefile.schema import DCA_LENGTH_KEYS, CaseFileError

ROOT = Path(__file__).resolve().parent.parent
BASE = tomllib.loads((ROOT / "cases" / "dca160.toml").read_text())
M = BASE["gear"]["m"]


def variant(**sections):
    """dca160's file with keys changed: variant(dca={"rho_a": 0.1}, mesh={...})."""
    d = copy.deepcopy(BASE)
    for sec, kv in sections.items():
        if sec == "advanced":
            for s, kv2 in kv.items():
                d.setdefault("advanced", {}).setdefault(s, {}).update(kv2)
        else:
            d.setdefault(sec, {}).update(kv)
    return d


def in_module_units(raw: dict) -> dict:
    """The same file with its [dca] lengths divided by m (full precision) and units = "module"."""
    d = copy.deepcopy(raw)
    m = d["gear"]["m"]
    d["dca"] = {k: (v / m if k in DCA_LENGTH_KEYS else v) for k, v in d["dca"].items()}
    d["dca"]["units"] = "module"
    return d


def numbers(case) -> dict:
    """Every number of a resolved case, by dotted key."""
    out = {}
    for sec, v in dataclasses.asdict(case).items():
        if isinstance(v, dict):
            out.update({f"{sec}.{k}": x for k, x in v.items() if isinstance(x, (int, float))})
    return out


# ---------------------------------------------------------------------------- files that are not cases
def _write(p: Path, data: bytes) -> Path:
    p.write_bytes(data)
    return p


FILES = [
    # (id, make the path, words of the problem)
    ("directory", lambda d: d, "is a directory"),
    ("empty", lambda d: _write(d / "e.toml", b""), "is empty"),
    ("blank", lambda d: _write(d / "b.toml", b"  \n\n\t\n"), "is empty"),
    ("comments-only", lambda d: _write(d / "c.toml", b"# a case\n# to come\n"), "holds no keys"),
    ("binary", lambda d: _write(d / "x.toml", b"\x89PNG\r\n\x1a\n\0\0\0\rIHDR"), "binary file"),
    ("utf16", lambda d: _write(d / "u.toml", 'name = "x"\n'.encode("utf-16")), "UTF-16"),
    ("latin1", lambda d: _write(d / "l.toml", 'name = "x"\ndescription = "Zahnrad f\xfcr"\n'.encode("latin-1")),
     "not UTF-8 text (byte 0xfc on line 2)"),
    ("huge", lambda d: _write(d / "h.toml", b"#" * 1_500_000), "not a case file"),
    ("fifo", lambda d: (os.mkfifo(d / "f.toml"), d / "f.toml")[1], "not a regular file"),
    ("missing", lambda d: d / "nope.toml", "does not exist"),
    ("bad-toml", lambda d: _write(d / "t.toml", b"name = 'x'\n[gear\n"), "not valid TOML"),
]


@pytest.mark.parametrize("fid,make,words", FILES, ids=[f[0] for f in FILES])
def test_a_file_that_is_no_case_is_refused_naming_it(tmp_path, fid, make, words):
    """Refused before anything (no UnicodeDecodeError, no hang on a pipe): the message names the file,
    what is wrong with it and what to do."""
    path = make(tmp_path)
    with pytest.raises(CaseFileError) as ei:
        load_case(path)
    msg = str(ei.value)
    assert msg.startswith(f"case file '{path}': ") and words in msg, msg
    assert "; " in msg.split(words, 1)[1], msg       # ... followed by what to do
    assert isinstance(ei.value, CaseError) and ei.value.key == "case file"


def test_the_command_line_exits_with_the_message(tmp_path, capsys):
    from casefile.__main__ import main

    with pytest.raises(SystemExit) as ei:
        main(["show", str(tmp_path)])
    assert ei.value.code == 2
    assert f"error: case file '{tmp_path}': is a directory" in capsys.readouterr().err


def test_a_utf8_byte_order_mark_is_accepted(tmp_path):
    p = tmp_path / "bom.toml"
    p.write_bytes(b"\xef\xbb\xbf" + (ROOT / "cases" / "dca160.toml").read_bytes())
    assert load_case(p).gear.zf == 160


# ---------------------------------------------------------------------------- the tooth in module units
def test_dca160_in_module_units_is_dca160(case160):
    """Every number of the resolved case equals dca160's to round-off (v/m·m: ≤ 2 ulp), and the
    precise conjugate zones are the same to the solver's zone accuracy (zone_tol_deg = 1e-6°)."""
    from conjugate.envelope.solver import solve

    mod = load_case_dict(in_module_units(BASE), source="module.toml")
    a, b = numbers(mod), numbers(case160)
    assert a.keys() == b.keys()
    for k in a:
        assert a[k] == pytest.approx(b[k], rel=5e-16, abs=0), k
    assert mod.dca.ha != BASE["dca"]["ha"] / M                 # the resolved case holds mm
    za = [z.phi1_deg for z in solve(mod, "precise").zones if z.flank == "right"]
    zb = [z.phi1_deg for z in solve(case160, "precise").zones if z.flank == "right"]
    assert len(za) == len(zb) == 2
    for p, q in zip(za, zb):
        assert p == pytest.approx(q, abs=case160.conjugate.zone_tol_deg)


def test_module_units_scale_the_tooth_with_the_module():
    """One tooth in module units on two modules: every [dca] length scales with m, delta does not."""
    mod = in_module_units(BASE)
    big = copy.deepcopy(mod)
    big["gear"] = {**big["gear"], "m": 2 * M, "t": 2 * BASE["gear"]["t"]}
    big["mesh"] = {"cs_outer_radius": 64.0}
    a, b = load_case_dict(mod).dca, load_case_dict(big).dca
    for k in DCA_LENGTH_KEYS:
        assert getattr(b, k) == pytest.approx(2 * getattr(a, k), rel=1e-15), k
    assert a.delta == b.delta == BASE["dca"]["delta"]


def test_units_key_checked():
    with pytest.raises(CaseError, match=r"'dca.units' = 'inch': must be 'mm' .* or 'module'"):
        load_case_dict(variant(dca={"units": "inch"}))
    assert load_case_dict(variant(dca={"units": "mm"})) == load_case_dict(variant())


def test_a_refusal_quotes_the_value_in_the_unit_written():
    """A module-units tooth with a convex arc too small: the message quotes the number the file has,
    says what it is in mm, and suggests a bound in module units that the loader then accepts."""
    raw = in_module_units(BASE)
    raw["dca"]["rho_a"] = 0.3
    with pytest.raises(CaseError) as ei:
        load_case_dict(raw, source="m.toml")
    msg = str(ei.value)
    assert msg.startswith("m.toml: case key 'dca.rho_a' = 0.3: the convex arc must reach the tip line"), msg
    assert f'[[dca] units = "module": 0.3 is {0.3 * M:.6g} mm' in msg, msg
    bound = re.search(r"use dca\.rho_a >= ([\d.]+) \(module units; ([\d.]+) mm\)", msg)
    assert bound, msg
    raw["dca"]["rho_a"] = float(bound.group(1))
    load_case_dict(raw)
    raw["dca"]["rho_a"] = float(bound.group(1)) * (1 - 2e-3)      # 4 digits: just below is refused
    with pytest.raises(CaseError, match="dca.rho_a"):
        load_case_dict(raw)


def test_a_default_length_refused_in_module_units():
    """The default root fillet 0.3·m does not fit dca160's root: quoted as 0.3 (the default)."""
    raw = in_module_units(BASE)
    del raw["dca"]["root_fillet"]
    with pytest.raises(CaseError) as ei:
        load_case_dict(raw)
    assert "'dca.root_fillet' = 0.3" in str(ei.value) and "0.3 (the default) is 0.09525 mm" in str(ei.value)


def test_show_writes_both_units(capsys):
    """``make show``: the [dca] lengths in mm, each with its module value as a comment; the commented
    numbers with units = "module" load to the same tooth."""
    from casefile.__main__ import main

    assert main(["show", str(ROOT / "cases" / "dca160.toml")]) == 0
    text = capsys.readouterr().out
    shown = tomllib.loads(text)
    comments = dict(re.findall(r"^(\w+) = [\d.e-]+ +# = ([\d.e-]+)·m$", text, re.M))
    assert set(comments) == set(DCA_LENGTH_KEYS)
    for k, v in comments.items():
        assert float(v) * M == pytest.approx(shown["dca"][k], rel=1e-9), k
    mod = copy.deepcopy(shown)
    mod["dca"] = {**{k: float(v) for k, v in comments.items()}, "delta": shown["dca"]["delta"], "units": "module"}
    a, b = load_case_dict(mod).dca, load_case_dict(shown).dca
    for k in DCA_LENGTH_KEYS:
        assert getattr(a, k) == pytest.approx(getattr(b, k), rel=1e-9), k


# ---------------------------------------------------------------------------- defaults that follow the gear
def test_cs_outer_default_follows_the_gear():
    """Without mesh.cs_outer_radius the CS outer circle is the tooth-space bottom circle plus
    max(r_p/4, 5·t): accepted for a gear whose radius is 32 mm (where 32 mm was refused), and scaled
    by k with every length of the case (k = 0.5, 2)."""
    from casefile.load import cs_bottom_radius

    raw = copy.deepcopy(BASE)
    raw.pop("mesh")
    c = load_case_dict(raw)
    assert c.mesh.cs_outer_radius == pytest.approx(cs_bottom_radius(c) + c.r_p / 4, rel=1e-15)
    big = copy.deepcopy(raw)
    big["gear"].update(zf=200, zc=202)                      # r_p = 31.75 mm
    cb = load_case_dict(big)
    assert cb.mesh.cs_outer_radius > 32.0 + 4 * cb.gear.t
    with pytest.raises(CaseError, match="mesh.cs_outer_radius"):
        load_case_dict(variant(gear={"zf": 200, "zc": 202}))    # the old default, 32 mm, is refused
    thick = copy.deepcopy(raw)
    thick["gear"]["t"] = 1.6                                # 5·t > r_p/4: the wall is 5·t
    ct = load_case_dict(thick)
    assert ct.mesh.cs_outer_radius - cs_bottom_radius(ct) == pytest.approx(5 * 1.6, rel=1e-14)
    base = in_module_units(raw)
    for k in (0.5, 2.0):
        s = copy.deepcopy(base)
        s["gear"].update(m=M * k, t=BASE["gear"]["t"] * k)
        assert load_case_dict(s).mesh.cs_outer_radius == pytest.approx(k * c.mesh.cs_outer_radius, rel=1e-13)


def test_the_reference_cases_keep_their_ring():
    """cases/dca160*.toml and dca_mfg.toml state the 32 mm ring of their published results."""
    for p in ("dca160", "dca160_cosine", "dca160_fourarc", "dca_mfg"):
        assert load_case(ROOT / "cases" / f"{p}.toml").mesh.cs_outer_radius == 32.0, p


# ---------------------------------------------------------------------------- what to change
SUGGEST = [
    # (id, sections of the bad variant, key refused)
    ("rho_a", dict(dca={"rho_a": 0.1}), "dca.rho_a"),
    ("rho_f", dict(dca={"rho_f": 0.1}), "dca.rho_f"),
    ("hla", dict(dca={"hla": 0.4, "tip_round": 0.0}), "dca.hla"),
    ("hlf", dict(dca={"hlf": 0.5}), "dca.hlf"),
    ("sp-overlap", dict(dca={"sp": 0.75}), "dca.sp"),
    ("sp-pointed", dict(dca={"sp": 0.2, "delta": 20.0, "hla": 0.0, "tip_round": 0.0}), "dca.sp"),
    ("root-fillet", dict(dca={"root_fillet": 0.03}), "dca.root_fillet"),
    ("root-fillet-big", dict(dca={"root_fillet": 1.0}), "dca.root_fillet"),
    ("tip-round", dict(dca={"tip_round": 0.5}), "dca.tip_round"),
    ("tip-round-overlap", dict(dca={"tip_round": 0.2, "sp": 0.45, "hla": 0.0}), "dca.tip_round"),
    ("zc-odd", dict(gear={"zc": 161}), "gear.zc"),
    ("zc-small", dict(gear={"zc": 158}), "gear.zc"),
    ("w0", dict(gear={"w0_star": 20.0}), "gear.w0_star"),
    ("cs-outer", dict(mesh={"cs_outer_radius": 25.0}), "mesh.cs_outer_radius"),
    ("h-flank", dict(advanced={"mesh": {"h_flank": 1e-9}}), "mesh.h_flank"),
    ("h-rim", dict(advanced={"mesh": {"h_rim": 1e-6}}), "mesh.h_rim"),
    ("sag", dict(advanced={"mesh": {"sag_um": 1e-9}}), "mesh.sag_um"),
    ("torque", dict(fea={"torque": 1e9}), "fea.torque"),
    ("grid", dict(advanced={"conjugate": {"n_wg": 100000, "n_flank": 20000}}), "conjugate.n_wg"),
    ("grid-flank", dict(advanced={"conjugate": {"n_wg": 721, "n_flank": 20000}}), None),
    ("step", dict(backlash={"step_deg": 1e-4}), "backlash.step_deg"),
]


@pytest.mark.parametrize("sid,sections,key", SUGGEST, ids=[s[0] for s in SUGGEST])
def test_the_value_a_refusal_suggests_is_accepted(sid, sections, key):
    """Every refusal with a computable bound ends '; use KEY OP VALUE': VALUE (rounded to 4 digits on
    the accepted side) is no longer refused for that key."""
    raw = variant(**copy.deepcopy(sections))
    if key is None:       # within the memory limit: accepted as it is
        load_case_dict(raw)
        return
    with pytest.raises(CaseError) as ei:
        load_case_dict(raw, source="bad.toml")
    assert ei.value.key == key, str(ei.value)
    found = re.search(r"; use ([\w.]+) (<=|>=|<|>|=) ([-\d.e+]+)", str(ei.value))
    assert found and found.group(1) == key, str(ei.value)
    value = float(found.group(3))
    sec, name = key.split(".")
    kind = int if name in ("zc", "n_wg", "n_flank") else float
    where = raw["advanced"][sec] if "advanced" in raw and name in raw["advanced"].get(sec, {}) else raw[sec]
    where[name] = kind(value)
    try:
        load_case_dict(raw)
    except CaseError as exc:     # another rule may still hold the design back, never this one
        assert exc.key != key, str(exc)


# ---------------------------------------------------------------------------- memory
def test_memory_exhausting_sizes_are_refused_with_the_estimate():
    """The sizes killed at 12.6 GB: refused with the estimate of the measured model."""
    from casefile.budget import conjugate_memory_gb

    with pytest.raises(CaseError) as ei:
        load_case_dict(variant(advanced={"conjugate": {"n_wg": 100000, "n_flank": 20000}}))
    est = conjugate_memory_gb(20000, 100000)
    assert est > 100
    assert f"needs ≈ {est:.3g} GB" in str(ei.value) and "above the limit of 8 GB" in str(ei.value)


def test_the_memory_instrument_measures_a_known_allocation():
    """pipeline.qa.stage_memory (the bench behind the model: ``python -m pipeline.qa.stage_memory``) reads a
    child's peak RSS: a child that fills 300 MiB peaks at that plus the interpreter (≈ 10 MB), and
    its fitted line through exact points is exact. The caller holds 400 MiB more than the child
    needs: a child forked straight from it would inherit that high-water mark (the kernel keeps it
    across exec), so the reading must be the child's own."""
    import sys

    from pipeline.qa.stage_memory import fit_line, peak_rss

    ballast = bytearray(700 * 2**20)
    ballast[::4096] = b"x" * len(ballast[::4096])
    _, mb = peak_rss([sys.executable, "-c", "b = bytearray(300 * 2**20); b[::4096] = b'x' * len(b[::4096])"])
    assert 300 * 2**20 / 1e6 <= mb <= 300 * 2**20 / 1e6 + 60, mb
    del ballast
    a, b = fit_line([1.0, 2.0, 4.0], [3.5, 4.0, 5.0])
    assert (a, b) == pytest.approx((3.0, 0.5), abs=1e-12)


# ---------------------------------------------------------------------------- stage inputs
def test_stage_input_names_the_stage_that_writes_a_missing_file(tmp_path, case160):
    """The helper a stage's command line reads its inputs through (casefile.cli.stage_input)."""
    from casefile.cli import StageInputMissing, stage_input

    p = tmp_path / "cs_profile.json"
    with pytest.raises(StageInputMissing) as ei:
        stage_input(p, "profile", case160)
    assert isinstance(ei.value, FileNotFoundError)
    assert str(ei.value).startswith(f"{p} is missing: the 'profile' stage writes it")
    assert "make profile case=dca160" in str(ei.value)
    p.write_text("{}")
    assert stage_input(p, "profile", case160) == p


def test_a_design_searched_from_a_module_units_tooth_is_written_in_mm():
    """pipeline.optimise.search writes the design's [dca] in mm (the search works on the resolved case):
    a base file in module units must not pass its unit on to those numbers."""
    from pipeline.optimise.search import design_raw, make_problem

    problem = make_problem(in_module_units(BASE), "module.toml")
    raw = design_raw(problem, problem.x0, "d", {"mfg": {"root_fillet_mm": 0.02}}, "a design")
    c = load_case_dict(raw)
    for k in ("ha", "hf", "sp", "rho_a", "rho_f"):
        assert getattr(c.dca, k) == pytest.approx(getattr(problem.case.dca, k), abs=1e-6), k
