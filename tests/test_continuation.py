"""The continuation engine and the branch tracer on analytic zero sets (exact answers known)."""
import math

import contourpy
import numpy as np
import pytest

from conjugate.envelope import branches as B
from conjugate.envelope.continuation import Continuation


def circle(c=(0.0, 0.0), r=0.5):
    return lambda u, x: ((u - c[0]) ** 2 + (x - c[1]) ** 2 - r * r, 2 * (u - c[0]), 2 * (x - c[1]))


def test_closed_curve_returns_to_its_start():
    cont = Continuation(circle(), (-1, 1, -1, 1), (1.0, 1.0), h_max=0.05)
    tr = cont.trace(0.5, 0.0)
    assert tr.closed and tr.ends == ("closed", "closed")
    assert np.max(np.abs(np.hypot(*tr.z.T) - 0.5)) < 1e-11        # corrector tolerance
    ang = np.unwrap(np.arctan2(tr.z[:, 1], tr.z[:, 0]))
    assert abs(abs(ang[-1] - ang[0]) - 2 * math.pi) < 1e-12          # once around, no more
    assert np.all(np.abs(np.diff(ang)) * 0.5 <= 0.05 * 1.01)          # steps ≤ h_max (arclength)


def test_edges_are_solved_exactly_and_folds_passed():
    """A circle cut by the cell's u = 0.3 edge: followed through its fold in u (at x = 0, the start) and
    both folds in x (u = 0.5), ending exactly on the edge at both sides."""
    cont = Continuation(circle((0.5, 0.0), 0.4), (0.3, 1.5, -1, 1), (1.0, 1.0), h_max=0.05)
    tr = cont.trace(0.9, 0.0)
    assert set(tr.ends) == {"u0"} and not tr.closed
    for z in (tr.z[0], tr.z[-1]):
        assert z[0] == 0.3 and abs((z[0] - 0.5) ** 2 + z[1] ** 2 - 0.16) < 1e-15
    dx = np.diff(tr.z[:, 1])
    assert tr.z[:, 1].max() > 0.399 and tr.z[:, 1].min() < -0.399                 # both x-folds passed
    assert np.count_nonzero(np.diff(np.sign(dx))) == 2 and abs(tr.z[0, 1] + tr.z[-1, 1]) < 1e-14


def test_s_curve_with_folds_in_u():
    """u = 0.5 + 0.3 sin 6x: three folds in u over x ∈ [−1, 1], traced edge to edge."""
    F = lambda u, x: (u - 0.5 - 0.3 * np.sin(6 * x), np.ones_like(u), -1.8 * np.cos(6 * x))  # noqa: E731
    cont = Continuation(F, (0, 1, -1, 1), (1.0, 1.0), h_max=0.02)
    tr = cont.trace(0.5, 0.0)
    assert set(tr.ends) == {"x0", "x1"}
    assert np.max(np.abs(F(*tr.z.T)[0])) < 1e-11
    assert tr.z[:, 1].min() == -1 and tr.z[:, 1].max() == 1
    assert np.all(np.diff(tr.z[:, 1]) * np.sign(tr.z[-1, 1] - tr.z[0, 1]) > 0)   # monotone in x: no jump back


def test_a_cusp_ends_as_a_recorded_stall():
    """x² = u³ has a cusp at the origin (∇f = 0): the branch cannot be continued through it; the tracer
    ends it there with a recorded stall instead of dropping or jumping."""
    F = lambda u, x: (x * x - u**3, -3 * u * u, 2 * x)  # noqa: E731
    cont = Continuation(F, (-0.5, 1, -1, 1), (1.0, 1.0), h_max=0.02, h_min=1e-7)
    tr = cont.trace(0.5, 0.5**1.5)
    assert "stall" in tr.ends and tr.stalls
    u, x, why = tr.stalls[0]
    assert math.hypot(u, x) < 1e-3


class _Flank:
    def __init__(self, L):
        self.length = L
        self.breaks = np.array([0.0, L / 3, 2 * L / 3, L])

    def segment(self, u):
        return np.clip(np.searchsorted(self.breaks, np.asarray(u), side="right") - 1, 0, 2)


class _Kin:
    breaks = ()

    def piece_at(self, x):
        return np.zeros(np.shape(x), dtype=int)


class FakeMesh:
    """Duck-typed Meshing for branches.trace: an analytic f(u, x) on u ∈ [0, L], x ∈ [−π/2, π/2]."""

    def __init__(self, F, L=0.7):
        self.F, self.flank, self.kin = F, _Flank(L), _Kin()

    def cell(self, segment, piece):
        return self

    def f(self, u, x, derivs=False, normalised=True):
        u, x = np.broadcast_arrays(np.asarray(u, float), np.asarray(x, float))
        out = self.F(u, x)
        return out if derivs else out[0]


def test_tracer_finds_a_loop_smaller_than_a_grid_cell():
    """A closed branch of radius 0.3 grid cells that no grid node sees (f > 0 at every node: the grid
    tracer alone finds nothing there) is found by the critical-point seeding and traced closed; the
    long branch beside it is traced too."""
    L, n_u, n_x = 0.7, 60, 91
    du, dx = L / (n_u - 1), math.pi / (n_x - 1)
    ug, xg = np.linspace(0, L, n_u), np.linspace(-math.pi / 2, math.pi / 2, n_x)
    uc, xc, r = ug[25] + 0.5 * du, xg[51] + 0.5 * dx, 0.3 * dx      # a cell's centre; its nodes lie outside

    def F(u, x):
        a = ((u - uc) / L) ** 2 + (x - xc) ** 2 - r * r
        b = x + 0.8
        return a * b, 2 * (u - uc) / L**2 * b, 2 * (x - xc) * b + a

    mesh = FakeMesh(F, L)
    lines = contourpy.contour_generator(xg, ug, F(ug[:, None], xg[None, :])[0]).lines(0.0)
    assert lines and all(abs(ln[:, 0] + 0.8).max() < 1e-3 for ln in lines)   # the grid sees only x = −0.8
    rep = B.TraceReport()
    brs = B.trace(mesh, n_u, n_x, rep)
    loops = [b for b in brs if b.closed]
    assert rep.loop_seeds >= 1 and len(loops) == 1 and len(brs) == 2
    lp = loops[0]
    assert np.max(np.abs(np.hypot((lp.u - uc) / L, lp.x - xc) - r)) < 1e-11
    line = [b for b in brs if not b.closed][0]
    assert np.max(np.abs(line.x + 0.8)) < 1e-12 and line.u.min() == 0 and line.u.max() == L


def test_tracer_keeps_close_branches_apart_and_joins_across_junctions():
    """Two branches 3 grid cells apart near one place (x = ±(0.05 + 0.3·|u − L/2|)·…): each traced
    once, none confused with the other, each crossing both flank junctions as one branch."""
    L, n_u, n_x = 0.7, 80, 181
    gap = 1.5 * math.pi / (n_x - 1)

    def F(u, x):
        g = 0.3 * (u - L / 2) ** 2 / L**2
        a = x**2 - (gap + g) ** 2
        return a, -2 * (gap + g) * 0.6 * (u - L / 2) / L**2, 2 * x

    rep = B.TraceReport()
    brs = B.trace(FakeMesh(F, L), n_u, n_x, rep)
    assert len(brs) == 2 and rep.unclaimed_seeds == 0 and rep.gap_points == 0
    for b in brs:
        assert b.u.min() == 0 and b.u.max() == L
        assert np.all(np.sign(b.x) == np.sign(b.x[0]))
        assert np.max(np.abs(F(b.u, b.x)[0])) < 1e-12
        assert np.isin(L / 3, b.u) and np.isin(2 * L / 3, b.u)        # junction roots inserted exactly
