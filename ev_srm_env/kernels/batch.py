"""Many vehicles in one compiled call: the batched env's kernel.

Each row of the state, command, parameter and output arrays is one vehicle; the row is advanced by
:func:`.plant.step_plant` exactly as a single env would advance it, so a batch and N single envs
agree to the last bit. The loop is serial (numba's OpenMP layer is slow on this project's 2-core
machines).
"""

import numpy as np
from numba import njit, prange

from .layout import TR_PHASE, X_PSI
from .plant import step_plant


@njit(cache=True)
def step_plants(x, c, p, i_table, t_table, grid, n_sub, dt, y, active):
    """Advance every vehicle with ``active[n]`` by ``n_sub`` sub-steps of ``dt`` (s).

    ``x`` (N, state), ``c`` (N, N_CMD), ``p`` (N, N_PARAMS) and ``y`` (N, N_OUT) are rows of the
    layouts of :mod:`.layout` (SI units); the tables and ``grid`` are shared, as for
    :func:`step_plant`. Inactive rows are left as they are.
    """
    q = (x.shape[1] - X_PSI) // 2
    no_trace = np.zeros((0, TR_PHASE + 2 * q))
    for n in range(x.shape[0]):
        if active[n]:
            step_plant(x[n], c[n], p[n], i_table, t_table, grid, n_sub, dt, y[n], no_trace, 1)


@njit(cache=True, parallel=True)
def step_plants_parallel(x, c, p, i_table, t_table, grid, n_sub, dt, y, active):
    """:func:`step_plants` with the vehicles spread over numba's threads (opt-in: the batched
    env's ``parallel=True``). Each vehicle's arithmetic is the same, so are the results."""
    q = (x.shape[1] - X_PSI) // 2
    for n in prange(x.shape[0]):
        if active[n]:
            no_trace = np.zeros((0, TR_PHASE + 2 * q))
            step_plant(x[n], c[n], p[n], i_table, t_table, grid, n_sub, dt, y[n], no_trace, 1)
