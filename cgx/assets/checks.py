"""Physical and geometric checks of a built object (used by the tests and ``cgx assets show``).

They state the asset contract as numbers: an object left alone for 2 s must not tilt or slide, and
its candidates must lie on the surface with outward normals, inside the height band, spread out.
"""

from __future__ import annotations

import numpy as np

from cgx.assets.library import ObjectAsset

# MuJoCo and trimesh are imported in the checks that use them (the tests and `cgx assets show`).


def rest_poses(asset: ObjectAsset) -> dict[str, np.ndarray]:
    """Body origins in the object frame at the rest configuration (qpos0)."""
    import mujoco

    m = mujoco.MjModel.from_xml_path(str(asset.xml_path))
    d = mujoco.MjData(m)
    mujoco.mj_forward(m, d)
    return {m.body(i).name: d.xpos[i].copy() for i in range(m.nbody)}


def world_points(asset: ObjectAsset) -> np.ndarray:
    pos = rest_poses(asset)
    return asset.points + np.stack([pos[str(b)] for b in asset.bodies])


def settle(asset: ObjectAsset, seconds: float = 2.0) -> dict[str, float]:
    """Simulate from rest; free objects report tilt (deg) and horizontal drift (m) of the root body,
    articulated ones the largest joint motion (deg)."""
    import mujoco

    m = mujoco.MjModel.from_xml_path(str(asset.xml_path))
    d = mujoco.MjData(m)
    mujoco.mj_forward(m, d)
    bid = m.body("object").id
    p0 = d.xpos[bid].copy()
    steps = int(round(seconds / m.opt.timestep))
    max_tilt = max_drift = max_joint = 0.0
    q0 = d.qpos.copy()
    for _ in range(steps):
        mujoco.mj_step(m, d)
        zaxis = d.xmat[bid].reshape(3, 3)[:, 2]
        max_tilt = max(max_tilt, float(np.degrees(np.arccos(np.clip(zaxis[2], -1, 1)))))
        max_drift = max(max_drift, float(np.linalg.norm(d.xpos[bid][:2] - p0[:2])))
        for j in range(m.njnt):
            if m.jnt_type[j] == mujoco.mjtJoint.mjJNT_HINGE:
                a = m.jnt_qposadr[j]
                max_joint = max(max_joint, float(np.degrees(abs(d.qpos[a] - q0[a]))))
    return {"tilt_deg": max_tilt, "drift_m": max_drift, "joint_deg": max_joint,
            "sink_m": float(p0[2] - d.xpos[bid][2])}


def candidate_stats(asset: ObjectAsset, band: tuple[float, float], min_sep: float = 0.03) -> dict:
    """Distance to the surface, outwardness, band and spread of the candidates."""
    import trimesh

    mesh = trimesh.load(asset.mesh_path, process=False, force="mesh")
    pts = world_points(asset)
    n = asset.normals
    _, dist, _ = trimesh.proximity.closest_point(mesh, pts)
    out = {
        "count": int(len(pts)),
        "max_surface_dist": float(dist.max()),
        "in_band": int(np.sum((pts[:, 2] >= band[0]) & (pts[:, 2] <= band[1]))),
        "unit_normals": bool(np.allclose(np.linalg.norm(n, axis=1), 1.0, atol=1e-6)),
        "min_normal_z": float(n[:, 2].min()),
    }
    # outward, by rays: from 3 mm in front of the point, looking back along -n, the first surface
    # hit is the point's own (within 3.5 mm) and that triangle faces the same way as the normal
    from cgx.assets.contacts import first_hits

    dist, face = first_hits(mesh, pts + 0.003 * n, -n)
    facing = np.einsum("ij,ij->i", np.asarray(mesh.face_normals)[np.maximum(face, 0)], n)
    ok = (face >= 0) & (dist < 0.0035) & (facing > 0)
    if mesh.is_watertight and mesh.body_count == 1:
        # and by inside/outside: just outside along n, just inside against it
        sd_out = trimesh.proximity.signed_distance(mesh, pts + 0.003 * n)  # > 0 inside
        sd_in = trimesh.proximity.signed_distance(mesh, pts - 0.003 * n)
        ok &= (sd_out < 0) & (sd_in > 0)
    out["outward"] = int(np.sum(ok))
    dd = np.linalg.norm(pts[:, None] - pts[None], axis=2)
    np.fill_diagonal(dd, np.inf)
    nn = dd.min(axis=1)
    out["spread"] = int(np.sum(nn > min_sep))
    out["min_separation"] = float(nn.min())
    out["height_range"] = [float(pts[:, 2].min()), float(pts[:, 2].max())]
    out["bodies"] = {str(b): int(np.sum(asset.bodies == b)) for b in np.unique(asset.bodies)}
    return out
