"""Train one (task, method, variant, seed) run with rsl_rl's stock ``OnPolicyRunner``, resumably.

Why hooks on the stock runner instead of a copy of its loop: the learning loop stays rsl_rl's
(rollout, ``alg.update()``, TensorBoard logging), and cgx only observes it. Three instance-level
hooks are installed on the runner:

- ``logger.process_env_step``: per step, the env's ``extras["reward_groups"]`` and finished
  ``extras["episodes"]`` are accumulated (success rate, per-group reward);
- ``logger.log``: after each update, that update's metrics go to the store in one transaction;
- ``save``: the runner asks to save after every update (``save_interval`` is set to 1) and this hook
  writes an atomic checkpoint every ``profile.save_interval`` updates and at the end, named by
  updates completed (see checkpoints.py), with the RNG states.

Resume: the newest readable checkpoint is loaded; the algorithm's own state, including
MultiCriticPPO's ``update_count`` that drives the weight schedule, comes from it, and the runner's
iteration index is set to the updates completed, so the next update is the one after the
checkpoint (rsl_rl would otherwise re-run the checkpoint's index). Store rows past the checkpoint
are dropped and re-done, so a kill -9 at any point leaves no duplicate and no gap.
"""

from __future__ import annotations

import contextlib
import json
import os
import platform
import random
import statistics
import sys
import time
from collections import deque
from importlib import metadata
from pathlib import Path
from typing import Any, Callable

import numpy as np
import torch
import yaml
from rsl_rl.runners import OnPolicyRunner

from cgx.contracts import GROUP_NAMES as GROUPS
from cgx.errors import CgxError
from cgx.experiments import checkpoints as ck
from cgx.experiments import stop as stop_flag
from cgx.experiments.stop import TimeLimitReached
from cgx.experiments.identity import RunSpec, store_config
from cgx.experiments.lock import run_lock
from cgx.rl.methods import with_logger
from cgx.sim.tasks import make_env
from cgx.sim.tasks.env_outcomes import declared_outcomes, outcome_names
from cgx.store import Store, now

SUCCESS_WINDOW = 100  # episodes; the training success rate is over the last this many finished episodes


def _atomic_write(path: Path, text: str) -> None:
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    tmp.write_text(text)
    os.replace(tmp, path)


def write_run_files(spec: RunSpec) -> None:
    """``config.yaml`` (the resolved config, overrides and learner config) and ``run.json`` (identity)."""
    d = Path(spec.run_dir)
    d.mkdir(parents=True, exist_ok=True)
    meta_path = d / "run.json"
    if meta_path.exists():
        old = json.loads(meta_path.read_text())
        if old.get("config_hash") != spec.config_hash:
            raise CgxError(f"{d} holds a run with another config (hash {old.get('config_hash')}, this one "
                           f"{spec.config_hash}); use another --runs-dir, or --force to replace it")
    meta = {"task": spec.task, "method": spec.method, "variant": spec.variant, "seed": spec.seed,
            "profile": spec.profile, "config_hash": spec.config_hash, "git_commit": spec.git_commit,
            "git_dirty": spec.git_dirty, "run_id": spec.run_id, "versions": run_setup(spec),
            "written_at": now()}
    _atomic_write(meta_path, json.dumps(meta, indent=2) + "\n")
    resolved = {"task": spec.task, "method": spec.method, "variant": spec.variant, "seed": spec.seed,
                "profile": spec.profile, "config_hash": spec.config_hash, "overrides": spec.variant_overrides(),
                "config": spec.raw, "train_cfg": spec.train_cfg}
    _atomic_write(d / "config.yaml", yaml.safe_dump(json.loads(json.dumps(resolved, default=str)), sort_keys=False))


VERSIONED = ("mujoco", "torch", "rsl-rl-lib", "numpy")


def library_versions() -> dict[str, str]:
    """The versions that decide a run's numbers besides its config: a new mujoco release changes
    the contact dynamics, a new torch or rsl-rl-lib the learner's arithmetic. Stored with each run
    (``runs.versions``, run.json) so a result can be traced and a resume across an upgrade is flagged."""
    out = {"python": platform.python_version()}
    for name in VERSIONED:
        try:
            out[name] = metadata.version(name)
        except metadata.PackageNotFoundError:
            out[name] = "missing"
    return out


def run_setup(spec: RunSpec) -> dict[str, str]:
    """:func:`library_versions` and the run's torch thread count: what a bit-exact repeat needs
    besides the config. The thread count is not in the config hash (it does not define the
    experiment), but torch splits its float sums by it, so a resume at another count is flagged."""
    prof = spec.config().profiles[spec.profile]
    return library_versions() | {"torch_threads": str(max(1, prof.torch_threads))}


def version_changes(old: dict | str | None, new: dict[str, str]) -> list[str]:
    """``["mujoco 4.0.0 -> 4.1.0", ...]`` for every library whose version differs (none if ``old``
    is unknown: a run trained before versions were recorded)."""
    if isinstance(old, str):
        old = json.loads(old) if old else None
    if not old:
        return []
    return [f"{k} {old[k]} -> {v}" for k, v in new.items() if k in old and old[k] != v]


def seed_everything(seed: int) -> None:
    random.seed(seed)
    np.random.seed(seed % (2**32))
    torch.manual_seed(seed)


def _rng_state() -> dict:
    """The generators a resumed run continues: torch's (and each CUDA device's, where a learner on a
    GPU draws its action noise and minibatch order), numpy's and Python's."""
    cuda = torch.cuda.get_rng_state_all() if torch.cuda.is_available() and torch.cuda.is_initialized() else None
    return {"torch": torch.get_rng_state(), "numpy": np.random.get_state(), "random": random.getstate(), "cuda": cuda}


def _set_rng_state(state: dict | None) -> None:
    if not state:
        return
    torch.set_rng_state(state["torch"])
    np.random.set_state(state["numpy"])
    random.setstate(state["random"])
    if state.get("cuda") is not None and torch.cuda.is_available():
        torch.cuda.set_rng_state_all(state["cuda"])


def build_env(task: str, cfg: Any, num_envs: int, seed: int, env_factory: Callable | None = None, **overrides: Any):
    """The task's VecEnv through the registry (``cgx.sim.tasks.make_env``), sized by the profile;
    ``overrides`` (e.g. ``assets_root``, ``episode_length_s``) go to the factory and win. The env is
    on the profile's ``device``, as is the learner."""
    prof = cfg.profiles[cfg.profile]
    kwargs = {"device": prof.device}
    if prof.episode_length_s is not None:
        kwargs["episode_length_s"] = prof.episode_length_s
    kwargs.update(overrides)
    return (env_factory or make_env)(task, cfg, num_envs, seed, **kwargs)


class _Recorder:
    """Collects per-step statistics and turns each update into store rows and checkpoints."""

    def __init__(self, runner: Any, store: Store, spec: RunSpec, start_updates: int, prev_seconds: float,
                 save_interval: int, samples_per_update: int, on_update: Callable[[dict], None] | None,
                 deadline: float | None = None):
        self.runner, self.store, self.spec = runner, store, spec
        self.deadline = deadline
        self.start_updates = start_updates
        self.prev_seconds = prev_seconds
        self.save_interval = save_interval
        self.samples_per_update = samples_per_update
        self.on_update = on_update
        self.t0 = time.perf_counter()
        self.successes: deque[float] = deque(maxlen=SUCCESS_WINDOW)
        self.group_sum = torch.zeros(len(GROUPS), dtype=torch.float64)
        self.steps = 0
        self.episodes = 0
        self.outcome_counts: dict[str, int] = {}
        self.last_saved = -1
        self.group_names = tuple(getattr(runner.env, "group_names", GROUPS))
        self.outcomes = declared_outcomes(runner.env, spec.task)

        self._orig_step = runner.logger.process_env_step
        self._orig_log = runner.logger.log
        runner.logger.process_env_step = self.process_env_step
        runner.logger.log = self.log
        runner.save = self.save
        runner.cfg["save_interval"] = 1  # the runner offers a save after every update; self.save decides

    # --- per step
    def process_env_step(self, rewards, dones, extras, intrinsic_rewards=None) -> None:
        self._orig_step(rewards, dones, extras, intrinsic_rewards)
        groups = extras.get("reward_groups")
        if groups is not None:
            self.group_sum[: groups.shape[1]] += groups.detach().double().mean(dim=0).cpu()
        self.steps += 1
        eps = extras.get("episodes")
        if eps is not None and "success" in eps and len(eps["success"]) > 0:
            self.successes.extend(eps["success"].float().cpu().tolist())
            self.episodes += int(len(eps["success"]))
            if "outcome" in eps:
                for o in outcome_names(eps["outcome"].long().cpu().tolist(), self.outcomes, self.spec.task):
                    self.outcome_counts[o] = self.outcome_counts.get(o, 0) + 1

    # --- per update
    def log(self, it: int, start_it: int, total_it: int, collect_time: float, learn_time: float,
            loss_dict: dict, learning_rate: float, action_std: Any, rnd_weight: Any = None, **kw: Any) -> None:
        logger = self.runner.logger
        mean_reward = statistics.mean(logger.rewbuffer) if len(logger.rewbuffer) else None
        mean_len = statistics.mean(logger.lenbuffer) if len(logger.lenbuffer) else None
        log_means = {}
        for ep_info in logger.ep_extras:
            for k, v in ep_info.items():
                try:
                    val = float(v.float().mean()) if hasattr(v, "float") else float(v)
                except (TypeError, ValueError):
                    continue
                log_means.setdefault(k, []).append(val)
        self._orig_log(it=it, start_it=start_it, total_it=total_it, collect_time=collect_time,
                       learn_time=learn_time, loss_dict=loss_dict, learning_rate=learning_rate,
                       action_std=action_std, rnd_weight=rnd_weight, **kw)

        update = it + 1
        samples = update * self.samples_per_update
        session = time.perf_counter() - self.t0
        done_here = update - self.start_updates
        sps = done_here * self.samples_per_update / session if session > 0 else None
        m: dict[str, float | None] = {
            "samples": samples,
            "samples_per_s": self.samples_per_update / max(collect_time + learn_time, 1e-9),
            "episodes": self.episodes,
            "learning_rate": learning_rate,
            "action_std": float(action_std.detach().mean()) if hasattr(action_std, "mean") else action_std,
            "mean_reward": mean_reward,
            "mean_episode_length": mean_len,
        }
        if self.successes:
            m["success_rate"] = sum(self.successes) / len(self.successes)
        if self.episodes:
            for o, n in self.outcome_counts.items():
                m[f"outcome/{o}"] = n / self.episodes
        if self.steps:
            for i, g in enumerate(self.group_names[: len(self.group_sum)]):
                m[f"reward/{g}"] = float(self.group_sum[i] / self.steps)
        weights = {k: v for k, v in loss_dict.items() if k.startswith("weight/")}
        if not weights and hasattr(self.runner.alg, "group_weights"):
            weights = {f"weight/{k}": v for k, v in self.runner.alg.group_weights.items()}
        m.update(weights)
        for k, v in loss_dict.items():
            if not k.startswith("weight/"):
                m[f"loss/{k}"] = v
        for k, vals in log_means.items():
            m[f"log/{k.lstrip('/')}"] = sum(vals) / len(vals)
        self.store.record_update(self.spec.run_id, update, m, samples=samples, samples_per_s=sps,
                                 train_seconds=self.prev_seconds + session)
        if self.on_update:
            self.on_update({"update": update, **m})
        # reset the per-update accumulators
        self.group_sum.zero_()
        self.steps = 0
        self.episodes = 0
        self.outcome_counts = {}

    def loop_state(self) -> dict:
        """What the training loop carries from one update to the next besides the models: the env's
        episodes in progress, rsl_rl's logger buffers and the success window. Saved with every
        checkpoint, so a resumed run gives the numbers an uninterrupted one gives."""
        logger, env = self.runner.logger, self.runner.env
        return {"env": env.state_dict() if hasattr(env, "state_dict") else None,
                "logger": {"rewbuffer": list(logger.rewbuffer), "lenbuffer": list(logger.lenbuffer),
                           "cur_reward_sum": logger.cur_reward_sum.clone(),
                           "cur_episode_length": logger.cur_episode_length.clone()},
                "successes": list(self.successes)}

    def load_loop_state(self, loop: dict | None) -> None:
        """Restore :meth:`loop_state` (a checkpoint without it, from before it existed: fresh episodes)."""
        if not loop:
            return
        logger, env = self.runner.logger, self.runner.env
        if loop.get("env") is not None and hasattr(env, "load_state_dict"):
            env.load_state_dict(loop["env"])
        lg = loop["logger"]
        logger.rewbuffer.extend(lg["rewbuffer"])
        logger.lenbuffer.extend(lg["lenbuffer"])
        logger.cur_reward_sum.copy_(lg["cur_reward_sum"])
        logger.cur_episode_length.copy_(lg["cur_episode_length"])
        self.successes.extend(loop["successes"])

    def save(self, path: str | None = None, infos: dict | None = None) -> None:
        update = self.runner.current_learning_iteration + 1
        total = self.spec.total_updates
        why = None
        if update < total:
            if stop_flag.requested():
                why = "by SIGTERM"
            elif self.deadline is not None and time.time() >= self.deadline:
                why = "at the time limit"
        if update != self.last_saved and (why or update % self.save_interval == 0 or update >= total):
            self._save(update)
        if why:
            print(f"# {now()} stopped {why} after update {update} (checkpoint saved)", flush=True)
            raise TimeLimitReached(f"stopped {why} after update {update} (checkpoint saved); re-run to resume",
                                   by="SIGTERM" if why == "by SIGTERM" else "time limit")

    def _save(self, update: int) -> None:
        saved = self.runner.alg.save()
        saved["iter"] = update - 1
        saved["infos"] = {"updates": update, "config_hash": self.spec.config_hash, "rng": _rng_state(),
                          "run": self.spec.key,
                          "train_seconds": self.prev_seconds + time.perf_counter() - self.t0}
        saved["loop"] = self.loop_state()
        ck.atomic_torch_save(saved, ck.checkpoint_path(self.spec.run_dir, update))
        self.last_saved = update


def train(spec: RunSpec, db_path: str | Path, *, env_factory: Callable | None = None,
          on_update: Callable[[dict], None] | None = None, quiet_stdout: bool = True, lock: bool = True,
          deadline: float | None = None) -> dict:
    """Train ``spec`` holding its run lock (``lock=False``: the caller holds it); see :func:`_train`.
    ``deadline`` (``time.time()`` seconds): after the first update that ends past it, save a
    checkpoint there and raise :class:`TimeLimitReached` (``cgx run --time-limit``)."""
    kw = dict(env_factory=env_factory, on_update=on_update, quiet_stdout=quiet_stdout, deadline=deadline)
    if not lock:
        return _train(spec, db_path, **kw)
    with run_lock(spec.run_dir):
        return _train(spec, db_path, **kw)


def _train(spec: RunSpec, db_path: str | Path, *, env_factory: Callable | None = None,
           on_update: Callable[[dict], None] | None = None, quiet_stdout: bool = True,
           deadline: float | None = None) -> dict:
    """Train ``spec`` to ``spec.total_updates`` (resuming from its newest checkpoint).

    The store row must exist (``Store.register_run``); this marks it running and records every
    update. Returns {"updates", "resumed_from", "seconds"}. The caller evaluates and marks the run
    finished (see :func:`run_one`).
    """
    if spec.run_id is None:
        raise ValueError("spec.run_id is not set; register the run in the store first")
    cfg = spec.config()
    prof = cfg.profiles[spec.profile]
    run_dir = Path(spec.run_dir)
    torch.set_num_threads(max(1, prof.torch_threads))
    write_run_files(spec)
    ck.clean_temporaries(run_dir)
    store = Store(db_path)
    log_path = run_dir / "train.log"
    try:
        latest = ck.load_latest(run_dir)
        start = 0
        if latest is not None:
            start, loaded = latest
            if loaded.get("infos", {}).get("config_hash") not in (None, spec.config_hash):
                raise CgxError(f"{run_dir}: checkpoint model_{start}.pt belongs to another config")
        row = store.get_run(spec.run_id) or {}
        # training time up to the checkpoint: the row's counts the updates done after it too, which
        # the resume re-does (checkpoints from before train_seconds was saved: the row's)
        prev_seconds = 0.0
        if start > 0:
            prev_seconds = float(loaded.get("infos", {}).get("train_seconds") or row.get("train_seconds") or 0.0)
        samples_per_update = prof.num_envs * prof.num_steps_per_env
        resumed = start if start < spec.total_updates else 0  # a finished run being evaluated is no resume
        versions = run_setup(spec)
        # config: what this process runs, thread caps of a parallel sweep included, so that the
        # evaluation (which reads the stored config) runs at the same thread count
        before = store.start_run(spec.run_id, git_commit=spec.git_commit, git_dirty=spec.git_dirty,
                                 resumed_from=resumed, updates=start, samples=start * samples_per_update,
                                 versions=versions, config=store_config(spec))
        changed = version_changes(before.get("versions"), versions) if start > 0 else []
        if changed:
            msg = (f"warning: {spec.key} resumes at update {start} under other library versions or "
                   f"thread count ({', '.join(changed)}): its numbers mix both")
            print(msg, file=sys.stderr, flush=True)
            with open(log_path, "a") as log:
                print(f"# {now()} {msg}", file=log, flush=True)
        if start >= spec.total_updates:
            return {"updates": start, "resumed_from": start, "seconds": 0.0}

        seed_everything(spec.seed)
        with open(log_path, "a") as log, (contextlib.redirect_stdout(log) if quiet_stdout else contextlib.nullcontext()):
            print(f"# {now()} {'resume from update ' + str(start) if start else 'start'}: {spec.key} "
                  f"({spec.config_hash})", flush=True)
            env = build_env(spec.task, cfg, prof.num_envs, spec.seed, env_factory)
            train_cfg = with_logger(spec.train_cfg, cfg.logging.logger, cfg.logging.project)
            runner = OnPolicyRunner(env, train_cfg, log_dir=str(run_dir / "tb"), device=str(env.device))
            # The git state of cgx's tree (not of the site-packages rsl_rl lives in) next to the TB logs.
            runner.logger.git_status_repos = [str(Path(__file__).resolve())]
            if latest is not None:
                runner.alg.load(loaded, None, True)
                runner.current_learning_iteration = start
                _set_rng_state(loaded.get("infos", {}).get("rng"))
            recorder = _Recorder(runner, store, spec, start, prev_seconds, prof.save_interval,
                                 samples_per_update, on_update, deadline)
            if latest is not None:
                recorder.load_loop_state(loaded.get("loop"))
            t0 = time.perf_counter()
            runner.learn(num_learning_iterations=spec.total_updates - start)
            seconds = time.perf_counter() - t0
            recorder.save()  # no-op when the loop's last save already wrote the final checkpoint
            writer = runner.logger.writer
            if writer is not None and hasattr(writer, "close"):
                writer.close()  # TensorBoard's SummaryWriter only flushes every 10 s otherwise
            print(f"# {now()} trained to update {spec.total_updates} in {seconds:.1f} s", flush=True)
            sys.stdout.flush()
        close = getattr(env, "close", None)
        if callable(close):
            close()
        return {"updates": spec.total_updates, "resumed_from": start, "seconds": seconds}
    finally:
        store.close()
