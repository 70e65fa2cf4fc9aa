"""Fitting the ripple map (:mod:`ev_srm_env.ripple`: the model, the map and its compensation,
which the env's torque mode can apply too) on the periods of the 2-DOF controller.

Least squares fits the 2 + 6H coefficients to the periods of the 2-DOF controller on the
validation cycles (motoring commands between :data:`~ev_srm_env.ripple.T_MIN` and the limit of
the tables at the period's speed, in the torque mode, whose ``info`` carries the command):
:func:`fit_ripple_map`. ``python scripts/fit_ripple.py`` fits and writes
:data:`~ev_srm_env.ripple.MAP_PATH` (shipped).
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING, cast

import numpy as np

from ev_srm_env.ripple import (
    HARMONICS,
    MAP_PATH,
    OMEGA_S,
    T_MIN,
    RippleMap,
    features,
    load_ripple_map,
)

if TYPE_CHECKING:
    from ev_srm_env.env import EVSRMEnv

__all__ = ["FIT_SCENARIOS", "HARMONICS", "MAP_PATH", "OMEGA_S", "T_MIN", "RippleMap", "collect",
           "features", "fit_ripple_map", "load_ripple_map"]

FIT_SCENARIOS = ("ece15", "eudc")
"""The validation scenarios the map is fitted on: the smooth cycles, with no angle shift (the
measured angle is the rotor's). With ``paper_cycle``'s steps too (commands up to 4 N·m) the fit
explained 74 % of the held-out seed's deviation instead of 87 %, and the compensated controller
tracked ``paper_cycle`` 2 % worse than the plain one (chosen on validation)."""


def collect(scenarios=FIT_SCENARIOS, seeds=(0, 1, 2), params=None) -> dict[str, np.ndarray]:
    """The periods of the tuned 2-DOF controller (in the torque mode, so ``info`` has the
    command) on ``scenarios`` for ``seeds``: arrays ``phase`` (rad, the stroke phase at the
    period's start), ``omega`` (rad/s, then), ``torque`` (the command, N·m), ``deviation``
    (the period's mean torque less the command, N·m) and ``seed``, motoring commands between
    :data:`T_MIN` and 98 % of the tables' limit at that speed only. ``params``: the plant
    (:class:`~ev_srm_env.params.PlantParams`; ``EVSRM-v1``'s, ``paper_1hp_8_6``, if None)."""
    from ev_srm_env.kernels.layout import X_OMEGA, X_THETA

    from .baselines import TwoDofPolicy
    from .evaluate import make_env

    plant = {} if params is None else {"params": params}
    rows = []
    for scenario in scenarios:
        env = make_env("lut_2dof", scenario, action_mode="torque", **plant)
        base = cast("EVSRMEnv", env.unwrapped)
        stroke = base.plant.params.motor.stroke
        policy = TwoDofPolicy(env)
        try:
            for seed in seeds:
                obs, _ = env.reset(seed=seed)
                policy.reset()
                done = False
                while not done:
                    phase = 2.0 * math.pi * (base.plant.state[X_THETA] % stroke) / stroke
                    omega = float(base.plant.state[X_OMEGA])
                    top = float(policy.torque_limits(np.array([omega]))[1][0])
                    obs, _, terminated, truncated, info = env.step(policy.predict(obs)[0])
                    done = terminated or truncated
                    if T_MIN <= info["t_cmd"] <= 0.98 * top:
                        rows.append((phase, omega, info["t_cmd"],
                                     info["t_e_mean"] - info["t_cmd"], seed))
        finally:
            env.close()
    a = np.array(rows, dtype=float).reshape(-1, 5)
    return {k: a[:, n] for n, k in enumerate(("phase", "omega", "torque", "deviation", "seed"))}


def fit_ripple_map(scenarios=FIT_SCENARIOS, seeds=(0, 1, 2), params=None) -> RippleMap:
    """Fit the model (module docstring) on :func:`collect`'s periods of the plant ``params``
    (``EVSRM-v1``'s if None); ``r2`` is measured with the last seed held out, and the
    coefficients are then fitted on all seeds."""
    from ev_srm_env.steady_state import control_fingerprint

    from .evaluate import make_env

    if len(seeds) < 2:
        raise ValueError(f"fit_ripple_map needs at least two seeds (one is held out), got {seeds}")
    env = make_env("lut_2dof", scenarios[0], **({} if params is None else {"params": params}))
    base = cast("EVSRMEnv", env.unwrapped)
    stroke, control_dt = base.plant.params.motor.stroke, base.control_dt
    fingerprint = control_fingerprint(base.plant)
    env.close()
    d = collect(scenarios, seeds, params)
    x = features(d["phase"], d["omega"], d["torque"], stroke, control_dt)
    held = d["seed"] == seeds[-1]
    coef, *_ = np.linalg.lstsq(x[~held], d["deviation"][~held], rcond=None)
    residual = d["deviation"][held] - x[held] @ coef
    r2 = 1.0 - float(residual.var() / d["deviation"][held].var())
    coef, *_ = np.linalg.lstsq(x, d["deviation"], rcond=None)
    return RippleMap(coef, float(d["torque"].max()), float(d["omega"].max()), float(stroke),
                     float(control_dt), fingerprint, r2)
