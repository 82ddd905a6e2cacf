"""The dishwasher: a fixed casing with a door hinged at its bottom front edge and a bar handle.

The door (body ``door``, joint ``door_hinge``) turns about the casing's width axis (+y) from 0
(closed, vertical) to pi/2 (open, horizontal, lying towards +x, the robot's side). Gravity pulls an
unlatched door open, so the spring is preloaded (``springref`` below 0): the door rests shut against
its joint limit and must be pulled open by the handle (a capsule on two standoffs, ``handle``) or
pushed down by its panel. Stiffness must exceed the door's gravity torque over the whole range
(about m g h/2 sin(q) / (q + preload), worst ~7.4 N m/rad for a 3 kg, 0.7 m door), else the door
falls open by itself.

Object frame: origin at the footprint centre of the casing on the floor, +x out of the door.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from cgx.assets.geometry import BodySpec, ObjectSpec, Part
from cgx.assets.procedural import _u, object_rng

DOOR_GAP = 0.003  # m between the closed door and the casing (a seal; keeps the meshes apart)


def sample_dishwasher(cfg, index: int) -> dict[str, Any]:
    rng = object_rng(cfg.seed, index)
    return {
        "width": _u(rng, (0.58, 0.62)),
        "depth": _u(rng, (0.55, 0.62)),
        "height": _u(rng, (0.82, 0.88)),
        "kick_height": _u(rng, (0.08, 0.12)),
        "top_strip": _u(rng, (0.04, 0.07)),
        "door_thickness": _u(rng, (0.04, 0.06)),
        "handle_length": _u(rng, (0.35, 0.48)),
        "handle_radius": _u(rng, (0.010, 0.014)),
        "handle_gap": _u(rng, (0.04, 0.05)),  # between the door face and the bar
        "handle_drop": _u(rng, (0.05, 0.08)),  # bar below the door top
        "door_mass": float(cfg.door_mass),
        "door_stiffness": float(cfg.door_stiffness),
        "door_damping": float(cfg.door_damping),
        "door_preload": float(cfg.door_preload),
    }


def dishwasher_spec(set_name: str, name: str, p: dict[str, Any], friction: float) -> ObjectSpec:
    W, D, H = p["width"], p["depth"], p["height"]
    t = p["door_thickness"]
    door_h = H - p["kick_height"] - p["top_strip"]
    # casing: the tub, centred on the footprint, front face at x = D/2
    casing = [Part("box", (D / 2, W / 2, H / 2), (0.0, 0.0, H / 2), role="casing")]
    # door frame: origin on the hinge line (bottom front edge of the closed door)
    hinge = np.array([D / 2 + DOOR_GAP + t, 0.0, p["kick_height"]])
    door_w = W - 0.01
    parts = [Part("box", (t / 2, door_w / 2, door_h / 2), (-t / 2, 0.0, door_h / 2), role="panel")]
    r, gap, L = p["handle_radius"], p["handle_gap"], p["handle_length"]
    zb = door_h - p["handle_drop"]
    xb = gap + r
    parts.append(Part("capsule", (r, L / 2 - r), (xb, 0.0, zb), rot=_rot_y_to_z(), role="handle"))
    for y in (-(L / 2 - 0.03), L / 2 - 0.03):
        # standoffs run from 1 mm inside the panel to the bar's axis (overlaps keep the union clean)
        parts.append(Part("box", ((xb + 0.001) / 2, 0.008, 0.008), ((xb - 0.001) / 2, y, zb), role="standoff"))
    door = BodySpec(
        "door", parts, pos=hinge, parent="object", mass=p["door_mass"],
        joint={"type": "hinge", "name": "door_hinge", "axis": [0.0, 1.0, 0.0], "range": [0.0, np.pi / 2],
               "stiffness": p["door_stiffness"], "damping": p["door_damping"], "springref": -p["door_preload"]},
    )
    root = BodySpec("object", casing, mass=40.0)  # fixed: its mass never matters
    return ObjectSpec(set_name, name, "dishwasher", "procedural", p, p["door_mass"], friction,
                      [root, door], contact_bodies=["door"])


def _rot_y_to_z() -> np.ndarray:
    """Local z (the capsule axis) along +y."""
    return np.array([[1.0, 0.0, 0.0], [0.0, 0.0, -1.0], [0.0, 1.0, 0.0]]).T


def dishwasher_specs(set_name: str, cfg) -> list[ObjectSpec]:
    return [dishwasher_spec(set_name, f"dishwasher_{i:02d}", sample_dishwasher(cfg, i), cfg.friction)
            for i in range(cfg.count)]
