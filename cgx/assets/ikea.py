"""IKEA-style parametric furniture, in the spirit of the paper's real test objects.

Four families, each a small parametric model whose parameters are sampled (seeded) per variant:

- ``adde``: ADDE-like stackable chair: thin round legs splayed outwards, a plate seat, the back legs
  running on as posts to a tilted backrest panel;
- ``sandsberg``: SANDSBERG-like tube-frame chair: square-tube legs, side rails below the seat, the
  back legs running straight up into the backrest;
- ``vihals``: VIHALS-like folding look: on each side two flat bars crossing in an X under the seat,
  a round hinge rod through the crossings, posts and a backrest;
- ``lovbacken``: LOVBACKEN-like side table: three splayed round legs under a leaf-shaped top
  (a pointed lens, convex), about 0.51 m tall, no backrest.

Collision is convex parts: primitives (boxes, capsules, cylinders) where the shape is one, a convex
mesh piece (the leaf top) where it is not. Parts overlap a little where they join so the visual
union is a clean watertight mesh. Sizes follow the real products loosely (public dimensions), not
exactly: these are stand-ins, not copies.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from cgx.assets.geometry import BodySpec, ObjectSpec, Part, box_between, rot_axis_angle, segment_part
from cgx.assets.procedural import _u, object_rng

FAMILIES = ("adde", "sandsberg", "vihals", "lovbacken")


def _on_floor(parts: list[Part]) -> list[Part]:
    """Shift parts so the lowest point is at z = 0 and the xy bounding box is centred."""
    lo = min(p.min_z() for p in parts)
    b = np.array([p.bounds() for p in parts])
    cx = (b[:, 0, 0].min() + b[:, 1, 0].max()) / 2
    cy = (b[:, 0, 1].min() + b[:, 1, 1].max()) / 2
    return [p.translated(np.array([-cx, -cy, -lo])) for p in parts]


# ---------------------------------------------------------------------------------------------
# Families: sample(rng) -> params, parts(params) -> parts
# ---------------------------------------------------------------------------------------------


def sample_adde(rng) -> dict[str, Any]:
    return {
        "height": _u(rng, (0.76, 0.79)),
        "seat_height": _u(rng, (0.43, 0.46)),
        "seat_width": _u(rng, (0.40, 0.44)),
        "seat_depth": _u(rng, (0.40, 0.44)),
        "seat_thickness": _u(rng, (0.02, 0.03)),
        "leg_radius": _u(rng, (0.011, 0.014)),
        "splay_deg": _u(rng, (4.0, 8.0)),
        "back_tilt_deg": _u(rng, (6.0, 12.0)),
        "backrest_height": _u(rng, (0.13, 0.18)),
        "backrest_thickness": _u(rng, (0.015, 0.025)),
    }


def parts_adde(p) -> list[Part]:
    hs, W, D, ts = p["seat_height"], p["seat_width"], p["seat_depth"], p["seat_thickness"]
    r, splay, tilt = p["leg_radius"], np.radians(p["splay_deg"]), np.radians(p["back_tilt_deg"])
    inset = 0.03
    parts = [Part("box", (D / 2, W / 2, ts / 2), (0, 0, hs - ts / 2), role="seat")]
    z_top = hs - r - 0.002  # the legs' rounded ends stay inside the seat (r + 2 mm <= its thickness)
    tops = []
    for sx in (1, -1):
        for sy in (1, -1):
            top = np.array([sx * (D / 2 - inset), sy * (W / 2 - inset), z_top])
            down = np.array([sx * np.tan(splay), sy * np.tan(splay), -1.0])
            bottom = top + down * (z_top - r)  # the sphere end rests at z = 0
            parts.append(segment_part("capsule", bottom, top, r, "leg"))
            tops.append((sx, sy, top))
    # back posts: from inside the seat at the rear legs up to the backrest top, tilted back
    H = p["height"]
    post_ends = []
    for sx, sy, top in tops:
        if sx > 0:
            continue
        rise = H - p["backrest_height"] / 2 - z_top
        end = top + np.array([-np.tan(tilt) * rise, 0.0, rise])
        parts.append(segment_part("capsule", top, end, r, "post"))
        post_ends.append(end)
    # backrest panel centred on the posts' upper ends, tilted back with them, a little behind them
    c = np.mean(post_ends, axis=0)
    rot = rot_axis_angle([0, 1, 0], -tilt)
    half = (p["backrest_thickness"] / 2, W / 2 - inset + r + 0.01, p["backrest_height"] / 2)
    c = c + rot @ np.array([-(r * 0.5 + half[0] * 0.5), 0.0, 0.0])
    parts.append(Part("box", half, c, rot, role="backrest"))
    return parts


def sample_sandsberg(rng) -> dict[str, Any]:
    return {
        "height": _u(rng, (0.80, 0.84)),
        "seat_height": _u(rng, (0.44, 0.47)),
        "seat_width": _u(rng, (0.42, 0.45)),
        "seat_depth": _u(rng, (0.42, 0.47)),
        "seat_thickness": _u(rng, (0.02, 0.03)),
        "tube": _u(rng, (0.025, 0.032)),
        "rail_height": _u(rng, (0.15, 0.25)),
        "backrest_height": _u(rng, (0.15, 0.22)),
        "backrest_thickness": _u(rng, (0.015, 0.02)),
    }


def parts_sandsberg(p) -> list[Part]:
    hs, W, D, ts, s = p["seat_height"], p["seat_width"], p["seat_depth"], p["seat_thickness"], p["tube"]
    H = p["height"]
    parts = [Part("box", (D / 2, W / 2, ts / 2), (0, 0, hs - ts / 2), role="seat")]
    xf, xb, y = D / 2 - s / 2, -D / 2 + s / 2, W / 2 - s / 2
    for sy in (1, -1):
        front_h = hs - ts / 2
        parts.append(Part("box", (s / 2, s / 2, front_h / 2), (xf, sy * y, front_h / 2), role="leg"))
        parts.append(Part("box", (s / 2, s / 2, H / 2), (xb, sy * y, H / 2), role="leg"))  # into the back
        rail_len = xf - xb  # centre to centre: the rail ends inside both legs
        parts.append(Part("box", (rail_len / 2, s / 2 * 0.8, s / 2 * 0.8), ((xf + xb) / 2, sy * y, p["rail_height"]),
                          role="rail"))
    bh, bt = p["backrest_height"], p["backrest_thickness"]
    parts.append(Part("box", (bt / 2, y, bh / 2), (xb, 0.0, H - 0.02 - bh / 2), role="backrest"))
    return parts


def sample_vihals(rng) -> dict[str, Any]:
    return {
        "height": _u(rng, (0.78, 0.82)),
        "seat_height": _u(rng, (0.44, 0.47)),
        "seat_width": _u(rng, (0.42, 0.46)),
        "seat_depth": _u(rng, (0.42, 0.46)),
        "seat_thickness": _u(rng, (0.02, 0.03)),
        "bar_width": _u(rng, (0.035, 0.045)),  # in the side plane
        "bar_thickness": _u(rng, (0.018, 0.024)),  # across
        "rod_radius": _u(rng, (0.009, 0.012)),
        "backrest_height": _u(rng, (0.14, 0.20)),
        "backrest_thickness": _u(rng, (0.015, 0.022)),
    }


def parts_vihals(p) -> list[Part]:
    hs, W, D, ts = p["seat_height"], p["seat_width"], p["seat_depth"], p["seat_thickness"]
    bw, bt, H = p["bar_width"], p["bar_thickness"], p["height"]
    # the seat sits between the side bars (its sides half-way into them)
    parts = [Part("box", (D / 2, W / 2 - bt / 2, ts / 2), (0, 0, hs - ts / 2), role="seat")]
    z_top = hs - ts / 2
    y = W / 2 - bt / 2
    xf, xb = D / 2 - bw / 2, -D / 2 + bw / 2
    for sy in (1, -1):
        # two flat bars crossing in an X in the side plane (local x of the box across: bar_width in xz)
        for a, b in (((xf, 0.0), (xb, z_top)), ((xb, 0.0), (xf, z_top))):
            pa = np.array([a[0], sy * y, a[1]])
            pb = np.array([b[0], sy * y, b[1]])
            parts.append(box_between(pa, pb, bw / 2, bt / 2, "leg", width_dir=(1.0, 0.0, 0.0)))
        # back post from inside the seat up to the backrest top
        post_h = H - z_top
        parts.append(Part("box", (bw / 2 * 0.8, bt / 2, post_h / 2), (xb, sy * y, z_top + post_h / 2), role="post"))
    # the hinge rod through both crossings
    zc = z_top / 2
    r = p["rod_radius"]
    parts.append(Part("cylinder", (r, W / 2 - 0.3 * bt), (0.0, 0.0, zc), rot_axis_angle([1, 0, 0], np.pi / 2),
                      role="rod"))  # ends inside the bars
    bh, bth = p["backrest_height"], p["backrest_thickness"]
    parts.append(Part("box", (bth / 2, y, bh / 2), (xb, 0.0, H - 0.015 - bh / 2), role="backrest"))
    return parts


def sample_lovbacken(rng) -> dict[str, Any]:
    return {
        "height": _u(rng, (0.50, 0.52)),
        "top_length": _u(rng, (0.70, 0.78)),
        "top_width": _u(rng, (0.36, 0.42)),
        "top_thickness": _u(rng, (0.018, 0.025)),
        "leg_radius": _u(rng, (0.016, 0.02)),
        "splay_deg": _u(rng, (3.0, 6.0)),
    }


def leaf_outline(a: float, b: float, n: int = 40) -> np.ndarray:
    """A pointed leaf: |y| <= b (1 - (x/a)^2), convex, tips at x = +-a. (n+1) points per side."""
    x = np.linspace(-a, a, n + 1)
    top = np.stack([x, b * (1 - (x / a) ** 2)], axis=1)
    bottom = np.stack([x[::-1], -b * (1 - (x[::-1] / a) ** 2)], axis=1)[1:-1]
    return np.concatenate([top, bottom])


def parts_lovbacken(p) -> list[Part]:
    H, a, b, t, r = p["height"], p["top_length"] / 2, p["top_width"] / 2, p["top_thickness"], p["leg_radius"]
    outline = leaf_outline(a, b)
    verts = np.concatenate([np.c_[outline, np.full(len(outline), H - t)], np.c_[outline, np.full(len(outline), H)]])
    parts = [Part("mesh", vertices=verts, role="top")]
    splay = np.radians(p["splay_deg"])
    z_top = H - r - 0.002  # the rounded leg end stays below the top surface (a joint shows underneath)
    feet_xy = [(0.55 * a, 0.0), (-0.45 * a, 0.45 * b * (1 - 0.45**2)), (-0.45 * a, -0.45 * b * (1 - 0.45**2))]
    for x, y in feet_xy:
        top = np.array([x, y, z_top])
        out = np.array([x, y]) / np.linalg.norm([x, y])
        down = np.array([out[0] * np.tan(splay), out[1] * np.tan(splay), -1.0])
        parts.append(segment_part("capsule", top + down * (z_top - r), top, r, "leg"))
    return parts


SAMPLERS = {"adde": sample_adde, "sandsberg": sample_sandsberg, "vihals": sample_vihals, "lovbacken": sample_lovbacken}
BUILDERS = {"adde": parts_adde, "sandsberg": parts_sandsberg, "vihals": parts_vihals, "lovbacken": parts_lovbacken}


def family_of(index: int, families: list[str]) -> str:
    return families[index % len(families)]


def ikea_spec(set_name: str, name: str, family: str, params: dict[str, Any], friction: float) -> ObjectSpec:
    parts = _on_floor(BUILDERS[family](params))
    body = BodySpec("object", parts, joint={"type": "free", "name": "object_free"})
    return ObjectSpec(set_name, name, "chair", family, params, params["mass"], friction, [body])


def sample_ikea(cfg, index: int) -> tuple[str, dict[str, Any]]:
    family = family_of(index, cfg.families)
    rng = object_rng(cfg.seed, index)
    params = SAMPLERS[family](rng)
    params["mass"] = _u(rng, cfg.mass)
    return family, params


def ikea_specs(set_name: str, cfg) -> list[ObjectSpec]:
    """``cfg.count`` objects, families in turn (15 -> 4 ADDE, 4 SANDSBERG, 4 VIHALS, 3 LOVBACKEN)."""
    for f in cfg.families:
        if f not in SAMPLERS:
            from cgx.errors import CgxError

            raise CgxError(f"assets.sets.chairs-ikea-style.families: unknown family {f!r} (known: {', '.join(FAMILIES)})")
    out, seen = [], {}
    for i in range(cfg.count):
        family, params = sample_ikea(cfg, i)
        k = seen.get(family, 0)
        seen[family] = k + 1
        out.append(ikea_spec(set_name, f"{family}_{k:02d}", family, params, cfg.friction))
    return out
