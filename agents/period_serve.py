"""Would choosing the angles per control period save copper? A model-based serve's answer.

The torque interface serves a torque command T* from the look-up table: the (θ_on, i_ref) that
delivers T* as a *stroke-mean* torque at the motor speed on the least RMS current, θ_off = 25°
(:func:`ev_srm_env.steady_state.select_turn_on`). A 5 ms control period at the cycles' low
speeds covers only part of a stroke, so a choice made per period, from where the rotor is,
might deliver the same torque on less current. The benchmark's goal asks the agent for no more
copper than the best classical controller, and the shipped agent misses it by 0.3–3 % on the
cycles (docs/benchmark.md), so the question is whether such a choice is worth that much.

:class:`PeriodServe` answers it with the plant itself as the model. It wraps an env in the
torque interface; after each step it takes the plant state at the step's start and the serve
the table chose (the window, motoring [θ_on, θ_off) or the mirrored braking one, and i_ref), and
re-runs the period (eqs 9–16, the same sub-steps) for each θ_on of a grid over the env's range,
θ_off kept, with i_ref found by bisection so that the period's mean torque is the table serve's
(the ripple compensation's and the speed loop's torque, as delivered, unchanged). A candidate's
*tail* is the next period run with no current (the phases demagnetising): its mean torque must
be within ``tail_tolerance`` N·m of the table serve's tail, since a serve that left more flux
at the period's end would push torque into the next period. Among the candidates the one of
least copper loss over the period and its tail is applied (the table's own choice when none
spends less), the plant is left at its end, and the observation, reward, info and history are
rebuilt from it as the env would have written them.

It re-serves whatever the env applied: the torque interface's serve, or the (θ_on, i_ref) of
an ``on_current`` action (a baseline's table look-up), keeping the period torque they deliver.
It is not a controller the env offers: it knows every phase's flux and the angle shift, and
runs the plant about 400 times per period (about 30 ms of CPU a step against the env's
0.6 ms). It says whether the angles hold copper back, and at what cost in speed error.
``python scripts/headroom.py --serve`` measures it on the validation cycles
(``results/serve.md``).
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING, Any, NamedTuple, cast

import gymnasium as gym
import numpy as np

from ev_srm_env import _validate as V
from ev_srm_env.env import FAULTS
from ev_srm_env.kernels import layout as L
from ev_srm_env.kernels.control import observe, period_fault, tracking_reward

if TYPE_CHECKING:
    from ev_srm_env.env import EVSRMEnv

BISECTIONS = 16
"""Bisection steps on i_ref (A): the current limit / 2¹⁶, 0.1 mA at 6 A."""
TORQUE_TOLERANCE = (1e-3, 1e-4)
"""A candidate must deliver the table serve's period torque T within 1e-3·|T| + 1e-4 N·m: the
period torque can jump with i_ref (a current the period reaches or not), and a bisection that
ends across a jump would serve more torque than asked."""
PASSIVE_WRAPPERS = ("OrderEnforcing", "PassiveEnvChecker")
"""The wrappers PeriodServe may sit on (``gymnasium.make``'s): it rebuilds the step from the
base env, which a wrapper that transforms observations, rewards or episodes would not see."""


class Serve(NamedTuple):
    """One period's serve: the window start and stop (rad, relative to each phase's unaligned
    position, as the converter applies them: the braking window already mirrored) and i_ref
    (A, ≥ 0), with what it delivers from the period's start state."""

    theta_on: float
    theta_off: float
    i_ref: float
    t_e_mean: float
    """The period's mean electromagnetic torque (N·m)."""
    tail: float
    """The next period's mean torque with no current (N·m): the flux the serve leaves."""
    e_cu: float
    """Copper loss over the period and its tail (J)."""
    v: float
    """The vehicle speed at the period's end (m/s), before the tail."""


class PeriodServe(gym.Wrapper):
    """An EVSRM env whose every period is re-served at the angles of least copper that deliver
    the table serve's torque (module docstring). Wrap the env ``gymnasium.make`` gives.

    ``theta_on_deg`` (deg): the grid of turn-on angles tried (default: the env's θ_on range in
    steps of 1°); ``tail_tolerance`` (N·m, ≥ 0): how far a candidate's tail torque may be from
    the table serve's. ``info["serve"]`` holds the step's table serve and the applied one
    (:class:`Serve`), None when the table served no current. :attr:`episodes` logs, per episode
    since the wrapper was made, the steps, the steps whose serve changed (``reserved``) and the
    copper (J, each serve over its period and tail) they saved, by window (``saved``)."""

    def __init__(self, env: gym.Env, tail_tolerance: float = 0.01,
                 theta_on_deg=None) -> None:
        super().__init__(env)
        base = cast("EVSRMEnv", env.unwrapped)
        if not hasattr(base, "theta_on_range"):
            raise ValueError(f"PeriodServe wraps an EVSRM env, got {type(base).__name__}")
        inner = env
        while inner is not base:
            if type(inner).__name__ not in PASSIVE_WRAPPERS:
                raise ValueError(f"PeriodServe rebuilds each step from the base env, which the "
                                 f"wrapper {type(inner).__name__} would not see: wrap the env "
                                 f"gymnasium.make gives (wrappers {', '.join(PASSIVE_WRAPPERS)}),"
                                 f" and put other wrappers around PeriodServe")
            inner = cast(gym.Wrapper, inner).env
        if base.render_mode is not None:
            raise ValueError("PeriodServe cannot render: the frames would be the table "
                             "serve's; make the env with render_mode=None")
        self.tail_tolerance = V.number("tail_tolerance", tail_tolerance, lo=0.0, unit="N·m")
        lo, hi = base.theta_on_range
        grid = (np.arange(lo, hi + 1e-9, 1.0) if theta_on_deg is None
                else V.numbers_array("theta_on_deg", theta_on_deg, ndim=1))
        if grid.size == 0 or grid.min() < lo or grid.max() > hi:
            raise ValueError(f"theta_on_deg must be a non-empty list of angles within the env's "
                             f"θ_on range [{lo:g}, {hi:g}] deg, got {theta_on_deg!r}")
        self.theta_on_deg = grid
        self.episodes: list[dict[str, Any]] = []
        """Per episode: ``steps``, ``reserved`` and ``saved`` (J, ``motoring`` and
        ``braking``)."""

    def reset(self, **kwargs):
        self._new_episode()
        return self.env.reset(**kwargs)

    def _new_episode(self) -> None:
        self.episodes.append({"steps": 0, "reserved": 0,
                              "saved": {"motoring": 0.0, "braking": 0.0}})

    def _run(self, x0, row, start, stop, i_ref, faults, tail: bool):
        """The period from state ``x0`` under ``row``'s disturbances: its mean torque (N·m),
        copper (J, with the tail's if ``tail``), the tail's mean torque (N·m, with ``tail``;
        else 0) and the vehicle speed at the period's end (m/s)."""
        base = cast("EVSRMEnv", self.env.unwrapped)
        plant = base.plant
        plant.state[:] = x0
        kw = {"f_load": float(row[L.S_F_LOAD]), "grade": float(row[L.S_GRADE]),
              "offset": float(row[L.S_OFFSET]), "faults": faults}
        res, _ = plant.step(start, stop, i_ref, base.n_sub, **kw)
        v = float(plant.state[L.X_V])
        if not tail:
            return res.t_e_mean, res.e_cu, 0.0, v
        after, _ = plant.step(start, stop, 0.0, base.n_sub, **kw)
        return res.t_e_mean, res.e_cu + after.e_cu, after.t_e_mean, v

    def choose(self, x0, row, table: Serve, faults: int, braking: bool,
               theta_off_deg: float) -> Serve:
        """The serve of least copper (period and tail) among the grid's angles, at the table's
        θ_off (deg), that delivers ``table``'s period torque (:data:`TORQUE_TOLERANCE`) with a
        tail within the tolerance and the same fault (or none) at the period's end; ``table``
        itself if none spends less."""
        base = cast("EVSRMEnv", self.env.unwrapped)
        period, i_max = base.plant.params.motor.period, base.i_max
        v_fault = float(base._ep[L.E_V_FAULT])
        best, target = table, table.t_e_mean
        fault = period_fault(table.v, v_fault)
        rel, eps = TORQUE_TOLERANCE
        off = math.radians(theta_off_deg)
        for on_deg in self.theta_on_deg:
            on = math.radians(on_deg)
            start, stop = (period - off, period - on) if braking else (on, off)
            reach = self._run(x0, row, start, stop, i_max, faults, False)[0]
            if (reach > target) if braking else (reach < target):
                continue  # the angle cannot deliver the torque at the current limit
            lo, hi = 0.0, i_max
            for _ in range(BISECTIONS):
                mid = 0.5 * (lo + hi)
                if (self._run(x0, row, start, stop, mid, faults, False)[0] < target) != braking:
                    lo = mid
                else:
                    hi = mid
            for i_ref in (lo, hi):
                t, e_cu, tail, v = self._run(x0, row, start, stop, i_ref, faults, True)
                if (abs(t - target) <= rel * abs(target) + eps
                        and abs(tail - table.tail) <= self.tail_tolerance and e_cu < best.e_cu
                        and period_fault(v, v_fault) == fault):
                    best = Serve(start, stop, i_ref, t, tail, e_cu, v)
        return best

    def step(self, action):
        base = cast("EVSRMEnv", self.env.unwrapped)
        plant = base.plant
        if base._steps < 0 or base._ended:
            return self.env.step(action)  # the env's own error
        x0, row = plant.state.copy(), base._schedule[base._steps].copy()
        err_int, distance = float(base._ep[L.E_ERR_INT]), float(base._ep[L.E_DISTANCE])
        obs, reward, terminated, truncated, info = self.env.step(action)
        if not self.episodes:  # the inner env was reset directly
            self._new_episode()
        self.episodes[-1]["steps"] += 1
        applied = plant.cmd.copy()
        if applied[L.C_I_REF] <= 0.0:
            return obs, reward, terminated, truncated, dict(info, serve=None)
        x1 = plant.state.copy()
        faults = int(applied[L.C_FAULTS])
        braking = bool(base._phys[L.A_I_REF] < 0.0)
        start, stop, i_ref = (float(applied[j]) for j in (L.C_THETA_ON, L.C_THETA_OFF,
                                                          L.C_I_REF))
        t, e_cu, tail, v = self._run(x0, row, start, stop, i_ref, faults, True)
        table = Serve(start, stop, i_ref, t, tail, e_cu, v)
        chosen = self.choose(x0, row, table, faults, braking, float(base._phys[L.A_THETA_OFF]))
        if chosen is table:  # the env's own step stands
            plant.state[:] = x1
            plant.cmd[:] = applied
            return obs, reward, terminated, truncated, dict(info, serve={"table": table,
                                                                         "applied": table})
        return self._apply(x0, row, err_int, distance, chosen, table, braking, faults, reward,
                           info)

    def _apply(self, x0, row, err_int, distance, chosen: Serve, table: Serve, braking: bool,
               faults: int, reward: float, info: dict[str, Any]):
        """Run ``chosen`` from ``x0`` and rebuild the step's outputs as the env writes them:
        the reward's action terms are kept (the env's reward less its tracking terms)."""
        base = cast("EVSRMEnv", self.env.unwrapped)
        plant, k, y = base.plant, base._k, base._y
        action_terms = reward - tracking_reward(k, info["v_ref"], info["v"], y)
        self._run(x0, row, chosen.theta_on, chosen.theta_off, chosen.i_ref, faults, False)
        y[:] = plant.out
        v, v_ref = float(plant.state[L.X_V]), info["v_ref"]
        base._ep[L.E_DISTANCE] = distance + y[L.Y_DIST]
        base._ep[L.E_ERR_INT] = k[L.K_INT_DECAY] * err_int + k[L.K_CONTROL_DT] * (v_ref - v)
        if chosen != table:  # the env reports the motoring window and a negative i_ref
            log = self.episodes[-1]
            log["reserved"] += 1
            log["saved"]["braking" if braking else "motoring"] += table.e_cu - chosen.e_cu
            period_deg = math.degrees(plant.params.motor.period)
            on_deg, off_deg = math.degrees(chosen.theta_on), math.degrees(chosen.theta_off)
            if braking:
                on_deg, off_deg = period_deg - off_deg, period_deg - on_deg
            base._phys[L.A_THETA_ON], base._phys[L.A_THETA_OFF] = on_deg, off_deg
            base._phys[L.A_I_REF] = -chosen.i_ref if braking else chosen.i_ref
        observe(plant.state, y, base._schedule, base._ep, base._prev, k, base._obs)
        fault = FAULTS[period_fault(v, float(base._ep[L.E_V_FAULT]))]
        new_info = base._info(fault, row)
        new_info["serve"] = {"table": table, "applied": chosen}
        base._history[-1] = base._history_row(new_info)
        reward = action_terms + tracking_reward(k, v_ref, v, y)
        return base._obs.copy(), float(reward), fault is not None, \
            bool(base._steps >= base.max_steps and fault is None), new_info
