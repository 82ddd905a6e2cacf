"""``cgx run``, ``cgx eval``, ``cgx status`` (``cgx ls``), ``cgx db export`` and ``cgx db import``.

Thin: parse, validate everything (nothing is written before the whole selection is valid), call
the one function that does the work, print with rich.

The modules that do the work are imported inside the commands: this module is loaded on every
``cgx`` start (``cgx --help`` stays under 1 s), and torch (training, evaluation, carried
checkpoints: 2-4 s here) and pandas (the store: about 0.5-1 s) would cost every command that.
"""

from __future__ import annotations

import dataclasses
import json
import math
import shutil
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import List, Optional

import typer
from rich import box
from rich.markup import escape
from rich.progress import track
from rich.table import Table

from cgx.config import Config, from_raw
from cgx.console import console, fail, print_json, raw_config, user_errors
from cgx.errors import CgxError

db_app = typer.Typer(help="The results store (results.sqlite).", no_args_is_help=True)


@dataclass(frozen=True)
class BaseConfig:
    """experiments.yaml with the global --set overrides: the raw tree (the sweep applies each
    variant's overrides to it), the file's name, and the tree parsed and checked once."""

    raw: dict
    source: str
    cfg: Config

    def paths(self, runs_dir: Optional[Path], db: Optional[Path]) -> tuple[Path, Path]:
        """(runs root, store): the options where given, else the config's paths."""
        return Path(runs_dir or self.cfg.paths.runs), Path(db or self.cfg.paths.db)


def _base(ctx: typer.Context) -> BaseConfig:
    """The base config; a bad file or --set fails here, before anything else."""
    raw, source = raw_config(ctx)
    return BaseConfig(raw, source, from_raw(raw, source))


def _existing_store(ctx: typer.Context, db: Optional[Path]):
    from cgx.store import Store

    if db is None:
        _, db = _base(ctx).paths(None, None)
    if not Path(db).exists():
        raise CgxError(f"no results store at {db} (train with `cgx run`, or give --db FILE)")
    return Store(db)


def _clear_run_dir(run_dir: Path) -> None:
    """--force: remove what a previous run of this folder left (checkpoints, logs, identity)."""
    for name in ("checkpoints", "tb"):
        shutil.rmtree(run_dir / name, ignore_errors=True)
    for name in ("run.json", "config.yaml", "train.log"):
        (run_dir / name).unlink(missing_ok=True)


@user_errors
def _ensure_assets(specs) -> None:
    """Build the asset sets the planned runs need and lack, once, before any worker starts.

    A fresh checkout then runs `cgx run` directly; building here (not in each worker) keeps
    parallel runs from racing to build the same set. Up-to-date sets cost a manifest read.
    """
    from cgx.assets.library import SET_NAMES, build_sets

    seen = set()
    for s in specs:
        cfg = s.config()
        task = cfg.tasks.get(s.task)
        generated = [x for x in (task.sets if task is not None else []) if x in SET_NAMES]
        if not generated:
            continue  # e.g. toy_push, or imported sets only (`cgx assets import`: they are on disk)
        key = (json.dumps(dataclasses.asdict(cfg.assets), sort_keys=True, default=str), tuple(generated))
        if key in seen:
            continue
        seen.add(key)
        status = build_sets(cfg.assets, Path(cfg.assets.out), only=generated, progress=True)
        built = [name for name, st in status.items() if st != "up to date"]
        if built:
            console.print(f"assets: built {', '.join(built)} into {cfg.assets.out}", highlight=False, soft_wrap=True)


@dataclass(frozen=True)
class RunSelection:
    """Which runs a `cgx run` makes: tasks x (methods or ablations) x variants (``grid``) x seeds."""

    tasks: list[str]
    methods: list[str]
    ablations: list[str]
    seeds: Optional[int] = None  # 0..N-1
    seed_list: Optional[str] = None  # "0,1,2"
    profile: Optional[str] = None
    grid: list[str] = field(default_factory=list)  # --set KEY=a,b,c
    backend: Optional[str] = None  # --backend: the profile's backend unless given


@dataclass(frozen=True)
class RunOptions:
    """How a `cgx run` runs them, where it writes, and what it prints."""

    jobs: Optional[int] = None
    executor: str = "local"
    runs_dir: Optional[Path] = None
    db: Optional[Path] = None
    force: bool = False
    no_eval: bool = False
    dry_run: bool = False
    slurm_partition: Optional[str] = None
    slurm_time_min: int = 24 * 60
    slurm_cpus: int = 2
    as_json: bool = False
    time_limit: Optional[str] = None


def _backend_grid(cfg, sel: RunSelection) -> list[str]:
    """``--backend B`` as the variant ``profiles.<profile>.backend=B`` (nothing when B is the
    profile's own backend): another simulator gives other runs, in folders of their own."""
    if sel.backend is None:
        return []
    from cgx.sim.physics import BACKENDS  # only when asked: it imports MuJoCo, which a plain run's start need not wait for

    if sel.backend not in BACKENDS:
        raise CgxError(f"--backend {sel.backend!r}: must be one of {', '.join(BACKENDS)}")
    profile = sel.profile or cfg.profile
    if profile not in cfg.profiles or cfg.profiles[profile].backend == sel.backend:
        return []
    return [f"profiles.{profile}.backend={sel.backend}"]


def _check_devices(specs, executor: str) -> None:
    """A profile on a CUDA device (``paper``) needs one here, before any run is registered; a
    scheduler's executors run elsewhere and are not checked."""
    if executor != "local":
        return
    need = {(s.profile, s.config().profiles[s.profile].device) for s in specs}
    cuda = sorted((p, d) for p, d in need if d.startswith("cuda"))
    if cuda:
        import torch

        if not torch.cuda.is_available():
            p, d = cuda[0]
            raise CgxError(f"profile {p}: device {d!r} (profiles.{p}.device), and this machine has no CUDA device: "
                           f"run it on a GPU, or --set profiles.{p}.device=cpu with --backend rollout")


@user_errors
def _run(ctx, sel: RunSelection, opts: RunOptions):
    from cgx.experiments.executors import EXECUTORS, execute
    from cgx.experiments.identity import git_info
    from cgx.experiments.sweep import parse_duration, parse_seeds, plan_runs

    deadline = time.time() + parse_duration(opts.time_limit) if opts.time_limit is not None else None

    if opts.executor not in EXECUTORS:
        raise CgxError(f"--executor {opts.executor!r}: must be one of {', '.join(EXECUTORS)}")
    if opts.jobs is not None and opts.jobs < 1:
        raise CgxError(f"--jobs {opts.jobs}: must be at least 1")
    if opts.executor == "slurm" and shutil.which("sbatch") is None:
        raise CgxError("--executor slurm: sbatch is not on PATH (run on a Slurm login node; "
                       "--executor submitit-local runs the same path on this machine)")
    base = _base(ctx)
    runs_root, db_path = base.paths(opts.runs_dir, opts.db)
    seed_values = parse_seeds(sel.seeds, sel.seed_list, base.cfg.seeds)
    specs = plan_runs(base.raw, base.source, tasks=sel.tasks, methods=sel.methods, ablations=sel.ablations,
                      seeds=seed_values, profile=sel.profile, grid=sel.grid + _backend_grid(base.cfg, sel),
                      runs_root=runs_root, base=base.cfg)
    # A folder may hold only one config: check them all before anything is written.
    for s in specs:
        meta = Path(s.run_dir) / "run.json"
        if meta.exists() and not opts.force:
            old = json.loads(meta.read_text()).get("config_hash")
            if old != s.config_hash:
                raise CgxError(f"{s.run_dir} holds a run with another config (hash {old}, this one "
                               f"{s.config_hash}); use another --runs-dir, or --force to replace it")
    if opts.dry_run:
        rows = [{"key": s.key, "config_hash": s.config_hash, "updates": s.total_updates, "run_dir": s.run_dir,
                 "overrides": s.variant_overrides()} for s in specs]
        if opts.as_json:
            print_json(rows)
        else:
            for r in rows:
                console.print(f"{r['key']}  {r['config_hash']}  {r['updates']} updates  {r['run_dir']}", highlight=False, soft_wrap=True)
            console.print(f"{len(rows)} runs (dry run: nothing written)")
        return

    _check_devices(specs, opts.executor)
    _ensure_assets(specs)

    from cgx.experiments.progress import SweepProgress
    from cgx.store import Store
    from cgx.experiments.identity import store_config  # not train: registering needs no torch

    commit, dirty = git_info()
    todo = []
    skipped = []
    with Store(db_path) as store:
        for s in specs:
            run_id, action = store.register_run(
                task=s.task, method=s.method, variant=s.variant, seed=s.seed, profile=s.profile,
                config=store_config(s), config_hash=s.config_hash, total_updates=s.total_updates,
                run_dir=s.run_dir, force=opts.force)
            s.run_id, s.git_commit, s.git_dirty = run_id, commit, dirty
            if action == "skip":
                if opts.no_eval or store.episode_count(run_id):
                    skipped.append(s)
                    continue
                # finished with --no-eval before: training returns at once, then it is evaluated
            if action == "restart":
                _clear_run_dir(Path(s.run_dir))
            todo.append(s)
    for s in skipped:
        console.print(f"{s.key}: finished before (config {s.config_hash}), skipped; --force re-runs it",
                      highlight=False, soft_wrap=True)
    results = []
    jobs = opts.jobs
    if todo and jobs is None:
        from cgx.experiments.executors import auto_jobs

        jobs = auto_jobs(todo) if opts.executor == "local" else len(todo)  # Slurm: every array task at once
        if jobs > 1 and opts.executor == "local" and not opts.as_json:
            console.print(f"{len(todo)} runs to do: {jobs} at a time (--jobs {jobs}; the cores at the profile's "
                          f"thread counts each)", highlight=False, soft_wrap=True)
    if todo:
        info = [{"run_id": s.run_id, "key": s.key, "total_updates": s.total_updates} for s in todo]
        slurm = {"partition": opts.slurm_partition, "timeout_min": opts.slurm_time_min, "cpus_per_task": opts.slurm_cpus}
        with SweepProgress(db_path, info) as prog:
            results = execute(todo, db_path, executor=opts.executor, jobs=jobs, no_eval=opts.no_eval,
                              folder=runs_root / ".submitit", slurm=slurm, poll=prog.poll, deadline=deadline)
    signalled = any(r.get("stopped_by") == "SIGTERM" for r in results)
    later = [r for r in results if r["status"] in ("stopped", "not started")]  # --time-limit: the next run's
    failed = [r for r in results if r["status"] not in ("finished", "busy", "stopped", "not started")]
    busy = [r for r in results if r["status"] == "busy"]  # being trained by another process right now
    summary = {"db": str(db_path), "runs": len(specs),
               "trained": len(results) - len(failed) - len(busy) - len(later),
               "skipped": len(skipped), "busy": len(busy), "failed": len(failed),
               "stopped": sum(r["status"] == "stopped" for r in later),
               "not_started": sum(r["status"] == "not started" for r in later),
               "results": [{k: v for k, v in r.items() if k != "eval"} | (
                   {"eval_success_rate": r["eval"]["success_rate"]} if "eval" in r else {}) for r in results]}
    if opts.as_json:
        print_json(summary)
    else:
        console.print(f"{summary['trained']} trained, {summary['skipped']} skipped, {summary['failed']} failed "
                      f"-> {db_path}", highlight=False, soft_wrap=True)
        for r in busy:
            console.print(f"{r['key']}: running in another process, left to it", highlight=False, soft_wrap=True)
        if later:
            console.print(f"{'SIGTERM' if signalled else 'time limit'}: {summary['stopped']} stopped at a checkpoint, "
                          f"{summary['not_started']} not started; the same `cgx run` resumes them", style="yellow",
                          highlight=False, soft_wrap=True)
        for r in failed:
            console.print(f"[red]{r['key']}[/]: {r['status']}: {escape(str(r['error']))}", highlight=False, soft_wrap=True)
    if failed:
        raise typer.Exit(1)
    if signalled:
        raise typer.Exit(143)  # 128 + SIGTERM, as a killed process would report, but every run is resumable


@user_errors
def _eval(ctx, run_ids, task, method, variant, seed, checkpoint, episodes, stochastic, num_envs, db, as_json,
          device=None):
    from cgx.experiments.evaluate import evaluate_run

    with _existing_store(ctx, db) as store:
        runs = store.select_runs(ids=run_ids or None, task=task or None, method=method or None,
                                 variant=variant or None, seed=seed or None)
        if not runs:
            raise CgxError("no runs in the store match the selection (see `cgx status`)")
        out = []
        for run in track(runs, description="evaluating", console=console, disable=as_json):
            res = evaluate_run(store, run, checkpoint=checkpoint, episodes=episodes,
                               deterministic=(False if stochastic else None), num_envs=num_envs, device=device)
            key = "/".join(x for x in (run["task"], run["method"], run["variant"], f"seed{run['seed']}") if x)
            out.append({"key": key} | res)
            if not as_json:
                console.print(f"{key}: checkpoint {res['checkpoint']}, {res['episodes']} episodes "
                              f"({'mean action' if res['deterministic'] else 'sampled'}), "
                              f"success {res['success_rate']:.0%}", highlight=False, soft_wrap=True)
    if as_json:
        print_json(out)


def status_rows(store) -> list[dict]:
    """One dict per run for ``cgx status``: progress, throughput, training and evaluation success."""
    from cgx.experiments.lock import is_locked

    df = store.runs_df()
    evals = store.evaluations()  # (run, deterministic) -> {checkpoint: (episodes, success)}

    def pick(run_id: int) -> tuple:
        """The mean-action evaluation at its newest checkpoint, and the sampled one at the same
        checkpoint (its newest where the run has no mean-action evaluation): one row, one policy."""
        det, smp = evals.get((run_id, 1), {}), evals.get((run_id, 0), {})
        ck_det = max(det) if det else None
        ck_smp = ck_det if ck_det is not None else (max(smp) if smp else None)
        n, succ = det.get(ck_det, (0, None))
        n_s, succ_s = smp.get(ck_smp, (0, None))
        return ck_det, n, succ, (ck_smp if n_s else None), n_s, succ_s

    rows = []
    for r in df.to_dict("records"):
        live = bool(r["run_dir"]) and r["status"] == "running" and is_locked(r["run_dir"])
        shown = "interrupted" if r["status"] == "running" and not live else r["status"]
        ck, n, succ, ck_s, n_s, succ_s = pick(r["id"])
        rows.append({"id": r["id"], "task": r["task"], "method": r["method"], "variant": r["variant"],
                     "seed": r["seed"], "profile": r["profile"], "status": r["status"], "shown_status": shown,
                     "updates": r["updates"], "total_updates": r["total_updates"],
                     "samples_per_s": r["samples_per_s"], "train_success": r["train_success"],
                     "eval_checkpoint": ck, "eval_episodes": n, "eval_success": succ,
                     "eval_sampled_checkpoint": ck_s, "eval_sampled_episodes": n_s,
                     "eval_sampled_success": succ_s, "config_hash": r["config_hash"],
                     "run_dir": r["run_dir"], "error": r["error"]})
    return rows


OUTCOME_ABBREVIATIONS = {"success": "succ", "collision": "coll", "tipover": "tip", "missed_contact": "miss",
                         "timeout": "tout"}
PROGRESS_COLUMNS = (
    # (column, store metric): what `cgx status --run` shows per window of updates, after the
    # outcome fractions of the run's task (progress_columns)
    ("d_ee", "log/Metrics/ee_target_distance"), ("std", "action_std"), ("w_task", "weight/task"),
    ("w_exp", "weight/exploration"), ("sps", "samples_per_s"),
)


def progress_columns(outcomes) -> list[tuple[str, str]]:
    """(column, store metric) of `cgx status --run`: the training-episode fraction of each outcome
    the run's task declares (cgx's by their short names), then PROGRESS_COLUMNS."""
    return [(OUTCOME_ABBREVIATIONS.get(o, o), f"log/Episode_Outcome/{o}") for o in outcomes] + list(PROGRESS_COLUMNS)


def progress_rows(store, run_id: int, every: int) -> list[dict]:
    """One dict per window of ``every`` updates of run ``run_id``: the window's mean of each of
    PROGRESS_COLUMNS (outcome fractions of the training episodes that ended, the hook-to-contact-target
    distance d_ee in m, the action std, the group weights, samples/s); None where nothing was logged."""
    if every < 1:
        raise CgxError(f"--every {every}: must be at least 1")
    if store.get_run(run_id) is None:
        raise CgxError(f"no run with id {run_id} in the store (see `cgx status`)")
    columns = progress_columns(store.declared_outcomes([run_id]))
    # an env that logs no per-step outcome mix (a task of one's own): the trainer's per-update one
    fallback = {m: m.replace("log/Episode_Outcome/", "outcome/") for _, m in columns if "Episode_Outcome" in m}
    df = store.metrics_df([m for _, m in columns] + list(fallback.values()), [run_id])
    if df.empty:
        return []
    wide = df.pivot_table(index="update", columns="name", values="value", aggfunc="mean")
    windows = wide.groupby((wide.index.to_numpy() - 1) // every).mean()
    out = []
    for w, row in windows.iterrows():
        first, last = int(w) * every + 1, min(int(w + 1) * every, int(wide.index.max()))
        rec = {"updates": f"{first}-{last}"}
        for col, metric in columns:
            v = row.get(metric)
            if (v is None or v != v) and metric in fallback:
                v = row.get(fallback[metric])
            rec[col] = None if v is None or v != v else float(v)
        out.append(rec)
    return out


@user_errors
def _progress(ctx, db, run_id, every, as_json):
    with _existing_store(ctx, db) as store:
        run = store.get_run(run_id) or {}
        rows = progress_rows(store, run_id, every)
        outcome_cols = [c for c, m in progress_columns(store.declared_outcomes([run_id])) if "Episode_Outcome" in m]
    if as_json:
        print_json(rows)
        return
    key = "/".join(str(x) for x in (run.get("task"), run.get("method"), run.get("variant"), f"seed{run.get('seed')}") if x)
    table = Table(title=f"run {run_id} ({key}): training episodes, mean over {every} updates",
                  caption=f"{'/'.join(outcome_cols)}: outcome fractions of the episodes that ended; d_ee: "
                          "hook-to-contact-target distance (m); sps: samples/s", box=box.SIMPLE_HEAD,
                  collapse_padding=True, pad_edge=False)
    table.add_column("updates", no_wrap=True)
    shown = outcome_cols + [c for c, _ in PROGRESS_COLUMNS]
    for col in shown:
        table.add_column(col, justify="right", no_wrap=True)
    for r in rows:
        cells = []
        for col in shown:
            v = r[col]
            cells.append("-" if v is None else f"{v / 1000:.1f}k" if col == "sps" else f"{v:.2f}" if col in ("d_ee", "std")
                         or col.startswith("w_") else f"{v:.0%}")
        table.add_row(r["updates"], *cells)
    console.print(table)
    if not rows:
        console.print("no updates logged yet", highlight=False)


@user_errors
def _status(ctx, db, task, method, status, as_json):
    with _existing_store(ctx, db) as store:
        rows = status_rows(store)
    rows = [r for r in rows if (not task or r["task"] in task) and (not method or r["method"] in method)
            and (not status or r["status"] in status or r["shown_status"] in status)]
    if as_json:
        for r in rows:
            for k, v in r.items():
                if isinstance(v, float) and math.isnan(v):
                    r[k] = None
        print_json(rows)
        return

    profiles = sorted({r["profile"] for r in rows})
    one_profile = len(profiles) == 1
    tasks = sorted({r["task"] for r in rows})
    one_task = len(tasks) == 1  # a column that says the same on every row goes into the title
    title = (f"{len(rows)} run{'' if len(rows) == 1 else 's'}" + (f", {tasks[0]}" if one_task else "")
             + (f", profile {profiles[0]}" if one_profile else ""))
    show_sps = one_task or console.width >= 90  # a narrow terminal keeps task and method readable
    show_sampled = any(r["eval_sampled_episodes"] for r in rows)
    cols = ["id"] + ([] if one_task else ["task"]) + ["method", "seed"] + ([] if one_profile else ["profile"]) + [
        "status", "updates"] + (["sps"] if show_sps else []) + ["train", "eval"] + (["sampled"] if show_sampled else [])
    caption = ("train: success of the training episodes at the last update; eval: of the evaluation episodes "
               "with the mean action (their number), at the newest evaluated checkpoint; "
               + ("sampled: the same checkpoint with sampled actions (`cgx eval --stochastic`); " if show_sampled else "")
               + "sps: samples/s (shown from 90 columns when several tasks are listed)")
    table = Table(title=title, box=box.SIMPLE_HEAD, collapse_padding=True, pad_edge=False, caption=caption)
    for col in cols:
        table.add_column(col, justify="right" if col in ("id", "seed", "updates", "sps") else "left",
                         no_wrap=col not in ("task", "method"), overflow="fold",
                         min_width={"method": 12, "eval": 10, "sampled": 10, "sps": 5}.get(col))
    colour = {"finished": "green", "running": "cyan", "failed": "red", "interrupted": "yellow", "pending": "white"}

    def pct(x):
        return "-" if x is None or (isinstance(x, float) and math.isnan(x)) else f"{x:.0%}"

    for r in rows:
        sps = r["samples_per_s"]
        # the variant under its method (a second line fits 80 columns); escaped: a grid variant
        # such as "method.algorithm.x=[1,2]" is text, not rich markup
        cells = [str(r["id"])] + ([] if one_task else [r["task"]])
        cells += [escape(r["method"] + (f"\n{r['variant']}" if r["variant"] else "")), str(r["seed"])]
        cells += [] if one_profile else [r["profile"]]
        cells += [f"[{colour.get(r['shown_status'], 'white')}]{r['shown_status']}[/]",
                  f"{r['updates']}/{r['total_updates']}"]
        if show_sps:
            cells.append("-" if sps is None or (isinstance(sps, float) and math.isnan(sps)) else f"{sps / 1000:.1f}k")
        cells += [pct(r["train_success"])]
        for kind in ["eval"] + (["eval_sampled"] if show_sampled else []):
            n = r[f"{kind}_episodes"]
            cells.append(f"{pct(r[f'{kind}_success'])} ({n})" if n else "-")
        table.add_row(*cells)
    console.print(table)


def register(app: typer.Typer) -> None:
    @app.command("run")
    def run(
        ctx: typer.Context,
        task: list[str] = typer.Option([], "--task", "-t", help="Task (repeatable; default: every task in experiments.yaml)."),
        method: list[str] = typer.Option([], "--method", "-m", help="Method preset (repeatable; default: experiments.yaml's methods). With --ablation: only the ablation's runs of these methods."),
        ablation: list[str] = typer.Option([], "--ablation", "-a", help="A named ablation from experiments.yaml (repeatable)."),
        seeds: Optional[int] = typer.Option(None, "--seeds", help="Seeds 0..N-1 (default: experiments.yaml's seeds)."),
        seed_list: Optional[str] = typer.Option(None, "--seed-list", help="Explicit seeds, e.g. 0,1,2."),
        profile: Optional[str] = typer.Option(None, "--profile", "-p", help="paper | cpu | smoke (default: experiments.yaml's profile)."),
        jobs: Optional[int] = typer.Option(None, "--jobs", "-j", help="Runs in parallel (default, local executor: as many as the cores hold at the profile's thread counts each, at most the runs to do; a larger J splits the threads between them; Slurm: every run at once)."),
        executor: str = typer.Option("local", "--executor", help="local | slurm (| submitit-local, submitit-debug: the submitit path on this machine)."),
        runs_dir: Optional[Path] = typer.Option(None, "--runs-dir", help="Root of the run folders (default: paths.runs)."),
        db: Optional[Path] = typer.Option(None, "--db", help="Results store (default: paths.db)."),
        force: bool = typer.Option(False, "--force", help="Re-run finished runs from scratch."),
        no_eval: bool = typer.Option(False, "--no-eval", help="Train only; evaluate later with `cgx eval`."),
        grid: list[str] = typer.Option([], "--set", help="Variant overrides: KEY=a,b,c gives one variant per value; several --set give a grid. Learner keys start with method. (e.g. method.algorithm.advantage_mix=raw)."),
        backend: Optional[str] = typer.Option(None, "--backend", help="Physics backend: rollout (mujoco.rollout, CPU) | warp (MuJoCo Warp, the gpu extra; on the profile's device). Default: the profile's. Another backend than the profile's is the variant profiles.<profile>.backend=<backend> (a different simulator, so other runs)."),
        dry_run: bool = typer.Option(False, "--dry-run", help="Print the runs (and their config hashes) without running."),
        slurm_partition: Optional[str] = typer.Option(None, "--slurm-partition", help="Slurm partition (--executor slurm)."),
        slurm_time_min: int = typer.Option(24 * 60, "--slurm-time-min", help="Slurm time limit per run, minutes."),
        slurm_cpus: int = typer.Option(2, "--slurm-cpus", help="CPUs per Slurm task."),
        time_limit: Optional[str] = typer.Option(None, "--time-limit", help="Wall clock for the sweep (90m, 2h, 1h30m; "
                                                 "a bare number is minutes): a run training past it saves a "
                                                 "checkpoint after its update and stops, runs not started stay so "
                                                 "(evaluations under way finish); the same `cgx run` resumes. "
                                                 "Exit code 0. A SIGTERM (kill PID) stops the sweep the same "
                                                 "way at once, exit code 143."),
        as_json: bool = typer.Option(False, "--json", help="Print the summary as JSON."),
    ) -> None:
        """Train (and evaluate) every (task, method/ablation, variant, seed); resumable, into the store.

        Each run gets runs/<task>/<method>(/<variant>)/seed<k>/ (config, run.json with the git commit, checkpoints/, tb/ TensorBoard logs, train.log). A run finished before with the same config hash and seed is skipped unless --force; an interrupted one resumes from its last checkpoint. Missing asset sets are built first.

        Here --set KEY=a,b,c makes variants (one run per value, a grid over several keys); the global `cgx --set KEY=VALUE run ...` changes the base config instead.
        """
        _run(ctx, RunSelection(task, method, ablation, seeds, seed_list, profile, grid, backend),
             RunOptions(jobs, executor, runs_dir, db, force, no_eval, dry_run, slurm_partition, slurm_time_min,
                        slurm_cpus, as_json, time_limit))

    @app.command("eval")
    def eval_(
        ctx: typer.Context,
        run_ids: list[int] = typer.Option([], "--run", help="Run id (repeatable; see `cgx status`)."),
        task: list[str] = typer.Option([], "--task", "-t"),
        method: list[str] = typer.Option([], "--method", "-m"),
        variant: list[str] = typer.Option([], "--variant"),
        seed: list[int] = typer.Option([], "--seed"),
        checkpoint: Optional[int] = typer.Option(None, "--checkpoint", help="Updates of the checkpoint (default: the newest)."),
        episodes: Optional[int] = typer.Option(None, "--episodes", "-n", help="Episodes per run (default: the profile's eval_episodes)."),
        stochastic: bool = typer.Option(False, "--stochastic", help="Sample actions instead of the mean action."),
        num_envs: Optional[int] = typer.Option(None, "--num-envs", help="Parallel envs (default: min(episodes, profile num_envs))."),
        db: Optional[Path] = typer.Option(None, "--db", help="Results store (default: paths.db)."),
        as_json: bool = typer.Option(False, "--json"),
        device: Optional[str] = typer.Option(None, "--device", help="Where the env and policy run (default: the "
                                             "run's profile's; cpu evaluates a GPU-trained run here)."),
    ) -> None:
        """Evaluate stored runs: exactly N episodes per run, one store row per episode (replacing that checkpoint's previous evaluation)."""
        _eval(ctx, run_ids, task, method, variant, seed, checkpoint, episodes, stochastic, num_envs, db, as_json,
              device)

    def status(
        ctx: typer.Context,
        db: Optional[Path] = typer.Option(None, "--db", help="Results store (default: paths.db)."),
        task: list[str] = typer.Option([], "--task", "-t"),
        method: list[str] = typer.Option([], "--method", "-m"),
        status_: list[str] = typer.Option([], "--status", help="pending | running | interrupted | finished | failed"),
        run_id: Optional[int] = typer.Option(None, "--run", help="One run's training progress instead (its id: first column)."),
        every: int = typer.Option(50, "--every", help="With --run: updates per row of the progress table."),
        as_json: bool = typer.Option(False, "--json"),
    ) -> None:
        """The runs in the store: status, progress, samples/s, training and evaluation success.

        With --run ID: that run's training progress, one row per --every updates: the outcome
        fractions of the training episodes that ended, d_ee (the mean hook-to-contact-target distance,
        m: does exploration bring the hook to the object?), the action std, the group weights and
        samples/s. Works while the run trains.
        """
        if run_id is not None:
            _progress(ctx, db, run_id, every, as_json)
        else:
            _status(ctx, db, task, method, status_, as_json)

    app.command("status")(status)
    app.command("ls", help="Alias of `cgx status`.")(status)

    @db_app.command("export")
    def export(
        ctx: typer.Context,
        csv: Path = typer.Option(..., "--csv", help="Folder for runs.csv, metrics.csv, episodes.csv."),
        db: Optional[Path] = typer.Option(None, "--db", help="Results store (default: paths.db)."),
        table: Optional[List[str]] = typer.Option(None, "--table", help="Only this table: runs, metrics or episodes "
                                                  "(repeatable; default: all three; metrics is the big one)."),
        for_reports: bool = typer.Option(False, "--for-reports", help="metrics.csv with only the rows the reports "
                                         "read (curve metrics at the plotted updates, the weights, the heads' "
                                         "advantage spreads): ~16 % of the table, small enough to commit; "
                                         "`cgx db import` of it gives the same curves."),
        gzip: Optional[List[str]] = typer.Option(None, "--gzip", help="Write this table as TABLE.csv.gz (gzip, "
                                                 "byte-stable; metrics: ~6x smaller), which `cgx db import` reads "
                                                 "too (repeatable; default: plain CSV)."),
        carry: bool = typer.Option(False, "--carry", help="Also DIR/checkpoints/<id>/: the newest checkpoint of "
                                   "every unfinished run, with all its metrics rows (with --for-reports: every row of "
                                   "the metrics the reports read), so that `cgx db import` on another machine "
                                   "lets `cgx run` resume it there (2 MB a run at the cpu profile)."),
    ) -> None:
        """Export the store's tables as CSV (and with --carry the unfinished runs' checkpoints)."""

        @user_errors
        def _do():
            from cgx.store import carry as store_carry

            thin = None
            if for_reports:
                from cgx.store.thin import thin_for_reports as thin
            with _existing_store(ctx, db) as store:
                unfinished = {int(r["id"]) for r in store_carry.unfinished_runs(store)} if carry else set()
                wanted, live = ({}, [])
                if carry:
                    from cgx.experiments import carry as carry_mod  # torch: only when checkpoints travel

                    wanted, live = carry_mod.pick_checkpoints(store)
                flt = thin
                if thin is not None and unfinished:
                    from cgx.store.thin import report_metric

                    def keep_carried(df):
                        # a carried run keeps every row of the metrics the reports read, so that its
                        # curve is thinned as a straight run's once it is exported finished; the rest
                        # of its training log stays on the machine that trained it
                        whole = (df["run_id"].isin(unfinished) & report_metric(df["name"])).to_numpy()
                        return df[whole | df.index.isin(thin(df[~df["run_id"].isin(unfinished)]).index)]

                    flt = keep_carried
                for p in store.export_csv(csv, table, metrics_filter=flt, gzip=gzip):
                    console.print(str(p), highlight=False, soft_wrap=True)
                if carry:
                    for p in store_carry.copy_checkpoints(wanted, csv, unfinished):
                        console.print(str(p), highlight=False, soft_wrap=True)
                for run_id in live:
                    console.print(f"warning: run {run_id} is still training here; its carried checkpoint is "
                                  f"{wanted[run_id].name} (stop it before resuming it elsewhere)",
                                  style="yellow", highlight=False, soft_wrap=True)

        _do()

    @db_app.command("import")
    def import_(
        ctx: typer.Context,
        csv: Path = typer.Option(..., "--csv", help="Folder that `cgx db export --csv` wrote (runs.csv required; "
                                                     "metrics.csv and episodes.csv read when there; each may "
                                                     "be .csv.gz)."),
        db: Optional[Path] = typer.Option(None, "--db", help="Results store to add the rows to (default: paths.db; "
                                                           "created if missing)."),
        runs_dir: Optional[Path] = typer.Option(None, "--runs-dir", help="Root of the run folders that carried "
                                                "checkpoints go into (default: paths.runs; give what `cgx run "
                                                "--runs-dir` will get)."),
    ) -> None:
        """Load an export back into a store: rebuild results.sqlite from committed CSVs.

        Ids are kept, so reports and notes that name run ids stay true, and `cgx run` skips the imported finished runs (same config hash and seed). Nothing is written if a run clashes with one already in the store. An export made with --carry also holds the unfinished runs' newest checkpoints: each goes into the run folder `cgx run` plans for it under paths.runs, so `cgx run` resumes it. Finished runs carry no checkpoint: they can be reported, not re-evaluated.
        """

        @user_errors
        def _do():
            from cgx.store import Store
            from cgx.store import carry as store_carry

            runs_root, db_path = _base(ctx).paths(runs_dir, db)
            if Store.export_file(csv, "runs") is None:
                raise CgxError(f"{Path(csv) / 'runs.csv'}: no such file (give the folder `cgx db export --csv` wrote)")
            plan = []
            if (Path(csv) / store_carry.CARRY_DIR).is_dir():
                from cgx.experiments import carry as carry_mod  # torch: only when checkpoints travel

                plan = carry_mod.plan_import(csv, runs_root)  # checked before the store is touched
            created = not Path(db_path).exists()
            copied: list[Path] = []
            try:
                with Store(db_path) as store, store.write():  # rows and run_dir updates: one transaction
                    counts = store.import_csv(csv)
                    store_carry.restore_checkpoints(plan, store, copied)
            except BaseException:  # all or nothing: no rows, no copied checkpoints, no empty store
                for p in copied:
                    p.unlink(missing_ok=True)
                if created:
                    for suffix in ("", "-wal", "-shm"):
                        Path(f"{db_path}{suffix}").unlink(missing_ok=True)
                raise
            if plan:
                counts["checkpoints"] = len(plan)
            console.print(", ".join(f"{n} {t}" for t, n in counts.items()) + f" -> {db_path}", highlight=False)
            for c in plan:
                console.print(f"run {c.run_id}: {c.source.name} -> {c.run_dir} (`cgx run` resumes it)",
                              highlight=False, soft_wrap=True)

        _do()

    app.add_typer(db_app, name="db")


__all__ = ["register", "status_rows", "fail"]
