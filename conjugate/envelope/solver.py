"""The conjugate solver: from a case to conjugate zones and CS points, for one method.

>>> from casefile import load_case
>>> from conjugate.envelope.solver import solve
>>> res = solve(load_case("cases/dca160.toml"), "precise")
>>> [z.x_deg for z in res.zones if z.flank == "right"]      # doctest: +SKIP

The right flank is traced and classified; the left flank's zones and points
are its exact mirror (x → −x, x2 → −x2), since the tooth, the cam (every
neutral curve is even in φ) and the kinematics are symmetric (``tests/test_conjugate_zones.py`` checks this
against an independent left-flank computation).
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from casefile import Case

from conjugate.envelope.branches import TraceReport, trace
from conjugate.geometry.dca import DCAFlank
from conjugate.envelope.meshing import Cover, Meshing
from conjugate.motion.kinematics import Kinematics
from conjugate.geometry.neutral import NeutralCurve
from conjugate.envelope.zones import ClassifiedBranch, Zone, classify, zones_of


@dataclass(frozen=True)
class ZoneReport:
    """A zone with its bounds in every angle a user may want (degrees)."""

    flank: str
    x_deg: tuple[float, float]      # the method's independent variable
    phi1_deg: tuple[float, float]   # polar angle of O1 on the deformed curve (WG frame)
    phi_deg: tuple[float, float]    # undeformed angle of the tooth
    phi2_deg: tuple[float, float]   # wave-generator rotation
    u_mm: tuple[float, float]       # FS flank interval used (arc length from the tip)
    segments: tuple[str, ...]
    ends: tuple[str, str]


@dataclass(frozen=True)
class ConjugateResult:
    """Everything the conjugate stage produces for one case and method."""

    method: str
    case: Case
    curve: NeutralCurve
    kinematics: Kinematics
    flank: DCAFlank
    branches: tuple[ClassifiedBranch, ...]
    zones: tuple[ZoneReport, ...]
    trace: TraceReport | None = None
    edge_zones: tuple[ZoneReport, ...] = ()   # of the tip round / root fillet (rounded tooth only)

    @property
    def ellipse(self) -> NeutralCurve:
        """The neutral curve (the name is kept from when it was always an ellipse)."""
        return self.curve

    def points(self) -> dict[str, np.ndarray]:
        """Valid conjugate points of the right flank (S2, mm), ordered along the CS profile.

        Order: by y2 descending (from the tooth-space bottom towards the CS tip); the
        CS flank is single-valued in y2 (checked). Keys: u, x, phi1, x2, y2, segment, branch.
        """
        rows = []
        for k, b in enumerate(self.branches):
            v = b.valid
            mo = self.kinematics(b.x[v])
            rows.append(np.column_stack([b.u[v], b.x[v], mo.phi1, b.q[v, 0], b.q[v, 1],
                                         b.segment[v], np.full(v.sum(), k)]))
        a = np.concatenate(rows) if rows else np.zeros((0, 7))
        a = a[np.lexsort((a[:, 3], -a[:, 4]))]
        keys = ("u", "x", "phi1", "x2", "y2", "segment", "branch")
        return {k: a[:, i] for i, k in enumerate(keys)}


def _angles(kin: Kinematics, x: np.ndarray) -> dict[str, np.ndarray]:
    mo = kin(x)
    phi = mo.phi2 / kin.ratio
    return {"x": x, "phi1": mo.phi1, "phi": phi, "phi2": mo.phi2}


def _report(kin: Kinematics, z: Zone) -> ZoneReport:
    a = _angles(kin, np.array(z.x))
    deg = {k: tuple(float(np.degrees(v)) for v in a[k]) for k in a}
    return ZoneReport(z.flank, deg["x"], deg["phi1"], deg["phi"], deg["phi2"], z.u, z.segments, z.ends)


def _mirror(z: Zone) -> Zone:
    return Zone("left", (-z.x[1], -z.x[0]), z.u, z.segments, (z.ends[1], z.ends[0]))


def solve_flank(case: Case, method: str, side: int = +1, report: TraceReport | None = None,
                with_edges: bool = False):
    """Trace and classify the branches of one flank (side +1 right, −1 left): (branches, zones),
    and with ``with_edges`` the edge breaks' zones too (tip round, root fillet: ``zones_of``)."""
    cj = case.conjugate
    flank = DCAFlank.from_case(case)
    kin = Kinematics.from_case(case, method)
    mesh = Meshing(flank, kin, side)
    cover = Cover(flank, kin, n_grid=cj.n_wg)
    xtol = math.radians(cj.zone_tol_deg) * 1e-2
    branches = [classify(mesh, cover, b, cj.cover_tol_mm, xtol)
                for b in trace(mesh, cj.n_flank, cj.n_wg, report)]
    zones = zones_of(branches, "right" if side > 0 else "left")
    if with_edges:
        return branches, zones, zones_of(branches, "right" if side > 0 else "left", edge=True)
    return branches, zones


def solve(case: Case, method: str) -> ConjugateResult:
    """Conjugate zones and CS points of ``case`` by ``method`` ("precise" or "approximate")."""
    report = TraceReport()
    branches, zones, edges = solve_flank(case, method, +1, report, with_edges=True)
    kin = Kinematics.from_case(case, method)

    def both(zs):
        allz = list(zs) + [_mirror(z) for z in zs]
        allz.sort(key=lambda z: (z.flank != "right", z.x[0]))
        return tuple(_report(kin, z) for z in allz)
    return ConjugateResult(method=method, case=case, curve=kin.curve, kinematics=kin,
                           flank=DCAFlank.from_case(case), branches=tuple(branches),
                           zones=both(zones), trace=report, edge_zones=both(edges))
