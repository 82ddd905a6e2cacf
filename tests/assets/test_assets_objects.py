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
