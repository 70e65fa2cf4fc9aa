"""Uniform-grid bilinear look-ups of the magnetic tables (eqs 12–13).

Tables are indexed ``table[j, k]``: row j is the angle θ_j = j·Δθ over one electrical period
(the last row repeats the first), column k the flux ψ_k = k·Δψ (current table i(θ, ψ)) or the
current i_k = k·Δi (torque table T(θ, i)). A coordinate is located on its grid by
:func:`grid_cell`, which the plant calls with the cell of the previous sub-step: the angle, the
flux and the current move a small fraction of a cell per sub-step, so the test that the cell is
still valid is a branch the processor predicts, with no float-integer conversion, and the table
loads do not wait for the flux (they leave the flux's loop-carried chain). The angle weights are
shared by the current and the torque look-ups. Indices are unsigned integers: numba then emits
no negative-index wraparound on every table access (the hot path of the plant).
"""

import numpy as np
from numba import njit

from . import FASTMATH


@njit(cache=True, fastmath=FASTMATH)
def grid_cell(x, k, k_f, last):
    """Cell of the grid coordinate ``x`` (-, the coordinate over its grid step) as ``(k, k_f)``.

    ``k`` (unsigned) and ``k_f`` = float(k) are the cell of the previous call (any valid cell
    will do to start); ``last`` is the last cell, the number of intervals minus one. Beyond it
    the last cell is used (a linear extension), before the first (x ≤ 0) the first.
    """
    if x >= k_f and x < k_f + 1.0:
        return k, k_f
    k = np.uint64(x) if x > 0.0 else np.uint64(0)
    if k > np.uint64(last):
        k = np.uint64(last)
    return k, float(k)


@njit(cache=True, fastmath=FASTMATH)
def bilinear(table, j, w_row, k, w_col):
    """Bilinear value of ``table`` at row ``j + w_row`` and column ``k + w_col`` (weights in
    [0, 1), beyond 1 in the last cell: the extension)."""
    one = np.uint64(1)
    a = table[j, k] + w_col * (table[j, k + one] - table[j, k])
    b = table[j + one, k] + w_col * (table[j + one, k + one] - table[j + one, k])
    return a + w_row * (b - a)


@njit(cache=True, fastmath=FASTMATH)
def current_affine(i_table, j, w_row, k, k_f, inv_d_psi):
    """Bilinear i(θ, ψ) of cell (row ``j`` + ``w_row``, column ``k`` = ``k_f``) as i = α + β·ψ.

    Returns α (A) and β (A/Wb); ``inv_d_psi`` is 1/Δψ (1/Wb). At a fixed angle bilinear
    interpolation is affine in ψ within a cell, which lets the plant write the flux update of
    eq 12 as one multiply-add.
    """
    one = np.uint64(1)
    v0 = i_table[j, k] + w_row * (i_table[j + one, k] - i_table[j, k])
    v1 = i_table[j, k + one] + w_row * (i_table[j + one, k + one] - i_table[j, k + one])
    slope = v1 - v0
    return v0 - slope * k_f, slope * inv_d_psi

