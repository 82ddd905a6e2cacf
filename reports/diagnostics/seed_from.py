"""Start a run from another run's checkpoint when the two configs train identically up to it.

    python reports/diagnostics/seed_from.py SRC_RUN_ID UPDATE --task T --ablation A --method M --seed S [--db results.sqlite] [--runs-dir runs]

Why: ``chair-sharp-anneal`` differs from ``chair-sharp-contact-long`` only after update 1200 (the
std schedule holds 0.2 until then, which is where the clamp held run 22's std), and its first 8
updates were checked equal to run 22's to the bit (loss, hook distance, std, learning rate). So
its updates 1..1200 are run 22's. This registers the target run in the store, copies the source's
checkpoints up to UPDATE (their ``infos`` retagged with the target's config hash and name) and
its per-update metrics and training seconds up to UPDATE, and writes SEEDED_FROM.txt in the run
folder. ``cgx run`` then resumes the target from UPDATE like any interrupted run. Refuses a target
that already has a row or a folder.
"""
import argparse
import sqlite3
from pathlib import Path

import torch

from cgx.config import resolve_raw
from cgx.experiments import checkpoints as ck
from cgx.experiments.identity import git_info
from cgx.store import Store
from cgx.experiments.sweep import plan_runs
from cgx.experiments.train import store_config, write_run_files

ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
ap.add_argument("src", type=int)
ap.add_argument("update", type=int)
ap.add_argument("--task", required=True)
ap.add_argument("--ablation", required=True)
ap.add_argument("--method", required=True)
ap.add_argument("--seed", type=int, required=True)
ap.add_argument("--db", default="results.sqlite")
ap.add_argument("--runs-dir", default=None, help="root of the run folders (default: paths.runs)")
args = ap.parse_args()

raw, source = resolve_raw()
(spec,) = plan_runs(raw, source, tasks=[args.task], methods=[args.method], ablations=[args.ablation],
                    seeds=[args.seed], profile=None, grid=[], runs_root=str(Path(args.runs_dir or raw["paths"]["runs"]).resolve()))
con = sqlite3.connect(args.db, timeout=60)
con.row_factory = sqlite3.Row
src = dict(con.execute("select * from runs where id = ?", (args.src,)).fetchone())
assert src["seed"] == args.seed and src["task"] == args.task, "source and target must share task and seed"
assert con.execute("select count(*) from runs where config_hash = ? and seed = ?", (spec.config_hash, spec.seed)).fetchone()[0] == 0, "target already in the store"
assert not Path(spec.run_dir).exists(), f"{spec.run_dir} exists"
src_cks = {k: p for k, p in ck.list_checkpoints(src["run_dir"]).items() if k <= args.update}
assert args.update in src_cks, f"source has no checkpoint at {args.update}"
rows = con.execute('select "update", name, value from metrics where run_id = ? and "update" <= ?', (args.src, args.update)).fetchall()
assert max(r["update"] for r in rows) == args.update
# training seconds of the source up to UPDATE: its per-update times (samples / samples_per_s of the update)
per_update = {r["update"]: r["value"] for r in rows if r["name"] == "samples_per_s"}
spu = src["samples"] / src["updates"]
seconds = sum(spu / v for v in per_update.values())
con.close()

with Store(args.db) as store:
    run_id, action = store.register_run(task=spec.task, method=spec.method, variant=spec.variant, seed=spec.seed,
                                        profile=spec.profile, config=store_config(spec), config_hash=spec.config_hash,
                                        total_updates=spec.total_updates, run_dir=spec.run_dir)
    assert action == "new"
    spec.run_id = run_id
    spec.git_commit, spec.git_dirty = git_info()
    write_run_files(spec)
    for k, p in sorted(src_cks.items()):
        d = torch.load(p, weights_only=False, map_location="cpu")
        d["infos"] = dict(d["infos"], config_hash=spec.config_hash, run=spec.key, seeded_from=f"run {args.src} {p.name}")
        ck.atomic_torch_save(d, ck.checkpoint_path(spec.run_dir, k))
    metrics = {}
    for r in rows:
        metrics.setdefault(r["update"], {})[r["name"]] = r["value"]
    for u in sorted(metrics):
        store.record_update(run_id, u, metrics[u], samples=int(u * spu), samples_per_s=src["samples_per_s"], train_seconds=seconds)
(Path(spec.run_dir) / "SEEDED_FROM.txt").write_text(
    f"Updates 1..{args.update} of this run are run {args.src}'s ({src['variant']}, {src['run_dir']}): its checkpoints\n"
    f"up to {args.update} (infos retagged), its per-update metrics and {seconds:.0f} s of its training time.\n"
    f"The two configs train identically up to update {args.update} (reports/diagnostics/seed_from.py).\n")
print(f"run {run_id} {spec.key} seeded from run {args.src} at update {args.update} ({len(src_cks)} checkpoints, "
      f"{len(metrics)} updates of metrics, {seconds / 60:.1f} min); `cgx run` resumes it")
