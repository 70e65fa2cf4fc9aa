"""Many ``EVSRM-v0`` vehicles stepped in one compiled call: the native vector env.

:class:`EVSRMBatch` holds N :class:`~ev_srm_env.env.EVSRMEnv` instances whose plants keep their
state and parameters in rows of one array each. A step checks all the actions at once and runs
every vehicle's control step (:func:`ev_srm_env.kernels.control.control_step`, the single env's
own step) in one compiled call of :func:`~ev_srm_env.kernels.control.control_steps`. Each
sub-env's own :meth:`reset` draws its episode (scenario, randomised vehicle, rotor angle) from
its own ``np_random``, so a batch with seed s follows the same trajectories as N single envs
seeded s, s + 1, … (the tests assert it to the bit).

:class:`EVSRMVectorEnv` is the Gymnasium ``VectorEnv`` (``gymnasium.make_vec("EVSRM-v0",
num_envs=N, vectorization_mode="vector_entry_point")``), with next-step autoreset like
``SyncVectorEnv``. :class:`agents.vec_env.EVSRMVecEnv` is the SB3 ``VecEnv`` over the same batch.
The batch does not render and keeps no per-step history: use a single env for that.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.vector.utils import batch_space

from .env import DEG, FAULTS, EVSRMEnv
from .kernels import layout as L
from .kernels.control import control_steps, control_steps_parallel

INFO_FIELDS = ("time", "v", "v_ref", "omega_m", "distance", "theta_on_deg", "theta_off_deg",
               "i_ref", "t_cmd", "t_e_mean", "t_e_ripple", "i_rms", "i_peak", "e_dc", "e_cu",
               "f_load", "offset_deg", "grade")
"""The arrays of a batch step's ``info`` (as in the single env's ``info``), plus ``fault``."""


class EVSRMBatch:
    """N vehicles of ``EVSRMEnv(**env_kwargs)`` with one state array, stepped together.

    ``parallel=True`` spreads the vehicles over numba's threads (opt-in: on this project's
    2-core machines numba's default OpenMP layer is slow; ``NUMBA_THREADING_LAYER=workqueue``
    avoids it). The results are the same either way.
    """

    def __init__(self, num_envs: int, parallel: bool = False, **env_kwargs):
        if not isinstance(parallel, bool):
            raise ValueError(f"parallel must be True or False, got {parallel!r}")
        self._kernel = control_steps_parallel if parallel else control_steps
        if isinstance(num_envs, bool) or not isinstance(num_envs, (int, np.integer)) \
                or num_envs < 1:
            raise ValueError(f"num_envs must be a positive integer, got {num_envs!r}")
        if env_kwargs.get("render_mode") is not None:
            raise ValueError("the batched env does not render; use a single EVSRMEnv")
        env_kwargs.pop("render_mode", None)
        first = EVSRMEnv(**env_kwargs)
        env_kwargs.setdefault("tables", first.plant.tables)  # built once, shared
        self.envs = [first] + [EVSRMEnv(**env_kwargs) for _ in range(num_envs - 1)]
        n = self.num_envs = int(num_envs)
        self.first = first
        self.x = np.zeros((n, first.plant.state.size))
        self.p = np.zeros((n, first.plant.p.size))
        for k, env in enumerate(self.envs):
            env.plant.adopt_buffers(self.x[k], self.p[k])
        plant = first.plant
        self._tables = (plant.tables.current, plant.tables.torque, plant.grid, plant.dt,
                        first.n_sub)
        self._servo = (first._servo, first._axes)
        self.control_dt = first.control_dt
        self.n_act = first.n_act
        self.k = first._k  # the control constants: the same for every vehicle
        self.c = np.zeros((n, L.N_CMD))
        self.y = np.zeros((n, L.N_OUT))
        self.sched = np.zeros((n, 1, L.N_SCHEDULE))
        self.ep = np.zeros((n, L.N_EPISODE))
        self.prev = np.zeros((n, self.n_act))
        self.phys = np.zeros((n, L.N_PHYSICAL))
        self.obs = np.zeros((n, len(first.obs_fields)), dtype=np.float32)
        self.rewards = np.zeros(n)
        self.faults = np.zeros(n, dtype=np.int64)
        self.finite = np.ones(n, dtype=bool)

    def reset_one(self, k: int, seed: int | None = None, options: dict | None = None):
        """Reset vehicle ``k`` through its own env (same draws as a single env); returns the
        env's ``(obs, info)``."""
        env = self.envs[k]
        obs, info = env.reset(seed=seed, options=options)
        rows = env._schedule.shape[0]
        if rows > self.sched.shape[1]:  # a longer episode: grow the shared schedule
            grown = np.zeros((self.num_envs, rows, L.N_SCHEDULE))
            grown[:, :self.sched.shape[1]] = self.sched
            self.sched = grown
        self.sched[k, :rows] = env._schedule
        self.ep[k] = env._ep
        self.prev[k] = 0.0
        self.y[k] = 0.0
        self.obs[k] = obs
        return obs, info

    def step(self, actions, active: np.ndarray):
        """Step the vehicles with ``active``; returns ``obs`` (a fresh float32 array),
        ``reward``, ``terminated``, ``truncated`` and the ``info`` dict of arrays (rows of
        inactive vehicles hold their last values)."""
        a = np.ascontiguousarray(actions, dtype=float)
        if a.shape != (self.num_envs, self.n_act):
            raise ValueError(f"actions must have shape ({self.num_envs}, {self.n_act}), got "
                             f"{a.shape}")
        bad = ~np.isfinite(a).all(axis=1) & active
        if bad.any():
            raise ValueError(f"actions must be finite; sub-envs {np.nonzero(bad)[0].tolist()} "
                             f"got {a[bad].tolist()}")
        i_table, t_table, grid, dt, n_sub = self._tables
        self._kernel(self.x, self.c, self.p, i_table, t_table, grid, dt, n_sub, self.y,
                     self.sched, self.ep, self.prev, self.k, *self._servo, a, active, self.phys,
                     self.obs, self.rewards, self.faults, self.finite)
        if not self.finite[active].all():
            broken = np.nonzero(active & ~self.finite)[0].tolist()
            raise FloatingPointError(f"the plant state of sub-envs {broken} became non-finite")
        steps = self.ep[:, L.E_STEP]
        terminated = (self.faults != L.FAULT_NONE) & active
        truncated = (steps >= self.ep[:, L.E_MAX_STEPS]) & ~terminated & active
        idx = np.arange(self.num_envs)
        rows = np.minimum(steps, self.ep[:, L.E_MAX_STEPS]).astype(np.int64)
        applied = self.sched[idx, np.maximum(steps.astype(np.int64) - 1, 0)]
        y = self.y
        info: dict[str, Any] = {
            "time": steps * self.control_dt, "v": self.x[:, L.X_V].copy(),
            "v_ref": self.sched[idx, rows, L.S_V_REF], "omega_m": self.x[:, L.X_OMEGA].copy(),
            "distance": self.ep[:, L.E_DISTANCE].copy(),
            "theta_on_deg": self.phys[:, L.A_THETA_ON].copy(),
            "theta_off_deg": self.phys[:, L.A_THETA_OFF].copy(),
            "i_ref": self.phys[:, L.A_I_REF].copy(), "t_cmd": self.phys[:, L.A_T_CMD].copy(),
            "t_e_mean": y[:, L.Y_T_MEAN].copy(),
            "t_e_ripple": y[:, L.Y_T_MAX] - y[:, L.Y_T_MIN], "i_rms": y[:, L.Y_I_RMS].copy(),
            "i_peak": y[:, L.Y_I_PEAK].copy(), "e_dc": y[:, L.Y_E_DC].copy(),
            "e_cu": y[:, L.Y_E_CU].copy(), "f_load": applied[:, L.S_F_LOAD],
            "offset_deg": applied[:, L.S_OFFSET] / DEG, "grade": applied[:, L.S_GRADE],
            "fault": np.array([FAULTS[f] or "" for f in self.faults.tolist()], dtype=object)}
        return (self.obs.copy(), self.rewards.copy(), terminated, truncated, info)

    def close(self) -> None:
        for env in self.envs:
            env.close()


class EVSRMVectorEnv(VectorEnv):
    """``EVSRM-v0`` × ``num_envs`` as a Gymnasium ``VectorEnv`` over one :class:`EVSRMBatch`.

    Same arguments as the single env (``render_mode`` must stay ``None``), and ``parallel``.
    Next-step autoreset, as ``SyncVectorEnv``: the step after an episode ends resets that
    sub-env, ignores its action and returns its first observation with reward 0.
    ``reset(seed=s)`` seeds sub-env k with s + k. ``info`` holds arrays of :data:`INFO_FIELDS`
    and ``fault``.
    """

    metadata = {"autoreset_mode": AutoresetMode.NEXT_STEP, "render_modes": []}

    def __init__(self, num_envs: int = 1, parallel: bool = False, **env_kwargs):
        env_kwargs.pop("max_episode_steps", None)  # make_vec's; the scenario sets the length
        self.batch = EVSRMBatch(num_envs, parallel, **env_kwargs)
        self.num_envs = self.batch.num_envs
        self.single_observation_space = self.batch.first.observation_space
        self.single_action_space = self.batch.first.action_space
        self.observation_space = batch_space(self.single_observation_space, self.num_envs)
        self.action_space = batch_space(self.single_action_space, self.num_envs)
        self._autoreset = np.zeros(self.num_envs, dtype=bool)
        self._ready = False

    def reset(self, *, seed: int | list[int | None] | None = None,
              options: dict[str, Any] | None = None):
        seeds = _seeds(seed, self.num_envs)
        obs = np.stack([self.batch.reset_one(k, seeds[k], options)[0]
                        for k in range(self.num_envs)])
        self._autoreset[:] = False
        self._ready = True
        return obs, {}

    def step(self, actions):
        if not self._ready:
            raise RuntimeError("call reset() before step()")
        resetting = self._autoreset.copy()
        first_obs = {int(k): self.batch.reset_one(int(k))[0] for k in np.nonzero(resetting)[0]}
        obs, reward, terminated, truncated, info = self.batch.step(actions, ~resetting)
        for k, o in first_obs.items():
            obs[k], reward[k], terminated[k], truncated[k] = o, 0.0, False, False
        self._autoreset = terminated | truncated
        return obs, reward, terminated, truncated, info

    def close_extras(self, **kwargs):
        self.batch.close()


def _seeds(seed, n: int) -> list[int | None]:
    """Per-sub-env seeds: ``None``, an int s (s + k for sub-env k) or a list of n."""
    if seed is None:
        return [None] * n
    if isinstance(seed, (int, np.integer)) and not isinstance(seed, bool):
        return [int(seed) + k for k in range(n)]
    seeds = list(seed)
    if len(seeds) != n:
        raise ValueError(f"seed must be None, an int or a list of {n} seeds, got {seed!r}")
    return seeds
