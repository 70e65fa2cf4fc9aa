"""Steady-state operating points of the drive at constant speed: the data behind look-up tables.

:func:`sweep` runs every combination of motor speed, turn-on angle and current reference, with a
fixed turn-off angle, in one compiled batch (:mod:`ev_srm_env.kernels.sweep`). For each point it
returns the mean torque, the torque ripple and the RMS and peak phase currents over whole
electrical periods in periodic steady state.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from .kernels import layout as L
from .kernels.sweep import sweep_steady_state
from .plant import Plant

DEG = math.pi / 180


class SweepResult(NamedTuple):
    """Steady-state outputs on the grid speed × θ_on × i_ref (arrays of that shape)."""

    speed_rpm: np.ndarray
    """Motor speeds (rpm), axis 0."""
    theta_on_deg: np.ndarray
    """Turn-on angles (deg), axis 1."""
    i_ref: np.ndarray
    """Current references (A), axis 2."""
    theta_off_deg: float
    """The fixed turn-off angle (deg)."""
    torque: np.ndarray
    """Mean electromagnetic torque (N·m)."""
    ripple: np.ndarray
    """Torque ripple, max − min (N·m)."""
    i_rms: np.ndarray
    """RMS phase current (A)."""
    i_peak: np.ndarray
    """Peak phase current (A)."""


def sweep(plant: Plant, speed_rpm, theta_on_deg, i_ref, theta_off_deg: float,
          periods_settle: int = 1, periods_measure: int = 1) -> SweepResult:
    """Steady state at every (speed, θ_on, i_ref) of the given 1-D grids, with θ_off fixed.

    Speeds are in rpm (> 0), angles in degrees, currents in A (within the converter limit).
    Each window must be shorter than one period. Raises ``ValueError`` on bad grids.
    """
    speeds = np.asarray(speed_rpm, dtype=float)
    ons = np.asarray(theta_on_deg, dtype=float)
    currents = np.asarray(i_ref, dtype=float)
    for name, arr in (("speed_rpm", speeds), ("theta_on_deg", ons), ("i_ref", currents)):
        if arr.ndim != 1 or arr.size == 0 or not np.all(np.isfinite(arr)):
            raise ValueError(f"{name} must be a non-empty 1-D array of finite values")
    if np.any(speeds <= 0):
        raise ValueError("speed_rpm must be > 0 (steady state needs the rotor turning)")
    period_deg = math.degrees(plant.params.motor.period)
    width = theta_off_deg - ons
    if not (math.isfinite(theta_off_deg) and np.all((width > 0) & (width < period_deg))):
        raise ValueError(f"theta_off_deg − theta_on_deg must be in (0, {period_deg:.6g}) deg for "
                         f"every θ_on, got theta_off_deg = {theta_off_deg!r}")
    if np.any(currents < 0) or np.any(currents > plant.params.converter.i_max):
        raise ValueError(f"i_ref must be in [0, {plant.params.converter.i_max}] A")
    if not (int(periods_settle) >= 0 and int(periods_measure) >= 1):
        raise ValueError("periods_settle must be ≥ 0 and periods_measure ≥ 1")
    grid = np.stack(np.meshgrid(speeds * 2 * math.pi / 60, ons * DEG, currents, indexing="ij"),
                    axis=-1).reshape(-1, 3)
    out = np.zeros((grid.shape[0], L.N_OUT))
    sweep_steady_state(grid, theta_off_deg * DEG, plant.p, plant.tables.current,
                       plant.tables.torque, plant.grid, plant.dt, int(periods_settle),
                       int(periods_measure), out)
    shape = (speeds.size, ons.size, currents.size)
    return SweepResult(speeds, ons, currents, float(theta_off_deg),
                       out[:, L.Y_T_MEAN].reshape(shape),
                       (out[:, L.Y_T_MAX] - out[:, L.Y_T_MIN]).reshape(shape),
                       out[:, L.Y_I_RMS].reshape(shape), out[:, L.Y_I_PEAK].reshape(shape))
