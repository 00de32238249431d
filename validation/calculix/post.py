"""Post-process a ring-on-cam CalculiX run (3-D expanded .frd + .dat RF).
Usage: post.py RUN CAMONLY_RUN [--quarter] [--profile]"""
import sys, math, re, json
import numpy as np
sys.path.insert(0, str(__import__("pathlib").Path(__file__).resolve().parents[2]))
from fem.rigid import CamContour  # noqa: E402

R_M, A, T = 24.745, 24.745 + 0.3175, 0.55
cam = CamContour.grown(R_M, A, T / 2, 1.0)
Rb = R_M - T / 2


def read_frd(fn):
    nodes, elems, blocks = {}, [], {}
    with open(fn) as f:
        lines = f.read().splitlines()
    i = 0
    while i < len(lines):
        ln = lines[i]
        if ln.startswith("    2C"):
            i += 1
            while not lines[i].startswith(" -3"):
                s = lines[i]
                nodes[int(s[3:13])] = (float(s[13:25]), float(s[25:37]), float(s[37:49]))
                i += 1
        elif ln.startswith("    3C"):
            i += 1
            cur = None
            while not lines[i].startswith(" -3"):
                s = lines[i]
                if s.startswith(" -1"):
                    p = s.split()
                    cur = [int(p[1]), int(p[4]), []]; elems.append(cur)
                else:
                    cur[2] += [int(v) for v in s.split()[1:]]
                i += 1
        elif ln.startswith(" -4"):
            name = ln.split()[1]
            ncomp = int(ln.split()[2])
            i += 1
            while lines[i].startswith(" -5"):
                i += 1
            d = {}
            while not lines[i].startswith(" -3"):
                s = lines[i]
                if s.startswith(" -1"):
                    vals = [float(s[13 + 12 * k: 25 + 12 * k]) for k in range((len(s) - 13) // 12)]
                    d[int(s[3:13])] = vals
                i += 1
            blocks[name] = d    # last increment wins
        i += 1
    return nodes, elems, blocks


def read_rf(fn):
    rf = {}
    txt = open(fn).read()
    part = txt.split("forces (fx,fy,fz) for set CAMN")[-1]
    for ln in part.splitlines()[1:]:
        p = ln.split()
        if p and not p[0].isdigit():
            break
        if len(p) == 4:
            rf[int(p[0])] = np.array([float(v) for v in p[1:3]])
    return rf


def read_inp(fn):
    xy, bore, cur = {}, [], None
    for ln in open(fn):
        if ln.startswith("*"):
            cur = "node" if ln.startswith("*NODE\n") or ln.strip() == "*NODE" else ("bore" if "NSET=BORE" in ln and ln.startswith("*NSET") else None)
            continue
        if cur == "node":
            p = ln.split(","); xy[int(p[0])] = (float(p[1]), float(p[2]))
        elif cur == "bore":
            bore.append(int(ln.split(",")[0]))
    return xy, bore


def read_dat_u(fn):
    txt = open(fn).read()
    if "displacements (vx,vy,vz) for set BORE" not in txt:
        return None
    part = txt.split("displacements (vx,vy,vz) for set BORE")[-1]
    u = {}
    for ln in part.splitlines()[1:]:
        p = ln.split()
        if len(p) == 4:
            u[int(p[0])] = (float(p[1]), float(p[2]))
        elif p and not p[0].isdigit():
            break
    return u


def figures(run, camrun, quarter=True, profile=False):
    nodes, elems, bl = read_frd(run + ".frd")
    xy, bore = read_inp(run + ".inp")
    ring_nodes = set()
    for e, mat, conn in elems:
        if mat == 1:                      # STEEL = the ring
            ring_nodes.update(conn)
    front = [n for n in ring_nodes if abs(math.hypot(nodes[n][0], nodes[n][1]) - Rb) < 2e-4 and nodes[n][2] > 4.99]
    fang = np.array([math.atan2(nodes[n][1], nodes[n][0]) for n in front])
    ids = np.array(bore)
    X = np.array([xy[n] for n in ids]).T
    bang = np.arctan2(X[1], X[0])
    o = np.argsort(fang); fs, fa = np.array(front)[o], fang[o]
    k = np.clip(np.searchsorted(fa, bang), 1, len(fa) - 1)
    k = np.where(np.abs(fa[k - 1] - bang) < np.abs(fa[k] - bang), k - 1, k)
    assert np.max(np.abs(fa[k] - bang)) < 1e-5
    fmap = fs[k]                                           # 2-D bore node -> front-face 3-D node
    ud = read_dat_u(run + ".dat")
    src = "dat"
    if ud is None:
        src = "frd"
        U = np.array([bl["DISP"][n][:2] for n in fmap]).T
    else:
        U = np.array([ud[n] for n in ids]).T
    S = np.array([bl["STRESS"][n] for n in fmap]).T          # sxx syy szz sxy syz szx
    x = X + U
    g = cam.gap(x)[0]
    th = np.degrees(np.arctan2(X[0], X[1]))                  # from +Y (major)
    fm = np.minimum(np.abs(th), 180 - np.abs(th))
    o = np.argsort(fm); ids, fmap, X, U, S, x, g, th, fm = ids[o], fmap[o], X[:, o], U[:, o], S[:, o], x[:, o], g[o], th[o], fm[o]
    C = bl.get("CONTACT", {})
    pr = np.array([C.get(n, [0, 0, 0, 0])[3] for n in fmap])
    copen = np.array([C.get(n, [np.inf])[0] for n in fmap])
    # all slave nodes (any z) for extent
    allp = [(n, v[3]) for n, v in C.items()]
    fm_all = []
    for n, p in allp:
        if p > 0:
            xx, yy, _ = nodes[n]
            a_ = math.degrees(math.atan2(xx, yy)); fm_all.append(min(abs(a_), 180 - abs(a_)))
    extent = max(fm_all) if fm_all else float("nan")
    al = np.arctan2(X[1], X[0])
    tvec = np.stack([-np.sin(al), np.cos(al)])
    hoop = S[0] * tvec[0] ** 2 + 2 * S[3] * tvec[0] * tvec[1] + S[1] * tvec[1] ** 2
    kmaj, kmin = np.argmin(np.abs(fm - 0)), np.argmin(np.abs(fm - 90))
    k45 = np.argmin(np.abs(fm - 45))
    rf, rf0 = read_rf(run + ".dat"), read_rf(camrun + ".dat")
    Fc = np.array([rf[n] - rf0[n] for n in rf])
    ncam = list(rf)
    er = np.array([xy[n] for n in ncam]); er = er / np.hypot(er[:, 0], er[:, 1])[:, None]
    # signed normal (≈ radial, within 1e-4) sum: the ring pushes the cam inwards. (|F| would
    # over-count: the quadratic master face spreads a slave force with negative corner weights.)
    force = abs(float(np.sum(Fc[:, 0] * er[:, 0] + Fc[:, 1] * er[:, 1]))) * (4 if quarter else 1)
    out = {"run": run, "u_source": src,
           "gap_minor_um": 1e3 * g[kmin], "gap_45_um": 1e3 * g[k45],
           "u_r_minor_mm": float(np.hypot(*x[:, kmin]) - np.hypot(*X[:, kmin])),
           "extent_deg": extent,
           "extent_front_deg": float(fm[pr > 0].max()) if np.any(pr > 0) else float("nan"),
           "hoop_major_MPa": float(hoop[kmaj]), "hoop_minor_MPa": float(hoop[kmin]),
           "force_N": force,
           "max_pen_analytic_nm": float(-1e6 * g.min()),
           "max_pen_facet_nm": float(-1e6 * np.min(copen[np.isfinite(copen)])) if np.any(np.isfinite(copen)) else None,
           "max_p_MPa": float(pr.max())}
    if profile:
        sel = (fm >= 50) & (fm <= 62.01)
        out["profile"] = [(round(float(f), 3), round(1e6 * float(gg), 3), float(p)) for f, gg, p in zip(fm[sel], g[sel], pr[sel])]
    return out


if __name__ == "__main__":
    r = figures(sys.argv[1], sys.argv[2], "--full" not in sys.argv, "--profile" in sys.argv)
    prof = r.pop("profile", None)
    print(json.dumps({k: (round(v, 5) if isinstance(v, float) else v) for k, v in r.items()}))
    if prof:
        print("angle_from_major_deg  gap_nm  CPRESS_MPa (front-face bore nodes)")
        for row in prof:
            print("%8.3f %10.3f %12.4e" % row)
