"""Exact kinematics made cheap to evaluate many times: the backlash over the engagement sector
(:mod:`conjugate.backlash.sector`, the design evaluation's backlash step) and the search report;
the pose itself is :meth:`conjugate.motion.kinematics.Kinematics.pose` on that curve.

- :class:`TabulatedEllipse`: the neutral ellipse whose arc length s(φ1) on |φ1| ≤ 90° is a
  cubic Hermite interpolant of the closed form b·E(τ, −ε²) with the exact derivative
  ds/dφ1 = sqrt(r² + ṙ²) at the nodes. ``scipy.special.ellipeinc`` is most of the cost of one
  pose; the interpolant costs a few array operations. Interpolation error ≤ h⁴/384·max|s⁗|
  (h = 0.01°), measured ≤ 1e-11 mm against the closed form (``tests/test_design_eval.py``). Outside
  |φ1| ≤ 90° the closed form is used.

Frames and units as in ``conjugate.motion.kinematics`` (mm, rad).
"""
from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import numpy as np

from conjugate.motion.kinematics import Ellipse, Kinematics

TABLE_INTERVALS = 18000   # nodes every 0.01° over [−90°, 90°]


@dataclass(frozen=True)
class TabulatedEllipse(Ellipse):
    """:class:`Ellipse` with s(φ) tabulated on |φ| ≤ π/2 (cubic Hermite, exact node values and slopes)."""

    n_table: int = TABLE_INTERVALS

    @classmethod
    def inextensible(cls, r_m: float, a: float, n_table: int = TABLE_INTERVALS) -> "TabulatedEllipse":
        e = Ellipse.inextensible(r_m, a)
        return cls(a=e.a, b=e.b, r_m=e.r_m, n_table=n_table)

    @cached_property
    def _table(self):
        x = np.linspace(-np.pi / 2, np.pi / 2, self.n_table + 1)
        s = Ellipse.arc_length(self, x)
        r, rd = self.radius(x, 1)
        return float(x[0]), float(x[1] - x[0]), s, np.hypot(r, rd)

    def arc_length(self, phi: np.ndarray, piece: int | None = None) -> np.ndarray:
        """s(φ) (mm): the Hermite interpolant on |φ| ≤ π/2, the closed form elsewhere (an ellipse
        has one smooth piece: ``piece`` is accepted for the :class:`NeutralCurve` interface)."""
        phi = np.asarray(phi, dtype=float)
        x0, h, s, ds = self._table
        t = (phi - x0) / h
        i = np.clip(np.floor(t), 0, self.n_table - 1).astype(np.intp)
        t = t - i
        t2 = t * t
        t3 = t2 * t
        out = ((2 * t3 - 3 * t2 + 1) * s[i] + (t3 - 2 * t2 + t) * h * ds[i]
               + (3 * t2 - 2 * t3) * s[i + 1] + (t3 - t2) * h * ds[i + 1])
        outside = np.abs(phi) > np.pi / 2
        if np.any(outside):
            out = np.where(outside, Ellipse.arc_length(self, np.where(outside, phi, 0.0)), out)
        return out


def precise_kinematics(case) -> Kinematics:
    """The precise kinematics of a case: on a :class:`TabulatedEllipse` for the elliptical cam, on
    the case's own neutral curve otherwise (whose arc length is already tabulated or closed-form)."""
    kin = Kinematics.from_case(case, "precise")
    if case.cam.shape == "ellipse":
        kin = Kinematics(TabulatedEllipse.inextensible(case.r_m, case.a), kin.ratio, "precise",
                         kin.deformation)
    return kin
