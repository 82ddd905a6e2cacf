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

from cgx.contracts import GROUP_NAMES as WEIGHT_GROUPS
from cgx.contracts import OUTCOMES, schedules
from cgx.errors import CgxError
from cgx.report import figures, stats, tables
from cgx.report.names import PROPOSED, label, label_rank, outcome_name, task_name
from cgx.store import Selection, Store
from cgx.store.reader import GROUP, describe, extras_column, group_key, groups_in_order, task_key, tasks_in_order
from cgx.store.thin import EPISODE_GROUP, curve_metric_names, on_curve

# fig5's outcome order (the paper's figure): success, then the failure modes it discusses;
# collision (cgx's addition) only where it occurred.
FIG5_OUTCOMES = ("success", "missed_contact", "tipover", "timeout")
CURVE_METRICS = ("success_rate", "reward/task", "reward/exploration", "reward/regularisation")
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
        if report.figure is not None:  # no dates or versions in the files: the same data, the same bytes
            with figures.style():
                report.figure.savefig(stage("png"), format="png", metadata={"Software": None})
                report.figure.savefig(stage("pdf"), format="pdf",
                                      metadata={"CreationDate": None, "Creator": None, "Producer": None})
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
    """Rows sorted by task, then a selection's labelled variants in its order, then the reports'
    method order; adds the ``label`` column."""
    df = df.copy()
    df["label"] = [label(m, v) for m, v in zip(df["method"], df["variant"])]
    key = [(task_key(t), label_rank(v), group_key(m, v)) for t, m, v in zip(df["task"], df["method"], df["variant"])]
    df["_k"] = key
    return df.sort_values("_k", kind="stable").drop(columns="_k").reset_index(drop=True)


def _extra_outcomes(per_seed: pd.DataFrame) -> list[str]:
    """Outcome columns of :func:`stats.seed_rates` beyond OUTCOMES (a task's own, or a newer cgx's)."""
    return [c for c in per_seed.columns if c not in OUTCOMES and c not in GROUP + ["seed", "episodes", "completion_time"]]


def _rates(store: Store, ep: pd.DataFrame) -> tuple[pd.DataFrame, list[str]]:
    """(per-seed outcome rates, the outcomes the selected runs' tasks declare): a rate column for
    every declared outcome, those that never occurred included."""
    declared = store.declared_outcomes(ep["run_id"].unique())
    per_seed = stats.seed_rates(ep, list(OUTCOMES) + [o for o in declared if o not in OUTCOMES])
    return per_seed, declared


def _shown_outcomes(per_seed: pd.DataFrame, declared: list[str], every: bool = False) -> list[str]:
    """The outcomes a report shows, in its order: cgx's among the declared ones (FIG5_OUTCOMES,
    then collision where it occurred, or always with ``every``), the tasks' own in the order they
    declare them (occurred or not, as cgx's), then any other outcome the episodes hold where it
    occurred (or always with ``every``)."""
    shown = [o for o in FIG5_OUTCOMES if o in declared]
    if "collision" in declared and (every or per_seed["collision"].sum() > 0):
        shown.append("collision")
    shown += [o for o in declared if o not in OUTCOMES]
    return shown + [c for c in _extra_outcomes(per_seed) if c not in shown and (every or per_seed[c].sum() > 0)]


def _subtitles(ep: pd.DataFrame, sel: Selection) -> dict[str, str]:
    return {t: describe(ep[ep["task"] == t], sel.deterministic) for t in ep["task"].unique()}


# ---------------------------------------------------------------------------------------------
# fig5
# ---------------------------------------------------------------------------------------------


def build_fig5(store: Store, sel: Selection, stacked: bool = False) -> Report:
    """fig5 (``stacked``: ``fig5-stacked``, the outcome mix as one bar per method); the CSV is the
    same either way."""
    if not sel.tasks:  # the dishwasher has its own report; fig5 is about moving objects
        tasks = sorted(t for t in store.runs(Selection(**{**sel.__dict__}), need="episodes")["task"].unique()
                       if t != DISHWASHER_TASK)
        if tasks:
            sel = Selection(**{**sel.__dict__, "tasks": tuple(tasks)})
    ep = store.episodes(sel)
    per_seed, declared = _rates(store, ep)
    outcomes = _shown_outcomes(per_seed, declared)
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
    fig = figures.fig5(data, outcomes, _subtitles(ep, sel), stacked=stacked)
    notes = _missing_tasks(sel, list(ep["task"].unique()))
    return Report("fig5-stacked" if stacked else "fig5", data, fig, notes=notes)


# ---------------------------------------------------------------------------------------------
# table
# ---------------------------------------------------------------------------------------------


def build_table(store: Store, sel: Selection) -> Report:
    ep = store.episodes(sel)
    per_seed, declared = _rates(store, ep)
    failures = [o for o in _shown_outcomes(per_seed, declared) if o != "success"]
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
    per_seed, declared = _rates(store, ep)
    outcomes = _shown_outcomes(per_seed, declared, every=True)  # the table's order; every rate, zeros included
    if "success" not in outcomes:  # the column a results README quotes, whatever the task declares
        outcomes.insert(0, "success")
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


def build_curves(store: Store, sel: Selection) -> Report:
    """Success rate and each group's return against samples. The group return is the env's
    episode sum (``log/Episode_Group/<g>``, mean over the episodes that ended in the update) where
    logged, else the mean per-step group reward (``reward/<g>``). At most CURVE_POINTS updates
    per run (:func:`on_curve`: the rows an export for the reports keeps, so a store imported from
    one draws the same curves as the store it came from). Finished runs only, where there are any."""
    m = store.metrics(sel, names=curve_metric_names())
    notes = []
    runs = store.runs(sel, need="metrics")
    unfinished = runs.loc[runs["status"] != "finished", "run_id"]
    if len(unfinished) < len(runs):  # a run still training (or carried) would pull the early updates' mean
        m = m[~m["run_id"].isin(unfinished)]
        if len(unfinished):
            notes.append("unfinished runs are left out of the curves: " + ", ".join(map(str, sorted(unfinished))))
    m = m[on_curve(m)]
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
    notes += _missing_tasks(sel, list(m["task"].unique()))
    if not use_samples:
        notes.append("no 'samples' metric in the store: curves are against the update index")
    return Report("curves", data, fig, notes=notes)


# ---------------------------------------------------------------------------------------------
# schedule
# ---------------------------------------------------------------------------------------------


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
                w = schedules.preset_weights(method, int(u), int(total_updates))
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
JOINT_LIMIT_KEY = "joint_limit_fraction"  # a step's fraction of the 6 arm joints near a limit, episode mean
STEPS_NEAR_LIMIT_KEY = "steps_near_limit"  # the fraction of steps with any arm joint near a limit (the paper's)
DOOR_ANGLE_KEY = "door_angle_max"  # the largest door angle of the episode (deg)


def build_dishwasher(store: Store, sel: Selection) -> Report:
    """Per method: success, the door angle reached, and the paper's arm metric, the fraction of
    steps with an arm joint within 10 % of a position limit (with its change against PPO; the
    paper reports 59 % fewer such steps for MC+WS). Episodes recorded before the step fraction
    existed give the per-step joint fraction instead (``limit_metric`` says which)."""
    if not sel.tasks:
        sel = Selection(**{**sel.__dict__, "tasks": (DISHWASHER_TASK,)})
    ep = store.episodes(sel)
    steps, joints = extras_column(ep, STEPS_NEAR_LIMIT_KEY), extras_column(ep, JOINT_LIMIT_KEY)
    if steps.isna().all() and joints.isna().all():
        raise CgxError(f"{store.path}: the selected episodes have no {STEPS_NEAR_LIMIT_KEY!r} or "
                       f"{JOINT_LIMIT_KEY!r} in extras_json")
    metric = STEPS_NEAR_LIMIT_KEY if steps.notna().all() else JOINT_LIMIT_KEY
    ep = ep.assign(jl=steps if metric == STEPS_NEAR_LIMIT_KEY else joints, door=extras_column(ep, DOOR_ANGLE_KEY),
                   succ=ep["success"].astype(float))
    per_seed = ep.groupby(GROUP + ["seed"]).agg(jl=("jl", "mean"), door=("door", "mean"), succ=("succ", "mean"),
                                                episodes=("jl", "count")).reset_index()
    agg = stats.over_seeds(per_seed.dropna(subset=["jl"]), ["jl", "succ", "door", "episodes"])
    data = _ordered(agg)
    data = data.rename(columns={"jl_mean": "mean", "jl_std": "std", "succ_mean": "success_mean",
                                "succ_std": "success_std", "door_mean": "door_angle_mean", "door_std": "door_angle_std",
                                "episodes_mean": "episodes_per_seed"})
    notes = []
    rel = np.full(len(data), np.nan)
    for task in data["task"].unique():
        base = data[(data["task"] == task) & (data["method"] == "ppo") & (data["variant"] == "")]
        base = base if not base.empty else data[(data["task"] == task) & (data["method"] == "ppo")].head(1)
        idx = data["task"] == task
        if base.empty or not base["mean"].iloc[0] > 0:
            notes.append(f"{task}: no PPO runs with a non-zero fraction, so no relative change")
            continue
        rel[idx.to_numpy()] = data.loc[idx, "mean"].to_numpy() / base["mean"].iloc[0] - 1.0
    data["rel_change_vs_ppo"] = rel
    data["limit_metric"] = metric
    data["profile"] = ep["profile"].iloc[0]
    # Each seed's value beside the mean, for the figure's dots: with three seeds a mean ± std hides a
    # method whose seeds split (one seed off the limit, two on it).
    by_group = {key: g.sort_values("seed") for key, g in per_seed.dropna(subset=["jl"]).groupby(GROUP)}
    for col, src in (("seeds", "seed"), ("success_seeds", "succ"), ("door_angle_seeds", "door"), ("seed_values", "jl")):
        data[col] = [" ".join(f"{v:.6g}" for v in by_group[tuple(r[k] for k in GROUP)][src])
                     for _, r in data.iterrows()]
    data = data[["task", "method", "variant", "label", "success_mean", "success_std", "door_angle_mean",
                 "door_angle_std", "mean", "std", "rel_change_vs_ppo", "limit_metric", "n_seeds",
                 "episodes_per_seed", "profile", "seeds", "success_seeds", "door_angle_seeds", "seed_values"]]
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
