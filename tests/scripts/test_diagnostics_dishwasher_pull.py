"""Smoke test of ``reports/diagnostics/dishwasher_pull.py``: the scripted hook pull on one freshly
built dishwasher, two envs, a short episode (approach, insertion and the start of the pull), in
this process; checked on the fields it prints, as JSON and as tables.
"""

from __future__ import annotations

import json
import math

from scripts_helpers import ROOT

SCRIPT = "reports/diagnostics/dishwasher_pull.py"
STEPS = 130  # 60 approach + 40 insertion + 30 of the pull: the tilted hook has the door moving by then
PHASE_FIELDS = {"door_deg", "handle_dist", "success", "collision", "ee_z", "ee_z_min", "corner_above_bar", "steps",
                "joint_limit_fraction", "hook_low_fraction"}


def test_diagnostics_dishwasher_pull(run_script, dishwasher_assets):
    from cgx.sim.tasks import OUTCOMES

    common = ("--assets", dishwasher_assets, "--config", ROOT / "experiments.yaml", "--envs", 2)
    code, out = run_script(SCRIPT, *common, "--steps", STEPS, "--variants", "straight", "tilt65", "--json")
    assert code == 0
    res = json.loads(out)
    g = res["geometry"]
    assert {"hook_tip_reach_m", "level_j_needs_m", "bar_gap_m", "closing_torque_Nm", "handle_force_N",
            "success_angle_deg"} <= set(g)
    assert 0.03 < g["bar_gap_m"] < 0.06 and 60 < g["success_angle_deg"] < 90
    assert set(g["handle_force_N"]) == {"0", "45", "77", "90"} and all(f > 0 for f in g["handle_force_N"].values())
    assert res["steps"] == STEPS and set(res["variants"]) == {"straight", "tilt65"}
    for name, v in res["variants"].items():
        assert len(v["rows"]) == 2
        for r in v["rows"]:
            assert list(r["phases"])[:3] == ["approach", "insert", "pull"], (name, r["phases"].keys())
            for p, s in r["phases"].items():
                assert PHASE_FIELDS <= set(s), (name, p)
                assert 0 <= s["joint_limit_fraction"] <= 1 and 0 <= s["hook_low_fraction"] <= 1
                assert -1 < s["door_deg"] < 91 and not s["collision"]
            assert sum(s["steps"] for s in r["phases"].values()) == STEPS - 1  # the last step ends the episode
            ep = r["episode"]
            assert ep["outcome"] in OUTCOMES and ep["step"] == STEPS - 1
            assert {"insert", "end"} <= set(r["arm_force_N"])
            assert set(r["reward_groups"]) == {"task", "exploration", "regularisation"}
            assert r["hook_height_penalty"] <= 0 and math.isfinite(r["max_door_deg"])
    # the tilted hook goes down behind the bar and opens the door; the level J sits on top of the bar
    for r in res["variants"]["tilt65"]["rows"]:
        assert abs(r["phases"]["insert"]["corner_above_bar"]) < 0.015 and r["max_door_deg"] > 20
    for r in res["variants"]["straight"]["rows"]:
        assert r["phases"]["insert"]["corner_above_bar"] > 0.015

    code, out = run_script(SCRIPT, *common, "--steps", 20, "--variants", "hold")
    assert code == 0
    lines = out.splitlines()
    assert "hook: tip reaches" in lines[0] and lines[1].startswith("door: spring")
    head = lines.index(next(line for line in lines if line.startswith("variant ")))
    assert lines[head].split()[:6] == ["variant", "env", "phase", "steps", "door", "dist"]
    assert [line.split()[:3] for line in lines[head + 1:head + 3]] == [["hold", "0", "approach"], ["hold", "1", "approach"]]
    assert any(line.startswith("hold      env 0 friction") and "outcome" in line for line in lines)
    assert lines[-1].startswith("hold      success ") and "max_door_deg" in lines[-1]
