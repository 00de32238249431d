"""Linear elastic materials in plane stress (MPa)."""
from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class Material:
    """Isotropic linear elastic material.

    Parameters
    ----------
    E : Young's modulus (MPa)
    nu : Poisson's ratio
    """

    E: float
    nu: float

    def __post_init__(self):
        if not self.E > 0:
            raise ValueError(f"E must be > 0, got {self.E}")
        if not 0 <= self.nu < 0.5:
            raise ValueError(f"nu must lie in [0, 0.5), got {self.nu}")

    def plane_stress_lame(self) -> tuple[float, float]:
        """(λ*, μ) of plane stress: λ* = Eν/(1−ν²), μ = E/(2(1+ν)) (MPa).

        Computed here on purpose: scikit-fem's ``plane_stress`` helper changed meaning within 12.x.
        """
        lam = self.E * self.nu / (1.0 - self.nu**2)
        mu = self.E / (2.0 * (1.0 + self.nu))
        return lam, mu
