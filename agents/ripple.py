"""A map of the torque a control period delivers against the torque it was asked for, by rotor
angle: the classical compensation of the period-mean torque ripple.

The look-up table serves a torque command with the θ_on and i_ref whose *steady-state* mean
torque, over a whole stroke, is the command. A speed loop acting every control period T_s
(5 ms) sees something else: at low speed a period covers only part of a stroke (the stroke is
2π/(N_r·q), 15° for the 8/6 machine; at 10 rad/s a period turns 2.9°), so the torque the period
delivers depends on where in the stroke it starts. On the validation cycles this is most of the
2-DOF controller's error (``python scripts/headroom.py``).

**The model.** The torque of a phase excited in its window repeats every stroke, so the
deviation of the period's mean torque from the command, δ = T̄ − T*, is expanded in stroke
harmonics h = 1…H of the rotor angle, with amplitudes linear in T*, T*² and T*·ω/ω_s
(ω_s = 60 rad/s, the motor speed at the vehicle's 0.6 m/s), averaged over the angle span of
the period: a period starting at stroke phase φ = 2π·θ_s/stroke (θ_s the measured rotor angle)
at motor speed ω covers Δ = 2π·ω·T_s/stroke, and the mean of sin h(φ + x) over x ∈ [0, Δ) is
[cos hφ − cos h(φ + Δ)]/(hΔ) (of cos: [sin h(φ + Δ) − sin hφ]/(hΔ)). The span's averaging
makes the model fade by itself at speed, where a period covers a stroke or more. Two more
terms (1, T*) take a mean offset. Least squares fits the 2 + 6H coefficients to the periods of
the 2-DOF controller on the validation cycles (motoring commands between :data:`T_MIN` and the
limit of the tables at the period's speed, in the torque mode, whose ``info`` carries the
command): :func:`fit_ripple_map`. The compensated command is T* − δ(φ, ω, T*), inside the
fitted ranges of T* and ω only (outside them, and for braking, nothing is added).

``python scripts/fit_ripple.py`` fits and writes :data:`MAP_PATH` (shipped); the map names the
plant it was fitted on (:func:`ev_srm_env.steady_state.control_fingerprint` and the control
period), and :meth:`RippleMap.check` refuses another.
"""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import TYPE_CHECKING, NamedTuple, cast

import numpy as np

if TYPE_CHECKING:
    from ev_srm_env.env import EVSRMEnv

HARMONICS = 4
"""Stroke harmonics of the model (H)."""
OMEGA_S = 60.0
"""rad/s: the speed that scales the model's T*·ω term (the motor at 0.6 m/s)."""
T_MIN = 0.02
"""N·m: commands below this are not fitted or compensated (standstill, coasting)."""
MAP_PATH = Path(__file__).parent / "data" / "ripple_map.json"
"""The shipped map, fitted on the default preset's plant (``python scripts/fit_ripple.py``)."""
FIT_SCENARIOS = ("ece15", "eudc")
"""The validation scenarios the map is fitted on: the smooth cycles, with no angle shift (the
measured angle is the rotor's). With ``paper_cycle``'s steps too (commands up to 4 N·m) the fit
explained 74 % of the held-out seed's deviation instead of 87 %, and the compensated controller
tracked ``paper_cycle`` 2 % worse than the plain one (chosen on validation)."""


def features(phase, omega, torque, stroke: float, control_dt: float) -> np.ndarray:
    """The model's regressors (module docstring), shape (n, 2 + 6·H), for stroke phases φ
    (rad, in [0, 2π)), motor speeds ω (rad/s), torque commands T* (N·m), the stroke (rad) and
    the control period (s)."""
    phase, omega, torque = (np.atleast_1d(np.asarray(x, dtype=float)) for x in
                            (phase, omega, torque))
    span = np.maximum(2.0 * math.pi * np.abs(omega) * control_dt / stroke, 1e-9)
    cols = [np.ones_like(phase), torque]
    for h in range(1, HARMONICS + 1):
        mean_sin = (np.cos(h * phase) - np.cos(h * (phase + span))) / (h * span)
        mean_cos = (np.sin(h * (phase + span)) - np.sin(h * phase)) / (h * span)
        for g in (torque, torque * torque, torque * omega / OMEGA_S):
            cols += [g * mean_sin, g * mean_cos]
    return np.stack(cols, axis=-1)


class RippleMap(NamedTuple):
    """A fitted model of the period-mean torque's deviation from the command."""

    coef: np.ndarray
    """The 2 + 6·H coefficients (N·m per regressor)."""
    torque_max: float
    """N·m: the largest command fitted; above it nothing is compensated."""
    omega_max: float
    """rad/s: the largest motor speed fitted."""
    stroke: float
    """rad: the motor's stroke."""
    control_dt: float
    """s: the control period the map is for."""
    fingerprint: np.ndarray
    """:func:`~ev_srm_env.steady_state.control_fingerprint` of the plant fitted on."""
    r2: float
    """The share of the deviation's variance the model explains on a held-out seed."""

    def deviation(self, phase, omega, torque) -> np.ndarray:
        """δ (N·m) for stroke phases φ (rad), motor speeds ω (rad/s) and commands T* (N·m);
        0 outside the fitted ranges."""
        torque = np.atleast_1d(np.asarray(torque, dtype=float))
        omega = np.atleast_1d(np.asarray(omega, dtype=float))
        inside = (torque >= T_MIN) & (torque <= self.torque_max) & (omega >= 0.0) & (
            omega <= self.omega_max)
        d = features(phase, omega, torque, self.stroke, self.control_dt) @ self.coef
        return np.where(inside, d, 0.0)

    def check(self, env) -> RippleMap:
        """``self``, or ValueError if ``env``'s plant or control period is not the map's."""
        from ev_srm_env.steady_state import fingerprint_matches

        base = env.unwrapped
        if abs(base.control_dt - self.control_dt) > 1e-12 or not fingerprint_matches(
                base.plant, self.fingerprint):
            raise ValueError("the ripple map was fitted on another motor, converter, losses or "
                             "control "
                             "period than this env's: refit it (python scripts/fit_ripple.py)")
        return self

    def save(self, path: str | Path) -> None:
        """Write the map as JSON."""
        data = {k: (v.tolist() if isinstance(v, np.ndarray) else v)
                for k, v in self._asdict().items()}
        Path(path).parent.mkdir(parents=True, exist_ok=True)
        Path(path).write_text(json.dumps(data, indent=1) + "\n", encoding="utf-8")


def load_ripple_map(path: str | Path | None = None) -> RippleMap:
    """The map at ``path`` (default :data:`MAP_PATH`), checked for its fields' shapes."""
    path = MAP_PATH if path is None else Path(path)
    try:
        data = json.loads(Path(path).read_text(encoding="utf-8"))
        m = RippleMap(**{**data, "coef": np.asarray(data["coef"], dtype=float),
                         "fingerprint": np.asarray(data["fingerprint"], dtype=float)})
    except (OSError, ValueError, TypeError, KeyError) as err:
        raise ValueError(f"{path}: not a ripple map ({err})") from None
    if m.coef.shape != (2 + 6 * HARMONICS,) or not np.all(np.isfinite(m.coef)):
        raise ValueError(f"{path}: coef must be {2 + 6 * HARMONICS} finite numbers")
    return m


def collect(scenarios=FIT_SCENARIOS, seeds=(0, 1, 2)) -> dict[str, np.ndarray]:
    """The periods of the tuned 2-DOF controller (in the torque mode, so ``info`` has the
    command) on ``scenarios`` for ``seeds``: arrays ``phase`` (rad, the stroke phase at the
    period's start), ``omega`` (rad/s, then), ``torque`` (the command, N·m), ``deviation``
    (the period's mean torque less the command, N·m) and ``seed``, motoring commands between
    :data:`T_MIN` and 98 % of the tables' limit at that speed only."""
    from ev_srm_env.kernels.layout import X_OMEGA, X_THETA

    from .baselines import TwoDofPolicy
    from .evaluate import make_env

    rows = []
    for scenario in scenarios:
        env = make_env("lut_2dof", scenario, action_mode="torque")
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


def fit_ripple_map(scenarios=FIT_SCENARIOS, seeds=(0, 1, 2)) -> RippleMap:
    """Fit the model (module docstring) on :func:`collect`'s periods; ``r2`` is measured with
    the last seed held out, and the coefficients are then fitted on all seeds."""
    from ev_srm_env.steady_state import control_fingerprint

    from .evaluate import make_env

    if len(seeds) < 2:
        raise ValueError(f"fit_ripple_map needs at least two seeds (one is held out), got {seeds}")
    env = make_env("lut_2dof", scenarios[0])
    base = cast("EVSRMEnv", env.unwrapped)
    stroke, control_dt = base.plant.params.motor.stroke, base.control_dt
    fingerprint = control_fingerprint(base.plant)
    env.close()
    d = collect(scenarios, seeds)
    x = features(d["phase"], d["omega"], d["torque"], stroke, control_dt)
    held = d["seed"] == seeds[-1]
    coef, *_ = np.linalg.lstsq(x[~held], d["deviation"][~held], rcond=None)
    residual = d["deviation"][held] - x[held] @ coef
    r2 = 1.0 - float(residual.var() / d["deviation"][held].var())
    coef, *_ = np.linalg.lstsq(x, d["deviation"], rcond=None)
    return RippleMap(coef, float(d["torque"].max()), float(d["omega"].max()), float(stroke),
                     float(control_dt), fingerprint, r2)
