"""The contracts every layer shares: outcome precedence as implemented, and one home per name."""

from __future__ import annotations

import itertools

import numpy as np
import torch

from cgx import contracts
from cgx.sim.mdp import outcomes


def _applies(name: str, collided: bool, tipped: bool, in_goal: bool, moved: bool) -> bool:
    return {"collision": collided, "tipover": tipped, "success": in_goal, "missed_contact": not moved,
            "timeout": True}[name]


def test_classify_follows_the_declared_precedence():
    """Every combination of the four conditions gets the first outcome of OUTCOME_PRECEDENCE that
    applies, on numpy arrays and on torch tensors."""
    combos = list(itertools.product([False, True], repeat=4))
    collided = np.array([c[0] for c in combos])
    tipped = np.array([c[1] for c in combos])
    distance = np.array([0.1 if c[2] else 1.0 for c in combos])
    displacement = np.array([0.5 if c[3] else 0.05 for c in combos])
    want = [contracts.OUTCOMES.index(next(o for o in contracts.OUTCOME_PRECEDENCE if _applies(o, *c))) for c in combos]
    got_np = outcomes.classify(distance, collided, tipped, displacement)
    got_t = outcomes.classify(torch.as_tensor(distance), torch.as_tensor(collided), torch.as_tensor(tipped),
                              torch.as_tensor(displacement))
    assert isinstance(got_np, np.ndarray) and got_np.dtype == np.int64 and got_np.tolist() == want
    assert isinstance(got_t, torch.Tensor) and got_t.dtype == torch.int64 and got_t.tolist() == want


def test_precedence_names_every_outcome_once():
    assert sorted(contracts.OUTCOME_PRECEDENCE) == sorted(contracts.OUTCOMES)
    assert [contracts.OUTCOMES[i] for i in (contracts.SUCCESS, contracts.COLLISION, contracts.TIPOVER,
                                            contracts.MISSED_CONTACT, contracts.TIMEOUT)] == list(contracts.OUTCOMES)


def test_the_paper_weights_have_one_home():
    """The env's default weights, the presets and the toy task take the paper's numbers from contracts."""
    from cgx.rl import methods
    from cgx.sim import vec_env

    assert vec_env.DEFAULT_GROUP_WEIGHTS == tuple(contracts.INITIAL_WEIGHTS[g] for g in contracts.GROUP_NAMES)
    assert methods.INITIAL_WEIGHTS is contracts.INITIAL_WEIGHTS
    assert methods.FINAL_WEIGHTS is contracts.FINAL_WEIGHTS
    assert methods.describe()["window"]["fraction_of_run"] == list(contracts.WINDOW_FRACTION)
    ppo = methods.build_train_cfg("mc+ws", _Profile())["algorithm"]["group_schedules"]
    assert ppo["exploration"]["from"] == contracts.INITIAL_WEIGHTS["exploration"]
    assert ppo["exploration"]["to"] == contracts.FINAL_WEIGHTS["exploration"]
    assert (ppo["exploration"]["start"], ppo["exploration"]["end"]) == contracts.WINDOW_FRACTION


def test_the_store_accepts_exactly_the_outcomes(tmp_path):
    import sqlite3

    import pytest

    from cgx.errors import CgxError
    from cgx.store import Store

    with Store(tmp_path / "s.sqlite") as store:
        run_id, _ = store.register_run(task="t", method="m", variant="", seed=0, profile="p", config={},
                                       config_hash="h", total_updates=1, run_dir=str(tmp_path))
        for i, name in enumerate(contracts.OUTCOMES):
            store.write_episodes(run_id, i, True, [{"episode": 0, "outcome": name, "success": name == "success"}])
        # a run that declares no set of its own has cgx's: write_episodes names the stray outcome ...
        with pytest.raises(CgxError, match="outcome 'fell_over' is not one its task declares"):
            store.write_episodes(run_id, 99, True, [{"episode": 0, "outcome": "fell_over", "success": False}])
        with pytest.raises(sqlite3.IntegrityError):  # ... and the store's trigger refuses any other writer
            store.db.execute("INSERT INTO episodes (run_id, checkpoint, episode, outcome, success, deterministic) "
                             "VALUES (?, 99, 0, 'fell_over', 0, 1)", [run_id])
        assert store.episode_count(run_id) == len(contracts.OUTCOMES)


class _Profile:
    network, hidden_dims, rnn_hidden_dim, learning_rate = "mlp", [8], 8, 1e-3
    num_steps_per_env, updates, save_interval = 4, 10, 5
