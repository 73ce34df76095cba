"""Make the Tonic-checkpoint fixtures of host-sim/tests/tonic_import.rs.

Needs PyTorch and dm_control (not the project's CI); run once, and commit
what it writes:

    pip install torch dm_control
    python scripts/tonic_fixture.py host-sim/tests/fixtures/tonic

The reference (nikhilxb/ncap-swimmer) is a research repository, not an
installable package, so this script builds a PyTorch module with the
reference's structure, written here from its published description: the
parameter names of its `SwimmerModule` (a `ParameterDict` called
`params`, one-element float32 parameters), the sign constraints applied in
the forward pass by clamping, the oscillator phase read from the time
feature as Tonic's `SwimmerActor` does, and an agent model with Tonic's
attribute names (`actor.swimmer`, `critic`, `target_actor`,
`target_critic`, `observation_normalizer._mean`/`_std`), saved as Tonic's
`Agent.save` saves it: `torch.save(model.state_dict(), path)`.

It writes:
- `ncap-ddpg.pt`: a DDPG agent's state dict, shared, sign-constrained;
- `ncap-module.pt`: the same circuit as a bare `SwimmerModule` state
  dict, which does not say its joint count;
- `ncap-unshared.pt`: a bare `SwimmerModule` state dict, unshared, with
  raw values on both sides of zero (the constraint clamps some);
- `episode.json`: for each, a 300-step closed-loop episode on
  dm_control's 5-joint swimmer: the float32 joint angles the module read
  at each step and the float32 actions it returned;
- `mlp-ddpg.pt`: a DDPG agent with Tonic's MLP actor (ReLU torso,
  `DeterministicPolicyHead`: `actor.head.action_layer.0`), and
  `mlp-ppo.pt`: a PPO agent's (tanh torso, Gaussian head with
  `actor.head.loc_layer.0` and `log_scale`), both reading the raw
  observation (joint angles, body velocities, time feature), whose
  episodes record the whole float32 observation each actor read;
- the hostile ones: `foreign.pt` (a convolution, no actor at all),
  `mlp-no-head.pt` (an MLP torso without its head), `missing.pt` (no `muscle_contra`), `nan.pt` (a NaN
  weight), `shape.pt` (a two-element weight).
"""

import json
import math
import sys
from pathlib import Path

import numpy as np
import torch
from dm_control.suite import swimmer as dmc_swimmer
from torch import nn

JOINTS = 5
STEPS = 300
PERIOD = 60
EPISODE_SEED = 3


class ReferenceSwimmer(nn.Module):
    """The reference's circuit for the swim task (proprioception and head
    oscillators on, navigation inputs off), with its parameter names."""

    def __init__(self, joints: int, shared: bool, values: dict[str, float]):
        super().__init__()
        self.joints, self.shared = joints, shared
        self.params = nn.ParameterDict(
            {k: nn.Parameter(torch.tensor([v], dtype=torch.float32)) for k, v in values.items()}
        )

    def weight(self, shared_name: str, name: str, sign: int) -> torch.Tensor:
        w = self.params[shared_name if self.shared else name]
        return w.clamp(min=0) if sign > 0 else w.clamp(max=0)

    def forward(self, observation: torch.Tensor) -> torch.Tensor:
        n = self.joints
        limit = 2 * np.pi / (n + 1)
        q = torch.clamp(observation[..., :n] / limit, min=-1, max=1)
        qd, qv = q.clamp(min=0, max=1), q.clamp(min=-1, max=0).neg()
        # The time feature, -1 at reset and +1 at step 1000, back to a step.
        t = (observation[..., -1:] + 1) / 2 * 1000
        phase = t.round().remainder(PERIOD)
        od = (phase < PERIOD // 2).float()
        ov = 1 - od
        out = []
        for i in range(n):
            bd = torch.zeros_like(q[..., :1])
            bv = torch.zeros_like(q[..., :1])
            if i > 0:
                bd = bd + qd[..., i - 1 : i] * self.weight("bneuron_prop", f"bneuron_d_prop_{i}", 1)
                bv = bv + qv[..., i - 1 : i] * self.weight("bneuron_prop", f"bneuron_v_prop_{i}", 1)
            else:
                bd = bd + od * self.weight("bneuron_osc", "bneuron_d_osc_0", 1)
                bv = bv + ov * self.weight("bneuron_osc", "bneuron_v_osc_0", 1)
            bd, bv = bd.clamp(0, 1), bv.clamp(0, 1)
            md = (bd * self.weight("muscle_ipsi", f"muscle_d_d_{i}", 1)
                  + bv * self.weight("muscle_contra", f"muscle_d_v_{i}", -1)).clamp(0, 1)
            mv = (bv * self.weight("muscle_ipsi", f"muscle_v_v_{i}", 1)
                  + bd * self.weight("muscle_contra", f"muscle_v_d_{i}", -1)).clamp(0, 1)
            out.append(md - mv)
        return torch.cat(out, -1)


class Actor(nn.Module):
    def __init__(self, swimmer: nn.Module):
        super().__init__()
        self.swimmer = swimmer


class MLP(nn.Module):
    def __init__(self, sizes: list[int]):
        super().__init__()
        layers: list[nn.Module] = []
        for a, b in zip(sizes[:-1], sizes[1:]):
            layers += [nn.Linear(a, b), nn.ReLU()]
        self.model = nn.Sequential(*layers)


class ValueHead(nn.Module):
    def __init__(self, inputs: int):
        super().__init__()
        self.v_layer = nn.Linear(inputs, 1)


class Critic(nn.Module):
    def __init__(self, inputs: int):
        super().__init__()
        self.torso = MLP([inputs, 16, 16])
        self.head = ValueHead(16)


class MeanStd(nn.Module):
    def __init__(self, width: int):
        super().__init__()
        g = torch.Generator().manual_seed(7)
        self._mean = nn.Parameter(torch.randn(width, generator=g), requires_grad=False)
        self._std = nn.Parameter(torch.rand(width, generator=g) + 0.5, requires_grad=False)


class MlpActor(nn.Module):
    """Tonic's `Actor(ObservationEncoder, MLP, head)`, by attribute name."""

    def __init__(self, width: int, hidden: list[int], activation: type, head: str):
        super().__init__()
        layers: list[nn.Module] = []
        for a, b in zip([width] + hidden[:-1], hidden):
            layers += [nn.Linear(a, b), activation()]
        self.torso = nn.Module()
        self.torso.model = nn.Sequential(*layers)
        self.head = nn.Module()
        layer = nn.Sequential(nn.Linear(hidden[-1], JOINTS), nn.Tanh())
        setattr(self.head, head, layer)
        if head == "loc_layer":
            self.head.log_scale = nn.Parameter(torch.zeros(1, JOINTS))
        self.head_name = head

    def forward(self, observation: torch.Tensor) -> torch.Tensor:
        # The mean action: what a greedy test and the chip run.
        return getattr(self.head, self.head_name)(self.torso.model(observation))


class Agent(nn.Module):
    """Tonic's ActorCriticWithTargets, by attribute name."""

    def __init__(self, actor: nn.Module, observation: int):
        super().__init__()
        torch.manual_seed(0)
        self.actor = actor
        self.critic = Critic(observation + JOINTS)
        self.target_actor = Actor(ReferenceSwimmer(JOINTS, True, dict(SHARED)))
        self.target_critic = Critic(observation + JOINTS)
        self.observation_normalizer = MeanStd(observation)


# Away from the initial ±1 so a swapped name would show.
SHARED = {"bneuron_prop": 0.8734, "bneuron_osc": 1.4211, "muscle_ipsi": 0.9572, "muscle_contra": -1.2367}


def unshared_values() -> dict[str, float]:
    rng = np.random.default_rng(11)
    exc = lambda: float(rng.uniform(-0.3, 1.6))  # noqa: E731
    inh = lambda: float(rng.uniform(-1.6, 0.3))  # noqa: E731
    v: dict[str, float] = {}
    for i in range(JOINTS):
        if i > 0:
            v[f"bneuron_d_prop_{i}"], v[f"bneuron_v_prop_{i}"] = exc(), exc()
        else:
            v["bneuron_d_osc_0"], v["bneuron_v_osc_0"] = exc(), exc()
        v[f"muscle_d_d_{i}"], v[f"muscle_d_v_{i}"] = exc(), inh()
        v[f"muscle_v_v_{i}"], v[f"muscle_v_d_{i}"] = exc(), inh()
    # Inhibitory raw values above zero in body modules, whose B-neurons are
    # active: clamped to 0 here, they would excite without the constraint,
    # so the episode tells a constrained import from an unconstrained one.
    v["muscle_v_d_2"], v["muscle_d_v_3"] = 0.35, 0.42
    return v


def short(values: torch.Tensor) -> list[float]:
    """float32 values as their shortest decimals (which read back exactly)."""
    return [float(str(np.float32(v))) for v in values.tolist()]


def episode(module: nn.Module, observations_too: bool = False) -> dict:
    """Closed loop on dm_control's swimmer: what the module read and did."""
    env = dmc_swimmer.swimmer(n_links=JOINTS + 1, random=EPISODE_SEED)
    ts = env.reset()
    angles, observations, actions = [], [], []
    for step in range(STEPS):
        o = ts.observation
        flat = np.concatenate([o["joints"], o["body_velocities"], [-1 + 2 * step / 1000]])
        x = torch.as_tensor(flat, dtype=torch.float32)
        with torch.no_grad():
            a = module(x)
        angles.append(short(x[:JOINTS]))
        observations.append(short(x))
        actions.append(short(a))
        ts = env.step(a.numpy().astype(np.float64))
    if observations_too:
        return {"observations": observations, "actions": actions}
    return {"angles": angles, "actions": actions}


def main() -> None:
    out = Path(sys.argv[1])
    out.mkdir(parents=True, exist_ok=True)
    width = JOINTS + 3 * (JOINTS + 1) + 1  # joints, body velocities, time feature
    shared = ReferenceSwimmer(JOINTS, True, dict(SHARED))
    torch.save(Agent(Actor(shared), width).state_dict(), out / "ncap-ddpg.pt")
    torch.save(shared.state_dict(), out / "ncap-module.pt")
    unshared = ReferenceSwimmer(JOINTS, False, unshared_values())
    torch.save(unshared.state_dict(), out / "ncap-unshared.pt")
    torch.manual_seed(5)
    mlp_ddpg = MlpActor(width, [32, 32], nn.ReLU, "action_layer")
    torch.save(Agent(mlp_ddpg, width).state_dict(), out / "mlp-ddpg.pt")
    mlp_ppo = MlpActor(width, [16, 16], nn.Tanh, "loc_layer")
    ppo_agent = Agent(mlp_ppo, width)
    del ppo_agent.target_actor, ppo_agent.target_critic
    torch.save(ppo_agent.state_dict(), out / "mlp-ppo.pt")
    record = {
        "made_by": "python scripts/tonic_fixture.py " + sys.argv[1],
        "torch": torch.__version__,
        "joints": JOINTS,
        "episode_seed": EPISODE_SEED,
        "ncap-ddpg.pt": episode(shared),
        "ncap-unshared.pt": episode(unshared),
        "mlp-ddpg.pt": episode(mlp_ddpg, observations_too=True),
        "mlp-ppo.pt": episode(mlp_ppo, observations_too=True),
    }
    (out / "episode.json").write_text(json.dumps(record, indent=None) + "\n")

    torch.save(nn.Conv2d(3, 4, 3).state_dict(), out / "foreign.pt")
    headless = nn.Module()
    headless.actor = nn.Module()
    headless.actor.torso = MLP([width, 8, 8])
    headless.observation_normalizer = MeanStd(width)
    torch.save(headless.state_dict(), out / "mlp-no-head.pt")
    for name, change in [
        ("missing.pt", lambda v: v.pop("muscle_contra")),
        ("nan.pt", lambda v: v.__setitem__("bneuron_osc", math.nan)),
    ]:
        values = dict(SHARED)
        change(values)
        torch.save(Agent(Actor(ReferenceSwimmer(JOINTS, True, values)), width).state_dict(), out / name)
    odd = ReferenceSwimmer(JOINTS, True, dict(SHARED))
    odd.params["bneuron_prop"] = nn.Parameter(torch.tensor([0.5, 0.5]))
    torch.save(Agent(Actor(odd), width).state_dict(), out / "shape.pt")
    print(f"wrote {out}")


if __name__ == "__main__":
    main()
