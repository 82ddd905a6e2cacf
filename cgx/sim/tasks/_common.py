"""Shared env construction for the MuJoCo tasks: config + asset sets -> :class:`CgxVecEnv`."""

from __future__ import annotations

from dataclasses import dataclass, fields
from pathlib import Path
from typing import Any, Callable

from cgx.assets.library import load_set
from cgx.errors import CgxError
from cgx.sim.tasks.spec import declared_spec, resolve
from cgx.sim.vec_env import CgxVecEnv, ObjectVariant


def load_objects(root: Path, sets: list[str], names: list[str] | None = None):
    """ObjectVariants of the named asset sets (optionally only the named objects)."""
    out = []
    for s in sets:
        out += [ObjectVariant.from_asset(a) for a in load_set(root, s)]
    if names:
        known = {o.name for o in out}
        missing = [n for n in names if n not in known]
        if missing:
            raise CgxError(f"objects {missing} not in asset sets {sets} under {root}")
        out = [o for o in out if o.name in set(names)]
    if not out:
        raise CgxError(f"no objects in asset sets {sets} under {root}")
    return out


@dataclass(frozen=True)
class EnvOptions:
    """How to build a task's env beyond its config: the keyword arguments of every task's
    ``make_env`` (and of :func:`cgx.sim.tasks.make_env`)."""

    assets_root: Path | str | None = None  # default: config.assets.out
    episode_length_s: float | None = None  # override of the task's
    objects: list[str] | None = None  # only these object names
    sim_threads: int | None = None  # default: the active profile's
    object_variants: list | None = None  # a ready list of ObjectVariant, bypassing the asset library (tests)
    obs_history: int | None = None  # default: the active profile's
    backend: str | None = None  # the physics backend (default: the active profile's)

    @classmethod
    def of(cls, task: str, kwargs: dict[str, Any]) -> "EnvOptions":
        unknown = sorted(set(kwargs) - {f.name for f in fields(cls)})
        if unknown:
            raise CgxError(f"task {task}: no env option {unknown[0]!r} (known: {', '.join(f.name for f in fields(cls))})")
        return cls(**kwargs)


def build_env(task: str, spec_fn: Callable, config: Any, num_envs: int, seed: int, device: str = "cpu", *,
              default_sets: list[str], options: EnvOptions = EnvOptions()):
    """Build a task's env: its spec (``spec_fn()``) with the config's changes to it
    (:func:`cgx.sim.tasks.spec.resolve`), over the objects of its asset sets (``default_sets``
    unless the config names others)."""
    tcfg = config.tasks.get(task) if config is not None else None
    spec = resolve(spec_fn(), tcfg, f"tasks.{task}")
    object_variants = options.object_variants
    if object_variants is None:
        sets = list(tcfg.sets) if tcfg is not None and tcfg.sets else default_sets
        root = Path(options.assets_root if options.assets_root is not None else config.assets.out)
        object_variants = load_objects(root, sets, options.objects)
    prof = config.profiles.get(config.profile) if config is not None else None
    sim_threads = options.sim_threads
    if sim_threads is None:
        sim_threads = prof.sim_threads if prof is not None else 1
    obs_history = options.obs_history
    if obs_history is None:  # the actor's input is part of the run, so eval and playback get it too
        obs_history = getattr(prof, "obs_history", None) or 1
    backend = options.backend or (prof.backend if prof is not None else "rollout")
    return CgxVecEnv(spec, object_variants, num_envs, seed=seed, device=device, sim_threads=sim_threads,
                     episode_length_s=options.episode_length_s, obs_history=obs_history, backend=backend)


def make_declared_env(config, num_envs: int, seed: int, device: str = "cpu", *, task: str, **options):
    """The env of a task declared by ``tasks.<task>.spec`` (a function returning a TaskSpec): cgx's
    MuJoCo env over the task's asset sets (``options``: :class:`EnvOptions`)."""
    tcfg = config.tasks[task]
    return build_env(task, lambda: declared_spec(task, tcfg), config, num_envs, seed, device,
                     default_sets=list(tcfg.sets), options=EnvOptions.of(task, options))
