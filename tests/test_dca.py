"""The exact DCA flank: continuity, differential identities, region test vs shapely."""
import math

import numpy as np
import pytest
import shapely

from conjugate.geometry.curves import sample_chain
from conjugate.geometry.dca import DCAFlank


@pytest.fixture(scope="module")
def fl(case160_sharp):
    return DCAFlank.from_case(case160_sharp)


def test_reference_geometry(fl, case160_sharp):
    case160 = case160_sharp                  # the spec's sharp tooth
    assert case160.r_p == pytest.approx(25.4) and case160.r_m == pytest.approx(24.745)
    assert fl.y_root == pytest.approx(case160.gear.t / 2)
    p = fl.point(fl.breaks)
    assert p[0, 1] == pytest.approx(fl.y_tip, abs=1e-13)       # tip corner on the tip line
    assert p[-1, 1] == pytest.approx(fl.y_root, abs=1e-13)     # concave arc ends on the root line
    # the arcs end at A and F and are tangent there to the common line AF (the one-sided tangents of
    # the parametrisation at each junction, by finite differences, are along F − A)
    assert np.allclose(fl.point(fl.breaks[1:3]), [fl.A, fl.F], atol=1e-14)
    d = (np.asarray(fl.F) - np.asarray(fl.A)) / np.linalg.norm(np.asarray(fl.F) - np.asarray(fl.A))
    h = 1e-7
    for ub in fl.breaks[1:3]:
        for t in ((fl.point(ub) - fl.point(ub - h)) / h, (fl.point(ub + h) - fl.point(ub)) / h):
            t = t / np.linalg.norm(t)
            assert abs(t[0] * d[1] - t[1] * d[0]) < 1e-6       # parallel to AF: O(h/ρ) from the arc side


def test_g1_continuity_at_junctions(fl):
    for ub in fl.breaks[1:-1]:
        e = 1e-10
        assert np.allclose(fl.point(ub - e), fl.point(ub + e), atol=1e-9)
        assert np.allclose(fl.normal(ub - e), fl.normal(ub + e), atol=1e-9)


def test_differential_identities(fl):
    u = np.linspace(1e-4, fl.length - 1e-4, 400)
    u = u[np.min(np.abs(u[:, None] - fl.breaks[None, :]), axis=1) > 1e-4]
    h = 1e-6
    t_fd = (fl.point(u + h) - fl.point(u - h)) / (2 * h)
    n_fd = (fl.normal(u + h) - fl.normal(u - h)) / (2 * h)
    # central differences, truncation h²/6·|r'''| ≈ 1e-12·2 ; round-off 1e-16/1e-6
    assert np.max(np.abs(t_fd - fl.tangent(u))) < 1e-8                     # u is arc length
    assert np.max(np.abs(n_fd - fl.curvature(u)[:, None] * fl.tangent(u))) < 1e-8
    assert np.max(np.abs(np.sum(fl.normal(u) * fl.tangent(u), axis=1))) < 1e-15
    # outward: the normal points away from the tooth axis side
    assert np.all(fl.inside_depth(fl.point(u) - 1e-6 * fl.normal(u)) > 0)
    assert np.all(fl.inside_depth(fl.point(u) + 1e-6 * fl.normal(u)) < 0)


def test_pieces_match_parametrisation(fl):
    pts = sample_chain(fl.pieces(), 0.001)
    u = np.linspace(0, fl.length, 2000)
    ref = shapely.LineString(fl.point(u))
    # both describe the same curve: exact pieces vs parametrisation, distance at round-off
    d = shapely.distance(shapely.points(pts), shapely.LineString(fl.point(np.linspace(0, fl.length, 20001))))
    assert np.max(d) < 2e-9  # chord error of the 20001-point reference polyline ≈ (3.6e-5)²/(8·0.63)
    assert ref.length == pytest.approx(fl.length, rel=1e-6)


def test_inside_depth_against_shapely_polygon(fl):
    right = fl.point(np.linspace(0, fl.length, 4001))
    poly = shapely.Polygon(np.concatenate([right, right[::-1] * [-1, 1]]))
    rng = np.random.default_rng(1)
    q = np.column_stack([rng.uniform(-0.6, 0.6, 20000), rng.uniform(fl.y_root - 0.05, fl.y_tip + 0.05, 20000)])
    d = fl.inside_depth(q)
    inside = shapely.contains_xy(poly, q[:, 0], q[:, 1])
    sure = np.abs(d) > 1e-6   # away from the boundary the polygon's chord error cannot flip the answer
    assert np.array_equal(d[sure] > 0, inside[sure])
