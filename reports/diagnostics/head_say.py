"""Each reward group's say in the policy update: under the multi-critic's normalised mix, and under
a raw mix of the same advantages (one critic on the weighted reward, as PPO and PPO+WS have).

    python reports/diagnostics/head_say.py RUN_ID [RUN_ID ...] [--every 200] [--db results.sqlite]

The multi-critic normalises each head's advantages over the rollout and mixes them A = sum_h w_h
A_h / std(A_h), so head h moves the policy in proportion to w_h. A raw mix moves it in proportion
to w_h std(A_h). A multi-critic run logs std(A_h) before normalisation (``loss/adv_std/<group>``)
and w_h (``weight/<group>``) at every update, so for each window of updates this prints both
shares, w_h / sum w and w_h std(A_h) / sum_h w_h std(A_h) (means over the window's updates).
Why: at exploration-led weights the two differ most (reports/tuning.md, twelfth pass). The raw
share uses the multi-critic's own heads; a PPO run at the same weights has other advantages, and
logs only their mixed spread (``loss/adv_std/scalar``).
"""
import argparse

import pandas as pd

from cgx.store import Store

GROUPS = ("task", "exploration", "regularisation")

ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
ap.add_argument("runs", type=int, nargs="+")
ap.add_argument("--every", type=int, default=200, help="updates a window (default 200)")
ap.add_argument("--db", default="results.sqlite")
args = ap.parse_args()

names = [f"{p}{g}" for p in ("loss/adv_std/", "weight/") for g in GROUPS]
with Store(args.db) as store:
    m = store.metrics_df(names=names, run_ids=args.runs)
for rid in args.runs:
    one = m[m["run_id"] == rid]
    if not one["name"].str.startswith("loss/adv_std/").any():
        raise SystemExit(f"{args.db}: run {rid} logged no per-head advantage spread (a multi-critic run "
                         "with its full metrics is needed: the store it trained in, or `cgx db export` "
                         "without --for-reports)")
    w = one.pivot_table(index="update", columns="name", values="value")
    weight = w[[f"weight/{g}" for g in GROUPS]].set_axis(GROUPS, axis=1)
    raw = weight * w[[f"loss/adv_std/{g}" for g in GROUPS]].set_axis(GROUPS, axis=1).to_numpy()
    window = (w.index - 1) // args.every * args.every + 1
    norm_share = weight.div(weight.sum(axis=1), axis=0).groupby(window).mean()
    raw_share = raw.div(raw.sum(axis=1), axis=0).groupby(window).mean()
    spread = w[[f"loss/adv_std/{g}" for g in GROUPS]].set_axis(GROUPS, axis=1).groupby(window).mean()
    row = one.iloc[0]
    print(f"run {rid}: {row['task']} {row['method']} {row['variant'] or '-'} seed {row['seed']}")
    table = pd.concat({"multi-critic share": norm_share, "raw-mix share": raw_share, "std(A_h)": spread}, axis=1)
    table.index = [f"{u}-{min(u + args.every - 1, int(w.index.max()))}" for u in table.index]
    print(table.round(3).to_string(), end="\n\n")
