"""The swimmer as a Gymnasium environment, one at a time or vectorised in Rust.

Both environments step the Rust swimmer of this repository (``ncap._native``),
the same code ``ncap eval`` and the trainers run: ``SwimmerEnv().reset(seed=s)``
is episode ``s`` of ``ncap eval --seed s``, to the bit.

Observation (``float64``), in the Control Suite's order; ``env.layout`` names
each part and its slice:

================  =========================  =====================================
part              values                     what
================  =========================  =====================================
joint_angles      N                          each joint's angle, rad
to_target         2 (``task="navigate"``)    the target in the head's frame (x, y)
body_velocities   3 (N + 1)                  each body's local (vx, vy, omega_z)
time              1 (``time_feature=True``)  Tonic's time feature, -1 at reset to +1
================  =========================  =====================================

Action: ``Box(-1, 1, (N,), float64)``, one torque command per joint.

An episode is 1 000 control steps (30 s). At its last step ``truncated`` is
true and ``terminated`` false: the swimmer has no terminal state.
"""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.vector.utils import batch_space

from . import _native

EPISODE_STEPS: int = _native.EPISODE_STEPS
"""Control steps in an episode (30 s at 0.03 s per step)."""

_SEED_LIMIT = 2**64


def _episode_seed(seed: int, what: str = "seed") -> int:
    seed = int(seed)
    if not 0 <= seed < _SEED_LIMIT:
        raise ValueError(f"{what} {seed}: must lie in 0..2**64")
    return seed


def _observation_space(layout: list[tuple[str, int, int]], length: int) -> spaces.Box:
    low = np.full(length, -np.inf)
    high = np.full(length, np.inf)
    for name, start, end in layout:
        if name == "time":
            low[start:end], high[start:end] = -1.0, 1.0
    return spaces.Box(low, high, dtype=np.float64)


def _as_f64(values: Any, shape: tuple[int, ...], what: str) -> np.ndarray:
    try:
        array = np.asarray(values, dtype=np.float64)
    except (TypeError, ValueError) as e:
        raise ValueError(f"{what}: not numbers ({e})") from None
    if array.shape != shape:
        raise ValueError(f"{what}: expected shape {shape}, got {array.shape}")
    return array


class SwimmerEnv(gym.Env[np.ndarray, np.ndarray]):
    """The Control Suite swimmer with ``joints`` joints, set ``task``.

    Args:
        joints: joints of the body (the standard swimmer has 5).
        task: ``"swim"`` (forward at the desired speed, the paper's) or
            ``"navigate"`` (reach the target, the Control Suite's).
        time_feature: append Tonic's time feature (SWIMMER.md §7), which
            the reference's RL policies read.
        render_mode: ``None``, or ``"rgb_array"``: :meth:`render` returns
            the body from above as a ``(render_size, render_size, 3)``
            ``uint8`` array (``ncap render``'s scene: its colours, 0.1 m
            grid and head trail; the view follows the body, and widens to
            keep the target in sight when navigating).
        render_size: the frame's side in pixels (16 to 4096).

    Seeds: ``reset(seed=s)`` starts episode ``s``; ``reset()`` without a seed
    starts the next one (``s + 1``), as ``ncap eval --episodes K`` runs
    them; the first unseeded reset draws its episode from
    ``self.np_random``. ``options={"zero_state": True}`` starts from rest,
    straight, instead.
    """

    metadata = {"render_modes": ["rgb_array"], "render_fps": round(1 / 0.03)}

    def __init__(
        self,
        joints: int = 5,
        task: str = "swim",
        time_feature: bool = False,
        render_mode: str | None = None,
        render_size: int = 360,
    ) -> None:
        if render_mode not in (None, "rgb_array"):
            raise ValueError(
                f"render_mode {render_mode!r}: only 'rgb_array' (or None) is supported"
            )
        if not isinstance(render_size, int) or not 16 <= render_size <= 4096:
            raise ValueError(f"render_size {render_size!r}: a side of 16 to 4096 pixels")
        self.render_size = render_size
        # The head's trail costs a little per step: kept only when rendering.
        self._sim = _native.Swimmer(joints, task, time_feature, render_mode is not None)
        self.joints: int = self._sim.joints
        self.task: str = self._sim.task
        self.time_feature = time_feature
        self.layout: list[tuple[str, int, int]] = self._sim.layout
        self.observation_space = _observation_space(self.layout, self._sim.observation_len)
        self.action_space = spaces.Box(-1.0, 1.0, (self.joints,), dtype=np.float64)
        self.render_mode = render_mode
        self._next_seed: int | None = None
        self.episode_seed: int | None = None

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[np.ndarray, dict[str, Any]]:
        super().reset(seed=seed)
        options = options or {}
        unknown = set(options) - {"zero_state"}
        if unknown:
            raise ValueError(f"reset options {sorted(unknown)}: only 'zero_state' is known")
        if options.get("zero_state"):
            self.episode_seed = None
            observation = self._sim.reset(None)
            return np.frombuffer(observation, dtype=np.float64).copy(), {"episode_seed": None}
        if seed is not None:
            episode = _episode_seed(seed)
        elif self._next_seed is not None:
            episode = self._next_seed
        else:
            episode = int(self.np_random.integers(0, 2**63))
        self.episode_seed = episode
        self._next_seed = (episode + 1) % _SEED_LIMIT
        observation = self._sim.reset(episode)
        return np.frombuffer(observation, dtype=np.float64).copy(), {"episode_seed": episode}

    def step(
        self, action: np.ndarray
    ) -> tuple[np.ndarray, float, bool, bool, dict[str, Any]]:
        action = _as_f64(action, (self.joints,), "action")
        observation, reward = self._sim.step(action.tobytes())
        truncated = self._sim.step_count >= EPISODE_STEPS
        return np.frombuffer(observation, dtype=np.float64).copy(), reward, False, truncated, {}

    def render(self) -> np.ndarray | None:  # type: ignore[override]
        """The current frame (``render_mode="rgb_array"``); ``None`` without
        a render mode, as Gymnasium's convention has it."""
        if self.render_mode is None:
            gym.logger.warn("render() without a render_mode: make the environment with render_mode='rgb_array'")
            return None
        size = self.render_size
        frame = self._sim.render(size)
        return np.frombuffer(frame, dtype=np.uint8).reshape(size, size, 3).copy()

    def state(self) -> tuple[np.ndarray, np.ndarray]:
        """The body's joint positions and velocities (MuJoCo's qpos, qvel)."""
        qpos, qvel = self._sim.state()
        return np.array(qpos), np.array(qvel)


class SwimmerVecEnv(VectorEnv):
    """``num_envs`` swimmers stepped together on Rust threads, without the GIL.

    Args:
        num_envs: swimmers in the vector.
        joints, task, time_feature: as for :class:`SwimmerEnv`.
        threads: threads that step them (default: every core available);
            the result does not depend on it.
        render_mode, render_size: as for :class:`SwimmerEnv`; with
            ``"rgb_array"``, :meth:`render` returns one frame per swimmer.

    Seeds: ``reset(seed=s)`` starts swimmer ``i`` at episode ``s + i``, the
    single environment's ``reset(seed=s + i)``; each swimmer's next
    episode is ``num_envs`` further on, so no two episodes share a seed.

    Autoreset: Gymnasium's **next-step** mode
    (``metadata["autoreset_mode"] == AutoresetMode.NEXT_STEP``). The step
    at which a swimmer's episode is truncated returns that episode's last
    observation; at the following step the swimmer ignores its action and
    returns its next episode's first observation, with reward 0 and
    neither flag set.
    """

    metadata = {
        "render_modes": ["rgb_array"],
        "render_fps": round(1 / 0.03),
        "autoreset_mode": AutoresetMode.NEXT_STEP,
    }

    def __init__(
        self,
        num_envs: int,
        joints: int = 5,
        task: str = "swim",
        time_feature: bool = False,
        threads: int | None = None,
        render_mode: str | None = None,
        render_size: int = 360,
    ) -> None:
        if render_mode not in (None, "rgb_array"):
            raise ValueError(f"render_mode {render_mode!r}: only 'rgb_array' (or None) is supported")
        if not isinstance(render_size, int) or not 16 <= render_size <= 4096:
            raise ValueError(f"render_size {render_size!r}: a side of 16 to 4096 pixels")
        self.render_size = render_size
        # Trails cost a little per step: kept only when frames are asked for.
        self._sim = _native.VecSwimmer(
            num_envs, joints, task, time_feature, threads, render_mode is not None
        )
        self.num_envs = self._sim.num_envs
        self.joints: int = self._sim.joints
        self.layout: list[tuple[str, int, int]] = self._sim.layout
        self._obs_len = self._sim.observation_len
        self.single_observation_space = _observation_space(self.layout, self._obs_len)
        self.single_action_space = spaces.Box(-1.0, 1.0, (self.joints,), dtype=np.float64)
        self.observation_space = batch_space(self.single_observation_space, self.num_envs)
        self.action_space = batch_space(self.single_action_space, self.num_envs)
        self.render_mode = render_mode
        self._started = False

    def render(self) -> tuple[np.ndarray, ...] | None:  # type: ignore[override]
        """Each swimmer's current frame (``render_mode="rgb_array"``), as
        :meth:`SwimmerEnv.render` draws it; ``None`` without a render mode."""
        if self.render_mode is None:
            gym.logger.warn("render() without a render_mode: make the vector with render_mode='rgb_array'")
            return None
        size = self.render_size
        frames = np.frombuffer(self._sim.render(size), dtype=np.uint8)
        frames = frames.reshape(self.num_envs, size, size, 3).copy()
        return tuple(frames)

    def _observations(self, raw: bytes) -> np.ndarray:
        return np.frombuffer(raw, dtype=np.float64).reshape(self.num_envs, self._obs_len).copy()

    @property
    def episode_seeds(self) -> list[int]:
        """Each swimmer's current episode."""
        return list(self._sim.seeds)

    def reset(
        self, *, seed: int | list[int] | None = None, options: dict[str, Any] | None = None
    ) -> tuple[np.ndarray, dict[str, Any]]:
        if options:
            raise ValueError(f"reset options {sorted(options)}: none are known")
        if isinstance(seed, (list, tuple)):
            raise ValueError(
                "seed: give one integer; swimmer i starts at episode seed + i"
            )
        super().reset(seed=seed)
        if seed is not None:
            base = _episode_seed(seed)
        elif self._started:
            base = (max(self._sim.seeds) + 1) % _SEED_LIMIT
        else:
            base = int(self.np_random.integers(0, 2**63))
        if base + self.num_envs > _SEED_LIMIT:
            raise ValueError(f"seed {base}: seed + num_envs must stay below 2**64")
        observations = self._sim.reset(base)
        self._started = True
        return self._observations(observations), {}

    def step(
        self, actions: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, dict[str, Any]]:
        actions = _as_f64(actions, (self.num_envs, self.joints), "actions")
        observations, rewards, truncated = self._sim.step(actions.tobytes())
        return (
            self._observations(observations),
            np.frombuffer(rewards, dtype=np.float64).copy(),
            np.zeros(self.num_envs, dtype=bool),
            np.frombuffer(truncated, dtype=np.uint8).astype(bool),
            {},
        )
