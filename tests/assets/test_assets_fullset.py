"""The full default build (slow): every object of every set passes the 'Done when' checks, and the
build stays within its time budget."""

from __future__ import annotations

import time

import pytest

from cgx.assets.checks import candidate_stats, settle
from cgx.assets.library import SET_NAMES, build_sets, load_set


@pytest.mark.slow
def test_full_default_build(tmp_path):
    from cgx.config import default_config

    cfg = default_config().assets
    t0 = time.perf_counter()
    assert set(build_sets(cfg, tmp_path, jobs=2, progress=False).values()) == {"built"}
    assert time.perf_counter() - t0 < 300
    assert set(build_sets(cfg, tmp_path, jobs=2, progress=False).values()) == {"up to date"}
    counts = {s: len(load_set(tmp_path, s)) for s in SET_NAMES}
    assert counts == {"boxes": cfg.sets.boxes.count, "chairs-procedural": 100, "chairs-ikea-style": 15, "dishwasher": 1}
    failures = []
    for s in SET_NAMES:
        for o in load_set(tmp_path, s):
            r = settle(o, 2.0)
            c = candidate_stats(o, cfg.contacts.height_band)
            ok = (r["tilt_deg"] < 1.0 and r["drift_m"] < 0.01 and r["joint_deg"] < 1.0
                  and c["max_surface_dist"] < 0.002 and c["outward"] == 25 and c["in_band"] == 25
                  and c["spread"] >= 20 and c["min_normal_z"] >= -0.2
                  and (o.kind == "dishwasher" or 2.0 <= o.mass <= 4.0))
            if not ok:
                failures.append((s, o.name, r, c))
    assert not failures, failures[:3]
