"""Multi-Critic PPO on rsl-rl-lib 5.x: one value head per reward group, per-head GAE, mixed advantages.

The paper's maths (docs/design.md, "Simulation and the learner"):

- the env returns a reward per group, ``extras["reward_groups"]`` (N, G);
- the critic is one trunk (MLP, or LSTM + MLP) that branches at its last layer into H value heads
  (rsl_rl's models take ``output_dim``, so that is ``output_dim=H``);
- per head h: TD error and GAE, time-outs bootstrapped with that head's own value;
- each head's advantage is normalised over the rollout, then mixed ``A = sum_h w_h A_h``;
- value loss ``sum_h w_h * (clipped) MSE_h``.

Mixing *raw* advantages instead gives exactly single-critic GAE on the weighted reward with
``V = sum_h w_h V_h`` (GAE is linear); per-head normalisation is what makes the weights
scale-free. The raw mix stays available (``advantage_mix="raw"``) for ablations.

The single-critic baselines (``ppo``, ``ppo+ws``) run through the same class with
``multi_critic=False``: the groups are scalarised with the (fixed or scheduled) weights into one
reward, so with a schedule the single critic sees a moving target, as in the paper.

The weight schedule is driven by the algorithm's own ``update_count`` (updates completed), saved
in and restored from the checkpoint. rsl_rl's runner re-runs the saved iteration index on resume,
so its iteration number is not a reliable clock.

The stock ``OnPolicyRunner`` loads this class through
``cfg["algorithm"]["class_name"] = "cgx.rl.multi_critic:MultiCriticPPO"``; everything the stock
PPO does that is not the value/advantage maths (acting, adaptive KL learning rate, clipped
surrogate, entropy, gradient clipping, normaliser updates, export) is inherited or kept identical.
"""

from __future__ import annotations

from typing import Any, Callable, Mapping, Sequence

import torch
import torch.nn as nn
from tensordict import TensorDict

from rsl_rl.algorithms import PPO
from rsl_rl.storage import RolloutStorage
from rsl_rl.utils import resolve_class, resolve_obs_groups

from cgx.errors import CgxError
from cgx.contracts import schedules
from cgx.rl.methods import MULTI_CRITIC_MIXES as ADVANTAGE_MIXES
CHECKPOINT_KEY = "cgx_multi_critic"


# ---------------------------------------------------------------------------------------------
# Pure maths
# ---------------------------------------------------------------------------------------------


def per_head_gae(
    rewards: torch.Tensor,
    values: torch.Tensor,
    last_values: torch.Tensor,
    dones: torch.Tensor,
    gamma: float,
    lam: float,
) -> tuple[torch.Tensor, torch.Tensor]:
    """GAE for every head at once.

    Args:
        rewards: (T, N, H) per-head rewards (time-out bootstrap already added).
        values: (T, N, H) per-head values V_h(s_t).
        last_values: (N, H) per-head values of the state after the last step.
        dones: (T, N) or (T, N, 1); 1 where the episode ended at step t (terminal or time-out).
    Returns:
        ``(advantages, returns)``, both (T, N, H). ``advantages = returns - values`` is computed in
        the same order as rsl_rl's PPO so that H = 1 reproduces it bit for bit.
    """
    if rewards.shape != values.shape or rewards.dim() != 3:
        raise ValueError(f"rewards {tuple(rewards.shape)} and values {tuple(values.shape)} must both be (T, N, H)")
    steps = rewards.shape[0]
    not_done = 1.0 - dones.float().reshape(steps, -1, 1)
    returns = torch.empty_like(rewards)
    advantage = torch.zeros_like(last_values)
    next_values = last_values
    for t in reversed(range(steps)):
        delta = rewards[t] + not_done[t] * gamma * next_values - values[t]
        advantage = delta + not_done[t] * gamma * lam * advantage
        returns[t] = advantage + values[t]
        next_values = values[t]
    return returns - values, returns


def normalise_per_head(advantages: torch.Tensor, std_floor: float = 0.0, eps: float = 1e-8) -> torch.Tensor:
    """Normalise each head's advantages (last dim) over the whole rollout.

    ``std_floor`` keeps a head whose advantages are almost constant (a group that stopped paying,
    say) from being blown up to unit scale; 0 reproduces rsl_rl's normalisation.
    """
    flat = advantages.reshape(-1, advantages.shape[-1])
    mean = flat.mean(dim=0)
    std = flat.std(dim=0)
    if std_floor > 0.0:
        std = std.clamp_min(std_floor)
    return (advantages - mean) / (std + eps)


def mix_advantages(advantages: torch.Tensor, weights: torch.Tensor) -> torch.Tensor:
    """``A = sum_h w_h A_h``: (T, N, H) x (H,) -> (T, N, 1)."""
    return (advantages * weights).sum(dim=-1, keepdim=True)


def normalise(x: torch.Tensor, eps: float = 1e-8) -> torch.Tensor:
    """rsl_rl's whole-rollout advantage normalisation."""
    return (x - x.mean()) / (x.std() + eps)


# ---------------------------------------------------------------------------------------------
# Storage
# ---------------------------------------------------------------------------------------------


class MultiCriticStorage(RolloutStorage):
    """rsl_rl's RolloutStorage with rewards, values and returns of shape (T, N, H).

    Advantages stay (T, N, 1): they hold the mixed advantage the policy is trained on, so the
    stock mini-batch generators (flat and recurrent) work unchanged.
    """

    def __init__(self, num_heads: int, num_envs: int, num_transitions_per_env: int, obs: TensorDict,
                 actions_shape: Sequence[int], device: str = "cpu") -> None:
        super().__init__("rl", num_envs, num_transitions_per_env, obs, list(actions_shape), device)
        self.num_heads = int(num_heads)
        shape = (num_transitions_per_env, num_envs, self.num_heads)
        self.rewards = torch.zeros(shape, device=self.device)
        self.values = torch.zeros(shape, device=self.device)
        self.returns = torch.zeros(shape, device=self.device)

    def add_transition(self, transition: RolloutStorage.Transition) -> None:
        # The parent writes rewards through ``view(-1, 1)``; give it one column, then write all H.
        rewards = transition.rewards
        if rewards.shape != (self.num_envs, self.num_heads):
            raise ValueError(f"transition rewards {tuple(rewards.shape)} != (num_envs, heads) {(self.num_envs, self.num_heads)}")
        step = self.step
        transition.rewards = rewards[:, 0].contiguous()
        try:
            super().add_transition(transition)
        finally:
            transition.rewards = rewards
        self.rewards[step].copy_(rewards)


# ---------------------------------------------------------------------------------------------
# Algorithm
# ---------------------------------------------------------------------------------------------


def scale_output_layer(model: nn.Module, out_features: int, gain: float) -> None:
    """Scale the weights of ``model``'s last ``Linear`` (the one with ``out_features`` outputs) by
    ``gain`` and zero its bias.

    Why (``algorithm.actor_output_init_gain``, off by default): rsl_rl's default init gives the
    untrained actor a mean action of about +-0.1 per dimension, the same for every env. For a
    velocity-commanded base that is a constant 0.1 m/s drift, 1 m per 10 s episode, towards or
    away from the object depending on the seed (measured: reports/tuning.md). A small gain makes
    the first policy "stand still, default arm" (action 0) plus the exploration noise.
    """
    last = [m for m in model.modules() if isinstance(m, nn.Linear) and m.out_features == out_features]
    if not last:
        raise CgxError(f"actor_output_init_gain: no Linear layer with {out_features} outputs in the actor")
    with torch.no_grad():
        last[-1].weight.mul_(gain)
        last[-1].bias.zero_()


class MultiCriticPPO(PPO):
    """PPO with one critic head per reward group (or one scalarised critic), scheduled weights.

    Extra constructor arguments (all JSON data, they live in ``train_cfg["algorithm"]``):
        group_names: the env's reward-group columns, in order (``env.group_names``).
        groups: the groups this method uses, in head order (a subset of ``group_names``; a group
            not listed is ignored, e.g. ``mc+ws-noexp`` drops ``exploration``).
        multi_critic: True: one head per group; False: one head on the weighted sum of groups.
        group_schedules: group -> schedule spec (see :mod:`cgx.contracts.schedules`); one per group.
        total_updates: the run's planned updates, for schedule windows given as fractions.
        advantage_mix: ``"normalised"`` (per-head normalisation, then the weighted sum; the
            paper's method) or ``"raw"`` (weighted sum of raw advantages, then rsl_rl's
            normalisation; equals single-critic GAE on the weighted reward).
        advantage_std_floor: lower bound on each head's advantage std in the normalised mix.
        terminal_bootstrap_groups: heads (multi-critic only) that bootstrap at *every* episode end,
            not only at time-outs: for them a terminal state is not the end of their return. Off by
            default (the paper's maths). Why it exists: a group that is negative every step (the
            regularisation penalties) otherwise rewards ending the episode early (see
            reports/tuning.md).
    """

    def __init__(
        self,
        actor: nn.Module,
        critic: nn.Module,
        storage: MultiCriticStorage,
        *,
        group_names: Sequence[str],
        groups: Sequence[str],
        group_schedules: Mapping[str, Mapping[str, Any]],
        multi_critic: bool = True,
        total_updates: int | None = None,
        advantage_mix: str = "normalised",
        advantage_std_floor: float = 0.0,
        terminal_bootstrap_groups: Sequence[str] = (),
        std_schedule: Mapping[str, Any] | None = None,
        **ppo_kwargs: Any,
    ) -> None:
        if ppo_kwargs.get("rnd_cfg") or ppo_kwargs.get("symmetry_cfg"):
            raise CgxError("MultiCriticPPO does not support rsl_rl's RND or symmetry extensions")
        if ppo_kwargs.get("normalize_advantage_per_mini_batch"):
            raise CgxError("MultiCriticPPO normalises each head over the rollout; "
                           "normalize_advantage_per_mini_batch must be false")
        if advantage_mix not in ADVANTAGE_MIXES:
            raise CgxError(f"algorithm.advantage_mix = {advantage_mix!r}: must be one of {', '.join(ADVANTAGE_MIXES)}")
        if advantage_std_floor < 0:
            raise CgxError(f"algorithm.advantage_std_floor = {advantage_std_floor!r}: must be >= 0")
        super().__init__(actor, critic, storage, **ppo_kwargs)

        self.group_names = tuple(group_names)
        self.groups = tuple(groups)
        if not self.groups:
            raise CgxError("algorithm.groups: at least one reward group is needed")
        unknown = [g for g in self.groups if g not in self.group_names]
        if unknown:
            raise CgxError(f"algorithm.groups = {list(self.groups)}: {unknown} not among the env's groups {list(self.group_names)}")
        if set(group_schedules) != set(self.groups):
            raise CgxError(f"algorithm.group_schedules: keys {sorted(group_schedules)} must be exactly the groups {list(self.groups)}")
        self.group_schedules = {g: schedules.validate(group_schedules[g], f"algorithm.group_schedules.{g}") for g in self.groups}
        self.multi_critic = bool(multi_critic)
        self.num_heads = len(self.groups) if self.multi_critic else 1
        if storage.num_heads != self.num_heads:
            raise CgxError(f"storage has {storage.num_heads} heads, the method needs {self.num_heads}")
        self.total_updates = total_updates
        self.advantage_mix = advantage_mix
        self.advantage_std_floor = float(advantage_std_floor)
        bad = [g for g in terminal_bootstrap_groups if g not in self.groups]
        if bad or (terminal_bootstrap_groups and not self.multi_critic):
            raise CgxError(f"algorithm.terminal_bootstrap_groups = {list(terminal_bootstrap_groups)}: needs a multi-critic "
                           f"method and groups among {list(self.groups)}")
        self.terminal_bootstrap = torch.tensor([g in terminal_bootstrap_groups for g in self.groups],
                                               dtype=torch.float, device=self.device)
        self.group_index = torch.tensor([self.group_names.index(g) for g in self.groups], device=self.device)

        self.std_schedule = None
        if std_schedule is not None:
            self.std_schedule = schedules.validate(std_schedule, "algorithm.std_schedule")
            dist = getattr(self.actor, "distribution", None)
            if dist is None or getattr(dist, "std_type", None) != "scalar":
                raise CgxError("algorithm.std_schedule needs a Gaussian actor with a scalar std (std_type: scalar)")
            dist.std_param.requires_grad_(False)  # set by the schedule, not learned
            dist.std_range = [1e-6, 1e6]  # the schedule's value is the std (no clamp in between)

        self.update_count = 0
        """Updates completed; the clock of the weight and std schedules (saved in checkpoints)."""
        self.env_set_group_weights: Callable[[torch.Tensor], None] | None = None
        """Set by :meth:`construct_algorithm`: keeps the env's scalar (logged) reward on our weights."""
        self._adv_stats: dict[str, float] = {}
        self._refresh_weights()

    # -- weights ----------------------------------------------------------------------------------

    def _refresh_weights(self) -> None:
        w = schedules.weights(self.group_schedules, self.groups, self.update_count, self.total_updates)
        self.reward_weights = torch.tensor(w, dtype=torch.float, device=self.device)
        # Weights of the value heads in the advantage mix and the value loss.
        self.head_weights = self.reward_weights if self.multi_critic else torch.ones(1, device=self.device)
        if self.env_set_group_weights is not None:
            self.env_set_group_weights(self.env_weights())
        if self.std_schedule is not None:
            with torch.no_grad():
                self.actor.distribution.std_param.fill_(schedules.value(self.std_schedule, self.update_count, self.total_updates))

    def env_weights(self) -> torch.Tensor:
        """The current weights over all of the env's groups (0 for groups the method ignores)."""
        full = torch.zeros(len(self.group_names), dtype=torch.float, device=self.device)
        full[self.group_index] = self.reward_weights
        return full

    @property
    def group_weights(self) -> dict[str, float]:
        """Current weight of every env group, by name (for logging and the ``schedule`` report)."""
        return dict(zip(self.group_names, self.env_weights().tolist()))

    @property
    def head_names(self) -> tuple[str, ...]:
        return self.groups if self.multi_critic else ("scalar",)

    # -- rollout ----------------------------------------------------------------------------------

    def process_env_step(self, obs: TensorDict, rewards: torch.Tensor, dones: torch.Tensor,
                         extras: dict[str, Any]) -> None:
        """Record one step. The env's scalar ``rewards`` are not used: the groups are."""
        if "reward_groups" not in extras:
            raise CgxError("MultiCriticPPO needs extras['reward_groups'] (N, groups) from the env")
        # Advanced indexing copies: the time-out bootstrap below never writes into the env's buffer.
        group_rewards = extras["reward_groups"].to(self.device)[:, self.group_index].float()
        if self.multi_critic:
            self.transition.rewards = group_rewards
        else:
            self.transition.rewards = (group_rewards * self.reward_weights).sum(dim=-1, keepdim=True)
        self.transition.dones = dones
        # Per-head bootstrap on time-outs: r_h += gamma * V_h(s).
        if "time_outs" in extras:
            time_outs = extras["time_outs"].to(self.device).unsqueeze(1)
            self.transition.rewards = self.transition.rewards + self.gamma * self.transition.values * time_outs
        if self.multi_critic and bool(self.terminal_bootstrap.any()):
            ended = dones.to(self.device).float().reshape(-1, 1)
            if "time_outs" in extras:
                ended = ended * (1.0 - extras["time_outs"].to(self.device).float().reshape(-1, 1))
            self.transition.rewards = self.transition.rewards + self.gamma * self.transition.values * ended * self.terminal_bootstrap
        self.storage.add_transition(self.transition)
        self.transition.clear()
        self.actor.reset(dones)
        self.critic.reset(dones)

    def compute_returns(self, obs: TensorDict) -> None:
        st = self.storage
        critic_hidden_state = self.critic.get_hidden_state()
        last_values = self.critic(obs).detach()
        self.critic.reset(hidden_state=critic_hidden_state)
        advantages, returns = per_head_gae(st.rewards, st.values, last_values, st.dones, self.gamma, self.lam)
        st.returns.copy_(returns)
        stds = advantages.reshape(-1, self.num_heads).std(dim=0)
        self._adv_stats = {f"adv_std/{n}": float(s) for n, s in zip(self.head_names, stds.tolist())}
        if self.advantage_mix == "normalised":
            st.advantages = mix_advantages(normalise_per_head(advantages, self.advantage_std_floor), self.head_weights)
        else:
            st.advantages = normalise(mix_advantages(advantages, self.head_weights))

    # -- learning ---------------------------------------------------------------------------------

    def update(self) -> dict[str, float]:  # noqa: C901 - kept parallel to rsl_rl's PPO.update
        """PPO update with the weighted multi-head value loss; everything else as rsl_rl's PPO."""
        head_w = self.head_weights
        mean_value_loss = 0.0
        mean_surrogate_loss = 0.0
        mean_entropy = 0.0
        mean_head_losses = torch.zeros(self.num_heads, device=self.device)

        if self.actor.is_recurrent or self.critic.is_recurrent:
            generator = self.storage.recurrent_mini_batch_generator(self.num_mini_batches, self.num_learning_epochs)
        else:
            generator = self.storage.mini_batch_generator(self.num_mini_batches, self.num_learning_epochs)

        for batch in generator:
            with torch.amp.autocast(device_type=torch.device(self.device).type, enabled=self.use_mixed_precision,
                                    dtype=torch.bfloat16):
                self.actor(batch.observations, masks=batch.masks, hidden_state=batch.hidden_states[0],
                           stochastic_output=True)
                actions_log_prob = self.actor.get_output_log_prob(batch.actions)
                values = self.critic(batch.observations, masks=batch.masks, hidden_state=batch.hidden_states[1])
                distribution_params = self.actor.output_distribution_params
                entropy = self.actor.output_entropy

                if self.desired_kl is not None and self.schedule == "adaptive":
                    self._adapt_learning_rate(batch.old_distribution_params, distribution_params)

                ratio = torch.exp(actions_log_prob - torch.squeeze(batch.old_actions_log_prob))
                surrogate = -torch.squeeze(batch.advantages) * ratio
                surrogate_clipped = -torch.squeeze(batch.advantages) * torch.clamp(
                    ratio, 1.0 - self.clip_param, 1.0 + self.clip_param)
                surrogate_loss = torch.max(surrogate, surrogate_clipped).mean()

                # Value loss: sum_h w_h * (clipped) MSE_h.
                if self.use_clipped_value_loss:
                    value_clipped = batch.values + (values - batch.values).clamp(-self.clip_param, self.clip_param)
                    value_losses = torch.max((values - batch.returns).pow(2), (value_clipped - batch.returns).pow(2))
                else:
                    value_losses = (batch.returns - values).pow(2)
                head_losses = value_losses.reshape(-1, self.num_heads).mean(dim=0)
                value_loss = (head_losses * head_w).sum()

                loss = surrogate_loss + self.value_loss_coef * value_loss - self.entropy_coef * entropy.mean()

            self.optimizer.zero_grad()
            loss.backward()
            if self.is_multi_gpu:
                self.reduce_parameters()
            nn.utils.clip_grad_norm_(self.actor.parameters(), self.max_grad_norm)
            nn.utils.clip_grad_norm_(self.critic.parameters(), self.max_grad_norm)
            self.optimizer.step()

            mean_value_loss += value_loss.item()
            mean_surrogate_loss += surrogate_loss.item()
            mean_entropy += entropy.mean().item()
            mean_head_losses += head_losses.detach()

        obs = self.storage.observations.flatten(0, 1)
        self.actor.update_normalization(obs)
        self.critic.update_normalization(obs)

        num_updates = self.num_learning_epochs * self.num_mini_batches
        loss_dict = {
            "value": mean_value_loss / num_updates,
            "surrogate": mean_surrogate_loss / num_updates,
            "entropy": mean_entropy / num_updates,
        }
        if self.multi_critic:
            for name, v in zip(self.head_names, (mean_head_losses / num_updates).tolist()):
                loss_dict[f"value/{name}"] = v
        loss_dict.update(self._adv_stats)
        # The weights this update used (TensorBoard: Loss/weight/<group>).
        for name, w in self.group_weights.items():
            loss_dict[f"weight/{name}"] = w

        self.storage.clear()
        self.update_count += 1
        self._refresh_weights()
        return loss_dict

    def _adapt_learning_rate(self, old_params: tuple[torch.Tensor, ...], new_params: tuple[torch.Tensor, ...]) -> None:
        """rsl_rl's adaptive-KL learning-rate rule, unchanged."""
        with torch.inference_mode():
            kl_mean = torch.mean(self.actor.get_kl_divergence(old_params, new_params))
            if self.is_multi_gpu:
                torch.distributed.all_reduce(kl_mean, op=torch.distributed.ReduceOp.SUM)
                kl_mean /= self.gpu_world_size
            if self.gpu_global_rank == 0:
                if kl_mean > self.desired_kl * 2.0:
                    self.learning_rate = max(1e-5, self.learning_rate / 1.5)
                elif kl_mean < self.desired_kl / 2.0 and kl_mean > 0.0:
                    self.learning_rate = min(1e-2, self.learning_rate * 1.5)
            if self.is_multi_gpu:
                lr_tensor = torch.tensor(self.learning_rate, device=self.device)
                torch.distributed.broadcast(lr_tensor, src=0)
                self.learning_rate = lr_tensor.item()
            for param_group in self.optimizer.param_groups:
                param_group["lr"] = self.learning_rate

    # -- checkpoints ------------------------------------------------------------------------------

    def save(self) -> dict:
        saved = super().save()
        saved[CHECKPOINT_KEY] = {
            "update_count": self.update_count,
            "groups": list(self.groups),
            "multi_critic": self.multi_critic,
            "weights": self.group_weights,
        }
        return saved

    def load(self, loaded_dict: dict, load_cfg: dict | None, strict: bool) -> bool:
        """Load as rsl_rl's PPO, plus the update counter (``load_cfg["update_count"]``, default on)."""
        state = loaded_dict.get(CHECKPOINT_KEY)
        if state is not None and strict and (list(state["groups"]) != list(self.groups)
                                             or bool(state["multi_critic"]) != self.multi_critic):
            raise CgxError(f"checkpoint was trained with groups {state['groups']} (multi_critic={state['multi_critic']}), "
                           f"this method uses {list(self.groups)} (multi_critic={self.multi_critic})")
        load_iteration = super().load(loaded_dict, load_cfg, strict)
        if state is not None and (load_cfg is None or load_cfg.get("update_count", True)):
            self.update_count = int(state["update_count"])
            self._refresh_weights()
        return load_iteration

    # -- construction -----------------------------------------------------------------------------

    @staticmethod
    def construct_algorithm(obs: TensorDict, env: Any, cfg: dict, device: str) -> "MultiCriticPPO":
        """As rsl_rl's ``PPO.construct_algorithm``, with H critic outputs and the multi-head storage."""
        alg_class, alg_cfg = resolve_class(cfg["algorithm"])
        actor_class, actor_cfg = resolve_class(cfg["actor"])
        critic_class, critic_cfg = resolve_class(cfg["critic"])
        cfg["obs_groups"] = resolve_obs_groups(obs, cfg["obs_groups"], ["actor", "critic"])

        group_names = alg_cfg.pop("group_names", None) or getattr(env, "group_names", None)
        if group_names is None:
            raise CgxError("MultiCriticPPO needs the env's reward groups (env.group_names)")
        groups = alg_cfg.get("groups", list(group_names))
        alg_cfg["groups"] = groups
        num_heads = len(groups) if alg_cfg.get("multi_critic", True) else 1

        actor = actor_class(obs, cfg["obs_groups"], "actor", env.num_actions, **actor_cfg).to(device)
        gain = alg_cfg.pop("actor_output_init_gain", None)
        if gain is not None:
            scale_output_layer(actor, env.num_actions, float(gain))
        if alg_cfg.pop("share_cnn_encoders", None):
            critic_cfg["cnns"] = actor.cnns
        critic = critic_class(obs, cfg["obs_groups"], "critic", num_heads, **critic_cfg).to(device)
        storage = MultiCriticStorage(num_heads, env.num_envs, cfg["num_steps_per_env"], obs, [env.num_actions], device)
        alg = alg_class(actor, critic, storage, device=device, group_names=list(group_names), **alg_cfg,
                        multi_gpu_cfg=cfg.get("multi_gpu"))
        if hasattr(env, "set_group_weights"):
            alg.env_set_group_weights = env.set_group_weights
            alg._refresh_weights()
        alg.compile(cfg.get("torch_compile_mode"))
        return alg
