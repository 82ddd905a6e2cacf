"""experiments.yaml -> typed, validated config.

Every section of experiments.yaml is a dataclass below. Loading is strict: an unknown key, a value
of the wrong type or a value out of range raises :class:`ConfigError`, whose message is one line
naming the file, the dotted key and the bad value. The CLI turns it into exit code 2.

Overrides (``--set a.b=c``) are applied to the raw YAML tree before validation, so they are checked
exactly like values written in the file. The value is parsed as YAML (``--set profiles.cpu.updates=300``
gives an int, ``--set x=[1,2]`` a list).
"""

from __future__ import annotations

import copy
import dataclasses
import types
import typing
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Literal, Union, get_args, get_origin

import yaml

from cgx.contracts import GROUP_NAMES, schedules
from cgx.errors import CgxError

DEFAULT_CONFIG = "experiments.yaml"

Range = tuple[float, float]
"""A closed interval [lo, hi], written in YAML as a two-element list."""


class ConfigError(Exception):
    """A bad experiments.yaml or override; ``str(err)`` is the one line shown to the user."""

    def __init__(self, file: str | Path, key: str, value: Any, reason: str):
        self.file, self.key, self.value, self.reason = str(file), key, value, reason
        shown = repr(value) if not isinstance(value, _Missing) else "<missing>"
        super().__init__(f"{self.file}: {key or '<top>'} = {shown}: {reason}")


class _Missing:
    pass


# ---------------------------------------------------------------------------------------------
# Sections
# ---------------------------------------------------------------------------------------------


@dataclass
class BoxSetConfig:
    """Boxes for box pushing: sizes (edge lengths, m) and masses sampled uniformly."""

    count: int = 8
    seed: int = 0
    size_x: Range = (0.30, 0.50)
    size_y: Range = (0.30, 0.50)
    size_z: Range = (0.30, 0.50)
    mass: Range = (2.0, 4.0)
    friction: float = 0.8
    contact_height_band: Range | None = None
    """This set's contact-candidate height band (m); None: ``assets.contacts.height_band``."""


@dataclass
class ChairRanges:
    """The paper's procedural chair ranges (metres)."""

    height: Range = (0.70, 1.10)
    seat_height: Range = (0.35, 0.55)
    seat_width: Range = (0.40, 0.60)
    seat_depth: Range = (0.40, 0.60)
    seat_thickness: Range = (0.02, 0.05)
    backrest_thickness: Range = (0.02, 0.05)
    leg_section: Range = (0.03, 0.06)


@dataclass
class ProceduralChairSetConfig:
    count: int = 100
    seed: int = 1
    ranges: ChairRanges = field(default_factory=ChairRanges)
    mass: Range = (2.0, 4.0)
    friction: float = 0.8
    contact_height_band: Range | None = None
    """This set's contact-candidate height band (m); None: ``assets.contacts.height_band``."""


@dataclass
class IkeaStyleSetConfig:
    """IKEA-style parametric furniture; ``count`` objects spread over the four families."""

    count: int = 15
    seed: int = 2
    families: list[str] = field(default_factory=lambda: ["adde", "sandsberg", "vihals", "lovbacken"])
    mass: Range = (2.0, 4.0)
    friction: float = 0.8
    contact_height_band: Range | None = None
    """This set's contact-candidate height band (m); None: ``assets.contacts.height_band``."""


@dataclass
class DishwasherSetConfig:
    count: int = 1
    seed: int = 3
    door_stiffness: float = 15.0  # N m/rad; must beat the door's gravity torque (> ~7.4 for 3 kg)
    door_damping: float = 2.0  # N m s/rad
    door_preload: float = 0.2  # rad: springref = -preload keeps the shut door against its limit
    door_mass: float = 3.0  # kg
    friction: float = 0.8
    contact_height_band: Range | None = None
    """This set's contact-candidate height band (m); None: ``assets.contacts.height_band``."""


@dataclass
class ContactsConfig:
    """Contact candidate generation (see cgx.assets.contacts)."""

    count: int = 25
    seed: int = 0
    height_band: Range = (0.15, 1.0)  # the hook-height penalty starts below 0.15 m
    antipodal_samples: int = 4000
    friction_coefficient: float = 0.5
    width: Range = (0.01, 0.08)
    free_space: float = 0.03  # m of clearance along the normal (room for the hook)
    # "grasp": the general candidate algorithm (boxes: visible faces); "uniform": uniform samples
    # on the visible surface for every object (the paper's naive baseline, for the ablation)
    source: Literal["grasp", "uniform"] = "grasp"


@dataclass
class AssetSetsConfig:
    boxes: BoxSetConfig = field(default_factory=BoxSetConfig)
    chairs_procedural: ProceduralChairSetConfig = field(default_factory=ProceduralChairSetConfig)
    chairs_ikea_style: IkeaStyleSetConfig = field(default_factory=IkeaStyleSetConfig)
    dishwasher: DishwasherSetConfig = field(default_factory=DishwasherSetConfig)


@dataclass
class AssetsConfig:
    out: str = "assets"
    sets: AssetSetsConfig = field(default_factory=AssetSetsConfig)
    contacts: ContactsConfig = field(default_factory=ContactsConfig)


@dataclass
class TaskConfig:
    """Which asset sets a task draws its objects from, and changes to the task's declared terms.

    ``rewards``, ``observations``, ``terminations``, ``events``, ``outcome_rules`` and ``sim`` change
    the task file's declaration by path (``rewards.<term>.weight | group | params.<p>``,
    ``observations.<group>.<term>.enabled``, ``terminations.<term>.enabled | params.<p>``,
    ``events.<term>.params.<p>``, ``outcome_rules.<p>``, ``sim.<p>``); they are checked against the
    task's own terms when its env is built or a run is planned (cgx.sim.tasks.spec;
    ``cgx config --task NAME`` prints the result). ``episode_length_s``, ``goal_radius`` and the
    options after them are shorthands for such paths (cgx.sim.tasks.spec.SHORTHANDS), kept
    because stored runs were configured with them.
    """

    sets: list[str] = field(default_factory=list)
    episode_length_s: float | None = None
    """Seconds an episode lasts (None: the task's own; cgx's box and chair tasks 20, the dishwasher 10)."""
    goal_radius: float | None = None
    """Goals are uniform in a disk of this radius (m) around the object (None: the task's own, 2.0)."""
    friction: Range | None = None
    """Object friction range [lo, hi] sampled at reset (None: the task file's, the paper's [0.2, 1.5])."""
    position_tracking: Literal["absolute", "relative"] = "absolute"
    """``absolute``: 1 - tanh(d / std), positive every step (the paper's term, an alive bonus under
    terminations); ``relative``: tanh(d0 / std) - tanh(d / std), zero until the object moves."""
    failure_penalty: float = 0.0
    """Task-group reward on the step an episode fails (collision, terminating tipover): -penalty."""
    robot_start: Literal["around", "behind"] = "around"
    """``around``: the robot starts at any bearing from the object; ``behind``: on the object's far
    side from the goal, within +-``robot_start_deg``, so pushing straight ahead moves it to the goal."""
    robot_start_deg: float = 45.0
    contact_sharp_std: float | None = None
    """Exploration kernel: None, exp(-d / 0.5) (the task file's); a length (m), the mean of that and
    exp(-d / contact_sharp_std), so that the candidates themselves, not their centre, are where the
    reward peaks (see cgx.sim.mdp.rewards.ee_contact_tracking)."""
    object_speed_cap: float | None = None
    """Speed (m/s) above which the object velocity term stops paying (None: the task file's 1.0).
    The paper does not give the clip; a lower one stops paying for shoving the object fast."""
    substeps: int | None = None
    """Physics steps per 0.02 s control step (None: 4, a 0.005 s time step). The control rate, the
    episode length in steps and every reward's dt stay as they are; 2 (0.01 s) costs about half the
    physics (benchmarks/policy_physics.py --options) and is a different simulation."""
    base_contact: Literal["terminate", "penalise"] | None = None
    """What base-object contact does (None: ``terminate``, the episode ends as ``collision``).
    ``penalise``: the episode goes on and every contact step costs ``base_contact_penalty`` in the
    regularisation group. The outcome is ``collision`` either way, so success stays arm-only."""
    base_contact_penalty: float | None = None
    """Regularisation-group reward per base-object contact step under ``penalise``: -penalty (None:
    1.0, twice the most the task group pays in a step, so pushing with the base never pays)."""
    rewards: dict[str, Any] | None = None
    """Per reward term: ``weight`` (0: off), ``group``, ``params`` (the term function's keywords)."""
    observations: dict[str, Any] | None = None
    """Per observation group (``policy``, ``critic``) and term: ``enabled``."""
    terminations: dict[str, Any] | None = None
    """Per termination (``base_contact``, ``object_tipped``): ``enabled``, ``params``."""
    events: dict[str, Any] | None = None
    """Per event (``reset_object``, ``reset_robot``, ``randomize_friction``, ``randomize_mass``): ``params``."""
    outcome_rules: dict[str, Any] | None = None
    """Outcome rules: ``success_radius``, ``min_displacement``, ``joint_limit_fraction``."""
    sim: dict[str, Any] | None = None
    """``episode_length_s``, ``substeps``, ``floor_friction``."""
    factory: str | None = None
    """A ``"module:attr"`` path to the env factory of a task cgx does not ship (``mypkg.tasks:make_env``),
    imported when its env is built or a run is planned; None: cgx's own task of this name, or a
    ``cgx.tasks`` entry point. A task with a factory needs no asset sets."""
    spec: str | None = None
    """A ``"module:function"`` path to a function returning a ``cgx.sim.tasks.spec.TaskSpec``: a
    MuJoCo task of one's own, declared as data (its terms, events, rules) and run by cgx's env over
    the objects of ``sets`` (e.g. meshes brought in with ``cgx assets import``)."""


@dataclass
class ProfileConfig:
    """Budgets, sizes and the learner settings the paper leaves open (init, terminal bootstrap).

    A profile never changes a method's defining parts: its groups, critics and the shape of its
    weight schedule (the numbers are experiments.yaml's ``weights:``)."""

    num_envs: int = 256
    num_steps_per_env: int = 24
    updates: int = 500
    network: Literal["mlp", "lstm"] = "mlp"
    hidden_dims: list[int] = field(default_factory=lambda: [256, 128, 64])
    rnn_hidden_dim: int = 256
    learning_rate: float = 1e-4
    episode_length_s: float | None = None
    save_interval: int = 50
    eval_episodes: int = 100
    torch_threads: int = 1
    sim_threads: int = 1
    init_std: float = 1.0
    """Initial action std of the Gaussian actor (rsl_rl's 1.0; not a paper number)."""
    std_range: list[float] | None = None
    """[min, max] the actor's action std is clamped to (rsl_rl's GaussianDistribution.std_range; None:
    unclamped). Why: with the entropy bonus the std grows once the task head leads, and training
    success falls with it (reports/tuning.md)."""
    std_schedule: dict[str, Any] | None = None
    """The actor's action std as a schedule of the update counter (a cgx.contracts.schedules spec, e.g.
    ``{kind: linear, from: 0.2, to: 0.05, start: 0.5, end: 0.9, unit: fraction}``); the std is then
    set, not learned. None: learned (and clamped to ``std_range``). Why: a policy trained at a fixed
    std 0.2 can come to rely on that noise (chairs: 28 % sampled against 8.5 % with the mean action,
    reports/tuning.md); annealing it makes the mean action the policy being trained."""
    actor_output_init_gain: float | None = None
    """Scale of the actor's output layer at init, bias zeroed (None: rsl_rl's init)."""
    obs_history: int | None = None
    """Policy observation frames the actor sees, newest first (None or 1: the current one). A frame
    stack is the CPU-cheap memory for an MLP actor: the paper's LSTM (``network: lstm``) costs ~60 s
    an update on 2 cores. The critic sees the current privileged observation either way. Why: the
    chair policy stalls on a leg with its mean action and needs its noise to re-hook, and the paper
    credits its policy's recovery after a missed hook to memory. Tried once (4 frames, chairs, run
    42): 2.0 % against 7.5 % with one frame, so the cpu profile keeps one (reports/tuning.md)."""
    terminal_bootstrap_groups: list[str] = field(default_factory=list)
    """Multi-critic heads that bootstrap at every episode end, not only at time-outs. Single-critic
    methods have no per-group head, so for them this does not apply."""
    backend: Literal["rollout", "warp"] = "rollout"
    """The physics backend (cgx.sim.physics): ``rollout``, threaded ``mujoco.rollout`` on the CPU;
    ``warp``, MuJoCo Warp (the ``gpu`` extra) on ``device``. A different simulator (float32), so
    part of the run's identity."""
    device: str = "cpu"
    """Where the learner and the ``warp`` backend run (``cpu``, ``cuda``, ``cuda:1``)."""


@dataclass
class WeightsConfig:
    """The reward-group weights every method's schedule is built from (cgx.rl.methods.method_schedules).

    ``null`` keeps the paper's numbers (task 0.75; exploration 0.10 -> 0.01; regularisation
    0.15 -> 0.24; window 1/3 -> 2/3 of the run). A mapping may name only some groups: the others keep
    the paper's weight. The fixed-weight methods (ppo, mc) use ``initial`` throughout; the scheduled
    ones (ppo+ws, mc+ws, mc+ws-noexp) go linearly from ``initial`` to ``final`` over ``window``
    (fractions of the run's own updates); mc+ws-noexp drops the exploration group."""

    initial: dict[str, float] | None = None
    final: dict[str, float] | None = None
    window: Range | None = None


@dataclass
class EvaluationConfig:
    """How runs are evaluated. The number of episodes is a budget, so it lives in the profile
    (``profiles.<name>.eval_episodes``); ``cgx eval --episodes`` overrides it."""

    deterministic: bool = True
    seed_offset: int = 10_000
    # `cgx run` evaluates a second time with sampled actions (the other rule), so both are in the
    # store while the checkpoint is at hand: one policy scored 37.5 % with the mean action and
    # 94.5 % sampling (box PPO+WS seed 3, reports/tuning.md).
    also_stochastic: bool = False


@dataclass
class LoggingConfig:
    """Where rsl_rl writes its training logs: TensorBoard (beside the checkpoints), W&B or Neptune.

    Not part of a run's identity: the logger does not change a run's numbers, so changing it gives
    no new config hash and no new run folder (as the thread counts and evaluation episodes)."""

    logger: Literal["tensorboard", "wandb", "neptune"] = "tensorboard"
    project: str | None = None  # the W&B or Neptune project (rsl_rl's wandb_project / neptune_project)


@dataclass
class PathsConfig:
    runs: str = "runs"
    db: str = "results.sqlite"
    reports: str = "reports"


@dataclass
class AblationConfig:
    """A named variant: a method preset (or a list of them) plus overrides (dotted keys, as with ``--set``).

    With a list, ``cgx run --ablation NAME`` runs the variant of every method in it."""

    method: str | list[str]
    set: dict[str, Any] = field(default_factory=dict)
    description: str = ""
    tasks: list[str] = field(default_factory=list)  # the tasks it applies to (empty: any)

    @property
    def methods(self) -> list[str]:
        return [self.method] if isinstance(self.method, str) else list(self.method)


SELECTION_REPORTS = ("fig5", "fig5-stacked", "table", "runs", "stats", "curves", "schedule", "dishwasher", "course")


@dataclass
class ReportSelectionConfig:
    """A named report selection: the runs a set of reports shows, the reports, and their folder.

    ``cgx report all`` writes every selection's reports into ``<out>/<folder>``. ``variants`` are
    ``--variant`` values (an ablation, ``none`` for the plain method, or ``METHOD=VARIANT`` for one
    method's own). ``labels`` maps a variant to the short label the figures and tables show after
    the method (``MC+WS [capped]``); an empty label shows the method alone."""

    tasks: list[str]
    variants: list[str] = field(default_factory=list)
    methods: list[str] = field(default_factory=list)
    stochastic: bool = False
    reports: list[str] = field(default_factory=lambda: ["fig5", "table", "runs", "stats"])
    folder: str | None = None
    """Under the reports folder (None: the selection's name; ``.`` is the reports folder itself)."""
    labels: dict[str, str] = field(default_factory=dict)
    description: str = ""


@dataclass
class Config:
    assets: AssetsConfig = field(default_factory=AssetsConfig)
    tasks: dict[str, TaskConfig] = field(default_factory=dict)
    methods: list[str] = field(default_factory=lambda: ["ppo", "ppo+ws", "mc", "mc+ws", "mc+ws-noexp"])
    profiles: dict[str, ProfileConfig] = field(default_factory=dict)
    profile: str = "cpu"
    seeds: int = 5
    evaluation: EvaluationConfig = field(default_factory=EvaluationConfig)
    weights: WeightsConfig = field(default_factory=WeightsConfig)
    paths: PathsConfig = field(default_factory=PathsConfig)
    logging: LoggingConfig = field(default_factory=LoggingConfig)
    ablations: dict[str, AblationConfig] = field(default_factory=dict)
    selections: dict[str, ReportSelectionConfig] = field(default_factory=dict)
    source: str = field(default=DEFAULT_CONFIG, metadata={"internal": True})

    def to_dict(self) -> dict[str, Any]:
        out = dataclasses.asdict(self)
        out.pop("source", None)
        return out


# YAML keys use dashes where Python fields use underscores (``chairs-procedural``).
def _yaml_key(name: str) -> str:
    return name.replace("_", "-") if name in _DASHED else name


_DASHED = {"chairs_procedural", "chairs_ikea_style"}


# ---------------------------------------------------------------------------------------------
# Strict conversion
# ---------------------------------------------------------------------------------------------


def _convert(tp: Any, value: Any, key: str, file: str) -> Any:
    origin = get_origin(tp)
    if tp is Any:
        return value
    if origin in (Union, types.UnionType):
        args = get_args(tp)
        if value is None and type(None) in args:
            return None
        errors = []
        for arg in args:
            if arg is type(None):
                continue
            try:
                return _convert(arg, value, key, file)
            except ConfigError as err:
                errors.append(err.reason)
        raise ConfigError(file, key, value, " or ".join(errors))
    if origin is Literal:
        if value not in get_args(tp):
            raise ConfigError(file, key, value, f"must be one of {', '.join(map(str, get_args(tp)))}")
        return value
    if dataclasses.is_dataclass(tp):
        return _build(tp, value, key, file)
    if tp is bool:
        if not isinstance(value, bool):
            raise ConfigError(file, key, value, "must be true or false")
        return value
    if tp is int:
        if isinstance(value, bool) or not isinstance(value, int):
            raise ConfigError(file, key, value, "must be an integer")
        return value
    if tp is float:
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise ConfigError(file, key, value, "must be a number")
        return float(value)
    if tp is str:
        if not isinstance(value, str):
            raise ConfigError(file, key, value, "must be a string")
        return value
    if origin is tuple:  # Range
        args = get_args(tp)
        if not isinstance(value, (list, tuple)) or len(value) != len(args):
            raise ConfigError(file, key, value, f"must be a list of {len(args)} numbers [lo, hi]")
        out = tuple(_convert(a, v, f"{key}[{i}]", file) for i, (a, v) in enumerate(zip(args, value)))
        if tp == Range and out[0] > out[1]:
            raise ConfigError(file, key, value, "lower bound is above upper bound")
        return out
    if origin is list:
        (arg,) = get_args(tp)
        if not isinstance(value, list):
            raise ConfigError(file, key, value, "must be a list")
        return [_convert(arg, v, f"{key}[{i}]", file) for i, v in enumerate(value)]
    if origin is dict:
        _, arg = get_args(tp)
        if not isinstance(value, dict):
            raise ConfigError(file, key, value, "must be a mapping")
        return {str(k): _convert(arg, v, f"{key}.{k}" if key else str(k), file) for k, v in value.items()}
    raise TypeError(f"unsupported config type {tp!r}")  # a bug in this module, not user input


def _build(cls: type, data: Any, key: str, file: str) -> Any:
    if data is None:
        data = {}
    if not isinstance(data, dict):
        raise ConfigError(file, key, data, "must be a mapping")
    hints = typing.get_type_hints(cls)
    fields = {_yaml_key(f.name): f for f in dataclasses.fields(cls) if not f.metadata.get("internal")}
    for k in data:
        if k not in fields:
            sub = f"{key}.{k}" if key else str(k)
            raise ConfigError(file, sub, data[k], f"unknown key (known: {', '.join(sorted(fields))})")
    kwargs = {}
    for ykey, f in fields.items():
        sub = f"{key}.{ykey}" if key else ykey
        if ykey in data:
            kwargs[f.name] = _convert(hints[f.name], data[ykey], sub, file)
        elif f.default is dataclasses.MISSING and f.default_factory is dataclasses.MISSING:
            raise ConfigError(file, sub, _Missing(), "required key is missing")
    return cls(**kwargs)


def _check(cond: bool, file: str, key: str, value: Any, reason: str) -> None:
    if not cond:
        raise ConfigError(file, key, value, reason)


_GROUPS = GROUP_NAMES


def _validate(cfg: Config) -> None:
    f = cfg.source
    _check(cfg.profile in cfg.profiles, f, "profile", cfg.profile, f"no such profile (known: {', '.join(cfg.profiles)})")
    _check(cfg.seeds >= 1, f, "seeds", cfg.seeds, "must be at least 1")
    for name, p in cfg.profiles.items():
        for attr in ("num_envs", "num_steps_per_env", "updates", "save_interval", "eval_episodes",
                     "torch_threads", "sim_threads", "rnn_hidden_dim"):
            v = getattr(p, attr)
            _check(v >= 1, f, f"profiles.{name}.{attr}", v, "must be at least 1")
        _check(p.learning_rate > 0, f, f"profiles.{name}.learning_rate", p.learning_rate, "must be positive")
        _check(p.init_std > 0, f, f"profiles.{name}.init_std", p.init_std, "must be positive")
        if p.std_range is not None:
            ok = len(p.std_range) == 2 and 0 < p.std_range[0] <= p.std_range[1]
            _check(ok, f, f"profiles.{name}.std_range", p.std_range, "must be [min, max] with 0 < min <= max (or null)")
        if p.std_schedule is not None:
            _check(p.std_range is None, f, f"profiles.{name}.std_schedule", p.std_schedule,
                   "sets the std itself; leave std_range unset (null) with it")
            try:
                spec = schedules.validate(p.std_schedule, f"profiles.{name}.std_schedule")
            except CgxError as err:  # its message names the key and value; keep the reason
                raise ConfigError(f, f"profiles.{name}.std_schedule", p.std_schedule, str(err).split(": ", 1)[-1]) from None
            lo = min(spec.get("value", 1.0), spec.get("from", 1.0), spec.get("to", 1.0))
            _check(lo > 0, f, f"profiles.{name}.std_schedule", p.std_schedule, "an action std must stay positive")
        _check(p.device == "cpu" or p.device.startswith("cuda"), f, f"profiles.{name}.device", p.device,
               "must be cpu, cuda or cuda:N")
        if p.obs_history is not None:
            _check(p.obs_history >= 1, f, f"profiles.{name}.obs_history",
                   p.obs_history, "must be an integer of at least 1 (or null: the current frame only)")
        if p.actor_output_init_gain is not None:
            _check(p.actor_output_init_gain > 0, f, f"profiles.{name}.actor_output_init_gain",
                   p.actor_output_init_gain, "must be positive (or null: rsl_rl's init)")
        for i, gname in enumerate(p.terminal_bootstrap_groups):
            _check(gname in _GROUPS, f, f"profiles.{name}.terminal_bootstrap_groups[{i}]", gname,
                   f"not a reward group ({', '.join(_GROUPS)})")
    for which in ("initial", "final"):
        for gname, w in (getattr(cfg.weights, which) or {}).items():
            _check(gname in _GROUPS, f, f"weights.{which}.{gname}", w, f"not a reward group ({', '.join(_GROUPS)})")
            _check(w >= 0, f, f"weights.{which}.{gname}", w, "a group weight must be >= 0")
    if cfg.weights.window is not None:
        lo, hi = cfg.weights.window
        _check(0 <= lo and hi <= 1, f, "weights.window", list(cfg.weights.window),
               "the window is [start, end] as fractions of the run, within [0, 1]")
    for name, ab in cfg.ablations.items():
        _check(isinstance(ab.method, str) or len(ab.method) >= 1, f, f"ablations.{name}.method", ab.method,
               "name a method or a non-empty list of methods")
    for name, sel in cfg.selections.items():
        for i, r in enumerate(sel.reports):
            _check(r in SELECTION_REPORTS, f, f"selections.{name}.reports[{i}]", r,
                   f"no such report (known: {', '.join(SELECTION_REPORTS)})")
        for i, t in enumerate(sel.tasks):
            _check(t in cfg.tasks, f, f"selections.{name}.tasks[{i}]", t, f"no such task (known: {', '.join(cfg.tasks)})")
        for i, v in enumerate(sel.variants):
            base = v.partition("=")[2] if v.partition("=")[0] in cfg.methods else v
            _check(base in ("", "none") or base in cfg.ablations, f, f"selections.{name}.variants[{i}]", v,
                   "not an ablation of experiments.yaml (or 'none', or METHOD=VARIANT)")
        folder = sel.folder if sel.folder is not None else name
        _check(not Path(folder).is_absolute() and ".." not in Path(folder).parts, f, f"selections.{name}.folder",
               sel.folder, "must be a folder inside the reports folder")
    known_sets = {_yaml_key(x.name) for x in dataclasses.fields(AssetSetsConfig)}
    for name, t in cfg.tasks.items():
        for key in ("factory", "spec"):  # their shape only: importing them is the registry's, when used
            path = getattr(t, key)
            if path is not None:
                module, sep, attr = path.partition(":")
                _check(bool(sep) and all(p.isidentifier() for p in module.split(".") + attr.split(".")), f,
                       f"tasks.{name}.{key}", path, f"must be 'module:attribute', e.g. mypkg.tasks:"
                       f"{'make_env' if key == 'factory' else 'task_spec'}")
        _check(t.spec is None or t.factory is None, f, f"tasks.{name}.spec", t.spec,
               "a task has a spec (cgx's env over its asset sets) or a factory (an env of its own), not both")
        _check(t.spec is None or bool(t.sets), f, f"tasks.{name}.sets", t.sets,
               "a declared task (tasks.<name>.spec) needs the asset sets of its objects")
        for i, s in enumerate(t.sets):
            # An imported set (``cgx assets import --set NAME``) is known by its manifest on disk.
            imported = (Path(cfg.assets.out) / s / "manifest.json").exists()
            _check(s in known_sets or imported, f, f"tasks.{name}.sets[{i}]", s,
                   f"no such asset set (generated: {', '.join(sorted(known_sets))}; "
                   f"an imported set must exist as {cfg.assets.out}/<set>/manifest.json)")
        if t.episode_length_s is not None:
            _check(t.episode_length_s > 0, f, f"tasks.{name}.episode_length_s", t.episode_length_s, "must be positive")
        if t.friction is not None:
            _check(t.friction[0] > 0, f, f"tasks.{name}.friction", list(t.friction), "friction must be positive")
        _check(t.failure_penalty >= 0, f, f"tasks.{name}.failure_penalty", t.failure_penalty,
               "must be >= 0 (it is subtracted on a failing step)")
        if t.contact_sharp_std is not None:
            _check(t.contact_sharp_std > 0, f, f"tasks.{name}.contact_sharp_std", t.contact_sharp_std,
                   "must be a positive length in m (or null)")
        if t.object_speed_cap is not None:
            _check(t.object_speed_cap > 0, f, f"tasks.{name}.object_speed_cap", t.object_speed_cap,
                   "must be a positive speed in m/s (or null)")
        if t.base_contact_penalty is not None:
            _check(t.base_contact == "penalise", f, f"tasks.{name}.base_contact_penalty", t.base_contact_penalty,
                   "only applies with base_contact: penalise")
            _check(t.base_contact_penalty > 0, f, f"tasks.{name}.base_contact_penalty", t.base_contact_penalty,
                   "must be positive (it is subtracted on every contact step)")
        if t.substeps is not None:
            _check(isinstance(t.substeps, int) and not isinstance(t.substeps, bool) and 1 <= t.substeps <= 20,
                   f, f"tasks.{name}.substeps", t.substeps,
                   "must be a whole number of physics steps per control step, 1-20 (or null: 4)")
    c = cfg.assets.contacts
    _check(c.count >= 1, f, "assets.contacts.count", c.count, "must be at least 1")
    for sname in ("boxes", "chairs_procedural", "chairs_ikea_style", "dishwasher"):
        s = getattr(cfg.assets.sets, sname)
        _check(s.count >= 1, f, f"assets.sets.{_yaml_key(sname)}.count", s.count, "must be at least 1")
        if s.contact_height_band is not None:
            _check(s.contact_height_band[0] >= 0, f, f"assets.sets.{_yaml_key(sname)}.contact_height_band",
                   list(s.contact_height_band), "heights must be >= 0 (m above the floor)")


# ---------------------------------------------------------------------------------------------
# Overrides and loading
# ---------------------------------------------------------------------------------------------


def parse_override(text: str) -> tuple[str, Any]:
    """``"a.b=c"`` -> ``("a.b", yaml-parsed c)``; raises ConfigError on a malformed item."""
    if "=" not in text or not text.split("=", 1)[0].strip():
        raise ConfigError("--set", text, text, "expected KEY=VALUE, e.g. profiles.cpu.updates=300")
    key, raw = text.split("=", 1)
    try:
        value = yaml.safe_load(raw) if raw.strip() else ""
    except yaml.YAMLError:
        value = raw
    return key.strip(), value


def apply_overrides(raw: dict, overrides: dict[str, Any] | list[str], file: str = "--set") -> dict:
    """Return a copy of the raw YAML tree with dotted-key overrides applied.

    Intermediate mappings are created when missing (``tasks.new_task.sets=[boxes]``); whether the
    final key is allowed is decided by validation, which names the key.
    """
    if isinstance(overrides, list):
        overrides = dict(parse_override(o) for o in overrides)
    out = copy.deepcopy(raw)
    for dotted, value in overrides.items():
        parts = dotted.split(".")
        node = out
        for i, part in enumerate(parts[:-1]):
            nxt = node.get(part) if isinstance(node, dict) else None
            if nxt is None:
                nxt = node[part] = {}
            if not isinstance(nxt, dict):
                raise ConfigError(file, ".".join(parts[: i + 1]), nxt, "is not a mapping, cannot set a key below it")
            node = nxt
        node[parts[-1]] = value
    return out


def read_yaml(path: str | Path) -> dict:
    path = Path(path)
    if not path.exists():
        raise ConfigError(path, "", _Missing(), "file not found")
    try:
        data = yaml.safe_load(path.read_text())
    except yaml.YAMLError as err:
        mark = getattr(err, "problem_mark", None)
        where = f"line {mark.line + 1}, column {mark.column + 1}" if mark else "?"
        raise ConfigError(path, "", _Missing(), f"malformed YAML at {where}") from None
    if data is None:
        data = {}
    if not isinstance(data, dict):
        raise ConfigError(path, "", data, "top level must be a mapping")
    return data


def from_raw(raw: dict, source: str = DEFAULT_CONFIG) -> Config:
    cfg = _build(Config, raw, "", source)
    cfg.source = source
    _validate(cfg)
    return cfg


def load_config(path: str | Path = DEFAULT_CONFIG, overrides: list[str] | dict[str, Any] | None = None) -> Config:
    """Load and validate experiments.yaml, with optional ``--set`` overrides applied first."""
    raw = read_yaml(path)
    if overrides:
        raw = apply_overrides(raw, overrides)
    return from_raw(raw, str(path))


BUILTIN_RAW = {"profiles": {"cpu": {}}}
"""The raw tree used when there is no experiments.yaml at all (an installed package, no repo)."""


def default_config_path() -> Path | None:
    """./experiments.yaml, else the file shipped in cgx's repo, else None (built-in defaults)."""
    for path in (Path(DEFAULT_CONFIG), Path(__file__).resolve().parent.parent / DEFAULT_CONFIG):
        if path.exists():
            return path
    return None


def resolve_raw(path: str | Path | None = None, overrides: list[str] | dict[str, Any] | None = None) -> tuple[dict, str]:
    """The raw YAML tree (``path``, else :func:`default_config_path`) with overrides, and its source name."""
    path = Path(path) if path is not None else default_config_path()
    raw, source = (read_yaml(path), str(path)) if path is not None else (copy.deepcopy(BUILTIN_RAW), "<defaults>")
    if overrides:
        raw = apply_overrides(raw, overrides)
    return raw, source


def default_config() -> Config:
    """The config used when no --config is given (see :func:`default_config_path`)."""
    return from_raw(*resolve_raw())
