"""The Controller: the firmware's actions, `ncap bake`'s bytes, the weights
file's read and write, and transfer to other body lengths."""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np
import pytest

import ncap
from conftest import ROOT, ncap_json, run_ncap
from test_env import episode_return

FIRMWARE = ROOT / "firmware-example/target/thumbv7em-none-eabihf/release/server"


def test_a_trained_controllers_episode_is_the_firmwares() -> None:
    """Every action of `ncap hil` comes from the firmware in QEMU, and it
    checks them against ncap-core on the host; the Controller is ncap-core,
    so its episode gives the firmware's return to the bit."""
    if not FIRMWARE.is_file():
        message = f"{FIRMWARE} is missing: build it with `make hil` first"
        if os.environ.get("CI"):
            pytest.fail(message)
        pytest.skip(message)
    report = ncap_json("hil", "--seed", "0", "--board", "m4f")
    assert report["actions_identical"] and report["returns_equal"]
    controller = ncap.Controller.load(ROOT / "firmware-example/weights.json")
    got = episode_return(ncap.SwimmerEnv(), controller, seed=0)
    assert got == report["firmware_return"]


def test_bake_writes_what_ncap_bake_writes(tmp_path: Path) -> None:
    weights, out = "firmware-example/weights.json", tmp_path / "weights.rs"
    assert ncap.bake(ROOT / weights, out) == 5
    from_python = out.read_bytes()
    run_ncap("bake", str(ROOT / weights), "--out", str(out))
    assert out.read_bytes() == from_python
    with pytest.raises(ValueError, match="NCAP"):
        ncap.bake(ROOT / "results/runs/ppo-mlp-n5/weights.json", tmp_path / "mlp.rs")
    assert not (tmp_path / "mlp.rs").exists()


def test_weights_round_trip_and_invalid_ones_are_not_written(tmp_path: Path) -> None:
    data = ncap.read_weights(ROOT / "firmware-example/weights.json")
    assert data["policy"]["kind"] == "ncap" and data["joints"] == 5
    copy = tmp_path / "copy.json"
    ncap.write_weights(copy, data)
    assert ncap.read_weights(copy) == data
    bad = dict(data, params=data["params"][:-1])
    with pytest.raises(ValueError):
        ncap.write_weights(tmp_path / "bad.json", bad)
    assert not (tmp_path / "bad.json").exists()
    saved = tmp_path / "saved.json"
    ncap.Controller.load(copy).save(saved)
    assert ncap.read_weights(saved)["params"] == data["params"]


def test_ncap_transfers_to_other_bodies_and_an_mlp_refuses(tmp_path: Path) -> None:
    controller = ncap.Controller.load(ROOT / "firmware-example/weights.json")
    longer = controller.adapt(8)
    assert longer.joints == 8 and np.array_equal(longer.params, controller.params)
    expected = ncap_json(
        "transfer", "--weights", "firmware-example/weights.json", "--joints", "8",
        "--episodes", "1", "--threads", "1", "--plot", str(tmp_path / "t.png"),
    )["rows"][0]["mean_return"]
    assert episode_return(ncap.SwimmerEnv(joints=8), longer, seed=0) == expected
    mlp = ncap.Controller.load(ROOT / "results/runs/ppo-mlp-n5/weights.json")
    assert mlp.kind == "mlp" and mlp.time_feature
    with pytest.raises(ValueError, match="fixed"):
        mlp.adapt(6)
