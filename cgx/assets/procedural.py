"""Procedural objects: boxes and the paper's randomised chairs.

Chairs are sampled from the paper's uniform ranges (total height, seat height, seat width and
depth, seat and backrest thickness, leg cross-section) and built from primitive boxes only: four
legs of the sampled square section, a seat plate and a backrest plate. Primitive collision is exact
and cheap (MuJoCo's box-plane contacts keep a chair standing still), and the contact rules know the
shapes. Object frame: origin at the footprint centre on the floor, z up, +x the chair's front.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from cgx.assets.geometry import BodySpec, ObjectSpec, Part


def _u(rng: np.random.Generator, r) -> float:
    return float(rng.uniform(r[0], r[1]))


def object_rng(seed: int, index: int) -> np.random.Generator:
    """One independent stream per object: outputs do not depend on build order or --jobs."""
    return np.random.default_rng([int(seed), int(index)])


# ---------------------------------------------------------------------------------------------
# Boxes
# ---------------------------------------------------------------------------------------------


def sample_box(cfg, index: int) -> dict[str, Any]:
    rng = object_rng(cfg.seed, index)
    return {
        "size_x": _u(rng, cfg.size_x),
        "size_y": _u(rng, cfg.size_y),
        "size_z": _u(rng, cfg.size_z),
        "mass": _u(rng, cfg.mass),
    }


def box_spec(set_name: str, name: str, params: dict[str, Any], friction: float) -> ObjectSpec:
    sx, sy, sz = params["size_x"], params["size_y"], params["size_z"]
    part = Part("box", (sx / 2, sy / 2, sz / 2), (0.0, 0.0, sz / 2), role="box")
    body = BodySpec("object", [part], joint={"type": "free", "name": "object_free"})
    return ObjectSpec(set_name, name, "box", "procedural", params, params["mass"], friction, [body])


# ---------------------------------------------------------------------------------------------
# Chairs
# ---------------------------------------------------------------------------------------------


def sample_chair(cfg, index: int) -> dict[str, Any]:
    """Uniform samples from the configured ranges (the paper's, by default)."""
    rng = object_rng(cfg.seed, index)
    r = cfg.ranges
    return {
        "height": _u(rng, r.height),
        "seat_height": _u(rng, r.seat_height),
        "seat_width": _u(rng, r.seat_width),
        "seat_depth": _u(rng, r.seat_depth),
        "seat_thickness": _u(rng, r.seat_thickness),
        "backrest_thickness": _u(rng, r.backrest_thickness),
        "leg_section": _u(rng, r.leg_section),
        "mass": _u(rng, cfg.mass),
    }


def chair_parts(p: dict[str, Any]) -> list[Part]:
    """Seat plate on four square legs at its corners; the backrest plate stands on the seat's back
    edge up to the total height. ``seat_height`` is the seat's top surface above the floor."""
    H, hs = p["height"], p["seat_height"]
    W, D = p["seat_width"], p["seat_depth"]
    ts, tb, s = p["seat_thickness"], p["backrest_thickness"], p["leg_section"]
    # Legs and backrest reach half-way into the seat: parts that merely touch leave coincident
    # vertices in the union, which is then not a clean watertight mesh.
    leg_h = hs - ts / 2
    parts = []
    for x in (D / 2 - s / 2, -D / 2 + s / 2):
        for y in (W / 2 - s / 2, -W / 2 + s / 2):
            parts.append(Part("box", (s / 2, s / 2, leg_h / 2), (x, y, leg_h / 2), role="leg"))
    parts.append(Part("box", (D / 2, W / 2, ts / 2), (0.0, 0.0, hs - ts / 2), role="seat"))
    z0 = hs - ts / 2
    back_h = H - z0
    parts.append(Part("box", (tb / 2, W / 2, back_h / 2), (-D / 2 + tb / 2, 0.0, z0 + back_h / 2), role="backrest"))
    return parts


def chair_spec(set_name: str, name: str, params: dict[str, Any], friction: float) -> ObjectSpec:
    body = BodySpec("object", chair_parts(params), joint={"type": "free", "name": "object_free"})
    return ObjectSpec(set_name, name, "chair", "procedural", params, params["mass"], friction, [body])
