"""What a call of either integrator reads and leaves behind: the state read and written back,
the outputs (layouts ``X_*`` and ``Y_*`` of :mod:`.layout`)."""

import numpy as np
from numba import njit

from .layout import (
    X_DIST,
    X_OMEGA,
    X_PSI,
    X_THETA,
    X_TIME,
    X_TWIST,
    X_V,
    Y_DIST,
    Y_E_CU,
    Y_E_DC,
    Y_E_DEVICE,
    Y_E_EM,
    Y_E_GRADE,
    Y_E_IRON,
    Y_E_LOSS,
    Y_I_PEAK,
    Y_I_RMS,
    Y_OMEGA_MEAN,
    Y_OVERFLOW,
    Y_T_MAX,
    Y_T_MEAN,
    Y_T_MIN,
    Y_T_STD,
    Y_V_MEAN,
)


@njit(cache=True)
def store_state(x, psis, modes, theta, omega_m, twist, v, dist, time_end):
    """Write the call's final state into ``x``: the phase fluxes ``psis`` (Wb) and converter
    ``modes``, the rotor angle (rad), motor speed (rad/s), shaft twist (rad), velocity (m/s),
    distance (m) and clock (s)."""
    q = psis.shape[0]
    for k in range(q):
        x[X_PSI + k] = psis[k]
    for k in range(q):
        x[X_PSI + q + k] = modes[k]
    x[X_THETA] = theta
    x[X_OMEGA] = omega_m
    x[X_TWIST] = twist
    x[X_V] = v
    x[X_DIST] = dist
    x[X_TIME] = time_end


@njit(cache=True)
def store_outputs(y, t_mean, t_min, t_max, t_std, i_rms, i_peak, e_dc, e_cu, e_em, e_loss,
                  e_grade, d_dist, v_mean, omega_mean, n_over, e_device, e_iron):
    """Write the call's outputs into ``y``: torque statistics (N·m), RMS and peak current (A),
    the energies (J), distance (m), mean velocity (m/s) and motor speed (rad/s), the overflow
    count."""
    y[Y_T_MEAN] = t_mean
    y[Y_T_MIN] = t_min
    y[Y_T_MAX] = t_max
    y[Y_T_STD] = t_std
    y[Y_I_RMS] = i_rms
    y[Y_I_PEAK] = i_peak
    y[Y_E_DC] = e_dc
    y[Y_E_CU] = e_cu
    y[Y_E_EM] = e_em
    y[Y_E_LOSS] = e_loss
    y[Y_E_GRADE] = e_grade
    y[Y_DIST] = d_dist
    y[Y_V_MEAN] = v_mean
    y[Y_OMEGA_MEAN] = omega_mean
    y[Y_OVERFLOW] = n_over
    y[Y_E_DEVICE] = e_device
    y[Y_E_IRON] = e_iron


@njit(cache=True)
def load_state(x, q):
    """The state ``x`` of a ``q``-phase plant as the integrators carry it: rotor angle (rad),
    motor speed (rad/s), shaft twist (rad), velocity (m/s), distance (m), clock (s), and new
    arrays of the phase fluxes (Wb) and converter modes (integers)."""
    psis = np.empty(q)
    modes = np.empty(q, np.int64)
    for k in range(q):
        psis[k] = x[X_PSI + k]
        modes[k] = int(x[X_PSI + q + k])
    return x[X_THETA], x[X_OMEGA], x[X_TWIST], x[X_V], x[X_DIST], x[X_TIME], psis, modes
