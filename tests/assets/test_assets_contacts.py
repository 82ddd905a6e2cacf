"""Unit tests of the contact-candidate stages on plain geometry (no MuJoCo)."""

from __future__ import annotations

import numpy as np

from cgx.assets import contacts
from cgx.assets.geometry import BodySpec, ObjectSpec, Part, union_mesh
from cgx.config import ContactsConfig


def test_weighted_fps_spreads_and_prefers_scores():
    rng = np.random.default_rng(0)
    pts = rng.random((500, 3))
    idx = contacts.weighted_fps(pts, np.ones(500), 25)
    chosen = pts[idx]
    d = np.linalg.norm(chosen[:, None] - chosen[None], axis=2) + np.eye(25) * 9
    assert len(set(idx.tolist())) == 25 and d.min() > 0.1  # random picks would be much closer
    # a high-score cluster is preferred over equally distant low-score points
    scores = np.where(pts[:, 0] < 0.5, 1.0, 0.2)
    idx = contacts.weighted_fps(pts, scores, 25)
    assert np.mean(pts[idx, 0] < 0.5) > 0.7


def test_bar_and_plate_rules():
    width = (0.01, 0.08)
    leg = Part("box", (0.02, 0.02, 0.2), (0, 0, 0.2))
    p = contacts.primitive_proposals(leg, "object", width)
    assert len(p.points) == 4 * len(contacts.BAR_FRACTIONS)
    assert np.allclose(np.abs(p.normals[:, 2]), 0.0)  # all around the section, never the ends
    # every point lies on the leg's side faces
    assert np.allclose(np.max(np.abs(p.points[:, :2]), axis=1), 0.02)
    seat = Part("box", (0.25, 0.25, 0.015), (0, 0, 0.45))
    p = contacts.primitive_proposals(seat, "object", width)
    assert len(p.points) > 0 and np.allclose(p.normals[:, 2], 0.0)  # rim only: a horizontal plate
    assert np.allclose(np.max(np.abs(p.points[:, :2]), axis=1), 0.25)
    thick = Part("box", (0.2, 0.2, 0.2), (0, 0, 0.2))  # bulky: faces, low score
    p = contacts.primitive_proposals(thick, "object", width)
    assert np.all(p.scores == contacts.SCORE_FACE)
    handle = Part("capsule", (0.012, 0.2), (0, 0, 0.5), np.array([[1, 0, 0], [0, 0, 1], [0, -1, 0]], float))
    p = contacts.primitive_proposals(handle, "object", width)
    assert np.allclose(np.hypot(p.points[:, 0], p.points[:, 2] - 0.5), 0.012)


def test_antipodal_finds_thin_sections_only():
    """On a mesh with a thin plate and a fat block, antipodal points lie on the plate only."""
    plate = Part("box", (0.2, 0.2, 0.01), (0, 0, 0.6))
    block = Part("box", (0.15, 0.15, 0.15), (0.6, 0, 0.15))
    mesh = union_mesh([plate, block])
    p = contacts.antipodal_proposals(mesh, "object", 3000, (0.01, 0.08), 0.5, np.random.default_rng(0))
    assert len(p.points) > 100
    assert np.all(p.points[:, 0] < 0.21)  # none on the 0.3 m block
    assert np.allclose(np.abs(p.normals[:, 2]), 1.0)  # pinched across the 2 cm thickness


def test_filters_drop_buried_floor_facing_and_blocked_points():
    seat = Part("box", (0.2, 0.2, 0.02), (0, 0, 0.45))
    leg = Part("box", (0.02, 0.02, 0.225), (0.18, 0.18, 0.225))
    spec = ObjectSpec("s", "o", "chair", "procedural", {}, 3.0, 0.8,
                      [BodySpec("object", [seat, leg], joint={"type": "free", "name": "object_free"})])
    mesh = union_mesh(spec.world_parts())
    props = contacts.Proposals.concat([contacts.primitive_proposals(q, "object", (0.01, 0.08)) for q in (seat, leg)])
    kept = contacts.filter_proposals(props, mesh, (0.05, 1.0), 0.03)
    assert 0 < len(kept.points) < len(props.points)
    assert np.all(kept.points[:, 2] >= 0.05)
    # leg points inside the seat are gone
    assert not np.any((kept.points[:, 2] > 0.43) & (np.abs(kept.points[:, 0] - 0.18) < 0.021)
                      & (np.abs(kept.points[:, 1] - 0.18) < 0.021) & (np.abs(kept.normals[:, 2]) < 1e-9)
                      & (np.max(np.abs(kept.points[:, :2]), axis=1) < 0.199))


def test_object_candidates_deterministic_and_count():
    from cgx.assets.procedural import chair_spec, sample_chair
    from cgx.config import ProceduralChairSetConfig

    spec = chair_spec("c", "x", sample_chair(ProceduralChairSetConfig(), 0), 0.8)
    mesh = union_mesh(spec.world_parts())
    for count in (5, 25, 100):
        c = contacts.object_candidates(spec, mesh, ContactsConfig(count=count), seed=[0, 1])
        assert c.points.shape == (count, 3)
    a = contacts.object_candidates(spec, mesh, ContactsConfig(), seed=[0, 1])
    b = contacts.object_candidates(spec, mesh, ContactsConfig(), seed=[0, 1])
    assert np.array_equal(a.points, b.points) and np.array_equal(a.normals, b.normals)
    u = contacts.uniform_candidates(spec, mesh, ContactsConfig(source="uniform"), seed=[0, 1])
    assert u.points.shape == (25, 3) and np.all(u.normals[:, 2] > -0.5)
