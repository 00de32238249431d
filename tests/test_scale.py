"""Scale invariance (pipeline/studies/scaling.py): a gear scaled by k in every in-plane length is the same gear.

The gallery's first gear (g01: m = 0.1 mm, zf = 100, the cheapest) and its copies at k = 0.5 and 2
(exact in binary: no round-off in the scaling) and 1.3 (zones and backlash only):

- the conjugate zones of both methods are the same angles (≤ 1e-9°): no length in the conjugate
  stage is absolute (the solver's tolerances are angles, or lengths scaled with the gear);
- the fitted CS flank is the same chain times k and the backlash is k times as large: the gap function
  g(φ1) of each design (precise kinematics, φ1 ∈ [0°, 90°], which covers the cycle by symmetry) agrees
  after division by k to BACKLASH_TOL_UM — the fit's optimisers stop at their tolerances, not at the
  exact optimum, so the fitted chain is scale-equivariant to its convergence, not to round-off;
- the coarse gmsh meshes of the precise design at k = 0.5 and 2 (a factor 4; this is also the gallery
  gear's gmsh test) have element counts within 1 % per body, pass the quality thresholds and their
  exact areas scale by 16.

The FEA's part, the stresses (face width fixed, torque × k²), is the bench ``python -m pipeline.studies.gallery
scale`` (three coarse FEAs; docs/validation.md); here its premise is tested cheaply:
the plane-stress stiffness of a scaled model is the same matrix and the stresses of the scaled model
under forces × k are the same (``test_fe_stiffness_and_stresses_are_scale_invariant``).
"""
from __future__ import annotations

import math

import numpy as np
import pytest

from casefile import load_case
from pipeline.studies import gallery
from pipeline.studies.scaling import length_keys_complete, scaled

from gallery_checks import design

K = (0.5, 2.0)              # exact in binary: every product scales without round-off
K_INEXACT = 1.3             # and one that is not (zones and backlash only): round-off enters, ≤ 1e-12° measured
ZONE_TOL_DEG = 1e-9
# the fits stop at SLSQP's absolute objective tolerance (µm²) and take absolute finite-difference steps (µm),
# which do not scale with the gear: their chains are equivariant to their convergence, measured
# ≤ 1.3e-5 µm of backlash and ≤ 3e-7 of the radii (k = 0.5, 0.7, 1.3, 2)
BACKLASH_TOL_UM = 5e-5
RADIUS_RTOL = 1e-6
AREA_RTOL = 1e-7          # the CS's exact area follows the fitted chain: to its convergence (measured 1e-8)
COUNT_TOL = 0.01


@pytest.fixture(scope="module")
def gear():
    return load_case(gallery.GALLERY_DIR / f"{gallery.SCALE_GEAR}.toml")


def test_scaled_case_scales_every_length(gear):
    """Every schema key whose unit is a length is scaled (none forgotten), the torque by k², the
    derived radii by k."""
    assert length_keys_complete(gear) == []
    c = scaled(gear, 2.0)
    assert math.isclose(c.r_m, 2 * gear.r_m, rel_tol=1e-14) and math.isclose(c.fea.torque, 4 * gear.fea.torque)
    assert c.fea.face_width == gear.fea.face_width and c.dca.delta == gear.dca.delta
    assert math.isclose(c.cs_profile.c_tip, 2 * gear.cs_profile.c_tip, rel_tol=1e-14)


def _gap(case, d, phi1):
    from conjugate.backlash.cycle import fs_tooth_pieces
    from conjugate.backlash.sector import SectorGap, two_space_pieces
    from conjugate.geometry.dca import DCAFlank
    from conjugate.geometry.distance import Chain
    from conjugate.motion.kinematics import Kinematics

    sg = SectorGap(Chain.from_pieces(fs_tooth_pieces(DCAFlank.from_case(case)), "left"),
                   Chain.from_pieces(two_space_pieces(d.ts.pieces, case.gear.zc), "right"),
                   Kinematics.from_case(case, "precise"))
    return sg.gap(phi1) * 1e3


def test_zones_backlash_and_mesh_scale_with_the_gear(gear, tmp_path):
    from meshing.build import mesh_design

    phi1 = np.radians(np.linspace(0.0, 90.0, 721))
    cases = {1.0: gear, **{k: scaled(gear, k) for k in (*K, K_INEXACT)}}
    des = {k: {m: design(c, m) for m in c.conjugate.methods} for k, c in cases.items()}
    for k in (*K, K_INEXACT):
        for m, d in des[k].items():
            d1 = des[1.0][m]
            z1 = [z.phi1_deg for z in d1.res.zones]
            zk = [z.phi1_deg for z in d.res.zones]
            assert len(z1) == len(zk), (k, m)
            assert np.abs(np.array(zk) - np.array(z1)).max() <= ZONE_TOL_DEG, (k, m, zk, z1)
            assert d.ts.tip_rule == d1.ts.tip_rule and len(d.ts.pieces) == len(d1.ts.pieces)
            for a in ("rho_c", "rho_v"):
                assert math.isclose(getattr(d.fit.fit, a) / k, getattr(d1.fit.fit, a), rel_tol=RADIUS_RTOL), a
            g1, gk = _gap(cases[1.0], d1, phi1), _gap(cases[k], d, phi1)
            assert np.abs(gk / k - g1).max() <= BACKLASH_TOL_UM, (k, m, np.abs(gk / k - g1).max())
    # the two scaled meshes against each other: a factor 4 apart, so a mesh length that does not follow the
    # module shows more than against the unscaled gear, for two meshes instead of three
    lo, hi = K
    q = {k: mesh_design(cases[k], des[k]["precise"].ts, tmp_path / f"k{k:g}", "precise", "coarse", pictures=False)
         for k in K}
    for body in ("fs", "cs", "cam"):
        n_lo, n_hi = q[lo]["bodies"][body]["elements"], q[hi]["bodies"][body]["elements"]
        assert abs(n_hi - n_lo) <= COUNT_TOL * n_lo, (body, n_lo, n_hi)
        a_lo, a_hi = q[lo]["bodies"][body]["exact_area_mm2"], q[hi]["bodies"][body]["exact_area_mm2"]
        assert math.isclose(a_hi, (hi / lo) ** 2 * a_lo, rel_tol=AREA_RTOL), body
        # (no quality assertion here: mesh_design refuses a mesh below mesh.min_angle_deg itself)


def test_fe_stiffness_and_stresses_are_scale_invariant():
    """Plane stress with the thickness fixed: the stiffness of a model scaled by k is the same matrix
    (∫ t·Bᵀ D B dA: B ∝ 1/k, dA ∝ k²), and under forces × k (torque × k² on radii × k) the displacements
    are × k and the stresses the same. A ring sector (structured P2 mesh, fixed on the bore, a tangential
    load on the outer arc), k = 0.5 and 2, against the unscaled solve (1e-9 relative)."""
    from scipy.sparse.linalg import spsolve

    from fem.elasticity import stiffness, stress_at_quadrature
    from fem.material import Material
    from fem.model import from_arrays

    nr, nt = 6, 24
    r = np.linspace(10.0, 12.0, nr + 1)
    th = np.linspace(0.0, 0.5, nt + 1)
    R, T = np.meshgrid(r, th, indexing="ij")
    p = np.vstack([(R * np.sin(T)).ravel(), (R * np.cos(T)).ravel()])
    idx = np.arange(p.shape[1]).reshape(nr + 1, nt + 1)
    a, b, c, d = idx[:-1, :-1].ravel(), idx[1:, :-1].ravel(), idx[1:, 1:].ravel(), idx[:-1, 1:].ravel()
    t = np.hstack([np.vstack([a, b, c]), np.vstack([a, c, d])])
    mats = {"fs": Material(206000.0, 0.3)}

    def solve(k):
        mdl = from_arrays(k * p, t, np.zeros(t.shape[1], int), ("fs",), {}, curved=False)
        K_ = stiffness(mdl, mats, 10.0)
        xy = mdl.node_coords()
        rr = np.hypot(*xy)
        f = np.zeros(mdl.ndof)
        outer = np.nonzero(np.isclose(rr, 12.0 * k))[0]
        dofs = mdl.node_dofs(outer)
        tang = np.vstack([xy[1, outer], -xy[0, outer]]) / rr[outer]
        f[dofs[0]], f[dofs[1]] = k * 5.0 * tang[0], k * 5.0 * tang[1]
        fixed = mdl.node_dofs(np.nonzero(np.isclose(rr, 10.0 * k))[0]).ravel()
        free = np.setdiff1d(np.arange(mdl.ndof), fixed)
        u = np.zeros(mdl.ndof)
        u[free] = spsolve(K_[free][:, free].tocsc(), f[free])
        return K_, u, stress_at_quadrature(mdl, mats, u)

    K1, u1, s1 = solve(1.0)
    for k in K:
        Kk, uk, sk = solve(k)
        assert abs(Kk - K1).max() <= 1e-9 * abs(K1).max()
        assert np.abs(uk - k * u1).max() <= 1e-9 * np.abs(k * u1).max()
        assert np.abs(sk - s1).max() <= 1e-9 * np.abs(s1).max()
