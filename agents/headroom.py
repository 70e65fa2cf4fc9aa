"""How much better than the classical controllers can a controller do? An oracle's answer.

On the regulation cycles the tuned 2-DOF controller (:class:`~agents.baselines.TwoDofPolicy`)
leaves a speed RMSE of 0.3–1.4 mm/s. Whether a learned controller can cut that by a quarter, as
the benchmark's goal asks, depends on what the rest is: noise no causal controller can remove,
or a disturbance that repeats and could be predicted.

**Iterative learning control** (ILC; Arimoto et al. 1984, Bristow et al. 2006) answers it.
The plant is deterministic for a scenario and seed, so the same episode can be run again. The
controller is the tuned 2-DOF one plus a torque sequence d (N·m, one value per control period)
added to its feed-forward; after each run the sequence is corrected by the speed error e = v_ref
− v that each period left at its end (m/s):

    d[k] ← d[k] + g · J_eq·(GR/r) · (e[k]/T_s),   then a 3-tap moving average (a Q filter),

g the learning gain (g = 1 would remove the error in one period on the rigid inertia J_eq,
kg·m²; GR/r in rad/m; T_s the control period, s). The sequence that converges is a
clairvoyant's: it knows this episode's future exactly. What it reaches is therefore not a bound
for a causal controller, but it says where the error comes from:

* if the sequence cuts the error at no more copper, the error is a repeatable disturbance of the
  drive, not noise;
* if the sequence learned for one initial rotor angle (seed) makes another seed worse, that
  disturbance is locked to the rotor angle, so a controller that observes the angle (the
  ``angle_sin``, ``angle_cos`` of ``obs_version=2``) could predict it and one that does not cannot.

``python scripts/headroom.py`` runs this on the validation cycles (``results/headroom.md``).
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any, cast

import numpy as np

from .baselines import TwoDofPolicy
from .evaluate import episode_metrics, make_env, run_episode

if TYPE_CHECKING:
    from ev_srm_env.env import EVSRMEnv


def speed_inertia(base: EVSRMEnv) -> float:
    """The rigid drivetrain's inertia of ``base`` (an unwrapped env) in the speed loop's units,
    N·m·s per m/s: J_eq·GR/r, J_eq the motor's and the load's inertia (kg·m², nominal
    parameters), GR/r the env's ω_scale/v_scale (rad/m). Divided by the control period it is
    the torque that removes a speed error of 1 m/s in one period, which the oracles' learning
    gain g scales."""
    p = base.base_params
    return (p.motor.j_m + p.load_inertia) * base.omega_scale / base.v_scale


class SequencePolicy(TwoDofPolicy):
    """The tuned 2-DOF controller plus a torque sequence ``sequence`` (N·m, one entry per control
    period from the episode's start; 0 past its end) added to its feed-forward, so the speed
    loop's limits and anti-windup act on the sum. Single env only (one episode at a time)."""

    def __init__(self, env, sequence: np.ndarray):
        super().__init__(env)
        self.sequence = np.asarray(sequence, dtype=float).reshape(-1)
        if not np.all(np.isfinite(self.sequence)):
            raise ValueError("sequence must be finite torques (N·m)")
        self._k = 0

    def reset(self) -> None:
        """Clear the integrator and restart the sequence."""
        super().reset()
        self._k = 0

    def feedforward(self, obs: np.ndarray) -> np.ndarray:
        if obs.shape[0] != 1:
            raise ValueError(f"SequencePolicy drives one env, got {obs.shape[0]} observations")
        extra = self.sequence[self._k] if self._k < self.sequence.size else 0.0
        self._k += 1
        return super().feedforward(obs) + extra


def learn_sequence(scenario: str, seed: int = 0, iterations: int = 15, gain: float = 0.3,
                   env_kwargs: dict | None = None) -> dict[str, Any]:
    """Iterative learning control (module docstring) on ``scenario`` with ``seed``:
    ``iterations`` runs (≥ 1; the first with d = 0, the tuned 2-DOF controller itself) at
    learning gain ``gain`` (in (0, 1]). Returns ``sequence`` (the best run's d, N·m), ``best``
    (its index), ``history`` (each run's :func:`~agents.evaluate.episode_metrics`) and ``faults``
    (each run's fault, ``""`` for none)."""
    if not (isinstance(iterations, int) and iterations >= 1):
        raise ValueError(f"iterations must be an integer ≥ 1, got {iterations!r}")
    if not (np.isfinite(gain) and 0.0 < gain <= 1.0):
        raise ValueError(f"gain must be in (0, 1], got {gain!r}")
    env = make_env("lut_2dof", scenario, **(env_kwargs or {}))
    try:
        base = cast("EVSRMEnv", env.unwrapped)
        step_gain = gain * speed_inertia(base) / base.control_dt  # N·m per m/s of error
        d = np.zeros(base.max_steps)
        history, faults, sequences = [], [], []
        for _ in range(iterations):
            record = run_episode(env, SequencePolicy(env, d), seed=seed)
            history.append(episode_metrics(record))
            faults.append(record["fault"])
            sequences.append(d.copy())
            error = record["v_ref"] - record["v"]
            update = np.convolve(step_gain * error, np.ones(3) / 3.0, mode="same")
            d = d.copy()
            d[:update.size] += update
    finally:
        env.close()
    ok = [n for n, f in enumerate(faults) if not f] or list(range(len(faults)))
    best = min(ok, key=lambda n: history[n]["rmse"])
    return {"sequence": sequences[best], "best": best, "history": history, "faults": faults}


def replay(scenario: str, seed: int, sequence: np.ndarray,
           env_kwargs: dict | None = None) -> dict[str, Any]:
    """The metrics of :class:`SequencePolicy` with ``sequence`` on ``scenario`` and ``seed``
    (e.g. a sequence learned for another seed)."""
    env = make_env("lut_2dof", scenario, **(env_kwargs or {}))
    try:
        return episode_metrics(run_episode(env, SequencePolicy(env, sequence), seed=seed))
    finally:
        env.close()
