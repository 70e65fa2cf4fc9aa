"""Residual policies: a trained correction on top of one of the paper's controllers.

Residual reinforcement learning (Johannink et al., *Residual Reinforcement Learning for Robot
Control*, ICRA 2019; Silver et al., *Residual Policy Learning*, 2018) trains an agent to add a
correction to a working controller instead of acting from scratch. Here the base is a baseline
of :mod:`agents.baselines` (``"lut"``: the paper's proposed controller, or ``"fixed"``). At every
control step:

* the base controller reads the env's observation and proposes its action ``a_base`` (in the
  env's normalised action units, [−1, 1] per component);
* the agent sees the observation with ``a_base`` appended (:func:`augment`), and returns a
  correction ``δ`` in [−1, 1];
* the env receives ``clip(a_base + scale·δ, −1, 1)`` (:func:`compose`).

With ``scale = 1`` the correction spans half the action range each way: ±12.5° of θ_on and
±6 A of i_ref with ``braking=True``. An agent whose correction is zero drives exactly as its
base (tested). The base controller's PI integrator is the policy's recurrent state.

:class:`ResidualVecEnv` is the training side (an SB3 ``VecEnvWrapper`` below ``VecNormalize``);
:class:`agents.evaluate.SB3Policy` composes a saved model with its base when ``residual.json``
lies beside it. Both call the same two functions.
"""

from __future__ import annotations

import dataclasses
import json
import math
import os
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from gymnasium import spaces
from stable_baselines3.common.vec_env.base_vec_env import VecEnvWrapper

from .baselines import FixedAnglePolicy, LookupTablePolicy

BASES = {"fixed": FixedAnglePolicy, "lut": LookupTablePolicy}
"""The controllers a residual agent can correct, by name."""
FILE_NAME = "residual.json"
"""The file beside a model that makes it a residual agent (:meth:`Residual.save`)."""


@dataclass(frozen=True)
class Residual:
    """A residual agent's base controller (a name of :data:`BASES`) and correction scale (in
    normalised action units per unit of the agent's action, > 0)."""

    base: str = "lut"
    scale: float = 1.0

    def __post_init__(self):
        if self.base not in BASES:
            raise ValueError(f"residual base must be one of {sorted(BASES)}, got {self.base!r}")
        if not (isinstance(self.scale, (int, float)) and math.isfinite(self.scale)
                and self.scale > 0):
            raise ValueError(f"residual scale must be a finite number > 0, got {self.scale!r}")

    def policy(self, env):
        """The base controller for ``env`` (which must suit it, see the baseline)."""
        return BASES[self.base](env)

    def save(self, folder: str | os.PathLike) -> None:
        Path(folder, FILE_NAME).write_text(json.dumps(dataclasses.asdict(self), indent=2) + "\n")

    @classmethod
    def load(cls, folder: str | os.PathLike) -> Residual | None:
        """The spec saved in ``folder``, or None when there is none (a plain agent)."""
        path = Path(folder, FILE_NAME)
        if not path.is_file():
            return None
        data = json.loads(path.read_text())
        unknown = set(data) - {f.name for f in dataclasses.fields(cls)}
        if unknown:
            raise ValueError(f"{path}: unknown keys {sorted(unknown)}")
        return cls(**data)


def augment(observation: np.ndarray, base_action: np.ndarray) -> np.ndarray:
    """The agent's observation: the env's, with the base controller's action appended (float32;
    both of shape (n,) or (n_envs, n))."""
    return np.concatenate([np.asarray(observation, dtype=np.float32),
                           np.asarray(base_action, dtype=np.float32)], axis=-1)


def compose(base_action: np.ndarray, correction: np.ndarray, scale: float) -> np.ndarray:
    """The env's action: ``clip(base + scale·clip(correction, −1, 1), −1, 1)``."""
    delta = np.clip(np.asarray(correction, dtype=np.float64), -1.0, 1.0)
    return np.clip(np.asarray(base_action, dtype=np.float64) + scale * delta,
                   -1.0, 1.0).astype(np.float32)


def augmented_space(space: spaces.Box) -> spaces.Box:
    """The agent's observation space: ``space`` with two components in [−1, 1] appended."""
    n = space.shape[0]
    return spaces.Box(np.concatenate([space.low, -np.ones(2)]).astype(np.float32),
                      np.concatenate([space.high, np.ones(2)]).astype(np.float32),
                      (n + 2,), np.float32)


class ResidualVecEnv(VecEnvWrapper):
    """An SB3 VecEnv of ``EVSRM-v0`` (raw observations: put it below ``VecNormalize``) whose
    actions are corrections of ``spec``'s base controller. ``env`` is one env made with the
    training's arguments, for the base controller's parameters (speed loop, tables, scales).
    Terminal observations in ``infos`` are augmented with the action the base would take
    there, so that truncated episodes bootstrap from the agent's own observation."""

    def __init__(self, venv, spec: Residual, env):
        if venv.action_space.shape != (2,):
            raise ValueError(f"a residual agent acts in action_mode='on_current' (2 actions), "
                             f"got an action space of shape {venv.action_space.shape}")
        self.spec = spec
        self.base = spec.policy(env)
        super().__init__(venv, observation_space=augmented_space(venv.observation_space))
        self._base_action = np.zeros((self.num_envs, 2))
        self._state = np.zeros(self.num_envs)

    def reset(self):
        obs = self.venv.reset()
        self._base_action, self._state = self.base.predict(
            obs, None, episode_start=np.ones(self.num_envs, dtype=bool))
        return augment(obs, self._base_action)

    def step_async(self, actions) -> None:
        self.venv.step_async(compose(self._base_action, actions, self.spec.scale))

    def step_wait(self):
        obs, reward, dones, infos = self.venv.step_wait()
        for k in np.nonzero(dones)[0]:
            last = infos[k].get("terminal_observation")
            if last is not None:
                action, _ = self.base.predict(last, self._state[k:k + 1])
                infos[k]["terminal_observation"] = augment(last, action)
        self._base_action, self._state = self.base.predict(obs, self._state,
                                                           episode_start=dones)
        return augment(obs, self._base_action), reward, dones, infos
