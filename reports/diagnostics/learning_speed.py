"""How soon training success takes off: the first update at which a run's training success rate,
averaged over a window of updates, reaches a level; per run, then mean ± std over each variant's seeds.

    python reports/diagnostics/learning_speed.py RUN_ID [RUN_ID ...] [--level 0.1] [--window 60] [--db results.sqlite]

Why: the paper's candidate-count trade-off is about how fast contact is discovered (too many
candidates slow it on non-convex chairs), which the evaluation at the last checkpoint does not show.
It reads only the updates a training curve shows (``cgx.store.thin.on_curve``), so a run trained
here and the same run imported from ``reports/export`` give the same answer.
"""
import argparse

import numpy as np
import pandas as pd

from cgx.store import Store
from cgx.store.thin import curve_metric_names, on_curve

ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
ap.add_argument("runs", type=int, nargs="+")
ap.add_argument("--level", type=float, default=0.1, help="training success to reach, a fraction (default 0.1)")
ap.add_argument("--window", type=int, default=60, help="updates a window (default 60)")
ap.add_argument("--db", default="results.sqlite")
args = ap.parse_args()

with Store(args.db) as store:
    m = store.metrics_df(names=curve_metric_names(), run_ids=args.runs)
m = m[on_curve(m) & (m["name"] == "success_rate").to_numpy()]
missing = sorted(set(args.runs) - set(m["run_id"]))
if missing:
    raise SystemExit(f"{args.db}: no training success rate logged for run(s) {', '.join(map(str, missing))}")

level = f"{100 * args.level:g} %"
rows = []
for rid in args.runs:
    one = m[m["run_id"] == rid]
    window_end = ((one["update"] - 1) // args.window + 1) * args.window
    means = one.groupby(window_end.to_numpy())["value"].mean()
    reached = means.index[means.to_numpy() >= args.level]
    first = int(min(reached[0], one["update"].max())) if len(reached) else None
    r = one.iloc[0]
    rows.append({"variant": r["variant"] or "-", "method": r["method"], "task": r["task"], "first": first,
                 "last": float(means.iloc[-1])})
    when = f"by update {first}" if first is not None else f"never in {int(one['update'].max())} updates"
    print(f"run {rid}: {r['task']} {r['method']} {r['variant'] or '-'} seed {r['seed']}: "
          f"{level} {when}; last {args.window} updates {100 * means.iloc[-1]:.1f} %")

print()
for (task, method, variant), g in pd.DataFrame(rows).groupby(["task", "method", "variant"], sort=False):
    firsts = g["first"].dropna().to_numpy(float)
    never = len(g) - len(firsts)
    spread = f" ± {firsts.std(ddof=1):.0f}" if len(firsts) > 1 else ""
    when = f"{level} at update {firsts.mean():.0f}{spread}" if len(firsts) else f"{level} never"
    print(f"{task} {method} {variant} ({len(g)} seed{'s' if len(g) > 1 else ''}): {when}"
          + (f", {never} never" if never and len(firsts) else "")
          + f"; last window {100 * np.mean(g['last']):.1f} %")
