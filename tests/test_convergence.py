"""pipeline.studies.convergence on synthetic summaries whose answers are known by construction."""
import numpy as np

from pipeline.studies.convergence import convergence, level_row, markdown


def _summary(scale: float, loaded: int, z: int = 8) -> dict:
    """A load-step summary: tooth `loaded` (and its opposite) carries the most force; root σ1 of
    tooth k is (100 + 10 k)·scale, FS max von Mises 500·scale."""
    f = np.ones(z)
    f[loaded] = f[loaded + z // 2] = 5.0
    s1 = [(100.0 + 10 * (k % (z // 2))) * scale for k in range(z)]
    return {"model": {"mesh_stats": {"dofs": 1000}, "face_width_mm": 10.0}, "timings_s": {"total_s": 1.0},
            "steps": {"load": {"metrics": {"torsional_stiffness_nm_per_arcmin": 30.0 * scale, "detail": {
                "fs_max_von_mises": {"von_mises_MPa": 500.0 * scale},
                "root_fillet": {"max_principal_MPa": s1, "von_mises_MPa": [0.9 * v for v in s1]},
                "contact": {"pair_force_N": f.tolist(), "pair_peak_pressure_MPa": (200.0 * scale * f / 5.0).tolist(),
                            "loaded_pairs": 4}}}}}}


def test_relative_changes_and_fixed_pair():
    rows = {"precise": {"coarse": level_row(_summary(1.10, 1)), "default": level_row(_summary(1.01, 2)),
                        "fine": level_row(_summary(1.00, 3))}}
    c = convergence(rows)["designs"]["precise"]
    assert c["fixed_pair_tooth"] == 3
    ch = c["changes"]["default->fine"]
    assert np.isclose(ch["fs_vm_max_mpa"], 1.00 / 1.01 - 1)
    # fixed pair (tooth 3): (100 + 30)·scale at every level → the pure scale change
    assert np.isclose(ch["root_s1_fixed_pair_mpa"], 1.00 / 1.01 - 1)
    # each mesh's own most loaded pair moved from tooth 2 to 3: a 30 % "change" that is not convergence
    assert np.isclose(ch["most_loaded_root_s1_mpa"], 130.0 / (120.0 * 1.01) - 1)
    assert c["meets_criterion"] == {"fs_vm_max": True, "fs_root_fillet_vm_max": True,
                                    "root_stress_most_loaded_fixed_pair": True}
    assert "NOT met" not in markdown(convergence(rows))


def test_criterion_fails_beyond_two_percent():
    rows = {"approximate": {"default": level_row(_summary(1.03, 1)), "fine": level_row(_summary(1.0, 1))}}
    c = convergence(rows)["designs"]["approximate"]
    assert c["meets_criterion"] == {"fs_vm_max": False, "fs_root_fillet_vm_max": False,
                                    "root_stress_most_loaded_fixed_pair": False}
    assert "NOT met" in markdown(convergence(rows))


def test_hertz_half_width():
    """b = 2F/(π p0 b_w): 100 N over 10 mm at p0 = 2·10/(π·0.01) MPa gives b = 10 µm."""
    from pipeline.studies.convergence import hertz_half_width_um

    assert np.isclose(hertz_half_width_um(100.0, 2 * 10 / (np.pi * 0.01), 10.0), 10.0)


def _claim_row(body: float, root: float, cv: float) -> dict:
    return {"load_fs_body_vm_max_mpa": body, "main_root_s1_mean_mpa": root, "main_peak_pressure_cv": cv}


def test_claim_convergence_verdicts_on_every_mesh():
    """Each claim is judged on every level; converged = same verdict on default and fine and each
    design's metric within 5 % (here: 1 %); a verdict that flips on the fine mesh is not converged."""
    from pipeline.studies.convergence import claim_convergence

    a = {"default": _claim_row(500.0, 320.0, 0.40), "fine": _claim_row(505.0, 323.2, 0.404)}
    p = {"default": _claim_row(300.0, 308.0, 0.20), "fine": _claim_row(303.0, 311.08, 0.202)}
    c = claim_convergence({"approximate": a, "precise": p})
    for key in ("load_fs_body_vm_max_mpa", "main_root_s1_mean_mpa", "main_peak_pressure_cv"):
        assert c[key]["verdicts"] == {"default": "agrees", "fine": "agrees"}
        assert np.isclose(c[key]["change_default_fine"]["approximate"], 0.01)
        assert c[key]["status"].startswith("converged")
    p["fine"] = _claim_row(420.0, 330.0, 0.202)    # body −17 % (direction only), root +7 % and higher
    c = claim_convergence({"approximate": a, "precise": p})
    assert c["load_fs_body_vm_max_mpa"]["status"].startswith("not converged: verdict 'agrees' on default")
    assert c["main_root_s1_mean_mpa"]["verdicts"]["fine"] == "disagrees"
    assert c["main_peak_pressure_cv"]["status"].startswith("converged")
    p["fine"] = _claim_row(280.0, 308.0, 0.20)     # body −7 %: verdict kept, metric moved beyond 5 %
    c = claim_convergence({"approximate": a, "precise": p})
    assert c["load_fs_body_vm_max_mpa"]["status"].startswith("verdict stable, metric not converged")
    only_default = claim_convergence({"approximate": {"default": a["default"]}, "precise": {"default": p["default"]}})
    assert only_default["main_root_s1_mean_mpa"]["status"].startswith("not assessed")


def test_claim_status_reaches_the_comparison_of_the_same_case_only(tmp_path):
    """A mesh-level study's claim status is shown for its base case; the variants' cases (another
    name, level and design) key equal to the base; a changed case gets "not assessed"."""
    import json
    from pathlib import Path

    from casefile import load_case, with_overrides
    from casefile.schema import case_to_dict
    from pipeline.report.compare import compare
    from pipeline.studies.convergence import case_key, claim_status

    root = Path(__file__).resolve().parent.parent
    case = load_case(root / "cases" / "dca160.toml")
    varied = ["mesh.level", "conjugate.methods"]
    variant = case_to_dict(with_overrides(case, {"mesh.level": "fine", "conjugate.methods": ["precise"]}))
    variant["name"] = "mesh_convergence-005"
    assert case_key(variant, varied) == case_key(case_to_dict(case), varied)
    assert case_key(variant, varied) != case_key(case_to_dict(with_overrides(case, {"fea.torque": 30.0})), varied)

    assert claim_status(tmp_path, case) == {}
    study = tmp_path / "studies" / "mesh_convergence"
    study.mkdir(parents=True)
    claims = {k: {"status": f"converged ({k})"} for k in
              ("load_fs_body_vm_max_mpa", "main_root_s1_mean_mpa", "main_peak_pressure_cv")}
    (study / "convergence.json").write_text(json.dumps(
        {"base": "dca160", "varied": varied, "case_key": case_key(variant, varied), "claims": claims}))
    st = claim_status(tmp_path, case)
    assert st["main_root_s1_mean_mpa"] == "converged (main_root_s1_mean_mpa) [study mesh_convergence]"
    assert [c["convergence"] for c in compare(tmp_path, case)["claims"]] == list(st.values())
    other = with_overrides(case, {"fea.torque": 30.0})
    assert all(v.startswith("not assessed (study mesh_convergence ran on another version")
               for v in claim_status(tmp_path, other).values())
