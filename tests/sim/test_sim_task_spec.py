"""A task is one declarative spec (cgx.sim.tasks.spec): every term and param by path, checked."""

from __future__ import annotations

import copy
import json

import pytest
import torch
from typer.testing import CliRunner

from cgx.cli import app
from cgx.config import default_config, from_raw, read_yaml, default_config_path
from cgx.errors import CgxError
from cgx.sim import scene as S
from cgx.sim.tasks.spec import SHORTHANDS, resolve, spec_of
from cgx.sim.tasks.box_push import task_spec as box_spec
from cgx.sim.tasks.dishwasher_open import task_spec as dish_spec


def _tcfg(task="box_push", **fields):
    t = copy.deepcopy(default_config().tasks[task])
    for k, v in fields.items():
        setattr(t, k, v)
    return t


# each shorthand (an option of earlier experiments.yaml files) and the paths it stands for
EQUIVALENT = [
    (dict(object_speed_cap=0.3), dict(rewards={"object_velocity_to_goal": {"params": {"max_speed": 0.3}}})),
    (dict(contact_sharp_std=0.1), dict(rewards={"ee_contact_tracking": {"params": {"sharp_std": 0.1}}})),
    (dict(position_tracking="relative"), dict(rewards={"object_position_tracking": {"params": {"relative": True}}})),
    (dict(failure_penalty=2.0), dict(rewards={"failure_termination": {"weight": -2.0 / S.CONTROL_DT}})),
    (dict(friction=(0.3, 0.4)), dict(events={"randomize_friction": {"params": {"range": [0.3, 0.4]}}})),
    (dict(robot_start="behind", robot_start_deg=30.0), dict(events={"reset_robot": {"params": {"behind_deg": 30}}})),
    (dict(substeps=2), dict(sim={"substeps": 2})),
    (dict(base_contact="penalise", base_contact_penalty=2.0),
     dict(terminations={"base_contact": {"enabled": False}}, rewards={"base_contact": {"weight": -100.0}})),
]


@pytest.mark.parametrize("short, paths", EQUIVALENT, ids=[next(iter(s)) for s, _ in EQUIVALENT])
def test_each_shorthand_is_its_paths(short, paths):
    plain = resolve(box_spec(), _tcfg()).describe()
    a = resolve(box_spec(), _tcfg(**short)).describe()
    b = resolve(box_spec(), _tcfg(**paths)).describe()
    assert a == b
    assert a != plain  # it changes something


def test_every_shorthand_is_tested():
    covered = {k for s, _ in EQUIVALENT for k in s} | {"episode_length_s", "goal_radius"}
    assert set(SHORTHANDS) <= covered


def test_a_path_wins_over_a_shorthand_and_the_base_spec_is_untouched():
    base = box_spec()
    spec = resolve(base, _tcfg(object_speed_cap=0.3, rewards={"object_velocity_to_goal": {"params": {"max_speed": 0.5}}}))
    assert spec.reward("object_velocity_to_goal").params == {"max_speed": 0.5}
    assert base.reward("object_velocity_to_goal").params == {"max_speed": 1.0}


def test_weight_zero_terms_are_declared_but_off():
    spec = resolve(box_spec(), None)  # the task file's own (experiments.yaml sets failure_penalty)
    assert {t.name for t in spec.rewards} - {t.name for t in spec.active_rewards} == {"base_contact", "failure_termination"}
    on = resolve(box_spec(), _tcfg(rewards={"hook_height": {"weight": 0}}))
    assert "hook_height" not in [t.name for t in on.active_rewards]


def test_the_dishwasher_declares_its_own_rules():
    spec = resolve(dish_spec(), _tcfg("dishwasher_open"))
    assert spec.terminations["object_tipped"].enabled is False
    assert spec.outcome_rules["success_radius"] == 0.15 and spec.outcome_rules["joint_limit_fraction"] is True
    assert spec.sim["episode_length_s"] == 10.0  # experiments.yaml's episode_length_s


@pytest.mark.parametrize("changes, needle", [
    ({"rewards": {"object_velocty": {"weight": 1.0}}}, "tasks.box_push.rewards.object_velocty: unknown reward term"),
    ({"rewards": {"hook_height": {"params": {"min_hight": 0.1}}}}, "tasks.box_push.rewards.hook_height.params.min_hight: unknown param"),
    ({"rewards": {"hook_height": {"wieght": 1.0}}}, "tasks.box_push.rewards.hook_height.wieght: unknown key"),
    ({"rewards": {"hook_height": {"weight": "big"}}}, "tasks.box_push.rewards.hook_height.weight = 'big': must be a number"),
    ({"rewards": {"hook_height": {"group": "tasks"}}}, "not a reward group"),
    ({"terminations": {"time_limit": {"enabled": False}}}, "tasks.box_push.terminations.time_limit: unknown termination"),
    ({"terminations": {"base_contact": {"enabled": "off"}}}, "must be true or false"),
    ({"events": {"reset_robot": {"enabled": False}}}, "tasks.box_push.events.reset_robot.enabled: unknown key"),
    ({"events": {"randomize_mass": {"params": {"range": [4.0, 2.0]}}}}, "must be a range [lo, hi]"),
    ({"events": {"randomize_friction": {"params": {"range": [0.0, 0.5]}}}}, "friction must be positive"),
    ({"sim": {"substeps": 0}}, "tasks.box_push.sim.substeps = 0: must be an integer of at least 1"),
    ({"outcome_rules": {"success_radiu": 0.1}}, "tasks.box_push.outcome_rules.success_radiu: unknown key"),
    ({"observations": {"actor": {}}}, "tasks.box_push.observations.actor: unknown observation group"),
    ({"observations": {"policy": {"goal_err": {"enabled": False}}}}, "tasks.box_push.observations.policy.goal_err: unknown observation term"),
    ({"observations": {"critic": {"object_physics": {"on": False}}}}, "tasks.box_push.observations.critic.object_physics.on: unknown key"),
    ({"observations": {"policy": {k: {"enabled": False} for k in ("arm_joint_pos", "arm_joint_vel", "projected_gravity",
      "base_velocity", "last_action", "object_position", "object_orientation", "goal_error")}}}, "every term is off"),
])
def test_bad_changes_name_their_path(changes, needle):
    with pytest.raises(CgxError) as err:
        resolve(box_spec(), _tcfg(**changes))
    assert needle in str(err.value)
    assert "\n" not in str(err.value)


def test_an_unknown_section_is_an_unknown_key_of_the_task():
    from cgx.config import ConfigError

    raw = read_yaml(default_config_path())
    raw["tasks"]["box_push"]["reward"] = {"hook_height": {"weight": 0.0}}
    with pytest.raises(ConfigError, match=r"tasks\.box_push\.reward = .*unknown key"):
        from_raw(raw, "experiments.yaml")


def test_a_task_without_a_spec_rejects_term_changes():
    t = copy.deepcopy(default_config().tasks["box_push"])
    t.rewards = {"x": {"weight": 1.0}}
    with pytest.raises(CgxError, match="toy_push has none"):
        spec_of("toy_push", t)
    assert spec_of("toy_push", None) is None


def test_cgx_run_rejects_a_bad_path_before_writing(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    r = CliRunner().invoke(app, ["--set", "tasks.box_push.rewards.hook_height.params.min_hight=0.1", "run",
                                 "--task", "box_push", "--method", "ppo", "--profile", "smoke"])
    assert r.exit_code == 2
    assert "tasks.box_push.rewards.hook_height.params.min_hight: unknown param of hook_height" in r.output
    assert not list(tmp_path.iterdir())  # no store, no run folder


def test_cgx_config_prints_a_tasks_resolved_terms():
    r = CliRunner().invoke(app, ["--set", "tasks.chair_transport.rewards.object_velocity_to_goal.params.max_speed=0.3",
                                 "--set", "tasks.chair_transport.terminations.base_contact.enabled=false",
                                 "config", "--task", "chair_transport", "--json"])
    assert r.exit_code == 0, r.output
    data = json.loads(r.output)
    assert data["rewards"]["object_velocity_to_goal"]["params"] == {"max_speed": 0.3}
    assert data["rewards"]["failure_termination"]["weight"] == -50.0  # experiments.yaml's failure_penalty: 1.0
    assert data["rewards"]["base_contact"] == {"func": "cgx.sim.mdp.rewards.base_contact", "weight": 0.0,
                                               "group": "regularisation", "params": {}, "active": False}
    assert data["terminations"]["base_contact"]["enabled"] is False
    assert data["events"]["randomize_friction"]["params"]["range"] == [0.2, 0.6]  # experiments.yaml's friction
    bad = CliRunner().invoke(app, ["--set", "tasks.chair_transport.rewards.nope.weight=1", "config", "--task", "chair_transport"])
    assert bad.exit_code == 2 and "tasks.chair_transport.rewards.nope: unknown reward term" in bad.output


def test_a_term_param_by_path_reaches_the_live_env(make, sim_assets):
    """A new task option is a param of a term: here ``min_speed`` of the velocity term, which no
    shorthand names, set by path only; and a termination switched off."""
    from cgx.sim.tasks import make_env

    cfg, root = sim_assets
    c = copy.deepcopy(cfg)
    c.tasks["box_push"].rewards = {"object_velocity_to_goal": {"params": {"min_speed": 0.0}},
                                   "hook_height": {"weight": 0.0}, "failure_termination": {"weight": -25.0}}
    c.tasks["box_push"].terminations = {"base_contact": {"enabled": False}}
    env = make_env("box_push", c, 8, 0, assets_root=root)
    terms = {t.name: t for t in env.reward_terms}
    assert terms["object_velocity_to_goal"].params == {"max_speed": 1.0, "min_speed": 0.0}
    assert "hook_height" not in terms and terms["failure_termination"].weight == -25.0
    assert env.terminate_on_contact is False
    env.step(torch.zeros(8, 10))
    row = env._rewards.rows(env, env.reward_terms)[env.term_names.index("object_velocity_to_goal")]
    assert (row >= 0).all()  # pushing away from the goal no longer costs
    env.close()


def test_term_changes_are_part_of_the_run_identity():
    from cgx.experiments.identity import config_hash, identity_dict

    raw = read_yaml(default_config_path())
    plain = from_raw(raw, "experiments.yaml")
    raw2 = copy.deepcopy(raw)
    raw2["tasks"]["box_push"]["rewards"] = {"hook_height": {"weight": 0.0}}
    changed = from_raw(raw2, "experiments.yaml")
    h = [config_hash(identity_dict(c, "box_push", "ppo", {}, {})) for c in (plain, changed)]
    assert h[0] != h[1]
    assert "rewards" not in identity_dict(plain, "box_push", "ppo", {}, {})["task_cfg"]  # unset: as before it existed


def test_an_observation_term_switched_off_leaves_its_group_and_the_env_still_runs(sim_assets):
    """The actor without the object's orientation (6 of its 42 inputs): the group is the
    concatenation of its other terms, with frame history and an env checkpoint round trip."""
    from cgx.sim.mdp import observations as O
    from cgx.sim.tasks import make_env

    cfg, root = sim_assets
    c = copy.deepcopy(cfg)
    c.tasks["box_push"].observations = {"policy": {"object_orientation": {"enabled": False}}}
    env = make_env("box_push", c, 6, 0, assets_root=root, obs_history=2)
    plain = make_env("box_push", cfg, 6, 0, assets_root=root)
    assert env.policy_obs_dim == 36 and plain.policy_obs_dim == 42
    g = torch.Generator().manual_seed(0)
    for _ in range(3):
        obs, *_ = env.step(torch.rand(6, 10, generator=g) * 2 - 1)
    assert obs["policy"].shape == (6, 72) and obs["critic"].shape == (6, 53)
    crit = obs["critic"]  # the orientation (rows 33-38) is the critic's only
    assert torch.equal(obs["policy"][:, :36], torch.cat([crit[:, :33], crit[:, 39:42]], 1))
    assert [f.__name__ for f in env.obs_groups["policy"]] == [f.__name__ for f in O.POLICY if f is not O.object_orientation]
    state = env.state_dict()
    env.step(torch.zeros(6, 10))
    env.load_state_dict(state)
    assert torch.equal(env.get_observations()["policy"], obs["policy"])
    env.close()
    plain.close()
