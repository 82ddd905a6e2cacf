"""Where does the exploration reward send a hook that does not know which candidate was sampled?
The actor sees the object pose but not the target, so it can at best maximise the expected reward
E_k[k(|x - p_k|)] over the object's 25 candidates. For each object and kernel scale s, find the
maximiser x* on a grid (object frame, z 0.15-0.9 m) and report how far it is from the nearest
candidate and from the object's surface (collision geoms: boxes exactly, other shapes by their bounding
spheres). Kernels: ("laplace", scales) is exp(-d / s); a number w with scales is (1 - w) exp(-d / 0.5)
+ w exp(-d / s) (w = 0.5: the env's contact_sharp_std option). python reports/diagnostics/kernel.py [SET ...]"""
import sys, numpy as np, mujoco
from cgx.assets.library import load_set
KERNELS = [("laplace", (0.5,)), (0.5, (0.1,))]
sets = sys.argv[1:] or ["chairs-procedural", "chairs-ikea-style", "boxes"]
g = np.stack(np.meshgrid(np.linspace(-0.7, 0.7, 57), np.linspace(-0.7, 0.7, 57), np.linspace(0.15, 0.9, 31), indexing="ij"), -1).reshape(-1, 3)
for st in sets:
    objs = load_set("assets", st)
    for kind, scales in KERNELS:
        for s in scales:
            dc, ds = [], []
            for a in objs:
                p = np.asarray(a.points)
                d = np.linalg.norm(g[:, None] - p[None], axis=2)
                r = (np.exp(-d / s) if kind == "laplace" else np.exp(-(d / s) ** 2) if kind == "gauss" else (1 - kind) * np.exp(-d / 0.5) + kind * np.exp(-d / s)).mean(1)
                x = g[r.argmax()]
                dc.append(np.linalg.norm(p - x, axis=1).min())
                m = mujoco.MjModel.from_xml_path(str(a.xml_path)); dd = mujoco.MjData(m); mujoco.mj_forward(m, dd)
                # distance from x to the object's collision geoms (point vs geom via a tiny sphere probe)
                best = 9.0
                for gi in range(m.ngeom):
                    if m.geom_contype[gi] == 0 and m.geom_conaffinity[gi] == 0: continue
                    if m.geom_bodyid[gi] == 0: continue
                    # box / other primitives: use mj_geomDistance against a probe? approximate with the geom's AABB distance
                    c, R_, sz = dd.geom_xpos[gi], dd.geom_xmat[gi].reshape(3, 3), m.geom_size[gi]
                    loc = R_.T @ (x - c)
                    if m.geom_type[gi] == mujoco.mjtGeom.mjGEOM_BOX:
                        q = np.abs(loc) - sz
                        dist = np.linalg.norm(np.maximum(q, 0)) + min(q.max(), 0)
                    else:
                        dist = max(np.linalg.norm(loc) - m.geom_rbound[gi], 0)
                    best = min(best, dist)
                ds.append(best)
            dc, ds = np.array(dc), np.array(ds)
            print(f"{st:18s} {str(kind):7s} s={s:.2f}: x* to nearest candidate median {np.median(dc):.3f} m; to the surface median {np.median(ds):.3f} m, "
                  f"within 3 cm of the surface {np.mean(ds < 0.03):.2f}, inside {np.mean(ds < 0):.2f}", flush=True)
