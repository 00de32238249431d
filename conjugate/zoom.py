"""Vectorised extremum search on many brackets at once by successive grid zooming.

Each level evaluates ``n`` equally spaced points per lane in one call of ``fun`` and keeps the two
cells around the best one (the bracket shrinks by (n − 1)/2 per level). Robust for the
piecewise-smooth, locally unimodal functions it is used on (the cover test's depth, the backlash
gap), and far cheaper in calls than a scalar search per lane. Units are the caller's.
"""
from __future__ import annotations

from typing import Callable

import numpy as np


def zoom(fun: Callable[[np.ndarray], np.ndarray], lo: np.ndarray, hi: np.ndarray, tol: float, n: int,
         maxlev: int, find: str = "max") -> tuple[np.ndarray, np.ndarray]:
    """The extremum of ``fun`` on each bracket [lo_i, hi_i] (lanes i = 0 … N−1).

    Parameters
    ----------
    fun : takes trial points of shape (N, n) (one row per lane) and returns their values, same shape
    lo, hi : (N,) bracket ends
    tol : stop when every bracket is narrower than this
    n : trial points per lane and level (≥ 3)
    maxlev : at most this many levels
    find : "max" or "min"

    Returns
    -------
    (x, f) : (N,) arrays, the best trial point of the last level per lane and its value
    """
    best = {"max": np.argmax, "min": np.argmin}[find]
    a, b = lo.astype(float).copy(), hi.astype(float).copy()
    t = np.linspace(0.0, 1.0, n)
    rows = np.arange(len(a))
    for _ in range(maxlev):
        xs = a[:, None] + (b - a)[:, None] * t[None, :]
        fs = fun(xs)
        j = best(fs, axis=1)
        xb, fb = xs[rows, j], fs[rows, j]
        h = (b - a) / (n - 1)
        a, b = np.maximum(lo, xb - h), np.minimum(hi, xb + h)
        if np.all(b - a < tol):
            break
    return xb, fb
