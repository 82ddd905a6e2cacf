"""The multi-critic maths as pure functions, against straightforward loops."""

import torch

from cgx.rl.multi_critic import mix_advantages, normalise, normalise_per_head, per_head_gae


def _random_rollout(T=13, N=5, H=3, seed=0):
    g = torch.Generator().manual_seed(seed)
    rewards = torch.randn(T, N, H, generator=g)
    values = torch.randn(T, N, H, generator=g)
    last_values = torch.randn(N, H, generator=g)
    terminal = torch.rand(T, N, generator=g) < 0.1
    time_outs = (torch.rand(T, N, generator=g) < 0.1) & ~terminal
    return rewards, values, last_values, terminal, time_outs


def _loop_gae(rewards, values, last_values, dones, gamma, lam):
    """One env, one head, one step at a time: the textbook recursion."""
    T, N, H = rewards.shape
    adv = torch.zeros(T, N, H, dtype=torch.float64)
    for h in range(H):
        for n in range(N):
            running = 0.0
            for t in reversed(range(T)):
                v_next = float(last_values[n, h]) if t == T - 1 else float(values[t + 1, n, h])
                nonterminal = 0.0 if bool(dones[t, n]) else 1.0
                delta = float(rewards[t, n, h]) + gamma * nonterminal * v_next - float(values[t, n, h])
                running = delta + gamma * lam * nonterminal * running
                adv[t, n, h] = running
    return adv, adv + values.double()


def test_per_head_gae_equals_loop_with_dones_and_time_outs():
    gamma, lam = 0.99, 0.95
    rewards, values, last_values, terminal, time_outs = _random_rollout()
    # Time-outs end the episode (done) and bootstrap each head with its own value, as the
    # algorithm does in process_env_step before GAE.
    boot = rewards.clone()
    for t in range(rewards.shape[0]):
        for n in range(rewards.shape[1]):
            if time_outs[t, n]:
                for h in range(rewards.shape[2]):
                    boot[t, n, h] = rewards[t, n, h] + gamma * values[t, n, h]
    dones = terminal | time_outs
    adv, ret = per_head_gae(boot, values, last_values, dones, gamma, lam)
    ref_adv, ref_ret = _loop_gae(boot, values, last_values, dones, gamma, lam)
    assert adv.shape == ret.shape == rewards.shape
    torch.testing.assert_close(adv.double(), ref_adv, atol=1e-5, rtol=1e-5)
    torch.testing.assert_close(ret.double(), ref_ret, atol=1e-5, rtol=1e-5)
    # Dones given as (T, N, 1) (rsl_rl's storage layout) give the same answer.
    adv2, _ = per_head_gae(boot, values, last_values, dones.unsqueeze(-1).byte(), gamma, lam)
    torch.testing.assert_close(adv2, adv)


def test_heads_are_independent():
    """Changing one head's rewards changes only that head's advantages."""
    rewards, values, last_values, terminal, _ = _random_rollout(seed=1)
    adv, _ = per_head_gae(rewards, values, last_values, terminal, 0.99, 0.95)
    rewards2 = rewards.clone()
    rewards2[..., 1] += 5.0
    adv2, _ = per_head_gae(rewards2, values, last_values, terminal, 0.99, 0.95)
    torch.testing.assert_close(adv2[..., [0, 2]], adv[..., [0, 2]])
    assert not torch.allclose(adv2[..., 1], adv[..., 1])


def test_raw_mix_equals_single_critic_gae_on_weighted_reward():
    gamma, lam = 0.99, 0.95
    rewards, values, last_values, terminal, _ = _random_rollout(T=20, N=7, H=3, seed=2)
    w = torch.tensor([0.75, 0.1, 0.15])
    adv, _ = per_head_gae(rewards, values, last_values, terminal, gamma, lam)
    mixed = mix_advantages(adv, w)
    single, _ = per_head_gae((rewards * w).sum(-1, keepdim=True), (values * w).sum(-1, keepdim=True),
                             (last_values * w).sum(-1, keepdim=True), terminal, gamma, lam)
    torch.testing.assert_close(mixed, single, atol=1e-5, rtol=1e-5)
    # ... whereas per-head normalisation does not (the property that makes the heads matter).
    scaled = adv * torch.tensor([1.0, 50.0, 0.01])
    normed = mix_advantages(normalise_per_head(scaled), w)
    torch.testing.assert_close(normed, mix_advantages(normalise_per_head(adv), w), atol=1e-5, rtol=1e-4)
    assert not torch.allclose(normalise(mix_advantages(scaled, w)), normalise(mixed), atol=1e-2)


def test_normalise_per_head_and_std_floor():
    x = torch.randn(10, 4, 2, generator=torch.Generator().manual_seed(3)) * torch.tensor([3.0, 1e-2]) + torch.tensor([1.0, -2.0])
    n = normalise_per_head(x)
    flat = n.reshape(-1, 2)
    torch.testing.assert_close(flat.mean(0), torch.zeros(2), atol=1e-4, rtol=0)
    torch.testing.assert_close(flat.std(0), torch.ones(2), atol=1e-4, rtol=0)
    # With a floor, the nearly constant head stays small instead of being blown up.
    f = normalise_per_head(x, std_floor=0.5).reshape(-1, 2)
    assert f[:, 1].std() < 0.05
    torch.testing.assert_close(f[:, 0], flat[:, 0])
    # H = 1 is rsl_rl's whole-rollout normalisation.
    y = torch.randn(6, 3, 1)
    torch.testing.assert_close(normalise_per_head(y), normalise(y))
