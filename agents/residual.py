"""Residual policies: a trained correction on top of one of the paper's controllers.

Residual reinforcement learning (Johannink et al., *Residual Reinforcement Learning for Robot
Control*, ICRA 2019; Silver et al., *Residual Policy Learning*, 2018) trains an agent to add a
correction to a working controller instead of acting from scratch. Here the base is a baseline
of :mod:`agents.baselines` (``"lut"``: the paper's proposed controller, or ``"fixed"``), and the
correction acts in one of two spaces (:attr:`Residual.space`):

* ``"action"``: the base proposes its action ``a_base`` (the env's normalised units, [−1, 1]
  per component); the agent sees the observation with ``a_base`` appended and returns
  ``δ`` ∈ [−1, 1]²; the env receives ``clip(a_base + scale·δ, −1, 1)`` (:func:`compose`).
  With ``scale = 1``, ±12.5° of θ_on and ±6 A of i_ref (``braking=True``).
* ``"torque"``: the base's PI speed loop proposes a torque command ``T_base`` (N·m); the agent
  sees the observation with ``T_base/T_max`` appended (T_max the tables' largest torque) and
  returns ``δ`` ∈ [−1, 1]; the base's tables serve ``T_base + scale·T_max·δ`` (clipped to what
  they deliver at the present speed) with their θ_on and i_ref. The agent then shapes the
  torque only, and every torque is made with the tables' least RMS current; a negative one
  excites the braking window.

An agent whose correction is zero drives exactly as its base (tested). The base controller's PI
integrator is the policy's recurrent state. :class:`ResidualController` holds the rule;
:class:`ResidualVecEnv` (training, an SB3 ``VecEnvWrapper`` below ``VecNormalize``) and
:class:`agents.evaluate.SB3Policy` (a saved model with ``residual.json`` beside it) both call it.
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
SPACES = ("action", "torque")
"""Where the correction acts: on the base's action, or on its torque command."""
FILE_NAME = "residual.json"
"""The file beside a model that makes it a residual agent (:meth:`Residual.save`)."""


@dataclass(frozen=True)
class Residual:
    """A residual agent's base controller (a name of :data:`BASES`), correction scale (> 0: in
    normalised action units, or in units of T_max for ``space="torque"``, per unit of the
    agent's action) and correction space (:data:`SPACES`)."""

    base: str = "lut"
    scale: float = 1.0
    space: str = "action"

    def __post_init__(self):
        if self.base not in BASES:
            raise ValueError(f"residual base must be one of {sorted(BASES)}, got {self.base!r}")
        if self.space not in SPACES:
            raise ValueError(f"residual space must be one of {SPACES}, got {self.space!r}")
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


def augmented_space(space: spaces.Box, extra: int, bound: float) -> spaces.Box:
    """The agent's observation space: ``space`` with ``extra`` components in [−bound, bound]
    appended."""
    n = space.shape[0]
    return spaces.Box(np.concatenate([space.low, -bound * np.ones(extra)]).astype(np.float32),
                      np.concatenate([space.high, bound * np.ones(extra)]).astype(np.float32),
                      (n + extra,), np.float32)


class ResidualController:
    """The rule of :class:`Residual` for ``env`` (made with the agent's env arguments; the base
    controller reads its nominal parameters). :meth:`observe` runs the base on raw env
    observations, shape (obs,) or (n_envs, obs), and returns the agent's observations and what
    :meth:`act` needs to compose the env's actions from the agent's corrections."""

    def __init__(self, spec: Residual, env):
        self.spec = spec
        self.base = spec.policy(env)
        self.torque_max = float(np.max(self.base.motoring.torque))
        """T_max (N·m), the unit of a ``"torque"`` correction: the tables' largest torque."""
        self.n_actions = 2 if spec.space == "action" else 1
        self.observation_space = augmented_space(
            env.observation_space, self.n_actions,
            1.0 if spec.space == "action" else float(env.observation_space.high.max()))
        self.action_space = spaces.Box(-1.0, 1.0, (self.n_actions,), np.float32)

    def reset(self) -> None:
        self.base.reset()

    def observe(self, observation, state=None, episode_start=None):
        """``(agent_observation, context, state)``: the observation with the base's proposal
        appended, the proposal for :meth:`act`, and the base's state (its PI integrators)."""
        if self.spec.space == "action":
            action, state = self.base.predict(observation, state, episode_start)
            return augment(observation, action), action, state
        torque, omega, state = self.base.speed_loop(observation, state, episode_start)
        proposal = torque[:, None] / self.torque_max
        if np.ndim(observation) == 1:
            return augment(observation, proposal[0]), (torque[0], omega[0]), state
        return augment(observation, proposal), (torque, omega), state

    def act(self, context, correction) -> np.ndarray:
        """The env's actions for the agent's corrections (shape (n_actions,) or
        (n_envs, n_actions)) of :meth:`observe`'s ``context``."""
        if self.spec.space == "action":
            return compose(context, correction, self.spec.scale)
        torque, omega = context
        delta = np.clip(np.asarray(correction, dtype=float)[..., 0], -1.0, 1.0)
        command = torque + self.spec.scale * self.torque_max * delta
        action = self.base.torque_action(np.atleast_1d(command), np.atleast_1d(omega))
        return action[0] if np.ndim(torque) == 0 else action


class ResidualVecEnv(VecEnvWrapper):
    """An SB3 VecEnv of ``EVSRM-v0`` (raw observations: put it below ``VecNormalize``) whose
    actions are corrections of ``spec``'s base controller. ``env`` is one env made with the
    training's arguments, for the base controller's parameters (speed loop, tables, scales).
    Terminal observations in ``infos`` are augmented with the proposal the base would make
    there, so that truncated episodes bootstrap from the agent's own observation."""

    def __init__(self, venv, spec: Residual, env):
        if venv.action_space.shape != (2,):
            raise ValueError(f"a residual agent acts in action_mode='on_current' (2 actions), "
                             f"got an action space of shape {venv.action_space.shape}")
        self.controller = ResidualController(spec, env)
        super().__init__(venv, observation_space=self.controller.observation_space,
                         action_space=self.controller.action_space)
        self._context = None
        self._state = np.zeros(self.num_envs)

    def reset(self):
        obs = self.venv.reset()
        agent_obs, self._context, self._state = self.controller.observe(
            obs, None, episode_start=np.ones(self.num_envs, dtype=bool))
        return agent_obs

    def step_async(self, actions) -> None:
        self.venv.step_async(self.controller.act(self._context, actions))

    def step_wait(self):
        obs, reward, dones, infos = self.venv.step_wait()
        for k in np.nonzero(dones)[0]:
            last = infos[k].get("terminal_observation")
            if last is not None:
                infos[k]["terminal_observation"] = self.controller.observe(
                    last, self._state[k:k + 1])[0]
        agent_obs, self._context, self._state = self.controller.observe(
            obs, self._state, episode_start=dones)
        return agent_obs, reward, dones, infos
