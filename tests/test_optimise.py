"""The design optimiser: a known optimum recovered, every constraint checked on the reference
result, a killed run resumed from its cache, bad [optimise] keys rejected."""
from __future__ import annotations

import copy
import dataclasses
import json
import math
import os
import signal
import subprocess
import sys
import time
import tomllib
from pathlib import Path

import numpy as np
import pytest

from casefile import CaseError, case_hash, load_case, load_case_dict
from pipeline.optimise.evaluate import evaluate, manufacturability
from pipeline.optimise.objective import constraints, score
from pipeline.optimise.search import make_problem, optimise, verification_settings

ROOT = Path(__file__).resolve().parent.parent
BASE = tomllib.loads((ROOT / "cases" / "dca160.toml").read_text())
PERMISSIVE = {"min_root_fillet": 0.005, "min_root_land": 0.005, "min_tip_thickness": 0.0,
              "min_tip_clearance": 0.0, "tip_round": 0.03}


def _fixed(raw: dict, free: dict) -> dict:
    """[optimise] ranges: the parameters in ``free`` get their ranges, the others are fixed at dca160's."""
    o = {k: [raw["dca"][k], raw["dca"][k]] for k in ("ha", "hf", "sp", "delta", "hla", "hlf", "rho_a", "rho_f")}
    o.update(free)
    return o


def _write(tmp: Path, raw: dict) -> Path:
    import tomli_w

    p = tmp / f"{raw['name']}.toml"
    p.write_text(tomli_w.dumps(raw))
    return p


def test_recovers_a_known_optimum(tmp_path, solutions):
    """dca160 with sp and ρa perturbed (+10 µm, +20 µm) and the objective "match dca160's precise
    zones" returns to dca160: both parameters within 0.01 µm (1000× below the perturbation; measured:
    exact at the 1 nm of the written design) and every zone bound within 1e-3° (measured 1e-8°)."""
    target = [list(z.phi1_deg) for z in solutions["precise"].zones if z.flank == "right"]
    raw = copy.deepcopy(BASE)
    raw["name"] = "recover"
    # the wider start tooth keeps no room for dca160's 0.02 mm root fillet (the loader refuses it, the
    # mesh stage could not build it); the search sets its own fillet, so the start gets one that fits
    raw["dca"].update(sp=0.62, rho_a=0.74, root_fillet=0.012)
    # the target is the sharp tooth's zones (``solutions``), so the search evaluates the sharp tooth
    # (optimise.tip_round = 0: no round, and the root fillet then does not enter the conjugate stage)
    raw["optimise"] = {**_fixed(BASE, {"sp": [0.59, 0.63], "rho_a": [0.70, 0.76]}), **PERMISSIVE,
                       "tip_round": 0.0, "objective": "zones", "target_zones": target, "popsize": 5,
                       "maxiter": 6, "polish_maxiter": 80}
    rep = optimise(_write(tmp_path, raw), tmp_path / "results", tmp_path, serial=True, progress=False)
    best = rep["best_params"]
    assert abs(best["sp"] - 0.61) < 1e-5, best
    assert abs(best["rho_a"] - 0.72) < 1e-5, best
    zb = np.array(rep["best"]["eval"]["zones_phi1_deg"])
    assert zb.shape == (2, 2) and np.abs(zb - np.array(target)).max() < 1e-3
    assert rep["best"]["feasible"]
    # the start was really off: its zones differ by far more than the tolerance
    zs = np.array(rep["start"]["eval"]["zones_phi1_deg"])
    assert np.abs(zs - np.array(target)).max() > 0.3
    assert (tmp_path / "recover_opt.toml").is_file()
    assert load_case(tmp_path / "recover_opt.toml").dca.sp == pytest.approx(best["sp"], abs=1e-6)
    for f in ("report.json", "report.md", "history.png", "design.png"):
        assert (tmp_path / "results" / "optimise" / "recover" / f).is_file()


LIMIT_KEY = {"root_fillet_mm": "min_root_fillet", "root_land_mm": "min_root_land",
             "tip_thickness_mm": "min_tip_thickness", "tip_clearance_mm": "min_tip_clearance"}


@pytest.fixture(scope="module")
def mfg():
    """The reference result cases/dca_mfg.toml, re-evaluated with its own (verification) settings."""
    raw = tomllib.loads((ROOT / "cases" / "dca_mfg.toml").read_text())
    case = load_case(ROOT / "cases" / "dca_mfg.toml")
    problem = make_problem(raw)
    ev = evaluate(case, verification_settings(problem)).to_dict()
    return case, problem, ev


def test_dca_mfg_meets_every_constraint(mfg):
    """Every constraint of the default [optimise] section holds on dca_mfg, and each check is live:
    a limit raised just past the measured value makes the design infeasible."""
    case, problem, ev = mfg
    o, m = case.optimise, case.gear.m
    assert o.min_root_fillet == pytest.approx(0.2 * m) and o.min_root_land == pytest.approx(0.1 * m)
    assert o.min_tip_thickness == pytest.approx(0.2 * m) and o.min_tip_clearance == pytest.approx(0.05 * m)
    cons = constraints(ev, o, m)
    assert set(cons) == {"root_fillet_mm", "root_land_mm", "tip_thickness_mm", "tip_clearance_mm", "min_gap_um",
                         "tip_flat_mm", "tip_round_above_A_mm"}
    bad = {k: r for k, r in cons.items() if r["violation"] > 0}
    assert not bad, bad
    assert score(ev, o, m)[1]
    for k, key in LIMIT_KEY.items():
        o2 = dataclasses.replace(o, **{key: cons[k]["value"] * 1.001 + 1e-9})
        assert constraints(ev, o2, m)[k]["violation"] > 0 and not score(ev, o2, m)[1], k
    # the case file carries the fillet the rule chose (floored to 1 nm) and the tip round
    assert o.min_root_fillet <= case.dca.root_fillet <= ev["mfg"]["root_fillet_mm"] + 1e-12
    assert case.dca.tip_round == pytest.approx(o.tip_round)


def test_dca_mfg_geometry_independently(mfg):
    """The FS ring of dca_mfg as the mesher builds it (meshing.fs_geometry: its own fillet and tip-round
    construction): the fillet fits, the root land and the tip thickness meet their limits."""
    from meshing.fs_geometry import fs_tooth

    case, _, _ = mfg
    o = case.optimise
    ft = fs_tooth(case)                                    # raises CaseError if fillet or round do not fit
    land = 2 * ft.r_root * (math.pi / case.gear.zf - ft.root_half_angle)
    assert land >= o.min_root_land - 1e-12
    sharp = fs_tooth(dataclasses.replace(case, dca=dataclasses.replace(case.dca, tip_round=0.0)))
    assert 2 * sharp.r_tip * sharp.tip_half_angle >= o.min_tip_thickness
    assert ft.tip_half_angle > 0                           # a tip flat is left beside the rounds


def test_interference_and_tip_round_checks_are_live(mfg):
    """The checks whose limit is not a key. Interference: the plain least-squares chain of dca_mfg's
    points cuts some of them (negative deviation), and the evaluation's continuous check on that chain
    finds the overlap and the constraint rejects it; the "lsq" design the stages build from it (moved
    clear by its deepest cut, ``cs_profile.build_profile``) is accepted. A tip round too large to fit
    is caught."""
    from conjugate.profile.build import build_profile, fit_input
    from pipeline.optimise.evaluate import as_designed, backlash_step
    from conjugate.envelope.solver import solve
    from conjugate.profile.toothspace import CSToothSpace

    case, problem, ev = mfg
    o, m, st = case.optimise, case.gear.m, problem.settings
    lsq = dataclasses.replace(case, cs_profile=dataclasses.replace(case.cs_profile, fit="lsq"))
    ev_lsq = evaluate(lsq, st).to_dict()
    assert ev_lsq["ok"] and constraints(ev_lsq, o, m)["min_gap_um"]["violation"] == 0
    designed = as_designed(lsq, st, ev_lsq["mfg"]["root_fillet_mm"])
    grids = dataclasses.replace(designed.conjugate, n_flank=st.n_flank, n_wg=st.n_wg, zone_tol_deg=st.zone_tol_deg)
    fr, _ = build_profile(designed, "precise", *fit_input(solve(dataclasses.replace(designed, conjugate=grids),
                                                                "precise")))
    assert fr.lsq_deviation_um.min() < -o.max_interference_um       # the plain chain cuts conjugate points
    plain = CSToothSpace.from_case(designed, fr.lsq, "precise")
    _, qc = backlash_step(designed, plain, ev_lsq["zones_phi1_deg"], st, ev_lsq["mfg"]["root_fillet_mm"])
    assert qc.min_um <= fr.lsq_deviation_um.min() + 1e-6               # the check finds at least that cut
    assert constraints({**ev_lsq, "min_gap_um": qc.min_um}, o, m)["min_gap_um"]["violation"] > 0
    big = manufacturability(case, dataclasses.replace(problem.settings, tip_round=0.6))
    ev_big = {**ev, "mfg": big}
    c = constraints(ev_big, dataclasses.replace(o, tip_round=0.6), m)
    assert c["tip_flat_mm"]["violation"] > 0 or c["tip_round_above_A_mm"]["violation"] > 0


def _tiny(tmp_path: Path) -> Path:
    raw = copy.deepcopy(BASE)
    raw["name"] = "tiny"
    raw["optimise"] = {**_fixed(BASE, {"sp": [0.60, 0.62]}), **PERMISSIVE, "objective": "contact",
                       "popsize": 5, "maxiter": 3, "polish_maxiter": 8, "seed": 3}
    return _write(tmp_path, raw)


def test_killed_run_resumes_from_its_cache(tmp_path):
    """A run killed (SIGKILL) after some evaluations is resumed: the rerun replays them from the cache
    in the same order (the search is deterministic) and computes only the rest; a third run computes
    nothing and gives the same design."""
    case = _tiny(tmp_path)
    cache = tmp_path / "results" / "optimise" / "tiny" / "evaluations.jsonl"
    env = {**os.environ, "PYTHONPATH": str(ROOT), "OMP_NUM_THREADS": "1"}
    proc = subprocess.Popen([sys.executable, "-m", "pipeline.optimise.search", str(case), "--serial", "--results",
                             str(tmp_path / "results"), "--cases", str(tmp_path)], env=env,
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    try:
        t0 = time.time()
        while time.time() - t0 < 300:
            if cache.is_file() and len(cache.read_text().splitlines()) >= 6:
                break
            if proc.poll() is not None:
                pytest.fail("the run finished before it could be killed")
            time.sleep(0.2)
        proc.send_signal(signal.SIGKILL)
        proc.wait(timeout=30)
    finally:
        if proc.poll() is None:
            proc.kill()
    killed = [json.loads(ln) for ln in cache.read_text().splitlines() if ln.strip().endswith("}")]
    assert 6 <= len(killed) < 40
    assert not (tmp_path / "tiny_opt.toml").exists()
    rep = optimise(case, tmp_path / "results", tmp_path, serial=True, progress=False)
    s = rep["search"]
    assert s["cache_entries_at_start"] == len(killed)
    assert s["from_cache"] >= len(killed) and s["computed"] == s["evaluations"] - s["from_cache"]
    # the designs in the order the rerun first met them: the killed run's, from its cache, first
    seen, order = set(), []
    for h in rep["history"]:
        if tuple(h["x"]) not in seen:
            seen.add(tuple(h["x"]))
            order.append(h)
    assert [h["x"] for h in order[:len(killed)]] == [k["x"] for k in killed]
    assert all(h["cached"] for h in order[:len(killed)])
    assert not any(h["cached"] for h in order[len(killed):])
    rep2 = optimise(case, tmp_path / "results", tmp_path, serial=True, progress=False)
    assert rep2["search"]["computed"] == 0
    assert rep2["best_params"] == rep["best_params"]


def test_dask_and_serial_give_the_same_search(tmp_path):
    """The same search on a one-worker LocalCluster and in-process: identical evaluations and result."""
    from distributed import Client, LocalCluster

    case = _tiny(tmp_path)
    raw = tomllib.loads(case.read_text())
    raw["optimise"].update(maxiter=1, polish_maxiter=0)
    case = _write(tmp_path, raw)
    a = optimise(case, tmp_path / "a", tmp_path, serial=True, progress=False)
    with LocalCluster(n_workers=1, threads_per_worker=1, processes=True, host="127.0.0.1",
                      dashboard_address=None) as cl, Client(cl) as client:
        b = optimise(case, tmp_path / "b", tmp_path, client=client, progress=False)
    assert b["search"]["computed"] == a["search"]["computed"] > 0
    assert [h["x"] for h in a["history"]] == [h["x"] for h in b["history"]]
    assert [h["j"] for h in a["history"]] == [h["j"] for h in b["history"]]
    assert a["best_params"] == b["best_params"]


@pytest.mark.parametrize("section, needle", [
    ({"objective": "zones"}, "optimise.target_zones"),
    ({"sp": [0.7, 0.6]}, "optimise.sp"),
    ({"objective": "speed"}, "optimise.objective"),
    ({"popsize": 2}, "optimise.popsize"),
    ({"bogus": 1}, "optimise.bogus"),
    ({"root_fillet_max": 0.01}, "optimise.root_fillet_max"),
    ({"target_zones": [[3.0, 2.0]]}, "optimise.target_zones"),
])
def test_bad_optimise_keys_are_rejected(section, needle):
    """Each bad [optimise] value stops before any evaluation with the key in the message."""
    raw = copy.deepcopy(BASE)
    raw["optimise"] = section
    with pytest.raises(CaseError, match=needle.replace(".", r"\.")):
        make_problem(raw)


def test_optional_section_keeps_the_case_hash():
    """A case without [optimise] resolves to optimise = None and the absent section is left out of
    the resolved dict that the hash is taken of (so results and study caches of existing cases keep
    their hash); with the section the hash moves."""
    from casefile.schema import case_to_dict

    a = load_case_dict(copy.deepcopy(BASE))
    assert a.optimise is None and "optimise" not in case_to_dict(a)
    raw = copy.deepcopy(BASE)
    raw["optimise"] = {}
    b = load_case_dict(raw)
    assert b.optimise is not None and case_hash(b) != case_hash(a)
    assert b.optimise.ha == pytest.approx((0.6 * 0.3175, 1.1 * 0.3175))


def test_cache_key_ignores_the_objective_and_search_settings():
    """Evaluations are reusable across objectives and search settings, not across evaluation settings."""
    from pipeline.optimise.search import Cache

    raw = copy.deepcopy(BASE)
    raw["optimise"] = {"objective": "contact"}
    p1 = make_problem(raw)
    raw["optimise"] = {"objective": "backlash", "popsize": 20, "seed": 9, "min_tip_thickness": 0.1}
    p2 = make_problem(raw)
    raw["optimise"] = {"n_flank": 300}
    p3 = make_problem(raw)
    k = [Cache(Path("/nonexistent"), p.fingerprint()).key(p1.x0) for p in (p1, p2, p3)]
    assert k[0] == k[1] != k[2]
