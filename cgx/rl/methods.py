"""The five method presets and the rsl_rl train_cfg each one becomes.

The paper's PPO settings live here and its group weights and window in :mod:`cgx.contracts`, each
once; ``cgx methods`` prints them. A profile (cgx.config.ProfileConfig) changes budgets, sizes and the learner settings
the paper leaves open (initial action std, output-layer init, which multi-critic heads bootstrap at
every episode end), never a method's groups, critics or the shape of its schedule. The
weight-schedule window is stored as fractions of the run's own total updates, so the paper's
"5k to 10k updates" of its ~15k-update run (fractions 1/3 and 2/3) lands at the same relative place
in a 600-update CPU run. The numbers of the schedule (initial and final weights, window) default
to the paper's; experiments.yaml's ``weights:`` section may set others (``method_schedules``), and
the run's train_cfg, which its config hash covers, records what was used.
"""

from __future__ import annotations

import copy
from dataclasses import dataclass, field
from typing import Any, Mapping

from cgx.contracts import (FINAL_WEIGHTS, GROUP_NAMES, INITIAL_WEIGHTS, METHOD_GROUPS, PAPER_TOTAL_UPDATES,
                           PAPER_WINDOW_UPDATES, WINDOW_FRACTION, schedules)
from cgx.errors import CgxError

ALGORITHM_CLASS = "cgx.rl.multi_critic:MultiCriticPPO"

# --- the paper's numbers (the group weights and window: cgx.contracts) ------------------------

PPO_SETTINGS: dict[str, Any] = {
    # Paper, Table "PPO Parameters".
    "learning_rate": 1.0e-4,
    "gamma": 0.99,
    "lam": 0.95,
    "clip_param": 0.2,
    "desired_kl": 0.01,
    "schedule": "adaptive",
    "num_learning_epochs": 5,
    "num_mini_batches": 4,
    # Not in the paper: rsl_rl's defaults.
    "value_loss_coef": 1.0,
    "entropy_coef": 0.01,
    "max_grad_norm": 1.0,
    "use_clipped_value_loss": True,
    "optimizer": "adam",
}

MULTI_CRITIC_SETTINGS: dict[str, Any] = {
    # Per-head normalisation then the weighted sum (the paper); "raw" for the ablation.
    "advantage_mix": "normalised",
    # 0: plain normalisation as rsl_rl's (the paper does not say it uses a floor).
    "advantage_std_floor": 0.0,
    # Heads that bootstrap at every episode end, not only at time-outs (off: the paper's maths).
    "terminal_bootstrap_groups": [],
    # Scale of the actor's output layer at init (None: rsl_rl's init; see multi_critic.scale_output_layer).
    "actor_output_init_gain": None,
}

MULTI_CRITIC_MIXES = ("normalised", "raw")

NETWORKS = ("mlp", "lstm")
ACTIVATION = "elu"
INIT_STD = 1.0


@dataclass(frozen=True)
class MethodPreset:
    """One method: which reward groups, one critic or one head per group, and the weight schedules."""

    name: str
    description: str
    multi_critic: bool
    groups: tuple[str, ...]
    schedules: Mapping[str, dict] = field(default_factory=dict)

    def to_dict(self) -> dict[str, Any]:
        return {
            "name": self.name,
            "description": self.description,
            "multi_critic": self.multi_critic,
            "critic_heads": list(self.groups) if self.multi_critic else ["scalar"],
            "groups": list(self.groups),
            "schedules": copy.deepcopy(dict(self.schedules)),
        }


_DESCRIPTIONS = {
    "ppo": (False, "PPO, one critic; groups scalarised with fixed weights 0.75/0.10/0.15"),
    "ppo+ws": (False, "PPO, one critic; the weight schedule applied to the reward (moving target)"),
    "mc": (True, "Multi-Critic PPO, one head per group, fixed weights 0.75/0.10/0.15"),
    "mc+ws": (True, "Multi-Critic PPO + weight schedule (the paper's method)"),
    "mc+ws-noexp": (True, "as mc+ws without the exploration group (no contact guidance)"),
}

# The groups each method uses and the shape of its schedule are cgx.contracts' (the reports draw
# the presets' schedules too); the critic and the description are the learner's.
PRESETS: dict[str, MethodPreset] = {
    name: MethodPreset(name, description, multi_critic, METHOD_GROUPS[name], schedules.preset_schedules(name))
    for name, (multi_critic, description) in _DESCRIPTIONS.items()
}


def method_schedules(method: str, weights: Any = None) -> dict[str, dict]:
    """The group schedules of ``method`` built from ``weights`` (experiments.yaml's ``weights:``,
    a cgx.config.WeightsConfig; None: the paper's, which are the presets' own schedules).

    The method decides the *shape* (fixed at the initial weights, or linear from initial to final
    over the window) and which groups it uses; the numbers come from ``weights``.
    """
    get_preset(method)
    return schedules.preset_schedules(method, weights)


def get_preset(method: str) -> MethodPreset:
    if method not in PRESETS:
        raise CgxError(f"unknown method {method!r} (known: {', '.join(PRESETS)})")
    return PRESETS[method]


def group_weights(method: str, update: float, total_updates: int) -> list[float]:
    """The weights of (task, exploration, regularisation) at ``update`` of a ``total_updates`` run.

    A group the method does not use has weight 0.
    """
    get_preset(method)  # an unknown method: the error that names the presets
    return schedules.preset_weights(method, update, total_updates)


def network_cfgs(profile: Any) -> tuple[dict, dict]:
    """(actor, critic) model configs for rsl_rl from a profile's network settings.

    ``lstm``: the paper's LSTM(256) + MLP [256, 128, 64] ELU (sizes from the profile); ``mlp``: the
    MLP alone (CPU profiles). The critic has the same trunk; its H heads are the last layer's
    outputs (set by MultiCriticPPO). The actor's output is a Gaussian with a learned std.
    """
    if profile.network not in NETWORKS:
        raise CgxError(f"profile network = {profile.network!r}: must be one of {', '.join(NETWORKS)}")
    base: dict[str, Any] = {"hidden_dims": list(profile.hidden_dims), "activation": ACTIVATION, "obs_normalization": True}
    if profile.network == "lstm":
        base.update({"class_name": "rsl_rl.models:RNNModel", "rnn_type": "lstm",
                     "rnn_hidden_dim": int(profile.rnn_hidden_dim), "rnn_num_layers": 1})
    else:
        base["class_name"] = "rsl_rl.models:MLPModel"
    actor = dict(base, distribution_cfg={"class_name": "rsl_rl.modules:GaussianDistribution",
                                         "init_std": float(getattr(profile, "init_std", INIT_STD)),
                                         "std_type": "scalar"})
    std_range = getattr(profile, "std_range", None)
    if std_range is not None:  # only when set, so runs without it keep their train_cfg (and hash)
        actor["distribution_cfg"]["std_range"] = [float(x) for x in std_range]
    critic = dict(base)
    return actor, critic


# rsl_rl's logger settings: chosen per machine (cgx.config.LoggingConfig), never part of a run
LOGGING_KEYS = ("logger", "wandb_project", "neptune_project")


def with_logger(train_cfg: Mapping[str, Any], logger: str, project: str | None = None) -> dict:
    """A copy of ``train_cfg`` for the runner that trains it, writing its logs with ``logger``
    (tensorboard, wandb or neptune; ``project``: the W&B or Neptune project)."""
    cfg = copy.deepcopy(dict(train_cfg))
    cfg["logger"] = logger
    if project is not None and logger in ("wandb", "neptune"):
        cfg[f"{logger}_project"] = project
    return cfg


def build_train_cfg(method: str, profile: Any, overrides: Mapping[str, Any] | None = None,
                    weights: Any = None) -> dict:
    """The complete rsl_rl ``OnPolicyRunner`` train_cfg for ``method`` under ``profile``.

    ``profile`` is a :class:`cgx.config.ProfileConfig`; ``weights`` a :class:`cgx.config.WeightsConfig`
    (None: the paper's group weights and window). ``overrides`` maps dotted keys of this
    dict to values (``{"algorithm.advantage_mix": "raw"}``, as an ablation's ``set``); a key of
    the algorithm may drop the ``algorithm.`` prefix (``{"advantage_mix": "raw"}``). A key that
    does not exist is an error, so a typo cannot pass silently.
    """
    preset = get_preset(method)
    actor, critic = network_cfgs(profile)
    algorithm = {
        "class_name": ALGORITHM_CLASS,
        **PPO_SETTINGS,
        "learning_rate": float(profile.learning_rate),
        "normalize_advantage_per_mini_batch": False,
        "multi_critic": preset.multi_critic,
        "groups": list(preset.groups),
        "group_schedules": method_schedules(method, weights),
        "total_updates": int(profile.updates),
        **MULTI_CRITIC_SETTINGS,
    }
    # Profile settings the paper leaves open (cgx.config.ProfileConfig).
    gain = getattr(profile, "actor_output_init_gain", None)
    if gain is not None:
        algorithm["actor_output_init_gain"] = float(gain)
    std_schedule = getattr(profile, "std_schedule", None)
    if std_schedule is not None:  # only when set (train_cfg and hash of other runs unchanged)
        algorithm["std_schedule"] = dict(std_schedule)
    if preset.multi_critic:  # a scalar critic has no per-group head to bootstrap
        algorithm["terminal_bootstrap_groups"] = [g for g in getattr(profile, "terminal_bootstrap_groups", [])
                                                  if g in preset.groups]
    cfg: dict[str, Any] = {
        "num_steps_per_env": int(profile.num_steps_per_env),
        "max_iterations": int(profile.updates),
        "save_interval": int(profile.save_interval),
        "obs_groups": {"actor": ["policy"], "critic": ["critic"]},
        "algorithm": algorithm,
        "actor": actor,
        "critic": critic,
        "logger": "tensorboard",  # as every run was hashed; the runner gets the configured one (with_logger)
        "check_for_nan": True,
        "torch_compile_mode": None,
        "method": method,
    }
    for key, value in (overrides or {}).items():
        _set_dotted(cfg, key, value)
    _validate(cfg)
    return cfg


def _set_dotted(cfg: dict, key: str, value: Any) -> None:
    parts = key.split(".")
    if parts[0] in LOGGING_KEYS:
        raise CgxError(f"override {key} = {value!r}: the logger does not change a run's numbers, so it is no "
                       f"variant; choose it for every run with the global `cgx --set logging.logger={value} run ...`")
    # Short form for the algorithm's own keys: "advantage_mix" means "algorithm.advantage_mix".
    if parts[0] not in cfg and parts[0] in cfg["algorithm"]:
        parts = ["algorithm", *parts]
    node: Any = cfg
    for i, part in enumerate(parts):
        if not isinstance(node, dict) or part not in node:
            where = ".".join(parts[:i]) or "<train cfg>"
            known = ", ".join(sorted(node)) if isinstance(node, dict) else "not a mapping"
            raise CgxError(f"override {key} = {value!r}: no key {part!r} under {where} (known: {known})")
        if i == len(parts) - 1:
            node[part] = copy.deepcopy(value)
        else:
            node = node[part]


def _validate(cfg: dict) -> None:
    alg = cfg["algorithm"]
    groups = alg["groups"]
    for g in groups:
        if g not in GROUP_NAMES:
            raise CgxError(f"algorithm.groups: {g!r} is not a reward group (known: {', '.join(GROUP_NAMES)})")
    if set(alg["group_schedules"]) != set(groups):
        raise CgxError(f"algorithm.group_schedules: keys {sorted(alg['group_schedules'])} must match groups {groups}")
    for g, spec in alg["group_schedules"].items():
        schedules.validate(spec, f"algorithm.group_schedules.{g}")
    if alg["advantage_mix"] not in MULTI_CRITIC_MIXES:
        raise CgxError(f"algorithm.advantage_mix = {alg['advantage_mix']!r}: must be one of {', '.join(MULTI_CRITIC_MIXES)}")


def describe(weights: Any = None) -> dict[str, Any]:
    """Everything ``cgx methods --json`` prints: presets, PPO settings, networks, the window.

    ``weights`` (experiments.yaml's ``weights:``): the presets' schedules built from them; the
    paper's numbers stay under ``initial_weights`` / ``final_weights`` / ``window``."""
    presets = {name: p.to_dict() | {"schedules": method_schedules(name, weights)} for name, p in PRESETS.items()}
    return {
        "groups": list(GROUP_NAMES),
        "initial_weights": dict(INITIAL_WEIGHTS),
        "final_weights": dict(FINAL_WEIGHTS),
        "window": {"paper_updates": list(PAPER_WINDOW_UPDATES), "paper_total_updates": PAPER_TOTAL_UPDATES,
                   "fraction_of_run": list(WINDOW_FRACTION)},
        "ppo": dict(PPO_SETTINGS),
        "multi_critic": dict(MULTI_CRITIC_SETTINGS),
        "networks": {
            "lstm": "actor/critic: LSTM(rnn_hidden_dim) + MLP(hidden_dims) ELU; actor Gaussian; critic heads at the last layer",
            "mlp": "actor/critic: MLP(hidden_dims) ELU; actor Gaussian; critic heads at the last layer",
        },
        "presets": presets,
        "configured_weights": _configured(weights),
    }


def _configured(weights: Any) -> dict[str, Any] | None:
    """The resolved (initial, final, window) when ``weights`` differs from the paper's, else None."""
    initial, final, window = schedules.resolve_weights(weights)
    if (initial, final, window) == (dict(INITIAL_WEIGHTS), dict(FINAL_WEIGHTS), WINDOW_FRACTION):
        return None
    return {"initial": initial, "final": final, "window": list(window)}
