#!/usr/bin/env python3
"""One DDPG update and one observation normaliser, computed independently.

The formulas of the reference's DDPG (Tonic's DeterministicQLearning,
DeterministicPolicyGradient and ActorCriticWithTargets, with PyTorch's
Adam) and of its MeanStd normaliser, written out here in NumPy float64
with the backward passes by hand, on a hand-built batch and fixed initial
weights. As in Tonic, the actor and the target actor read the raw
observations and only the critics read them normalised: Tonic's
`Actor.initialize` passes the normaliser to `ObservationEncoder.initialize`
as its second positional argument, `action_space`, so the actor's encoder
has none. The Rust test `train::rl::ddpg::tests::one_update_matches_numpy`
runs our trainer's batch step on the same inputs and compares.

    python3 scripts/ddpg_one_update.py   # rewrites host-sim/crates/ncap-train/tests/data/ddpg-one-update/case.json

Inputs are drawn once from a seeded NumPy stream and rounded to float32,
which is what the Rust side reads; the expected outputs are float64.
"""

import json
import os

import numpy as np

JOINTS = 2
DIM = JOINTS + 3 * (JOINTS + 1) + 1  # joints, body velocities, time feature
ACTOR_HIDDEN = [4]
CRITIC_HIDDEN = [5]
BATCH = 6
LR = 1e-3
TAU = 0.005
BETA1, BETA2, EPS = 0.9, 0.999, 1e-8
STD_FLOOR = 1e-2

rng = np.random.RandomState(20261217)


def f32(a):
    return np.asarray(a, dtype=np.float32).astype(np.float64)


def layers_of(sizes, flat):
    """Split a flat vector into (W (out, in), b (out)) per layer, in the
    project's order: each layer's weights row by row, then its biases."""
    out, k = [], 0
    for fan_in, fan_out in zip(sizes[:-1], sizes[1:]):
        w = flat[k:k + fan_in * fan_out].reshape(fan_out, fan_in)
        k += fan_in * fan_out
        b = flat[k:k + fan_out]
        k += fan_out
        out.append((w, b))
    assert k == len(flat)
    return out


def init(sizes):
    """Fixed weights, like torch.nn.Linear's U(±1/sqrt(fan_in)) but from this
    script's stream (the values, not the generator, are the test's input)."""
    parts = []
    for fan_in, fan_out in zip(sizes[:-1], sizes[1:]):
        bound = 1.0 / np.sqrt(fan_in)
        parts.append(rng.uniform(-bound, bound, fan_in * fan_out + fan_out))
    return f32(np.concatenate(parts))


def forward(sizes, flat, x, hidden, output):
    """Activations of every layer (input first) and pre-activations."""
    hs, zs = [x], []
    layers = layers_of(sizes, flat)
    for i, (w, b) in enumerate(layers):
        z = hs[-1] @ w.T + b
        zs.append(z)
        last = i == len(layers) - 1
        act = output if last else hidden
        hs.append(np.tanh(z) if act == "tanh" else np.maximum(z, 0.0) if act == "relu" else z)
    return hs, zs


def backward(sizes, flat, hs, zs, d_out, hidden, output):
    """Gradient of the loss wrt every parameter (flat order) and the input,
    given d(loss)/d(output)."""
    layers = layers_of(sizes, flat)
    grads = [None] * len(layers)
    g = d_out
    for i in reversed(range(len(layers))):
        last = i == len(layers) - 1
        act = output if last else hidden
        if act == "tanh":
            g = g * (1.0 - np.tanh(zs[i]) ** 2)
        elif act == "relu":
            g = g * (zs[i] > 0.0)
        w, _ = layers[i]
        grads[i] = (g.T @ hs[i], g.sum(axis=0))
        g = g @ w
    flat_grad = np.concatenate([np.concatenate([gw.ravel(), gb]) for gw, gb in grads])
    return flat_grad, g


def adam_first_step(params, grad):
    """PyTorch's Adam at its first step from zero moments."""
    m = (1 - BETA1) * grad
    v = (1 - BETA2) * grad * grad
    m_hat = m / (1 - BETA1)
    denom = np.sqrt(v) / np.sqrt(1 - BETA2) + EPS
    return params - LR * m_hat / denom


def normaliser_case():
    """MeanStd after two updates of 7 and 5 recorded observations."""
    first = f32(rng.normal(0.3, 2.0, (7, DIM)))
    second = f32(rng.normal(-0.1, 0.5, (5, DIM)))
    count, mean, mean_sq = 0, np.zeros(DIM), np.zeros(DIM)
    for block in (first, second):
        n = len(block)
        total = count + n
        mean = count / total * mean + n / total * block.mean(axis=0)
        mean_sq = count / total * mean_sq + n / total * (block ** 2).mean(axis=0)
        count = total
    std = np.maximum(np.sqrt(np.maximum(mean_sq - mean ** 2, 0.0)), STD_FLOOR)
    return {
        "observations": [first.tolist(), second.tolist()],
        "count": count,
        "mean": mean.tolist(),
        "mean_sq": mean_sq.tolist(),
        "std": std.tolist(),
    }


def main():
    actor_sizes = [DIM] + ACTOR_HIDDEN + [JOINTS]
    critic_sizes = [DIM + JOINTS] + CRITIC_HIDDEN + [1]
    actor, critic = init(actor_sizes), init(critic_sizes)
    # Targets a little apart from the online networks, as after training.
    target_actor = f32(actor + rng.normal(0, 0.05, actor.shape))
    target_critic = f32(critic + rng.normal(0, 0.05, critic.shape))
    norm_mean = f32(rng.normal(0, 0.5, DIM))
    norm_std = f32(rng.uniform(0.5, 2.0, DIM))
    obs = f32(rng.normal(0, 1.5, (BATCH, DIM)))
    next_obs = f32(rng.normal(0, 1.5, (BATCH, DIM)))
    actions = f32(rng.uniform(-1, 1, (BATCH, JOINTS)))
    rewards = f32(rng.uniform(0, 1, BATCH))
    # One terminal transition (discount 0), the rest γ = 0.99 in float32.
    discounts = f32(np.where(np.arange(BATCH) == 2, 0.0, 0.99))

    n_obs = f32((obs - norm_mean) / norm_std)
    n_next = f32((next_obs - norm_mean) / norm_std)

    # Critic: regress Q(s, a) on r + discount · Q'(s', μ'(s')); the target
    # actor reads s' raw, the target critic normalised.
    hs, _ = forward(actor_sizes, target_actor, next_obs, "relu", "tanh")
    next_actions = hs[-1]
    hs, _ = forward(critic_sizes, target_critic, np.hstack([n_next, next_actions]), "relu", None)
    targets = rewards + discounts * hs[-1][:, 0]
    hs, zs = forward(critic_sizes, critic, np.hstack([n_obs, actions]), "relu", None)
    q = hs[-1][:, 0]
    critic_loss = np.mean((q - targets) ** 2)
    d_q = (2.0 / BATCH) * (q - targets)[:, None]
    critic_grad, _ = backward(critic_sizes, critic, hs, zs, d_q, "relu", None)
    new_critic = adam_first_step(critic, critic_grad)

    # Actor: ascend Q(s, μ(s)) through the updated critic, held constant;
    # the actor reads s raw.
    ha, za = forward(actor_sizes, actor, obs, "relu", "tanh")
    mu = ha[-1]
    hc, zc = forward(critic_sizes, new_critic, np.hstack([n_obs, mu]), "relu", None)
    actor_loss = -np.mean(hc[-1][:, 0])
    d_out = -np.ones((BATCH, 1)) / BATCH
    _, d_input = backward(critic_sizes, new_critic, hc, zc, d_out, "relu", None)
    d_mu = d_input[:, DIM:]
    actor_grad, _ = backward(actor_sizes, actor, ha, za, d_mu, "relu", "tanh")
    new_actor = adam_first_step(actor, actor_grad)

    # Polyak averaging of both targets towards the updated networks.
    new_target_actor = target_actor * (1 - TAU) + TAU * new_actor
    new_target_critic = target_critic * (1 - TAU) + TAU * new_critic

    case = {
        "note": "written by scripts/ddpg_one_update.py; inputs are float32 values, outputs float64",
        "joints": JOINTS,
        "dim": DIM,
        "actor_hidden": ACTOR_HIDDEN,
        "critic_hidden": CRITIC_HIDDEN,
        "lr": LR,
        "tau": TAU,
        "inputs": {
            "actor": actor.tolist(),
            "critic": critic.tolist(),
            "target_actor": target_actor.tolist(),
            "target_critic": target_critic.tolist(),
            "normaliser_mean": norm_mean.tolist(),
            "normaliser_std": norm_std.tolist(),
            "observations": obs.ravel().tolist(),
            "next_observations": next_obs.ravel().tolist(),
            "actions": actions.ravel().tolist(),
            "rewards": rewards.tolist(),
            "discounts": discounts.tolist(),
        },
        "expected": {
            "critic_loss": float(critic_loss),
            "critic_grad": critic_grad.tolist(),
            "actor_loss": float(actor_loss),
            "actor_grad": actor_grad.tolist(),
            "critic": new_critic.tolist(),
            "actor": new_actor.tolist(),
            "target_actor": new_target_actor.tolist(),
            "target_critic": new_target_critic.tolist(),
        },
        "normaliser": normaliser_case(),
    }
    here = os.path.dirname(os.path.abspath(__file__))
    out = os.path.join(here, "..", "host-sim", "crates", "ncap-train", "tests", "data", "ddpg-one-update", "case.json")
    with open(out, "w") as f:
        json.dump(case, f, indent=1)
        f.write("\n")
    print(f"critic loss {critic_loss:.6f}, actor loss {actor_loss:.6f}; wrote {os.path.normpath(out)}")


if __name__ == "__main__":
    main()
