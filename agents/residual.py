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
  sees the observation with ``T_base/T_max`` appended (T_max the motoring table's largest
  torque) and returns ``δ`` ∈ [−1, 1]; the base's tables serve ``T_base + scale·T_max·δ``
  (clipped to what they deliver at the present speed) with their θ_on and i_ref. The agent then
  shapes the torque only: with the ``lut`` base a motoring torque is made with the table's
  least RMS current, and with ``braking=True`` a negative one is served in the braking window
  (θ_on = 1°, mirrored).

With ``add_proposal=False`` the proposal is observed but not added, and the agent's action is
the whole command: in torque space, an agent acting alone through the base's tables.

The env must suit the base: a residual agent's env arguments are its base's
(``BASELINES[base].env_kwargs``: ``braking=True``, and θ_off) under the user's, as
``agents.evaluate.make_env`` does for the baselines (:meth:`Residual.env_kwargs`). An agent whose
correction is zero drives exactly as its base (tested). The base's rollback supervision acts on
its own proposal; the correction is added after it. The base controller's PI integrator is the
policy's recurrent state. :class:`ResidualController` holds the rule;
:class:`agents.vec_env.ResidualVecEnv` (training, an SB3 ``VecEnvWrapper`` below
``VecNormalize``) and :class:`agents.evaluate.SB3Policy` (a saved model with ``residual.json``
beside it) both call it.
"""

from __future__ import annotations

import dataclasses
import json
import math
import numbers
import os
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from gymnasium import spaces

from .baselines import BASELINES

BASE_ENV_ARGS = ("braking", "theta_off_deg", "theta_on_range_deg", "action_mode", "params",
                 "preset", "tables", "control_dt")
"""Env arguments the base controller reads its parameters from: an evaluation may not change
them under a residual agent (:meth:`ResidualController.check_env_kwargs`)."""
SPACES = ("action", "torque")
"""Where the correction acts: on the base's action, or on its torque command."""
FILE_NAME = "residual.json"
"""The file beside a model that makes it a residual agent (:meth:`Residual.save`)."""


@dataclass(frozen=True)
class Residual:
    """A residual agent's base controller (a name of :data:`agents.baselines.BASELINES`),
    correction scale (> 0: in normalised action units, or in units of T_max for
    ``space="torque"``, per unit of the agent's action) and correction space
    (:data:`SPACES`). With ``add_proposal=False`` the base's proposal is observed but not
    added: the agent's action is the whole command, ``scale·δ`` (an action), or
    ``scale·T_max·δ`` (a torque, served by the base's tables)."""

    base: str = "lut"
    scale: float = 1.0
    space: str = "action"
    add_proposal: bool = True

    def __post_init__(self):
        if self.base not in BASELINES:
            raise ValueError(f"residual base must be one of {sorted(BASELINES)}, got "
                             f"{self.base!r}")
        if self.space not in SPACES:
            raise ValueError(f"residual space must be one of {SPACES}, got {self.space!r}")
        if (not isinstance(self.scale, numbers.Real) or isinstance(self.scale, bool)
                or not math.isfinite(self.scale) or self.scale <= 0):
            raise ValueError(f"residual scale must be a finite number > 0, got {self.scale!r}")
        object.__setattr__(self, "scale", float(self.scale))
        if not isinstance(self.add_proposal, bool):
            raise ValueError(f"residual add_proposal must be true or false, got "
                             f"{self.add_proposal!r}")

    def policy(self, env):
        """The base controller for ``env`` (which must suit it, see the baseline)."""
        return BASELINES[self.base](env)

    def env_kwargs(self, user: dict) -> dict:
        """The env arguments of a residual agent: its base's (``braking``, θ_off) under
        ``user``'s."""
        return {**BASELINES[self.base].env_kwargs, **user}

    def save(self, folder: str | os.PathLike) -> None:
        """Writes ``residual.json`` into ``folder``."""
        Path(folder, FILE_NAME).write_text(json.dumps(dataclasses.asdict(self), indent=2) + "\n")

    @classmethod
    def load(cls, folder: str | os.PathLike) -> Residual | None:
        """The spec saved in ``folder``, or None when there is none (a plain agent). ``base``
        and ``scale`` are required; ``space`` and ``add_proposal`` default to ``"action"`` and
        true."""
        path = Path(folder, FILE_NAME)
        if not path.is_file():
            return None
        try:
            data = json.loads(path.read_text())
            if not isinstance(data, dict):
                raise ValueError(f"expected a JSON object, got {type(data).__name__}")
            missing = {"base", "scale"} - set(data)
            unknown = set(data) - {f.name for f in dataclasses.fields(cls)}
            if missing or unknown:
                raise ValueError(f"missing keys {sorted(missing)}, unknown keys {sorted(unknown)}")
            return cls(**data)
        except ValueError as err:  # json's errors are ValueErrors too
            raise ValueError(f"{path}: {err}") from None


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
        """T_max (N·m), the unit of a ``"torque"`` correction: the motoring table's largest
        torque."""
        self.n_actions = 2 if spec.space == "action" else 1
        # the appended proposal: an action in [-1, 1], or T_base/T_max within the tables' reach
        bound = (1.0 if spec.space == "action" else
                 max(1.0, float(np.max(self.base.braking.torque)) / self.torque_max))
        self.observation_space = augmented_space(env.observation_space, self.n_actions, bound)
        self.action_space = spaces.Box(-1.0, 1.0, (self.n_actions,), np.float32)

    def reset(self) -> None:
        """Start an episode: clears the base controller's integrator."""
        self.base.reset()

    def check_env_kwargs(self, saved: dict, override: dict) -> None:
        """Refuses evaluation env arguments that change what the base controller was built on
        (:data:`BASE_ENV_ARGS`) from the agent's ``saved`` ones."""
        changed = sorted(k for k in override if k in BASE_ENV_ARGS
                         and (k not in saved or override[k] != saved[k]))
        if changed:
            raise ValueError(f"env arguments {changed} would change what the residual agent's "
                             f"base controller was built on; it was trained with {saved}")

    def observe(self, observation, state=None, episode_start=None):
        """``(agent_observation, context, state)``: the observation with the base's proposal
        appended, the proposal for :meth:`act`, and the base's state (its PI integrators)."""
        if self.spec.space == "action":
            action, state = self.base.predict(observation, state, episode_start)
            return augment(observation, action), action, state
        torque, omega, state = self.base.speed_loop(observation, state, episode_start)
        torque = self.base.shape_torque(np.atleast_2d(np.asarray(observation, dtype=float)),
                                        torque, omega)  # e.g. a ripple compensation
        proposal = torque[:, None] / self.torque_max
        if np.ndim(observation) == 1:
            return augment(observation, proposal[0]), (torque[0], omega[0]), state
        return augment(observation, proposal), (torque, omega), state

    def act(self, context, correction) -> np.ndarray:
        """The env's actions for the agent's corrections, shape (n_actions,) for one
        observation or (n_envs, n_actions), of :meth:`observe`'s ``context``."""
        correction = np.asarray(correction, dtype=float)
        # () for one observation, (n_envs,) for a batch: the proposal's leading shape
        lead = np.shape(context)[:-1] if self.spec.space == "action" else np.shape(context[0])
        want = lead + (self.n_actions,)
        if correction.shape != want:
            raise ValueError(f"the correction must have shape {want}, got {correction.shape}")
        if not np.isfinite(correction).all():
            raise ValueError(f"the correction must be finite, got {correction.tolist()}")
        if self.spec.space == "action":
            base = context if self.spec.add_proposal else np.zeros_like(context)
            return compose(base, correction, self.spec.scale)
        torque, omega = context
        command = ((torque if self.spec.add_proposal else 0.0)
                   + self.spec.scale * self.torque_max * np.clip(correction[..., 0], -1, 1))
        action = self.base.torque_action(np.atleast_1d(command), np.atleast_1d(omega))
        return action.reshape(want[:-1] + (2,))
