"""Generate a CalculiX deck: plain ring (CPS8, n_r x n_t) pushed out by a kinematic cam (one layer
of CPS8, all nodes prescribed), frictionless node-to-surface penalty contact (LINEAR).
Usage: gen.py NAME [--nlgeom] [--K 1e6] [--sinf 1e-4] [--ncam 2000] [--quarter] [--inc0 0.05 --incmax 0.1]
Angles: alpha from +X counterclockwise; major axis (a) on +Y."""
import argparse, math, sys
import numpy as np
sys.path.insert(0, str(__import__("pathlib").Path(__file__).resolve().parents[2]))
from fem.rigid import CamContour  # noqa: E402

E, NU = 206000.0, 0.3
R_M, A, T = 24.745, 24.745 + 0.3175, 0.55

p = argparse.ArgumentParser()
p.add_argument("name"); p.add_argument("--nlgeom", action="store_true")
p.add_argument("--K", type=float, default=1e6); p.add_argument("--sinf", type=float, default=1e-4)
p.add_argument("--c0", type=float, default=None)
p.add_argument("--ncam", type=int, default=2000); p.add_argument("--nt", type=int, default=2000)
p.add_argument("--nr", type=int, default=4); p.add_argument("--quarter", action="store_true")
p.add_argument("--inc0", type=float, default=0.05); p.add_argument("--incmax", type=float, default=0.1)
p.add_argument("--camE", type=float, default=1000.0)
p.add_argument("--camonly", action="store_true")
p.add_argument("--pe", type=int, default=1)
a = p.parse_args()

cam = CamContour.grown(R_M, A, T / 2, 1.0)
Rb, Ro = R_M - T / 2, R_M + T / 2
Rc = Rb - 0.5                       # cam inner radius


def cam_radius(alpha):
    """Polar radius of the cam contour (inward parallel curve at t/2) at polar angle alpha."""
    al = np.asarray(alpha, float)
    b_, a_ = cam.b, cam.a           # x semi-axis b, y semi-axis a
    tau = np.arctan2(b_ * np.sin(al), a_ * np.cos(al))

    def C(tau):
        s, c = np.sin(tau), np.cos(tau)
        n = np.stack([c / b_, s / a_]); n /= np.hypot(*n)
        return np.stack([b_ * c, a_ * s]) - cam.offset * n
    for _ in range(60):
        P = C(tau)
        f = np.angle(np.exp(1j * (np.arctan2(P[1], P[0]) - al)))
        h = 1e-7
        P2 = C(tau + h)
        df = (np.arctan2(P2[1], P2[0]) - np.arctan2(P[1], P[0])) / h
        step = f / df
        tau = tau - step
        if np.max(np.abs(step)) < 1e-16:
            break
    P = C(tau)
    assert np.max(np.abs(np.angle(np.exp(1j * (np.arctan2(P[1], P[0]) - al))))) < 1e-14
    return np.hypot(*P)


nodes = []          # (id, x, y)
nid = [0]


def add(x, y):
    nid[0] += 1
    nodes.append((nid[0], x, y))
    return nid[0]


def structured(r_in, r_out, nr, nt, quarter):
    """Serendipity grid: returns dict (i, j) -> node id, radii/angle arrays, element conn."""
    P = 2 * nt
    jmax = P // 4 if quarter else P - 1
    ids = {}
    for i in range(2 * nr + 1):
        r = r_in + (r_out - r_in) * i / (2 * nr)
        for j in range(jmax + 1):
            if i % 2 and j % 2:
                continue
            al = 2 * math.pi * j / P
            ids[(i, j)] = add(r * math.cos(al), r * math.sin(al))
    elems = []
    ne = nt // 4 if quarter else nt
    for ie in range(nr):
        for je in range(ne):
            i0, j0 = 2 * ie, 2 * je
            J = lambda j: j if quarter else j % P  # noqa: E731
            c = [(i0, j0), (i0 + 2, j0), (i0 + 2, j0 + 2), (i0, j0 + 2),
                 (i0 + 1, j0), (i0 + 2, j0 + 1), (i0 + 1, j0 + 2), (i0, j0 + 1)]
            elems.append([ids[(i, J(j))] for i, j in c])
    return ids, elems


ring_ids, ring_el = structured(Rb, Ro, a.nr, a.nt, a.quarter)
cam_ids, cam_el = structured(Rc, Rb, 1, a.ncam, a.quarter)
xy = {n: (x, y) for n, x, y in nodes}

L = []
w = L.append
w("*HEADING\nring on kinematic cam")
w("*NODE")
for n, x, y in nodes:
    w(f"{n},{x:.13e},{y:.13e}")
if not a.camonly: w("*ELEMENT,TYPE=CPS8,ELSET=RING")
eid = 0
ring_eids = []
for c in ring_el:
    eid += 1; ring_eids.append(eid)
    if not a.camonly: w(f"{eid}," + ",".join(map(str, c)))
w("*ELEMENT,TYPE=CPS8,ELSET=CAM")
cam_eids = []
for c in cam_el:
    eid += 1; cam_eids.append(eid)
    w(f"{eid}," + ",".join(map(str, c)))
# sets
P = 2 * a.nt
bore_nodes = sorted(v for (i, j), v in ring_ids.items() if i == 0)
ring = not a.camonly
if ring:
    w("*NSET,NSET=BORE"); [w(f"{n},") for n in bore_nodes]
camn = sorted(cam_ids.values())
w("*NSET,NSET=CAMN"); [w(f"{n},") for n in camn]
if ring:
    w("*SURFACE,NAME=SBORE,TYPE=ELEMENT")
    for e in ring_eids[: (a.nt // 4 if a.quarter else a.nt)]:     # ie = 0 row comes first
        w(f"{e},S4")
    w("*SURFACE,NAME=MCAM,TYPE=ELEMENT")
    for e in cam_eids:
        w(f"{e},S2")
    if a.pe:   # the expanded CPS8 ring behaves as plane strain in ccx 2.20 here (sigma_zz = nu*(sxx+syy)):
        Es, nus = E * (1 + 2 * NU) / (1 + NU) ** 2, NU / (1 + NU)   # plane-strain constants = plane stress (E, nu)
    else:
        Es, nus = E, NU
    w("*MATERIAL,NAME=STEEL\n*ELASTIC\n%r,%r" % (Es, nus))
    w("*SOLID SECTION,ELSET=RING,MATERIAL=STEEL\n10.")
w("*MATERIAL,NAME=SOFT\n*ELASTIC\n%r,0.0" % a.camE)
w("*SOLID SECTION,ELSET=CAM,MATERIAL=SOFT\n10.")
if ring:
    w("*SURFACE INTERACTION,NAME=SI\n*SURFACE BEHAVIOR,PRESSURE-OVERCLOSURE=LINEAR")
    w(f"{a.K!r},{a.sinf!r}" + (f",{a.c0!r}" if a.c0 is not None else ""))
    w("*CONTACT PAIR,INTERACTION=SI,TYPE=NODE TO SURFACE\nSBORE,MCAM")
    w("*BOUNDARY")
    if a.quarter:
        for (i, j), n in ring_ids.items():
            if j == 0:
                w(f"{n},2,2,0.")
            if j == P // 4:
                w(f"{n},1,1,0.")
    else:
        for j, dof in ((P // 4, 1), (3 * P // 4, 1), (0, 2), (P // 2, 2)):
            w(f"{ring_ids[(0, j)]},{dof},{dof},0.")
# step
w("*STEP" + (",NLGEOM,INC=2000" if a.nlgeom else ",INC=2000"))
w("*CONTROLS,PARAMETERS=TIME INCREMENTATION\n8,40,9,60,10,4,,10")
w(f"*STATIC\n{a.inc0},1.0,1e-6,{a.incmax}")
w("*BOUNDARY")
camlist = sorted(cam_ids.items(), key=lambda kv: kv[1])
al = np.array([math.atan2(xy[n][1], xy[n][0]) for _, n in camlist])
rho = cam_radius(al)
for k, ((i, j), n) in enumerate(camlist):
    dr = rho[k] - Rb
    ux, uy = dr * math.cos(al[k]), dr * math.sin(al[k])
    w(f"{n},1,1,{ux:.13e}")
    w(f"{n},2,2,{uy:.13e}")
w("*NODE FILE,OUTPUT=3D,FREQUENCY=100000\nU\n*EL FILE,FREQUENCY=100000\nS")
if not a.camonly:
    w("*CONTACT FILE,FREQUENCY=100000\nCDIS,CSTR")
w("*NODE PRINT,NSET=CAMN,FREQUENCY=100000\nRF")
if not a.camonly:
    w("*NODE PRINT,NSET=BORE,FREQUENCY=100000\nU")
w("*END STEP")
open(a.name + ".inp", "w").write("\n".join(L) + "\n")
print(f"{a.name}.inp: {len(nodes)} nodes, {eid} elements, cam a={cam.a:.6f} b={cam.b:.9f}")
