"""One control period of ``EVSRM-v0`` compiled: action → commands → plant → observation, reward.

:func:`control_step` is the env's step for one vehicle, with the physics in
:func:`.plant.step_plant`: it clips and maps the normalised action to θ_on, θ_off and i_ref
(mirroring the window into the falling-inductance half for a negative i_ref), applies the
schedule's disturbances in force at the step's start, advances the plant, and writes the next
observation. The single env (:class:`ev_srm_env.env.EVSRMEnv`) calls it once per step and the
batched env (:mod:`ev_srm_env.vector`) calls :func:`control_steps` for all its vehicles, so both
run the same arithmetic and agree to the bit. Layouts ``K_*``, ``E_*``, ``S_*``, ``A_*`` are in
:mod:`.layout`; all values SI except angles in degrees at the action boundary.
"""

import math

import numpy as np
from numba import njit, prange

from .layout import (
    A_I_REF,
    A_THETA_OFF,
    A_THETA_ON,
    C_F_LOAD,
    C_GRADE,
    C_HOLD,
    C_I_REF,
    C_OFFSET,
    C_THETA_OFF,
    C_THETA_ON,
    E_DISTANCE,
    E_MAX_STEPS,
    E_STEP,
    E_V_FAULT,
    FAULT_BACKWARDS,
    FAULT_NONE,
    FAULT_OVERSPEED,
    FAULT_PENALTY_STEPS,
    K_BRAKING,
    K_I_MAX,
    K_N_ACT,
    K_OBS_LIMIT,
    K_OFF,
    K_OFF_HI,
    K_OFF_LO,
    K_OMEGA_SCALE,
    K_ON_HI,
    K_ON_LO,
    K_PERIOD_DEG,
    K_T_SCALE,
    K_V_SCALE,
    K_W_CHANGE,
    K_W_ERROR_SQ,
    K_W_I_RMS,
    K_W_RIPPLE,
    S_F_LOAD,
    S_GRADE,
    S_OFFSET,
    S_PREVIEW,
    S_V_REF,
    TR_PHASE,
    X_OMEGA,
    X_PSI,
    X_V,
    Y_DIST,
    Y_I_RMS,
    Y_T_MAX,
    Y_T_MEAN,
    Y_T_MIN,
)
from .plant import step_plant

DEG = math.pi / 180


@njit(cache=True)
def _clip(value, limit):
    return min(max(value, -limit), limit)


@njit(cache=True)
def observe(x, y, sched, ep, prev, k, obs):
    """Write the observation (float32 ``obs``) of state ``x``, last outputs ``y`` (zero after a
    reset), ``sched`` (rows × N_SCHEDULE) at step ``ep[E_STEP]`` (the last row after the end),
    and the previous normalised action ``prev``. ``k`` holds the control constants."""
    row = min(int(ep[E_STEP]), int(ep[E_MAX_STEPS]))
    vs, lim = k[K_V_SCALE], k[K_OBS_LIMIT]
    v, v_ref = x[X_V], sched[row, S_V_REF]
    obs[0] = _clip(v / vs, lim)
    obs[1] = _clip(v_ref / vs, lim)
    obs[2] = _clip((v_ref - v) / vs, lim)
    for j in range(3):
        obs[3 + j] = _clip(sched[row, S_PREVIEW + j] / vs, lim)
    obs[6] = _clip(x[X_OMEGA] / k[K_OMEGA_SCALE], lim)
    obs[7] = _clip(y[Y_T_MEAN] / k[K_T_SCALE], lim)
    obs[8] = _clip(y[Y_I_RMS] / k[K_I_MAX], lim)
    obs[9] = _clip(sched[row, S_GRADE] / 0.1, lim)
    obs[10] = _clip(sched[row, S_F_LOAD] / 100.0, lim)
    for j in range(prev.size):
        obs[11 + j] = _clip(prev[j], lim)


@njit(cache=True)
def to_physical(k, a, phys):
    """Write θ_on, θ_off (deg) and i_ref (A) of the normalised action ``a`` (within [−1, 1])
    into ``phys``: linear maps onto the ranges of the control constants ``k``."""
    lo, hi = k[K_ON_LO], k[K_ON_HI]
    phys[A_THETA_ON] = lo + 0.5 * (a[0] + 1.0) * (hi - lo)
    if int(k[K_N_ACT]) == 3:
        phys[A_THETA_OFF] = k[K_OFF_LO] + 0.5 * (a[1] + 1.0) * (k[K_OFF_HI] - k[K_OFF_LO])
    else:
        phys[A_THETA_OFF] = k[K_OFF]
    u = a[a.size - 1]
    phys[A_I_REF] = u * k[K_I_MAX] if k[K_BRAKING] > 0.0 else 0.5 * (u + 1.0) * k[K_I_MAX]


@njit(cache=True)
def control_step(x, c, p, i_table, t_table, grid, dt, n_sub, y, trace, trace_every, sched, ep,
                 prev, k, action, phys, obs):
    """One control period of one vehicle.

    ``action`` (K_N_ACT,) normalised, finite (the caller checks), clipped here to [−1, 1];
    ``phys`` receives θ_on, θ_off (deg) and i_ref (A); ``x``, ``c``, ``p``, the tables, ``grid``,
    ``dt`` (s), ``n_sub``, ``y``, ``trace`` and ``trace_every`` are as for :func:`step_plant`;
    ``ep`` the episode variables, ``prev`` the previous action (updated), ``obs`` the next
    observation (written). Returns ``(reward, fault, trace_rows, finite)``.
    """
    n_act = int(k[K_N_ACT])
    change = 0.0
    for j in range(n_act):
        a = min(max(action[j], -1.0), 1.0)
        change += (a - prev[j]) ** 2
        prev[j] = a
    change = change / 4.0
    to_physical(k, prev, phys)
    theta_on, theta_off, i_ref = phys[A_THETA_ON], phys[A_THETA_OFF], phys[A_I_REF]
    if i_ref >= 0.0:
        start, stop = theta_on, theta_off
    else:  # regenerative braking: the window mirrored into the falling-inductance half
        start, stop = k[K_PERIOD_DEG] - theta_off, k[K_PERIOD_DEG] - theta_on
    step = int(ep[E_STEP])  # the schedule in force during this step: its start time
    c[C_THETA_ON] = start * DEG
    c[C_THETA_OFF] = stop * DEG
    c[C_I_REF] = abs(i_ref)
    c[C_F_LOAD] = sched[step, S_F_LOAD]
    c[C_OFFSET] = sched[step, S_OFFSET]
    c[C_GRADE] = sched[step, S_GRADE]
    c[C_HOLD] = 0.0
    rows = step_plant(x, c, p, i_table, t_table, grid, n_sub, dt, y, trace, trace_every)
    finite = True
    for j in range(x.size):
        if not math.isfinite(x[j]):
            finite = False
    ep[E_STEP] = step + 1
    ep[E_DISTANCE] += y[Y_DIST]
    observe(x, y, sched, ep, prev, k, obs)
    v = x[X_V]
    v_ref = sched[min(step + 1, int(ep[E_MAX_STEPS])), S_V_REF]
    err = abs(v_ref - v) / k[K_V_SCALE]
    reward = (-err - k[K_W_ERROR_SQ] * err * err
              - k[K_W_I_RMS] * (y[Y_I_RMS] / k[K_I_MAX]) ** 2
              - k[K_W_RIPPLE] * (y[Y_T_MAX] - y[Y_T_MIN]) / k[K_T_SCALE]
              - k[K_W_CHANGE] * change)
    fault = FAULT_NONE
    if v > ep[E_V_FAULT]:
        fault = FAULT_OVERSPEED
    elif v < -0.2:
        fault = FAULT_BACKWARDS
    if fault != FAULT_NONE:
        # the worst step reward for each step left (at most FAULT_PENALTY_STEPS): ending an
        # episode by a fault must never pay, when every step's reward is ≤ 0
        worst = 2.0 + 4.0 * k[K_W_ERROR_SQ] + k[K_W_I_RMS] + k[K_W_RIPPLE] + k[K_W_CHANGE]
        left = min(ep[E_MAX_STEPS] - ep[E_STEP], FAULT_PENALTY_STEPS)
        reward -= worst * max(left, 1.0)
    return reward, fault, rows, finite


@njit(cache=True)
def _batch_row(n, x, c, p, i_table, t_table, grid, dt, n_sub, y, sched, ep, prev, k, actions,
               phys, obs, rewards, faults, finite):
    no_trace = np.zeros((0, TR_PHASE + x.shape[1] - X_PSI))
    r, f, _, ok = control_step(x[n], c[n], p[n], i_table, t_table, grid, dt, n_sub, y[n],
                               no_trace, 1, sched[n], ep[n], prev[n], k, actions[n], phys[n],
                               obs[n])
    rewards[n], faults[n], finite[n] = r, f, ok


@njit(cache=True)
def control_steps(x, c, p, i_table, t_table, grid, dt, n_sub, y, sched, ep, prev, k, actions,
                  active, phys, obs, rewards, faults, finite):
    """:func:`control_step` for every vehicle with ``active[n]``: rows n of ``x``, ``c``, ``p``,
    ``y``, ``sched`` (N × rows × N_SCHEDULE), ``ep``, ``prev``, ``actions``, ``phys``, ``obs``;
    ``rewards``, ``faults`` and ``finite`` receive the results. Serial."""
    for n in range(x.shape[0]):
        if active[n]:
            _batch_row(n, x, c, p, i_table, t_table, grid, dt, n_sub, y, sched, ep, prev, k,
                       actions, phys, obs, rewards, faults, finite)


@njit(cache=True, parallel=True)
def control_steps_parallel(xs, cs, ps, i_table, t_table, grid, dt, n_sub, ys, scheds, eps,
                           prevs, k, actions, active, physs, observations, rewards, faults,
                           finite):
    """:func:`control_steps` with the vehicles spread over numba's threads (opt-in). Each
    vehicle's arithmetic is the same, so are the results. (The plural argument names are
    deliberate: with control_step's own names numba's parfor lowering failed with a
    duplicate-argument error.)"""
    for n in prange(xs.shape[0]):
        if active[n]:
            _batch_row(n, xs, cs, ps, i_table, t_table, grid, dt, n_sub, ys, scheds, eps, prevs,
                       k, actions, physs, observations, rewards, faults, finite)
