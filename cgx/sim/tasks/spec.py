"""A task as one declarative config: reward terms, terminations, events, outcome rules, sim settings.

In the style of Isaac Lab's and mjlab's manager-based env configs, a :class:`TaskSpec` is data: a
list of reward terms (a function, its weight, its group, its params) and named sections of
params the env reads (``terminations``, ``events``, ``outcome_rules``, ``sim``). A task file declares
one; experiments.yaml changes any part of it by path, with no code:

    tasks:
      chair_transport:
        rewards:
          object_velocity_to_goal: {params: {max_speed: 0.3}}
          failure_termination: {weight: -50.0}      # x 0.02 s: -1.0 on the failing step
        terminations:
          base_contact: {enabled: false}
        events:
          randomize_friction: {params: {range: [0.2, 0.6]}}

or ``--set tasks.chair_transport.rewards.object_velocity_to_goal.params.max_speed=0.3``.
:func:`resolve` applies them and checks every name against the task's own terms, so a typo is one
line naming the path (``cgx config --task box_push`` prints what a task resolves to).

A reward term of weight 0 is declared but off: the env neither computes nor logs it. The task
files declare the optional terms this way (``failure_termination``, ``base_contact``), so that
switching one on is a weight.

:data:`SHORTHANDS` are the task options of earlier experiments.yaml files (``object_speed_cap``,
``friction``, ...), kept because the store's runs were configured with them: each is exactly one
or two of the paths above (a table, not code in the env), and a run configured either way trains
the same env. Any new option is a term or a param, addressed by path.
"""

from __future__ import annotations

import copy
import dataclasses
import importlib
import inspect
from dataclasses import dataclass, field
from numbers import Real
from typing import Any, Callable

from cgx.contracts import GROUP_NAMES
from cgx.errors import CgxError
from cgx.sim import scene as S
from cgx.sim.mdp import observations as O
from cgx.sim.tasks.factories import load_factory

SECTIONS = ("rewards", "observations", "terminations", "events", "outcome_rules", "sim")


@dataclass
class RewardTerm:
    """One reward term: ``func(env, **params)`` -> (N,), times ``weight`` times the control dt, summed
    into reward group ``group``."""

    name: str
    func: Callable[..., Any]
    weight: float
    group: str
    params: dict = field(default_factory=dict)


@dataclass
class Term:
    """A termination or an event: on or off, and its params."""

    params: dict = field(default_factory=dict)
    enabled: bool = True


@dataclass
class ObservationTerm:
    """One observation term of a group: ``func(env)`` -> (N, d), in the group's order; off when
    not ``enabled`` (the group is the concatenation of its enabled terms)."""

    func: Callable[..., Any]
    enabled: bool = True


def default_observations() -> dict[str, dict[str, ObservationTerm]]:
    """The actor's group (``policy``: what a robot with an object tracker could know) and the
    critic's (``critic``: the policy group and privileged simulator state), as in the paper."""
    policy = {f.__name__: ObservationTerm(f) for f in O.POLICY}
    critic = {f.__name__: ObservationTerm(f) for f in O.POLICY + O.CRITIC_EXTRA}
    return {"policy": policy, "critic": critic}


def default_terminations() -> dict[str, Term]:
    """Base-object contact ends the episode (``collision``); so does a tilt above ``max_tilt_deg``
    (``tipover``; the tilt is judged for the outcome even where it does not terminate). The time
    limit (``sim.episode_length_s``) truncates."""
    return {"base_contact": Term(), "object_tipped": Term({"max_tilt_deg": 35.0})}


def default_events() -> dict[str, Term]:
    """Resets and randomisation (the paper's ranges where it gives them)."""
    return {
        # the object at the origin, at a random yaw; the goal uniform in a disk of goal_radius
        "reset_object": Term({"random_yaw": True, "goal_radius": 2.0}),
        # the base centre clearance + U(0, spread) m beyond the object's footprint radius, facing it
        # within +-yaw_noise rad; behind_deg: None, any bearing, else within +-behind_deg of the
        # object's far side from the goal; the arm at its default +-arm_noise rad a joint
        "reset_robot": Term({"clearance": 0.9, "spread": 0.5, "yaw_noise": 0.6, "arm_noise": 0.1, "behind_deg": None}),
        "randomize_friction": Term({"range": (0.2, 1.5)}),
        # the object's mass (kg), its inertia scaled with it; the base's mass +-base_mass_delta kg
        "randomize_mass": Term({"range": (2.0, 4.0), "base_mass_delta": 5.0}),
    }


def default_outcome_rules() -> dict[str, Any]:
    """The outcome rules (precedence: cgx.contracts.OUTCOME_PRECEDENCE): success within
    ``success_radius`` of the goal at the end, missed contact below ``min_displacement`` of travel;
    ``joint_limit_fraction`` records the fraction of arm joints near a limit per episode."""
    return {"success_radius": 0.2, "min_displacement": 0.2, "joint_limit_fraction": False}


def default_sim() -> dict[str, Any]:
    """Episode length, physics steps per 0.02 s control step (the time step is 0.02 / substeps), and
    the floor's friction (MuJoCo takes the larger of a pair: keep it below the objects')."""
    return {"episode_length_s": 20.0, "substeps": S.SUBSTEPS, "floor_friction": 0.1}


@dataclass
class TaskSpec:
    """What a task file declares (see the module docstring); :func:`resolve` applies a config's changes."""

    name: str
    rewards: list[RewardTerm]
    observations: dict[str, dict[str, ObservationTerm]] = field(default_factory=default_observations)
    terminations: dict[str, Term] = field(default_factory=default_terminations)
    events: dict[str, Term] = field(default_factory=default_events)
    outcome_rules: dict[str, Any] = field(default_factory=default_outcome_rules)
    sim: dict[str, Any] = field(default_factory=default_sim)

    @property
    def active_rewards(self) -> list[RewardTerm]:
        """The terms the env computes: every declared term of nonzero weight, in declared order."""
        return [t for t in self.rewards if t.weight != 0]

    def observation_group(self, group: str) -> tuple[Callable[..., Any], ...]:
        """The functions of a group's enabled terms, in order."""
        return tuple(t.func for t in self.observations[group].values() if t.enabled)

    def reward(self, name: str) -> RewardTerm:
        for t in self.rewards:
            if t.name == name:
                return t
        raise KeyError(name)

    def describe(self) -> dict[str, Any]:
        """The resolved task as plain data (``cgx config --task``)."""
        return {
            "rewards": {t.name: {"func": f"{t.func.__module__}.{t.func.__qualname__}", "weight": t.weight,
                                 "group": t.group, "params": _plain(t.params), "active": t.weight != 0}
                        for t in self.rewards},
            "observations": {g: {k: {"func": f"{v.func.__module__}.{v.func.__qualname__}", "enabled": v.enabled}
                                 for k, v in terms.items()} for g, terms in self.observations.items()},
            "terminations": {k: {"enabled": v.enabled, "params": _plain(v.params)} for k, v in self.terminations.items()},
            "events": {k: {"params": _plain(v.params)} for k, v in self.events.items()},
            "outcome_rules": _plain(self.outcome_rules),
            "sim": _plain(self.sim),
        }


def _plain(d: dict) -> dict:
    out = {}
    for k, v in d.items():
        if isinstance(v, slice):
            v = list(range(v.start or 0, v.stop, v.step or 1))
        elif isinstance(v, tuple):
            v = list(v)
        out[k] = v
    return out


# ------------------------------------------------------------------------------------------------
# shorthands: the earlier task options, each a fixed set of paths
# ------------------------------------------------------------------------------------------------


def _failure_penalty(v: Any, tcfg: Any) -> dict:
    return {"rewards": {"failure_termination": {"weight": -float(v) / S.CONTROL_DT}}} if v else {}


def _base_contact(v: Any, tcfg: Any) -> dict:
    if v != "penalise":
        return {}
    penalty = getattr(tcfg, "base_contact_penalty", None)
    penalty = 1.0 if penalty is None else float(penalty)
    return {"terminations": {"base_contact": {"enabled": False}},
            "rewards": {"base_contact": {"weight": -penalty / S.CONTROL_DT}}}


# TaskConfig field -> (its value, the TaskConfig) -> nested changes (empty: the task's own setting)
SHORTHANDS: dict[str, Callable[[Any, Any], dict]] = {
    "episode_length_s": lambda v, c: {} if v is None else {"sim": {"episode_length_s": float(v)}},
    "goal_radius": lambda v, c: {} if v is None else {"events": {"reset_object": {"params": {"goal_radius": float(v)}}}},
    "friction": lambda v, c: {} if v is None else {"events": {"randomize_friction": {"params": {"range": [float(x) for x in v]}}}},
    "position_tracking": lambda v, c: {"rewards": {"object_position_tracking": {"params": {"relative": True}}}} if v == "relative" else {},
    "failure_penalty": _failure_penalty,
    "robot_start": lambda v, c: {"events": {"reset_robot": {"params": {"behind_deg": float(c.robot_start_deg)}}}} if v == "behind" else {},
    "contact_sharp_std": lambda v, c: {} if v is None else {"rewards": {"ee_contact_tracking": {"params": {"sharp_std": float(v)}}}},
    "object_speed_cap": lambda v, c: {} if v is None else {"rewards": {"object_velocity_to_goal": {"params": {"max_speed": float(v)}}}},
    "substeps": lambda v, c: {} if v is None else {"sim": {"substeps": int(v)}},
    "base_contact": _base_contact,
}


def changes_of(tcfg: Any, where: str) -> list[tuple[str, dict]]:
    """The changes a TaskConfig asks of its task, in the order they apply: each shorthand the
    config holds, then its ``rewards`` / ``observations`` / ``terminations`` / ``events`` / ``outcome_rules`` / ``sim``
    mappings (so a path written out wins over a shorthand). Each with the key it came from."""
    out: list[tuple[str, dict]] = []
    if tcfg is None:
        return out
    for key, expand in SHORTHANDS.items():
        if hasattr(tcfg, key):
            ch = expand(getattr(tcfg, key), tcfg)
            if ch:
                out.append((f"{where}.{key}", ch))
    paths = {s: getattr(tcfg, s, None) for s in SECTIONS}
    if any(v is not None for v in paths.values()):
        out.append((where, {s: v for s, v in paths.items() if v is not None}))
    return out


def resolve(base: TaskSpec, tcfg: Any = None, where: str | None = None) -> TaskSpec:
    """``base`` (a task file's spec, not modified) with the changes of ``tcfg`` (a
    ``cgx.config.TaskConfig`` or None). ``where``: the config path for errors (``tasks.<name>``)."""
    where = where or f"tasks.{base.name}"
    spec = copy.deepcopy(base)
    for origin, changes in changes_of(tcfg, where):
        try:
            apply(spec, changes, where)
        except CgxError as err:
            if origin == where:
                raise
            raise CgxError(f"{origin} (a shorthand for what follows): {err}") from None
    _check_spec(spec, where)
    return spec


def apply(spec: TaskSpec, changes: dict, where: str) -> None:
    """Apply nested ``changes`` ({section: {term: {...}}}) to ``spec`` in place; one CgxError naming
    the path for anything the task does not declare or a value of the wrong kind."""
    if not isinstance(changes, dict):
        raise CgxError(f"{where}: must be a mapping of {', '.join(SECTIONS)}")
    for section, body in changes.items():
        at = f"{where}.{section}"
        if section not in SECTIONS:
            raise CgxError(f"{at}: unknown section (known: {', '.join(SECTIONS)})")
        if section in ("outcome_rules", "sim"):
            target = getattr(spec, section)
            for k, v in _mapping(body, at).items():
                target[k] = _value(f"{at}.{k}", target, k, v)
            continue
        if section == "observations":
            for group, gbody in _mapping(body, at).items():
                gat = f"{at}.{group}"
                if group not in spec.observations:
                    raise CgxError(f"{gat}: unknown observation group (known: {', '.join(spec.observations)})")
                terms = spec.observations[group]
                for term, tbody in _mapping(gbody, gat).items():
                    if term not in terms:
                        raise CgxError(f"{gat}.{term}: unknown observation term (known: {', '.join(terms)})")
                    for k, v in _mapping(tbody, f"{gat}.{term}").items():
                        if k != "enabled":
                            raise CgxError(f"{gat}.{term}.{k}: unknown key (known: enabled)")
                        if not isinstance(v, bool):
                            raise CgxError(f"{gat}.{term}.enabled = {v!r}: must be true or false")
                        terms[term].enabled = v
            continue
        for term, tbody in _mapping(body, at).items():
            tat = f"{at}.{term}"
            if section == "rewards":
                _apply_reward(spec, term, _mapping(tbody, tat), tat)
            else:
                terms = getattr(spec, section)
                if term not in terms:
                    raise CgxError(f"{tat}: unknown {section[:-1]} (known: {', '.join(terms)})")
                _apply_term(terms[term], _mapping(tbody, tat), tat, section == "terminations")


def _apply_reward(spec: TaskSpec, name: str, body: dict, at: str) -> None:
    try:
        t = spec.reward(name)
    except KeyError:
        raise CgxError(f"{at}: unknown reward term (known: {', '.join(r.name for r in spec.rewards)})") from None
    for k, v in body.items():
        if k == "weight":
            if not _is_num(v):
                raise CgxError(f"{at}.weight = {v!r}: must be a number (0: the term is off)")
            t.weight = float(v)
        elif k == "group":
            if v not in GROUP_NAMES:
                raise CgxError(f"{at}.group = {v!r}: not a reward group ({', '.join(GROUP_NAMES)})")
            t.group = v
        elif k == "params":
            known = _signature_params(t.func)
            params = dict(t.params)
            for p, pv in _mapping(v, f"{at}.params").items():
                if p not in known:
                    raise CgxError(f"{at}.params.{p}: unknown param of {t.func.__name__} (known: {', '.join(known) or 'none'})")
                default = params.get(p, known[p])
                params[p] = _value(f"{at}.params.{p}", {p: default}, p, pv)
            t.params = params
        else:
            raise CgxError(f"{at}.{k}: unknown key (known: weight, group, params)")


def _apply_term(t: Term, body: dict, at: str, switchable: bool) -> None:
    for k, v in body.items():
        if k == "enabled" and switchable:
            if not isinstance(v, bool):
                raise CgxError(f"{at}.enabled = {v!r}: must be true or false")
            t.enabled = v
        elif k == "params":
            params = dict(t.params)
            for p, pv in _mapping(v, f"{at}.params").items():
                if p not in params:
                    raise CgxError(f"{at}.params.{p}: unknown param (known: {', '.join(params) or 'none'})")
                params[p] = _value(f"{at}.params.{p}", params, p, pv)
            t.params = params
        else:
            raise CgxError(f"{at}.{k}: unknown key (known: {'enabled, ' if switchable else ''}params)")


def _mapping(v: Any, at: str) -> dict:
    if not isinstance(v, dict):
        raise CgxError(f"{at} = {v!r}: must be a mapping")
    return v


def _is_num(v: Any) -> bool:
    return isinstance(v, Real) and not isinstance(v, bool)


_REQUIRED = object()


def _signature_params(func: Callable) -> dict[str, Any]:
    """A term function's params after ``env``, with their defaults (_REQUIRED where none)."""
    out = {}
    for i, (name, p) in enumerate(inspect.signature(func).parameters.items()):
        if i == 0 or p.kind in (p.VAR_POSITIONAL, p.VAR_KEYWORD):
            continue
        out[name] = _REQUIRED if p.default is inspect.Parameter.empty else p.default
    return out


def _value(at: str, current: dict, key: str, v: Any) -> Any:
    """``v`` as the kind of value ``current[key]`` holds (a number, a flag, a [lo, hi] range, a list
    of dims); None-valued params take a number or null."""
    if key not in current:
        raise CgxError(f"{at}: unknown key (known: {', '.join(current)})")
    old = current[key]
    if isinstance(old, bool):
        if not isinstance(v, bool):
            raise CgxError(f"{at} = {v!r}: must be true or false")
        return v
    if isinstance(old, int) and not isinstance(old, bool):
        if not (isinstance(v, int) and not isinstance(v, bool)) or v < 1:
            raise CgxError(f"{at} = {v!r}: must be an integer of at least 1")
        return v
    if isinstance(old, float) or old is None:
        if v is None or _is_num(v):
            return None if v is None else float(v)
        raise CgxError(f"{at} = {v!r}: must be a number" + (" or null" if old is None else ""))
    if isinstance(old, tuple) and len(old) == 2 and all(_is_num(x) for x in old):
        if isinstance(v, (list, tuple)) and len(v) == 2 and all(_is_num(x) for x in v) and v[0] <= v[1]:
            return (float(v[0]), float(v[1]))
        raise CgxError(f"{at} = {v!r}: must be a range [lo, hi] with lo <= hi")
    if isinstance(old, slice) or old is _REQUIRED:
        if isinstance(v, (list, tuple)) and v and all(isinstance(x, int) and not isinstance(x, bool) for x in v):
            return list(v)
        raise CgxError(f"{at} = {v!r}: must be a list of action indices")
    return v


def _check_spec(spec: TaskSpec, where: str) -> None:
    for t in spec.rewards:
        missing = [p for p, d in _signature_params(t.func).items() if d is _REQUIRED and p not in t.params]
        if missing:
            raise CgxError(f"{where}.rewards.{t.name}.params: {missing[0]!r} is required")
        if t.group not in GROUP_NAMES:
            raise CgxError(f"{where}.rewards.{t.name}.group = {t.group!r}: not a reward group ({', '.join(GROUP_NAMES)})")
    for group, terms in spec.observations.items():
        if not any(t.enabled for t in terms.values()):
            raise CgxError(f"{where}.observations.{group}: every term is off; a group needs at least one")
    if spec.sim["episode_length_s"] <= 0:
        raise CgxError(f"{where}.sim.episode_length_s = {spec.sim['episode_length_s']!r}: must be positive")
    lo, _ = spec.events["randomize_friction"].params["range"]
    if lo <= 0:
        raise CgxError(f"{where}.events.randomize_friction.params.range: friction must be positive")


# cgx's MuJoCo tasks: name -> the function that declares the task (a task of one's own built on
# CgxVecEnv may declare its spec the same way; torch-only tasks such as toy_push have none)
SPECS: dict[str, str] = {
    "box_push": "cgx.sim.tasks.box_push:task_spec",
    "chair_transport": "cgx.sim.tasks.chair_transport:task_spec",
    "dishwasher_open": "cgx.sim.tasks.dishwasher_open:task_spec",
}


def declared_spec(task: str, tcfg: Any) -> TaskSpec:
    """The spec that ``tasks.<task>.spec`` names (a function of no arguments returning a
    :class:`TaskSpec`), named ``task``; one CgxError line for a path that does not import or a
    function that returns something else."""
    where = f"tasks.{task}.spec"
    spec = load_factory(tcfg.spec, where)()
    if not isinstance(spec, TaskSpec):
        raise CgxError(f"{where} = {tcfg.spec!r}: returned {type(spec).__name__}, not a cgx.sim.tasks.spec.TaskSpec")
    return dataclasses.replace(spec, name=task)


def spec_of(task: str, tcfg: Any = None) -> TaskSpec | None:
    """The resolved spec of ``task`` under ``tcfg`` (its TaskConfig), or None for a task without a
    declarative spec; raises the resolution's CgxError. Builds no env (no MuJoCo model)."""
    if tcfg is not None and getattr(tcfg, "spec", None):
        return resolve(declared_spec(task, tcfg), tcfg, f"tasks.{task}")
    path = SPECS.get(task)
    if path is None:
        if tcfg is not None and any(getattr(tcfg, s, None) is not None for s in SECTIONS):
            raise CgxError(f"tasks.{task}: {', '.join(SECTIONS)} change a declared task spec, and {task} has none")
        return None
    module, fn = path.split(":")
    return resolve(getattr(importlib.import_module(module), fn)(), tcfg, f"tasks.{task}")
