"""The reports: store -> statistics -> (CSV frame, figure, text tables). One function a report.

Each ``build_*`` returns a :class:`Report` whose ``data`` frame is exactly what its figure plots
(written as the CSV); :func:`write` saves it. Building never writes, and writing goes through
temporary files renamed into place, so a failing report leaves no half-written output.
"""

from __future__ import annotations

import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from cgx.errors import CgxError
from cgx.report import figures, stats, tables
from cgx.report.data import GROUP, Selection, Store, describe, extras_column, groups_in_order, tasks_in_order
from cgx.report.names import PROPOSED, label, outcome_name, task_name
from cgx.contracts import GROUP_NAMES as WEIGHT_GROUPS
from cgx.contracts import OUTCOMES

# fig5's outcome order (the paper's figure): success, then the failure modes it discusses;
# collision (cgx's addition) only where it occurred.
FIG5_OUTCOMES = ("success", "missed_contact", "tipover", "timeout")
CURVE_METRICS = ("success_rate", "reward/task", "reward/exploration", "reward/regularisation")
EPISODE_GROUP = "log/Episode_Group/"  # the env's per-episode group sums, as logged by the trainer
REPORTS = ("fig5", "table", "runs", "curves", "schedule", "goals", "dishwasher", "stats")


@dataclass
class Report:
    name: str
    data: pd.DataFrame
    figure: Any = None
    texts: dict[str, str] = field(default_factory=dict)  # extension -> content
    notes: list[str] = field(default_factory=list)


def write(report: Report, out: str | Path) -> list[Path]:
    """Write ``<out>/<name>.csv``, ``.png``, ``.pdf`` and any text tables; returns the paths."""
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    staged: list[tuple[Path, Path]] = []
    try:
        def stage(ext: str) -> Path:
            final = out / f"{report.name}.{ext}"
            tmp = out / f".{report.name}.{ext}.tmp"
            staged.append((tmp, final))
            return tmp

        report.data.to_csv(stage("csv"), index=False)
        if report.figure is not None:
            with figures.style():
                report.figure.savefig(stage("png"), format="png")
                report.figure.savefig(stage("pdf"), format="pdf")
        for ext, text in report.texts.items():
            stage(ext).write_text(text)
        for tmp, final in staged:
            os.replace(tmp, final)
    finally:
        for tmp, _ in staged:
            tmp.unlink(missing_ok=True)
    return [final for _, final in staged]


def _missing_tasks(sel: Selection, present: list[str]) -> list[str]:
    return [f"no runs for task {t!r} in the store; its panel is left out" for t in sel.tasks if t not in present]


def _ordered(df: pd.DataFrame) -> pd.DataFrame:
    """Rows sorted by task, then the reports' method order; adds the ``label`` column."""
    from cgx.report.names import group_key, task_key

    df = df.copy()
    df["label"] = [label(m, v) for m, v in zip(df["method"], df["variant"])]
    key = [(task_key(t), group_key(m, v)) for t, m, v in zip(df["task"], df["method"], df["variant"])]
    df["_k"] = key
    return df.sort_values("_k", kind="stable").drop(columns="_k").reset_index(drop=True)


def _extra_outcomes(per_seed: pd.DataFrame) -> list[str]:
    """Outcome columns of :func:`stats.seed_rates` beyond OUTCOMES (written by a newer cgx)."""
    return [c for c in per_seed.columns if c not in OUTCOMES and c not in GROUP + ["seed", "episodes", "completion_time"]]


def _subtitles(ep: pd.DataFrame, sel: Selection) -> dict[str, str]:
    return {t: describe(ep[ep["task"] == t], sel.deterministic) for t in ep["task"].unique()}


# ---------------------------------------------------------------------------------------------
# fig5
# ---------------------------------------------------------------------------------------------


def build_fig5(store: Store, sel: Selection) -> Report:
    if not sel.tasks:  # the dishwasher has its own report; fig5 is about moving objects
        tasks = sorted(t for t in store.runs(Selection(**{**sel.__dict__}), need="episodes")["task"].unique()
                       if t != DISHWASHER_TASK)
        if tasks:
            sel = Selection(**{**sel.__dict__, "tasks": tuple(tasks)})
    ep = store.episodes(sel)
    per_seed = stats.seed_rates(ep)
    extra = _extra_outcomes(per_seed)
    outcomes = list(FIG5_OUTCOMES)
    if per_seed["collision"].sum() > 0:
        outcomes.append("collision")
    outcomes += [c for c in extra if per_seed[c].sum() > 0]
    agg = stats.over_seeds(per_seed, outcomes + ["episodes"])
    rows = []
    for _, r in agg.iterrows():
        for o in outcomes:
            rows.append({"task": r["task"], "method": r["method"], "variant": r["variant"], "outcome": o,
                         "mean": r[f"{o}_mean"], "std": r[f"{o}_std"], "n_seeds": int(r["n_seeds"]),
                         "episodes_per_seed": r["episodes_mean"]})
    data = _ordered(pd.DataFrame(rows))
    data["profile"] = ep["profile"].iloc[0]
    data = data[["task", "method", "variant", "label", "outcome", "mean", "std", "n_seeds", "episodes_per_seed", "profile"]]
    fig = figures.fig5(data, outcomes, _subtitles(ep, sel))
    notes = _missing_tasks(sel, list(ep["task"].unique()))
    return Report("fig5", data, fig, notes=notes)


# ---------------------------------------------------------------------------------------------
# table
# ---------------------------------------------------------------------------------------------


def build_table(store: Store, sel: Selection) -> Report:
    ep = store.episodes(sel)
    per_seed = stats.seed_rates(ep)
    failures = [f for f in FIG5_OUTCOMES[1:]] + (["collision"] if per_seed["collision"].sum() > 0 else [])
    extra = _extra_outcomes(per_seed)
    failures += [c for c in extra if per_seed[c].sum() > 0]
    cols = ["success"] + failures + ["completion_time", "episodes"]
    agg = _ordered(stats.over_seeds(per_seed, cols))
    keep = ["task", "method", "variant", "label", "n_seeds"]
    data = agg[keep].copy()
    data["episodes_per_seed"] = agg["episodes_mean"]
    for c in cols[:-1]:
        data[f"{c}_mean"] = agg[f"{c}_mean"]
        data[f"{c}_std"] = agg[f"{c}_std"]
    data["profile"] = ep["profile"].iloc[0]

    header = ["Task", "Method", "Seeds", "Success (%)"] + [f"{outcome_name(f)} (%)" for f in failures] + ["Completion time (s)"]
    rows = []
    for _, r in data.iterrows():
        rows.append([task_name(r["task"]), r["label"], str(int(r["n_seeds"]))]
                    + [tables.pm(r[f"{c}_mean"], r[f"{c}_std"], 100.0) for c in ["success"] + failures]
                    + [tables.pm(r["completion_time_mean"], r["completion_time_std"], 1.0)])
    align = ["l", "l"] + ["r"] * (len(header) - 2)
    info = describe(ep, sel.deterministic)
    caption = f"Outcomes, mean {tables.PM} std over seeds; completion time over successful episodes ({info})."
    md = f"{caption}\n\n" + tables.markdown(header, rows, align)
    tex = tables.latex(header, rows, align, group_col=0, caption=caption)
    fig = figures.table(header, rows, caption)
    return Report("table", data, fig, texts={"md": md, "tex": tex}, notes=_missing_tasks(sel, list(ep["task"].unique())))


# ---------------------------------------------------------------------------------------------
# runs: one row per run (seed)
# ---------------------------------------------------------------------------------------------


def build_runs(store: Store, sel: Selection) -> Report:
    """Every selected run on its own row: id, updates, training minutes, each outcome's rate at
    the evaluated checkpoint, and the other evaluation rule's success where the store has it
    (sampled actions beside the mean action, or the reverse with --stochastic).

    Why: fig5 and the table average over seeds, and a seed that stalls hides in a mean ± std.
    This is the list a results README quotes from. Only runs with evaluation episodes under the
    chosen rule are listed (``cgx status`` shows the pending, running and failed ones).
    """
    ep = store.episodes(sel)
    per_seed = stats.seed_rates(ep)
    outcomes = list(FIG5_OUTCOMES) + ["collision"]  # the table's order; every rate, zeros included
    outcomes += _extra_outcomes(per_seed)
    keys = GROUP + ["seed"]
    # the runs are those of ``ep`` (one read of the selection: a store being written to cannot
    # swap a seed's run between two reads)
    ck = ep.groupby("run_id")["checkpoint"].max().rename("checkpoint").reset_index()
    ids = ep.drop_duplicates("run_id")[["run_id"] + keys]
    meta = store.all_runs()[["run_id", "updates", "total_updates", "train_seconds"]]
    data = ids.merge(meta, on="run_id").merge(ck, on="run_id")
    data["train_min"] = data.pop("train_seconds") / 60.0
    data = data.merge(per_seed[keys + outcomes + ["episodes", "completion_time"]], on=keys, how="left")
    # the other evaluation rule at the same checkpoint (cgx run's evaluation.also_stochastic)
    other_name = "sampled" if sel.deterministic else "mean_action"
    other = store.episodes_of(data["run_id"], not sel.deterministic)
    other = other.merge(ck, on=["run_id", "checkpoint"])
    other["success"] = other["success"].astype(float)
    o = other.groupby("run_id").agg(**{f"{other_name}_success": ("success", "mean"),
                                       f"{other_name}_episodes": ("success", "size")}).reset_index()
    data = data.merge(o, on="run_id", how="left")
    data[f"{other_name}_episodes"] = data[f"{other_name}_episodes"].fillna(0).astype(int)
    data = _ordered(data)
    data["profile"] = ep["profile"].iloc[0]
    data = data[["task", "method", "variant", "label", "seed", "run_id", "updates", "total_updates", "checkpoint",
                 "train_min", "episodes"] + outcomes + ["completion_time", f"{other_name}_success",
                                                          f"{other_name}_episodes", "profile"]]

    other_rule = "sampled actions" if sel.deterministic else "mean action"
    header = (["Task", "Method", "Seed", "Run", "Updates", "Train (min)", "Success (%)"]
              + [f"{outcome_name(o)} (%)" for o in outcomes if o != "success"]
              + ["Completion time (s)", f"Success, {other_rule} (%)"])
    rows = []
    for _, r in data.iterrows():
        rows.append([task_name(r["task"]), r["label"], str(int(r["seed"])), str(int(r["run_id"])),
                     f"{int(r['updates'])}/{int(r['total_updates'])}", tables.pm(r["train_min"], None, 1.0)]
                    + [tables.pm(r[o], None, 100.0) for o in ["success"] + [o for o in outcomes if o != "success"]]
                    + [tables.pm(r["completion_time"], None, 1.0), tables.pm(r[f"{other_name}_success"], None, 100.0)])
    total = float(np.nansum(data["train_min"]))
    caption = (f"One row per run ({len(data)} runs, {total:.1f} min of training): outcomes of its evaluation "
               f"episodes at the evaluated checkpoint, the last one unless --checkpoint ({describe(ep, sel.deterministic)}); the last column "
               f"is the same checkpoint's success with {other_rule}, where evaluated.")
    align = ["l", "l"] + ["r"] * (len(header) - 2)
    md = f"{caption}\n\n" + tables.markdown(header, rows, align)
    notes = _missing_tasks(sel, list(ep["task"].unique()))
    if sel.checkpoint is not None:
        left = sorted(set(store.runs(sel, need="episodes")["run_id"]) - set(data["run_id"]))
        if left:
            notes.append(f"runs without evaluation episodes at checkpoint {sel.checkpoint} are left out: "
                         + ", ".join(map(str, left)))
    return Report("runs", data, None, texts={"md": md}, notes=notes)


# ---------------------------------------------------------------------------------------------
# curves
# ---------------------------------------------------------------------------------------------


CURVE_POINTS = 200  # per curve at most: a 1200-update sweep of 40 runs stays a small CSV


def curve_updates(updates, max_points: int = CURVE_POINTS) -> np.ndarray:
    """The updates a training curve shows: all of them up to ``max_points``, else every k-th one
    (k = ceil(n / max_points)) and always the last, so the CSV holds exact values at the updates it
    lists (decimated, not smoothed)."""
    u = np.sort(np.asarray(list(updates)))
    if len(u) <= max_points:
        return u
    k = -(-len(u) // max_points)
    keep = u[k - 1::k]
    return keep if keep[-1] == u[-1] else np.append(keep, u[-1])


def curve_metric_names() -> list[str]:
    """The metrics :func:`build_curves` reads."""
    return ["success_rate", "samples"] + [f"{p}{g}" for g in WEIGHT_GROUPS for p in (EPISODE_GROUP, "reward/")]


def thin_for_reports(metrics: pd.DataFrame) -> pd.DataFrame:
    """The rows of a metrics table (run_id, update, name, value) that the reports read: the curve
    metrics at the updates :func:`curve_updates` shows and every ``weight/*`` row (the schedule's
    knots are found across runs), plus every ``loss/adv_std/*`` row (each head's advantage spread,
    which with the weights gives each group's say in the update: reports/diagnostics/head_say.py).
    About 16 % of the table for 1200-update chair runs (weights and spreads are most of it),
    small enough to commit, and an import of it gives the same curves.csv and schedule.csv as the
    whole table."""
    curve = metrics["name"].isin(curve_metric_names())
    keep = metrics["name"].str.startswith(("weight/", "loss/adv_std/")).to_numpy().copy()
    for _, idx in metrics[curve].groupby("run_id").groups.items():
        rows = metrics.loc[idx]
        keep[metrics.index.get_indexer(idx[rows["update"].isin(curve_updates(rows["update"].unique()))])] = True
    return metrics[keep]


def build_curves(store: Store, sel: Selection) -> Report:
    """Success rate and each group's return against samples. The group return is the env's
    episode sum (``log/Episode_Group/<g>``, mean over the episodes that ended in the update) where
    logged, else the mean per-step group reward (``reward/<g>``). At most CURVE_POINTS updates
    per curve (:func:`curve_updates`)."""
    m = store.metrics(sel, names=curve_metric_names())
    present = set(m["name"])
    metrics = ["success_rate"] if "success_rate" in present else []
    for g in WEIGHT_GROUPS:
        for name in (f"{EPISODE_GROUP}{g}", f"reward/{g}"):
            if name in present:
                metrics.append(name)
                break
    if not metrics:
        raise CgxError(f"{store.path}: the selected runs logged none of {', '.join(CURVE_METRICS)}")
    use_samples = bool((m["name"] == "samples").any())
    x_col = "samples" if use_samples else "update"
    # Vectorised over (group, update): per-seed values first, then mean/std/count across seeds.
    vals = m[m["name"].isin(metrics)]
    g = vals.groupby(GROUP + ["name", "update"], sort=False)["value"]
    data = pd.concat([g.mean().rename("mean"), g.std(ddof=1).rename("std"), g.count().rename("n_seeds")],
                     axis=1).reset_index()
    data = data.rename(columns={"name": "metric"})
    data = data[data["update"].isin(curve_updates(data["update"].unique()))]
    if use_samples:
        xs = m[m["name"] == "samples"].groupby(GROUP + ["update"])["value"].mean().rename("x").reset_index()
        data = data.merge(xs, on=GROUP + ["update"], how="left")
    else:
        data["x"] = data["update"].astype(float)
    data = _ordered(data)
    data["_m"] = [metrics.index(k) for k in data["metric"]]
    data = data.sort_values(["_m", "update"], kind="stable").drop(columns="_m").pipe(_ordered)
    data["x_is"] = x_col
    data["profile"] = m["profile"].iloc[0]
    data = data[["task", "method", "variant", "label", "metric", "update", "x", "x_is", "mean", "std", "n_seeds", "profile"]]
    seeds = m.groupby(GROUP)["seed"].nunique()
    subs = {}
    for t in m["task"].unique():
        s = seeds.loc[t]
        n = f"{s.min()}" if s.min() == s.max() else f"{s.min()}-{s.max()}"
        subs[t] = f"profile {m['profile'].iloc[0]} · {n} seed{'s' if s.max() > 1 else ''} · mean ± std over seeds"
    fig = figures.curves(data, metrics, "samples" if use_samples else "update", subs)
    notes = _missing_tasks(sel, list(m["task"].unique()))
    if not use_samples:
        notes.append("no 'samples' metric in the store: curves are against the update index")
    return Report("curves", data, fig, notes=notes)


# ---------------------------------------------------------------------------------------------
# schedule
# ---------------------------------------------------------------------------------------------


def _group_weights_fn():
    try:
        from cgx.rl.methods import group_weights
    except ImportError:
        return None
    return group_weights


def _schedule_knots(data: pd.DataFrame, tol: float = 1e-6) -> np.ndarray:
    """Rows to keep of a logged schedule: each curve's first and last update and every update where
    its slope changes. The weights are piecewise linear in the update, so linear interpolation
    between the kept rows gives back every logged value (within ``tol``): one row per knot instead
    of one per update (the CSV had grown to 4.5 MB with 20 runs)."""
    keep = np.zeros(len(data), dtype=bool)
    u_all, w_all = data["update"].to_numpy(float), data["weight"].to_numpy(float)
    for idx in data.groupby(["method", "variant", "group"], sort=False).indices.values():
        pos = idx[np.argsort(u_all[idx], kind="stable")]  # row positions in update order
        u, w = u_all[pos], w_all[pos]
        k = np.zeros(len(pos), dtype=bool)
        k[0] = k[-1] = True
        if len(pos) > 2:
            # the middle point of three is kept when it is off the line through its neighbours
            line = w[:-2] + (w[2:] - w[:-2]) * (u[1:-1] - u[:-2]) / (u[2:] - u[:-2])
            k[1:-1] = np.abs(w[1:-1] - line) > tol
        keep[pos] = k
    return keep


def build_schedule(store: Store | None, sel: Selection, methods: list[str], total_updates: int | None) -> Report:
    """From the stored ``weight/*`` metrics (what ran) where present, else from the presets.

    ``methods`` and ``total_updates`` are used only for the preset fallback.
    """
    from cgx.report.names import group_key

    notes: list[str] = []
    data = None
    if store is not None:
        try:
            m = store.metrics(sel, prefix="weight/")
        except CgxError:
            m = None
        if m is not None and not m.empty:
            m = m.copy()
            m["group"] = m["name"].str.slice(len("weight/"))
            g = m.groupby(["method", "variant", "group", "update"], sort=False)["value"]
            data = g.mean().rename("weight").reset_index()
            data["n_runs"] = g.size().to_numpy()
            data["spread"] = (g.max() - g.min()).to_numpy()
            if (data["spread"] > 1e-9).any():
                notes.append("weights differ between runs of one method (e.g. between tasks); the mean is plotted")
            data = data[_schedule_knots(data)].reset_index(drop=True)
            data["source"] = "metrics"
            subtitle = f"logged weights (weight/* metrics) · profile {m['profile'].iloc[0]} · {m['run_id'].nunique()} runs"
    if data is None:
        fn = _group_weights_fn()
        if fn is None:
            raise CgxError("no weight/* metrics in the store and cgx.rl.methods.group_weights is not available: "
                           "nothing to plot the schedule from")
        if store is not None:  # the stored runs' methods and length, where there are runs
            try:
                runs = store.runs(sel, need=None)
            except CgxError:
                runs = None
            if runs is not None and not runs.empty:
                methods = sorted(set(runs["method"]), key=lambda m: group_key(m, ""))
                stored_total = pd.to_numeric(runs["total_updates"], errors="coerce").max()
                if np.isfinite(stored_total) and stored_total > 0:
                    total_updates = int(stored_total)
        if not total_updates or total_updates < 1:
            raise CgxError("schedule from the presets needs the run length: pass --updates N")
        rows = []
        updates = np.unique(np.linspace(0, total_updates, min(total_updates, 400) + 1).astype(int))
        for method in methods:
            for u in updates:
                w = fn(method, int(u), int(total_updates))
                for grp, v in zip(WEIGHT_GROUPS, w):
                    rows.append({"method": method, "variant": "", "group": grp, "update": int(u), "weight": float(v)})
        data = pd.DataFrame(rows)
        data["n_runs"] = 0
        data["source"] = "cgx.rl.methods.group_weights"
        subtitle = f"method presets (cgx.rl.methods.group_weights) · {total_updates} updates"
        where = "no store" if store is None else "no weight/* metrics for the selected runs in the store"
        notes.append(f"{where}: weights computed from the method presets for {total_updates} updates")

    data["label"] = [label(m, v) for m, v in zip(data["method"], data["variant"])]
    data["_k"] = [(group_key(m, v), WEIGHT_GROUPS.index(g) if g in WEIGHT_GROUPS else 9, u)
                  for m, v, g, u in zip(data["method"], data["variant"], data["group"], data["update"])]
    data = data.sort_values("_k", kind="stable").drop(columns="_k").reset_index(drop=True)
    cols = ["method", "variant", "label", "group", "update", "weight", "n_runs", "source"]
    data = data[cols]
    fig = figures.schedule(data, subtitle)
    return Report("schedule", data, fig, notes=notes)


# ---------------------------------------------------------------------------------------------
# dishwasher
# ---------------------------------------------------------------------------------------------

DISHWASHER_TASK = "dishwasher_open"
JOINT_LIMIT_KEY = "joint_limit_fraction"


def build_dishwasher(store: Store, sel: Selection) -> Report:
    if not sel.tasks:
        sel = Selection(**{**sel.__dict__, "tasks": (DISHWASHER_TASK,)})
    ep = store.episodes(sel)
    ep = ep.assign(jl=extras_column(ep, JOINT_LIMIT_KEY))
    if ep["jl"].isna().all():
        raise CgxError(f"{store.path}: the selected episodes have no {JOINT_LIMIT_KEY!r} in extras_json")
    per_seed = ep.groupby(GROUP + ["seed"])["jl"].agg(["mean", "count"]).reset_index()
    per_seed = per_seed.rename(columns={"mean": "jl", "count": "episodes"})
    agg = stats.over_seeds(per_seed.dropna(subset=["jl"]), ["jl", "episodes"])
    data = _ordered(agg)
    data = data.rename(columns={"jl_mean": "mean", "jl_std": "std", "episodes_mean": "episodes_per_seed"})
    notes = []
    rel = np.full(len(data), np.nan)
    for task in data["task"].unique():
        base = data[(data["task"] == task) & (data["method"] == "ppo") & (data["variant"] == "")]
        idx = data["task"] == task
        if base.empty or not base["mean"].iloc[0] > 0:
            notes.append(f"{task}: no PPO runs with a non-zero fraction, so no relative change")
            continue
        rel[idx.to_numpy()] = data.loc[idx, "mean"].to_numpy() / base["mean"].iloc[0] - 1.0
    data["rel_change_vs_ppo"] = rel
    data["profile"] = ep["profile"].iloc[0]
    data = data[["task", "method", "variant", "label", "mean", "std", "n_seeds", "episodes_per_seed",
                 "rel_change_vs_ppo", "profile"]]
    if data["task"].nunique() > 1:
        raise CgxError("the dishwasher report shows one task; pick it with --task")
    fig = figures.dishwasher(data, describe(ep, sel.deterministic))
    return Report("dishwasher", data, fig, notes=notes)


# ---------------------------------------------------------------------------------------------
# stats
# ---------------------------------------------------------------------------------------------


def build_stats(store: Store, sel: Selection, reps: int = 50_000, seed: int = 0, level: float = 0.95) -> Report:
    ep = store.episodes(sel)
    per_seed = stats.seed_rates(ep)
    groups = groups_in_order(per_seed)
    tasks_by_group = {g: set(per_seed[(per_seed["method"] == g[0]) & (per_seed["variant"] == g[1])]["task"]) for g in groups}
    notes = []
    tasks = tasks_in_order(per_seed)
    if not any(all(t in ts for ts in tasks_by_group.values()) for t in tasks):
        # no task has every group (e.g. chair-only ablations beside the box sweep): keep the task
        # with the most groups and the groups that have it, and say which were left out
        best = max(tasks, key=lambda t: (sum(t in ts for ts in tasks_by_group.values()), -tasks.index(t)))
        left = [g for g in groups if best not in tasks_by_group[g]]
        groups = [g for g in groups if best in tasks_by_group[g]]
        notes.append(f"groups without {best} runs are left out: {', '.join(label(*g) for g in left)}")
        keep = set(groups)
        per_seed = per_seed[[g in keep for g in zip(per_seed["method"], per_seed["variant"])]]
        ep = ep[[g in keep for g in zip(ep["method"], ep["variant"])]]
        tasks_by_group = {g: tasks_by_group[g] for g in groups}
    common = [t for t in tasks if all(t in ts for ts in tasks_by_group.values())]
    dropped = [t for t in tasks_in_order(per_seed) if t not in common]
    if dropped:
        notes.append(f"tasks without runs of every method are left out: {', '.join(dropped)}")

    def strata(g):
        d = per_seed[(per_seed["method"] == g[0]) & (per_seed["variant"] == g[1])]
        return [d[d["task"] == t]["success"].to_numpy(float) for t in common]

    rows = []
    for g in groups:
        s = strata(g)
        est, lo, hi = stats.iqm_ci(s, reps=reps, level=level, seed=seed)
        rows.append({"kind": "iqm", "method": g[0], "variant": g[1], "label": label(*g), "other": "",
                     "tasks": " ".join(common), "n_runs": int(sum(len(x) for x in s)),
                     "estimate": est, "ci_low": lo, "ci_high": hi})
    # P(MC+WS > X): with one group per method the selection is one experiment (e.g. --variant
    # METHOD=VARIANT), so MC+WS against every other group; otherwise the plain MC+WS against every
    # other group (its own ablation variants included), and an ablation's MC+WS against the other
    # methods of the same ablation (one experiment, one setting)
    proposed_groups = [g for g in groups if g[0] == PROPOSED]
    if len(proposed_groups) == 1 and len({m for m, _ in groups}) == len(groups):
        pairs = [(proposed_groups[0], g) for g in groups if g != proposed_groups[0]]
    else:
        pairs = [((PROPOSED, ""), g) for g in groups if (PROPOSED, "") in groups and g != (PROPOSED, "")]
        pairs += [((PROPOSED, v), g) for (m, v) in groups if m == PROPOSED and v
                  for g in groups if g[1] == v and g[0] != PROPOSED]
    for proposed, g in pairs:
        est, lo, hi = stats.poi_ci(strata(proposed), strata(g), reps=reps, level=level, seed=seed)
        rows.append({"kind": "poi", "method": PROPOSED, "variant": proposed[1], "label": label(*proposed),
                     "other": label(*g), "tasks": " ".join(common), "n_runs": int(sum(len(x) for x in strata(g))),
                     "estimate": est, "ci_low": lo, "ci_high": hi})
    if not pairs:
        notes.append("no MC+WS runs to compare with the selection's other methods: no probability of improvement")
    data = pd.DataFrame(rows)
    data["level"] = level
    data["reps"] = reps
    data["profile"] = ep["profile"].iloc[0]
    info = describe(ep[ep["task"].isin(common)], sel.deterministic)
    fig = figures.stats(data[data["kind"] == "iqm"], data[data["kind"] == "poi"],
                        f"{', '.join(task_name(t) for t in common)} · {info} · stratified bootstrap, {reps} reps")
    return Report("stats", data, fig, notes=notes)


# ---------------------------------------------------------------------------------------------
# goals: the qualitative top view
# ---------------------------------------------------------------------------------------------

GOALS_TASKS = ("chair_transport", "box_push")


def pick_run(store: Store, sel: Selection, seed: int | None = None) -> dict:
    """The run a qualitative figure shows: the selection's first task of (chair transport, box
    pushing), MC+WS unless --method says otherwise, the lowest seed (or ``seed``)."""
    if not sel.methods:
        sel = Selection(**{**sel.__dict__, "methods": (PROPOSED,)})
    runs = store.runs(sel, need=None)
    runs = runs[runs["status"].fillna("") == "finished"] if (runs["status"] == "finished").any() else runs
    order = [t for t in GOALS_TASKS if t in set(runs["task"])] + sorted(set(runs["task"]) - set(GOALS_TASKS))
    runs = runs[runs["task"] == order[0]]
    if seed is not None:
        runs = runs[runs["seed"] == seed]
        if runs.empty:
            raise CgxError(f"{store.path}: no {order[0]} run of seed {seed} in the selection")
    runs = runs.sort_values(["seed", "run_id"])
    return runs.iloc[0].to_dict()


def goal_rollout(env, policy, goals, robot_pose, object_yaw: float = 0.0) -> tuple[pd.DataFrame, list[str]]:
    """One episode per env with fixed robot and object poses and the given goals; the object's and
    the base's xy at every step until the env's episode ended. Returns (paths, outcome per goal)."""
    import torch


    if not hasattr(env, "reset_with"):
        raise CgxError("the task's env has no reset_with(goals=..., robot_pose=...) hook: no goals figure")
    if getattr(env, "kind", "free") != "free":
        raise CgxError("the goals figure is for free objects (box pushing, chair transport), not the dishwasher")
    n = len(goals)
    obs = env.reset_with(torch.arange(n), goals=torch.as_tensor(goals, dtype=torch.float64),
                         robot_pose=torch.as_tensor(np.repeat(np.asarray(robot_pose, float)[None], n, 0)),
                         object_yaw=torch.full((n,), float(object_yaw), dtype=torch.float64),
                         arm_q=env.arm_q_default.expand(n, -1).clone(), contact_index=torch.zeros(n, dtype=torch.long),
                         friction=torch.full((n,), 0.8, dtype=torch.float64),
                         mass=torch.full((n,), 3.0, dtype=torch.float64))
    if hasattr(policy, "reset"):
        policy.reset()
    alive = torch.ones(n, dtype=torch.bool)
    outcome = ["running"] * n
    rows = []
    dt = float(getattr(env, "dt", 0.02))

    def record(step: int) -> None:
        o, b = env.obj_pos[:, :2].double().numpy(), env.base_pos[:, :2].double().numpy()
        for i in alive.nonzero(as_tuple=True)[0].tolist():
            rows.append((i, step, step * dt, o[i, 0], o[i, 1], b[i, 0], b[i, 1]))

    record(0)
    step = 0
    with torch.inference_mode():
        while bool(alive.any()) and step < int(env.max_episode_length) + 5:
            obs, _, dones, extras = env.step(policy(obs, stochastic_output=False))
            step += 1
            if hasattr(policy, "reset"):
                policy.reset(dones)
            eps = extras.get("episodes") or {}
            for j, i in enumerate(torch.as_tensor(eps.get("env_ids", [])).long().tolist()):
                if alive[i]:
                    outcome[i] = OUTCOMES[int(eps["outcome"][j])]
            ended = torch.as_tensor(dones).bool()
            alive &= ~ended
            record(step)  # only envs still in their first episode (the ended ones hold a reset state)
    paths = pd.DataFrame(rows, columns=["goal", "step", "t", "object_x", "object_y", "base_x", "base_y"])
    return paths, outcome


def build_goals(store: Store, sel: Selection, *, n_goals: int = 8, radius: float = 1.5, seed: int | None = None,
                env_kwargs: dict | None = None) -> Report:
    """Robot and object fixed, ``n_goals`` goals on a circle of ``radius`` around the object; the
    object's and the base's paths of one deterministic episode per goal, in a top view."""
    import torch

    from cgx.report import playback

    run = pick_run(store, sel, seed)
    handle = playback.open_run(str(int(run["run_id"])), store.path)
    cfg = handle.config()
    env_seed = int(run["seed"]) + cfg.evaluation.seed_offset
    torch.manual_seed(env_seed)
    env, policy, ckpt = playback.load_env_and_policy(handle, sel.checkpoint, n_goals, env_seed, env_kwargs)
    try:
        angles = np.arange(n_goals) * 2 * np.pi / n_goals
        goals = np.stack([radius * np.cos(angles), radius * np.sin(angles)], axis=1)
        clearance = float(env.obj_radius.max()) + float(env.spec.robot_clearance) + 0.1
        robot_pose = (-clearance, 0.0, 0.0)  # behind the object (-x), facing it (+x)
        paths, outcomes = goal_rollout(env, policy, goals, robot_pose)
        success_radius = float(env.spec.success_radius)
    finally:
        close = getattr(env, "close", None)
        if callable(close):
            close()
    paths["goal_x"] = goals[paths["goal"], 0]
    paths["goal_y"] = goals[paths["goal"], 1]
    paths["outcome"] = [outcomes[g] for g in paths["goal"]]
    paths.insert(0, "run_id", int(run["run_id"]))
    paths.insert(1, "method", run["method"])
    paths.insert(2, "checkpoint", ckpt)
    info = (f"{task_name(run['task'])} · {label(run['method'], run['variant'])} · seed {int(run['seed'])} · "
            f"checkpoint {ckpt} · profile {run['profile']} · mean action")
    fig = figures.goals(paths, goals, robot_pose, success_radius, info)
    wins = sum(o == "success" for o in outcomes)
    return Report("goals", paths, fig, notes=[f"{wins}/{n_goals} goals reached ({', '.join(outcomes)})"])
