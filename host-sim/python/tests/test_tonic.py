"""The reference's Tonic checkpoints from Python: `Controller.from_tonic`
gives the reference modules' actions (NCAP and MLP actors) on their
recorded episodes
(`scripts/tonic_fixture.py`, PyTorch, run once), the firmware's return
through `ncap hil`, and `ValueError`s naming the key for foreign files."""

from __future__ import annotations

import json
import os
from pathlib import Path

import numpy as np
import pytest

import ncap
from conftest import ROOT, ncap_json
from test_env import episode_return

FIXTURES = ROOT / "host-sim/tests/fixtures/tonic"
FIRMWARE = ROOT / "firmware-example/target/thumbv7em-none-eabihf/release/server_tonic"


@pytest.mark.parametrize("checkpoint", ["ncap-ddpg.pt", "ncap-unshared.pt"])
def test_the_import_acts_as_the_reference_module(checkpoint: str) -> None:
    episode = json.loads((FIXTURES / "episode.json").read_text())[checkpoint]
    controller = ncap.Controller.from_tonic(FIXTURES / checkpoint)
    assert controller.kind == "ncap" and controller.joints == 5
    controller.reset()
    # The NCAP controller reads the joint angles at the front of the
    # observation; the rest of it does not matter to it.
    observation = np.zeros(ncap.SwimmerEnv().observation_space.shape)
    worst = 0.0
    for angles, actions in zip(episode["angles"], episode["actions"]):
        observation[:5] = angles
        worst = max(worst, float(np.max(np.abs(controller.act(observation) - actions))))
    assert worst < 1e-6


@pytest.mark.parametrize("checkpoint", ["mlp-ddpg.pt", "mlp-ppo.pt"])
def test_an_imported_mlp_actor_acts_as_the_reference_module(checkpoint: str) -> None:
    episode = json.loads((FIXTURES / "episode.json").read_text())[checkpoint]
    controller = ncap.Controller.from_tonic(FIXTURES / checkpoint)
    assert controller.kind == "mlp" and controller.time_feature
    controller.reset()
    worst = 0.0
    for observation, actions in zip(episode["observations"], episode["actions"]):
        got = controller.act(np.array(observation))
        worst = max(worst, float(np.max(np.abs(got - actions))))
    assert worst < 1e-6


def test_the_imported_controller_swims_as_the_firmware_does(tmp_path: Path) -> None:
    """`ncap hil` runs the imported weights baked into `server_tonic`, every
    action from the firmware in QEMU; the Python controller matches it."""
    if not FIRMWARE.is_file():
        message = f"{FIRMWARE} is missing: build it with `make hil` first"
        if os.environ.get("CI"):
            pytest.fail(message)
        pytest.skip(message)
    weights = ROOT / "results/runs/tonic-import/weights.json"
    report = ncap_json("hil", "--seed", "0", "--firmware", str(FIRMWARE), "--weights", str(weights))
    assert report["actions_identical"] and report["returns_equal"]
    controller = ncap.Controller.from_tonic(FIXTURES / "ncap-ddpg.pt")
    assert episode_return(ncap.SwimmerEnv(), controller, seed=0) == report["firmware_return"]
    controller.save(tmp_path / "w.json")
    assert ncap.read_weights(tmp_path / "w.json")["params"] == ncap.read_weights(weights)["params"]


@pytest.mark.parametrize(
    ("checkpoint", "message"),
    [
        ("foreign.pt", "actor.torso.model.0.weight"),
        ("mlp-no-head.pt", "actor.head.loc_layer.0.weight"),
        ("missing.pt", "actor.swimmer.params.muscle_contra"),
        ("nan.pt", "actor.swimmer.params.bneuron_osc"),
        ("shape.pt", "actor.swimmer.params.bneuron_prop"),
        ("ncap-module.pt", "--joints"),
    ],
)
def test_foreign_or_malformed_checkpoints_raise_value_errors(checkpoint: str, message: str) -> None:
    with pytest.raises(ValueError, match=message.replace(".", r"\.")):
        ncap.Controller.from_tonic(FIXTURES / checkpoint)


def test_bad_arguments_and_files_raise(tmp_path: Path) -> None:
    with pytest.raises(ValueError, match="joints"):
        ncap.Controller.from_tonic(FIXTURES / "ncap-module.pt", joints=0)
    with pytest.raises(ValueError, match="sign"):
        ncap.Controller.from_tonic(FIXTURES / "ncap-ddpg.pt", signs="loose")
    with pytest.raises(ValueError, match="activation"):
        ncap.Controller.from_tonic(FIXTURES / "mlp-ppo.pt", activation="sigmoid")
    with pytest.raises(OSError):
        ncap.Controller.from_tonic(tmp_path / "absent.pt")
    junk = tmp_path / "junk.pt"
    junk.write_bytes(b"\x00" * 64)
    with pytest.raises(ValueError, match="zip"):
        ncap.Controller.from_tonic(junk)
    assert ncap.Controller.from_tonic(FIXTURES / "ncap-module.pt", joints=7).joints == 7
