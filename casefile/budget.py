"""What a case asks of the machine, bounded from the case alone, before any stage runs.

- Mesh size: every explicit element size of ``[mesh]`` (and ``[advanced.mesh]``) forces a number
  of triangles by itself: a curve of length L meshed at size ≤ h has at least L/h edges, each on at
  least one triangle; a region of area A whose elements are all ≤ h has at least A/(√3/4·h²)
  triangles (the equilateral triangle of side h is the largest one). Each bound uses one key alone,
  so it is a lower bound on the whole mesh whatever the other keys are. A case whose bound exceeds
  :data:`MAX_TRIANGLES` is refused before gmsh starts (gmsh would otherwise run until killed).
- Memory of the conjugate and backlash stages: their peak resident memory, measured against their
  sizes (``python -m pipeline.qa.stage_memory``; ``docs/benchmarks.md``, "Stage memory"), is
  a + b·cells for the conjugate stage (its seed grid of conjugate.n_flank × conjugate.n_wg cells is
  evaluated at once) and max(conjugate, c + d·pairs) for the backlash stage (zf·⌈360/step_deg⌉
  tooth pairs, both designs kept). A case whose estimate exceeds :data:`MAX_STAGE_GB` is refused
  before the stage starts (it would otherwise be killed after minutes, with no estimate).
- Torque: the flexspline rim (wall t, face width b, neutral radius r_m) yields in shear at
  T_y = 2π·r_m²·t·b·σ_y/√3 (thin-walled tube, von Mises shear yield σ_y/√3); a torque above it
  is refused.

Units: mm, N, MPa; torques in N·m.
"""
from __future__ import annotations

import math

from .schema import Case, CaseError

# The default level has ≈ 0.5 M triangles (FS + CS + cam), the fine one ≈ 1 M; the FEA needs ≈ 16 kB
# per triangle (P2: ≈ 4 DOFs per triangle, measured ≈ 4 kB per DOF), so the limit is ≈ 160 GB of FEA.
MAX_TRIANGLES = 10_000_000
KB_PER_TRIANGLE = 16.0
_EQ = math.sqrt(3.0) / 4.0

# Stage memory, measured on the reference machine (2 cores, the libraries of requirements.lock) by
# ``python -m pipeline.qa.stage_memory``: least-squares lines through the dca160 runs (docs/benchmarks.md,
# "Stage memory": within −3.5 … +6.5 % of every dca160 run, −1.7 … +1.5 % of the cosine-cam, dca_mfg
# and sharp-tooth runs; the four-arc cam's split grid is over-estimated by up to 38 %).
CONJ_BASE_MB = 131.7
CONJ_BYTES_PER_CELL = 89.2
BACKLASH_BASE_MB = 95.5
BACKLASH_BYTES_PER_PAIR = 562.7
#: the largest estimated peak accepted for one stage (GB): above the default mesh's FEA (7.2 GB, the
#: largest stage the tool runs by default); 300× the default grid's cells, a 0.0041° backlash step at zf = 160
MAX_STAGE_GB = 8.0


def _engaged_teeth(z: int, engagement_deg: float) -> float:
    """Teeth within ±engagement_deg of both major axes (at most z)."""
    return min(float(z), z * 4.0 * engagement_deg / 360.0)


def mesh_lower_bounds(case: Case) -> dict[str, float]:
    """Per explicit (non-zero) size key of ``[mesh]``: the triangles it forces alone (a lower bound)."""
    from conjugate.geometry.dca import DCAFlank   # the tooth geometry (imports no casefile module)

    mk, g = case.mesh, case.gear
    fl = DCAFlank.from_case(case)
    L = fl.length                                         # one flank, tip to root (mm)
    n_fs, n_cs = _engaged_teeth(g.zf, mk.engagement_deg), _engaged_teeth(g.zc, mk.engagement_deg)
    r_root, r_tip, r_bore = case.r_m + fl.y_root, case.r_m + fl.y_tip, case.r_m - g.t / 2.0
    r_out = mk.cs_outer_radius
    circles = (r_root, r_tip, r_bore, r_out, case.a)      # the large circles meshed at the sagitta size
    out: dict[str, float] = {}
    if mk.h_flank > 0:      # engaged flanks, both sides, FS and CS
        out["mesh.h_flank"] = 2.0 * L * (n_fs + n_cs) / mk.h_flank
    if mk.h_tooth > 0:      # the other flanks
        out["mesh.h_tooth"] = 2.0 * L * (g.zf - n_fs + g.zc - n_cs) / mk.h_tooth
    if mk.h_fillet > 0:     # engaged FS root fillets: half the radius times the corner's turn π/2 − θ_root
        out["mesh.h_fillet"] = n_fs * case.dca.root_fillet * max(0.0, math.pi / 2 - fl.theta_root) / mk.h_fillet
    if mk.h_rim > 0:        # FS rim between bore and root circle
        out["mesh.h_rim"] = math.pi * (r_root ** 2 - r_bore ** 2) / (_EQ * mk.h_rim ** 2)
    if mk.h_cs_max > 0:     # CS ring beyond the tooth-space bottoms
        r_b = case.a + fl.y_tip
        out["mesh.h_cs_max"] = math.pi * max(0.0, r_out ** 2 - r_b ** 2) / (_EQ * mk.h_cs_max ** 2)
    if mk.h_cam > 0:
        out["mesh.h_cam"] = math.pi * r_bore ** 2 / (_EQ * mk.h_cam ** 2)
    if mk.sag_um > 0:       # an arc of radius R at sagitta s: edges ≤ √(8·R·s)
        s = mk.sag_um * 1e-3
        out["mesh.sag_um"] = sum(2 * math.pi * R / math.sqrt(8.0 * R * s) for R in circles)
    if mk.h_patch > 0 and mk.patch_radius > 0:     # one tip-contact patch (a disc)
        out["mesh.h_patch"] = math.pi * mk.patch_radius ** 2 / (_EQ * mk.h_patch ** 2)
    if mk.h_tip > 0 and mk.tip_core_radius > 0:     # one tip core: the boundary across it
        out["mesh.h_tip"] = 2.0 * mk.tip_core_radius / mk.h_tip
    if mk.h_flank_core > 0 and mk.flank_core_radius > 0:
        out["mesh.h_flank_core"] = 2.0 * mk.flank_core_radius / mk.h_flank_core
    return out


# how each bound of mesh_lower_bounds falls with its size h: n ∝ h^-p (areas p = 2, sagitta p = 1/2)
_POWER = {"mesh.h_rim": 2.0, "mesh.h_cs_max": 2.0, "mesh.h_cam": 2.0, "mesh.h_patch": 2.0, "mesh.sag_um": 0.5}


def _up(x: float) -> str:
    """``x`` rounded up to 3 significant digits (a smallest accepted value)."""
    q = 10.0 ** (math.floor(math.log10(x)) - 2)
    return f"{math.ceil(x / q) * q:.6g}"


def _down(x: float) -> str:
    """``x`` rounded down to 3 significant digits (a largest accepted value)."""
    q = 10.0 ** (math.floor(math.log10(x)) - 2)
    return f"{math.floor(x / q) * q:.6g}"


def check_mesh_budget(case: Case, source: str = "") -> None:
    """Refuse a case whose explicit mesh sizes alone force more than :data:`MAX_TRIANGLES` triangles."""
    for key, n in mesh_lower_bounds(case).items():
        if n > MAX_TRIANGLES:
            section, name = key.split(".")
            h = getattr(case.mesh, name)
            gb = n * KB_PER_TRIANGLE / 1e6
            h_min = h * (n / MAX_TRIANGLES) ** (1.0 / _POWER.get(key, 1.0))
            raise CaseError(key, h,
                            f"this size alone forces at least {n:.3g} triangles (≈ {gb:.3g} GB for the FEA at "
                            f"≈ {KB_PER_TRIANGLE:g} kB per triangle), above the limit of {MAX_TRIANGLES:,} "
                            f"(the fine level has ≈ 1 M); use {key} >= {_up(h_min)}, or 0 for the level's", source)


def conjugate_memory_gb(n_flank: int, n_wg: int) -> float:
    """Estimated peak memory (GB) of the conjugate stage with these seed-grid sizes."""
    return (CONJ_BASE_MB * 1e6 + CONJ_BYTES_PER_CELL * n_flank * n_wg) / 1e9


def backlash_pairs(case: Case) -> int:
    """Tooth pairs of the backlash map: every FS tooth at every WG step of one turn."""
    return case.gear.zf * math.ceil(360.0 / case.backlash.step_deg)


def backlash_memory_gb(case: Case) -> float:
    """Estimated peak memory (GB) of the backlash stage (it solves the precise conjugate first)."""
    own = (BACKLASH_BASE_MB * 1e6 + BACKLASH_BYTES_PER_PAIR * backlash_pairs(case)) / 1e9
    return max(own, conjugate_memory_gb(case.conjugate.n_flank, case.conjugate.n_wg))


def check_stage_memory(case: Case, source: str = "") -> None:
    """Refuse seed-grid sizes or a backlash step whose stage would need more than :data:`MAX_STAGE_GB`."""
    cj = case.conjugate
    gb = conjugate_memory_gb(cj.n_flank, cj.n_wg)
    if gb > MAX_STAGE_GB:
        cells = (MAX_STAGE_GB * 1e9 - CONJ_BASE_MB * 1e6) / CONJ_BYTES_PER_CELL
        # name the size that is further above its default; suggest its largest value with the other kept
        f_wg, f_fl = cj.n_wg / 721.0, cj.n_flank / 400.0
        key, other = (("n_wg", "n_flank") if f_wg >= f_fl else ("n_flank", "n_wg"))
        lo = {"n_wg": 90, "n_flank": 50}
        best = int(cells // getattr(cj, other))
        if best < lo[key]:
            key, other = other, key
            best = int(cells // getattr(cj, other))
        raise CaseError(f"conjugate.{key}", getattr(cj, key),
                        f"with conjugate.{other} = {getattr(cj, other)} the conjugate stage needs ≈ {gb:.3g} GB "
                        f"(its seed grid of n_flank·n_wg = {cj.n_flank * cj.n_wg:.3g} cells at ≈ "
                        f"{CONJ_BYTES_PER_CELL:g} B each, plus {CONJ_BASE_MB:g} MB; measured, docs/benchmarks.md), "
                        f"above the limit of {MAX_STAGE_GB:g} GB; use conjugate.{key} <= {best} (n_flank·n_wg <= "
                        f"{cells:.3g}; the defaults 400 × 721 need {conjugate_memory_gb(400, 721):.2f} GB)", source)
    gb = backlash_memory_gb(case)
    if gb > MAX_STAGE_GB:
        pairs = (MAX_STAGE_GB * 1e9 - BACKLASH_BASE_MB * 1e6) / BACKLASH_BYTES_PER_PAIR
        step_min = 360.0 / math.floor(pairs / case.gear.zf)
        raise CaseError("backlash.step_deg", case.backlash.step_deg,
                        f"the backlash stage evaluates zf·360°/step = {backlash_pairs(case):.3g} tooth pairs, "
                        f"≈ {gb:.3g} GB at ≈ {BACKLASH_BYTES_PER_PAIR:g} B each (measured, docs/benchmarks.md), "
                        f"above the limit of {MAX_STAGE_GB:g} GB; use backlash.step_deg >= {_up(step_min)}", source)


def rim_yield_torque(case: Case) -> float:
    """Torque (N·m) at which the FS rim yields in shear: 2π·r_m²·t·b·σ_y/√3 / 1000."""
    f = case.fea
    return 2.0 * math.pi * case.r_m ** 2 * case.gear.t * f.face_width * f.yield_fs / math.sqrt(3.0) / 1000.0


def check_torque(case: Case, source: str = "") -> None:
    """Refuse an output torque above the rim's shear yield torque."""
    ty = rim_yield_torque(case)
    if case.fea.torque > ty:
        raise CaseError("fea.torque", case.fea.torque,
                        f"must not exceed the rim's shear yield torque 2π·r_m²·t·face_width·yield_fs/√3 = "
                        f"{ty:.4g} N·m (r_m = {case.r_m:.4g} mm, t = {case.gear.t} mm, face_width = "
                        f"{case.fea.face_width} mm, yield_fs = {case.fea.yield_fs} MPa); use fea.torque <= "
                        f"{_down(ty)}, or a wider fea.face_width", source)
