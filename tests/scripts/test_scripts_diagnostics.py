"""Smoke tests of ``reports/diagnostics/``: each probe on the untrained smoke run (0.5 s box
episodes) or on a synthetic store, checked on what it prints.

Why: the probes load runs through the store and the playback loaders, whose names the planned
refactors move; a probe that no longer runs should fail here, not in the next tuning pass.
"""

from __future__ import annotations

import ast
import re
from pathlib import Path

import pytest
from scripts_helpers import EPISODE_S, RUN_CHECKPOINT

STEPS = round(EPISODE_S / 0.02)  # control steps an episode
PCT = re.compile(r"(\w+) ([\d.]+) %")


def _outcome_counts(line: str, prefix: str) -> dict:
    """The outcome counts a probe prints after ``prefix`` as a dict or a Counter."""
    assert line.startswith(prefix), line
    text = line[len(prefix):].strip()
    return ast.literal_eval(text[len("Counter("):-1] if text.startswith("Counter(") else text)


def _rows(lines: list[str]) -> dict[str, str]:
    """{outcome: the rest of its line} of a probe's per-outcome table."""
    out = {}
    for line in lines:
        outcome, rest = line.split(maxsplit=1)
        out[outcome] = rest
    return out


def test_diagnostics_coll(run_script, smoke_run):
    code, out = run_script("reports/diagnostics/coll.py", smoke_run.run_id, RUN_CHECKPOINT, smoke_run.db, 8)
    head, *lines = out.splitlines()
    counts = _outcome_counts(head, f"checkpoint {RUN_CHECKPOINT}")
    assert code == 0 and sum(counts.values()) == 8  # one episode of each of its 8 envs
    rows = _rows(lines)
    assert set(rows) == set(counts)
    for outcome, rest in rows.items():
        values = dict(re.findall(r"(\w+)= *(\S+)", rest))
        assert int(values.pop("n")) == counts[outcome]
        assert {"t", "goal0", "end_ee_z", "end_bearing", "end_goal", "push_ee_z", "ee_obj_last25"} <= set(values)
        assert 0 <= float(values["t"]) <= STEPS - 1
        assert -180 <= float(values["end_bearing"]) <= 180


@pytest.mark.filterwarnings("ignore:All-NaN slice:RuntimeWarning")  # no box moves under an untrained policy
def test_diagnostics_tilt(run_script, smoke_run):
    code, out = run_script("reports/diagnostics/tilt.py", smoke_run.run_id, RUN_CHECKPOINT, smoke_run.db, 8)
    head, *lines = out.splitlines()
    counts = _outcome_counts(head, f"checkpoint {RUN_CHECKPOINT}")
    assert code == 0 and sum(counts.values()) == 8
    rows = _rows(lines)
    assert set(rows) == set(counts)
    for outcome, rest in rows.items():
        m = re.match(r"n= *(\d+) \| last 0.5 s: hook z ([\d.]+) m, .* at its max tilt: ([\d.]+) \| .* "
                     r"\| t ([\d.]+) s$", rest)
        assert m, rest
        assert int(m.group(1)) == counts[outcome]
        assert 0 <= float(m.group(3)) <= 1 and 0 <= float(m.group(4)) <= EPISODE_S


def _shares(rest: str) -> dict[str, float]:
    shares = {o: float(p) for o, p in PCT.findall(rest)}
    assert sum(shares.values()) == pytest.approx(100, abs=0.2)
    return shares


def test_diagnostics_horizon(run_script, smoke_run):
    code, out = run_script("reports/diagnostics/horizon.py", smoke_run.run_id, RUN_CHECKPOINT, "--db", smoke_run.db,
                           "--episodes", 4, "--envs", 4)
    lines = out.splitlines()
    assert code == 0 and len(lines) == 4
    seen = []
    for line in lines:
        m = re.fullmatch(rf"checkpoint {RUN_CHECKPOINT} (mean action|sampled) +episode +([\d.]+) s: (.*?)"
                         rf"(; successes after {EPISODE_S:g} s: (\d+))?", line)
        assert m, line
        seen.append((m.group(1), float(m.group(2))))
        _shares(m.group(3))
        assert (m.group(4) is not None) == (float(m.group(2)) > EPISODE_S)  # only the longer episodes count late ones
    assert seen == [(a, n) for a in ("mean action", "sampled") for n in (EPISODE_S, 2 * EPISODE_S)]


def test_diagnostics_noise(run_script, smoke_run):
    code, out = run_script("reports/diagnostics/noise.py", smoke_run.run_id, "--db", smoke_run.db, "--episodes", 4,
                           "--envs", 4, "--std", 0, 0.2)
    lines = out.splitlines()
    assert code == 0 and len(lines) == 2
    for line, std in zip(lines, ("0.00", "0.20")):
        m = re.fullmatch(rf"checkpoint {RUN_CHECKPOINT} \(trained std {smoke_run.action_std:.2f}\) "
                         rf"action std {std}: (.*)", line)
        assert m, line
        _shares(m.group(1))


GROUPS = ("task", "exploration", "regularisation")
WEIGHTS = {"task": 0.75, "exploration": 0.1, "regularisation": 0.15}
ADV_STD = {"task": 1.0, "exploration": 2.0, "regularisation": 4.0}


@pytest.fixture
def head_store(tmp_path):
    """A multi-critic run that logged its per-head advantage spread (updates 1-4) and a PPO run that
    logged only the mixed one."""
    from cgx.store import Store

    db = tmp_path / "results.sqlite"
    with Store(db) as store:
        ids = []
        for method in ("mc+ws", "ppo"):
            rid, _ = store.register_run(task="box_push", method=method, variant="", seed=0, profile="smoke", config={},
                                        config_hash=method, total_updates=4, run_dir=str(tmp_path / method))
            for u in range(1, 5):
                metrics = {f"weight/{g}": w for g, w in WEIGHTS.items()}
                if method == "mc+ws":
                    metrics.update({f"loss/adv_std/{g}": s * u for g, s in ADV_STD.items()})
                else:
                    metrics["loss/adv_std/scalar"] = 1.0
                store.record_update(rid, u, metrics, samples=128 * u, samples_per_s=None, train_seconds=1.0)
            ids.append(rid)
    return db, ids


def test_diagnostics_head_say(run_script, head_store):
    db, (mc, ppo) = head_store
    code, out = run_script("reports/diagnostics/head_say.py", mc, "--every", 2, "--db", db)
    title, _, _, *windows = out.strip().splitlines()
    assert code == 0 and title == f"run {mc}: box_push mc+ws - seed 0"
    assert [w.split()[0] for w in windows] == ["1-2", "3-4"]
    raw = {g: WEIGHTS[g] * ADV_STD[g] for g in GROUPS}  # the spread scales every head alike, so shares hold
    expect = [WEIGHTS[g] / sum(WEIGHTS.values()) for g in GROUPS] + [raw[g] / sum(raw.values()) for g in GROUPS]
    for k, w in enumerate(windows):
        cells = [float(x) for x in w.split()[1:]]
        assert cells[:6] == pytest.approx(expect, abs=1e-3)
        assert cells[6:] == pytest.approx([ADV_STD[g] * (2 * k + 1.5) for g in GROUPS])  # mean over the window
    code, _ = run_script("reports/diagnostics/head_say.py", ppo, "--db", db)
    assert "logged no per-head advantage spread" in str(code)


def test_diagnostics_substeps(run_script, smoke_run):
    code, out = run_script("reports/diagnostics/substeps.py", smoke_run.run_id, RUN_CHECKPOINT, "--db", smoke_run.db,
                           "--episodes", 4, "--substeps", 4, 2)
    lines = out.splitlines()
    assert code == 0 and len(lines) == 2
    for line, (n, dt) in zip(lines, ((4, "0.0050"), (2, "0.0100"))):
        m = re.fullmatch(rf"run {smoke_run.run_id} checkpoint {RUN_CHECKPOINT}, {n} substeps \({dt} s\): (.*?)"
                         r"(; successes in [\d.]+ s)?", line)
        assert m, line
        _shares(m.group(1))


def _ablation_for(raw: dict, method: str, task: str) -> str:
    """An ablation of experiments.yaml that has a ``method`` variant on ``task``."""
    for name, a in raw["ablations"].items():
        methods = a["method"] if isinstance(a["method"], list) else [a["method"]]
        if method in methods and task in a.get("tasks", [task]):
            return name
    raise AssertionError(f"experiments.yaml has no ablation of {method} on {task}")


@pytest.fixture
def seed_source(tmp_path):
    """A store with a box run (seed 0) that has checkpoints and metrics at updates 1-3."""
    import torch

    from cgx.store import Store

    run_dir = tmp_path / "runs" / "source"
    (run_dir / "checkpoints").mkdir(parents=True)
    for u in (1, 2, 3):
        torch.save({"infos": {"updates": u, "config_hash": "source"}, "weights": torch.full((2,), float(u))},
                   run_dir / "checkpoints" / f"model_{u}.pt")
    db = tmp_path / "results.sqlite"
    with Store(db) as store:
        rid, _ = store.register_run(task="box_push", method="mc+ws", variant="", seed=0, profile="cpu", config={},
                                    config_hash="source", total_updates=3, run_dir=str(run_dir))
        for u in (1, 2, 3):
            store.record_update(rid, u, {"samples_per_s": 100.0 * u, "loss/value": -float(u)}, samples=1000 * u,
                                samples_per_s=100.0 * u, train_seconds=10.0 * u)
    return db, rid


def test_diagnostics_seed_from(run_script, seed_source, tmp_path):
    import torch

    from cgx.config import resolve_raw
    from cgx.store import Store

    db, src = seed_source
    ablation = _ablation_for(resolve_raw()[0], "mc+ws", "box_push")
    args = (src, 2, "--task", "box_push", "--ablation", ablation, "--method", "mc+ws", "--seed", 0, "--db", db,
            "--runs-dir", tmp_path / "runs")
    code, out = run_script("reports/diagnostics/seed_from.py", *args)
    m = re.fullmatch(rf"run (\d+) (\S+) seeded from run {src} at update 2 \(2 checkpoints, 2 updates of metrics, "
                     r"([\d.]+) min\); `cgx run` resumes it\n", out)
    assert code == 0 and m, out
    target = int(m.group(1))
    assert float(m.group(3)) == pytest.approx((1000 / 100 + 1000 / 200) / 60, abs=0.05)  # 1000 samples an update
    with Store(db) as store:
        row = store.get_run(target)
        metrics = store.metrics_df(run_ids=[target])
    assert row["variant"] == ablation and row["updates"] == 2 and row["samples"] == 2000
    assert sorted(metrics["update"].unique()) == [1, 2]
    assert metrics.set_index(["update", "name"]).loc[(2, "loss/value"), "value"] == -2.0
    run_dir = Path(row["run_dir"])
    assert run_dir.is_relative_to(tmp_path / "runs")
    saved = sorted(p.name for p in (run_dir / "checkpoints").iterdir())
    assert saved == ["model_1.pt", "model_2.pt"]
    ck = torch.load(run_dir / "checkpoints" / "model_2.pt", weights_only=False)
    assert ck["infos"]["config_hash"] == row["config_hash"] != "source"
    assert ck["infos"]["seeded_from"] == f"run {src} model_2.pt" and ck["weights"].tolist() == [2.0, 2.0]
    assert (run_dir / "SEEDED_FROM.txt").read_text().startswith(f"Updates 1..2 of this run are run {src}'s")
    with pytest.raises(AssertionError, match="target already in the store"):
        run_script("reports/diagnostics/seed_from.py", *args)


JOINT_ROW = re.compile(r"^(\w+ \w+) +range \[([-+][\d.]+), ([-+][\d.]+)\] rad \| near lower +([\d.]+)% \| "
                       r"near upper +([\d.]+)% \| median ([-+][\d.]+) rad$")


def test_diagnostics_joints(run_script, smoke_run):
    code, out = run_script("reports/diagnostics/joints.py", smoke_run.run_id, RUN_CHECKPOINT, smoke_run.db, 8)
    head, *lines = out.splitlines()
    m = re.match(rf"checkpoint {RUN_CHECKPOINT}: (\d+) steps of 8 episodes; any joint near a limit in ([\d.]+)% of them$", head)
    assert code == 0 and m, head
    assert 8 <= int(m.group(1)) <= 8 * STEPS  # each env's first episode, while it lasts
    rows = [JOINT_ROW.match(line) for line in lines]
    assert len(rows) == 6 and all(rows), lines
    for r in rows:
        lo, hi, median = float(r.group(2)), float(r.group(3)), float(r.group(6))
        assert lo < median < hi
        assert float(r.group(4)) + float(r.group(5)) <= float(m.group(2)) + 0.1  # any joint covers each one


@pytest.fixture
def speed_store(tmp_path):
    """Two seeds of one variant whose training success rises at different rates over 240 updates
    (more than a curve shows, so the curve's decimation applies), and a run that never succeeds."""
    from cgx.store import Store

    db = tmp_path / "results.sqlite"
    with Store(db) as store:
        ids = []
        for method, variant, seed, slope in (("mc+ws", "v", 0, 1 / 240), ("mc+ws", "v", 1, 1 / 480),
                                             ("ppo", "", 0, 0.0)):
            rid, _ = store.register_run(task="chair_transport", method=method, variant=variant, seed=seed,
                                        profile="smoke", config={}, config_hash=f"{method}{variant}{seed}",
                                        total_updates=240, run_dir=str(tmp_path / f"{method}{seed}"))
            for u in range(1, 241):
                store.record_update(rid, u, {"success_rate": slope * u}, samples=128 * u, samples_per_s=None,
                                    train_seconds=1.0)
            ids.append(rid)
    return db, ids


def test_diagnostics_learning_speed(run_script, speed_store):
    db, ids = speed_store
    code, out = run_script("reports/diagnostics/learning_speed.py", *ids, "--db", db)
    lines = out.strip().splitlines()
    assert code == 0 and len(lines) == 6, out
    # a curve keeps every 2nd of 240 updates: seed 0's first window (updates 2..60) averages 31/240,
    # seed 1's reaches 10 % in its second (62..120: 91/480), and the last (182..240) averages 211/240
    assert lines[0] == f"run {ids[0]}: chair_transport mc+ws v seed 0: 10 % by update 60; last 60 updates 87.9 %"
    assert lines[1].endswith("seed 1: 10 % by update 120; last 60 updates 44.0 %")
    assert lines[2].endswith("seed 0: 10 % never in 240 updates; last 60 updates 0.0 %")
    assert lines[4] == "chair_transport mc+ws v (2 seeds): 10 % at update 90 ± 42; last window 65.9 %"
    assert lines[5] == "chair_transport ppo - (1 seed): 10 % never; last window 0.0 %"
    code, _ = run_script("reports/diagnostics/learning_speed.py", 999, "--db", db)
    assert "no training success rate logged for run(s) 999" in str(code)


@pytest.fixture
def candidate_root(tmp_path):
    """An asset root with one set of two objects whose candidates are placed by hand: a chair (seat
    at 0.45 m) with one point on a leg, one on the seat top and two on the backrest, and a side table
    (no seat height) with two points on its top."""
    import json

    import numpy as np

    from cgx.assets.library import write_manifest

    side, up = [1.0, 0.0, 0.0], [0.0, 0.0, 1.0]
    objects = {"chair": ({"seat_height": 0.45}, [[0.2, 0.0, 0.1], [0.0, 0.0, 0.45], [0.0, -0.2, 0.6], [0.0, -0.2, 0.8]],
                         [side, up, side, side]),
               "table": ({}, [[0.3, 0.0, 0.5], [0.0, 0.4, 0.5]], [up, up])}
    set_dir = tmp_path / "furniture"
    for name, (params, pts, nrm) in objects.items():
        (set_dir / name).mkdir(parents=True)
        (set_dir / name / "meta.json").write_text(json.dumps({"set": "furniture", "name": name, "params": params}))
        np.savez(set_dir / name / "contacts.npz", points=np.array(pts), normals=np.array(nrm),
                 bodies=np.array(["object"] * len(pts)))
    write_manifest(set_dir, "furniture", [{"name": n, "path": n} for n in objects], None)
    return tmp_path


def test_diagnostics_candidate_places(run_script, candidate_root):
    code, out = run_script("reports/diagnostics/candidate_places.py", candidate_root, "--sets", "furniture")
    header, row = out.strip().splitlines()
    assert code == 0 and header.split()[:4] == ["root", "set", "objects", "points"], out
    # 1 of the chair's 4 points is under its seat (the table has no seat); 3 of all 6 face up;
    # mean height 2.95 / 6; mean distance out (0.2 + 0 + 0.2 + 0.2 + 0.3 + 0.4) / 6
    assert row.split()[1:] == ["furniture", "2", "6", "1", "25", "%", "50", "%", "0.49", "0.22"], row
    code, _ = run_script("reports/diagnostics/candidate_places.py", candidate_root, "--sets", "chairs")
    assert "no asset set 'chairs' (built here: furniture)" in str(code)
