"""The 'Done when' checks on every object of the small sets: physics at rest and candidates."""

from __future__ import annotations

import numpy as np
import pytest

from cgx.assets.checks import candidate_stats, settle
from cgx.assets.library import load_set


def _objects(small_assets, available_sets):
    _, root = small_assets
    return [o for s in available_sets for o in load_set(root, s)]


def test_objects_rest_still(small_assets, available_sets):
    for o in _objects(small_assets, available_sets):
        r = settle(o, 2.0)
        assert r["tilt_deg"] < 1.0, (o.name, r)
        assert r["drift_m"] < 0.01, (o.name, r)
        assert r["joint_deg"] < 1.0, (o.name, r)  # the dishwasher door stays shut


def test_candidates_on_surface_outward_in_band_spread(small_assets, available_sets):
    cfg, _ = small_assets
    band = cfg.contacts.height_band
    for o in _objects(small_assets, available_sets):
        s = candidate_stats(o, band)
        assert s["count"] == 25
        assert s["max_surface_dist"] < 0.002, (o.name, s)
        assert s["outward"] == 25, (o.name, s)
        assert s["in_band"] == 25, (o.name, s)
        assert s["unit_normals"] and s["min_normal_z"] >= -0.2, (o.name, s)
        assert s["spread"] >= 20, (o.name, s)


def test_box_candidates_on_visible_faces(small_assets):
    _, root = small_assets
    for o in load_set(root, "boxes"):
        assert np.all(o.normals[:, 2] > -0.5)  # never the bottom
        top = o.meta["params"]["size_z"]
        # both the top and the sides carry candidates
        assert np.any(np.isclose(o.points[:, 2], top)) and np.any(o.points[:, 2] < top - 0.05)


def test_dishwasher_door_hinge_and_candidates(small_assets, available_sets):
    import mujoco

    if "dishwasher" not in available_sets:
        pytest.skip("dishwasher generator not in this checkout")
    _, root = small_assets
    (o,) = load_set(root, "dishwasher")
    m = mujoco.MjModel.from_xml_path(str(o.xml_path))
    d = mujoco.MjData(m)
    assert m.body("object").jntnum == 0  # the casing is fixed
    j = m.joint("door_hinge")
    assert np.allclose(m.jnt_range[j.id], [0.0, np.pi / 2])
    # a steady opening torque (25 N m ~ 37 N at the handle) opens the door to the horizontal stop
    dof = m.jnt_dofadr[j.id]
    for _ in range(600):
        d.qfrc_applied[dof] = 25.0
        mujoco.mj_step(m, d)
    assert d.qpos[m.jnt_qposadr[j.id]] > np.pi / 2 - 0.05
    # released, the spring closes it again
    for _ in range(1200):
        d.qfrc_applied[dof] = 0.0
        mujoco.mj_step(m, d)
    assert d.qpos[m.jnt_qposadr[j.id]] < 0.05
    # candidates: all on the door, on both the handle and the panel's outer face
    assert set(o.bodies) == {"door"}
    hg = m.geom("handle")
    axis_y = m.geom_pos[hg.id]
    r = m.geom_size[hg.id][0]
    on_handle = np.hypot(o.points[:, 0] - axis_y[0], o.points[:, 2] - axis_y[2]) < r + 0.002
    on_face = np.isclose(o.points[:, 0], 0.0, atol=1e-6) & np.isclose(o.normals[:, 0], 1.0)
    assert on_handle.sum() >= 5 and on_face.sum() >= 5, (on_handle.sum(), on_face.sum())
