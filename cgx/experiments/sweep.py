"""From the command line's selection to the list of runs: tasks x methods/ablations x grid x seeds.

A *variant* is a set of overrides on top of a method: a named ablation from experiments.yaml's
``ablations:`` section, and/or a grid point of ``cgx run --set key=a,b,c`` (one variant per value,
the cartesian product when several keys are given). The variant is part of the run's identity: its
own folder, its own ``variant`` column, its own config hash.

Override keys are config keys (``assets.contacts.count``), validated exactly like experiments.yaml,
or learner keys under ``method.`` (``method.advantage_mix=raw``, ``method.algorithm.group_schedules...``), which are handed, prefix
dropped, to ``cgx.rl.methods.build_train_cfg(method, profile, overrides)``.

An ablation's ``method`` may be a list: the same overrides on each of those methods (``weights.*``
keys change the group weights every method's schedule is built from, so one ablation can move all
five methods to other weights and keep each method's shape).

Everything here is validated before anything is written: a bad value is a one-line ConfigError.
"""

from __future__ import annotations

import re

import itertools
from pathlib import Path
from typing import Any, Callable

from cgx.config import Config, ConfigError, apply_overrides, from_raw, parse_override
from cgx.errors import CgxError
from cgx.rl.methods import PRESETS
from cgx.rl.methods import build_train_cfg as learner_train_cfg
from cgx.sim.tasks import check_factory
from cgx.sim.tasks import known_tasks as registered_tasks
from cgx.sim.tasks.spec import spec_of
from cgx.experiments.identity import RunSpec, config_hash, identity_dict, run_dir_for

METHOD_PREFIX = "method."


def split_values(text: str) -> list[str]:
    """Split on commas that are not inside brackets, braces or quotes: ``1,[2,3],'a,b'`` -> 3 items."""
    out, depth, quote, cur = [], 0, None, []
    for ch in text:
        if quote:
            quote = None if ch == quote else quote
        elif ch in "'\"":
            quote = ch
        elif ch in "[{":
            depth += 1
        elif ch in "]}":
            depth -= 1
        elif ch == "," and depth == 0:
            out.append("".join(cur))
            cur = []
            continue
        cur.append(ch)
    out.append("".join(cur))
    return out


def parse_grid(items: list[str]) -> list[tuple[str, list[Any], list[str]]]:
    """``["a.b=1,2", "c=x"]`` -> ``[("a.b", [1, 2], ["1", "2"]), ("c", ["x"], ["x"])]``."""
    grid, seen = [], set()
    for item in items:
        key, _ = parse_override(item)  # checks KEY=VALUE shape
        raw_values = split_values(item.split("=", 1)[1])
        if any(not v.strip() for v in raw_values):
            raise ConfigError("--set", key, item, "empty value in the comma-separated list")
        if key in seen:
            raise ConfigError("--set", key, item, "key given twice")
        seen.add(key)
        values = [parse_override(f"{key}={v.strip()}")[1] for v in raw_values]
        grid.append((key, values, [v.strip() for v in raw_values]))
    return grid


def grid_points(grid: list[tuple[str, list[Any], list[str]]]) -> list[tuple[dict, str]]:
    """Cartesian product: a list of (overrides, name) with name ``k1=v1,k2=v2`` ('' for no grid)."""
    if not grid:
        return [({}, "")]
    points = []
    for combo in itertools.product(*[list(zip(values, texts)) for _, values, texts in grid]):
        overrides = {key: value for (key, _, _), (value, _) in zip(grid, combo)}
        name = ",".join(f"{key}={text}" for (key, _, _), (_, text) in zip(grid, combo))
        points.append((overrides, name))
    return points


def split_overrides(overrides: dict) -> tuple[dict, dict]:
    """-> (config overrides, learner overrides with the ``method.`` prefix dropped)."""
    config, method = {}, {}
    for k, v in overrides.items():
        if k.startswith(METHOD_PREFIX):
            method[k[len(METHOD_PREFIX):]] = v
        else:
            config[k] = v
    return config, method


def parse_seeds(seeds: int | None, seed_list: str | None, default: int) -> list[int]:
    if seeds is not None and seed_list:
        raise CgxError("give --seeds or --seed-list, not both")
    if seed_list:
        try:
            out = [int(s) for s in seed_list.split(",") if s.strip()]
        except ValueError:
            raise CgxError(f"--seed-list {seed_list!r}: expected integers separated by commas, e.g. 0,1,2") from None
        if not out or any(s < 0 for s in out) or len(set(out)) != len(out):
            raise CgxError(f"--seed-list {seed_list!r}: expected distinct non-negative integers")
        return out
    n = default if seeds is None else seeds
    if n < 1:
        raise CgxError(f"--seeds {n}: must be at least 1")
    return list(range(n))


_DURATION = re.compile(r"^(?:(\d+(?:\.\d+)?)h)?(?:(\d+(?:\.\d+)?)m)?(?:(\d+(?:\.\d+)?)s)?$")


def parse_duration(text: str, option: str = "--time-limit") -> float:
    """Seconds in ``text``: ``90m``, ``2h``, ``1h30m``, ``45s``, or a bare number of minutes."""
    t = text.strip().lower().replace(" ", "")
    try:
        seconds = float(t) * 60.0
    except ValueError:
        m = _DURATION.match(t)
        if not t or m is None or not any(m.groups()):
            raise CgxError(f"{option} {text!r}: expected a duration such as 90m, 2h, 1h30m, 45s "
                           "(a bare number is minutes)") from None
        h, mins, sec = (float(g) if g else 0.0 for g in m.groups())
        seconds = h * 3600 + mins * 60 + sec
    if not seconds > 0:
        raise CgxError(f"{option} {text!r}: must be more than 0")
    return seconds


def known_methods() -> list[str]:
    """The method presets of the learner (cgx.rl.methods.PRESETS)."""
    return list(PRESETS)


def default_build_train_cfg(method: str, profile: Any, overrides: dict, weights: Any = None) -> dict:
    return learner_train_cfg(method, profile, overrides or None, weights)


def plan_runs(base_raw: dict, source: str, *, tasks: list[str] | None, methods: list[str] | None,
              ablations: list[str] | None, seeds: list[int], profile: str | None, grid: list[str],
              runs_root: str | Path, build_train_cfg: Callable[..., dict] | None = None,
              known_tasks: list[str] | None = None, base: Config | None = None) -> list[RunSpec]:
    """Expand the selection into validated, hashed RunSpecs (nothing is written). ``base``: the
    typed config of ``base_raw`` where the caller has parsed it already. Each spec carries the
    typed config of its variant (:meth:`RunSpec.config`), parsed here once."""
    build = build_train_cfg or default_build_train_cfg
    base = base if base is not None else from_raw(base_raw, source)
    profile = profile or base.profile
    if profile not in base.profiles:
        raise ConfigError(source, "profile", profile, f"no such profile (known: {', '.join(base.profiles)})")
    all_tasks = list(known_tasks or registered_tasks(base))  # cgx's, entry points, tasks.<name>.factory
    tasks = list(tasks or base.tasks)
    for t in tasks:
        if t not in all_tasks:
            raise CgxError(f"unknown task {t!r} (known: {', '.join(all_tasks)}; a task of your own needs "
                           f"tasks.{t}.factory: 'module:function' in experiments.yaml)")
    valid_methods = known_methods()
    ablations = list(ablations or [])
    for a in ablations:
        if a not in base.ablations:
            known = ", ".join(base.ablations) or "none defined"
            raise CgxError(f"unknown ablation {a!r} (known: {known}; see experiments.yaml ablations:)")
    # With ablations, --method picks among the ablations' methods (no plain runs); without, the plain
    # methods (default: experiments.yaml's list).
    picked = list(methods or [])
    methods = [] if ablations else list(picked or base.methods)
    for m in picked + methods + [m for a in ablations for m in base.ablations[a].methods]:
        if m not in valid_methods:
            raise CgxError(f"unknown method {m!r} (known: {', '.join(valid_methods)})")
    points = grid_points(parse_grid(grid))

    # (method, ablation name or None, its overrides, the tasks it applies to)
    bases: list[tuple[str, str | None, dict, list[str]]] = [(m, None, {}, tasks) for m in methods]
    for a in ablations:
        ab = base.ablations[a]
        on = [t for t in tasks if not ab.tasks or t in ab.tasks] if tasks else list(ab.tasks)
        if ab.tasks and not on:
            raise CgxError(f"ablation {a!r} applies to tasks {', '.join(ab.tasks)}, none of {', '.join(tasks)}")
        ab_methods = [m for m in ab.methods if not picked or m in picked]
        if not ab_methods:
            raise CgxError(f"ablation {a!r} is for {', '.join(ab.methods)}, none of --method {', '.join(picked)}")
        bases.extend((m, a, dict(ab.set), on) for m in ab_methods)

    specs: list[RunSpec] = []
    seen: dict[tuple, str] = {}
    for method, ablation, ab_overrides, on_tasks in bases:
        for point, point_name in points:
            overrides = ab_overrides | point
            variant = ",".join(x for x in (ablation or "", point_name) if x)
            cfg_over, method_over = split_overrides(overrides)
            raw = apply_overrides(base_raw, cfg_over, file=f"ablations.{ablation}" if ablation else "--set")
            raw["profile"] = profile
            cfg = from_raw(raw, source)
            # absolute (not part of the hash): `cgx eval` / `cgx play` may run from another directory
            cfg.assets.out = raw.setdefault("assets", {})["out"] = str(Path(cfg.assets.out).resolve())
            prof = cfg.profiles[profile]
            try:
                train_cfg = build(method, prof, method_over, weights=cfg.weights)
            except (ConfigError, CgxError):
                raise
            except (KeyError, ValueError, TypeError) as err:
                where = f"ablation {ablation!r}" if ablation else "--set"
                raise CgxError(f"{where}: learner overrides {method_over!r} rejected: {err}") from None
            for task in on_tasks:
                check_factory(task, cfg)  # a factory path that does not import: one line, before anything is written
                spec_of(task, cfg.tasks.get(task))  # a term, param or value the task does not declare: one line, now
                ident = identity_dict(cfg, task, method, cfg_over | {f"method.{k}": v for k, v in method_over.items()},
                                      train_cfg)
                h = config_hash(ident)
                for seed in seeds:
                    # absolute: `cgx eval` / `cgx status` may run from another directory
                    run_dir = run_dir_for(Path(runs_root).resolve(), task, method, variant, seed)
                    if (h, seed) in seen:  # e.g. an ablation equal to a plain method run
                        continue
                    seen[(h, seed)] = str(run_dir)
                    specs.append(RunSpec(task=task, method=method, variant=variant, seed=seed, profile=profile,
                                         raw=raw, source=source, config_overrides=cfg_over,
                                         method_overrides=method_over, train_cfg=train_cfg, config_hash=h,
                                         run_dir=str(run_dir), total_updates=prof.updates).with_config(cfg))
    return specs
