"""The case schema: sections as frozen dataclasses, each field with its rule.

Units: millimetres and degrees throughout (N and N·m for loads, MPa for
moduli). A field's metadata holds its rule: ``kind`` (python type accepted),
``check`` (predicate on the value), ``rule`` (the text shown when it fails) and
``default`` (absent = required). Defaults written as ``"0.3*m"`` are resolved
against the module after loading, so the resolved case always holds numbers.
"""
from __future__ import annotations

import dataclasses
import hashlib
import json
import math
from dataclasses import dataclass, field
from functools import cached_property
from typing import Any


class CaseError(ValueError):
    """A case file breaks a rule. The message names key, value and rule."""

    def __init__(self, key: str, value: Any, rule: str, source: str = ""):
        self.key, self.value, self.rule, self.source = key, value, rule, source
        where = f"{source}: " if source else ""
        super().__init__(f"{where}case key '{key}' = {value!r}: {rule}")


class CaseFileError(CaseError):
    """The case file itself cannot be read as a case (missing, a directory, binary, empty, not TOML).

    ``key`` is ``"case file"``, ``value`` the path; the message names the file, what is wrong
    with it and what to do."""

    def __init__(self, path: Any, problem: str, remedy: str):
        self.key, self.value, self.source = "case file", str(path), str(path)
        self.rule = f"{problem}; {remedy}"
        ValueError.__init__(self, f"case file '{path}': {self.rule}")


REQUIRED = object()
#: a default the loader computes from the rest of the case (``metadata["default_doc"]`` says how)
AUTO = "auto"


def _f(kind: type, rule: str, check=lambda v: True, default: Any = REQUIRED, doc: str = "",
       default_doc: str = ""):
    md = {"kind": kind, "rule": rule, "check": check, "doc": doc}
    if default_doc:
        md["default_doc"] = default_doc
    if default is REQUIRED:
        return field(metadata=md)
    md["default"] = default
    return field(default=default, metadata=md)


_pos = lambda v: v > 0  # noqa: E731
_nonneg = lambda v: v >= 0  # noqa: E731


@dataclass(frozen=True)
class Gear:
    """Gear pair and wave generator (mm)."""

    m: float = _f(float, "must be > 0 (module, mm)", _pos)
    zf: int = _f(int, "must be an integer >= 20 (flexspline teeth)", lambda v: v >= 20)
    zc: int = _f(int, "must be an integer > zf (circular spline teeth)", lambda v: v >= 20)
    w0_star: float = _f(float, "must be > 0 (radial deformation coefficient, a = r_m + w0*·m)", _pos)
    t: float = _f(float, "must be > 0 (rim thickness under the teeth, mm)", _pos)

    @property
    def r_p(self) -> float:
        """FS pitch radius m·zf/2 (mm)."""
        return self.m * self.zf / 2.0


@dataclass(frozen=True)
class DCA:
    """Double-circular-arc flexspline tooth in the tooth frame S1 (mm, deg; ``docs/tooth.md``).

    The file may give the lengths in module units (``units = "module"``); the resolved case holds mm."""

    ha: float = _f(float, "must be > 0 (addendum, mm)", _pos)
    hf: float = _f(float, "must be > 0 (dedendum, mm)", _pos)
    sp: float = _f(float, "must be > 0 (tooth thickness on the pitch line, mm)", _pos)
    delta: float = _f(float, "must lie in [0, 45) degrees (common tangent inclination)",
                      lambda v: 0 <= v < 45)
    hla: float = _f(float, "must be >= 0 (pitch point to convex tangent point A, mm)", _nonneg)
    hlf: float = _f(float, "must be >= 0 (pitch point to concave tangent point F, mm)", _nonneg)
    rho_a: float = _f(float, "must be > 0 (convex arc radius, mm)", _pos)
    rho_f: float = _f(float, "must be > 0 (concave arc radius, mm)", _pos)
    root_fillet: float | str = _f(float, "must be > 0 (FS root fillet radius, mm; with a tip round also in the "
                                  "conjugate stage)",
                                  _pos, default="0.3*m")
    tip_round: float = _f(float, "must be >= 0 (FS tip round radius, mm; 0: the sharp tip corner of the DCA "
                          "tooth; > 0: the rounded tooth in every stage)", _nonneg, default=0.0)


# [dca] units = "mm" | "module": the file's unit of the [dca] lengths (every key below; delta is in
# degrees). The loader multiplies them by gear.m once, so the resolved case (and every stage) holds mm.
DCA_UNITS = ("mm", "module")
#: keys a file may hold in a section that are no field of the resolved case (the loader consumes them)
FILE_ONLY_KEYS = {"dca": ("units",)}
DCA_LENGTH_KEYS = ("ha", "hf", "sp", "hla", "hlf", "rho_a", "rho_f", "root_fillet", "tip_round")
DCA_UNITS_RULE = ("must be 'mm' (every [dca] length in millimetres) or 'module' (every [dca] length a multiple "
                  "of the module gear.m; delta stays in degrees)")

CAM_SHAPES = ("ellipse", "cosine", "four_arc", "fourier")


@dataclass(frozen=True)
class Cam:
    """Wave-generator cam: the shape of the deformed neutral curve (``docs/cams.md``).

    The major-axis deformation is w0 = gear.w0_star·m for every shape; inextensibility (the curve's
    length is 2π·r_m) fixes each shape's free size parameter.
    """

    shape: str = _f(str, "must be 'ellipse', 'cosine', 'four_arc' or 'fourier' (neutral-curve shape)",
                    lambda v: v in CAM_SHAPES, default="ellipse")
    join_deg: float = _f(float, "must lie in (0, 90) degrees (four_arc: normal angle of the arc joins from the "
                         "major axis)", lambda v: 0 < v < 90, default=40.0)
    fourier: tuple = _f(list, "must be a non-empty list of at most 12 numbers (fourier: amplitudes c_k of "
                        "cos 2kφ, k = 1…n, in units of w0 = w0*·m)",
                        lambda v: 0 < len(v) <= 12 and all(isinstance(c, (int, float)) and not isinstance(c, bool)
                                                           and math.isfinite(c) for c in v),
                        default=(1.0,))
    max_bending_ratio: float = _f(float, "must lie in (0, 1] (largest rim bending stress E·t/2·|Δκ| accepted, "
                                  "as a fraction of fea.yield_fs)", lambda v: 0 < v <= 1, default=0.5)


@dataclass(frozen=True)
class Conjugate:
    """Settings of the conjugate solver."""

    methods: tuple = _f(list, "must be a non-empty list of 'precise' / 'approximate', no repeats",
                        lambda v: len(v) > 0 and len(set(v)) == len(v)
                        and all(x in ("precise", "approximate") for x in v),
                        default=("precise", "approximate"))
    n_flank: int = _f(int, "must be an integer in [50, 20000] (flank samples for the seed grid and CSV)",
                      lambda v: 50 <= v <= 20000, default=400)
    n_wg: int = _f(int, "must be an integer in [90, 100000] (WG-angle samples over [-90°, 90°] for seeding)",
                   lambda v: 90 <= v <= 100000, default=721)
    zone_tol_deg: float = _f(float, "must lie in (0, 0.01] degrees (zone-bound accuracy)",
                             lambda v: 0 < v <= 0.01, default=1e-6)
    cover_tol_mm: float = _f(float, "must lie in (0, 1e-4] mm (depth at which a point counts as covered)",
                             lambda v: 0 < v <= 1e-4, default=1e-9)
    approx_deformation: str = _f(str, "must be 'ellipse' (w = r(φ) − r_m) or 'cos2' (w = w0·cos 2φ)",
                                 lambda v: v in ("ellipse", "cos2"), default="ellipse")


@dataclass(frozen=True)
class CSProfile:
    """Circular-spline tooth-space construction around the fitted flanks (mm)."""

    c_tip: float | str = _f(float, "must be > 0 (radial tip/root clearance to the FS at the major axis, mm)",
                            _pos, default="0.05*m")
    fillet: float | str = _f(float, "must be > 0 (CS fillet radius at tooth-space bottom and tip, mm)",
                             _pos, default="0.1*m")
    fit: str = _f(str, "must be 'clearance' (least squares with no conjugate point cut, backlash >= 0 at "
                  "the points) or 'lsq' (plain least squares)", lambda v: v in ("clearance", "lsq"),
                  default="clearance")
    offset: float = _f(float, "must be >= 0 (the fitted CS flank moved along its normal into the CS material, "
                       "i.e. added backlash, mm; a tolerance study's key)", _nonneg, default=0.0)


@dataclass(frozen=True)
class Backlash:
    """No-load backlash simulation through the wave-generator cycle."""

    step_deg: float = _f(float, "must lie in (0, 10] degrees (WG-angle step)", lambda v: 0 < v <= 10,
                         default=0.25)
    contact_tol_um: float = _f(float, "must be > 0 (a pair is 'in contact' within this backlash, µm)",
                               _pos, default=0.1)
    interference_tol_um: float = _f(float, "must lie in [0, 0.1] µm (overlap below this depth counts as "
                                    "numerical contact, not interference, in the map's marking)",
                                    lambda v: 0 <= v <= 0.1, default=0.001)


@dataclass(frozen=True)
class FEA:
    """Contact FEA of the assembled gear pair (``docs/fe_model.md``); MPa, mm, N·m, µm."""

    E_fs: float = _f(float, "must be > 0 (flexspline Young's modulus, MPa)", _pos, default=206000.0)
    nu_fs: float = _f(float, "must lie in [0, 0.5) (flexspline Poisson ratio)",
                      lambda v: 0 <= v < 0.5, default=0.3)
    yield_fs: float = _f(float, "must be > 0 (flexspline yield strength, MPa)", _pos, default=835.0)
    E_cs: float = _f(float, "must be > 0 (circular spline Young's modulus, MPa)", _pos, default=206000.0)
    nu_cs: float = _f(float, "must lie in [0, 0.5) (circular spline Poisson ratio)",
                      lambda v: 0 <= v < 0.5, default=0.3)
    face_width: float = _f(float, "must be > 0 (face width = plane-stress thickness, mm)", _pos,
                           default=10.0)
    torque: float = _f(float, "must be >= 0 (output torque on the CS, N·m)", _nonneg, default=20.0)
    cs_model: str = _f(str, "must be 'elastic' or 'rigid' (circular spline model)",
                       lambda v: v in ("elastic", "rigid"), default="elastic")
    max_penetration_um: float = _f(float, "must lie in (0, 1] µm (max contact penetration at convergence)",
                                   lambda v: 0 < v <= 1, default=0.05)
    pressure_rtol: float = _f(float, "must lie in (0, 0.5] (flank contact: pressure error E*·δ/h of the "
                              "penetration left at convergence, relative to the peak pressure)",
                              lambda v: 0 < v <= 0.5, default=0.01)
    # one increment each by default: frictionless linear elasticity is path-independent up to the
    # contact tolerance (coarse dca160: 1 vs 4 cam-growth increments agree to 1e-9; 1 vs 2 torque
    # increments move FS von Mises by <= 0.7 % and contact pressures by <= 3.5 %, the slack that
    # max_penetration_um = 0.05 leaves), and a failed increment is cut back automatically
    assembly_increments: int = _f(int, "must be an integer in [1, 200] (cam-growth increments)",
                                  lambda v: 1 <= v <= 200, default=1)
    load_increments: int = _f(int, "must be an integer in [1, 200] (torque increments)",
                              lambda v: 1 <= v <= 200, default=1)
    newton_rtol: float = _f(float, "must lie in (0, 1e-3] (Newton force-residual tolerance, relative)",
                            lambda v: 0 < v <= 1e-3, default=1e-8)
    newton_max_iter: int = _f(int, "must be an integer in [2, 200] (Newton iterations per increment)",
                              lambda v: 2 <= v <= 200, default=30)
    max_cutbacks: int = _f(int, "must be an integer in [0, 10] (increment halvings before a step fails)",
                           lambda v: 0 <= v <= 10, default=4)
    penalty_factor: float = _f(float, "must lie in [0.01, 1e6] (initial contact penalty = factor·E/L; "
                               "L = r_m on the bore, m on the flanks; raised ×10 when Uzawa stalls)",
                               lambda v: 0.01 <= v <= 1e6, default=1.0)
    insert_tol_um: float = _f(float, "must be >= 0 (FS–CS interference accepted at axial insertion, µm)",
                              _nonneg, default=5.0)
    symmetry: str = _f(str, "must be 'auto' (solve on one half when the mesh, the cam and the tooth counts are "
                       "symmetric under the half turn, mesh.symmetry = 'half') or 'off' (solve the whole ring)",
                       lambda v: v in ("auto", "off"), default="auto")
    kinematics: str = _f(str, "must be 'nonlinear' (large rotations, small strains: total Lagrangian, "
                         "Green–Lagrange strain, St Venant–Kirchhoff) or 'linear' (infinitesimal strain, "
                         "kept for comparison: it misplaces the rim on the cam by micrometres)",
                         lambda v: v in ("nonlinear", "linear"), default="nonlinear")


_size = lambda v: v >= 0  # noqa: E731


@dataclass(frozen=True)
class Mesh:
    """gmsh meshes of the FS, CS and cam (mm, degrees). Sizes 0 mean "from ``level``"."""

    level: str = _f(str, "must be 'coarse', 'default' or 'fine' (mesh size level)",
                    lambda v: v in ("coarse", "default", "fine"), default="default")
    symmetry: str = _f(str, "must be 'auto' ('half' when zf and zc are even and the cam is point-symmetric, "
                       "else 'full'), 'half' (mesh one half of each ring and add its copy turned by 180°: a "
                       "point-symmetric mesh the FEA solves on one half; zf and zc even) or 'full' (mesh the "
                       "whole rings)", lambda v: v in ("auto", "half", "full"), default="auto")
    engagement_deg: float = _f(float, "must lie in (0, 90] degrees (half-width of the fine sectors "
                               "around both major axes)", lambda v: 0 < v <= 90, default=60.0)
    h_flank: float = _f(float, "must be >= 0 (element size on engaged flanks, mm; 0: from level)", _size,
                        default=0.0)
    h_fillet: float = _f(float, "must be >= 0 (element size on engaged root fillets, mm; 0: from level)",
                         _size, default=0.0)
    h_tooth: float = _f(float, "must be >= 0 (element size on the other teeth, mm; 0: from level)", _size,
                        default=0.0)
    h_rim: float = _f(float, "must be >= 0 (largest element in the FS, mm; 0: from level; "
                      "capped at t/4)", _size, default=0.0)
    h_cs_max: float = _f(float, "must be >= 0 (largest element in the CS, mm; 0: from level)", _size,
                         default=0.0)
    h_cam: float = _f(float, "must be >= 0 (element size of the cam, mm; 0: from level)", _size,
                      default=0.0)
    sag_um: float = _f(float, "must be >= 0 (largest chord sagitta on any arc, µm; 0: from level)",
                       _size, default=0.0)
    h_patch: float = _f(float, "must be >= 0 (element size in the tip-contact patches, mm; 0: from level)",
                        _size, default=0.0)
    patch_radius: float = _f(float, "must be >= 0 (radius of the tip-contact patches, mm; 0: no patches)",
                             _nonneg, default=0.03)
    patch_gap_um: float = _f(float, "must be > 0 (an FS tip this close to the CS at assembly, µm, gets a "
                             "contact patch)", _pos, default=30.0)
    h_tip: float = _f(float, "must be >= 0 (element size on the surface of the resolved tip-contact cores, "
                      "mm; 0: from level)", _size, default=0.0)
    tip_core_radius: float = _f(float, "must be >= 0 (radius of the resolved tip-contact cores, mm; 0: none)",
                                _nonneg, default=0.012)
    tip_core_gap_um: float = _f(float, "must be > 0 (an FS tip this close to the CS at assembly, µm, gets a "
                                "resolved contact core)", _pos, default=3.0)
    h_flank_core: float = _f(float, "must be >= 0 (element size on the surface of the resolved flank-contact "
                             "cores, mm; 0: from level)", _size, default=0.0)
    flank_core_radius: float = _f(float, "must be >= 0 (radius of the resolved flank-contact cores, mm; 0: none)",
                                  _nonneg, default=0.03)
    flank_core_gap_um: float = _f(float, "must be > 0 (an FS flank this close to the CS at assembly, µm, gets a "
                                  "resolved contact core about its closest point)", _pos, default=3.0)
    cs_outer_radius: float | str = _f(float, "must be > 0 (outer radius of the circular spline, mm)", _pos,
                                      default=AUTO, default_doc="r_bottom + max(r_p/4, 5·t)")
    interference_tol_um: float = _f(float, "must be > 0 (largest FS–CS overlap at assembly accepted, µm)",
                                    _pos, default=1.0)
    min_angle_deg: float = _f(float, "must lie in (0, 60) degrees (quality: smallest triangle angle "
                              "accepted)", lambda v: 0 < v < 60, default=18.0)
    max_aspect: float = _f(float, "must be > 1 (quality: largest triangle aspect ratio accepted)",
                           lambda v: v > 1, default=4.0)


def _bounds(lo_min: float = 0.0, hi_max: float = math.inf):
    """Check of a search range [lo, hi]: two numbers, lo_min <= lo <= hi <= hi_max."""
    return lambda v: (len(v) == 2 and all(isinstance(x, (int, float)) and not isinstance(x, bool) for x in v)
                      and lo_min <= v[0] <= v[1] <= hi_max)


def _zone_list(v) -> bool:
    return all(isinstance(z, list) and len(z) == 2 and all(isinstance(x, (int, float)) for x in z)
               and z[0] < z[1] for z in v)


_RANGE = "a search range [lo, hi] (lo <= hi; lo == hi fixes the parameter)"


@dataclass(frozen=True)
class Optimise:
    """DCA design search (``make optimise``; ``docs/optimise.md``). mm, degrees, µm as named.

    Ranges of the searched DCA parameters (``[lo, hi]``, defaults in multiples of the module),
    the objective, the manufacturability constraints and the search settings. The root fillet and
    the tip round do not enter the conjugate, fit or backlash stages: the root fillet is set to the
    largest value <= ``root_fillet_max`` that keeps ``min_root_land``, the tip round is
    ``tip_round``; both are checked as constraints.
    """

    objective: str = _f(str, "must be 'contact' (longest conjugate contact), 'backlash' (smallest backlash "
                        "spread), 'mix' (weighted) or 'zones' (match optimise.target_zones)",
                        lambda v: v in ("contact", "backlash", "mix", "zones"), default="mix")
    weight_contact: float = _f(float, "must be >= 0 (weight of the contact term in 'mix')", _nonneg, default=1.0)
    weight_backlash: float = _f(float, "must be >= 0 (weight of the backlash term in 'mix')", _nonneg,
                                default=1.0)
    contact_scale: float = _f(float, "must be > 0 (coverage, as a fraction of the cycle, worth one unit of "
                              "the objective)", _pos, default=0.1)
    backlash_scale_um: float = _f(float, "must be > 0 (backlash spread, µm, worth one unit of the objective)",
                                  _pos, default=0.1)
    backlash_spread: str = _f(str, "must be 'std' or 'range' (max − min) of the engaged backlash",
                              lambda v: v in ("std", "range"), default="std")
    target_zones: tuple = _f(list, "must be a list of [lo, hi] zone bounds (φ1, deg, right flank, lo < hi)",
                             _zone_list, default=())
    ha: tuple = _f(list, "must be " + _RANGE + " of the addendum (mm)", _bounds(1e-6), default=("0.6*m", "1.1*m"))
    hf: tuple = _f(list, "must be " + _RANGE + " of the dedendum (mm)", _bounds(1e-6), default=("0.8*m", "1.4*m"))
    sp: tuple = _f(list, "must be " + _RANGE + " of the pitch-line thickness (mm)", _bounds(1e-6),
                   default=("1.4*m", "2.0*m"))
    delta: tuple = _f(list, "must be " + _RANGE + " of the tangent inclination (deg, within [0, 45))",
                      _bounds(0.0, 44.999), default=(2.0, 20.0))
    hla: tuple = _f(list, "must be " + _RANGE + " of P→A (mm)", _bounds(0.0), default=(0.0, "0.5*m"))
    hlf: tuple = _f(list, "must be " + _RANGE + " of P→F (mm)", _bounds(0.0), default=(0.0, "0.5*m"))
    rho_a: tuple = _f(list, "must be " + _RANGE + " of the convex radius (mm)", _bounds(1e-6),
                      default=("1.2*m", "3.5*m"))
    rho_f: tuple = _f(list, "must be " + _RANGE + " of the concave radius (mm)", _bounds(1e-6),
                      default=("1.2*m", "3.5*m"))
    min_root_fillet: float | str = _f(float, "must be >= 0 (smallest FS root fillet accepted, mm)", _nonneg,
                                      default="0.2*m")
    root_fillet_max: float | str = _f(float, "must be > 0 (the root fillet is the largest up to this that keeps "
                                      "the root land, mm)", _pos, default="0.4*m")
    min_root_land: float | str = _f(float, "must be >= 0 (smallest root land between the fillets, mm)", _nonneg,
                                    default="0.1*m")
    min_tip_thickness: float | str = _f(float, "must be >= 0 (smallest FS tip thickness, arc on the tip circle, "
                                        "mm)", _nonneg, default="0.2*m")
    min_tip_clearance: float | str = _f(float, "must be >= 0 (smallest FS–CS distance within ±10° of the minor "
                                        "axis, no load, mm)", _nonneg, default="0.05*m")
    max_interference_um: float = _f(float, "must lie in [0, 0.1] µm (deepest FS–CS overlap accepted anywhere "
                                    "on the cycle)", lambda v: 0 <= v <= 0.1, default=0.001)
    tip_round: float | str = _f(float, "must be >= 0 (FS tip round written to the design, mm)",
                                _nonneg, default="0.1*m")
    popsize: int = _f(int, "must be an integer in [4, 100] (differential evolution: population per parameter)",
                      lambda v: 4 <= v <= 100, default=10)
    maxiter: int = _f(int, "must be an integer in [1, 1000] (differential evolution generations)",
                      lambda v: 1 <= v <= 1000, default=25)
    seed: int = _f(int, "must be an integer >= 0 (random seed: the same seed gives the same search)",
                   lambda v: v >= 0, default=1)
    tol: float = _f(float, "must lie in [0, 1] (differential evolution relative convergence tolerance)",
                    lambda v: 0 <= v <= 1, default=0.01)
    polish_maxiter: int = _f(int, "must be an integer in [0, 5000] (Nelder–Mead polish evaluations; 0: none)",
                             lambda v: 0 <= v <= 5000, default=200)
    workers: int = _f(int, "must be an integer in [1, 64] (LocalCluster worker processes)",
                      lambda v: 1 <= v <= 64, default=2)
    n_flank: int = _f(int, "must be an integer in [50, 20000] (conjugate seeding grid along the flank, in the "
                      "search)", lambda v: 50 <= v <= 20000, default=200)
    n_wg: int = _f(int, "must be an integer in [90, 100000] (conjugate seeding grid in WG angle, in the search)",
                   lambda v: 90 <= v <= 100000, default=361)
    zone_tol_deg: float = _f(float, "must lie in (0, 0.01] degrees (zone-bound accuracy in the search)",
                             lambda v: 0 < v <= 0.01, default=1e-4)
    backlash_spacing_deg: float = _f(float, "must lie in (0, 1] degrees (spacing of the engaged backlash samples "
                                     "in the undeformed angle)", lambda v: 0 < v <= 1, default=0.2)
    check_step_deg: float = _f(float, "must lie in (0, 2] degrees (φ1 sampling before the refinement of the "
                               "cycle's minimum gap)", lambda v: 0 < v <= 2, default=0.25)


SEARCH_PARAMETERS = ("ha", "hf", "sp", "delta", "hla", "hlf", "rho_a", "rho_f")


@dataclass(frozen=True)
class Case:
    """A fully resolved, validated case."""

    name: str
    gear: Gear
    dca: DCA
    cam: Cam = Cam()
    conjugate: Conjugate = Conjugate()
    cs_profile: CSProfile = CSProfile()
    backlash: Backlash = Backlash()
    mesh: Mesh = Mesh()
    fea: FEA = FEA()
    description: str = ""
    optimise: Optimise | None = None   # only when the file has an [optimise] section

    # Derived geometry (mm) -------------------------------------------------
    @property
    def r_p(self) -> float:
        return self.gear.r_p

    @property
    def r_m(self) -> float:
        """Neutral radius r_p − hf − t/2 (mm)."""
        return self.gear.r_p - self.dca.hf - self.gear.t / 2.0

    @property
    def a(self) -> float:
        """Semi-major axis of the neutral ellipse r_m + w0*·m (mm): the major radius of the ellipse and
        four_arc cams; a Fourier cam's is ``neutral.major_radius``."""
        return self.r_m + self.gear.w0_star * self.gear.m

    @cached_property
    def neutral(self):
        """The neutral curve of the cam (``conjugate.geometry.neutral``), computed once per case object."""
        from conjugate.geometry.neutral import from_case  # the cam geometry (imports no casefile module)

        return from_case(self)


SECTIONS: dict[str, type] = {
    "gear": Gear,
    "dca": DCA,
    "cam": Cam,
    "conjugate": Conjugate,
    "cs_profile": CSProfile,
    "backlash": Backlash,
    "mesh": Mesh,
    "fea": FEA,
    "optimise": Optimise,
}
# Solver and mesh-core knobs: set under [advanced.<section>] (``[advanced] fea.newton_rtol = 1e-9``); the
# loader also accepts them in their own section. The resolved case holds them in their section
# (case.fea.newton_rtol), so code and case hashes do not depend on where the file put them.
ADVANCED: dict[str, tuple[str, ...]] = {
    "conjugate": ("n_flank", "n_wg", "zone_tol_deg", "cover_tol_mm"),
    "backlash": ("contact_tol_um", "interference_tol_um"),
    "mesh": ("engagement_deg", "h_flank", "h_fillet", "h_tooth", "h_rim", "h_cs_max", "h_cam", "sag_um", "h_patch",
             "patch_radius", "patch_gap_um", "h_tip", "tip_core_radius", "tip_core_gap_um", "h_flank_core",
             "flank_core_radius", "flank_core_gap_um", "interference_tol_um", "min_angle_deg", "max_aspect",
             "symmetry"),
    "fea": ("max_penetration_um", "pressure_rtol", "assembly_increments", "load_increments", "newton_rtol",
            "newton_max_iter", "max_cutbacks", "penalty_factor", "insert_tol_um", "symmetry", "kinematics"),
}


def is_advanced(section: str, key: str) -> bool:
    """Whether ``section.key`` is a solver or mesh-core knob of ``[advanced]``."""
    return key in ADVANCED.get(section, ())


OPTIONAL_SECTIONS = ("optimise",)   # absent from the resolved case (None) unless the file has them
REQUIRED_SECTIONS = ("gear", "dca")
TOP_LEVEL = ("name", "description")
ADVANCED_SECTION = "advanced"


def case_to_dict(case: Case) -> dict:
    """Plain-JSON dictionary of a resolved case (tuples become lists)."""
    d = dataclasses.asdict(case)
    for k in OPTIONAL_SECTIONS:   # an absent optional section leaves the case (and its hash) as before
        if d.get(k) is None:
            d.pop(k, None)
    if d.get("cs_profile", {}).get("offset") == 0.0:   # so does a zero CS flank offset
        d["cs_profile"].pop("offset")

    def fix(v):
        if isinstance(v, tuple):
            return [fix(x) for x in v]
        if isinstance(v, dict):
            return {k: fix(x) for k, x in v.items()}
        if isinstance(v, float) and not math.isfinite(v):
            return str(v)
        return v

    return fix(d)


def dict_hash(d: dict) -> str:
    """SHA-256 (first 16 hex digits) of a JSON-able dict's canonical JSON."""
    blob = json.dumps(d, sort_keys=True, separators=(",", ":"))
    return hashlib.sha256(blob.encode()).hexdigest()[:16]


def case_hash(case: Case) -> str:
    """:func:`dict_hash` of the resolved case (``case_to_dict``)."""
    return dict_hash(case_to_dict(case))
