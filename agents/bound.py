"""The least speed RMSE any controller could reach with the env's actions: an envelope bound.

The benchmark asks a learned controller for 0.75 × the best classical controller's speed RMSE on
every test scenario. On a scenario whose reference the drive cannot follow, no controller can
meet that, and the benchmark should say so rather than report a miss of the agent. This module
computes, per scenario and episode, the RMSE of the best speed trajectory the drive's torque
envelope allows:

1. **The torque envelope** (:func:`torque_envelope`). For every motor speed ω_m and angle shift
   δ, the largest and least steady-state mean torque (N·m) over every action the env offers:
   θ_on over its range with θ_off = 25°, i_ref up to the current limit, in the motoring window
   [θ_on, θ_off) and in the mirrored braking window [period − θ_off, period − θ_on). The shift
   delays the excitation (the converter sees θ − δ), so a window [a, b) acts at [a + δ, b + δ):
   at a large shift the braking window motors, and a controller that knew the shift could use
   it. No current (i_ref = 0, coasting) is an action too. Computed by
   :func:`ev_srm_env.steady_state.sweep`, three periods settled and one measured. The windows
   are those of an env with θ_off = 25° (the default, and every controller's but the
   fixed-angle one's, whose env has θ_off = 16°).
2. **The best trajectory** (:func:`tracking_bound`). The rigid drivetrain of eqs 1–6 and 9–11
   (the shaft's twist neglected) driven by any torque within the envelope, period by period:

       J_eq·(GR/r)·dV/dt = T − (b_m + K)·(GR/r)·V − (r/GR)·(F_smooth(V) + F_dry),
       T ∈ [T_lo(ω_m, δ), T_hi(ω_m, δ)],   ω_m = (GR/r)·V,

   F_smooth and F_dry the road load of :func:`ev_srm_env.kernels.vehicle.road_load` (eqs 2–6,
   the episode's own mass, head-wind, grade and extra load), the dry friction holding a stopped
   vehicle as :func:`ev_srm_env.kernels.vehicle.advance_velocity` does. Dynamic programming on a
   grid of speeds (0.5 mm/s by default; the cost to go linear in between, its minimum over each
   period's reachable speeds exact) finds the trajectory that minimises the sum of squared
   errors to the reference at the end of every control period, as the benchmark's RMSE counts
   them, knowing the whole episode in advance.

It is a bound in that the controller it describes knows the future, the angle shift and the
disturbances exactly, switches between any two actions from one period to the next at no cost,
and may spend any copper. It is an estimate in that a control period delivers the envelope's
steady-state mean torque: at low speed a period covers part of a stroke, and what it delivers
depends on where in the stroke it starts (the ripple of *Where the classical error comes from*
in docs/benchmark.md), and under a hard acceleration at speed the phase currents lag the
speed and deliver more than the steady state (at 770 rpm, θ_on = −10° and 6 A: 1.12 against
0.97 N·m, 15 %). ``python scripts/headroom.py --bound`` therefore also gives the bound with the
envelope widened (:func:`widen`). On the regulation cycles, which the drive can follow, the
bound is near zero and says nothing of the ripple, which limits the controllers there.

``python scripts/headroom.py --bound`` computes it for the validation and test splits.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING, Any, NamedTuple, cast

import gymnasium as gym
import numpy as np
from numba import njit

from ev_srm_env.kernels import layout as L
from ev_srm_env.kernels.vehicle import road_load
from ev_srm_env.params import PlantParams, paper_1hp_8_6
from ev_srm_env.plant import Plant
from ev_srm_env.steady_state import PROPOSED_THETA_OFF_DEG, sweep

if TYPE_CHECKING:
    from ev_srm_env.env import EVSRMEnv

ENVELOPE_RPM = (20.0, 40.0, 70.0, 100.0, 150.0, 200.0, 300.0, 400.0, 500.0, 600.0, 700.0, 850.0)
"""Motor speeds (rpm) of the envelope; below 20 rpm its 20 rpm values hold (the static torque),
above 850 rpm its 850 rpm values (past any reference of the benchmark: 0.6 m/s is 600 rpm)."""
ENVELOPE_OFFSET_DEG = tuple(2.5 * k for k in range(15))
"""Angle shifts (deg) of the envelope: 0 … 35°, the ``offset`` randomisation's range (5–35°) and
``paper_braking``'s 20° and 30°; linear in between."""


class Envelope(NamedTuple):
    """The largest and least steady-state mean torque over the env's actions."""

    speed_rpm: np.ndarray
    """Motor speeds (rpm), axis 1."""
    offset_deg: np.ndarray
    """Angle shifts (deg), axis 0."""
    t_hi: np.ndarray
    """Largest mean torque (N·m), shape (offsets, speeds)."""
    t_lo: np.ndarray
    """Least mean torque (N·m, braking is negative), shape (offsets, speeds)."""


def torque_envelope(params: PlantParams | None = None, speed_rpm=ENVELOPE_RPM,
                    offset_deg=ENVELOPE_OFFSET_DEG, theta_on_range_deg=(-15.0, 10.0),
                    theta_off_deg: float = PROPOSED_THETA_OFF_DEG,
                    theta_on_step_deg: float = 2.5, currents=(1.0, 2.0, 3.0, 4.0, 5.0, 6.0),
                    braking: bool = True, periods_settle: int = 3) -> Envelope:
    """The torque envelope (module docstring, step 1) of the plant with ``params``
    (``EVSRM-v1``'s, the benchmark's ``paper_1hp_8_6``, if ``None``): speeds in rpm (> 0),
    shifts in deg (≥ 0, below a period), the env's θ_on range (deg) on a ``theta_on_step_deg``
    grid, ``theta_off_deg``, currents (A, within the converter limit) and whether the braking
    window is offered (the env's ``braking``). ``periods_settle``: the periods run before the
    one measured (at 770 rpm, θ_on = −10° and 6 A the mean torque is 0.83, 0.95 and 0.97 N·m
    after 1, 3 and 8: the current of one stroke outlasts the next turn-on at speed). Each torque
    range includes 0 (no current)."""
    plant = Plant(paper_1hp_8_6() if params is None else params)
    period = math.degrees(plant.params.motor.period)
    speeds = np.asarray(speed_rpm, dtype=float)
    offsets = np.asarray(offset_deg, dtype=float)
    lo, hi = (float(x) for x in theta_on_range_deg)
    if not (np.all(np.isfinite(offsets)) and offsets.ndim == 1 and offsets.size
            and np.all((offsets >= 0) & (offsets < period)) and np.all(np.diff(offsets) > 0)):
        raise ValueError(f"offset_deg must be a 1-D array of increasing shifts in [0, "
                         f"{period:g}) deg, got {offset_deg!r}")
    if not (speeds.ndim == 1 and speeds.size >= 2 and np.all(np.isfinite(speeds))
            and np.all(speeds > 0) and np.all(np.diff(speeds) > 0)):
        raise ValueError(f"speed_rpm must be a 1-D array of at least 2 increasing speeds > 0 "
                         f"rpm, got {speed_rpm!r}")
    if not (math.isfinite(theta_on_step_deg) and theta_on_step_deg > 0 and lo <= hi):
        raise ValueError(f"theta_on_step_deg must be > 0 and theta_on_range_deg (lo, hi) with "
                         f"lo ≤ hi, got {theta_on_step_deg!r}, {theta_on_range_deg!r}")
    ons = np.arange(lo, hi + 1e-9, theta_on_step_deg)
    t_hi = np.full((offsets.size, speeds.size), -np.inf)
    t_lo = np.full((offsets.size, speeds.size), np.inf)

    def fold(torque: np.ndarray, row: int) -> None:  # torque (speed, θ_on, i_ref)
        t_hi[row] = np.maximum(t_hi[row], torque.max(axis=(1, 2)))
        t_lo[row] = np.minimum(t_lo[row], torque.min(axis=(1, 2)))

    for row, d in enumerate(offsets):
        # a shift δ moves the window [a, b) to [a + δ, b + δ) (the kernel wraps it)
        fold(sweep(plant, speeds, ons + d, currents, theta_off_deg + d, periods_settle).torque,
             row)
        if braking:
            for on in ons:  # [period − θ_off, period − θ_on): θ_off varies with θ_on
                a, b = period - theta_off_deg + d, period - on + d
                if a >= period:
                    a, b = a - period, b - period
                fold(sweep(plant, speeds, [a], currents, b, periods_settle).torque, row)
    # no current (i_ref = 0) is an action too: the drive can always coast
    return Envelope(speeds, offsets, np.maximum(t_hi, 0.0), np.minimum(t_lo, 0.0))


@njit(cache=True)
def _interp2(table, offsets, speeds, d, w):
    """Bilinear interpolation of ``table`` (offsets × speeds) at shift d and speed w, clamped to
    the axes."""
    i = np.searchsorted(offsets, d) - 1
    i = min(max(i, 0), offsets.size - 2) if offsets.size > 1 else 0
    j = np.searchsorted(speeds, w) - 1
    j = min(max(j, 0), speeds.size - 2)
    fd = 0.0
    if offsets.size > 1:
        fd = min(max((d - offsets[i]) / (offsets[i + 1] - offsets[i]), 0.0), 1.0)
    fw = min(max((w - speeds[j]) / (speeds[j + 1] - speeds[j]), 0.0), 1.0)
    i1 = i + 1 if offsets.size > 1 else i
    return ((1 - fd) * ((1 - fw) * table[i, j] + fw * table[i, j + 1])
            + fd * ((1 - fw) * table[i1, j] + fw * table[i1, j + 1]))


@njit(cache=True)
def _reach(v, t_lo, t_hi, c, f_load, grade, dt):
    """The speeds (m/s) reachable one control period ``dt`` (s) after ``v`` (m/s) with a torque
    in [t_lo, t_hi] (N·m) on the rigid drivetrain; ``c`` the constants of :func:`_constants`."""
    inertia, viscous, lever, m_g, axle, c_0, c_1, aero, v_wind = (
        c[0], c[1], c[2], c[3], c[4], c[5], c[6], c[7], c[8])
    f_smooth, f_coulomb = road_load(v, m_g * math.sin(grade), f_load, m_g, axle, c_0, c_1,
                                    aero, v_wind)
    out = np.empty(2)
    for n in range(2):
        t = t_lo if n == 0 else t_hi
        t_net = t - viscous * v - lever * f_smooth  # N·m at the motor, the dry part apart
        t_dry = lever * f_coulomb
        if v > 0.0:
            t_net -= t_dry
        elif v < 0.0:
            t_net += t_dry
        elif t_net > t_dry:
            t_net -= t_dry
        elif t_net < -t_dry:
            t_net += t_dry
        else:
            t_net = 0.0
        v_new = v + t_net / inertia * dt
        if v * v_new < 0.0:
            v_new = 0.0
        out[n] = v_new
    return out[0], out[1]


@njit(cache=True)
def _value_at(grid, values, v):
    """``values`` on the uniform ``grid`` at v (m/s), linear in between, clamped to the grid."""
    x = (v - grid[0]) / (grid[1] - grid[0])
    if x <= 0.0:
        return values[0]
    if x >= grid.size - 1:
        return values[grid.size - 1]
    k = int(x)
    return (1 - x + k) * values[k] + (x - k) * values[k + 1]


@njit(cache=True)
def _envelope_reach(grid_v, k, f_load, offset_deg, grade, c, speed_ratio, env_offsets, env_rpm,
                    t_hi, t_lo, dt):
    """The speeds reachable at the end of period ``k`` from ``grid_v`` (m/s)."""
    rpm = abs(grid_v) * speed_ratio * 30.0 / math.pi
    hi_t = _interp2(t_hi, env_offsets, env_rpm, offset_deg[k], rpm)
    lo_t = _interp2(t_lo, env_offsets, env_rpm, offset_deg[k], rpm)
    return _reach(grid_v, lo_t, hi_t, c, f_load[k], grade[k], dt)


@njit(cache=True)
def _best_end(grid, cost, v_ref, a, b):
    """The least (v_ref − x)² + cost(x) over end speeds x in [a, b] (m/s), ``cost`` piecewise
    linear on the uniform ``grid`` (constant beyond it), and the x that gives it. Exact: on each
    grid interval the sum is a convex quadratic, least at v_ref − slope/2 clamped to the part of
    the interval within [a, b]."""
    h = grid[1] - grid[0]
    n = grid.size
    best, at = np.inf, a
    q0 = min(max(int(math.floor((a - grid[0]) / h)), -1), n - 1)
    q1 = min(max(int(math.floor((b - grid[0]) / h)), -1), n - 1)
    for q in range(q0, q1 + 1):
        # interval q: [grid[q], grid[q + 1]], with the two unbounded ends held constant
        lo = a if q < 0 else max(a, grid[q])
        hi = b if q >= n - 1 else min(b, grid[q + 1])
        if lo > hi:
            continue
        if q < 0:
            c0, slope, x0 = cost[0], 0.0, grid[0]
        elif q >= n - 1:
            c0, slope, x0 = cost[n - 1], 0.0, grid[n - 1]
        else:
            c0, slope, x0 = cost[q], (cost[q + 1] - cost[q]) / h, grid[q]
        x = min(max(v_ref - 0.5 * slope, lo), hi)
        val = c0 + slope * (x - x0) + (v_ref - x) ** 2
        if val < best:
            best, at = val, x
    return best, at


@njit(cache=True)
def _dynamic_programme(grid, v_ref, f_load, offset_deg, grade, c, speed_ratio, env_offsets,
                       env_rpm, t_hi, t_lo, dt, v_start, costs):
    """Backward pass: the least sum of squared errors over the episode from ``v_start`` (m/s).
    ``costs`` (periods + 1, grid) receives every period's cost to go for :func:`_forward`, or
    is (0, grid) to keep none."""
    n = grid.size
    cost = np.zeros(n)  # after the last period
    keep = costs.shape[0] > 0
    if keep:
        costs[v_ref.size] = cost
    for k in range(v_ref.size - 1, -1, -1):
        new = np.empty(n)
        for i in range(n):
            a, b = _envelope_reach(grid[i], k, f_load, offset_deg, grade, c, speed_ratio,
                                   env_offsets, env_rpm, t_hi, t_lo, dt)
            new[i] = _best_end(grid, cost, v_ref[k], a, b)[0]
        cost = new
        if keep:
            costs[k] = cost
    return _value_at(grid, cost, v_start)


@njit(cache=True)
def _forward(grid, v_ref, f_load, offset_deg, grade, c, speed_ratio, env_offsets, env_rpm,
             t_hi, t_lo, dt, v_start, costs, path):
    """The best trajectory from ``v_start`` along the costs to go of :func:`_dynamic_programme`,
    into ``path`` (m/s at the end of each period)."""
    v = v_start
    for k in range(v_ref.size):
        a, b = _envelope_reach(v, k, f_load, offset_deg, grade, c, speed_ratio, env_offsets,
                               env_rpm, t_hi, t_lo, dt)
        v = _best_end(grid, costs[k + 1], v_ref[k], a, b)[1]
        path[k] = v


def _constants(params: PlantParams) -> np.ndarray:
    """The rigid drivetrain's constants for :func:`_reach`: J_eq·GR/r (N·m per m/s²), (b_m +
    K)·GR/r (N·m per m/s), r/GR (m), m·g (N), b_a/r² (N·s/m), C_0, C_1, ½ρC_DA_f (kg/m), V_0
    (m/s)."""
    veh, drv, mot = params.vehicle, params.drivetrain, params.motor
    gr_r = drv.gear_ratio / veh.r_wheel
    return np.array([(mot.j_m + params.load_inertia) * gr_r, (mot.b_m + drv.k_coupling) * gr_r,
                     1.0 / gr_r, veh.mass * veh.g, veh.b_a / veh.r_wheel ** 2, veh.c_0, veh.c_1,
                     0.5 * veh.rho_air * veh.c_d * veh.a_f, veh.v_wind])


def reach(params: PlantParams, envelope: Envelope, v: float, dt: float, offset_deg: float = 0.0,
          f_load: float = 0.0, grade: float = 0.0) -> tuple[float, float]:
    """The least and largest speed (m/s) the rigid drivetrain of ``params`` reaches ``dt`` (s)
    after ``v`` (m/s) with a torque within ``envelope`` at angle shift ``offset_deg`` (deg),
    extra load ``f_load`` (N) and grade ``grade`` (rad): one period of :func:`tracking_bound`."""
    speed_ratio = params.drivetrain.gear_ratio / params.vehicle.r_wheel
    one = np.ones(1)
    return _envelope_reach(float(v), 0, one * f_load, one * offset_deg, one * grade,
                           _constants(params), speed_ratio,
                           np.ascontiguousarray(envelope.offset_deg, dtype=float),
                           np.ascontiguousarray(envelope.speed_rpm, dtype=float),
                           np.ascontiguousarray(envelope.t_hi, dtype=float),
                           np.ascontiguousarray(envelope.t_lo, dtype=float), float(dt))


PATH_LIMIT = 50_000_000
"""The most grid values (periods × speeds) :func:`tracking_bound` keeps for the trajectory
(8 bytes each)."""


def widen(envelope: Envelope, margin: float) -> Envelope:
    """``envelope`` with its interval widened by the share ``margin`` (≥ 0) of each end's
    magnitude: T_hi + margin·|T_hi| and T_lo − margin·|T_lo|. For a bound that allows the
    envelope's error (module docstring)."""
    if not (math.isfinite(margin) and margin >= 0.0):
        raise ValueError(f"margin must be a share ≥ 0, got {margin!r}")
    return envelope._replace(t_hi=envelope.t_hi + margin * np.abs(envelope.t_hi),
                             t_lo=envelope.t_lo - margin * np.abs(envelope.t_lo))


def tracking_bound(env: gym.Env, envelope: Envelope, seed: int | None = None,
                   resolution: float = 5e-4, path: bool = False) -> dict[str, Any]:
    """The envelope bound (module docstring, step 2) on the episode ``env`` (an
    :class:`~ev_srm_env.env.EVSRMEnv`, or a wrapper of one) runs after ``reset(seed=seed)``: its
    reference, disturbances and (randomised) vehicle, from standstill. ``resolution`` is the
    speed grid's spacing (m/s, in (0, 0.01]). Returns ``rmse`` (m/s), ``v_ref`` (m/s at the end
    of each control period, as the env's ``info["v_ref"]``) and ``time`` (s); with ``path``
    also ``v``, the best trajectory (m/s at the same times; at most :data:`PATH_LIMIT` periods
    × grid speeds, else ``ValueError``)."""
    if not (math.isfinite(resolution) and 0.0 < resolution <= 0.01):
        raise ValueError(f"resolution must be in (0, 0.01] m/s, got {resolution!r}")
    base = cast("EVSRMEnv", env.unwrapped)
    env.reset(seed=seed)
    steps = base.max_steps
    sched = base._schedule[:steps]  # the disturbances in force during each period
    times = base.control_dt * np.arange(1, steps + 1)
    v_ref = np.asarray(base.scenario.speed(times), dtype=float)
    top = max(float(v_ref.max()), 0.1) * 1.3
    grid = np.arange(-0.1, top + resolution, resolution)
    grid -= grid[np.argmin(np.abs(grid))]  # 0 on the grid: a stopped vehicle stays stopped
    if path and steps * grid.size > PATH_LIMIT:
        raise ValueError(f"path=True keeps {steps} × {grid.size} values, over PATH_LIMIT = "
                         f"{PATH_LIMIT}: a coarser resolution or path=False")
    shifts = np.degrees(sched[:, L.S_OFFSET])
    lo, hi = float(envelope.offset_deg[0]), float(envelope.offset_deg[-1])
    if shifts.min() < lo - 1e-9 or shifts.max() > hi + 1e-9:
        raise ValueError(f"the episode's angle shifts span {shifts.min():g}…{shifts.max():g}°, "
                         f"outside the envelope's offset_deg {lo:g}…{hi:g}°")
    costs = np.zeros((steps + 1 if path else 0, grid.size))
    args = (grid, v_ref, np.ascontiguousarray(sched[:, L.S_F_LOAD], dtype=float),
            np.ascontiguousarray(np.degrees(sched[:, L.S_OFFSET]), dtype=float),
            np.ascontiguousarray(sched[:, L.S_GRADE], dtype=float), _constants(base.plant.params),
            base.omega_scale / base.v_scale,
            np.ascontiguousarray(envelope.offset_deg, dtype=float),
            np.ascontiguousarray(envelope.speed_rpm, dtype=float),
            np.ascontiguousarray(envelope.t_hi, dtype=float),
            np.ascontiguousarray(envelope.t_lo, dtype=float), base.control_dt, float(base.plant.v))
    total = _dynamic_programme(*args, costs)
    out = {"rmse": math.sqrt(max(total, 0.0) / steps), "v_ref": v_ref, "time": times}
    if path:
        out["v"] = np.zeros(steps)
        _forward(*args, costs, out["v"])
    return out
