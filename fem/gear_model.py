"""The gear pair of a case (``spec/fea_model.md``): bodies, constraints, contacts, steps, metrics.

Frames and placement: global frame, gear centre at the origin (mm); at WG angle φ2 = 0 the cam's
major axis, FS tooth 0's axis and CS tooth-space 0's axis lie on +Y; tooth k's axis is at polar
angle 2πk/z measured from +Y towards +X (meshing/teeth.json). The tooth index of a point is
round(atan2(x, y)·z/2π) mod z.

Modelling rules (documented choices):

- Half-turn symmetry (:mod:`fem.symmetry`): on a point-symmetric mesh (``mesh.symmetry``) with
  even tooth counts and a point-symmetric cam, every node is tied to its partner at −X, u_j = −u_i,
  so the factorised system holds one half of the unknowns; every output is still the whole ring's.
  ``fea.symmetry = "off"`` solves the whole ring on the same mesh.
- FS: the bore's mean rigid rotation is held at zero (spec). Its rigid translation is held too:
  by the half-turn ties, or on a mesh without the symmetry by tying the two bore nodes on the
  minor axis, u_B = −u_A: the two-lobe cam is 180°-symmetric, u(−X) = −u(X), so the tie's exact
  reaction is zero; it is reported (≈ 0). Without it the FS is singular until the cam holds it.
- CS: the outer boundary is tied to a rigid ring, one rotation θ_cs (translations held), torque T
  on θ_cs. ``cs_model = "rigid"`` ties every CS node to the ring. During assembly θ_cs is held
  exactly (``Problem.hold``: the CS is the fixed body while the FS is put in); in the load step a weak spring
  (1e-6 of E·b·r_p², the scale of the ring's torsional stiffness) keeps θ_cs defined while no tooth
  touches; its moment is reported (relative size ~1e-5 of T).
- Assembly = axial insertion: the cam grows from the bore circle to its contour (λ = 0 → 1) with
  FS–cam contact only; then, at λ = 1, FS–CS contact is switched on (one "insertion" increment).
  The FS is meshed undeformed, so before the cam has deformed it FS teeth near the minor axis sit
  inside CS teeth; the real FS is inserted axially after deformation. At insertion a slave node is
  a contact candidate if its gap is ≥ −insert_tol (µm); a deeper node would mean the deformed FS
  cannot be inserted: such nodes are excluded and counted in the summary (they should be 0).
"""
from __future__ import annotations

import math
import time
import warnings
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from scipy.spatial import cKDTree

from . import elasticity, stress_maxima
from .constraints import ConstraintBuilder, mean_motion_rows
from .contact import ContactPair
from .material import Material
from .model import Model, load_msh
from .hertz import e_star_plane_stress, tip_round_contacts
from .tips import tip_zones
from .resolution import contact_zones
from .recovery import L2Projection, facet_trace, nodal_stress, principal, von_mises
from .rigid import CamContour
from .solver import Problem, Settings, Step
from .total_lagrangian import TotalLagrangian
from .symmetry import half_turn_pairs
from .surface import Surface, p2_line_shape

FS_SLAVE = ("fs_flanks", "fs_tips")
CS_MASTER = ("cs_flanks", "cs_tips", "cs_fillets", "cs_bottoms")
FILLET_SAMPLES = 9   # samples per root-fillet facet (ends included): the quadratic trace of a P2 field
                     # between nodes; 9 puts a sample within 1/16 of the facet from any interior peak


def tooth_index(xy: np.ndarray, z: int) -> np.ndarray:
    """Index of the tooth whose axis is nearest to the points xy (2, ...) (angle from +Y to +X)."""
    ang = np.arctan2(xy[0], xy[1])
    return np.mod(np.rint(ang * z / (2 * math.pi)).astype(np.int64), z)


@dataclass
class GearFEA:
    """Assembled model and solver of one design."""

    case: object
    model: Model
    materials: dict
    problem: Problem
    cam: ContactPair
    flanks: ContactPair
    theta_col: int | None
    timings: dict
    excluded_at_insertion: int = 0
    backlash_closed_rad: float = 0.0   # rigid CS rotation before the torque (close_backlash)
    mesh_path: Path | None = None   # its teeth.json (beside it) carries the FS tip points
    symmetry: dict | None = None    # the half-turn reduction (fem.symmetry): used?, pairs, solved DOFs
    flanks_full: ContactPair | None = None   # the whole flank surface (= flanks unless that is one half)
    _projection: L2Projection | None = None  # the stress recovery's L2 projection (its mass matrix kept)

    # ---------------------------------------------------------------- construction
    @classmethod
    def build(cls, case, mesh_path: str | Path) -> "GearFEA":
        f = case.fea
        t0 = time.perf_counter()
        model = load_msh(mesh_path, ("fs", "cs"))
        t1 = time.perf_counter()
        mats = {"fs": Material(f.E_fs, f.nu_fs), "cs": Material(f.E_cs, f.nu_cs)}
        K = elasticity.stiffness(model, mats, f.face_width)
        # geometrically nonlinear (fea.kinematics): both bodies' internal forces total Lagrangian;
        # the tangent reassembled on the FS, whose rim the cam turns by ≈ 2w0/r_m (0.03 rad on
        # dca160); the CS's tangent is its linear stiffness (its displacement gradients stay
        # ≤ ~1e-3: a Newton contraction of that size, the residual and so the solution exact)
        elastic = (TotalLagrangian(model, mats, f.face_width, tangent_elements=model.body_elements("fs"))
                   if f.kinematics == "nonlinear" else None)
        t2 = time.perf_counter()
        bore = Surface.from_model(model, "fs_bore")
        cb = ConstraintBuilder(model.ndof)
        X = model.node_coords()
        ring_nodes = model.body_nodes("cs") if f.cs_model == "rigid" else model.facet_nodes("cs_outer")
        turn = cls._half_turn(case, model, X)
        sym = None
        if turn is not None:     # the ties leave the θ_cs ring's nodes out (the ring is symmetric by itself)
            ring = np.zeros(X.shape[1], dtype=bool)
            ring[ring_nodes] = True
            keep = ~(ring[turn[0]] | ring[turn[1]])
            sym = (turn[0][keep], turn[1][keep])
        if sym is not None:
            # the half-turn symmetry (fem.symmetry): u_j = −u_i for every partner pair; it holds
            # the FS's rigid translation too
            cb.tie(model.node_dofs(sym[0]), model.node_dofs(sym[1]), -1.0)
        else:
            # the FS's rigid translation: held by tying the two bore nodes on the minor axis (u(−X) =
            # −u(X), which the solution of the two-lobe cam has); its rotation by the bore's mean
            # rotation row. (Mean-translation rows would do the same at the price of four more border
            # solves per factorisation: fem.linsolve.)
            bn = model.facet_nodes("fs_bore")
            Xb = X[:, bn]
            a = int(np.argmax(Xb[0]))
            b = int(np.argmin(np.hypot(*(Xb + Xb[:, [a]]))))
            off = float(np.hypot(*(Xb[:, b] + Xb[:, a])))
            if off > 1e-6 * case.r_m:   # still holds the translation; its reaction is then not exactly 0
                warnings.warn(f"{mesh_path}: the bore node opposite {Xb[:, a].round(6).tolist()} is {off:.3g} mm "
                              "off the antipode; the FS translation tie carries a small reaction (reported)")
            cb.tie(model.node_dofs(bn[[b]]), model.node_dofs(bn[[a]]), -1.0)
        mean_motion_rows(cb, bore, "fs_bore", translation=False)
        cb.rigid_ring("theta_cs", model.node_dofs(ring_nodes), X[:, ring_nodes])
        dm = cb.build()
        E = f.E_fs
        cam = ContactPair("fs_bore-cam", bore, CamContour.from_curve(case.neutral, case.gear.t / 2, 0.0),
                          f.face_width, model.ndof, eps=f.penalty_factor * E / case.r_m)
        fs_slave, cs_master = Surface.from_model(model, FS_SLAVE), Surface.from_model(model, CS_MASTER)

        def flank_pair(slave, mirror=None):
            p = ContactPair("fs-cs flanks", slave, cs_master, f.face_width, model.ndof,
                            eps=f.penalty_factor * E / case.gear.m, search_radius=0.25 * case.gear.m,
                            enabled=False, mirror=mirror)
            # flanks: the pressure-error check (solver docstring) with E* of the two plane-stress bodies
            p.pressure_modulus = e_star_plane_stress(f.E_fs, f.E_cs if f.cs_model == "elastic" else math.inf)
            return p

        fl_full = flank_pair(fs_slave)
        half = cls._flank_half(case, model, fs_slave, turn) if sym is not None else None
        # on the half-turn model the solver's flank pair is one half of the FS flanks, its forces
        # completed by their turned images (ContactPair.mirror); fl_full reports the whole ring
        fl = flank_pair(fs_slave.subset(half[0]), half[1]) if half is not None else fl_full
        settings = Settings(rtol=f.newton_rtol, max_penetration=f.max_penetration_um * 1e-3,
                            pressure_rtol=f.pressure_rtol,
                            max_newton=f.newton_max_iter, max_cutbacks=f.max_cutbacks)
        th = dm.extra["theta_cs"]
        pr = Problem(K, dm, [cam, fl], settings, step_caps={th: 2e-3}, held={th},
                     label=f"{case.name}/{Path(mesh_path).parent.parent.name}", elastic=elastic)
        timings = {"load_mesh_s": t1 - t0, "stiffness_s": t2 - t1, "setup_s": time.perf_counter() - t2}
        symmetry = {"half_turn": sym is not None, "pairs": 0 if sym is None else int(sym[0].size),
                    "solved_dofs": int(dm.nq), "dofs": int(model.ndof)}
        symmetry["flank_pair"] = "half" if half is not None else "whole"
        return cls(case, model, mats, pr, cam, fl, th, timings, mesh_path=Path(mesh_path), symmetry=symmetry,
                   flanks_full=fl_full)

    @staticmethod
    def _half_turn(case, model: Model, X: np.ndarray):
        """(nodes, partners) of every half-turn pair when ``fea.symmetry = "auto"`` and the problem
        is symmetric (even tooth counts, a point-symmetric cam and mesh), else None."""
        if case.fea.symmetry != "auto" or case.gear.zf % 2 or case.gear.zc % 2:
            return None
        if not case.neutral.is_point_symmetric(case.gear.t / 2):
            return None
        return half_turn_pairs(X, [model.body_nodes("fs"), model.body_nodes("cs")])

    @staticmethod
    def _flank_half(case, model: Model, slave: Surface, turn) -> tuple[np.ndarray, np.ndarray] | None:
        """(facet mask of one half of the flank slave surface, the DOF permutation of the half
        turn) for the half-turn flank pair, or None. The half: the slave facets whose midpoint's
        polar angle lies in [a, a + π), a between two FS teeth (no tooth's flanks straddle it);
        None if some slave node would belong to both halves."""
        if turn is None:
            return None
        zf = case.gear.zf
        a = 2 * math.pi * (zf // 4 + 0.5) / zf
        ang = np.arctan2(slave.X[0, 2], slave.X[1, 2])
        keep = np.mod(ang - a, 2 * math.pi) < math.pi
        xd = slave.dofs[0, :2]
        if np.intersect1d(xd[:, keep].ravel(), xd[:, ~keep].ravel()).size or keep.sum() * 2 != keep.size:
            return None
        mirror = np.arange(model.ndof)
        di, dj = model.node_dofs(turn[0]), model.node_dofs(turn[1])
        mirror[di.ravel()], mirror[dj.ravel()] = dj.ravel(), di.ravel()
        return keep, mirror

    # ---------------------------------------------------------------- steps
    def _cam_at(self, lam: float) -> None:
        c = self.case
        self.cam.master = CamContour.from_curve(c.neutral, c.gear.t / 2, lam)

    def run_assembly(self) -> list[dict]:
        f = self.case.fea
        pr = self.problem
        zero = np.zeros(pr.dofmap.nq)

        def grow(t):
            self._cam_at(t)
            return zero

        t0 = time.perf_counter()
        recs = pr.run_step(Step("assembly", f.assembly_increments, apply=grow))
        tol = f.insert_tol_um * 1e-3

        def insert(t, u, pairs):
            if self.flanks.enabled:
                return
            # (on the half-turn model the pair is one half: the other half's excluded nodes are its turned ones)
            self.excluded_at_insertion = self.flanks.insert(u, tol) * (2 if self.flanks.mirror is not None else 1)

        recs += pr.run_step(Step("insertion", 1, apply=lambda t: zero, on_start=insert))
        self.timings["assembly_s"] = time.perf_counter() - t0
        return recs

    def run_load(self) -> list[dict]:
        f = self.case.fea
        pr = self.problem
        T = f.torque * 1e3  # N·mm
        k_scale = f.E_fs * f.face_width * self.case.r_p**2  # N·mm/rad: order of the ring's torsional stiffness
        pr.release(self.theta_col)   # θ_cs was held exactly (Problem.hold) during the assembly
        pr.set_q_spring(self.theta_col, 1e-6 * k_scale)
        # stiff tooth contacts: let a full Newton step through when it lowers the residual, so that
        # every pair it brings into contact is activated at once (the energy line search alone
        # admits one new pair per iteration)
        pr.full_step_if_residual_drops = True
        fq = np.zeros(pr.dofmap.nq)
        fq[self.theta_col] = T
        t0 = time.perf_counter()
        self.backlash_closed_rad = self.close_backlash()
        recs = pr.run_step(Step("load", f.load_increments, apply=lambda t: t * fq))
        self.timings["load_s"] = time.perf_counter() - t0
        return recs

    def close_backlash(self, tol: float = 1e-6, max_iter: int = 30) -> float:
        """Rotate the CS rigidly (small rotation about the origin) until its flanks touch the FS's,
        when no flank node carries pressure after insertion (a CS with added backlash, e.g.
        ``cs_profile.offset``): without it the first torque increment meets a CS held only by the
        weak θ spring and jumps far past the first contact, and Newton does not recover from the
        deep penetrations. The rotation is a zero-energy mode of the CS (no strain, K r = 0), so the
        state stays in equilibrium; θ_cs then includes it, as the rig's lost motion would.

        The angle is the root of f(θ) = the smallest weighted gap of the candidate nodes, found to
        ``tol`` (mm): a linear prediction min(gap / closing rate) over the closing nodes (the rate by
        a 1 µrad difference), then, where it overshoots (f < −tol: a node's gap is not linear in θ,
        e.g. its foot point moves to another CS facet), regula falsi on the bracket. Returns the
        angle (rad; 0 when a flank already carries load or nothing closes)."""
        pr, fl = self.problem, self.flanks
        st = fl.evaluate(pr.u())
        ok = st.node_ok & np.isfinite(st.gn)
        if not ok.any() or (st.pn[ok] > 0).any():
            return 0.0
        X = self.model.node_coords()
        nodes = self.model.body_nodes("cs")
        dofs = self.model.node_dofs(nodes)
        r = np.zeros(self.model.ndof)
        r[dofs[0]], r[dofs[1]] = -X[1, nodes], X[0, nodes]
        T = pr.dofmap.T
        mode = (T.T @ r) / np.asarray(T.multiply(T).sum(axis=0)).ravel().clip(min=1e-300)
        q0 = pr.q.copy()

        def gaps(theta):
            s_ = fl.evaluate(pr.u(q0 + theta * mode))
            return s_.gn, s_.node_ok & np.isfinite(s_.gn)

        def f(theta):
            g, m = gaps(theta)
            return float(g[m].min()) if m.any() else np.inf

        h = 1e-6
        lo, f_lo, hi, f_hi = 0.0, float(st.gn[ok].min()), None, None
        for _ in range(max_iter):
            if abs(f_lo) <= tol or (hi is not None and hi - lo <= 1e-15):
                break
            if hi is None:  # linear prediction from the lower end
                g0, m0 = gaps(lo)
                g1, _ = gaps(lo + h)
                rate = (g1 - g0) / h
                closing = m0 & np.isfinite(g1) & (rate < 0)
                if not closing.any():
                    break
                t = lo + float(np.min(np.maximum(g0[closing], 0.0) / -rate[closing]))
            else:           # regula falsi on the bracket [lo, hi], f(lo) > 0 > f(hi)
                t = lo + (hi - lo) * f_lo / (f_lo - f_hi)
            ft = f(t)
            if ft < -tol:
                hi, f_hi = t, ft
            else:
                lo, f_lo = t, ft
        if lo == 0.0:
            return 0.0
        pr.q = q0 + lo * mode
        return lo

    # ---------------------------------------------------------------- metrics
    def stress_at_quadrature(self, u: np.ndarray) -> np.ndarray:
        """(3, ne, nq) σxx, σyy, τxy (MPa) at the quadrature points: Cauchy stresses of the
        nonlinear model (global frame, at the material points), the linear stresses otherwise."""
        el = self.problem.elastic
        return el.stress(u) if el is not None else elasticity.stress_at_quadrature(self.model, self.materials, u)

    @property
    def whole_flanks(self) -> ContactPair:
        """The flank pair on the whole FS flank surface (for metrics)."""
        return self.flanks_full if self.flanks_full is not None else self.flanks

    def _sync_whole_flanks(self) -> ContactPair:
        """The whole-surface flank pair with the node state (multipliers, candidates, penalties) of
        the solver's half pair, each node taking its own or its turned partner's (point symmetry)."""
        fl, full = self.flanks, self.whole_flanks
        if full is fl:
            return fl
        d = full.node_xdof
        own = np.minimum(np.searchsorted(fl.node_xdof, d), fl.node_xdof.size - 1)
        turned = np.minimum(np.searchsorted(fl.node_xdof, fl.mirror[d]), fl.node_xdof.size - 1)
        mine = fl.node_xdof[own] == d
        idx = np.where(mine, own, turned)
        if not np.array_equal(fl.node_xdof[idx], np.where(mine, d, fl.mirror[d])):
            raise RuntimeError("half-turn flank pair: a slave node of the whole surface has no node in the half")
        full.lam, full.candidate, full.eps = fl.lam[idx], fl.candidate[idx], fl.eps[idx]
        full.enabled = fl.enabled
        return full

    def metrics(self, torque_nmm: float) -> tuple[dict, dict]:
        """Every metric of fea_model.md for the current state; and the nodal fields for export."""
        t0 = time.perf_counter()
        model, pr = self.model, self.problem
        flanks = self._sync_whole_flanks()
        u = pr.u()
        if self._projection is None:
            self._projection = L2Projection(model)
        sq = self.stress_at_quadrature(u)
        S = nodal_stress(model, self.materials, u, self._projection, stress_q=sq)
        vm = von_mises(S)
        s1, s2 = principal(S)
        X = model.node_coords()
        d = model.node_dofs(np.arange(X.shape[1]))
        U = np.stack([u[d[0]], u[d[1]]])
        out = self._von_mises_maxima(vm)
        out["root_fillet"] = self._root_fillets(S)
        st_cam, st_fl = self.cam.evaluate(u), flanks.evaluate(u)
        out["contact"], Fq, ft, loaded = self._contact_metrics(flanks, st_cam, st_fl, torque_nmm)
        out.update(stress_maxima.fea_summary(self.case, model, self.materials, u, flanks.slave.X[:, 2],
                                             flanks.slave.length, st_fl.p, Fq.sum(axis=1), ft,
                                             flanks.master.X, np.flatnonzero(loaded), stress_q=sq))
        out["tip_clearance_minor_axis"] = self.tip_clearance(u)
        th = float(pr.q[self.theta_col])
        out["theta_cs_rad"] = th
        out["torsional_stiffness_Nmm_per_rad"] = (torque_nmm / th) if (torque_nmm and th) else None
        out["reactions"] = self._reactions(X, d, th)
        out["max_displacement_mm"] = float(np.hypot(*U).max())
        self.timings["metrics_s"] = time.perf_counter() - t0
        pn = np.zeros(X.shape[1])
        self._nodal_pressure(st_cam, self.cam, pn)
        self._nodal_pressure(st_fl, flanks, pn)
        fields = {"U": U, "S": S, "vm": vm, "s1": s1, "s2": s2, "pressure": pn,
                  "flank_state": st_fl, "cam_state": st_cam}
        return out, fields

    def _von_mises_maxima(self, vm: np.ndarray) -> dict:
        """The largest nodal von Mises stress (MPa) of the FS (with its tooth) and of the CS
        (None for a rigid CS), with its position (mm, polar angle from +Y)."""
        model, zf = self.model, self.case.gear.zf
        X = model.node_coords()
        nodes_fs, nodes_cs = model.body_nodes("fs"), model.body_nodes("cs")

        def vm_max(nodes):
            i = nodes[np.argmax(vm[nodes])]
            return {"von_mises_MPa": float(vm[i]), "x_mm": float(X[0, i]), "y_mm": float(X[1, i]),
                    "angle_deg": float(np.degrees(np.arctan2(X[0, i], X[1, i]))),
                    "r_mm": float(np.hypot(*X[:, i]))}

        out = {"fs_max_von_mises": vm_max(nodes_fs)}
        out["fs_max_von_mises"]["tooth"] = int(tooth_index(X[:, [nodes_fs[np.argmax(vm[nodes_fs])]]], zf)[0])
        out["cs_max_von_mises"] = vm_max(nodes_cs) if self.case.fea.cs_model == "elastic" else None
        return out

    def _root_fillets(self, S: np.ndarray) -> dict:
        """Per FS tooth, the largest σ1 and von Mises stress (MPa) along its root fillets: the P2
        trace of the recovered stress S sampled between the nodes (FILLET_SAMPLES per facet), not
        only at its nodes."""
        model, zf = self.model, self.case.gear.zf
        Sf, xf = facet_trace(model, S, model.facets["fs_root_fillets"], FILLET_SAMPLES)
        s1f, vmf = principal(Sf)[0].max(axis=1), von_mises(Sf).max(axis=1)
        tk = tooth_index(xf[:, :, FILLET_SAMPLES // 2], zf)
        root_s1 = np.full(zf, -np.inf)
        root_vm = np.zeros(zf)
        np.maximum.at(root_s1, tk, s1f)
        np.maximum.at(root_vm, tk, vmf)
        return {"max_principal_MPa": root_s1.tolist(), "von_mises_MPa": root_vm.tolist()}

    def _contact_metrics(self, flanks: ContactPair, st_cam, st_fl, torque_nmm: float):
        """The contact metrics (N, MPa, N·mm) of the tooth pairs and the cam, and the arrays the
        stress summary reads: (metrics, point forces Fq (nf, nq) N, FS tooth of each slave facet,
        loaded-pair mask)."""
        zf = self.case.gear.zf
        Fq = flanks.w * st_fl.p                           # (nf, nq) normal force (N)
        ft = tooth_index(flanks.slave.X[:, 2], zf)       # FS tooth of each slave facet
        force = np.bincount(ft, weights=Fq.sum(axis=1), minlength=zf)
        peak = np.zeros(zf)
        np.maximum.at(peak, np.repeat(ft, Fq.shape[1]), st_fl.p.ravel())
        # contact resolution: slave facets carrying pressure per pair (a Hertzian patch needs several
        # elements across it; one or two mean the peak pressure and the contact compliance, and so
        # the load sharing, are set by the mesh)
        n_facets = np.bincount(ft, weights=(st_fl.p.max(axis=1) > 0).astype(float), minlength=zf).astype(int)
        total = force.sum()
        share = force / total if total > 0 else np.zeros(zf)
        loaded = force > 0.01 * force.max() if total > 0 else np.zeros(zf, bool)
        # torque carried by the teeth: moment about the origin of the tooth contact forces on the FS
        # (= minus their moment on the CS, which balances the torque T applied to the CS ring)
        fx, fy = Fq * st_fl.normal[0], Fq * st_fl.normal[1]
        m_teeth = float(np.sum(st_fl.x[0] * fy - st_fl.x[1] * fx))
        out = {
            "pair_force_N": force.tolist(), "pair_peak_pressure_MPa": peak.tolist(),
            "pair_contact_facets": n_facets.tolist(),
            "load_share": share.tolist(), "loaded_pairs": int(loaded.sum()),
            "loaded_pair_teeth": np.flatnonzero(loaded).tolist(),
            "total_normal_force_N": float(total),
            "torque_carried_by_teeth_Nmm": m_teeth,
            "torque_applied_Nmm": float(torque_nmm),
            "torque_balance_rel": (float(abs(m_teeth - torque_nmm) / torque_nmm) if torque_nmm else None),
            "max_penetration_um": 1e3 * max(self.cam.penetration(st_cam), flanks.penetration(st_fl)),
            # pressure the flanks' remaining penetration stands for / their peak (bound fea.pressure_rtol)
            "flank_pressure_error": flanks.pressure_error(st_fl),
            "cam_total_force_N": float(np.sum(self.cam.w * st_cam.p)),
            "cam_peak_pressure_MPa": float(st_cam.p.max()),
            "cam_resultant_N": self.cam.force_vector(st_cam).tolist(),
            # the fixed rigid cam reacts a moment on the FS (ideal frictionless value: T·(zc−zf)/zc)
            "cam_torque_on_fs_Nmm": self.cam.torque(st_cam),
            "cam_contact_arc_deg": float(self._cam_arc(st_cam)),
            **self._bore_on_cam(st_cam),
            "excluded_at_insertion": self.excluded_at_insertion,
            "backlash_closed_rad": self.backlash_closed_rad,   # CS rotated to first contact before the torque
            **self._tip_hertz(force),
            **self._tip_zones(st_fl, Fq, ft, force),
            **contact_zones(self.model.mesh.facets[:, flanks.slave.facets], st_fl.p.max(axis=1) > 0,
                            Fq.sum(axis=1), ft, flanks.slave.X[:, 2], force),
        }
        return out, Fq, ft, loaded

    def _reactions(self, X: np.ndarray, d: np.ndarray, theta: float) -> dict:
        """The constraint reactions: the FS bore's resultant force (N) and moment (N·mm) of the
        multiplier rows and ties, every row's generalised reaction, and the θ_cs spring's moment."""
        pr = self.problem
        rv = pr.constraint_reaction_vector()
        rx, ry = rv[d[0]], rv[d[1]]
        return {"fs_bore_force_x_N": float(rx.sum()), "fs_bore_force_y_N": float(ry.sum()),
                "fs_bore_moment_Nmm": float(np.sum(X[0] * ry - X[1] * rx)),
                "rows": pr.reaction_rows(),
                "theta_spring_Nmm": float(pr.q_springs.get(self.theta_col, 0.0) * theta)}

    def _tip_hertz(self, force: np.ndarray) -> dict:
        """Hertz line contact of each pair's force on the FS tip round (plane stress, CS flank
        curvature left out: ≤ 4 % on dca160, see :mod:`fem.hertz`): a reference for the FE tip
        contact, exact when the whole pair force is on the round; where the convex arc shares it,
        the resolved FE peak is lower (``_tip_zones`` says whether it is resolved). Empty without
        a tip round (a sharp tip: singular)."""
        f, rt = self.case.fea, self.case.dca.tip_round
        if rt <= 0:
            return {}
        bp = tip_round_contacts(force, f.face_width, rt, f.E_fs, f.E_cs if f.cs_model == "elastic" else math.inf)
        return {"pair_tip_hertz_p0_MPa": [p for _, p in bp],
                "pair_tip_hertz_half_width_um": [1e3 * b for b, _ in bp],
                "tip_hertz_p0_max_MPa": float(max(p for _, p in bp)),
                "tip_round_mm": rt}

    def _tip_zones(self, st, Fq: np.ndarray, ft: np.ndarray, force: np.ndarray) -> dict:
        """The part of each pair's contact at the FS tip, and whether the mesh resolves it
        (:func:`fem.tips.tip_zones`); the tip points are where the convex arc meets the tip round,
        written by the mesh stage to ``teeth.json`` (``fs.tip_points_s1_mm``), turned to each tooth."""
        import json

        from conjugate.geometry.plane import rot

        case = self.case
        zf = case.gear.zf
        side = self.mesh_path.parent / "teeth.json"
        fs_info = json.loads(side.read_text())["fs"] if side.is_file() else {}
        if "tip_points_s1_mm" not in fs_info:
            raise FileNotFoundError(f"{side}: no FS tip points (a mesh from older code: rerun the mesh stage)")
        q = np.asarray(fs_info["tip_points_s1_mm"], float) + [0.0, case.r_m]
        tips = np.stack([rot(2 * math.pi * k / zf, q) for k in range(zf)])    # (zf, 2 sides, 2)
        zone = case.mesh.tip_core_radius if case.mesh.tip_core_radius > 0 else case.mesh.patch_radius
        return tip_zones(self.whole_flanks.slave.X[:, 2], self.whole_flanks.slave.length, st.p.max(axis=1) > 0,
                         Fq.sum(axis=1), ft, tips, zone, force)

    def _cam_arc(self, st) -> float:
        """Angular extent (deg) of the bore in contact with the cam (pressure > 1 % of its peak)."""
        if st.p.max() <= 0:
            return 0.0
        on = st.p > 0.01 * st.p.max()
        w = self.cam.w / self.case.fea.face_width
        return float(np.degrees(np.sum(w[on]) / (self.case.r_m - self.case.gear.t / 2)))

    def _bore_on_cam(self, st) -> dict:
        """Where the bore sits on the cam: the contact extent from the major axis (deg; the largest
        angle of a bore node carrying any pressure, the mean over the four half-lobes) and the
        bore–cam gap at the minor axis (µm; the nodal gap of the bore node nearest each end of
        the minor axis, the mean of the two). A geometrically linear ring lifts off the cam by µm
        there (its first-order-inextensible rim is too long for the cam, docs/fem.md)."""
        Xn = self.model.node_coords()[:, self._vertex_nodes(self.cam)]
        ang = np.degrees(np.arctan2(Xn[0], Xn[1]))            # from +Y (major axis) towards +X
        on = st.pn > 0
        ext = []
        for lo, hi in ((0, 90), (-90, 0), (90, 180), (-180, -90)):
            sel = (ang >= lo) & (ang <= hi) & on
            if sel.any():
                a = np.abs(ang[sel])
                ext.append(float(np.max(np.minimum(a, 180 - a))))
        minor = [int(np.argmin(np.abs(ang - 90))), int(np.argmin(np.abs(ang + 90)))]
        return {"cam_contact_extent_deg": float(np.mean(ext)) if ext else 0.0,
                "bore_cam_gap_minor_axis_um": float(1e3 * np.mean(st.gn[minor])),
                "bore_nodes_in_contact": int(on.sum())}

    def _vertex_nodes(self, pair: ContactPair) -> np.ndarray:
        """P2 node index of each multiplier node of a pair (its slave vertices, in the pair's order)."""
        b = self.model.basis
        inv = np.empty(b.N, dtype=np.int64)
        inv[b.nodal_dofs[0]] = np.arange(b.nodal_dofs.shape[1])
        return inv[pair.node_xdof]

    def _nodal_pressure(self, st, pair: ContactPair, out: np.ndarray) -> None:
        """Vertex pressures P_j, and the P1 midpoint value on slave facets, into a nodal array."""
        v = self._vertex_nodes(pair)
        out[v] = np.maximum(out[v], st.pn)
        nv = self.model.mesh.nvertices
        mid = 0.5 * (st.pn[pair.node_of[0]] + st.pn[pair.node_of[1]])
        out[nv + pair.slave.facets] = np.maximum(out[nv + pair.slave.facets], mid)

    def tip_clearance(self, u: np.ndarray, half_window_deg: float = 10.0) -> dict:
        """Smallest FS–CS distance per FS tooth within ±half_window of the minor axis (±X), µm.

        Both deformed surfaces (FS tips and flanks; every CS tooth-space curve) are sampled at 9
        points per quadratic facet; the distance is the nearest-sample distance corrected by a
        projection on the sampled master polyline (error ≪ 0.01 µm at these sizes)."""
        zf = self.case.gear.zf
        sl, ms = self.whole_flanks.slave, self.whole_flanks.master
        s = np.linspace(0, 1, 9)
        N = p2_line_shape(s)
        xs = np.einsum("cif,is->cfs", sl.deformed_nodes(u), N)
        xm = np.einsum("cif,is->cfs", ms.deformed_nodes(u), N)
        ft = tooth_index(sl.X[:, 2], zf)
        ang = np.degrees(np.arctan2(sl.X[0, 2], sl.X[1, 2]))
        near = np.abs(np.abs(ang) - 90.0) <= half_window_deg
        P = xs[:, near].reshape(2, -1)
        tk = np.repeat(ft[near], s.size)
        M = xm.reshape(2, -1)
        tree = cKDTree(M.T)
        dist, idx = tree.query(P.T)
        # refine on the two polyline segments adjacent to the nearest sample
        seg = xm.shape[2]
        j = idx % seg
        best = dist.copy()
        for dj in (-1, 1):
            jj = j + dj
            ok = (jj >= 0) & (jj < seg)
            a = M[:, idx]
            bb = M[:, np.where(ok, idx + dj, idx)]
            v = bb - a
            L2 = np.maximum(np.sum(v * v, axis=0), 1e-300)
            tt = np.clip(np.sum((P - a) * v, axis=0) / L2, 0, 1)
            dd = np.hypot(*(P - a - tt * v))
            best = np.where(ok, np.minimum(best, dd), best)
        per = {}
        for k in np.unique(tk):
            per[int(k)] = float(1e3 * best[tk == k].min())
        return {"window_deg": half_window_deg, "per_tooth_um": per,
                "min_um": float(min(per.values())) if per else None}

    def convergence_stats(self) -> dict:
        pr = self.problem
        return {**pr.stats, **{f"linear_{k}": v for k, v in pr.lin.stats.items()}}
