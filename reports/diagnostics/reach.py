"""Scripted reach: for each candidate of a set, can the hook site reach it (within 4 cm) with the base
clear of the object (> 2 cm) and no arm link but the hook inside it? Damped least squares on the base
height, base yaw and the 6 arm joints, the base's xy placed on rings 0.6-1.05 m out from the point at
six bearings. Run from the repository root: python reports/diagnostics/reach.py SET [MAX_OBJECTS]"""
import sys, math, numpy as np, mujoco
from collections import Counter
from cgx.assets.library import load_set
from cgx.sim import scene, robot as R
P = R.DEFAULT_PARAMS
objs = load_set("assets", sys.argv[1])[: int(sys.argv[2]) if len(sys.argv) > 2 else None]
res = []
for a in objs:
    m = scene.compile_scene(a.xml_path)
    d = mujoco.MjData(m)
    site = m.site("ee").id
    jn = ["base_x", "base_y", "base_yaw", "base_z"] + [m.joint(j).name for j in range(m.njnt) if m.joint(j).name.startswith("arm")]
    jids = [m.joint(n).id for n in jn]
    qadr = np.array([m.jnt_qposadr[j] for j in jids]); dadr = np.array([m.jnt_dofadr[j] for j in jids])
    lo = m.jnt_range[jids, 0].copy(); hi = m.jnt_range[jids, 1].copy()
    lim = m.jnt_limited[jids].astype(bool)
    lo[3], hi[3] = P.height_range; lim[3] = True
    obj_geoms = set(i for i in range(m.ngeom) if m.body(m.geom_bodyid[i]).name == "object")
    obj_geoms = {i for i in obj_geoms if m.geom_contype[i] or m.geom_conaffinity[i]}
    base_geoms = {i for i in range(m.ngeom) if m.geom(i).name.startswith("base")}
    hook_geoms = {i for i in range(m.ngeom) if m.geom(i).name.startswith("hook")}
    arm_geoms = {i for i in range(m.ngeom) if m.geom(i).name.startswith("arm_")}
    for i in obj_geoms:
        m.geom_margin[i] = 0.02
    pts = np.asarray(a.points)
    for k, p in enumerate(pts):
        ok_any, best = False, (9, "unreached")
        out = p[:2]  # the point's bearing from the object's axis: approach from outside first
        b0 = math.atan2(out[1], out[0]) if np.linalg.norm(out) > 1e-6 else 0.0
        for db in (0.0, 0.7, -0.7, 1.4, -1.4, math.pi):
            for dist in (0.75, 0.9, 0.6, 1.05):
                bear = b0 + db
                d.qpos[:] = m.qpos0
                d.qpos[qadr[0]] = p[0] + dist * math.cos(bear); d.qpos[qadr[1]] = p[1] + dist * math.sin(bear)
                d.qpos[qadr[2]] = bear + math.pi
                d.qpos[qadr[4:]] = P.default_arm; d.qpos[qadr[3]] = P.nominal_height
                free = [2, 3, 4, 5, 6, 7, 8, 9]
                for it in range(80):
                    mujoco.mj_kinematics(m, d); mujoco.mj_comPos(m, d)
                    e = p - d.site_xpos[site]
                    if np.linalg.norm(e) < 0.01: break
                    jac = np.zeros((3, m.nv)); mujoco.mj_jacSite(m, d, jac, None, site)
                    J = jac[:, dadr[free]]
                    dq = J.T @ np.linalg.solve(J @ J.T + 1e-3 * np.eye(3), e)
                    dq = np.clip(dq, -0.2, 0.2)
                    q = d.qpos[qadr[free]] + dq
                    q = np.where(lim[free], np.clip(q, lo[free], hi[free]), q)
                    d.qpos[qadr[free]] = q
                mujoco.mj_forward(m, d)
                err = float(np.linalg.norm(p - d.site_xpos[site]))
                if err > 0.04:
                    best = min(best, (err, "unreached")); continue
                bad = None
                for ci in range(d.ncon):
                    cn = d.contact[ci]; g = {cn.geom1, cn.geom2}
                    if g & obj_geoms and g & base_geoms and cn.dist < 0.02: bad = "base"; break
                    if g & obj_geoms and g & arm_geoms and cn.dist < -0.01: bad = bad or "arm"
                if bad:
                    best = min(best, (0.5 if bad == "arm" else 0.6, f"{bad}_contact")); continue
                ok_any = True; break
            if ok_any: break
        res.append((a.name, k, p[2], "ok" if ok_any else best[1]))
    print(a.name, Counter(r[3] for r in res if r[0] == a.name), flush=True)
print("ALL", Counter(r[3] for r in res))
z = np.array([r[2] for r in res]); okm = np.array([r[3] == "ok" for r in res])
for lo_, hi_ in ((0, 0.25), (0.25, 0.4), (0.4, 0.6), (0.6, 1.2)):
    s = (z >= lo_) & (z < hi_)
    print(f"z {lo_}-{hi_}: {s.sum()} candidates, reachable {okm[s].mean() if s.any() else 0:.2f}")
