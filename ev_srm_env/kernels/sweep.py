"""Steady-state sweep: many constant-speed operating points in one compiled call.

The paper builds its controller's look-up table "from the steady state simulation of SRM". Each
point holds the motor speed fixed (the dynamometer mode of :func:`.plant.step_plant`). It
settles for whole electrical periods from zero flux, then accumulates over whole periods. Every
phase demagnetises once per period, so one settling period reaches periodic steady state when the
window and its tail are shorter than the period. The points are independent; the batch runs
serially (numba's OpenMP layer is slow on this project's 2-core machines).
"""

import math

import numpy as np
from numba import njit

from .layout import (
    C_HOLD,
    C_I_REF,
    C_THETA_OFF,
    C_THETA_ON,
    N_CMD,
    N_OUT,
    P_GEAR,
    P_MECH_EVERY,
    P_PERIOD,
    P_PHASES,
    P_R_WHEEL,
    TR_PHASE,
    X_OMEGA,
    X_PSI,
    X_V,
)
from .plant import step_plant


@njit(cache=True)
def sweep_steady_state(points, theta_off, p, i_table, t_table, grid, dt, periods_settle,
                       periods_measure, out):
    """Accumulate the plant outputs over ``periods_measure`` electrical periods, for each point.

    ``points`` has shape (N, 3): motor speed ω_m (rad/s, > 0), θ_on (rad) and i_ref (A).
    ``theta_off`` is in rad. ``p``, the tables, ``grid`` and ``dt`` (s) are as for
    :func:`step_plant`. ``periods_settle`` and ``periods_measure`` count electrical periods.
    ``out`` (N, N_OUT) receives the outputs (layout ``Y_*``) of each point's measured periods.
    """
    q = int(p[P_PHASES])
    m_every = int(p[P_MECH_EVERY])
    x = np.zeros(X_PSI + 2 * q)
    c = np.zeros(N_CMD)
    y = np.zeros(N_OUT)
    no_trace = np.zeros((0, TR_PHASE + 2 * q))
    for n in range(points.shape[0]):
        omega = points[n, 0]
        x[:] = 0.0
        x[X_OMEGA] = omega
        x[X_V] = omega * p[P_R_WHEEL] / p[P_GEAR]
        c[:] = 0.0
        c[C_THETA_ON] = points[n, 1]
        c[C_THETA_OFF] = theta_off
        c[C_I_REF] = points[n, 2]
        c[C_HOLD] = 1.0
        # sub-steps of one electrical period, rounded up to whole mechanical steps
        n_period = int(math.ceil(p[P_PERIOD] / (omega * dt) / m_every)) * m_every
        if periods_settle > 0:
            step_plant(x, c, p, i_table, t_table, grid, n_period * periods_settle, dt, y,
                       no_trace, 1)
        step_plant(x, c, p, i_table, t_table, grid, n_period * periods_measure, dt, y,
                   no_trace, 1)
        out[n, :] = y
