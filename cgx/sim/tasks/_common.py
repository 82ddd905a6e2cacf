"""Shared env construction for the MuJoCo tasks: config + asset sets -> :class:`CgxVecEnv`."""

from __future__ import annotations

from dataclasses import dataclass, fields
from pathlib import Path
from typing import Any, Callable

from cgx.assets.library import load_set
from cgx.errors import CgxError
from cgx.sim import scene as S
from cgx.sim.mdp import rewards as R
from cgx.sim.vec_env import CgxVecEnv, ObjectVariant, RewardTerm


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


def apply_task_options(spec, tcfg):
    """The experiments.yaml task options on top of the task file's spec (``tcfg``: a TaskConfig).

    ``friction`` replaces the object friction range; ``position_tracking: relative`` switches the
    object position term to its relative form; ``failure_penalty`` > 0 adds the task-group term
    ``failure_termination`` worth -penalty on the failing step (weight -penalty / dt, as every term
    is scaled by dt); ``robot_start: behind`` starts the robot on the object's far side from the goal;
    ``contact_sharp_std`` adds a sharp exploration kernel to the broad one; ``object_speed_cap``
    replaces the velocity term's clip (1 m/s in the task files); ``substeps`` sets the physics steps
    per control step (the time step is the control dt / substeps); ``base_contact: penalise`` lets
    an episode go on after base-object contact and adds the regularisation-group term
    ``base_contact`` worth -``base_contact_penalty`` (1.0 unset) on every contact step.
    Why these are options and not the defaults: reports/tuning.md.
    """
    if tcfg is None:
        return spec
    if tcfg.friction is not None:
        lo, hi = (float(x) for x in tcfg.friction)
        spec.friction_range = (lo, hi)
    if tcfg.position_tracking == "relative":
        for t in spec.rewards:
            if t.name == "object_position_tracking":
                t.params = dict(t.params, relative=True)
    if tcfg.robot_start == "behind":
        spec.robot_behind_deg = float(tcfg.robot_start_deg)
    if tcfg.contact_sharp_std is not None:
        for t in spec.rewards:
            if t.name == "ee_contact_tracking":
                t.params = dict(t.params, sharp_std=float(tcfg.contact_sharp_std))
    if tcfg.object_speed_cap is not None:
        for t in spec.rewards:
            if t.name == "object_velocity_to_goal":
                t.params = dict(t.params, max_speed=float(tcfg.object_speed_cap))
    if tcfg.substeps is not None:
        spec.substeps = int(tcfg.substeps)
    if tcfg.base_contact == "penalise":
        spec.terminate_on_contact = False
        penalty = 1.0 if tcfg.base_contact_penalty is None else float(tcfg.base_contact_penalty)
        spec.rewards = [*spec.rewards, RewardTerm("base_contact", R.base_contact, -penalty / S.CONTROL_DT,
                                                  "regularisation")]
    if tcfg.failure_penalty:
        spec.rewards = [*spec.rewards, RewardTerm("failure_termination", R.failure_termination,
                                                  -float(tcfg.failure_penalty) / S.CONTROL_DT, "task")]
    return spec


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

    @classmethod
    def of(cls, task: str, kwargs: dict[str, Any]) -> "EnvOptions":
        unknown = sorted(set(kwargs) - {f.name for f in fields(cls)})
        if unknown:
            raise CgxError(f"task {task}: no env option {unknown[0]!r} (known: {', '.join(f.name for f in fields(cls))})")
        return cls(**kwargs)


def build_env(task: str, spec_fn: Callable, config: Any, num_envs: int, seed: int, device: str = "cpu", *,
              default_sets: list[str], options: EnvOptions = EnvOptions()):
    """Build a task's env: its spec (``spec_fn``) with the config's task options, over the objects
    of its asset sets (``default_sets`` unless the config names others)."""
    tcfg = config.tasks.get(task) if config is not None else None
    spec = apply_task_options(spec_fn(tcfg), tcfg)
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
    return CgxVecEnv(spec, object_variants, num_envs, seed=seed, device=device, sim_threads=sim_threads,
                     episode_length_s=options.episode_length_s, obs_history=obs_history)
