"""Signed distance between two exact chains of lines and arcs, vectorised over rigid poses.

The gap between a moving chain A (the FS tooth, posed by (β, p): r2 = R(β)·r1 + p) and a
fixed chain B (the CS tooth space) is

    gap = min( min_{q ∈ A} sdf_B(q),  min_{v ∈ vertices(B)} sdf_A(v) )

with sdf_X > 0 on X's free side (outside the material). When the chains do not overlap this
is their exact minimum distance; when they overlap it is minus the deepest penetration of a
boundary point (exact while the deepest point is a common-normal point, i.e. for the shallow,
near-tangent overlaps of interest).

Exactness comes from enumerating the critical points instead of sampling: the minimum of sdf_B
along a smooth piece of A lies at an end of the piece or where the two pieces have a common
normal. Candidates: arc–arc (the point of A's circle on the line of centres that minimises
sdf_B), arc–line (A's circle point along the line's normal, towards B's material), line–arc
(the foot of B's centre on A's line, when B's free side is outside its circle),
A's vertices against B's pieces, B's vertices against A's pieces. A candidate counts only if both
feet lie inside their pieces. Since a piece that is not the nearest to a point can give a
spuriously low value, the minimum candidate is checked against the full chain distance of its
point and discarded if it is not the nearest piece, until a consistent one remains.
Every value is a closed-form circle/line distance in double precision: the error is ~1e-13 mm.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from conjugate.geometry.curves import Arc, Line, Piece
from conjugate.geometry.plane import tangent_at

ANG_TOL = 1e-12   # rad: feet exactly on a piece end count as inside
LEN_TOL = 1e-13   # mm


@dataclass(frozen=True)
class Chain:
    """A chain of pieces as arrays; free side = right ("right") or left of the running direction.

    Arcs: centre ac (na, 2), radius ar, unit vector amid (na, 2) towards the arc's angular middle,
    ahalf = cos(half-width + ANG_TOL) (a direction v is inside the arc iff v·amid ≥ |v|·ahalf), sign asgn
    (+1: free side inside the circle, so sdf = ρ − |q − c|; −1: sdf = |q − c| − ρ).
    Lines: ends l0, l1 (nl, 2), unit free-side normal ln. Vertices: non-G1 joints and chain ends.
    """

    ac: np.ndarray
    ar: np.ndarray
    amid: np.ndarray
    ahalf: np.ndarray
    asgn: np.ndarray
    l0: np.ndarray
    l1: np.ndarray
    ln: np.ndarray
    verts: np.ndarray

    @classmethod
    def from_pieces(cls, pieces: tuple[Piece, ...], free: str, kink_tol: float = 1e-9) -> "Chain":
        if free not in ("right", "left"):
            raise ValueError("free must be 'right' or 'left'")
        right = free == "right"
        ac, ar, amid, ahalf, asgn, l0, l1, ln = [], [], [], [], [], [], [], []
        for pc in pieces:
            if isinstance(pc, Arc):
                cw = pc.theta1 < pc.theta0
                ac.append(pc.center)
                ar.append(pc.radius)
                m = 0.5 * (pc.theta0 + pc.theta1)
                amid.append((np.cos(m), np.sin(m)))
                ahalf.append(np.cos(min(0.5 * abs(pc.theta1 - pc.theta0) + ANG_TOL, np.pi)))
                asgn.append(1.0 if cw == right else -1.0)
            else:
                t = np.subtract(pc.p1, pc.p0) / pc.length
                l0.append(pc.p0)
                l1.append(pc.p1)
                ln.append((t[1], -t[0]) if right else (-t[1], t[0]))
        verts = [pieces[0].p0]
        for a, b in zip(pieces[:-1], pieces[1:]):
            ta, tb = tangent_at(a, 1), tangent_at(b, 0)
            if abs(np.arctan2(ta[0] * tb[1] - ta[1] * tb[0], ta @ tb)) > kink_tol:
                verts.append(a.p1)
        verts.append(pieces[-1].p1)
        f = lambda x, s: np.asarray(x, dtype=float).reshape(s)  # noqa: E731
        return cls(f(ac, (-1, 2)), f(ar, (-1,)), f(amid, (-1, 2)), f(ahalf, (-1,)), f(asgn, (-1,)),
                   f(l0, (-1, 2)), f(l1, (-1, 2)), f(ln, (-1, 2)), f(verts, (-1, 2)))

    def posed(self, beta: np.ndarray, p: np.ndarray) -> "Chain":
        """The chain moved by r → R(β)·r + p for every pose; arrays gain a leading pose axis."""
        beta = np.asarray(beta, dtype=float)
        c, s = np.cos(beta)[:, None], np.sin(beta)[:, None]

        def pt(x):
            return np.stack([c * x[None, :, 0] + s * x[None, :, 1] + p[:, None, 0],
                             -s * x[None, :, 0] + c * x[None, :, 1] + p[:, None, 1]], -1)

        def vec(x):
            return np.stack([c * x[None, :, 0] + s * x[None, :, 1], -s * x[None, :, 0] + c * x[None, :, 1]], -1)

        P = len(beta)
        return Chain(pt(self.ac), np.broadcast_to(self.ar, (P, len(self.ar))), vec(self.amid),
                     np.broadcast_to(self.ahalf, (P, len(self.ahalf))),
                     np.broadcast_to(self.asgn, (P, len(self.asgn))),
                     pt(self.l0), pt(self.l1), vec(self.ln), pt(self.verts))

    def batched(self, P: int) -> "Chain":
        """A fixed chain with a leading pose axis of length P (broadcast views)."""
        b = lambda x: np.broadcast_to(x, (P, *x.shape))  # noqa: E731
        return Chain(*(b(getattr(self, k)) for k in ("ac", "ar", "amid", "ahalf", "asgn", "l0", "l1", "ln", "verts")))


def _in_arc(v: np.ndarray, mid: np.ndarray, cosh: np.ndarray, norm: np.ndarray | None = None) -> np.ndarray:
    """Direction v inside the arc (mid: unit middle direction, cosh: cos of the half-width)."""
    dot = v[..., 0] * mid[..., 0] + v[..., 1] * mid[..., 1]
    return dot >= (cosh if norm is None else norm * cosh)


def _arc_sd(q, c, r, mid, half, sgn):
    """sdf of points q (P, M, K, 2) to arcs (P, 1|M, K) with range mask."""
    v = q - c
    dist = np.sqrt(v[..., 0] ** 2 + v[..., 1] ** 2)
    return sgn * (r - dist), _in_arc(v, mid, half, dist)


def _dot(a, b):
    return a[..., 0] * b[..., 0] + a[..., 1] * b[..., 1]


def _line_sd(q, l0, l1, n):
    d = l1 - l0
    rel = q - l0
    t = _dot(rel, d) / _dot(d, d)
    ok = (t >= -LEN_TOL) & (t <= 1 + LEN_TOL)
    return _dot(rel, n), ok


def piece_sdf(q: np.ndarray, ch: Chain) -> tuple[np.ndarray, np.ndarray]:
    """Per-piece sdf of points q (P, M, 2) to a batched chain: values (P, M, na + nl), in-range mask."""
    qa = q[:, :, None, :]
    sa, oka = _arc_sd(qa, ch.ac[:, None], ch.ar[:, None], ch.amid[:, None], ch.ahalf[:, None], ch.asgn[:, None])
    sl, okl = _line_sd(qa, ch.l0[:, None], ch.l1[:, None], ch.ln[:, None])
    return np.concatenate([sa, sl], -1), np.concatenate([oka, okl], -1)


def nearest_abs(q: np.ndarray, ch: Chain) -> np.ndarray:
    """Distance (P, M) from q to the chain: nearest in-range piece foot or vertex."""
    s, ok = piece_sdf(q, ch)
    d = np.where(ok, np.abs(s), np.inf).min(-1)
    dv = np.linalg.norm(q[:, :, None, :] - ch.verts[:, None], axis=-1).min(-1)
    return np.minimum(d, dv)


def _candidates(A: Chain, B: Chain):
    """Candidate points and values: returns list of (q (P, M, 2), val (P, M), check_against)."""
    out = []
    P = A.ac.shape[0]
    # arc (A) – arc (B): the point of A's circle on the line of centres where sdf_B is smallest
    # (q = c_A − s_B·r_A·e: away from c_B when B's free side is inside its circle, towards it
    # otherwise); the other common-normal point is a maximum of sdf_B along the circle, and a
    # minimum at an arc end is an A vertex or, at a G1 joint, a critical point of the next piece.
    if A.ac.shape[1] and B.ac.shape[1]:
        e = B.ac[:, None] - A.ac[:, :, None]                      # (P, na, nb, 2)
        e = e / np.sqrt(_dot(e, e))[..., None]
        dirn = -B.asgn[:, None, :, None] * e
        q = A.ac[:, :, None] + A.ar[:, :, None, None] * dirn
        okA = _in_arc(dirn, A.amid[:, :, None], A.ahalf[:, :, None])
        val, okB = _arc_sd(q, B.ac[:, None], B.ar[:, None], B.amid[:, None], B.ahalf[:, None], B.asgn[:, None])
        out.append((q.reshape(P, -1, 2), np.where(okA & okB, val, np.inf).reshape(P, -1), "B"))
    # arc (A) – line (B): the point of A's circle furthest towards B's material side (−n)
    if A.ac.shape[1] and B.l0.shape[1]:
        dirn = -np.broadcast_to(B.ln[:, None], (P, A.ac.shape[1], B.ln.shape[1], 2))
        q = A.ac[:, :, None] + A.ar[:, :, None, None] * dirn
        okA = _in_arc(dirn, A.amid[:, :, None], A.ahalf[:, :, None])
        val, okB = _line_sd(q, B.l0[:, None], B.l1[:, None], B.ln[:, None])
        out.append((q.reshape(P, -1, 2), np.where(okA & okB, val, np.inf).reshape(P, -1), "B"))
    # line (A) – arc (B): foot of B's centre on A's line
    if A.l0.shape[1] and B.ac.shape[1]:
        d = A.l1 - A.l0
        t = _dot(B.ac[:, None] - A.l0[:, :, None], d[:, :, None]) / _dot(d, d)[:, :, None]
        okA = (t >= -LEN_TOL) & (t <= 1 + LEN_TOL)
        q = A.l0[:, :, None] + t[..., None] * d[:, :, None]
        val, okB = _arc_sd(q, B.ac[:, None], B.ar[:, None], B.amid[:, None], B.ahalf[:, None], B.asgn[:, None])
        okB &= B.asgn[:, None] < 0      # free inside B: sdf_B is concave along a line, minima at its ends
        out.append((q.reshape(P, -1, 2), np.where(okA & okB, val, np.inf).reshape(P, -1), "B"))
    # vertices of A against B's pieces, vertices of B against A's pieces
    for V, X, tag in ((A.verts, B, "B"), (B.verts, A, "A")):
        s, ok = piece_sdf(V, X)
        K = s.shape[-1]
        q = np.broadcast_to(V[:, :, None], (*s.shape, 2))
        out.append((q.reshape(P, -1, 2), np.where(ok, s, np.inf).reshape(P, -1), tag))
        del K
    # fallback (disengaged poses where no foot falls inside a piece): vertex–vertex distance,
    # an upper bound of the gap; never chosen when any exact candidate exists (see chain_gap)
    dvv = np.linalg.norm(A.verts[:, :, None] - B.verts[:, None], axis=-1)
    q = np.broadcast_to(A.verts[:, :, None], (*dvv.shape, 2))
    out.append((q.reshape(P, -1, 2), dvv.reshape(P, -1) + FALLBACK_OFFSET, "none"))
    return out


FALLBACK_OFFSET = 1e6  # mm: keeps the fallback behind every exact candidate


@dataclass(frozen=True)
class Gap:
    """Result per pose: signed gap (mm), the point on the moving chain A or on B realising it."""

    gap: np.ndarray
    point: np.ndarray
    rejected: int     # spurious candidates discarded by the nearest-piece check
    fallback: np.ndarray  # poses where only the vertex–vertex upper bound was available


def chain_gap(A: Chain, B: Chain, beta: np.ndarray, p: np.ndarray, chunk: int = 4000,
              max_reject: int = 2000) -> Gap:
    """Signed gap between chain A posed by (β, p) (arrays of P poses) and the fixed chain B (mm)."""
    beta = np.atleast_1d(np.asarray(beta, dtype=float))
    p = np.atleast_2d(np.asarray(p, dtype=float))
    gaps, pts, fbs, rej = [], [], [], 0
    for i in range(0, len(beta), chunk):
        Ap = A.posed(beta[i:i + chunk], p[i:i + chunk])
        Pn = Ap.ac.shape[0]
        Bb = B.batched(Pn)
        with np.errstate(invalid="ignore", divide="ignore"):   # concentric arcs: e = 0/0 → no candidate,
            cands = _candidates(Ap, Bb)                         # their constant sdf is taken at vertices
        q = np.concatenate([c[0] for c in cands], 1)
        val = np.concatenate([c[1] for c in cands], 1).copy()
        onB = np.concatenate([np.full(c[1].shape[1], c[2] == "B") for c in cands])
        isfb = np.concatenate([np.full(c[1].shape[1], c[2] == "none") for c in cands])
        rows = np.arange(Pn)
        todo = rows
        g = np.empty(Pn)
        gp = np.empty((Pn, 2))
        fb = np.zeros(Pn, bool)
        for _ in range(max_reject):
            j = np.argmin(val[todo], axis=1)
            v = val[todo, j]
            qq = q[todo, j]
            # nearest-piece check: |v| must be the point's distance to the chain it was measured on
            dref = np.full(len(todo), np.inf)
            ib = np.nonzero(onB[j] & ~isfb[j])[0]
            ia = np.nonzero(~onB[j] & ~isfb[j])[0]
            if len(ib):
                dref[ib] = nearest_abs(qq[ib, None], _take(Bb, todo[ib]))[:, 0]
            if len(ia):
                dref[ia] = nearest_abs(qq[ia, None], _take(Ap, todo[ia]))[:, 0]
            good = isfb[j] | (np.abs(v) <= dref + 1e-12)
            v = np.where(isfb[j], v - FALLBACK_OFFSET, v)
            g[todo[good]] = v[good]
            fb[todo[good]] = isfb[j][good]
            gp[todo[good]] = qq[good]
            bad = todo[~good]
            rej += len(bad)
            val[bad, j[~good]] = np.inf
            todo = bad
            if len(todo) == 0:
                break
        else:
            raise RuntimeError(f"chain_gap: {len(todo)} poses still inconsistent after {max_reject} rejections")
        gaps.append(g)
        pts.append(gp)
        fbs.append(fb)
    return Gap(np.concatenate(gaps), np.concatenate(pts), rej, np.concatenate(fbs))


def _take(ch: Chain, idx: np.ndarray) -> Chain:
    return Chain(*(getattr(ch, k)[idx] for k in ("ac", "ar", "amid", "ahalf", "asgn", "l0", "l1", "ln", "verts")))
