"""The batched env (``EVSRMEnv(**env_kwargs)``: the default preset unless ``preset`` or
``params`` says otherwise, so ``EVSRM-v0``'s with ``preset="paper_1hp_8_6"``) as an SB3
``VecEnv`` (SB3 would wrap any other env in DummyVecEnv), and the training wrapper of residual
agents (:class:`ResidualVecEnv`).

:class:`EVSRMVecEnv` steps :class:`ev_srm_env.vector.EVSRMBatch` with SB3's semantics, those of
``DummyVecEnv`` over single envs: an episode that ends resets at once, with its last observation
in ``infos[k]["terminal_observation"]`` and ``infos[k]["TimeLimit.truncated"]`` set on
truncation; ``seed(s)`` seeds sub-env k with s + k at the next ``reset()``; rewards are float32.
Wrap it in ``VecMonitor`` for episode statistics (``scripts/train.py`` does).
"""

from __future__ import annotations

import numpy as np
from stable_baselines3.common.vec_env.base_vec_env import VecEnv, VecEnvWrapper

from ev_srm_env.vector import INFO_FIELDS, EVSRMBatch

from .residual import Residual, ResidualController


class EVSRMVecEnv(VecEnv):
    """``num_envs`` vehicles of ``EVSRMEnv(**env_kwargs)`` stepped in one compiled call
    (``parallel``: see :class:`~ev_srm_env.vector.EVSRMBatch`)."""

    def __init__(self, num_envs: int, parallel: bool = False, **env_kwargs):
        self.batch = EVSRMBatch(num_envs, parallel, **env_kwargs)
        first = self.batch.first
        super().__init__(self.batch.num_envs, first.observation_space, first.action_space)
        self._actions = None
        self._all = np.ones(self.num_envs, dtype=bool)

    def reset(self):
        obs = []
        for k in range(self.num_envs):
            o, info = self.batch.reset_one(k, self._seeds[k], self._options[k])
            obs.append(o)
            self.reset_infos[k] = info
        self._reset_seeds()
        self._reset_options()
        return np.stack(obs)

    def step_async(self, actions) -> None:
        self._actions = actions

    def step_wait(self):
        obs, reward, terminated, truncated, info = self.batch.step(self._actions, self._all)
        dones = terminated | truncated
        infos = [{key: info[key][k] for key in INFO_FIELDS} for k in range(self.num_envs)]
        for k in np.nonzero(dones)[0]:
            infos[k]["fault"] = info["fault"][k] or None
            infos[k]["TimeLimit.truncated"] = bool(truncated[k] and not terminated[k])
            infos[k]["terminal_observation"] = obs[k].copy()
            obs[k], self.reset_infos[k] = self.batch.reset_one(int(k))
        return obs, reward.astype(np.float32), dones, infos

    def close(self) -> None:
        self.batch.close()

    def _indices(self, indices):
        if indices is None:
            return range(self.num_envs)
        return [indices] if isinstance(indices, int) else indices

    def get_attr(self, attr_name, indices=None):
        return [getattr(self.batch.envs[k], attr_name) for k in self._indices(indices)]

    def set_attr(self, attr_name, value, indices=None) -> None:
        for k in self._indices(indices):
            setattr(self.batch.envs[k], attr_name, value)

    def env_method(self, method_name, *method_args, indices=None, **method_kwargs):
        return [getattr(self.batch.envs[k], method_name)(*method_args, **method_kwargs)
                for k in self._indices(indices)]

    def env_is_wrapped(self, wrapper_class, indices=None):
        return [False for _ in self._indices(indices)]


class ResidualVecEnv(VecEnvWrapper):
    """An SB3 VecEnv of ``EVSRM-v0`` (raw observations: put it below ``VecNormalize``) whose
    actions are corrections of ``spec``'s base controller (:mod:`agents.residual`). ``env`` is
    one env made with the training's arguments, for the base controller's parameters (speed
    loop, tables, scales). Terminal observations in ``infos`` are augmented with the proposal
    the base would make there, so that truncated episodes bootstrap from the agent's own
    observation."""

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
