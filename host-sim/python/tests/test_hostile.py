"""Bad input raises a Python exception with a clear message, never crashes
the interpreter, and leaves the environment usable."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

import ncap
from conftest import ROOT


def test_bad_actions_are_refused_and_the_episode_goes_on() -> None:
    env = ncap.SwimmerEnv()
    env.reset(seed=0)
    with pytest.raises(ValueError, match=r"shape \(5,\)"):
        env.step(np.zeros(4))
    with pytest.raises(ValueError, match="not numbers"):
        env.step(["a"] * 5)
    with pytest.raises(ValueError, match="not finite"):
        env.step(np.array([0.0, np.nan, 0.0, 0.0, 0.0]))
    _, _, _, _, _ = env.step(np.zeros(5))  # still usable


def test_bad_construction_is_refused() -> None:
    for joints in (0, ncap.MAX_JOINTS + 1):
        with pytest.raises(ValueError, match=str(joints)):
            ncap.SwimmerEnv(joints=joints)
    with pytest.raises(ValueError, match="swim"):
        ncap.SwimmerEnv(task="fly")
    with pytest.raises(ValueError, match="render"):
        ncap.SwimmerEnv(render_mode="human")
    for size in (8, 5000, 2.5):
        with pytest.raises(ValueError, match="render_size"):
            ncap.SwimmerEnv(render_mode="rgb_array", render_size=size)
        with pytest.raises(ValueError, match="render_size"):
            ncap.SwimmerVecEnv(2, render_mode="rgb_array", render_size=size)
    with pytest.raises(ValueError, match="render"):
        ncap.SwimmerVecEnv(2, render_mode="human")
    with pytest.raises(ValueError, match="num_envs"):
        ncap.SwimmerVecEnv(0)
    with pytest.raises(ValueError, match="threads"):
        ncap.SwimmerVecEnv(2, threads=0)
    with pytest.raises(ValueError, match="seed"):
        ncap.SwimmerEnv().reset(seed=2**64)
    with pytest.raises(ValueError, match="options"):
        ncap.SwimmerEnv().reset(options={"zero": True})


def test_stepping_before_reset_is_refused() -> None:
    with pytest.raises(ValueError, match="reset"):
        ncap.SwimmerEnv().step(np.zeros(5))
    with pytest.raises(ValueError, match="reset"):
        ncap.SwimmerVecEnv(2).step(np.zeros((2, 5)))


def test_bad_vector_actions_name_the_swimmer() -> None:
    vec = ncap.SwimmerVecEnv(3, threads=2)
    vec.reset(seed=0)
    with pytest.raises(ValueError, match=r"shape \(3, 5\)"):
        vec.step(np.zeros((2, 5)))
    actions = np.zeros((3, 5))
    actions[2, 1] = np.inf
    with pytest.raises(ValueError, match="swimmer 2"):
        vec.step(actions)
    vec.step(np.zeros((3, 5)))  # still usable


def test_bad_weights_files_are_refused_with_the_reason(tmp_path: Path) -> None:
    with pytest.raises(OSError, match="missing.json"):
        ncap.Controller.load(tmp_path / "missing.json")
    garbage = tmp_path / "garbage.json"
    garbage.write_text("{ not json")
    with pytest.raises(ValueError, match="garbage.json"):
        ncap.Controller.load(garbage)
    data = json.loads((ROOT / "firmware-example/weights.json").read_text())
    text = json.dumps(data).replace(str(data["params"][0]), "NaN", 1)
    nan = tmp_path / "nan.json"
    nan.write_text(text)
    with pytest.raises(ValueError):
        ncap.Controller.load(nan)


def test_a_controller_refuses_an_observation_of_another_body() -> None:
    controller = ncap.Controller.initial()
    with pytest.raises(ValueError, match="expected 5 or 23 or 24 values"):
        controller.act(np.zeros(7))
    with pytest.raises(ValueError, match="not finite"):
        controller.act(np.full(5, np.nan))
    with pytest.raises(ValueError, match="one vector"):
        controller.act(np.zeros((2, 5)))
    mlp = ncap.Controller.load(ROOT / "results/runs/ppo-mlp-n5/weights.json")
    with pytest.raises(ValueError, match="time_feature=True"):
        mlp.act(np.zeros(23))
