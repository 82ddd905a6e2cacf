"""Property tests: sampled parameters stay inside the configured (the paper's) ranges, and the
generated geometry realises them."""

from __future__ import annotations

import dataclasses

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from cgx.assets import ikea, procedural
from cgx.assets.articulated import dishwasher_spec, sample_dishwasher
from cgx.config import BoxSetConfig, ChairRanges, DishwasherSetConfig, IkeaStyleSetConfig, ProceduralChairSetConfig

PAPER = ChairRanges()
seeds = st.integers(min_value=0, max_value=2**31 - 1)
indices = st.integers(min_value=0, max_value=10_000)


def test_default_ranges_are_the_papers():
    assert PAPER.height == (0.70, 1.10) and PAPER.seat_height == (0.35, 0.55)
    assert PAPER.seat_width == (0.40, 0.60) and PAPER.seat_depth == (0.40, 0.60)
    assert PAPER.seat_thickness == (0.02, 0.05) and PAPER.backrest_thickness == (0.02, 0.05)
    assert PAPER.leg_section == (0.03, 0.06)
    assert ProceduralChairSetConfig().mass == (2.0, 4.0) and ProceduralChairSetConfig().count == 100


@settings(max_examples=200, deadline=None)
@given(seed=seeds, index=indices)
def test_chair_parameters_and_geometry_in_paper_ranges(seed, index):
    cfg = ProceduralChairSetConfig(seed=seed)
    p = procedural.sample_chair(cfg, index)
    for f in dataclasses.fields(ChairRanges):
        lo, hi = getattr(PAPER, f.name)
        assert lo <= p[f.name] <= hi, (f.name, p[f.name])
    assert 2.0 <= p["mass"] <= 4.0
    parts = procedural.chair_parts(p)
    lo = np.min([q.bounds()[0] for q in parts], axis=0)
    hi = np.max([q.bounds()[1] for q in parts], axis=0)
    assert np.isclose(lo[2], 0.0, atol=1e-9) and np.isclose(hi[2], p["height"], atol=1e-6)
    assert np.isclose(hi[0] - lo[0], p["seat_depth"]) and np.isclose(hi[1] - lo[1], p["seat_width"])
    legs = [q for q in parts if q.role == "leg"]
    assert len(legs) == 4 and all(np.allclose(2 * np.array(q.size[:2]), p["leg_section"]) for q in legs)
    seat = next(q for q in parts if q.role == "seat")
    assert np.isclose(seat.pos[2] + seat.size[2], p["seat_height"]) and np.isclose(2 * seat.size[2], p["seat_thickness"])
    back = next(q for q in parts if q.role == "backrest")
    assert np.isclose(2 * back.size[0], p["backrest_thickness"])


@settings(max_examples=100, deadline=None)
@given(seed=seeds, index=indices,
       lo=st.floats(0.70, 0.90), width=st.floats(0.0, 0.2))
def test_chair_samples_respect_any_configured_subrange(seed, index, lo, width):
    hi = min(lo + width, 1.10)
    cfg = ProceduralChairSetConfig(seed=seed, ranges=dataclasses.replace(PAPER, height=(lo, hi)))
    assert lo <= procedural.sample_chair(cfg, index)["height"] <= hi


@settings(max_examples=100, deadline=None)
@given(seed=seeds, index=indices)
def test_box_parameters_in_range(seed, index):
    cfg = BoxSetConfig(seed=seed)
    p = procedural.sample_box(cfg, index)
    for k in ("size_x", "size_y", "size_z"):
        assert getattr(cfg, k)[0] <= p[k] <= getattr(cfg, k)[1]
    assert 2.0 <= p["mass"] <= 4.0
    (part,) = procedural.box_spec("boxes", "b", p, 0.8).bodies[0].parts
    assert np.isclose(part.min_z(), 0.0)


@settings(max_examples=60, deadline=None)
@given(seed=seeds, index=indices)
def test_ikea_style_objects_stand_on_the_floor_with_mass_in_range(seed, index):
    cfg = IkeaStyleSetConfig(seed=seed)
    family, p = ikea.sample_ikea(cfg, index)
    assert family == cfg.families[index % 4] and 2.0 <= p["mass"] <= 4.0
    spec = ikea.ikea_spec("chairs-ikea-style", "x", family, p, 0.8)
    parts = spec.bodies[0].parts
    assert np.isclose(min(q.min_z() for q in parts), 0.0, atol=1e-9)
    top = max(q.bounds()[1][2] for q in parts)
    if family == "lovbacken":
        assert 0.50 <= top <= 0.52 + 1e-6  # about 0.51 m tall, like the real table
    else:
        assert np.isclose(top, p["height"], atol=0.03), (family, top, p["height"])
    # every chair-like object has its seat near the sampled seat height
    if "seat_height" in p:
        seat = next(q for q in parts if q.role == "seat")
        assert np.isclose(seat.pos[2] + seat.size[2], p["seat_height"], atol=0.02)


def test_ikea_default_set_is_15_over_four_families():
    specs = ikea.ikea_specs("chairs-ikea-style", IkeaStyleSetConfig())
    fams = [s.family for s in specs]
    assert len(specs) == 15 and {f: fams.count(f) for f in set(fams)} == {"adde": 4, "sandsberg": 4, "vihals": 4, "lovbacken": 3}
    lov = [s for s in specs if s.family == "lovbacken"]
    assert all(sum(q.role == "leg" for q in s.bodies[0].parts) == 3 for s in lov)


@settings(max_examples=50, deadline=None)
@given(seed=seeds)
def test_dishwasher_spring_holds_the_door_shut_over_the_whole_range(seed):
    cfg = DishwasherSetConfig(seed=seed)
    p = sample_dishwasher(cfg, 0)
    spec = dishwasher_spec("dishwasher", "d", p, 0.8)
    door = spec.body("door")
    assert door.joint["range"] == [0.0, np.pi / 2] and door.joint["springref"] < 0
    # spring torque beats the door's gravity torque from shut to open (no self-opening)
    q = np.linspace(0.0, np.pi / 2, 50)
    door_h = max(pp.bounds()[1][2] for pp in door.parts)
    gravity = p["door_mass"] * 9.81 * door_h / 2 * np.sin(q)
    spring = p["door_stiffness"] * (q + p["door_preload"])
    assert np.all(spring > gravity)
