"""``import ncap``: the NCAP swimmer from Python.

* :class:`SwimmerEnv` — the Control Suite swimmer as a Gymnasium
  environment, registered as ``ncap/Swimmer-v0``; episode ``s`` is
  ``ncap eval --seed s``'s, to the bit.
* :class:`SwimmerVecEnv` — many swimmers stepped on Rust threads without the
  GIL (``gymnasium.make_vec("ncap/Swimmer-v0", num_envs=16)``).
* :class:`Controller` — a weights file's controller; NCAP runs through
  ncap-core, so its actions are the firmware's. ``Controller.from_tonic``
  reads the reference's PyTorch checkpoints.
* :func:`read_weights`, :func:`write_weights`, :func:`bake` — the weights
  file, and ``ncap bake``.
"""

import gymnasium as _gym

from ._native import MAX_JOINTS, MIN_JOINTS, SimulationError
from .controller import Controller, bake, read_weights, write_weights
from .env import EPISODE_STEPS, SwimmerEnv, SwimmerVecEnv

__all__ = [
    "EPISODE_STEPS",
    "MAX_JOINTS",
    "MIN_JOINTS",
    "Controller",
    "SimulationError",
    "SwimmerEnv",
    "SwimmerVecEnv",
    "bake",
    "read_weights",
    "write_weights",
]

if "ncap/Swimmer-v0" not in _gym.registry:
    _gym.register(
        id="ncap/Swimmer-v0",
        entry_point="ncap.env:SwimmerEnv",
        vector_entry_point="ncap.env:SwimmerVecEnv",
    )
