"""A gear scaled by k in every in-plane length: the case of the scale-invariance property.

Scaling the gear, the tooth, the clearances and every length tolerance by k (and keeping angles,
counts, materials and the face width) gives a geometrically similar gear: the same conjugate zones
(angles), CS radii and backlash times k, a mesh whose element counts follow (the mesh levels' sizes
follow the module, ``meshing.sizes.CALIBRATION_MODULE``), and, with the torque times k² (plane stress,
face width fixed: forces ∝ k, areas of the section ∝ k), the same stresses. ``tests/test_scale.py``
checks the first three for k = 0.5 and 2; ``python -m pipeline.studies.gallery scale`` the stresses (coarse FEA).
"""
from __future__ import annotations

import dataclasses

from casefile import Case, with_overrides

# every key that is a length (mm, or µm where the key says so): scaled by k
LENGTH_KEYS: dict[str, tuple[str, ...]] = {
    "gear": ("m", "t"),
    "dca": ("ha", "hf", "sp", "hla", "hlf", "rho_a", "rho_f", "root_fillet", "tip_round"),
    "conjugate": ("cover_tol_mm",),
    "cs_profile": ("c_tip", "fillet", "offset"),
    "backlash": ("contact_tol_um", "interference_tol_um"),
    "mesh": ("h_flank", "h_fillet", "h_tooth", "h_rim", "h_cs_max", "h_cam", "sag_um", "h_patch", "patch_radius",
             "patch_gap_um", "h_tip", "tip_core_radius", "tip_core_gap_um", "h_flank_core", "flank_core_radius",
             "flank_core_gap_um", "cs_outer_radius", "interference_tol_um"),
    "fea": ("max_penetration_um", "insert_tol_um"),
}
TORQUE_POWER = 2      # fea.torque scales with k² (face width fixed): the same stresses
FIXED = ("fea.face_width",)   # the out-of-plane length: kept (plane stress)


def scaled(case: Case, k: float, name: str | None = None) -> Case:
    """``case`` with every length of :data:`LENGTH_KEYS` times ``k`` and the torque times k² (a
    validated case named ``name``, default ``<name>_k<k>``). Zero lengths ("from the level") stay 0."""
    over: dict = {"name": name or f"{case.name}_k{k:g}".replace(".", "p")}
    for sec, keys in LENGTH_KEYS.items():
        part = getattr(case, sec)
        for key in keys:
            v = getattr(part, key)
            if v:
                over[f"{sec}.{key}"] = v * k
    over["fea.torque"] = case.fea.torque * k ** TORQUE_POWER
    return with_overrides(case, over)


def length_keys_complete(case: Case) -> list[str]:
    """Keys of the schema whose unit is a length but that :data:`LENGTH_KEYS` misses (a test keeps this
    empty): a field is a length when its rule names mm or µm as its unit."""
    import re

    missing = []
    for sec in LENGTH_KEYS | {"cam": ()}:
        for f in dataclasses.fields(getattr(case, sec)):
            if (re.search(r"\b(mm|µm)\b(?!/)", f.metadata.get("rule", "")) and f.name not in LENGTH_KEYS.get(sec, ())
                    and f"{sec}.{f.name}" not in FIXED):
                missing.append(f"{sec}.{f.name}")
    return missing
