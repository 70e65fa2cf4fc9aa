"""The ripple map: the torque a control period delivers against the torque it was asked for, by
rotor angle, and its compensation (the model; :mod:`agents.ripple` fits it).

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
terms (1, T*) take a mean offset. The compensated command is T* − δ(φ, ω, T*), inside the
fitted ranges of T* and ω only (outside them, and for braking, nothing is added): a
classical controller does it policy-side (``agents.baselines.RippleCompensatedPolicy``), the
env's torque mode in its step with ``torque_ripple=True``
(:func:`ev_srm_env.kernels.control.ripple_deviation`, the same sum).

The shipped map (:data:`MAP_PATH`) was fitted by least squares on the periods of the 2-DOF
controller on the validation cycles (``python scripts/fit_ripple.py``,
:func:`agents.ripple.fit_ripple_map`). A map names the plant it was fitted on
(:func:`ev_srm_env.steady_state.control_fingerprint` and the control period), and
:meth:`RippleMap.check` refuses another.
"""

from __future__ import annotations

import json
import os
from pathlib import Path
from typing import NamedTuple

import numpy as np

from .kernels import layout as L
from .kernels.control import ripple_regressors_many

HARMONICS = L.RIPPLE_HARMONICS
"""Stroke harmonics of the model (H)."""
OMEGA_S = L.RIPPLE_OMEGA_S
"""rad/s: the speed that scales the model's T*·ω term (the motor at 0.6 m/s)."""
T_MIN = L.RIPPLE_T_MIN
"""N·m: commands below this are not fitted or compensated (standstill, coasting)."""
MAP_PATH = Path(__file__).parent / "data" / "ripple_map.json"
"""The shipped map, fitted on ``EVSRM-v1``'s plant, the preset ``paper_1hp_8_6`` (``python
scripts/fit_ripple.py``); another plant needs its own map
(``agents.ripple.fit_ripple_map(params=...)``, passed as ``torque_ripple=``)."""
N_COEF = L.N_RIPPLE_COEF
"""The model's coefficients, 2 + 6·H."""


def features(phase, omega, torque, stroke: float, control_dt: float) -> np.ndarray:
    """The model's regressors (module docstring), shape (n, 2 + 6·H), for stroke phases φ
    (rad, in [0, 2π)), motor speeds ω (rad/s) and torque commands T* (N·m), broadcast to one
    length n, the stroke (rad) and the control period (s): the compiled
    :func:`ev_srm_env.kernels.control.ripple_regressors`, which the env's compensation uses."""
    phase, omega, torque = (np.ascontiguousarray(x, dtype=float).ravel() for x in
                            np.broadcast_arrays(*(np.atleast_1d(np.asarray(v, dtype=float))
                                                  for v in (phase, omega, torque))))
    out = np.empty((phase.size, N_COEF))
    ripple_regressors_many(phase, omega, torque, float(stroke), float(control_dt), out)
    return out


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
        base = env.unwrapped
        return self.check_plant(base.plant, base.control_dt)

    def check_plant(self, plant, control_dt: float) -> RippleMap:
        """``self``, or ValueError if ``plant`` (a :class:`~ev_srm_env.plant.Plant`) or the
        control period ``control_dt`` (s) is not the map's."""
        from .steady_state import fingerprint_matches

        if abs(control_dt - self.control_dt) > 1e-12 or not fingerprint_matches(
                plant, self.fingerprint):
            raise ValueError("the ripple map was fitted on another motor, converter, losses or "
                             "control period than this env's (the shipped one on EVSRM-v1's "
                             "plant, the preset paper_1hp_8_6): fit one for this env's plant "
                             "(agents.ripple.fit_ripple_map(params=...)) and pass it as "
                             "torque_ripple=")
        return self

    def save(self, path: str | Path) -> None:
        """Write the map as JSON."""
        data = {k: (v.tolist() if isinstance(v, np.ndarray) else v)
                for k, v in self._asdict().items()}
        Path(path).parent.mkdir(parents=True, exist_ok=True)
        Path(path).write_text(json.dumps(data, indent=1) + "\n", encoding="utf-8")


def load_ripple_map(path: str | os.PathLike | None = None) -> RippleMap:
    """The map at ``path`` (default :data:`MAP_PATH`), checked for its fields' shapes."""
    path = MAP_PATH if path is None else Path(path)
    try:
        data = json.loads(Path(path).read_text(encoding="utf-8"))
        m = RippleMap(**{**data, "coef": np.asarray(data["coef"], dtype=float),
                         "fingerprint": np.asarray(data["fingerprint"], dtype=float)})
    except (OSError, ValueError, TypeError, KeyError) as err:
        raise ValueError(f"{path}: not a ripple map ({err})") from None
    if m.coef.shape != (N_COEF,) or not np.all(np.isfinite(m.coef)):
        raise ValueError(f"{path}: coef must be {N_COEF} finite numbers")
    return m
