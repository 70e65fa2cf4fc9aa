"""``EVSRM-v0``: drive the paper's SRM electric vehicle along a speed reference."""

from __future__ import annotations

import math
import os
from collections.abc import Mapping
from typing import Any, NamedTuple

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from . import _validate as V
from ._validate import MAX_DURATION_S, ArgumentTypeError
from .kernels import layout as L
from .kernels.control import (
    action_gated,
    at_standstill,
    control_step,
    observe,
    serve_torque_action,
    to_physical,
)
from .magnetics import MagneticTables
from .params import DEFAULT_PRESET, PRESETS, PlantParams, get_preset
from .plant import Plant
from .reference import RANDOMIZE, Scenario, check_scenario, get_scenario, random_scenario
from .ripple import RippleMap, load_ripple_map
from .steady_state import (
    BRAKE_THETA_ON_DEG,
    ControlTables,
    check_control_tables,
    load_control_tables,
    lut_servo,
)

DEG = math.pi / 180
STATE_FIELDS = ("v", "v_ref", "error", "preview_1", "preview_2", "preview_3", "omega_m", "t_e",
                "i_rms", "grade", "f_load")  # the order of kernels.control.observe
FAULTS = {L.FAULT_NONE: None, L.FAULT_OVERSPEED: "overspeed",
          L.FAULT_BACKWARDS: "runaway_backwards"}
ACTION_MODES = {"on_current": ("theta_on", "i_ref"),
                "on_off_current": ("theta_on", "theta_off", "i_ref"),
                "torque": ("t_cmd",)}
EXTRA_FIELDS = ("accel_ref", "error_int", "t_ff")  # EVSRM-v1's, after f_load
ANGLE_FIELDS = ("angle_sin", "angle_cos")  # obs_version=2's, after EVSRM-v1's
ERROR_INT_TAU = 2.0
"""Time constant (s) of the leaky speed-error integral of ``EVSRM-v1``'s observation."""
A_SCALE = 1.0
"""Observation scale of the reference acceleration (m/s²)."""
HISTORY_FIELDS = ("time", "v", "v_ref", "theta_on_deg", "theta_off_deg", "i_ref", "t_e_mean",
                  "t_e_ripple", "i_rms", "i_peak", "e_dc", "e_cu", "distance", "f_load",
                  "offset_deg", "grade", "t_cmd")
REWARD_TERMS = ("i_rms", "ripple", "action_change", "error_sq", "action_sq", "error_log")
OBS_LIMIT = 4.0  # every observation field is clipped to [−4, 4] (normalised units)
BRAKE_ON_DEG = BRAKE_THETA_ON_DEG  # θ_on of a braking torque command in the torque mode
SHIFT_ADAPTATION = {"tau": 0.005, "kappa": 0.3, "t_min": 0.2}
"""The torque mode's shift adaptation (``torque_shift_adaptive``): the forgetting time ``tau``
(s) of the torque-gain estimate, the gain ``kappa`` below −1 × which it turns and the least
command ``t_min`` (N·m) it judges; the settings chosen on the validation split for the classical
``lut_2dof_sa`` (``agents.baselines.TUNED``; a test checks they agree)."""


MAX_REWARD_WEIGHT = 1e6
"""Largest reward weight: with speeds bounded (the fault limits, scenarios ≤ 100 m/s) every
reward term is bounded, and weights up to this keep every reward finite."""
MAX_OVERSPEED_FACTOR = 10.0
"""Largest ``overspeed_factor``: the fault must still end a runaway."""


def _check_weights(weights) -> dict[str, float]:
    """Reward weights: known keys, finite, in [0, MAX_REWARD_WEIGHT]; the missing ones 0."""
    if not isinstance(weights, Mapping):
        raise ArgumentTypeError(f"reward_weights must be a dict of {REWARD_TERMS} to weights, "
                                f"got {weights!r}")
    unknown = set(weights) - set(REWARD_TERMS)
    if unknown:
        raise ValueError(f"unknown reward_weights {sorted(unknown, key=str)}; use {REWARD_TERMS}")
    checked = {k: V.number(f"reward_weights[{k!r}]", w, lo=0.0, hi=MAX_REWARD_WEIGHT)
               for k, w in weights.items()}
    return {k: checked.get(k, 0.0) for k in REWARD_TERMS}


class PhysicalAction(NamedTuple):
    """An action in physical units."""

    theta_on_deg: float
    """Turn-on angle (deg), relative to each phase's unaligned position."""
    theta_off_deg: float
    """Turn-off angle (deg)."""
    i_ref: float
    """Current reference (A); negative = regenerative braking (with ``braking=True``)."""


class EVSRMEnv(gym.Env):
    """## Description

    An electric vehicle (50 kg, paper's appendix) driven by a 1 HP 4-phase 8/6 switched
    reluctance motor through a shaft and a single gear. Every control period the agent chooses
    the SRM turn-on angle θ_on and the hysteresis current reference i_ref. The turn-off angle is
    fixed (an argument). The compiled plant then simulates the converter, magnetics, drivetrain
    and vehicle at 2 µs sub-steps (``ev_srm_env.kernels.plant``). The aim is to track the
    scenario's speed reference.

    ## Action Space

    ``Box(-1, 1, (2,), float32)`` mapped linearly onto the physical ranges. Out-of-range values
    are clipped; NaN or inf raises ``ValueError``, a bool or complex action ``TypeError``.
    :meth:`action_to_physical` and :meth:`physical_to_action` convert between the two.

    | index | name  | unit | at −1                        | at +1             |
    |-------|-------|------|------------------------------|-------------------|
    | 0     | θ_on  | deg  | theta_on_range[0]            | theta_on_range[1] |
    | 1     | i_ref | A    | 0 (−limit with braking=True) | converter limit   |

    With ``action_mode="on_off_current"`` the action is ``Box(-1, 1, (3,))``: θ_on, then θ_off
    over ``theta_off_range_deg``, then i_ref.

    With ``action_mode="torque"`` the action is ``Box(-1, 1, (1,))``, a motor torque command T*
    = action·T_max (T_max = :attr:`t_cmd_max`, the look-up table's largest torque, 3.8 N·m in
    the default preset, 4.1 in ``EVSRM-v0``/``v1``'s). The paper's look-up table (§2.4,
    ``control_tables``, by default the shipped tables of the preset) serves it: θ_on and i_ref
    of the least RMS current delivering T* at the present motor speed, θ_off = 25° (the
    tables'). T* is clipped to what the tables reach at that speed. With ``braking=True`` a
    negative T* brakes at θ_on = 1° in the mirrored window (below); without it a negative T*
    coasts. This is the torque interface of the paper's proposed controller, which an agent (or
    a classical speed loop) then commands. :meth:`torque_to_action` converts N·m to the action.
    With ``torque_feedforward=True`` the command is T* = action·T_max + T_ff, T_ff the nominal
    model's feed-forward torque along the reference (``t_ff`` of *Observation Space*, at the
    step's start), and ``torque_kp`` K_p (N·m per m/s, 0 by default) adds K_p·(v_ref − v), and
    ``torque_ki`` K_i (N·m per m, 0 by default) an integral of K_i·(v_ref − v) with anti-windup
    (frozen while the base saturates in the error's direction and during the rollback
    supervision below, clamped to the tables' reach less T_ff;
    :func:`~ev_srm_env.kernels.control.serve_torque_action`): the action then corrects this
    base, a model-based two-degree-of-freedom speed controller, which a zero action leaves to
    drive (a residual action structure; with all off, the action is the whole command). The base
    is clipped to the tables' reach at the present speed, and a correction spans ±2·T_max
    (:attr:`t_cmd_max` doubles), so that it can always reverse the base, or
    ±``torque_correction`` N·m if given (a finer action, of less authority). Like the classical
    controllers, the base commands nothing while the vehicle rolls backwards (v < −1 cm/s)
    against a forward reference and the last period's torque acted backwards (rollback
    supervision, e.g. under a large angle shift). With ``torque_shift_adaptive=True`` (and
    ``braking=True``) the env detects an angle shift as the classical ``lut_2dof_sa`` does: it
    estimates the sign of the torque gain from each period's delivered and commanded torque, and
    while the gain is negative it serves the command through the other window (a forward torque
    in the braking window), the base clipped to that window's reach, with the settings
    :data:`SHIFT_ADAPTATION`. With ``torque_ripple=True`` (or a map file, or a
    :class:`~ev_srm_env.ripple.RippleMap`, checked against the plant and ``control_dt``) the
    torque wanted T* (base + correction) is served as T* − δ(φ, ω, T*), δ the deviation of the
    period's mean torque from the command that the ripple map predicts from the measured rotor
    angle's stroke phase φ and the motor speed ω (:mod:`ev_srm_env.ripple`; not while the window
    is turned): the classical ripple compensation of ``lut_2dof_rc``, so that with
    ``torque_kp``, ``torque_ki`` and the shift adaptation the base is ``lut_2dof_sa``.
    With ``torque_correction_standstill=False`` (it needs ``torque_correction``) a step at
    standstill (:attr:`standstill`: the reference and its three previews are 0 and
    |v| < 1 cm/s) ignores the action: the base alone drives, and the observation's previous
    action is 0 (in the compiled control step, so the batched envs do the same). A correction
    has nothing to track there, and its current would be copper loss only (the distilled
    agent's env, :mod:`agents.imitation`).

    Braking (``braking=True``): a negative i_ref brakes regeneratively. Its magnitude is
    regulated in the window mirrored about the aligned position into the falling-inductance half
    of the period, [period − θ_off, period − θ_on). There the torque is negative: the machine
    turns kinetic energy into electrical energy. That energy pays the copper loss first, and the
    DC link receives net energy only when the braking power exceeds it (at low speed the bus
    still supplies part of the loss).

    Defaults: θ_on from −15° (an advance before the unaligned position) to 10°, i_ref from 0 to
    the converter limit (8 A in the default preset, 6 A in ``EVSRM-v0``/``v1``). θ_off is 25°
    by default (the paper's proposed controller) and must be at least 1° past the largest θ_on,
    so the window never closes.

    ## Observation Space

    ``Box(-4, 4, (11 + n_extra + n_actions,), float32)``: normalised fields, clipped to the
    bounds; ``n_extra`` is 0 for ``EVSRM-v0``, 3 for ``EVSRM-v1`` (``obs_version=1``) and 5
    with ``obs_version=2`` (opt-in under either id: v1's fields and the rotor angle).
    ``v_scale`` is 0.6 m/s (eq 8's top speed); ω_scale = GR·v_scale/r; T_scale is the peak
    static torque, 3.3 N·m.

    | index | name          | meaning                                   | normalised by |
    |-------|---------------|-------------------------------------------|---------------|
    | 0     | v             | vehicle speed (m/s)                       | v_scale       |
    | 1     | v_ref         | reference speed now (m/s)                 | v_scale       |
    | 2     | error         | v_ref − v (m/s)                           | v_scale       |
    | 3–5   | preview_k     | v_ref at t + preview[k] (m/s)             | v_scale       |
    | 6     | omega_m       | motor speed (rad/s)                       | ω_scale       |
    | 7     | t_e           | mean torque of the last period (N·m)      | T_scale       |
    | 8     | i_rms         | RMS phase current, last period (A)        | current limit |
    | 9     | grade         | road grade (rad)                          | 0.1 rad       |
    | 10    | f_load        | extra load force (N)                      | 100 N         |
    | 11    | accel_ref     | v1: reference acceleration over the next  | 1 m/s²        |
    |       |               | control period (m/s²; a step reads ±4)    |               |
    | 12    | error_int     | v1: leaky integral of v_ref − v, τ = 2 s  | v_scale·1 s   |
    | 13    | t_ff          | v1: the nominal model's feed-forward      | T_scale       |
    |       |               | torque along the reference (N·m)          |               |
    | 14–15 | angle_sin,    | obs_version 2: sine, cosine of 2π·θ_s/    | 1             |
    |       | angle_cos     | stroke, θ_s = θ − offset the measured     |               |
    |       |               | rotor angle                               |               |
    | 11+n_extra– | prev action | previous normalised action (1, 2 or 3) | 1            |

    The leaky integral obeys I ← e^(−Δt/τ)·I + Δt·(v_ref − v) after each step (0 at reset):
    integral action for an agent without memory, bounded under a fault. ``t_ff`` is
    :func:`ev_srm_env.kernels.control.feedforward_torque`: eq 6 and the drivetrain inverted
    along the reference, with its slope over the first preview time, the observed grade and
    extra load, and the nominal parameters (``params``; not the randomised mass or wind), the
    feed-forward of :class:`agents.baselines.TwoDofPolicy`.

    ``angle_sin`` and ``angle_cos`` (``obs_version=2``) give the rotor position as the drive's
    position sensor reads it, θ_s = θ − offset (the sensor offset of an angle shift included,
    so a shift moves it), as its phase within one stroke, 2π/(N_r·q) (15° for the 8/6 machine):
    the torque of a symmetric machine repeats every stroke. Every SRM drive measures this
    angle to commutate. It matters to a speed loop acting every control period: at low speed a
    period covers part of a stroke, so the mean torque a period delivers for a given command
    depends on where in the stroke it starts (on ECE-15's first acceleration the 2-DOF
    controller's periods deliver 0.7–1.6 N·m around a command of about 1 N·m). The classical
    controllers' error on the regulation cycles is mostly this disturbance
    (``python scripts/headroom.py``; :mod:`ev_srm_env.ripple` compensates it).

    ## Rewards

    Per step, with e = |v_ref − v|/v_scale, r = −e − w_e·e² − w_l·ln(1 + |v_ref − v|/e_0)
    − w_i·(i_rms/i_max)² − w_r·ripple/T_scale − w_a·‖a − a_prev‖²/4 − w_s·‖a‖²/n_actions. The
    weights come from ``reward_weights`` (keys ``error_sq``, ``error_log``, ``i_rms``,
    ``ripple``, ``action_change``, ``action_sq``; all 0 by default). ``error_sq`` weighs large
    errors more, as a speed RMSE does; ``error_log`` (e_0 = 1 mm/s,
    :data:`ev_srm_env.kernels.control.ERROR_LOG_SCALE`) pays for relative precision: halving a
    0.4 mm/s error is worth as much as halving a 40 mm/s one, so a residual agent on a base that
    tracks within a millimetre per second still sees what it gains; ``action_sq`` charges the
    action's size, which suits a residual action (a correction of the torque mode's base: it
    stays 0 unless correcting pays). With the default weights r ∈
    [−(v_max + margin)/v_scale, 0]: about −2 at worst, 0 for perfect tracking. It is returned as
    a Python float.

    A fault (see *Episode End*) ends the episode, and since every reward is ≤ 0 an agent could
    otherwise learn to end a bad episode early (SAC did, by driving backwards). The fault step
    therefore also receives −(2 + 4·w_e + w_l·ln(1 + 2·v_scale/e_0) + w_i + w_r + w_a + w_s)
    for each step left, at
    most 200: at least the discounted worst case of carrying on, for any discount γ ≤ 0.995.

    ## Starting State

    At rest, no flux, the rotor angle uniform over one rotor pole pitch from ``np_random``. With
    the ``random`` scenario (the default, for training) each reset also draws a new speed profile
    (:func:`~ev_srm_env.reference.random_scenario`), and with ``randomize`` the switches
    ``grade`` and ``load`` (random grade and extra-load events), ``shift`` (angle-shift events
    of 5–35°, a position-sensor offset as in ``paper_braking``), ``mass`` (×0.8–1.2) and
    ``wind`` (head-wind ±3 m/s), all from ``np_random``, and ``fault`` (in half the profiles
    one phase fails for good: open, a switch stuck off or stuck on; :mod:`ev_srm_env.faults`).
    A scenario's phase faults are in force from their times on; ``info["phase_faults"]``
    reports the word in force during the step (not observed: detecting a fault is the
    controller's task), and ``info`` carries the step's energies ``e_dc``, ``e_cu`` and, with
    :class:`~ev_srm_env.params.LossParams`, ``e_device`` and ``e_iron`` (J).
    ``random_drive`` (a share in [0, 1], default 0) replaces that share of its segments with
    regulation-like drives (a training option: see
    :func:`~ev_srm_env.reference.random_scenario`).

    ## Episode End

    * Truncation at the end of the scenario (``duration / control_dt`` steps; ``episode_s`` for
      the random scenario). Time is the step
      count × control_dt, so a scenario's breakpoints take effect exactly at their step.
    * Termination on a fault: over-speed (v > ``overspeed_factor`` × the scenario's top
      reference) or running away backwards (v < −0.2 m/s). ``info["fault"]`` names it.

    ## Arguments

    ``gymnasium.make("EVSRM-v0", scenario="random", control_dt=5e-3, theta_off_deg=25.0,
    theta_on_range_deg=(-15.0, 10.0), reward_weights=None, preview_s=(0.1, 0.2, 0.3),
    params=None, tables=None, overspeed_factor=2.0, episode_s=20.0, randomize=(),
    action_mode="on_current", theta_off_range_deg=(11.0, 40.0), braking=False,
    control_tables=None, obs_version=0, torque_feedforward=False, torque_kp=0.0,
    random_drive=0.0, torque_correction=None, torque_shift_adaptive=False,
    render_mode=None, torque_ki=0.0, torque_ripple=False, preset=None,
    torque_correction_standstill=True)``.
    ``control_tables`` (a :class:`~ev_srm_env.steady_state.ControlTables` built for this
    plant) serve the torque
    mode; ``obs_version`` 1 is ``EVSRM-v1``'s observation, 2 adds the rotor angle to it.
    ``scenario`` is ``"random"`` (the default: a new profile every reset) or a name from
    :data:`ev_srm_env.reference.SCENARIOS` or a :class:`~ev_srm_env.reference.Scenario`;
    ``params`` a :class:`~ev_srm_env.params.PlantParams`, or ``preset`` a name from
    :data:`~ev_srm_env.params.PRESETS` (default: :data:`~ev_srm_env.params.DEFAULT_PRESET`;
    each registered id pins its own by name, below); ``params``, if given, replaces ``preset``.

    Every argument is checked on construction: a wrong type raises ``TypeError``, a value out
    of range ``ValueError``, each naming the argument. NumPy scalars count as numbers, a bool
    is not a number (nor a number a bool). ``episode_s`` and a scenario's duration are at most
    3600 s (:data:`ev_srm_env._validate.MAX_DURATION_S`: the schedule is precomputed), scenario
    speeds at most 100 m/s, reward weights at most 10⁶ (:data:`MAX_REWARD_WEIGHT`, so that
    every reward stays finite), ``overspeed_factor`` in (1, 10], ``control_dt`` at most 1 s.
    A bool or complex action raises ``TypeError``; a ``step()`` after ``terminated`` or
    ``truncated`` raises ``RuntimeError`` until ``reset()``.

    Worker processes started by *spawn* or *forkserver* (``AsyncVectorEnv(...,
    context="spawn")``, the default on macOS and Windows) have not imported ``ev_srm_env``, so
    the plain id ``"EVSRM-v1"`` is unknown there: use ``"ev_srm_env:EVSRM-v1"``, which makes
    ``gymnasium.make`` import the package (and register the ids) first.

    ## Version History

    * v2: v1 on the default preset ``paper_8_6_arcs`` (pole arcs 21°/23°, 15.5 V, an 8 A limit:
      the calibration that holds the paper's claims with margin) instead of ``paper_1hp_8_6``;
      observation, action and reward as v1 (i_ref's range is the plant's limit, 0–8 A). Each
      id pins its plant in its registration (``preset``): v0 and v1 keep ``paper_1hp_8_6``,
      the benchmark's plant (its classical gains, ripple map and agent), and ``EVSRMEnv()``
      without ``params`` takes the default preset. The shipped ripple map is ``paper_1hp_8_6``'s
      (``torque_ripple=True`` in v2 is refused, naming the remedy).
    * Options without a new id (no default changed): ``torque_ripple``, the torque mode's
      ripple compensation; ``torque_ki``, the torque mode base's integral action; the
      ``fault`` randomisation and scenario phase faults, ``info["phase_faults"]``,
      ``info["e_device"]`` and ``info["e_iron"]`` (:class:`~ev_srm_env.params.LossParams`), and
      plants with pole arcs
      (``MotorParams.beta_s``, ``beta_r``). Control tables saved before carry a shorter
      fingerprint and are refused: rebuild them (``python scripts/build_lut.py``).
    * ``obs_version=2`` (an option of both ids; no default changed, so no new id): v1's
      observation with ``angle_sin`` and ``angle_cos`` at indices 14–15 (the previous action
      moves to 16–).
    * v1: the observation gains ``accel_ref``, ``error_int`` and ``t_ff`` (indices 11–13;
      the previous action moves to 14–). Everything else as v0. ``action_mode="torque"`` is an
      option of both.
    * v0: initial version (before its first release, the fault penalty of *Rewards* and the
      optional ``error_sq`` term, 0 by default, were added).
    """

    metadata = {"render_modes": ["rgb_array", "human"], "render_fps": 20}

    def __init__(self, scenario: str | Scenario = "random", control_dt: float = 5e-3,
                 theta_off_deg: float = 25.0,
                 theta_on_range_deg: tuple[float, float] = (-15.0, 10.0),
                 reward_weights: dict[str, float] | None = None,
                 preview_s: tuple[float, float, float] = (0.1, 0.2, 0.3),
                 params: PlantParams | None = None, tables: MagneticTables | None = None,
                 overspeed_factor: float = 2.0, episode_s: float = 20.0,
                 randomize: tuple[str, ...] = (), action_mode: str = "on_current",
                 theta_off_range_deg: tuple[float, float] = (11.0, 40.0), braking: bool = False,
                 control_tables: ControlTables | None = None, obs_version: int = 0,
                 torque_feedforward: bool = False, torque_kp: float = 0.0,
                 random_drive: float = 0.0, torque_correction: float | None = None,
                 torque_shift_adaptive: bool = False, render_mode: str | None = None,
                 torque_ki: float = 0.0,
                 torque_ripple: bool | str | os.PathLike | RippleMap = False,
                 preset: str | None = None, torque_correction_standstill: bool = True):
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ValueError(f"render_mode must be one of {self.metadata['render_modes']} or None,"
                             f" got {render_mode!r}")
        self.render_mode = render_mode
        self._history: list[tuple[float, ...]] = []  # one row of HISTORY_FIELDS per step
        self._trace = None
        self._dashboard = None  # an ev_srm_env.dashboard.Dashboard, built by the first render
        if not isinstance(scenario, (str, Scenario)):
            raise ArgumentTypeError(f"scenario must be a name or a Scenario, got {scenario!r}")
        self.random = isinstance(scenario, str) and scenario == "random"
        self.randomize = V.names("randomize", randomize, RANDOMIZE)
        if randomize and not self.random:
            raise ValueError("randomize applies to the 'random' scenario only")
        self.random_drive = V.number("random_drive", random_drive, lo=0.0, hi=1.0)
        if random_drive and not self.random:
            raise ValueError("random_drive applies to the 'random' scenario only")
        self.episode_s = V.number("episode_s", episode_s, lo=1.0, hi=MAX_DURATION_S, unit="s")
        if self.random:  # a placeholder until reset draws the episode's profile
            self.scenario = random_scenario(np.random.default_rng(0), self.episode_s)
        else:  # a Scenario built by hand is checked as make_scenario checks a new one
            self.scenario = (get_scenario(scenario) if isinstance(scenario, str)
                             else check_scenario(scenario))
        if params is not None and not isinstance(params, PlantParams):
            raise ArgumentTypeError(f"params must be a PlantParams, got {params!r}")
        if preset is not None and not isinstance(preset, str):
            raise ArgumentTypeError(f"preset must be a preset's name, got {preset!r}")
        if preset is not None and preset not in PRESETS:
            raise ValueError(f"preset: unknown preset {preset!r}; choose one of {sorted(PRESETS)}")
        if params is None:
            params = get_preset(DEFAULT_PRESET if preset is None else preset)
        if tables is not None and not isinstance(tables, MagneticTables):
            raise ArgumentTypeError(f"tables must be MagneticTables, got {type(tables).__name__}")
        self.plant = Plant(params, tables)
        self.base_params = self.plant.params
        dt = self.plant.dt
        n_sub = V.number("control_dt", control_dt, lo=0.0, lo_open=True, hi=1.0, unit="s") / dt
        # relative: a float32 control_dt (5e-3 → 0.004999999888) is still 2500 sub-steps
        if not (n_sub >= 1 and abs(n_sub - round(n_sub)) < 1e-6 * n_sub):
            raise ValueError(f"control_dt must be a positive multiple of the plant's dt = {dt} s, "
                             f"got {control_dt!r}")
        self.n_sub = int(round(n_sub))
        self.control_dt = self.n_sub * dt
        lo, hi = V.pair("theta_on_range_deg", theta_on_range_deg, unit="deg")
        theta_off_deg = V.number("theta_off_deg", theta_off_deg, unit="deg")
        period_deg = math.degrees(self.plant.params.motor.period)
        if max(abs(lo), abs(hi)) > period_deg:
            raise ValueError(f"theta_on_range_deg must lie within ±{period_deg:.6g} deg (one "
                             f"electrical period), got {theta_on_range_deg!r}")
        if not hi + 1.0 <= theta_off_deg < lo + period_deg:
            raise ValueError(f"theta_off_deg must be in [{hi + 1.0}, {lo + period_deg}) deg: at "
                             f"least 1° after the largest θ_on and less than one period after "
                             f"the smallest, got {theta_off_deg!r}")
        self.theta_on_range = (lo, hi)
        self.theta_off = float(theta_off_deg)
        self.action_mode = V.choice("action_mode", action_mode, ACTION_MODES)
        self.n_act = len(ACTION_MODES[action_mode])
        off_lo, off_hi = V.pair("theta_off_range_deg", theta_off_range_deg, unit="deg")
        if action_mode == "on_off_current" and not hi + 1.0 <= off_lo < off_hi < lo + period_deg:
            raise ValueError(f"theta_off_range_deg must be (low, high) with {hi + 1.0} ≤ low < "
                             f"high < {lo + period_deg} deg, got {theta_off_range_deg!r}")
        self.theta_off_range = (off_lo, off_hi)
        self.braking = V.flag("braking", braking)
        self._servo, self._axes = np.zeros((L.N_SERVO, 2, 2)), np.array([0.0, 1.0, 0.0, 1.0])
        self.t_cmd_max = 0.0
        """Torque command (N·m) at action +1 in the torque mode (0 in the others)."""
        self.torque_feedforward = V.flag("torque_feedforward", torque_feedforward)
        if torque_feedforward and action_mode != "torque":
            raise ValueError("torque_feedforward applies to action_mode='torque' only")
        self.torque_kp = V.number("torque_kp", torque_kp, lo=0.0, hi=1e3, unit="N·m per m/s")
        if torque_kp and action_mode != "torque":
            raise ValueError("torque_kp applies to action_mode='torque' only")
        self.torque_ki = V.number("torque_ki", torque_ki, lo=0.0, hi=1e5, unit="N·m per m")
        if torque_ki and action_mode != "torque":
            raise ValueError("torque_ki applies to action_mode='torque' only")
        self.torque_correction = (None if torque_correction is None else V.number(
            "torque_correction", torque_correction, lo=0.0, hi=1e3, lo_open=True, unit="N·m"))
        if torque_correction is not None and not self._has_base():
            raise ValueError("torque_correction is the range of a correction of a base: it needs "
                             "torque_feedforward=True, torque_kp > 0 or torque_ki > 0")
        self.torque_correction_standstill = V.flag("torque_correction_standstill",
                                                   torque_correction_standstill)
        if not torque_correction_standstill and torque_correction is None:
            raise ValueError("torque_correction_standstill=False switches a correction off at "
                             "standstill: it needs torque_correction")
        self.torque_shift_adaptive = V.flag("torque_shift_adaptive", torque_shift_adaptive)
        if torque_shift_adaptive and not (action_mode == "torque" and braking):
            raise ValueError("torque_shift_adaptive turns the torque mode's command to the "
                             "braking window: it needs action_mode='torque' and braking=True")
        self.ripple_map = _ripple_map(torque_ripple, action_mode)
        """The torque mode's ripple map (:mod:`ev_srm_env.ripple`), or None."""
        if self.ripple_map is not None:
            self.ripple_map.check_plant(self.plant, self.control_dt)
        if control_tables is not None and not isinstance(control_tables, ControlTables):
            raise ArgumentTypeError(f"control_tables must be a ControlTables, got "
                                    f"{type(control_tables).__name__}")
        if action_mode == "torque":
            self._init_servo(control_tables)
        elif control_tables is not None:
            raise ValueError("control_tables serve action_mode='torque' only")
        # 0 (EVSRM-v0) or 1 (EVSRM-v1)
        self.obs_version = V.number("obs_version", obs_version, lo=0, hi=2, integer=True)
        self.weights = _check_weights({} if reward_weights is None else reward_weights)
        self.preview = V.numbers_array("preview_s", preview_s, shape=(3,))
        if not np.all((self.preview > 0) & (self.preview <= 10.0)):
            raise ValueError(f"preview_s must be three times in (0, 10] s, got {preview_s!r}")
        overspeed_factor = V.number("overspeed_factor", overspeed_factor, lo=1.0, lo_open=True,
                                    hi=MAX_OVERSPEED_FACTOR)
        p = self.plant.params
        self.v_scale = 0.6
        self.omega_scale = p.drivetrain.gear_ratio * self.v_scale / p.vehicle.r_wheel
        self.t_scale = 3.3
        self.i_max = p.converter.i_max
        self.overspeed_factor = float(overspeed_factor)
        self._set_limits()
        self.obs_fields = (STATE_FIELDS + self.extra_fields
                           + tuple(f"prev_{n}" for n in ACTION_MODES[action_mode]))
        self.action_space = spaces.Box(-1.0, 1.0, (self.n_act,), np.float32)
        self.observation_space = spaces.Box(-OBS_LIMIT, OBS_LIMIT, (len(self.obs_fields),),
                                            np.float32)
        # what changes every step, in the compiled control step's layouts
        self._k = self._pack_control()
        self._ep = np.zeros(L.N_EPISODE)
        self._prev = np.zeros(self.n_act)
        self._y = np.zeros(L.N_OUT)  # the plant's outputs of the last step (zero after reset)
        self._phys = np.zeros(L.N_PHYSICAL)
        self._obs = np.zeros(len(self.obs_fields), dtype=np.float32)
        self._steps = -1  # no episode yet: reset() first
        self._stepped = False
        self._ended = False  # the episode terminated or truncated: reset() next

    def _has_base(self) -> bool:
        """Whether the torque mode's command has a base for the action to correct."""
        return bool(self.torque_feedforward or self.torque_kp or self.torque_ki)

    def _init_servo(self, tables: ControlTables | None) -> None:
        """The torque mode's servo tables: the look-up table of ``tables`` (default: the
        shipped ones of this plant's preset), checked against this plant, θ_off and θ_on range."""
        tables = load_control_tables(plant=self.plant) if tables is None else tables
        check_control_tables(self.plant, tables)
        if abs(self.theta_off - tables.proposed.theta_off_deg) > 1e-9:
            raise ValueError(f"action_mode='torque' serves the tables' θ_off = "
                             f"{tables.proposed.theta_off_deg}°: theta_off_deg must be that, "
                             f"got {self.theta_off}")
        self._servo, self._axes = lut_servo(tables)
        lo, hi = self.theta_on_range
        used = np.append(tables.lut.theta_on_deg.ravel(), BRAKE_ON_DEG)
        if used.min() < lo - 1e-9 or used.max() > hi + 1e-9:
            raise ValueError(f"the tables' θ_on span {used.min()}…{used.max()}° is outside "
                             f"theta_on_range_deg {self.theta_on_range}")
        self.t_cmd_max = float(np.max(tables.lut.torque))
        if self.torque_correction is not None:
            self.t_cmd_max = self.torque_correction
        elif self._has_base():  # a correction can reverse the base
            self.t_cmd_max *= 2.0

    def torque_to_action(self, t_cmd) -> np.ndarray:
        """The normalised action (float32, shape (1,), or (n, 1) for an array of n) of torque
        commands (N·m) in ``action_mode="torque"``, clipped into the space."""
        if self.action_mode != "torque":
            raise ValueError("torque_to_action needs action_mode='torque'")
        t = np.asarray(t_cmd, dtype=float)
        if t.ndim > 1 or not np.isfinite(t).all():
            raise ValueError(f"torque_to_action: t_cmd must be finite, a scalar or 1-D, got "
                             f"{t_cmd!r}")
        return np.clip(t / self.t_cmd_max, -1, 1).astype(np.float32)[..., None]

    def _pack_control(self) -> np.ndarray:
        """The control constants of :mod:`ev_srm_env.kernels.control` (layout ``K_*``)."""
        k = np.zeros(L.N_CONTROL)
        k[L.K_ON_LO], k[L.K_ON_HI] = self.theta_on_range
        k[L.K_OFF] = self.theta_off
        k[L.K_OFF_LO], k[L.K_OFF_HI] = self.theta_off_range
        k[L.K_N_ACT] = self.n_act
        k[L.K_BRAKING] = 1.0 if self.braking else 0.0
        k[L.K_I_MAX] = self.i_max
        k[L.K_PERIOD_DEG] = math.degrees(self.plant.params.motor.period)
        k[L.K_V_SCALE] = self.v_scale
        k[L.K_OMEGA_SCALE] = self.omega_scale
        k[L.K_T_SCALE] = self.t_scale
        self._pack_weights(k)
        k[L.K_OBS_LIMIT] = OBS_LIMIT
        k[L.K_TORQUE] = 1.0 if self.action_mode == "torque" else 0.0
        k[L.K_T_CMD_MAX] = self.t_cmd_max
        k[L.K_STANDSTILL_OFF] = 0.0 if self.torque_correction_standstill else 1.0
        k[L.K_BRAKE_ON] = BRAKE_ON_DEG
        k[L.K_N_EXTRA] = len(self.extra_fields)
        k[L.K_STROKE] = self.plant.params.motor.stroke
        k[L.K_INT_DECAY] = math.exp(-self.control_dt / ERROR_INT_TAU)
        k[L.K_CONTROL_DT] = self.control_dt
        k[L.K_A_SCALE] = A_SCALE
        p = self.base_params  # nominal: the randomised mass and wind stay unknown
        veh, drv, mot = p.vehicle, p.drivetrain, p.motor
        gr_r = drv.gear_ratio / veh.r_wheel
        k[L.K_FF_INERTIA] = (mot.j_m + p.load_inertia) * gr_r
        k[L.K_FF_VISCOUS] = (mot.b_m + drv.k_coupling) * gr_r
        k[L.K_FF_LEVER] = 1.0 / gr_r
        k[L.K_FF_AXLE] = veh.b_a / veh.r_wheel ** 2
        k[L.K_FF_AERO] = 0.5 * veh.rho_air * veh.c_d * veh.a_f
        k[L.K_FF_MG] = veh.mass * veh.g
        k[L.K_FF_C0], k[L.K_FF_C1] = veh.c_0, veh.c_1
        k[L.K_FF_PREVIEW] = float(self.preview[0])
        k[L.K_TORQUE_FF] = 1.0 if self.torque_feedforward else 0.0
        k[L.K_TORQUE_KP] = self.torque_kp
        k[L.K_TORQUE_KI] = self.torque_ki
        if self.torque_shift_adaptive:
            k[L.K_SA_ALPHA] = 1.0 - math.exp(-self.control_dt / SHIFT_ADAPTATION["tau"])
            k[L.K_SA_KAPPA] = SHIFT_ADAPTATION["kappa"]
            k[L.K_SA_T_MIN] = SHIFT_ADAPTATION["t_min"]
        if self.ripple_map is not None:
            m = self.ripple_map
            k[L.K_RIPPLE] = 1.0
            k[L.K_RIPPLE_T_MAX], k[L.K_RIPPLE_W_MAX] = m.torque_max, m.omega_max
            k[L.K_RIPPLE_COEF:L.K_RIPPLE_COEF + L.N_RIPPLE_COEF] = m.coef
        return k

    def set_reward_weights(self, weights: dict[str, float]) -> None:
        """Change reward weights (keys of :data:`REWARD_TERMS`; the others keep theirs) from the
        next step on, e.g. a Lagrange multiplier on ``i_rms`` during training. In a batch the
        vehicles share the first env's constants, so set it on every env (``env_method``)."""
        checked = _check_weights(weights)  # all the terms, the missing ones 0: keep those
        self.weights = {**self.weights, **{k: checked[k] for k in weights}}
        self._pack_weights(self._k)

    def _pack_weights(self, k: np.ndarray) -> None:
        """The reward weights into the control constants ``k`` (layout ``K_W_*``)."""
        for term, index in (("i_rms", L.K_W_I_RMS), ("ripple", L.K_W_RIPPLE),
                            ("action_change", L.K_W_CHANGE), ("error_sq", L.K_W_ERROR_SQ),
                            ("action_sq", L.K_W_ACTION_SQ), ("error_log", L.K_W_ERROR_LOG)):
            k[index] = self.weights[term]

    def _set_limits(self) -> None:
        """Limits and the episode's schedule: the reference, its previews and the disturbances
        at every step time k·control_dt, computed once (the step then only indexes lists)."""
        self.v_fault = self.overspeed_factor * max(self.scenario.v_max, 0.1)
        self.max_steps = int(math.ceil(self.scenario.duration / self.control_dt - 1e-9))
        times = np.arange(self.max_steps + 1) * self.control_dt
        speed = self.scenario.speed
        # rows: v_ref, three previews, f_load, offset, grade, accel, faults (72 bytes a step)
        v_ref = speed(times)
        accel = (speed(times + self.control_dt) - v_ref) / self.control_dt
        self._schedule = np.column_stack([v_ref, *(speed(times + p) for p in self.preview),
                                          *self.scenario.disturbances(times), accel,
                                          self.scenario.faults_at(times)])
        if self.scenario.faulted and self.scenario.fault.max() >= 4 ** self.plant.phases:
            raise ValueError(f"the scenario's phase faults name a phase beyond this motor's "
                             f"{self.plant.phases} (fault words {self.scenario.fault.tolist()})")

    # --- conversions ------------------------------------------------------------------------
    def action_to_physical(self, action) -> PhysicalAction:
        """θ_on (deg), θ_off (deg) and i_ref (A) of a normalised action, clipped to [−1, 1]
        (the control step's own map, :func:`ev_srm_env.kernels.control.to_physical`; in the
        torque mode :func:`~ev_srm_env.kernels.control.serve_torque` at the present motor
        speed, with the base of the present step if the env has one: its integral advanced by
        this step on a copy, so a conversion changes nothing)."""
        phys = np.zeros(L.N_PHYSICAL)
        a = np.clip(self._check_action(action), -1.0, 1.0)
        if action_gated(self._k, self.plant.state, self._schedule, self._row):
            a[:] = 0.0  # as the control step: no correction at standstill
        if self.action_mode == "torque":  # the control step's own serve, at the present step
            # on a copy of the episode variables: a conversion does not advance the estimate
            serve_torque_action(self._k, self._servo, self._axes, float(a[0]), self.plant.state,
                                self._y, self._schedule, self._row, self._ep.copy(), phys)
        else:
            to_physical(self._k, a, phys)
        return PhysicalAction(*phys[:3].tolist())

    def physical_to_action(self, theta_on_deg, i_ref, theta_off_deg=None) -> np.ndarray:
        """Normalised action (float32) of θ_on (deg), i_ref (A) and, in ``on_off_current``
        mode, θ_off (deg); clipped into the space. Scalars give one action of shape (n_act,);
        arrays of shape (n,) give n actions, shape (n, n_act)."""
        if self.action_mode == "torque":
            raise ValueError("physical_to_action: in action_mode='torque' the action is a "
                             "torque command: use torque_to_action")
        if (theta_off_deg is None) != (self.n_act == 2):
            raise ValueError("theta_off_deg is an action (required) only in 'on_off_current' "
                             "mode")
        named = {"theta_on_deg": theta_on_deg, "i_ref": i_ref}
        if theta_off_deg is not None:
            named["theta_off_deg"] = theta_off_deg
        arrays = []
        for name, x in named.items():
            try:
                a = np.asarray(x, dtype=float)
            except (TypeError, ValueError):
                raise ValueError(f"physical_to_action: {name} must be a number or an array of "
                                 f"numbers, got {x!r}") from None
            if a.ndim > 1:
                raise ValueError(f"physical_to_action: {name} must be a scalar or 1-D, got "
                                 f"shape {a.shape}")
            if not np.isfinite(a).all():
                k = int(np.argmin(np.isfinite(a.ravel())))
                raise ValueError(f"physical_to_action: {name} must be finite, got "
                                 f"{a.ravel()[k]} at index {k}")
            arrays.append(a)
        try:
            values = np.broadcast_arrays(*arrays)
        except ValueError:
            raise ValueError(f"physical_to_action: the shapes {[a.shape for a in arrays]} of "
                             f"{list(named)} do not broadcast") from None
        lo, hi = self.theta_on_range
        cols = [2 * (values[0] - lo) / (hi - lo) - 1]
        if theta_off_deg is not None:
            off_lo, off_hi = self.theta_off_range
            cols.append(2 * (values[2] - off_lo) / (off_hi - off_lo) - 1)
        cols.append(values[1] / self.i_max if self.braking else 2 * values[1] / self.i_max - 1)
        return np.clip(np.stack(cols, axis=-1), -1, 1).astype(np.float32)

    def _check_action(self, action) -> np.ndarray:
        """The action as a float64 array, checked for shape and finiteness (the control step
        clips it to [−1, 1]); bool, complex and non-numbers raise ``TypeError``."""
        a = V.numbers_array("action", action, shape=(self.n_act,), finite=False)
        if not np.isfinite(a).all():
            raise ValueError(f"action must be finite, got {a.tolist()}")
        return a

    # --- Gymnasium API ----------------------------------------------------------------------
    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None):
        super().reset(seed=seed)
        rng = self.np_random
        if self.random:
            self.scenario = random_scenario(rng, self.episode_s, randomize=self.randomize,
                                            drive=self.random_drive, phases=self.plant.phases)
            self._set_limits()
            veh = self.base_params.vehicle
            if "mass" in self.randomize or "wind" in self.randomize:
                veh = veh._replace(
                    mass=veh.mass * float(rng.uniform(0.8, 1.2)) if "mass" in self.randomize
                    else veh.mass,
                    v_wind=float(rng.uniform(-3.0, 3.0)) if "wind" in self.randomize else 0.0)
                self.plant.set_params(self.base_params._replace(vehicle=veh))
        theta0 = float(rng.uniform(0.0, self.plant.params.motor.period))
        self.plant.reset(v=0.0, theta=theta0)
        self._prev[:] = 0.0
        self._y[:] = 0.0
        self._ep[:] = 0.0
        self._ep[L.E_MAX_STEPS], self._ep[L.E_V_FAULT] = self.max_steps, self.v_fault
        self._steps = 0
        self._stepped = False
        self._ended = False
        self._history, self._trace = [], None
        if self._dashboard is not None:
            self._dashboard.restart(self.scenario.duration)
        return self._observation(), self._info(None, self._schedule[0])

    def step(self, action):
        if self._steps < 0:
            raise RuntimeError("call reset() before step()")
        if self._ended:  # the schedule has no rows past the end, and a fault is final
            raise RuntimeError("the episode has ended (terminated or truncated): call reset() "
                               "before step()")
        a = self._check_action(action)
        applied = self._schedule[self._steps]  # the disturbances in force during this step
        plant = self.plant
        trace = (np.zeros((-(-self.n_sub // 10), L.trace_width(plant.phases))) if self.render_mode
                 else plant._no_trace)
        reward, fault, rows, finite = control_step(
            plant.state, plant.cmd, plant.p, plant.tables.current, plant.tables.torque,
            plant.grid, plant.dt, self.n_sub, self._y, trace, 10 if self.render_mode else 1,
            self._schedule, self._ep, self._prev, self._k, self._servo, self._axes, a, self._phys,
            self._obs)
        if not finite:
            raise FloatingPointError(f"the plant state became non-finite: {plant.state.tolist()}")
        self._steps += 1
        self._stepped = True
        fault = FAULTS[fault]
        info = self._info(fault, applied)
        self._history.append(self._history_row(info))
        if self.render_mode:
            self._trace = trace[:rows]
            if self.render_mode == "human":
                self.render()
        truncated = self._steps >= self.max_steps and fault is None
        self._ended = truncated or fault is not None
        return self._obs.copy(), float(reward), fault is not None, bool(truncated), info

    @property
    def standstill(self) -> bool:
        """Whether the coming step is at standstill: the reference (m/s) and its three previews
        in this step's schedule row are all 0 and the vehicle's speed is below the rollback
        supervision's 1 cm/s in magnitude (:func:`~ev_srm_env.kernels.control.at_standstill`,
        which the control step applies with ``torque_correction_standstill=False``)."""
        return bool(at_standstill(self.plant.state, self._schedule, self._row))

    @property
    def extra_fields(self) -> tuple[str, ...]:
        """The observation fields between ``f_load`` and the previous action of this
        ``obs_version``: none (0), :data:`EXTRA_FIELDS` (1), and :data:`ANGLE_FIELDS` after them
        (2)."""
        return ((), EXTRA_FIELDS, EXTRA_FIELDS + ANGLE_FIELDS)[int(self.obs_version)]

    @property
    def _time(self) -> float:
        """Episode time on the control grid (s): step count × control_dt, exact at breakpoints
        (a clock summed sub-step by sub-step could land a breakpoint one step late)."""
        return max(self._steps, 0) * self.control_dt

    @property
    def _row(self) -> int:
        """Schedule row of the current time (the last one after the scenario's end)."""
        return min(max(self._steps, 0), self.max_steps)

    def _observation(self) -> np.ndarray:
        """A fresh float32 array (Gymnasium's checker rejects a reused buffer)."""
        observe(self.plant.state, self._y, self._schedule, self._ep, self._prev, self._k,
                self._obs)
        return self._obs.copy()

    def _info(self, fault: str | None, applied: np.ndarray) -> dict[str, Any]:
        """Physical quantities now, the fault if any, and the disturbances of the schedule row
        ``applied`` (extra load N, angle shift rad, grade rad, the phase-fault word) during the
        step just taken (at reset: the first)."""
        f_load, offset, grade = applied[L.S_F_LOAD:L.S_GRADE + 1].tolist()
        info: dict[str, Any] = {"time": self._time, "v": self.plant.v,
                                "v_ref": float(self._schedule[self._row, 0]),
                                "omega_m": self.plant.omega_m,
                                "distance": float(self._ep[L.E_DISTANCE]),
                                "fault": fault, "f_load": f_load, "offset_deg": offset / DEG,
                                "grade": grade, "phase_faults": int(applied[L.S_FAULTS])}
        if self._stepped:
            theta_on, theta_off, i_ref, t_cmd = self._phys.tolist()
            y = self._y.tolist()
            info.update(theta_on_deg=theta_on, theta_off_deg=theta_off, i_ref=i_ref, t_cmd=t_cmd,
                        t_e_mean=y[L.Y_T_MEAN], t_e_ripple=y[L.Y_T_MAX] - y[L.Y_T_MIN],
                        i_rms=y[L.Y_I_RMS], i_peak=y[L.Y_I_PEAK], e_dc=y[L.Y_E_DC],
                        e_cu=y[L.Y_E_CU], e_device=y[L.Y_E_DEVICE], e_iron=y[L.Y_E_IRON],
                        distance_step=y[L.Y_DIST])
        return info

    def _history_row(self, info: dict[str, Any]) -> tuple:
        """The step's row of the episode history (:meth:`export_csv`'s columns) from its
        ``info``."""
        return tuple(info[f] for f in HISTORY_FIELDS)

    # --- rendering ---------------------------------------------------------------------------
    def render(self):
        """The dashboard: speed against reference, the phase currents of the last control period,
        the turn-on angle and current reference, the mean torque. ``rgb_array`` returns it as a
        (400, 640, 3) uint8 array; ``human`` shows it in a window. The figure is built by the
        first call and updated by the next ones (:mod:`ev_srm_env.dashboard`); matplotlib is
        imported here only, and without it (a core install) this raises Gymnasium's
        ``DependencyNotInstalled``.
        """
        if self.render_mode is None:
            return None
        if self._dashboard is None:
            try:
                from .dashboard import Dashboard
            except ModuleNotFoundError as err:
                if not (err.name or "").startswith("matplotlib"):
                    raise
                raise gym.error.DependencyNotInstalled(
                    f'render_mode={self.render_mode!r} needs matplotlib: '
                    f'pip install "ev-srm-env[plot]"') from err
            self._dashboard = Dashboard(HISTORY_FIELDS, self.plant.phases, self.control_dt,
                                        self.scenario.duration, self.render_mode)
        self._dashboard.update(self._history, self._trace)
        return self._dashboard.draw()

    def export_csv(self, path: str | os.PathLike) -> int:
        """Write this episode's trajectory, one row per step with the columns of
        :data:`HISTORY_FIELDS` (SI, angles in degrees), to a CSV file; returns the row count."""
        rows = np.array(self._history) if self._history else np.zeros((0, len(HISTORY_FIELDS)))
        np.savetxt(os.fspath(path), rows, delimiter=",", header=",".join(HISTORY_FIELDS),
                   comments="", fmt="%.9g")
        return len(rows)

    def close(self):
        if self._dashboard is not None:
            self._dashboard.close()
            self._dashboard = None


def _ripple_map(value, action_mode: str) -> RippleMap | None:
    """The map of the ``torque_ripple`` argument: False (none), True (the shipped map,
    :data:`ev_srm_env.ripple.MAP_PATH`), a map file (str or path) or a
    :class:`~ev_srm_env.ripple.RippleMap`; ValueError for one outside the torque mode, before
    any file is read."""
    given = isinstance(value, (RippleMap, str, os.PathLike))
    if not (given or V.flag("torque_ripple", value)):
        return None
    if action_mode != "torque":
        raise ValueError("torque_ripple compensates the torque mode's command: it needs "
                         "action_mode='torque'")
    if isinstance(value, RippleMap):
        return value
    return load_ripple_map(value if given else None)
