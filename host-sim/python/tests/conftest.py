"""Shared fixtures: the repository, the `ncap` binary the tests compare with."""

from __future__ import annotations

import json
import os
import subprocess
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[3]


def ncap_binary() -> Path:
    """`target/release/ncap` (built by `make python` before the tests)."""
    path = Path(os.environ.get("NCAP_BIN", ROOT / "target/release/ncap"))
    if not path.is_file():
        pytest.fail(f"{path} is missing: build it with `cargo build --release --bin ncap`")
    return path


def run_ncap(*args: str) -> str:
    """Run `ncap ARGS…` in the repository and return its standard output."""
    done = subprocess.run(
        [str(ncap_binary()), *args], cwd=ROOT, capture_output=True, text=True, check=False
    )
    if done.returncode != 0:
        raise AssertionError(f"ncap {' '.join(args)} failed: {done.stderr}")
    return done.stdout


def ncap_json(*args: str) -> dict:
    """`ncap ARGS… --json`, parsed."""
    return json.loads(run_ncap(*args, "--json"))


@pytest.fixture
def root() -> Path:
    return ROOT
