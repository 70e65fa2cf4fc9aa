"""Compile every kernel once, so that later processes load them from numba's cache.

numba compiles a kernel at its first call in a process unless its cache (``cache=True``,
``__pycache__`` beside the module, or ``NUMBA_CACHE_DIR``) holds it for the same signature.
A fresh worker (a Ray task, a process pool, a new CI machine) otherwise spends tens of seconds
compiling before its first step. :func:`warmup` calls each entry point with the types the
env, the batched env and the steady-state sweeps use.
"""

from __future__ import annotations

import time
from typing import Any


def warmup() -> float:
    """Compile (or load from the cache) the kernels of the plant, the env in each action mode,
    the batched env (serial and parallel), the servo and feed-forward and the steady-state
    sweep. Returns the seconds it took: about a second with a warm cache."""
    import numpy as np

    from .env import EVSRMEnv
    from .plant import Plant
    from .steady_state import build_control_tables
    from .vector import EVSRMVectorEnv

    t0 = time.perf_counter()
    Plant().step(0.0, 0.1, 1.0, 10)
    kinds: list[dict[str, Any]] = [
        {"obs_version": 0}, {"obs_version": 1, "action_mode": "on_off_current"},
        {"obs_version": 1, "action_mode": "torque", "braking": True, "torque_feedforward": True,
         "torque_kp": 50.0}]
    for kwargs in kinds:
        env = EVSRMEnv(episode_s=1.0, **kwargs)
        env.reset(seed=0)
        env.step(np.zeros(env.action_space.shape, dtype=np.float32))
        env.close()
    for parallel in (False, True):
        batch = EVSRMVectorEnv(2, parallel=parallel, episode_s=1.0, obs_version=1)
        batch.reset(seed=0)
        shape = batch.single_action_space.shape
        assert shape is not None
        batch.step(np.zeros((2, *shape), dtype=np.float32))
        batch.close()
    build_control_tables(speed_rpm=(100.0, 400.0), theta_on_deg=(-5.0, 0.0), i_ref=(2.0, 6.0),
                         torque_cmd=(0.5, 1.0))
    return time.perf_counter() - t0
