"""What a run *is*: its spec, its config hash, its folder, and the code it ran with.

Why a hash of the resolved settings rather than of the whole experiments.yaml: editing one task's
settings must not make every other task's finished runs look new. The hash covers exactly what
changes a run's numbers: the task and its settings, the asset sets it draws from and the contact
candidates, the profile's budgets and sizes (not thread counts, which are an execution detail the
executor sets), the method, the variant's overrides and the full learner config that
``cgx.rl.methods.build_train_cfg`` produced (so a change to a preset changes the hash too).
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import re
import subprocess
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from cgx.assets.library import without_none
from cgx.config import Config, from_raw
from cgx.errors import CgxError

# Profile fields that do not define the experiment: how fast it goes (threads), how often it
# checkpoints, how many evaluation episodes follow. Changing them must not force a retrain. One
# caveat: torch splits its float sums by thread count, so torch_threads moves the learner's last
# bits (one mc+ws update on 512 envs: parameters differ by up to 4e-8 between 1 and 2 threads) and
# a run repeats bit for bit only at the torch_threads its config.yaml records. sim_threads does
# not change the physics (tests/sim: 1 and 2 MuJoCo threads give identical rollouts).
EXECUTION_ONLY = ("torch_threads", "sim_threads", "save_interval", "eval_episodes", "device")
# Profile and task fields added after runs were stored: unset (None), they are left out of the hash,
# so a finished run keeps its identity.
ADDED_OPTIONAL = ("std_range", "contact_sharp_std", "std_schedule", "obs_history", "object_speed_cap", "substeps",
                  "base_contact", "base_contact_penalty", "rewards", "observations", "terminations", "events",
                  "outcome_rules", "sim", "factory", "spec")
# Profile fields added after runs were stored, with a default every stored run had: at that
# default they are left out of the hash.
ADDED_DEFAULTS = {"backend": "rollout"}
# Task fields whose unset value became None ("the task's own") after runs were stored, every one of
# which set them: unset, they are left out of the task's part of the hash (a profile's
# episode_length_s is another field, hashed as before).
TASK_OWN_DEFAULTS = ("episode_length_s", "goal_radius")


@dataclass
class RunSpec:
    """Everything a worker process needs to train and evaluate one run (picklable, JSON-able)."""

    task: str
    method: str
    variant: str
    seed: int
    profile: str
    raw: dict  # the resolved experiments.yaml tree (variant's config overrides applied)
    source: str  # the file it came from (for error messages)
    config_overrides: dict = field(default_factory=dict)  # the variant's config keys (already in raw)
    method_overrides: dict = field(default_factory=dict)  # the variant's ``method.*`` keys, prefix dropped
    train_cfg: dict = field(default_factory=dict)
    config_hash: str = ""
    run_dir: str = ""
    total_updates: int = 0
    run_id: int | None = None
    git_commit: str | None = None
    git_dirty: bool | None = None

    @property
    def key(self) -> str:
        parts = [self.task, self.method] + ([self.variant] if self.variant else []) + [f"seed{self.seed}"]
        return "/".join(parts)

    def config(self) -> Config:
        """The typed config of ``raw``, parsed once (kept outside the fields: a worker gets the raw
        tree in the spec's JSON and parses it there)."""
        cfg = self.__dict__.get("_config")
        if cfg is None:
            cfg = self.__dict__["_config"] = from_raw(self.raw, self.source)
        return cfg

    def with_config(self, cfg: Config) -> "RunSpec":
        """This spec with ``cfg`` as its parsed config (``cfg`` must be ``raw`` parsed)."""
        self.__dict__["_config"] = cfg
        return self

    def identity(self) -> dict:
        """The part of the run that its hash covers (see module docstring)."""
        cfg = self.config()
        return identity_dict(cfg, self.task, self.method, self.variant_overrides(), self.train_cfg)

    def variant_overrides(self) -> dict:
        return dict(self.config_overrides) | {f"method.{k}": v for k, v in self.method_overrides.items()}

    def to_json(self) -> dict:
        return dataclasses.asdict(self)

    @classmethod
    def from_json(cls, data: dict) -> "RunSpec":
        return cls(**data)


def store_config(spec: RunSpec) -> dict:
    """What ``runs.config_json`` holds: enough to rebuild the env and the learner anywhere."""
    return {"raw": spec.raw, "source": spec.source, "overrides": spec.variant_overrides(),
            "train_cfg": spec.train_cfg}


def identity_dict(cfg: Config, task: str, method: str, overrides: dict, train_cfg: dict) -> dict:
    d = cfg.to_dict()
    task_cfg = {k: v for k, v in d["tasks"].get(task, {}).items()
                if not (k in ADDED_OPTIONAL + TASK_OWN_DEFAULTS and v is None)}
    profile = {k: v for k, v in d["profiles"][cfg.profile].items()
               if k not in EXECUTION_ONLY and not (k in ADDED_OPTIONAL and v is None)
               and not (k in ADDED_DEFAULTS and v == ADDED_DEFAULTS[k])}
    return {
        "task": task,
        "task_cfg": task_cfg,
        "assets": {"contacts": d["assets"]["contacts"],
                   "sets": {s: _set_identity(d, cfg.assets.out, s) for s in sorted(task_cfg.get("sets", []))}},
        "profile": cfg.profile,
        "profile_cfg": profile,
        "method": method,
        "overrides": overrides,
        "train_cfg": {k: v for k, v in train_cfg.items() if k not in EXECUTION_ONLY},  # rsl_rl's save_interval
    }


def _set_identity(d: dict, assets_out: str, name: str) -> Any:
    """A generated set is known by its generator config (generation is deterministic, so this holds
    before the set is built); an imported set by the object hashes in its manifest on disk."""
    key = name.replace("-", "_")
    if key in d["assets"]["sets"]:
        return without_none(d["assets"]["sets"][key])  # an unset optional key hashes as before it existed
    manifest = Path(assets_out) / name / "manifest.json"
    if not manifest.exists():
        raise CgxError(f"asset set {name!r}: not a generated set and no {manifest} (import it with `cgx assets import`)")
    objects = json.loads(manifest.read_text()).get("objects", [])
    return {"imported": sorted((o["name"], o["hash"]) for o in objects)}


def canonical_json(data: Any) -> str:
    return json.dumps(data, sort_keys=True, separators=(",", ":"), default=str)


def config_hash(identity: dict) -> str:
    """16 hex digits of sha256 over the canonical JSON of ``identity``."""
    return hashlib.sha256(canonical_json(identity).encode()).hexdigest()[:16]


_UNSAFE = re.compile(r"[^A-Za-z0-9._=+,@-]+")


def safe_name(text: str) -> str:
    """A folder-safe rendering of a variant name (``a.b=[1,2]`` -> ``a.b=_1,2_``)."""
    return _UNSAFE.sub("_", text).strip("_") or "_"


def run_dir_for(runs_root: str | Path, task: str, method: str, variant: str, seed: int) -> Path:
    """``<runs>/<task>/<method>[/<variant>]/seed<k>``."""
    p = Path(runs_root) / task / safe_name(method)
    if variant:
        p = p / safe_name(variant)
    return p / f"seed{seed}"


def git_info(path: str | Path | None = None) -> tuple[str | None, bool | None]:
    """(commit, dirty) of the git repository holding cgx's source, or (None, None) outside git."""
    where = Path(path) if path else Path(__file__).resolve().parent
    try:
        commit = subprocess.run(["git", "rev-parse", "HEAD"], cwd=where, capture_output=True, text=True,
                                timeout=10, check=True).stdout.strip()
        status = subprocess.run(["git", "status", "--porcelain", "--untracked-files=no"], cwd=where,
                                capture_output=True, text=True, timeout=10, check=True).stdout
    except (OSError, subprocess.SubprocessError):
        return None, None
    return commit or None, bool(status.strip())
