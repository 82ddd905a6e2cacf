"""Shared env construction for the MuJoCo tasks: config + asset sets -> :class:`CgxVecEnv`."""

from __future__ import annotations

from pathlib import Path
from typing import Any, Callable

from cgx.errors import CgxError


def load_objects(root: Path, sets: list[str], names: list[str] | None = None):
    """ObjectVariants of the named asset sets (optionally only the named objects)."""
    from cgx.assets.library import load_set
    from cgx.sim.vec_env import ObjectVariant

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


def build_env(task: str, spec_fn: Callable, config: Any, num_envs: int, seed: int, device: str = "cpu", *,
              default_sets: list[str], assets_root: Path | str | None = None, episode_length_s: float | None = None,
              objects: list[str] | None = None, sim_threads: int | None = None, object_variants: list | None = None):
    """Build a task's env.

    kwargs: ``assets_root`` (default ``config.assets.out``), ``episode_length_s`` (override),
    ``objects`` (restrict to these object names), ``sim_threads`` (default: the active profile's
    ``sim_threads``), ``object_variants`` (a ready list of ObjectVariant, bypassing the asset library:
    tests).
    """
    from cgx.sim.vec_env import CgxVecEnv

    tcfg = config.tasks.get(task) if config is not None else None
    spec = spec_fn(tcfg)
    if object_variants is None:
        sets = list(tcfg.sets) if tcfg is not None and tcfg.sets else default_sets
        root = Path(assets_root if assets_root is not None else config.assets.out)
        object_variants = load_objects(root, sets, objects)
    if sim_threads is None:
        prof = config.profiles.get(config.profile) if config is not None else None
        sim_threads = prof.sim_threads if prof is not None else 1
    return CgxVecEnv(spec, object_variants, num_envs, seed=seed, device=device, sim_threads=sim_threads,
                     episode_length_s=episode_length_s)
