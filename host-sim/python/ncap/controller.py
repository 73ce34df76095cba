"""The controller from a weights file, and the weights file itself.

:class:`Controller` wraps the Rust policy of this repository: for NCAP that
is ncap-core, the code the firmware links, so its actions are the
firmware's to the bit. :func:`bake` is ``ncap bake``.
"""

from __future__ import annotations

import json
import os
from typing import Any

import numpy as np

from . import _native

DEFAULT_BAKE_CAPACITY: int = _native.DEFAULT_BAKE_CAPACITY
"""The module capacity ``ncap bake`` gives the baked ``WEIGHTS`` by default."""

PathLike = str | os.PathLike[str]


class Controller:
    """A controller: :meth:`reset` at each episode's start, then :meth:`act`.

    Make one with :meth:`load` (a ``weights.json``) or :meth:`initial`
    (NCAP at its initial weights: it swims before any training).
    """

    def __init__(self, native: _native.Controller) -> None:
        self._c = native

    @classmethod
    def load(cls, path: PathLike) -> Controller:
        """The controller in the weights file at ``path``."""
        return cls(_native.Controller.load(os.fspath(path)))

    @classmethod
    def from_tonic(
        cls,
        path: PathLike,
        joints: int | None = None,
        signs: str = "constrained",
        activation: str | None = None,
    ) -> Controller:
        """The reference's NCAP swimmer or MLP actor from a Tonic checkpoint
        (``.pt``), read without PyTorch, as ``ncap import tonic`` reads it.

        ``joints`` is needed only for a bare ``SwimmerModule`` state dict
        with shared weights (an agent's checkpoint says it through its
        observation normaliser); ``signs`` is ``"unconstrained"`` for a
        module built with ``use_weight_constraints=False``; ``activation``
        (``"tanh"`` or ``"relu"``) is an MLP's hidden activation, which a
        state dict does not record (default: the reference's for the head,
        relu for DDPG's, tanh for PPO's). A foreign or malformed checkpoint
        raises ``ValueError`` naming the key.
        """
        return cls(_native.Controller.from_tonic(os.fspath(path), joints, signs, activation))

    @classmethod
    def initial(cls, joints: int = 5, task: str = "swim") -> Controller:
        """NCAP at its initial weights for ``joints`` joints on ``task``."""
        return cls(_native.Controller.initial(joints, task))

    @property
    def joints(self) -> int:
        """Joints it drives."""
        return self._c.joints

    @property
    def task(self) -> str:
        """The task it was made for: ``swim`` or ``navigate``."""
        return self._c.task

    @property
    def kind(self) -> str:
        """``ncap``, ``mlp`` or ``dense``."""
        return self._c.kind

    @property
    def label(self) -> str:
        """A short description, e.g. ``NCAP shared/constrained (4 params)``."""
        return self._c.label

    @property
    def params(self) -> np.ndarray:
        """The raw parameters (float32)."""
        return np.array(self._c.params, dtype=np.float32)

    @property
    def time_feature(self) -> bool:
        """Whether it reads the time feature (make the environment with it)."""
        return self._c.time_feature

    def reset(self) -> None:
        """Start of an episode: NCAP's oscillator goes back to step 0."""
        self._c.reset()

    def act(self, observation: Any) -> np.ndarray:
        """Actions in [-1, 1] for the environment's observation."""
        try:
            obs = np.ascontiguousarray(observation, dtype=np.float64)
        except (TypeError, ValueError) as e:
            raise ValueError(f"observation: not numbers ({e})") from None
        if obs.ndim != 1:
            raise ValueError(f"observation: expected one vector, got shape {obs.shape}")
        return np.frombuffer(self._c.act(obs.tobytes()), dtype=np.float64).copy()

    def adapt(self, joints: int) -> Controller:
        """The same controller for a body of ``joints`` joints (NCAP only:
        it adds or removes modules; an MLP's sizes are fixed)."""
        return Controller(self._c.adapt(joints))

    def save(self, path: PathLike) -> None:
        """Write it as a weights file, atomically."""
        self._c.save(os.fspath(path))

    def __repr__(self) -> str:
        return f"Controller({self.label}, {self.joints} joints, {self.task})"


def read_weights(path: PathLike) -> dict[str, Any]:
    """A weights file, validated as ``ncap`` reads it, as a dict."""
    return json.loads(_native.read_weights(os.fspath(path)))


def write_weights(path: PathLike, weights: dict[str, Any]) -> None:
    """Write ``weights`` as a weights file, after validating it as ``ncap``
    would on reading it back; nothing is written if it is not valid."""
    _native.write_weights(os.fspath(path), json.dumps(weights))


def bake(weights: PathLike, out: PathLike, capacity: int = DEFAULT_BAKE_CAPACITY) -> int:
    """``ncap bake``: the NCAP weights file ``weights`` as ncap-core
    constants, in Rust source written to ``out``. Returns the joint count."""
    return _native.bake(os.fspath(weights), os.fspath(out), capacity)
