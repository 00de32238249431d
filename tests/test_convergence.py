"""pipeline.convergence on synthetic summaries whose answers are known by construction."""
import numpy as np

from pipeline.convergence import convergence, level_row, markdown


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
    from pipeline.convergence import hertz_half_width_um

    assert np.isclose(hertz_half_width_um(100.0, 2 * 10 / (np.pi * 0.01), 10.0), 10.0)
