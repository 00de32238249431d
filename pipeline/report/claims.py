"""The paper's three claims on the FEA of the two designs, each with its metric and a verdict.

Used by the comparison of one case (:mod:`pipeline.report.compare`) and by the mesh-convergence study
(:mod:`pipeline.studies.convergence`), which asks whether each verdict holds on every mesh.
"""
from __future__ import annotations

from typing import Callable

NOT_ASSESSED = "not assessed (run `make study=mesh_convergence`)"


def _c1(x: float, y: float) -> str:
    r = (x - y) / x if x else 0.0
    return "agrees" if 0.2 <= r <= 0.6 else ("direction only" if r > 0 else "disagrees")


def _c2(x: float, y: float) -> str:
    d = x - y
    return "agrees" if 5.0 <= d <= 25.0 else ("direction only" if d > 0 else "disagrees")


def _c3(x: float, y: float) -> str:
    return "agrees" if y < x else "disagrees"


# (metric key of pipeline.report.metrics, the paper's statement, verdict(approximate, precise))
CLAIMS: tuple[tuple[str, str, Callable[[float, float], str]], ...] = (
    ("load_fs_body_vm_max_mpa", "the precise design lowers the FS body von Mises by ≈ 40 %", _c1),
    ("main_root_s1_mean_mpa", "the precise design lowers the root-fillet stress of the main "
                              "load-bearing teeth by 10–15 MPa", _c2),
    ("main_peak_pressure_cv", "the precise design's contact stress is more uniform", _c3),
)
CLAIM_KEYS = tuple(k for k, _, _ in CLAIMS)


def claims(rows: dict, convergence: dict[str, str] | None = None) -> list[dict]:
    """The paper's three claims, each with its metric for both designs and a verdict.

    1. max FS body von Mises (contact patches excluded) ≈ 40 % lower in the precise design: agrees if
       it is 20–60 % lower, "direction only" if lower by less or more, else disagrees;
    2. root-fillet σ1 of the main load-bearing teeth 10–15 MPa lower: agrees if 5–25 MPa lower;
    3. contact stress more uniform: agrees if the CV of the main pairs' peak pressures is lower
       (the number of loaded pairs is reported beside it; the paper: 6–7 pairs, precise).

    Parameters
    ----------
    rows : dict
        ``{"approximate": metrics, "precise": metrics}`` (:func:`pipeline.report.metrics.design_metrics`).
    convergence : dict, optional
        metric key → mesh-convergence status of that claim (:func:`pipeline.studies.convergence.claim_status`);
        a metric without one is "not assessed".
    """
    a, p = rows.get("approximate", {}), rows.get("precise", {})
    convergence = convergence or {}
    out = []
    for key, claim, test in CLAIMS:
        x, y = a.get(key), p.get(key)
        v = "not computed" if x is None or y is None else test(x, y)
        out.append({"metric": key, "paper": claim, "approximate": x, "precise": y, "verdict": v,
                    "convergence": convergence.get(key, NOT_ASSESSED)})
    out[2]["loaded_pairs"] = {"approximate": a.get("loaded_pairs"), "precise": p.get("loaded_pairs")}
    return out
