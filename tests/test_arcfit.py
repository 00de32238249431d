"""CS flank fit (conjugate/profile/arcfit.py) on synthetic chains with known parameters."""
import math

import numpy as np
import pytest
from shapely.geometry import LineString, Point

from conjugate.profile.arcfit import FlankFit, fit_flank

TRUE = FlankFit(xT=0.29, yT=25.79, alpha=-1.37, L=0.045, rho_c=0.62, rho_v=0.50)


def chain_points(f: FlankFit, n=400, up=0.22, down=0.30, L=None):
    """Points on the chain: concave arc above T (arc length `up`), line, convex arc below V."""
    L = f.L if L is None else L
    f = FlankFit(f.xT, f.yT, f.alpha, L, f.rho_c, f.rho_v)

    def arc(c, rho, start, s, away):
        a0 = math.atan2(*(start - c)[::-1])
        for sg in (1, -1):   # the direction leaving `start` along `away`
            pts = c + rho * np.stack([np.cos(a0 + sg * s / rho), np.sin(a0 + sg * s / rho)], -1)
            if (pts[-1] - start) @ away > 0:
                return pts

    sc = np.linspace(0, up, n // 3)[1:]
    conc = arc(f.Cc, f.rho_c, f.T, sc, -f.d)
    line = f.T + np.linspace(0, L, n // 6)[:, None] * f.d
    sv = np.linspace(0, down, n // 2)[1:]
    conv = arc(f.Cv, f.rho_v, f.V, sv, f.d)
    q = np.concatenate([conc, line, conv])
    return q[np.argsort(-q[:, 1])]


def test_chain_is_g1_and_points_lie_on_it():
    """The test chain (arcs built from angles about their centres, the line by steps along d) lies on
    the fitted chain's own deviation function, and is G1 as sampled: the direction turns between
    consecutive chords by no more than an arc of the smaller radius turns over the longer chord
    (h/ρ), at the joins T and V too — a kink there would turn by the angle between the pieces."""
    q = chain_points(TRUE)
    assert np.abs(TRUE.deviation(q)).max() < 1e-12
    # the concave points are on the tooth-space side of the line: their centre Cc too
    assert TRUE.Cc[0] < TRUE.T[0] and TRUE.Cv[0] > TRUE.V[0]
    seg = np.diff(q, axis=0)
    h = np.hypot(*seg.T)
    turn = np.abs(np.arctan2(seg[:-1, 0] * seg[1:, 1] - seg[:-1, 1] * seg[1:, 0], (seg[:-1] * seg[1:]).sum(1)))
    bound = np.maximum(h[:-1], h[1:]) / min(TRUE.rho_c, TRUE.rho_v)
    assert np.all(turn <= 1.01 * bound), turn.max()
    kinked = q.copy()
    i = int(np.argmin(np.hypot(*(q - TRUE.V).T)))        # the same test sees a 1° kink at V
    kinked[i + 1:] = TRUE.V + (q[i + 1:] - TRUE.V) @ np.array([[math.cos(0.0175), math.sin(0.0175)],
                                                               [-math.sin(0.0175), math.cos(0.0175)]])
    sk = np.diff(kinked, axis=0)
    tk = np.abs(np.arctan2(sk[:-1, 0] * sk[1:, 1] - sk[:-1, 1] * sk[1:, 0], (sk[:-1] * sk[1:]).sum(1)))
    assert np.any(tk > 1.01 * bound)


@pytest.mark.parametrize("mode", ["lsq", "clearance"])
def test_recovers_exact_chain(mode):
    """Exact points: both fits recover radii and joins to 1e-7 mm (optimiser tolerance)."""
    r = fit_flank(chain_points(TRUE), mode)
    assert r.max_um < 1e-4
    for a, b in zip(r.fit.vector(), TRUE.vector()):
        assert abs(a - b) < 1e-7


def test_direct_join_is_found():
    """Points with no straight stretch: the fitted line length goes to ~0. A line of length L
    between tangent arcs moves the curve by only ~L²/ρ, so L is identifiable to ~sqrt(ρ·dev):
    with dev < 1e-4 µm that is < 0.1 µm."""
    f = FlankFit(0.29, 25.79, -1.37, 0.0, 0.62, 0.50)
    r = fit_flank(chain_points(f, L=0.0), "lsq")
    assert r.max_um < 1e-4
    assert r.fit.L < 1e-4 and abs(r.fit.rho_c - 0.62) < 1e-6 and abs(r.fit.rho_v - 0.50) < 1e-6


def test_clearance_fit_never_cuts_a_point_and_lsq_is_balanced():
    rng = np.random.default_rng(1)
    q = chain_points(TRUE)
    nrm = np.gradient(q, axis=0)
    nrm = np.stack([nrm[:, 1], -nrm[:, 0]], -1) / np.linalg.norm(nrm, axis=1)[:, None]
    qn = q + (0.2e-3 * rng.standard_normal(len(q)))[:, None] * nrm   # 0.2 µm noise
    c = fit_flank(qn, "clearance")
    ls = fit_flank(qn, "lsq")
    assert c.deviation_um.min() > -1e-6
    assert abs(ls.deviation_um.mean()) < 0.05 and ls.rms_um < 0.25
    assert c.rms_um >= ls.rms_um - 1e-9          # the constraint costs residual


def test_deviation_against_shapely():
    """Signed deviation = ± distance to the densely sampled chain (chord error < 1e-8 mm)."""
    q = chain_points(TRUE, n=3000, up=0.3, down=0.4)
    ls = LineString(q)
    rng = np.random.default_rng(0)
    pts = q[rng.integers(100, 2900, 50)] + rng.normal(0, 2e-3, (50, 2))
    d = TRUE.deviation(pts)
    ref = np.array([ls.distance(Point(*p)) for p in pts])
    assert np.allclose(np.abs(d), ref, atol=2e-8)


def test_offset_chain_is_the_parallel_curve():
    """FlankFit.offset(δ) (cs_profile.offset, added backlash): every point of the original chain
    lies δ inside the tooth space of the moved one (deviation +δ), and the shapely distance between
    the two chains' polylines is δ."""
    d = 0.005
    q = chain_points(TRUE)
    moved = TRUE.offset(d)
    assert np.allclose(moved.deviation(q), d, atol=1e-12, rtol=0)
    qm = chain_points(moved, n=4000)
    line = LineString(chain_points(TRUE, n=4000))
    mid = qm[len(qm) // 10: -len(qm) // 10]                  # away from the sampled ends
    dist = np.array([line.distance(Point(*x)) for x in mid[::40]])
    assert np.allclose(dist, d, rtol=1e-3, atol=0)            # polyline chords of ≤ 0.2 µm: sag < 1e-7 mm


def test_continuity_margins_bound_the_dip_between_samples():
    """Points on a circle of curvature κ every h: a chain through two samples (here a line, k_chain
    = 0) lies κh²/8 above the arc's midpoint; the margins are at least that."""
    from conjugate.profile.arcfit import continuity_margins

    R, h = 0.03, 0.001
    th = np.arange(0, 0.5, h / R)
    p = R * np.stack([np.cos(th), np.sin(th)], -1)
    m = continuity_margins(p, 0.0)
    sag = R - R * np.cos(0.5 * h / R)                       # exact dip of the arc below a chord
    assert np.all(m[1:-1] >= sag) and np.all(m[1:-1] <= 3 * sag)
    # a gap (two separate curves) gets no interval across it
    p2 = np.vstack([p, p[-1] + [0.05, 0.0] + p - p[0]])
    m2 = continuity_margins(p2, 0.0)
    assert m2.max() <= 3 * sag


def _noisy(seed=1, noise_um=0.2, n=400):
    rng = np.random.default_rng(seed)
    q = chain_points(TRUE, n=n)
    nrm = np.gradient(q, axis=0)
    nrm = np.stack([nrm[:, 1], -nrm[:, 0]], -1) / np.linalg.norm(nrm, axis=1)[:, None]
    return q + (noise_um * 1e-3 * rng.standard_normal(len(q)))[:, None] * nrm


def test_continuous_clearance_fit_meets_the_margins_of_its_own_radii():
    """continuous=True: each point clears the fitted chain by the continuity margin for the chain's own
    curvature 1/min(ρc, ρv) of the result (not of a radius assumed beforehand), for any gear size: the
    same noisy points scaled by 0.3 and 1.6 (radii 0.15–0.99 mm) meet it."""
    from conjugate.profile.arcfit import CLEARANCE_FLOOR_UM, continuity_margins

    for s in (0.3, 1.0, 1.6):
        q = _noisy() * s
        r = fit_flank(q, "clearance", continuous=True)
        k_chain = 1.0 / min(r.fit.rho_c, r.fit.rho_v)
        need = continuity_margins(q, k_chain) * 1e3 + CLEARANCE_FLOOR_UM
        assert (r.deviation_um - need).min() > -1e-6, s
        assert r.optimizer["constraint_min_um"] > -1e-6


def test_clearance_shift_is_the_smallest_move_that_clears():
    """arcfit.clearance_shift (the profile stage's fit = "lsq"): the least-squares chain moved by δ
    clears every point and keep-out path (with the continuity margins of the moved chain), and by less
    than δ it would not."""
    from conjugate.profile.arcfit import CLEARANCE_FLOOR_UM, clearance_shift, continuity_margins

    q = _noisy()
    ko = [chain_points(TRUE, n=200)[::3] + [1e-4, 0.0]]      # a path 0.1 µm off the chain
    ls = fit_flank(q, "lsq")
    assert ls.deviation_um.min() < 0                          # a plain lsq chain cuts points
    for cont in (False, True):
        d = clearance_shift(ls.fit, q, ko, continuous=cont)
        moved = ls.fit.offset(d)
        k = 1.0 / min(moved.rho_c, moved.rho_v)

        def slack(f):
            out = []
            for p in [q] + ko:
                need = continuity_margins(p, k) + CLEARANCE_FLOOR_UM * 1e-3 if cont else 0.0
                out.append(f.deviation(p) - need)
            return np.concatenate(out).min()
        assert slack(moved) > -1e-12
        assert slack(ls.fit.offset(d * (1 - 1e-6))) < 0


def test_a_line_shorter_than_min_line_is_refitted_away():
    """Points of a chain without a line: the free fit leaves L of a few nm (identifiable only to
    ~sqrt(ρ·dev)); with min_line it is refitted with L = 0 exactly (the arcs joined directly) and the
    fit is as good (a mesher gets no piece shorter than min_line)."""
    f = FlankFit(TRUE.xT, TRUE.yT, TRUE.alpha, 0.0, TRUE.rho_c, TRUE.rho_v)
    q = chain_points(f, L=0.0)
    for mode in ("lsq", "clearance"):
        free = fit_flank(q, mode)
        pinned = fit_flank(q, mode, min_line=1e-4)
        assert 0 < free.fit.L < 1e-4                  # measured: 22 nm
        assert pinned.fit.L == 0.0 and pinned.max_um < 1e-3
