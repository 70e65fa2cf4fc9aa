"""Many ``EVSRM-v0`` vehicles stepped in one compiled call: the native vector env.

:class:`EVSRMBatch` holds N :class:`~ev_srm_env.env.EVSRMEnv` instances whose plants keep their
state and parameters in rows of one array each. A step checks and maps all the actions at once,
advances every plant in one call of :func:`ev_srm_env.kernels.batch.step_plants`, and computes
the observations, rewards and ends with array operations. Each sub-env's own :meth:`reset`
draws its episode (scenario, randomised vehicle, rotor angle) from its own ``np_random``, so a
batch with seed s follows the same trajectories as N single envs seeded s, s + 1, … (the tests
assert it to the bit).

:class:`EVSRMVectorEnv` is the Gymnasium ``VectorEnv`` (``gymnasium.make_vec("EVSRM-v0",
num_envs=N, vectorization_mode="vector_entry_point")``), with next-step autoreset like
``SyncVectorEnv``. :class:`agents.vec_env.EVSRMVecEnv` is the SB3 ``VecEnv`` over the same batch.
The batch does not render and keeps no per-step history: use a single env for that.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.vector.utils import batch_space

from .env import DEG, OBS_LIMIT, EVSRMEnv
from .kernels import layout as L
from .kernels.batch import step_plants, step_plants_parallel

INFO_FIELDS = ("time", "v", "v_ref", "omega_m", "distance", "theta_on_deg", "theta_off_deg",
               "i_ref", "t_e_mean", "t_e_ripple", "i_rms", "i_peak", "e_dc", "e_cu", "f_load",
               "offset_deg", "grade")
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
        self._kernel = step_plants_parallel if parallel else step_plants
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
        self.x = np.zeros((n, first.plant.state.size))
        self.p = np.zeros((n, first.plant.p.size))
        self.c = np.zeros((n, L.N_CMD))
        self.y = np.zeros((n, L.N_OUT))
        for k, env in enumerate(self.envs):
            env.plant.adopt_buffers(self.x[k], self.p[k])
        plant = first.plant
        self._tables = (plant.tables.current, plant.tables.torque, plant.grid)
        self.n_sub, self.dt, self.control_dt = first.n_sub, plant.dt, first.control_dt
        self.n_act = first.n_act
        self.period_deg = math.degrees(plant.params.motor.period)
        self.first = first
        self.steps = np.zeros(n, dtype=np.int64)
        self.max_steps = np.zeros(n, dtype=np.int64)
        self.v_fault = np.zeros(n)
        self.prev = np.zeros((n, self.n_act))
        self.distance = np.zeros(n)
        self.last = np.zeros((n, L.N_OUT))  # outputs of each vehicle's last step (0 at reset)
        self.sched = np.zeros((n, 1, 7))

    def reset_one(self, k: int, seed: int | None = None, options: dict | None = None):
        """Reset vehicle ``k`` through its own env (same draws as a single env); returns the
        env's ``(obs, info)``."""
        env = self.envs[k]
        obs, info = env.reset(seed=seed, options=options)
        rows = env._schedule.shape[0]
        if rows > self.sched.shape[1]:  # a longer episode: grow the shared schedule
            grown = np.zeros((self.num_envs, rows, 7))
            grown[:, :self.sched.shape[1]] = self.sched
            self.sched = grown
        self.sched[k, :rows] = env._schedule
        self.max_steps[k] = env.max_steps
        self.v_fault[k] = env.v_fault
        self.steps[k] = 0
        self.prev[k] = 0.0
        self.distance[k] = 0.0
        self.last[k] = 0.0
        return obs, info

    def step(self, actions, active: np.ndarray):
        """Step the vehicles with ``active``; returns arrays ``obs`` (float32), ``reward``,
        ``terminated``, ``truncated`` and the ``info`` dict of arrays (rows of inactive vehicles
        are not meaningful)."""
        e = self.first
        a = np.asarray(actions, dtype=float)
        if a.shape != (self.num_envs, self.n_act):
            raise ValueError(f"actions must have shape ({self.num_envs}, {self.n_act}), got "
                             f"{a.shape}")
        bad = ~np.isfinite(a).all(axis=1) & active
        if bad.any():
            raise ValueError(f"actions must be finite; sub-envs {np.nonzero(bad)[0].tolist()} "
                             f"got {a[bad].tolist()}")
        a = np.clip(a, -1.0, 1.0)
        # the single env's _physical, element by element
        lo, hi = e.theta_on_range
        theta_on = lo + 0.5 * (a[:, 0] + 1.0) * (hi - lo)
        if self.n_act == 3:
            off_lo, off_hi = e.theta_off_range
            theta_off = off_lo + 0.5 * (a[:, 1] + 1.0) * (off_hi - off_lo)
        else:
            theta_off = np.full(self.num_envs, e.theta_off)
        u = a[:, -1]
        i_ref = u * e.i_max if e.braking else 0.5 * (u + 1.0) * e.i_max
        brake = i_ref < 0.0
        start = np.where(brake, self.period_deg - theta_off, theta_on)
        stop = np.where(brake, self.period_deg - theta_on, theta_off)
        idx = np.arange(self.num_envs)
        applied = self.sched[idx, self.steps]  # in force during this step: its start time
        c = self.c
        c[:, L.C_THETA_ON] = start * DEG
        c[:, L.C_THETA_OFF] = stop * DEG
        c[:, L.C_I_REF] = np.abs(i_ref)
        c[:, L.C_F_LOAD] = applied[:, 4]
        c[:, L.C_OFFSET] = applied[:, 5]
        c[:, L.C_GRADE] = applied[:, 6]
        self._kernel(self.x, c, self.p, *self._tables, self.n_sub, self.dt, self.y, active)
        if not np.isfinite(self.x[active]).all():
            broken = np.nonzero(active & ~np.isfinite(self.x).all(axis=1))[0].tolist()
            raise FloatingPointError(f"the plant state of sub-envs {broken} became non-finite")
        self.steps[active] += 1
        self.distance[active] += self.y[active, L.Y_DIST]
        self.last[active] = self.y[active]
        change = ((a - self.prev) ** 2).sum(axis=1) / 4.0
        self.prev[active] = a[active]
        obs = self.observations()
        row = self.sched[idx, np.minimum(self.steps, self.max_steps)]
        v, v_ref = self.x[:, L.X_V], row[:, 0]
        w = e.weights
        ripple = self.y[:, L.Y_T_MAX] - self.y[:, L.Y_T_MIN]
        reward = (-np.abs(v_ref - v) / e.v_scale - w["i_rms"] * (self.y[:, L.Y_I_RMS] / e.i_max)
                  ** 2 - w["ripple"] * ripple / e.t_scale - w["action_change"] * change)
        overspeed, backwards = v > self.v_fault, v < -0.2
        terminated = overspeed | backwards
        truncated = (self.steps >= self.max_steps) & ~terminated
        info: dict[str, Any] = {
            "time": self.steps * self.control_dt, "v": v.copy(), "v_ref": v_ref,
            "omega_m": self.x[:, L.X_OMEGA].copy(), "distance": self.distance.copy(),
            "theta_on_deg": theta_on, "theta_off_deg": theta_off, "i_ref": i_ref,
            "t_e_mean": self.y[:, L.Y_T_MEAN].copy(), "t_e_ripple": ripple,
            "i_rms": self.y[:, L.Y_I_RMS].copy(), "i_peak": self.y[:, L.Y_I_PEAK].copy(),
            "e_dc": self.y[:, L.Y_E_DC].copy(), "e_cu": self.y[:, L.Y_E_CU].copy(),
            "f_load": applied[:, 4], "offset_deg": applied[:, 5] / DEG, "grade": applied[:, 6],
            "fault": np.where(overspeed, "overspeed",
                              np.where(backwards, "runaway_backwards", "")).astype(object)}
        return obs, reward, terminated, truncated, info

    def observations(self) -> np.ndarray:
        """The single env's observation of every vehicle, as a fresh (N, obs) float32 array."""
        e = self.first
        row = self.sched[np.arange(self.num_envs), np.minimum(self.steps, self.max_steps)]
        vs, v = e.v_scale, self.x[:, L.X_V]
        raw = np.column_stack([v / vs, row[:, 0] / vs, (row[:, 0] - v) / vs, row[:, 1] / vs,
                               row[:, 2] / vs, row[:, 3] / vs,
                               self.x[:, L.X_OMEGA] / e.omega_scale,
                               self.last[:, L.Y_T_MEAN] / e.t_scale,
                               self.last[:, L.Y_I_RMS] / e.i_max, row[:, 6] / 0.1,
                               row[:, 4] / 100.0, self.prev])
        return np.clip(raw, -OBS_LIMIT, OBS_LIMIT).astype(np.float32)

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
