"""Synthetic results stores with known per-seed rates, for the report tests (fixtures: conftest.py).

A store is described as {(task, method, variant): [per-seed episode counts]}; each seed's episodes
are laid out deterministically, so every expected mean and std can be computed by hand. Two
writers build the same store: raw SQL on the schema of ``cgx.store.schema``, and (where it exists)
the experiments helper's ``cgx.store.Store``, so the reports are checked against both.
"""

from __future__ import annotations

import json
import sqlite3
from pathlib import Path

import numpy as np

EPISODES = 20  # per seed

SCHEMA = [
    """CREATE TABLE runs (id INTEGER PRIMARY KEY, task TEXT, method TEXT, variant TEXT, seed INT, profile TEXT,
       config_json TEXT, config_hash TEXT, git_commit TEXT, git_dirty INT, status TEXT, started_at TEXT,
       finished_at TEXT, updates INT, total_updates INT, samples INT, samples_per_s REAL, train_seconds REAL,
       run_dir TEXT, UNIQUE(config_hash, seed))""",
    """CREATE TABLE metrics (run_id INT, "update" INT, name TEXT, value REAL, PRIMARY KEY(run_id, "update", name))""",
    """CREATE TABLE episodes (run_id INT, checkpoint INT, episode INT, outcome TEXT, success INT,
       completion_time REAL, final_distance REAL, max_tilt REAL, displacement REAL, deterministic INT,
       extras_json TEXT, PRIMARY KEY(run_id, checkpoint, episode, deterministic))""",
]


def counts(success: int, missed: int = 0, tipover: int = 0, collision: int = 0, n: int = EPISODES) -> dict:
    return {"success": success, "missed_contact": missed, "tipover": tipover, "collision": collision,
            "timeout": n - success - missed - tipover - collision}


# Box pushing and chair transport, 3 seeds each, 20 episodes a seed. Rates per seed are count/20.
MAIN = {
    ("box_push", "ppo", ""): [counts(10, 4, 2), counts(12, 4, 1), counts(14, 4, 0)],      # success .5 .6 .7
    ("box_push", "ppo+ws", ""): [counts(12, 2, 2), counts(12, 2, 2), counts(15, 1, 1)],
    ("box_push", "mc", ""): [counts(14, 0, 4), counts(16, 0, 3), counts(15, 1, 3)],
    ("box_push", "mc+ws", ""): [counts(18, 0, 1), counts(19, 0, 0), counts(18, 0, 1, 1)],  # one collision
    ("box_push", "mc+ws-noexp", ""): [counts(0, 20), counts(0, 20), counts(0, 19)],
    ("box_push", "mc+ws", "rawmix"): [counts(16, 1, 1), counts(17, 1, 1), counts(18, 0, 0)],
    ("chair_transport", "ppo", ""): [counts(8, 3, 3), counts(10, 2, 2), counts(6, 4, 4)],
    ("chair_transport", "ppo+ws", ""): [counts(10, 1, 3), counts(11, 1, 3), counts(12, 1, 3)],
    ("chair_transport", "mc", ""): [counts(12, 0, 6), counts(13, 0, 5), counts(14, 0, 4)],
    ("chair_transport", "mc+ws", ""): [counts(18, 0, 1), counts(18, 0, 1), counts(19, 0, 0)],
    ("chair_transport", "mc+ws-noexp", ""): [counts(0, 20), counts(0, 20), counts(0, 20)],
    ("chair_transport", "mc+ws", "rawmix"): [counts(15, 1, 2), counts(16, 1, 1), counts(16, 1, 1)],
}
# Dishwasher: joint-limit fraction per seed (every episode of a seed has the same value).
DISHWASHER_JL = {"ppo": [0.2, 0.3], "mc": [0.15, 0.25], "mc+ws": [0.08, 0.12]}
UPDATES = 10


def completion_time(seed: int, k: int) -> float:
    """Completion time of the k-th successful episode of a seed: mean over k is 5 + seed + 0.5."""
    return 5.0 + seed + (k % 2)


def weights(method: str, update: int) -> dict[str, float]:
    if method.endswith("ws"):
        f = update / (UPDATES - 1)
        return {"task": 0.75, "exploration": 0.1 - 0.09 * f, "regularisation": 0.15 + 0.09 * f}
    return {"task": 0.75, "exploration": 0.1, "regularisation": 0.15}


def curve(method_idx: int, seed: int, update: int) -> float:
    """success_rate metric: linear in the update, offset by seed (mean over seeds 0,1,2: offset 0.02)."""
    return min(1.0, 0.05 * update + 0.1 * method_idx / 5 + 0.02 * seed)


def _rows(spec: dict, dishwasher: bool, metrics: bool):
    """Yield (run dict, episodes list, metrics list of (update, {name: value}))."""
    methods = ["ppo", "ppo+ws", "mc", "mc+ws", "mc+ws-noexp"]
    for (task, method, variant), seeds in spec.items():
        for seed, c in enumerate(seeds):
            eps = []
            k = 0
            for outcome in ("success", "collision", "tipover", "missed_contact", "timeout"):
                for _ in range(c.get(outcome, 0)):
                    ok = outcome == "success"
                    eps.append({"episode": len(eps), "outcome": outcome, "success": ok,
                                "completion_time": completion_time(seed, k) if ok else float("nan"),
                                "final_distance": 0.1 if ok else 1.0, "max_tilt": 40.0 if outcome == "tipover" else 5.0,
                                "displacement": 0.1 if outcome == "missed_contact" else 1.0})
                    k += ok
            m = []
            if metrics:
                for u in range(UPDATES):
                    vals = {"success_rate": curve(methods.index(method), seed, u), "samples": (u + 1) * 128.0,
                            "reward/task": 1.0 * u + seed, "reward/exploration": 0.5 + seed,
                            "reward/regularisation": -0.1 * u, "log/Episode_Group/task": 10.0 * u + seed}
                    vals.update({f"weight/{g}": w for g, w in weights(method, u).items()})
                    m.append((u, vals))
            yield {"task": task, "method": method, "variant": variant, "seed": seed}, eps, m
    if dishwasher:
        for method, fracs in DISHWASHER_JL.items():
            for seed, f in enumerate(fracs):
                eps = [{"episode": i, "outcome": "success", "success": True, "completion_time": 3.0,
                        "final_distance": 0.0, "max_tilt": 0.0, "displacement": 1.0, "joint_limit_fraction": f}
                       for i in range(10)]
                yield {"task": "dishwasher_open", "method": method, "variant": "", "seed": seed}, eps, []


def write_sql(path: Path, spec: dict = MAIN, dishwasher: bool = True, metrics: bool = True,
              profile: str = "cpu", extra_runs: list | None = None) -> Path:
    conn = sqlite3.connect(path)
    for s in SCHEMA:
        conn.execute(s)
    for run, eps, m in _rows(spec, dishwasher, metrics):
        h = f"{run['task']}-{run['method']}-{run['variant']}-{profile}"
        cur = conn.execute(
            "INSERT INTO runs (task, method, variant, seed, profile, config_json, config_hash, status, updates,"
            " total_updates, samples) VALUES (?,?,?,?,?,?,?,?,?,?,?)",
            (run["task"], run["method"], run["variant"], run["seed"], profile, "{}", h, "finished",
             UPDATES, UPDATES, UPDATES * 128))
        rid = cur.lastrowid
        for e in eps:
            extras = {k: v for k, v in e.items() if k == "joint_limit_fraction"}
            ct = e["completion_time"]
            conn.execute("INSERT INTO episodes VALUES (?,?,?,?,?,?,?,?,?,?,?)",
                         (rid, UPDATES, e["episode"], e["outcome"], int(e["success"]),
                          None if not np.isfinite(ct) else ct, e["final_distance"], e["max_tilt"],
                          e["displacement"], 1, json.dumps(extras)))
        for u, vals in m:
            conn.executemany('INSERT INTO metrics VALUES (?,?,?,?)', [(rid, u, k, v) for k, v in vals.items()])
    conn.commit()
    conn.close()
    return path


def write_with_store(path: Path, spec: dict = MAIN, dishwasher: bool = True, metrics: bool = True,
                     profile: str = "cpu") -> Path:
    from cgx.store import Store

    with Store(path) as store:
        for run, eps, m in _rows(spec, dishwasher, metrics):
            h = f"{run['task']}-{run['method']}-{run['variant']}-{profile}"
            rid, _ = store.register_run(task=run["task"], method=run["method"], variant=run["variant"],
                                        seed=run["seed"], profile=profile, config={}, config_hash=h,
                                        total_updates=UPDATES, run_dir="runs/x")
            store.start_run(rid, git_commit=None, git_dirty=None)
            for u, vals in m:
                store.record_update(rid, u, vals, samples=(u + 1) * 128, samples_per_s=None, train_seconds=1.0)
            store.write_episodes(rid, UPDATES, True, eps)
            store.finish_run(rid)
    return path
