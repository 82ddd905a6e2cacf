"""The figures, drawn from the aggregated data frames the reports compute (no store access here).

Every function takes exactly the frame that is also written as the report's CSV, so the CSV holds
the plotted numbers and nothing else. Figures are built on ``matplotlib.figure.Figure`` with the
Agg canvas: no pyplot state, no display needed.
"""

from __future__ import annotations

import functools
from contextlib import contextmanager
from typing import Iterator, Sequence

import matplotlib
import numpy as np
import pandas as pd
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure
from matplotlib.lines import Line2D
from matplotlib.patches import Circle, FancyArrow, Rectangle
from matplotlib.ticker import PercentFormatter

from cgx.report.names import METHOD_COLOURS, OUTCOME_COLOURS, method_colour, outcome_name, outcome_styles, task_name

# A compact, print-oriented style: 8-9 pt text at the final size, light grid, no top/right spines.
STYLE = {
    "font.size": 8,
    "axes.titlesize": 9,
    "axes.labelsize": 8,
    "xtick.labelsize": 7,
    "ytick.labelsize": 7,
    "legend.fontsize": 7,
    "axes.spines.top": False,
    "axes.spines.right": False,
    "axes.grid": True,
    "axes.grid.axis": "y",
    "grid.color": "#DDDDDD",
    "grid.linewidth": 0.6,
    "axes.axisbelow": True,
    "pdf.fonttype": 42,  # TrueType in PDFs: editable text, accepted by publishers
    "savefig.dpi": 200,
    "savefig.bbox": "tight",
    "savefig.pad_inches": 0.03,
}


@contextmanager
def style() -> Iterator[None]:
    with matplotlib.rc_context(STYLE):
        yield


def styled(fn):
    """Build the figure under :data:`STYLE` (rc settings are read when artists are created)."""
    @functools.wraps(fn)
    def wrapper(*args, **kwargs):
        with style():
            return fn(*args, **kwargs)

    return wrapper


def _heading(ax, title: str, subtitle: str) -> None:
    """Bold panel title with a small grey line under it (profile, seeds, episodes)."""
    ax.set_title(title, loc="left", fontweight="bold", pad=11 if subtitle else 4)
    if subtitle:
        ax.annotate(subtitle, (0, 1), xycoords="axes fraction", xytext=(0, 3), textcoords="offset points",
                    fontsize=6, color="#555555", va="bottom", ha="left")


def new_figure(width: float, height: float):
    fig = Figure(figsize=(width, height))
    FigureCanvasAgg(fig)
    return fig


def _percent_axis(ax, axis: str = "y") -> None:
    (ax.yaxis if axis == "y" else ax.xaxis).set_major_formatter(PercentFormatter(xmax=1.0, decimals=0))


def _std(v: float) -> float:
    """A bar's error: the seed std, or NaN (no error bar drawn, not a zero-length one) where it is
    undefined: one seed."""
    return float(v) if np.isfinite(v) else float("nan")


# ---------------------------------------------------------------------------------------------
# fig5: outcome rates per method, one panel per task
# ---------------------------------------------------------------------------------------------


@styled
def fig5(rates: pd.DataFrame, outcomes: Sequence[str], subtitles: dict[str, str], stacked: bool = False):
    """Grouped bars: for each method the mean rate of each outcome over seeds, with the seed std.
    ``stacked``: one bar per method, its outcomes' means stacked to 100 % (no error bars): the
    outcome mix at a glance.

    ``rates``: long frame with task, label, outcome, mean, std (one row per bar), rows already in
    display order. ``subtitles``: task -> "profile … · N seeds · M episodes/seed". A task's own
    outcomes are hatched in the hues cgx's leave free (:func:`cgx.report.names.outcome_styles`).
    """
    styles = outcome_styles(outcomes)
    tasks = list(dict.fromkeys(rates["task"]))
    n_labels = [rates[rates["task"] == t]["label"].nunique() for t in tasks]
    per_group = 0.45 if stacked else 0.09 * len(outcomes) + 0.1
    # <= a two-column page, unless ablation blocks make more groups than fit there readably
    widest = 7.2 if sum(n_labels) <= 10 else 12.0
    # rotated when the labels would meet: many groups, or long labels ("PPO [exploration-led-capped]")
    longest = int(rates["label"].str.len().max())
    rotate = max(n_labels) > 3 or longest > 14
    # never narrower than the legend row, nor than the first rotated label reaching left of its tick
    # (at 3.4 in, one panel of four long labels put the y label under the tick labels)
    # (inches: about 0.06 a legend character plus its patch and gap; a tick label at 30 degrees
    # reaches 0.055 * cos(30) a character left of its tick)
    legend_w = sum(0.06 * len(outcome_name(o)) + 0.4 for o in outcomes)
    label_w = 0.055 * np.cos(np.radians(30)) * longest + 0.6 if rotate else 0.0
    width = min(widest, max(3.4, legend_w, label_w + sum(per_group * n + 0.35 for n in n_labels)))
    fig = new_figure(width, 2.5 if rotate else 2.2)
    axes = fig.subplots(1, len(tasks), sharey=True, squeeze=False, gridspec_kw={"width_ratios": n_labels})[0]
    bar_w = 0.84 / len(outcomes)
    for i, (ax, task) in enumerate(zip(axes, tasks)):
        d = rates[rates["task"] == task]
        labels = list(dict.fromkeys(d["label"]))
        x = np.arange(len(labels))
        bottom = np.zeros(len(labels))
        for j, outcome in enumerate(outcomes):
            row = d[d["outcome"] == outcome].set_index("label").reindex(labels)
            if stacked:
                v = row["mean"].fillna(0.0).to_numpy()
                ax.bar(x, v, 0.7, bottom=bottom, label=outcome_name(outcome), linewidth=0, **styles[outcome])
                bottom += v
                continue
            off = (j - (len(outcomes) - 1) / 2) * bar_w
            ax.bar(x + off, row["mean"], bar_w * 0.9, **styles[outcome],
                   label=outcome_name(outcome), yerr=[_std(s) for s in row["std"]],
                   error_kw={"elinewidth": 0.6, "capsize": 1.2, "capthick": 0.6, "ecolor": "#333333"})
        ax.set_xticks(x, labels, rotation=30 if rotate else 0, ha="right" if rotate else "center",
                      rotation_mode="anchor")
        ax.tick_params(axis="x", length=0)
        ax.set_ylim(0, 1.04)
        ax.set_yticks(np.linspace(0, 1, 6))
        ax.set_xlim(-0.5, len(labels) - 0.5)
        _percent_axis(ax)
        letter = f"({chr(ord('a') + i)}) " if len(tasks) > 1 else ""
        _heading(ax, f"{letter}{task_name(task)}", subtitles.get(task, ""))
        if i == 0:
            ax.set_ylabel("episodes (mean over seeds)" if stacked else "episodes (mean ± std over seeds)")
    handles, names = axes[0].get_legend_handles_labels()
    fig.legend(handles, names, loc="lower center", ncol=len(outcomes), frameon=False,
               bbox_to_anchor=(0.5, 0.99), handlelength=1.2, columnspacing=1.2)
    fig.tight_layout(w_pad=0.8)
    return fig


# ---------------------------------------------------------------------------------------------
# Training curves
# ---------------------------------------------------------------------------------------------

CURVE_TITLES = {
    "success_rate": "success rate (training)",
    "log/Episode_Group/task": "task return",
    "log/Episode_Group/exploration": "exploration return",
    "log/Episode_Group/regularisation": "regularisation return",
    "reward/task": "task reward per step",
    "reward/exploration": "exploration reward per step",
    "reward/regularisation": "regularisation reward per step",
}


VARIANT_STYLES = ((0, (4, 1.5)), (0, (1, 1)), (0, (4, 1.5, 1, 1.5)), (0, (7, 2)), (0, (2, 2)))


@styled
def curves(data: pd.DataFrame, metrics: Sequence[str], x_label: str, subtitles: dict[str, str]):
    """Rows: tasks; columns: metrics; one line per method (mean over seeds) with a ±std band."""
    tasks = list(dict.fromkeys(data["task"]))
    fig = new_figure(1.9 * len(metrics) + 0.4, 1.75 * len(tasks) + 0.6)
    axes = fig.subplots(len(tasks), len(metrics), squeeze=False)
    labels = list(dict.fromkeys(data["label"]))
    # colour: the method (one colour per method whatever the variant); line style: the variant, so
    # an ablation over several methods reads as one dash pattern in the methods' colours. One
    # method's variants alone (a sweep: 5, 25, 100 candidates) would be one colour: a colour each.
    colours, styles = {}, {}
    groups = list(dict.fromkeys(zip(data["label"], data["method"], data["variant"])))
    variants = list(dict.fromkeys(v for _, _, v in groups if v))
    sweep = len(groups) > 1 and len({m for _, m, _ in groups}) == 1
    for k, (lab, m, v) in enumerate(groups):
        colours[lab] = method_colour("", "", k) if sweep else method_colour(m, "", k)
        styles[lab] = "-" if not v else VARIANT_STYLES[variants.index(v) % len(VARIANT_STYLES)]
    for r, task in enumerate(tasks):
        for c, metric in enumerate(metrics):
            ax = axes[r][c]
            ax.grid(True, axis="both")
            d = data[(data["task"] == task) & (data["metric"] == metric)]
            for lab in labels:
                s = d[d["label"] == lab].sort_values("x")
                if s.empty:
                    continue
                sd = s["std"].fillna(0.0).to_numpy()
                ax.plot(s["x"], s["mean"], color=colours[lab], ls=styles[lab], lw=1.1, label=lab)
                ax.fill_between(s["x"], s["mean"] - sd, s["mean"] + sd, color=colours[lab], alpha=0.18, lw=0)
            if metric == "success_rate":
                ax.set_ylim(-0.02, 1.02)
                _percent_axis(ax)
            ax.ticklabel_format(axis="x", style="sci", scilimits=(-3, 4), useMathText=True)
            if r == 0:
                ax.set_title(CURVE_TITLES.get(metric, metric))
            if r == len(tasks) - 1:
                ax.set_xlabel(x_label)
            if c == 0:
                ax.set_ylabel(task_name(task), fontweight="bold")
    handles, names = [], []
    for ax in axes.ravel():
        for h, n in zip(*ax.get_legend_handles_labels()):
            if n not in names:
                handles.append(h)
                names.append(n)
    fig.legend(handles, names, loc="lower center", ncol=min(len(names), 6), frameon=False, bbox_to_anchor=(0.5, 1.0))
    fig.tight_layout(rect=(0, 0, 1, 0.97))
    subs = list(dict.fromkeys(subtitles.get(t, "") for t in tasks))
    text = subs[0] if len(subs) == 1 else " | ".join(f"{task_name(t)}: {subtitles.get(t, '')}" for t in tasks)
    fig.text(0.01, 0.995, text, fontsize=6, color="#555555", va="top", ha="left")
    return fig


# ---------------------------------------------------------------------------------------------
# Weight schedules
# ---------------------------------------------------------------------------------------------

GROUP_COLOURS = {"task": "#009E73", "exploration": "#E69F00", "regularisation": "#0072B2"}


@styled
def schedule(data: pd.DataFrame, subtitle: str):
    """One panel per method: the three group weights against the update."""
    labels = list(dict.fromkeys(data["label"]))
    cols = min(len(labels), 5)
    rows = int(np.ceil(len(labels) / cols))
    fig = new_figure(1.55 * cols + 0.4, 1.6 * rows + 0.5)
    axes = fig.subplots(rows, cols, sharex=True, sharey=True, squeeze=False).ravel()
    for ax, lab in zip(axes, labels):
        ax.grid(True, axis="both")
        d = data[data["label"] == lab]
        for group in dict.fromkeys(d["group"]):
            s = d[d["group"] == group].sort_values("update")
            # straight lines between the rows: the weights are piecewise linear and the CSV keeps the knots
            ax.plot(s["update"], s["weight"], color=GROUP_COLOURS.get(group, "#555555"), lw=1.2, label=group)
        ax.set_title(lab)
        ax.set_ylim(-0.02, 1.0)
    for ax in axes[len(labels):]:
        ax.set_visible(False)
    for ax in axes[(rows - 1) * cols:]:
        ax.set_xlabel("update")
    for r in range(rows):
        axes[r * cols].set_ylabel("group weight")
    fig.suptitle(subtitle, fontsize=6, color="#555555", x=0.01, ha="left", y=0.995)
    handles, names = axes[0].get_legend_handles_labels()
    fig.legend(handles, names, loc="lower center", ncol=3, frameon=False, bbox_to_anchor=(0.5, 1.02))
    fig.tight_layout()
    return fig


# ---------------------------------------------------------------------------------------------
# course: one run's evaluation, hook distance, advantage spreads and weights against updates
# ---------------------------------------------------------------------------------------------


def bar_widths(x: np.ndarray, single: float) -> np.ndarray:
    """Each bar 0.6 of the gap to its nearest neighbour: checkpoints a few updates apart (where a
    run stopped and resumed) stay apart without thinning every other bar to their width."""
    if len(x) < 2:
        return np.full(len(x), 0.6 * single)
    gaps = np.diff(x)
    nearest = np.minimum(np.r_[gaps[0], gaps], np.r_[gaps, gaps[-1]])
    return 0.6 * nearest.astype(float)


@styled
def course(data: pd.DataFrame, title: str, subtitle: str, window: tuple[int, int] | None, total_updates: int):
    """Four panels over the update axis, the schedule's window shaded on each: the evaluated
    checkpoints' outcome mix (stacked), the hook-to-target distance, each head's advantage spread
    (log scale) and the group weights."""
    fig = new_figure(5.6, 6.4)
    axes = fig.subplots(4, 1, sharex=True, height_ratios=[1.3, 0.9, 0.9, 0.8])
    series = data["series"]
    ev = data[series.str.startswith("eval/")]
    ax = axes[0]
    if not ev.empty:
        wide = ev.pivot(index="update", columns="series", values="value").fillna(0.0).sort_index()
        names = [o for o in OUTCOME_COLOURS if f"eval/{o}" in wide.columns]
        names += [c[5:] for c in wide.columns if c[5:] not in names]
        styles = outcome_styles(names)
        x = wide.index.to_numpy()
        bottom = np.zeros(len(x))
        width = bar_widths(x, max(total_updates, 1) / 15)
        for o in names:
            v = wide[f"eval/{o}"].to_numpy()
            ax.bar(x, v, width, bottom=bottom, label=outcome_name(o), linewidth=0, **styles[o])
            bottom += v
        ax.legend(loc="upper left", bbox_to_anchor=(1.0, 1.0), frameon=False)
    else:
        ax.text(0.5, 0.5, "no evaluated checkpoints", transform=ax.transAxes, ha="center", color="#777777")
    ax.set_ylim(0, 1)
    _percent_axis(ax)
    ax.set_ylabel("evaluation\noutcomes")
    _heading(ax, title, subtitle)

    def lines(ax, prefix, ylabel, colours=None, log=False):
        d = data[series.str.startswith(prefix)]
        for name in dict.fromkeys(d["series"]):
            s = d[d["series"] == name].sort_values("update")
            key = name[len(prefix):] if prefix.endswith("/") else name
            ax.plot(s["update"], s["value"], lw=1.0, color=(colours or {}).get(key, "#333333"),
                    label=key if prefix.endswith("/") else None)
        if log and not d.empty and (d["value"] > 0).all():
            ax.set_yscale("log")
        ax.set_ylabel(ylabel)
        if prefix.endswith("/") and not d.empty:
            ax.legend(loc="upper left", bbox_to_anchor=(1.0, 1.0), frameon=False)

    lines(axes[1], "ee_target_distance", "hook to target\n(m)")
    axes[1].set_ylim(bottom=0)
    lines(axes[2], "adv_std/", "advantage\nspread", GROUP_COLOURS, log=True)
    lines(axes[3], "weight/", "group weight", GROUP_COLOURS)
    for name in dict.fromkeys(data.loc[series.str.startswith("planned/"), "series"]):  # the plan, dashed
        s = data[data["series"] == name]
        axes[3].plot(s["update"], s["value"], lw=0.8, ls="--", color=GROUP_COLOURS.get(name[8:], "#555555"))
    axes[3].set_ylim(-0.02, 1.0)
    axes[3].set_xlabel("update")
    right = max(total_updates, int(data["update"].max()) if len(data) else 1)
    if not ev.empty:  # the last checkpoint's bar whole, not cut at the axis
        right = max(right, float(x[-1] + width[-1] / 2))
    axes[3].set_xlim(0, right)
    for ax in axes:
        ax.grid(True, axis="both")
        if window is not None:
            ax.axvspan(window[0], window[1], color="#EEEEEE", zorder=0, lw=0)
    fig.tight_layout()
    return fig


# ---------------------------------------------------------------------------------------------
# Dishwasher: time near the joint limits
# ---------------------------------------------------------------------------------------------


@styled
def dishwasher(data: pd.DataFrame, subtitle: str):
    """Three panels of bars per method, ± seed std, each seed a dot: success, the door angle reached
    (the episode's largest, deg) and the fraction of steps with an arm joint within 10 % of its
    limit, annotated with its change against PPO."""
    n = len(data)
    fig = new_figure(max(6.6, 3 * (0.45 * n + 0.9)), 2.5)
    axes = fig.subplots(1, 3)
    x = np.arange(n)
    colours = [method_colour(m, v, k) for k, (m, v) in enumerate(zip(data["method"], data["variant"]))]
    joints = (data["limit_metric"] == "joint_limit_fraction").any()
    panels = [("success_mean", "success_std", "success_seeds", "success", True),
              ("door_angle_mean", "door_angle_std", "door_angle_seeds", "door angle reached (deg)", False),
              ("mean", "std", "seed_values",
               "joints near a limit\n(of 6, a step)" if joints else "steps with a joint\nwithin 10 % of its limit", True)]
    for ax, (col, err, seeds_col, ylabel, pct) in zip(axes, panels):
        vals = data[col].to_numpy(dtype=float)
        ax.bar(x, np.nan_to_num(vals), 0.65, color=colours, yerr=[_std(s) for s in data[err]],
               error_kw={"elinewidth": 0.7, "capsize": 2, "ecolor": "#333333"})
        for xi, text in zip(x, data[seeds_col] if seeds_col in data else []):
            seed_vals = np.array([float(v) for v in str(text).split()], dtype=float)
            if len(seed_vals) > 1:  # one seed is the bar itself
                offsets = np.linspace(-0.15, 0.15, len(seed_vals))
                ax.plot(xi + offsets, seed_vals, "o", ms=3, mfc="white", mec="#222222", mew=0.7, zorder=3)
        top = float(np.nanmax(vals + data[err].fillna(0).to_numpy())) if np.isfinite(vals).any() else 1.0
        ax.set_xticks(x, data["label"], rotation=25 if n > 3 else 0, ha="right" if n > 3 else "center")
        if pct:
            ax.set_ylim(0, min(1.0, top * 1.2) if top > 0 else 1)
            _percent_axis(ax)
        else:
            ax.set_ylim(0, 95)  # room above the door's 90 deg stop for a seed's dot
            ax.axhline(90, color="#999999", lw=0.6, ls=":")
        ax.set_ylabel(ylabel)
    last = axes[2]
    top = last.get_ylim()[1]
    for xi, (m, s, rel, meth, var) in enumerate(zip(data["mean"], data["std"].fillna(0), data["rel_change_vs_ppo"],
                                                    data["method"], data["variant"])):
        if np.isfinite(rel) and meth != "ppo":
            last.text(xi, m + s + 0.02 * top, f"{rel:+.0%}", ha="center", va="bottom", fontsize=7)
    # The heading belongs to the figure, not to the first panel: tight_layout makes room for a
    # panel's texts inside that panel's column, and the subtitle's width squeezed all three.
    fig.suptitle("Dishwasher opening", x=0.01, y=0.995, ha="left", va="top", fontweight="bold")
    fig.text(0.01, 0.905, subtitle + " · right: change vs PPO", fontsize=6, color="#555555", ha="left", va="top")
    fig.tight_layout(rect=(0, 0, 1, 0.86))
    return fig


# ---------------------------------------------------------------------------------------------
# Statistics: IQM and probability of improvement with CIs
# ---------------------------------------------------------------------------------------------


def _n_label(ax, y: float, text: str) -> None:
    """The number of runs behind an interval, just right of the panel."""
    ax.annotate(text, (1.0, y), xycoords=("axes fraction", "data"), xytext=(3, 0), textcoords="offset points",
                fontsize=6, color="#555555", va="center", ha="left", annotation_clip=False)


@styled
def stats(iqm_rows: pd.DataFrame, poi_rows: pd.DataFrame, subtitle: str):
    """Top: IQM of success with 95 % CIs per method. Below: P(MC+WS > baseline) with 95 % CIs.

    The panels are stacked, not side by side: the comparison labels ("MC+WS [v] > PPO [v]") are long
    and ran into the left panel."""
    panels = 2 if len(poi_rows) else 1
    rows = [max(len(iqm_rows), 1)] + ([len(poi_rows)] if panels == 2 else [])
    # wide enough for the longest label: else tight_layout gives up and the lower panel covers
    # the upper one's x label
    longest = max([len(str(x)) for x in iqm_rows["label"]] + [len(f"{a} > {b}") for a, b in zip(poi_rows.get("label", []), poi_rows.get("other", []))] + [0])
    fig = new_figure(max(4.2, 2.6 + 0.05 * longest), 0.26 * sum(rows) + 0.9 * panels)
    axes = fig.subplots(panels, 1, squeeze=False, gridspec_kw={"height_ratios": rows})[:, 0]
    ax = axes[0]
    y = np.arange(len(iqm_rows))[::-1]
    colours = [method_colour(m, v, k) for k, (m, v) in enumerate(zip(iqm_rows["method"], iqm_rows["variant"]))]
    for yi, (_, r), c in zip(y, iqm_rows.iterrows(), colours):
        if int(r["n_runs"]) > 1:  # one run has no spread to bootstrap: its point alone
            ax.plot([r["ci_low"], r["ci_high"]], [yi, yi], color=c, lw=5, alpha=0.45, solid_capstyle="butt")
        ax.plot([r["estimate"]], [yi], "|", color=c, ms=10, mew=2)
        _n_label(ax, yi, f"n={int(r['n_runs'])}")
    ax.set_yticks(y, iqm_rows["label"])
    ax.set_xlim(-0.02, 1.02)
    _percent_axis(ax, "x")
    ax.grid(True, axis="x")
    ax.grid(False, axis="y")
    ax.set_xlabel("IQM of success rate (95 % CI)")
    ax.set_title(subtitle, fontsize=6, color="#555555", loc="left")
    if panels == 2:
        ax = axes[1]
        y = np.arange(len(poi_rows))[::-1]
        n_of = dict(zip(iqm_rows["label"], iqm_rows["n_runs"]))
        c = METHOD_COLOURS["mc+ws"]
        for yi, (_, r) in zip(y, poi_rows.iterrows()):
            n_a, n_b = int(n_of.get(r["label"], 0)), int(r["n_runs"])
            if min(n_a, n_b) > 1:
                ax.plot([r["ci_low"], r["ci_high"]], [yi, yi], color=c, lw=5, alpha=0.45, solid_capstyle="butt")
            ax.plot([r["estimate"]], [yi], "|", color=c, ms=10, mew=2)
            _n_label(ax, yi, f"n={n_a} vs {n_b}")
        ax.axvline(0.5, color="#888888", lw=0.8, ls="--")
        ax.set_yticks(y, [f"{a} > {b}" for a, b in zip(poi_rows["label"], poi_rows["other"])])
        ax.set_xlim(-0.02, 1.02)
        ax.grid(True, axis="x")
        ax.grid(False, axis="y")
        ax.set_xlabel("probability of improvement (95 % CI)")
    fig.tight_layout(h_pad=1.2)
    return fig


# ---------------------------------------------------------------------------------------------
# Tables rendered as figures (the table report also writes CSV, Markdown and LaTeX)
# ---------------------------------------------------------------------------------------------


@styled
def table(header: list[str], rows: list[list[str]], title: str, group_col: int | None = 0):
    """A booktabs-looking table (rules above and below the header and at the end only)."""
    shown = [list(r) for r in rows]
    if group_col is not None:
        for i in range(len(shown) - 1, 0, -1):
            if rows[i][group_col] == rows[i - 1][group_col]:
                shown[i][group_col] = ""
    fig = new_figure(min(0.6 + 0.85 * len(header), 9.0), 0.2 * (len(rows) + 1) + 0.4)
    ax = fig.subplots()
    ax.axis("off")
    t = ax.table(cellText=shown, colLabels=header, loc="center", cellLoc="right", colLoc="right")
    t.auto_set_font_size(False)
    t.set_fontsize(7)
    t.auto_set_column_width(list(range(len(header))))
    for (r, c), cell in t.get_celld().items():
        cell.set_height(1.0 / (len(rows) + 2))
        if c < 2:
            cell.get_text().set_horizontalalignment("left")
            cell.PAD = 0.05
        if r == 0:
            cell.set_text_props(fontweight="bold")
            cell.visible_edges = "TB"
        elif r == len(rows):
            cell.visible_edges = "B"
        elif group_col is not None and r < len(rows) and rows[r][group_col] != rows[r - 1][group_col]:
            cell.visible_edges = "B"
        else:
            cell.visible_edges = ""
        cell.set_linewidth(0.6)
    ax.set_title(title, fontsize=6, color="#555555", loc="left")
    fig.tight_layout()
    return fig




# ---------------------------------------------------------------------------------------------
# Goals: the qualitative top view
# ---------------------------------------------------------------------------------------------


@styled
def goals(paths: pd.DataFrame, goal_xy: np.ndarray, robot_pose: Sequence[float], success_radius: float, info: str):
    """Top view: goal discs on a circle (one colour each), the object's path (solid) and the base's
    path (dashed) towards each goal, the fixed start poses; a cross marks a goal not reached."""
    fig = new_figure(3.6, 3.9)
    ax = fig.subplots()
    ax.grid(True, axis="both")
    n = len(goal_xy)
    cmap = matplotlib.colormaps["tab10" if n <= 10 else "hsv"]
    for g in range(n):
        c = cmap(g) if n <= 10 else cmap(g / n)
        d = paths[paths["goal"] == g].sort_values("step")
        ax.add_patch(Circle(goal_xy[g], success_radius, color=c, alpha=0.35, lw=0))
        ax.plot(d["object_x"], d["object_y"], color=c, lw=1.4)
        ax.plot(d["base_x"], d["base_y"], color=c, lw=0.9, ls=(0, (3, 2)), alpha=0.9)
        if len(d) and d["outcome"].iloc[0] != "success":
            ax.plot(d["object_x"].iloc[-1], d["object_y"].iloc[-1], "x", color=c, ms=5, mew=1.2)
    ax.add_patch(Rectangle((-0.15, -0.15), 0.3, 0.3, color="#555555", alpha=0.8, lw=0, zorder=3))
    x, y, yaw = robot_pose
    ax.add_patch(FancyArrow(x, y, 0.3 * np.cos(yaw), 0.3 * np.sin(yaw), width=0.06, color="#222222", zorder=3))
    lim = float(np.abs(goal_xy).max() + 0.5)
    lim = max(lim, float(np.abs(paths[["object_x", "object_y", "base_x", "base_y"]].to_numpy()).max()) + 0.2)
    ax.set_xlim(-lim, lim)
    ax.set_ylim(-lim, lim)
    ax.set_aspect("equal")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.set_title(info, fontsize=6, color="#555555", loc="left")
    handles = [Line2D([], [], color="#333333", lw=1.4, label="object path"),
               Line2D([], [], color="#333333", lw=0.9, ls=(0, (3, 2)), label="base path"),
               Line2D([], [], color="#333333", marker="x", ls="", label="goal not reached")]
    ax.legend(handles=handles, loc="lower center", bbox_to_anchor=(0.5, 1.06), ncol=3, frameon=False)
    fig.tight_layout()
    return fig
