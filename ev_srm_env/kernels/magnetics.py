"""Uniform-grid bilinear look-ups of the magnetic tables (eqs 12–13).

Tables are indexed ``table[j, k]``: row j is the angle θ_j = j·Δθ over one electrical period
(the last row repeats the first), column k the flux ψ_k = k·Δψ (current table i(θ, ψ)) or the
current i_k = k·Δi (torque table T(θ, i)). The angle weights are computed once per phase and
sub-step and shared by both look-ups. Indices are unsigned integers: numba then emits no
negative-index wraparound on every table access (the hot path of the plant).
"""

import numpy as np
from numba import njit


@njit(cache=True)
def angle_cell(theta, inv_d_theta, n_theta):
    """Row index and fractional weight of ``theta`` (rad, in [0, period)) on the angle grid.

    ``inv_d_theta`` is 1/Δθ (1/rad), ``n_theta`` the number of angle intervals.
    """
    x = theta * inv_d_theta
    if x <= 0.0:
        return np.uint64(0), 0.0
    j = np.uint64(x)
    if j > np.uint64(n_theta - 1):
        j = np.uint64(n_theta - 1)
    return j, x - j


@njit(cache=True)
def lookup(table, j, w_theta, y, inv_dy):
    """Bilinear value of ``table`` at row ``j + w_theta`` and column coordinate ``y`` ≥ 0.

    ``y`` is in the column's unit (Wb or A) and ``inv_dy`` its inverse grid step. Beyond the last
    column the last interval is extended linearly (the iron's saturated incremental slope).
    """
    x = y * inv_dy
    n = np.uint64(table.shape[1] - 2)
    k = np.uint64(x) if x > 0.0 else np.uint64(0)
    if k > n:
        k = n
    w = x - k
    one = np.uint64(1)
    a = table[j, k] + w * (table[j, k + one] - table[j, k])
    b = table[j + one, k] + w * (table[j + one, k + one] - table[j + one, k])
    return a + w_theta * (b - a)


@njit(cache=True)
def flux_cell(x_psi, k_prev, n_psi):
    """Column of the current table holding the flux coordinate ``x_psi`` = ψ/Δψ (-).

    ``k_prev`` is the phase's column at the previous sub-step: the flux moves a small fraction of a
    cell per sub-step, so the test that it is still valid is a branch the processor predicts, and
    the table loads do not wait for the flux (they leave the flux's loop-carried chain). Beyond the
    last column the last interval is used (linear extension).
    """
    if x_psi >= k_prev and x_psi < k_prev + 1.0:
        return k_prev
    k = np.uint64(x_psi) if x_psi > 0.0 else np.uint64(0)
    if k > np.uint64(n_psi - 1):
        k = np.uint64(n_psi - 1)
    return k


@njit(cache=True)
def current_affine(i_table, j, w_theta, k, inv_d_psi):
    """Bilinear i(θ, ψ) of cell (row ``j`` + ``w_theta``, column ``k``) as i = α + β·ψ.

    Returns α (A) and β (A/Wb). At a fixed angle bilinear interpolation is affine in ψ within a
    cell, which lets the plant write the flux update of eq 12 as one multiply-add.
    """
    one = np.uint64(1)
    v0 = i_table[j, k] + w_theta * (i_table[j + one, k] - i_table[j, k])
    v1 = i_table[j, k + one] + w_theta * (i_table[j + one, k + one] - i_table[j, k + one])
    slope = v1 - v0
    return v0 - slope * k, slope * inv_d_psi
