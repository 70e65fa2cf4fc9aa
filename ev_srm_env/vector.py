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
A ``copy.deepcopy`` or a pickle round trip of either (or of the batch) continues exactly as the
original, autoresets included (:meth:`EVSRMBatch.__setstate__`). Stepping a vehicle past its
episode's end, or one never reset, through :meth:`EVSRMBatch.step` raises ``RuntimeError``
before the compiled call (the wrappers autoreset, so they never do).
"""

from __future__ import annotations

from typing import Any

import numpy as np
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.vector.utils import batch_space

from . import _validate as V
from .env import DEG, FAULTS, EVSRMEnv
from .kernels import layout as L
from .kernels.control import control_steps, control_steps_parallel

INFO_FIELDS = ("time", "v", "v_ref", "omega_m", "distance", "theta_on_deg", "theta_off_deg",
               "i_ref", "t_cmd", "t_e_mean", "t_e_ripple", "i_rms", "i_peak", "e_dc", "e_cu",
               "e_device", "e_iron", "phase_faults", "f_load", "offset_deg", "grade")
"""The arrays of a batch step's ``info`` (as in the single env's ``info``), plus ``fault``."""


class EVSRMBatch:
    """N vehicles of ``EVSRMEnv(**env_kwargs)`` with one state array, stepped together.

    ``parallel=True`` spreads the vehicles over numba's threads (opt-in: on this project's
    2-core machines numba's default OpenMP layer is slow; ``NUMBA_THREADING_LAYER=workqueue``
    avoids it). The results are the same either way.
    """

    def __init__(self, num_envs: int, parallel: bool = False, **env_kwargs):
        self.parallel = V.flag("parallel", parallel)
        self._kernel = control_steps_parallel if self.parallel else control_steps
        num_envs = int(V.number("num_envs", num_envs, lo=1, integer=True))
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

    def __getstate__(self) -> dict:
        state = self.__dict__.copy()
        del state["_kernel"]  # a compiled dispatcher: chosen again from ``parallel``
        return state

    def __setstate__(self, state: dict) -> None:
        """A deep copy or an unpickled batch: its plants' state and parameters come back as
        separate arrays, so make them rows of the batch's arrays again (else an autoreset would
        reset a vehicle's own copy while the batch steps on from its terminal state). A batch
        pickled by a version of other array layouts raises ``ValueError`` (the compiled step
        does not check its bounds)."""
        widths = (state["ep"].shape[1], state["k"].size)
        if widths != (L.N_EPISODE, L.N_CONTROL):
            raise ValueError(f"this batch was pickled by another version of ev_srm_env (episode "
                             f"and control arrays of {widths[0]} and {widths[1]} values, not "
                             f"{L.N_EPISODE} and {L.N_CONTROL}): make it again")
        self.__dict__.update(state)
        self._kernel = control_steps_parallel if self.parallel else control_steps
        for k, env in enumerate(self.envs):
            env.plant.state, env.plant.p = self.x[k], self.p[k]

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

    def check_actions(self, actions, active: np.ndarray) -> np.ndarray:
        """``actions`` as a C-contiguous float64 array of shape (num_envs, n_act), those of the
        ``active`` vehicles finite; bool, complex and non-numbers raise ``TypeError``."""
        a = np.ascontiguousarray(V.numbers_array("actions", actions, finite=False))
        if a.shape != (self.num_envs, self.n_act):
            raise ValueError(f"actions must have shape ({self.num_envs}, {self.n_act}), got "
                             f"{a.shape}")
        bad = ~np.isfinite(a).all(axis=1) & active
        if bad.any():
            raise ValueError(f"actions must be finite; sub-envs {np.nonzero(bad)[0].tolist()} "
                             f"got {a[bad].tolist()}")
        return a

    def step(self, actions, active: np.ndarray):
        """Step the vehicles with ``active``; returns ``obs`` (a fresh float32 array),
        ``reward``, ``terminated``, ``truncated`` and the ``info`` dict of arrays (rows of
        inactive vehicles hold their last values)."""
        active = np.asarray(active, dtype=bool)
        return self.advance(self.check_actions(actions, active), active)

    def advance(self, a: np.ndarray, active: np.ndarray):
        """:meth:`step` with actions ``a`` that :meth:`check_actions` returned for ``active`` (a
        bool array): for a caller that checks them before doing anything else."""
        # the kernel reads schedule rows ep[E_STEP] and + 1 unchecked: refuse to step past the
        # end (a never-reset vehicle has E_MAX_STEPS = 0). A faulted one may step on: the
        # wrappers autoreset it.
        past = active & (self.ep[:, L.E_STEP] >= self.ep[:, L.E_MAX_STEPS])
        if past.any():
            raise RuntimeError(f"sub-envs {np.nonzero(past)[0].tolist()} are at the end of their "
                               f"episode (truncated) or were never reset: call reset_one() on "
                               f"them before stepping them")
        if self.ep[:, L.E_MAX_STEPS].max() >= self.sched.shape[1]:  # rows 0 … max_steps
            raise RuntimeError("the batch's schedule is shorter than an episode: reset_one() "
                               "every sub-env after changing its scenario")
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
            "e_cu": y[:, L.Y_E_CU].copy(), "e_device": y[:, L.Y_E_DEVICE].copy(),
            "e_iron": y[:, L.Y_E_IRON].copy(), "phase_faults": applied[:, L.S_FAULTS].astype(int),
            "f_load": applied[:, L.S_F_LOAD],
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
        a = self.batch.check_actions(actions, ~resetting)  # before the resets: a refusal changes
        first_obs = {int(k): self.batch.reset_one(int(k))[0] for k in np.nonzero(resetting)[0]}
        obs, reward, terminated, truncated, info = self.batch.advance(a, ~resetting)  # none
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
