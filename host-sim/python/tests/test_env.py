"""SwimmerEnv and SwimmerVecEnv: Gymnasium's checker, parity with `ncap eval`
to the bit, the vector equal to the single environment, and the time limit."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import ncap
from conftest import ROOT, ncap_json

NAVIGATOR = "results/experiments/navigate-swimmer6/quick/ncap/seed-0/weights.json"


@pytest.mark.parametrize("task", ["swim", "navigate"])
@pytest.mark.parametrize("time_feature", [False, True])
def test_gymnasiums_checker_passes(task: str, time_feature: bool) -> None:
    env = ncap.SwimmerEnv(task=task, time_feature=time_feature)
    check_env(env, skip_render_check=True)


@pytest.mark.parametrize("task", ["swim", "navigate"])
def test_rgb_frames_pass_the_checker_and_show_the_body(task: str) -> None:
    # Made by Gymnasium, so the checker also tries the other render mode.
    made = gym.make("ncap/Swimmer-v0", task=task, render_mode="rgb_array", render_size=200)
    check_env(made.unwrapped)
    env = ncap.SwimmerEnv(task=task, render_mode="rgb_array", render_size=200)
    env.reset(seed=0)
    first = env.render()
    assert first.shape == (200, 200, 3) and first.dtype == np.uint8
    head = np.all(first == (250, 170, 60), axis=-1)
    assert head.any(), "the head is drawn"
    if task == "navigate":
        assert np.all(first == (200, 80, 80), axis=-1).any(), "the target is drawn"
    for _ in range(30):
        env.step(np.ones(env.joints))
    later = env.render()
    assert not np.array_equal(first, later)
    # A frame depends only on the state: the same episode draws the same.
    again = ncap.SwimmerEnv(task=task, render_mode="rgb_array", render_size=200)
    again.reset(seed=0)
    for _ in range(30):
        again.step(np.ones(again.joints))
    assert np.array_equal(later, again.render())
    with pytest.warns(UserWarning, match="render_mode"):
        assert ncap.SwimmerEnv().render() is None


def test_the_vectors_frames_are_the_single_environments() -> None:
    vec = ncap.SwimmerVecEnv(3, render_mode="rgb_array", render_size=64)
    singles = [ncap.SwimmerEnv(render_mode="rgb_array", render_size=64) for _ in range(3)]
    vec.reset(seed=4)
    for i, env in enumerate(singles):
        env.reset(seed=4 + i)
    actions = np.random.default_rng(1).uniform(-1, 1, (20, 3, 5))
    for a in actions:
        vec.step(a)
        for env, ai in zip(singles, a):
            env.step(ai)
    frames = vec.render()
    assert len(frames) == 3
    for frame, env in zip(frames, singles):
        assert np.array_equal(frame, env.render())
    with pytest.warns(UserWarning, match="render_mode"):
        assert ncap.SwimmerVecEnv(2).render() is None


def test_registered_and_made_by_gymnasium() -> None:
    env = gym.make("ncap/Swimmer-v0", joints=6)
    obs, _ = env.reset(seed=1)
    assert obs.shape == (6 + 3 * 7,)
    vec = gym.make_vec("ncap/Swimmer-v0", num_envs=3, vectorization_mode="vector_entry_point")
    obs, _ = vec.reset(seed=1)
    assert obs.shape == (3, 5 + 3 * 6)


def episode_return(env: ncap.SwimmerEnv, controller: ncap.Controller, seed: int) -> float:
    """One episode of `controller`, summed in order as `ncap eval` sums it."""
    obs, _ = env.reset(seed=seed)
    controller.reset()
    total = 0.0
    while True:
        obs, reward, terminated, truncated, _ = env.step(controller.act(obs))
        total += reward
        assert not terminated
        if truncated:
            return total


@pytest.mark.parametrize(
    ("weights", "task", "time_feature"),
    [
        (None, "swim", False),
        ("firmware-example/weights.json", "swim", False),
        ("results/runs/ppo-mlp-n5/weights.json", "swim", True),
        (NAVIGATOR, "navigate", False),
    ],
)
def test_episode_returns_equal_ncap_evals_to_the_bit(
    weights: str | None, task: str, time_feature: bool
) -> None:
    env = ncap.SwimmerEnv(task=task, time_feature=time_feature)
    controller = (
        ncap.Controller.load(ROOT / weights) if weights else ncap.Controller.initial(task=task)
    )
    args = ["eval", "--episodes", "3", "--seed", "0", "--threads", "1", "--task", task]
    if weights:
        args += ["--weights", weights]
    expected = ncap_json(*args)["returns"]
    got = [episode_return(env, controller, seed) for seed in range(3)]
    assert got == expected  # exact: the same float64 sums


def test_an_episode_is_truncated_at_the_time_limit_and_never_terminated() -> None:
    env = ncap.SwimmerEnv()
    env.reset(seed=3)
    zeros = np.zeros(5)
    for step in range(1, ncap.EPISODE_STEPS + 1):
        _, _, terminated, truncated, _ = env.step(zeros)
        assert not terminated
        assert truncated == (step == ncap.EPISODE_STEPS)


def test_an_unseeded_reset_is_the_next_episode() -> None:
    env = ncap.SwimmerEnv()
    env.reset(seed=5)
    after, info = env.reset()
    assert info["episode_seed"] == 6
    seeded, _ = ncap.SwimmerEnv().reset(seed=6)
    assert np.array_equal(after, seeded)
    rest, info = env.reset(options={"zero_state": True})
    assert info["episode_seed"] is None and np.all(rest == 0.0)


def test_the_layout_names_every_part() -> None:
    env = ncap.SwimmerEnv(joints=4, task="navigate", time_feature=True)
    assert env.layout == [
        ("joint_angles", 0, 4),
        ("to_target", 4, 6),
        ("body_velocities", 6, 21),
        ("time", 21, 22),
    ]
    obs, _ = env.reset(seed=0)
    assert obs[21] == -1.0
    obs, *_ = env.step(np.zeros(4))
    assert obs[21] == -1.0 + 2.0 / 1000


@pytest.mark.parametrize("threads", [1, 3])
def test_the_vector_equals_the_single_environment_across_an_autoreset(threads: int) -> None:
    n, seed, steps = 4, 10, ncap.EPISODE_STEPS + 3
    rng = np.random.default_rng(0)
    actions = rng.uniform(-1.0, 1.0, size=(steps, n, 5))
    vec = ncap.SwimmerVecEnv(n, threads=threads)
    vec_obs, _ = vec.reset(seed=seed)
    singles = [ncap.SwimmerEnv() for _ in range(n)]
    single_obs = [env.reset(seed=seed + i)[0] for i, env in enumerate(singles)]
    assert np.array_equal(vec_obs, np.stack(single_obs))
    ended = [False] * n
    for t in range(steps):
        vec_obs, rewards, terminated, truncated, _ = vec.step(actions[t])
        assert not terminated.any()
        for i, env in enumerate(singles):
            if ended[i]:
                # Next-step autoreset: the swimmer starts its next episode,
                # `num_envs` seeds on, and its action is ignored.
                obs, _ = env.reset(seed=seed + i + n)
                reward, trunc = 0.0, False
                ended[i] = False
            else:
                obs, reward, _, trunc, _ = env.step(actions[t, i])
                ended[i] = trunc
            assert np.array_equal(vec_obs[i], obs), (t, i)
            assert rewards[i] == reward and truncated[i] == trunc, (t, i)
    assert vec.episode_seeds == [seed + i + n for i in range(n)]
