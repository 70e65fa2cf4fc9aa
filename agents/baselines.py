"""The paper's two controllers (section 2.4, fig. 6) as policies that act in ``EVSRM-v0``.

Both close a PI speed loop whose output is a motor torque command, turn the command into a
current reference and switching angles from steady-state tables
(:func:`ev_srm_env.steady_state.build_control_tables`), and leave the current to the env's
hysteresis controller:

* :class:`FixedAnglePolicy`, the normal controller: θ_on = 1°, θ_off = 16° (single-phase
  excitation). The current reference inverts the torque-to-current curve of those angles at the
  sweep's lowest speed, 50 rpm, where the current is flat at i_ref: the static curve of a
  classical torque-controlled drive.
* :class:`LookupTablePolicy`, the proposed controller: θ_off = 25° (multi-phase excitation), and
  θ_on and i_ref from the look-up table indexed by torque command and motor speed (the least RMS
  current that delivers the torque).

**Braking.** A negative torque command is served in the falling-inductance half of the period: the
policy sends a negative i_ref, which an env made with ``braking=True`` regulates in the window
mirrored about the aligned position (``EVSRMEnv``'s docstring). The fixed-angle controller brakes
in [44°, 59°), the mirror of its own window; the proposed one at θ_on = 1° in [35°, 59°). Each
inverts its braking torque-to-current curve like the motoring one. Without ``braking=True`` a
negative command coasts (i_ref = 0). :attr:`env_kwargs` are the env arguments each controller
needs; :func:`agents.evaluate.make_env` applies them.

**Speed loop.** The PI acts on the motor-speed error e = (v_ref − v)·GR/r (rad/s) from the
observation, once per control period T_s (5 ms by default):
T* = K_p·e + I, with I += K_i·T_s·e. Its gains place a critically damped pair at ω_n = 10 rad/s
on the drive's inertia referred to the motor, J = J_m + K_m·m·r²/GR² (0.009 kg·m² with the
default vehicle): K_p = 2ζω_nJ and K_i = ω_n²J. ω_n is 1.6 Hz, sixty times below the
100 Hz shaft mode, and 1/ω_n is twenty control periods. With the PI's zero at ω_n/2 a small step
overshoots by e^(−2) = 13.5 % at t = 2/ω_n = 0.2 s (the tests check it). T* is limited to what
the tables deliver at the present speed. The integrator is clamped to the same limits and
frozen while the output saturates in the error's direction (anti-windup), so a long saturated
acceleration does not wind it up.

**Rollback supervision.** The controllers drive forwards (every scenario's reference is ≥ 0).
While the vehicle rolls backwards (v < −1 cm/s) against a forward reference and the last
period's torque acted backwards, they command no current for a period and hold the integrator;
the next period tries again. A torque that acts backwards for every command then cannot drive
the vehicle away backwards: the road load and the extra load stop it, and as soon as the
excitation pulls forwards again it is kept. ``paper_braking``
needs this. Its 30° angle shift puts every window of θ_off = 25° (θ_on ≥ −15°) into the
falling-inductance half, so every positive current brakes. Without the supervision both
controllers then reverse the vehicle at full current. The proposed one, with its longer window,
reaches the env's runaway fault at −0.2 m/s within half a second.

**Preview** (``preview=w``, 0 by default: the paper's controllers). The speed loop's setpoint
becomes (1 − w)·v_ref(t) + w·v_ref(t + t_p), with t_p the env's first preview time
(``preview_s[0]``, 0.1 s by default), read from the observation: a feedforward of the reference
ahead, for a stronger classical baseline. On the paper's cycle w = 0.3 cuts the look-up-table
controller's speed RMSE by about 28 % at 4 % less copper loss (seed 0, tested; 29 % and 6 %
over seeds 0–2); under disturbances
(``paper_braking``, random profiles) it changes little.

The policies read only the observation (speeds by :attr:`EVSRMEnv.obs_fields`, scaled by the env's
documented ``v_scale`` and ``omega_scale``) and convert with ``physical_to_action``. They have
SB3's ``predict`` signature, so ``stable_baselines3.common.evaluation.evaluate_policy`` takes them
in place of a model.
"""

from __future__ import annotations

import math
from typing import Any, Protocol

import numpy as np

from ev_srm_env import _validate as V
from ev_srm_env.kernels import layout as L
from ev_srm_env.kernels.control import ROLLBACK_SPEED as _KERNEL_ROLLBACK_SPEED
from ev_srm_env.kernels.control import feedforward_torques, serve_torques, servo_limits_many
from ev_srm_env.params import PlantParams, get_preset
from ev_srm_env.steady_state import (
    BRAKE_THETA_ON_DEG,
    FIXED_ANGLES_DEG,
    PROPOSED_THETA_OFF_DEG,
    ControlTables,
    TurnOnTable,
    braking_table,
    check_control_tables,
    load_control_tables,
    select_turn_on,
    servo_arrays,
)

ROLLBACK_SPEED = _KERNEL_ROLLBACK_SPEED
"""m/s: below −ROLLBACK_SPEED, with a forward reference and a backward torque, the controllers
command no current (rollback supervision; the torque mode's base applies the same rule)."""


def _static(table: TurnOnTable) -> TurnOnTable:
    """``table``'s lowest-speed row at every speed: a speed-independent curve."""
    rows = [np.broadcast_to(a[:1], a.shape).copy() for a in table[2:]]
    return TurnOnTable(table.speed_rpm, table.torque_cmd, *rows)


class _SpeedPIPolicy:
    """PI speed control → torque command → (θ_on, i_ref) from two tables (motoring, braking)."""

    env_kwargs: dict = {}
    """The env arguments this controller needs (angles, braking)."""

    def __init__(self, env, motoring: TurnOnTable, braking: TurnOnTable, brake_on_deg: float,
                 omega_n: float = 10.0, zeta: float = 1.0, preview: float = 0.0,
                 torque_mode: bool = False):
        base = env.unwrapped
        modes = ("on_current", "torque") if torque_mode else ("on_current",)
        if base.action_mode not in modes:
            raise ValueError(f"{type(self).__name__} acts in action_mode "
                             f"{' or '.join(map(repr, modes))}, got {base.action_mode!r}")
        if not (math.isfinite(omega_n) and omega_n > 0 and math.isfinite(zeta) and zeta > 0):
            raise ValueError(f"omega_n and zeta must be > 0, got {omega_n!r}, {zeta!r}")
        if not (math.isfinite(preview) and 0.0 <= preview <= 1.0):
            raise ValueError(f"preview must be a weight in [0, 1], got {preview!r}")
        self.preview = float(preview)
        lo, hi = base.theta_on_range
        used = np.concatenate([motoring.theta_on_deg.ravel(), [brake_on_deg]])
        if used.min() < lo - 1e-9 or used.max() > hi + 1e-9:
            raise ValueError(f"the tables' θ_on span {used.min()}…{used.max()}° is outside the "
                             f"env's theta_on_range_deg {base.theta_on_range}")
        self.env = base
        self.motoring, self.braking = motoring, braking
        self.brake_on = float(brake_on_deg)
        self.can_brake = bool(base.braking)
        # served by the env's own compiled servo (kernels.control.serve_torque)
        self.servo, self.servo_axes = servo_arrays(motoring, braking)
        if base.action_mode == "torque" and base._has_base():
            raise ValueError(f"{type(self).__name__} commands the whole torque: it needs an env "
                             f"without torque_feedforward, torque_kp and torque_ki")
        if base.action_mode == "torque" and not (
                np.array_equal(base._servo, self.servo)
                and np.array_equal(base._axes, self.servo_axes) and self.can_brake):
            raise ValueError("in action_mode='torque' the env must serve this controller's own "
                             "tables (its control_tables) with braking=True")
        p = base.base_params
        self.speed_ratio = base.omega_scale / base.v_scale  # GR / r: rad/s of motor per m/s
        inertia = p.motor.j_m + p.load_inertia  # J_eq at the motor shaft (kg·m²)
        self.kp = 2 * zeta * omega_n * inertia
        self.ki = omega_n ** 2 * inertia
        self.ts = base.control_dt
        names = list(base.obs_fields)
        self._iv, self._iref, self._iw, self._it, self._ip = (
            names.index(n) for n in ("v", "v_ref", "omega_m", "t_e", "preview_1"))
        self._integral = np.zeros(1)

    def reset(self) -> None:
        """Clear the speed loop's integrator (call at every episode start)."""
        self._integral = np.zeros(1)

    # --- the controller ----------------------------------------------------------------------
    def torque_limits(self, omega_m: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The least and largest torque (N·m) the tables deliver at motor speed ω_m (rad/s)."""
        omega_m = np.ascontiguousarray(omega_m, dtype=float).reshape(-1)
        bottom, top = np.zeros_like(omega_m), np.zeros_like(omega_m)
        servo_limits_many(self.servo, self.servo_axes, omega_m, self.can_brake, bottom, top)
        return bottom, top

    def command(self, torque: np.ndarray, omega_m: np.ndarray):
        """θ_on (deg) and i_ref (A, negative = braking) for torque commands (N·m, clipped to
        :meth:`torque_limits`) at motor speeds ω_m (rad/s), by the env's compiled servo
        (:func:`ev_srm_env.kernels.control.serve_torque`)."""
        torque = np.ascontiguousarray(torque, dtype=float).reshape(-1)
        omega_m = np.ascontiguousarray(omega_m, dtype=float).reshape(-1)
        phys = np.zeros((torque.size, L.N_PHYSICAL))
        serve_torques(self.servo, self.servo_axes, torque, omega_m, self.can_brake,
                      self.brake_on, phys)
        return phys[:, L.A_THETA_ON], phys[:, L.A_I_REF]

    def predict(self, observation, state=None, episode_start=None, deterministic: bool = True):
        """SB3's signature: ``observation`` of shape (obs,) or (n_envs, obs); ``state`` the
        integrators (N·m) returned by the previous call, or ``None`` to use the policy's own;
        ``episode_start`` flags the envs whose integrator restarts. Returns ``(action, state)``.
        The policy is deterministic (``deterministic`` is accepted for the signature)."""
        single = np.ndim(observation) == 1
        torque, omega, integral = self.speed_loop(observation, state, episode_start)
        torque = self.shape_torque(np.atleast_2d(np.asarray(observation, dtype=float)), torque,
                                   omega)
        actions = self.torque_action(torque, omega)
        return (actions[0] if single else actions), integral

    def shape_torque(self, obs: np.ndarray, torque: np.ndarray, omega_m: np.ndarray):
        """The command served for the speed loop's ``torque`` (N·m) at motor speeds ω_m
        (rad/s), rows of ``obs`` (n_envs, obs): the speed loop's own here; a subclass may
        compensate it (:class:`RippleCompensatedPolicy`)."""
        return torque

    def speed_loop(self, observation, state=None, episode_start=None):
        """The PI speed loop alone: the torque commands (N·m, within :meth:`torque_limits`),
        motor speeds ω_m (rad/s) and integrators (N·m) of ``observation``, shape (obs,) or
        (n_envs, obs), as arrays of shape (n_envs,). ``state`` and ``episode_start`` as in
        :meth:`predict`."""
        obs = np.asarray(observation, dtype=float)
        obs = np.atleast_2d(obs)
        if obs.ndim != 2 or obs.shape[1] != len(self.env.obs_fields):
            raise ValueError(f"observation must have shape ({len(self.env.obs_fields)},) or "
                             f"(n_envs, {len(self.env.obs_fields)}), got {np.shape(observation)}")
        n = obs.shape[0]
        integral = np.array(self._integral if state is None else state, dtype=float).reshape(-1)
        if integral.size != n:
            integral = np.zeros(n)
        if episode_start is not None:
            integral[np.asarray(episode_start, dtype=bool).reshape(-1)] = 0.0
        v = obs[:, self._iv] * self.env.v_scale
        v_ref = obs[:, self._iref] * self.env.v_scale
        if self.preview:  # the setpoint leans towards the reference ahead
            v_ref = (1 - self.preview) * v_ref + self.preview * obs[:, self._ip] * self.env.v_scale
        omega = obs[:, self._iw] * self.env.omega_scale
        error = (v_ref - v) * self.speed_ratio
        bottom, top = self.loop_limits(omega)
        ff = self.feedforward(obs)
        raw = self.kp * error + integral + ff
        # driven backwards against a forward reference: no current, integrator held
        rollback = (v < -ROLLBACK_SPEED) & (v_ref >= 0) & (obs[:, self._it] < 0)
        frozen = ((raw > top) & (error > 0)) | ((raw < bottom) & (error < 0)) | rollback
        integral = np.clip(np.where(frozen, integral, integral + self.ki * self.ts * error),
                           bottom - ff, top - ff)
        torque = np.where(rollback, 0.0, np.clip(self.kp * error + integral + ff, bottom, top))
        self._integral = integral
        return torque, omega, integral.copy()

    def loop_limits(self, omega_m: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The limits (N·m) of the speed loop's torque and of its anti-windup at motor speeds
        ω_m (rad/s): :meth:`torque_limits` here; a subclass that serves the command otherwise
        limits it otherwise (:class:`ShiftAdaptivePolicy`)."""
        return self.torque_limits(omega_m)

    def feedforward(self, obs: np.ndarray) -> np.ndarray:
        """A torque feed-forward (N·m) per row of ``obs`` (n_envs, obs), added to the PI's
        output: none for the paper's controllers."""
        return np.zeros(obs.shape[0])

    def torque_action(self, torque, omega_m) -> np.ndarray:
        """The env's actions, shape (n, 2), that serve torque commands (N·m, clipped to
        :meth:`torque_limits`) at motor speeds ω_m (rad/s), arrays of shape (n,): θ_on and
        i_ref from the tables (:meth:`command`)."""
        torque, omega_m = np.asarray(torque, dtype=float), np.asarray(omega_m, dtype=float)
        if torque.ndim != 1 or torque.shape != omega_m.shape:
            raise ValueError(f"torque and omega_m must be 1-D arrays of one shape, got "
                             f"{torque.shape} and {omega_m.shape}")
        if self.env.action_mode == "torque":  # the env's servo serves the same tables
            bottom, top = self.torque_limits(omega_m)
            return self.env.torque_to_action(np.clip(torque, bottom, top))
        theta_on, i_ref = self.command(torque, omega_m)
        return self.env.physical_to_action(theta_on, i_ref)

    def __call__(self, observation):
        """The action alone (for harnesses that take a callable)."""
        return self.predict(observation)[0]


def _check_tables(env, tables: ControlTables) -> None:
    """Tables built for another motor, converter or dt would command the wrong currents."""
    check_control_tables(env.unwrapped.plant, tables)


class FixedAnglePolicy(_SpeedPIPolicy):
    """The paper's normal controller: PI speed control, θ_on = 1°, θ_off = 16° (single-phase
    excitation), i_ref from the static torque-to-current curve of those angles. Needs an env
    made with ``theta_off_deg=16`` (:attr:`env_kwargs`); ``tables`` default to the shipped ones
    of the env's preset."""

    env_kwargs = {"theta_off_deg": FIXED_ANGLES_DEG[1], "braking": True}

    def __init__(self, env, tables: ControlTables | None = None, omega_n: float = 10.0,
                 zeta: float = 1.0, preview: float = 0.0):
        tables = load_control_tables(plant=env.unwrapped.plant) if tables is None else tables
        _check_tables(env, tables)
        if abs(env.unwrapped.theta_off - FIXED_ANGLES_DEG[1]) > 1e-9:
            raise ValueError(f"FixedAnglePolicy needs an env with theta_off_deg="
                             f"{FIXED_ANGLES_DEG[1]}, got {env.unwrapped.theta_off}")
        cmd = tables.lut.torque_cmd
        super().__init__(env, _static(select_turn_on(tables.fixed, cmd)),
                         _static(braking_table(tables.fixed_brake, cmd)),
                         FIXED_ANGLES_DEG[0], omega_n, zeta, preview)


class LookupTablePolicy(_SpeedPIPolicy):
    """The paper's proposed controller: PI speed control, θ_off = 25° (multi-phase excitation),
    θ_on and i_ref from the look-up table indexed by torque command and motor speed. Needs an
    env made with ``theta_off_deg=25`` (the default; :attr:`env_kwargs`). In an env with
    ``action_mode="torque"`` (and ``braking=True``) it sends its torque command and the env
    serves it from the same tables."""

    env_kwargs = {"theta_off_deg": PROPOSED_THETA_OFF_DEG, "braking": True}

    def __init__(self, env, tables: ControlTables | None = None, omega_n: float = 10.0,
                 zeta: float = 1.0, preview: float = 0.0):
        tables = load_control_tables(plant=env.unwrapped.plant) if tables is None else tables
        _check_tables(env, tables)
        if abs(env.unwrapped.theta_off - tables.proposed.theta_off_deg) > 1e-9:
            raise ValueError(f"LookupTablePolicy needs an env with theta_off_deg="
                             f"{tables.proposed.theta_off_deg}, got {env.unwrapped.theta_off}")
        super().__init__(env, tables.lut,
                         braking_table(tables.proposed_brake, tables.lut.torque_cmd),
                         BRAKE_THETA_ON_DEG, omega_n, zeta, preview, torque_mode=True)


class PreviewLookupTablePolicy(LookupTablePolicy):
    """The look-up-table controller with a reference preview in its speed loop's setpoint
    (``preview`` weight, see the module docstring): a stronger classical baseline than the
    paper's. Its default weight was chosen on the validation split
    (``python scripts/tune_baselines.py``, :data:`TUNED`)."""

    def __init__(self, env, tables: ControlTables | None = None, omega_n: float | None = None,
                 zeta: float = 1.0, preview: float | None = None):
        tuned = TUNED["lut_preview"]
        super().__init__(env, tables, tuned["omega_n"] if omega_n is None else omega_n, zeta,
                         tuned["preview"] if preview is None else preview)


TUNED: dict[str, dict[str, float]] = {
    "lut_preview": {"omega_n": 15.0, "preview": 0.2},
    "lut_2dof": {"omega_n": 25.0, "preview": 0.0, "k_ff": 1.0, "horizon": 0.01},
    "lut_ffp": {"omega_n": 25.0, "horizon": 0.03},
    "lut_2dof_rc": {"omega_n": 25.0, "zeta": 1.0},
    "lut_2dof_sa": {"omega_n": 15.0, "zeta": 6.0, "tau": 0.005, "kappa": 0.3, "t_min": 0.2},
    "lut_ffpi_sa": {"omega_n": 15.0, "zeta": 4.0}}
"""The settings of the stronger classical baselines, chosen on the validation split by
``python scripts/tune_baselines.py`` (``results/baseline_tuning.md``; ``lut_2dof_rc``'s with
``--only lut_2dof_rc``, ``results/tuning_lut_2dof_rc/``: its feed-forward is ``lut_2dof``'s;
``lut_2dof_sa``'s with ``--only lut_2dof_sa``, ``results/tuning_lut_2dof_sa/``: its shift
detector, then its own speed loop). ``lut_ffpi_sa``'s with ``--only lut_ffpi_sa``
(``results/tuning_lut_ffpi_sa/``): its PI's ω_n and ζ, with ``lut_2dof``'s horizon and
``lut_2dof_sa``'s shift detector.
``horizon`` (s) is the feed-forward's: the reference's slope is taken over it
(:func:`ff_preview`)."""

PREVIEW_S = (0.1, 0.2, 0.3)
"""The env's default preview times (s), ``EVSRMEnv(preview_s=...)``."""


def ff_preview(horizon: float) -> tuple[float, float, float]:
    """The env's ``preview_s`` for a feed-forward of slope horizon ``horizon`` (s): the env's
    feed-forward (:func:`ev_srm_env.kernels.control.feedforward_torque`) takes the reference's
    slope over the first preview time, so ``horizon`` replaces it and the other two stay
    :data:`PREVIEW_S`'s. The horizon trades the slope's lead against its smoothing: a speed loop
    acting every 5 ms needs the acceleration of the next few periods, not the mean of the next
    twenty (on the validation cycles 0.01 s leaves a quarter of 0.1 s's RMSE)."""
    horizon = V.number("horizon", horizon, lo=0.0, lo_open=True, hi=PREVIEW_S[1], hi_open=True,
                       unit="s")
    return (horizon, *PREVIEW_S[1:])


def _has_preview(env, horizon: float) -> bool:
    """Whether ``env`` was made with the preview times of :func:`ff_preview` (``horizon``)."""
    return tuple(env.unwrapped.preview.tolist()) == ff_preview(horizon)


def _check_preview(name: str, env, horizon: float) -> None:
    """ValueError unless ``env`` (or None) was made with :func:`ff_preview` (``horizon``)."""
    if env is not None and not _has_preview(env, horizon):
        raise ValueError(f"{name} with a feed-forward horizon of {horizon:g} s needs an env made "
                         f"with preview_s={ff_preview(horizon)}, got preview_s="
                         f"{tuple(env.unwrapped.preview.tolist())}")


class TwoDofPolicy(LookupTablePolicy):
    """A two-degree-of-freedom speed controller served by the look-up table: a model-based
    torque feed-forward from the reference plus the PI on the error (the module docstring's
    speed loop, with its anti-windup acting on the sum).

    The feed-forward inverts the drivetrain and eq 6 along the reference, with the nominal
    parameters of the env's plant (it knows neither the randomised mass nor the wind), in the
    env's own compiled :func:`ev_srm_env.kernels.control.feedforward_torque`:

    T_ff = k_ff·J_eq·(GR/r)·a_ref + (b_m + K)·ω_ref
           + (r/GR)·[b_a·V/r² + ½ρC_DA_f·V² + m·g·sin φ + (m·g·(C_0 + C_1·V²) + F_load)·[V > 0]]

    with V = v_ref, ω_ref = GR·V/r, J_eq = J_m + K_m·m·r²/GR² (eqs 1, 6, 9–11, 14 at a rigid
    shaft), the grade φ and the extra load F_load as observed (measured disturbances), and
    a_ref the reference's slope over the first preview horizon t_p:
    (v_ref(t + t_p) − v_ref(t))/t_p, read from the observation. A step in the reference thus
    asks for its acceleration t_p ahead, which the limits of the tables clip. ``preview`` blends
    the setpoint as in :class:`LookupTablePolicy`. Defaults (k_ff, preview, ω_n) were chosen on
    the validation split (``python scripts/tune_baselines.py``, :data:`TUNED`).

    ``horizon`` t_p (s) is the env's first preview time (``preview_s[0]``, see
    :func:`ff_preview`), so the env must be made with the instance's :attr:`env_kwargs`."""

    env_kwargs = {**LookupTablePolicy.env_kwargs,
                  "preview_s": ff_preview(TUNED["lut_2dof"]["horizon"])}
    """The env arguments of the tuned controller: θ_off, braking and the preview times (an
    instance's hold its own horizon)."""

    def __init__(self, env, tables: ControlTables | None = None, omega_n: float | None = None,
                 zeta: float = 1.0, preview: float | None = None, k_ff: float | None = None,
                 horizon: float | None = None):
        tuned = TUNED["lut_2dof"]
        self.horizon = float(tuned["horizon"] if horizon is None else horizon)
        self.env_kwargs = {**LookupTablePolicy.env_kwargs, "preview_s": ff_preview(self.horizon)}
        _check_preview(type(self).__name__, env, self.horizon)
        super().__init__(env, tables, tuned["omega_n"] if omega_n is None else omega_n, zeta,
                         tuned["preview"] if preview is None else preview)
        k_ff = tuned["k_ff"] if k_ff is None else k_ff
        if not (math.isfinite(k_ff) and 0.0 <= k_ff <= 2.0):
            raise ValueError(f"k_ff must be in [0, 2], got {k_ff!r}")
        self.k_ff = float(k_ff)
        self._ig, self._il = (self.env.obs_fields.index(n) for n in ("grade", "f_load"))

    def feedforward(self, obs: np.ndarray) -> np.ndarray:
        """T_ff (N·m) of the class docstring for each row of ``obs``: the env's own
        :func:`ev_srm_env.kernels.control.feedforward_torque` (``EVSRM-v1`` observes it)."""
        vs = self.env.v_scale
        out = np.zeros(obs.shape[0])
        feedforward_torques(self.env._k, self.k_ff, np.ascontiguousarray(obs[:, self._iref] * vs),
                            np.ascontiguousarray(obs[:, self._ip] * vs),
                            np.ascontiguousarray(obs[:, self._ig] * 0.1),
                            np.ascontiguousarray(obs[:, self._il] * 100.0), out)
        return out


class RippleCompensatedPolicy(TwoDofPolicy):
    """The 2-DOF controller with the period-mean torque ripple compensated from the measured rotor
    angle (:mod:`ev_srm_env.ripple`, fitted by :mod:`agents.ripple`): its torque command T* becomes
    T* − δ(φ, ω, T*), δ the deviation that the fitted map predicts for a period starting at stroke
    phase φ at motor speed ω. A classical controller with one more measurement, the rotor angle
    every SRM drive has for its commutation: it needs an env with ``obs_version=2``
    (:attr:`env_kwargs`), whose observation carries it. Its feed-forward is the 2-DOF controller's;
    its bandwidth ω_n was tuned with the compensation on (:data:`TUNED`: 25 rad/s again, the copper
    limit ruling out 40 rad/s's ×0.992 of its RMSE) and its damping ζ kept at 1 (every larger ζ that
    tracks better spends more copper than the LUT over the validation split, on the random profiles,
    where nothing detects an angle shift); ``ripple`` defaults to the shipped map
    (:func:`ev_srm_env.ripple.load_ripple_map`), checked against the env's plant."""

    env_kwargs = {**TwoDofPolicy.env_kwargs, "obs_version": 2}
    """The 2-DOF controller's env arguments with the rotor angle observed."""

    def __init__(self, env, tables: ControlTables | None = None, ripple=None, **setting):
        from ev_srm_env.ripple import load_ripple_map

        for key in ("omega_n", "zeta"):
            setting.setdefault(key, TUNED["lut_2dof_rc"][key])
        if env.unwrapped.obs_version != 2:
            raise ValueError(f"RippleCompensatedPolicy reads the rotor angle: it needs an env "
                             f"made with obs_version=2, got {env.unwrapped.obs_version}")
        super().__init__(env, tables, **setting)
        self.env_kwargs = {**self.env_kwargs, "obs_version": 2}
        self.ripple = (load_ripple_map() if ripple is None else ripple).check(env)
        self._isin, self._icos = (self.env.obs_fields.index(n)
                                  for n in ("angle_sin", "angle_cos"))

    def shape_torque(self, obs: np.ndarray, torque: np.ndarray, omega_m: np.ndarray):
        """T* − δ(φ, ω, T*), φ the stroke phase of the observed rotor angle."""
        phase = np.arctan2(obs[:, self._isin], obs[:, self._icos]) % (2.0 * math.pi)
        return torque - self.ripple.deviation(phase, omega_m, torque)


class ShiftAdaptivePolicy(RippleCompensatedPolicy):
    """The ripple-compensated 2-DOF controller that detects an angle shift and serves through the
    other window while it lasts: sign-adaptive control of the torque gain.

    A shift δ of the position sensor (the converter sees θ − δ, ``paper_braking`` and the
    ``shift`` randomisation) moves every window the tables choose by δ. As δ grows towards half
    the 60° period, the motoring window [θ_on, 25°) moves into the falling-inductance half and
    its torque falls and then opposes the command, while the mirrored braking window [35°, 60° −
    θ_on) moves into the rising half and motors (:func:`agents.bound.torque_envelope`: at δ =
    20° and 300 rpm the motoring window gives at most 0.08 N·m, the braking one 2.87 N·m; at
    δ = 30° −0.17 and 0.62 N·m). A controller that keeps commanding the motoring window then
    brakes harder the harder it tries, and stops the vehicle (the rollback supervision only
    keeps it from reversing).

    The controller estimates the sign of the drive's torque gain k = T_e/T* from the torque the
    last period delivered (``t_e`` of the observation) and the one it commanded there, by least
    squares with exponential forgetting over ``tau`` (s):

        g ← (1 − α)·g + α·T*·T_e,   q ← (1 − α)·q + α·T*²,   α = 1 − exp(−T_s/tau),

    k̂ = g/q. When k̂ < −``kappa`` with q > ``t_min``² (a command large enough to judge), the
    gain has changed sign: the controller turns to the other window (it serves −T*, so a positive
    torque goes to the braking window and a negative one to the motoring window) and restarts
    the estimate; the same test turns it back when the shift ends. While turned it does not
    compensate the ripple (the map was fitted on the normal windows), and its speed loop's limits
    and anti-windup are the tables' mirrored, [−top, −bottom], the torque wanted that the other
    window can be asked for. Otherwise its feed-forward is the 2-DOF controller's, and its speed
    loop, acting on the torque wanted, its own: tuned with the detection on (:data:`TUNED`:
    ω_n = 15 rad/s and ζ = 6: K_p = 2ζω_n·J is 3.6 × ``lut_2dof_rc``'s at 25 rad/s and ζ = 1, K_i =
    ω_n²·J 0.36 × its), which the detection makes affordable on the random profiles. Without a
    shift the estimate stays near 1 and the controller is :class:`RippleCompensatedPolicy` with
    that speed loop exactly. It needs an env with ``braking=True`` (the other window). While the
    rollback supervision holds the command at zero the estimate learns nothing (q decays); the
    next period with a command resumes it. Its settings were chosen on the validation split
    (:data:`TUNED`)."""

    def __init__(self, env, tables: ControlTables | None = None, ripple=None,
                 tau: float | None = None, kappa: float | None = None,
                 t_min: float | None = None, **setting):
        tuned = TUNED["lut_2dof_sa"]
        for key in ("omega_n", "zeta"):
            setting.setdefault(key, tuned[key])
        super().__init__(env, tables, ripple, **setting)
        if not self.can_brake:
            raise ValueError("ShiftAdaptivePolicy turns to the braking window: it needs an env "
                             "made with braking=True")
        self.tau = V.number("tau", tuned["tau"] if tau is None else tau, lo=0.0, lo_open=True,
                            unit="s")
        self.kappa = V.number("kappa", tuned["kappa"] if kappa is None else kappa, lo=0.0,
                              lo_open=True, hi=1.0)
        self.t_min = V.number("t_min", tuned["t_min"] if t_min is None else t_min, lo=0.0,
                              lo_open=True, unit="N·m")
        self.alpha = 1.0 - math.exp(-self.ts / self.tau)
        self._restart(1)

    def _restart(self, n: int, rows=None) -> None:
        """Clear the estimate and the turn of ``rows`` (all if None) of ``n`` envs."""
        if rows is None or getattr(self, "turned", np.zeros(0)).size != n:
            self.turned = np.zeros(n, dtype=bool)
            self._g, self._q, self._last = np.zeros(n), np.zeros(n), np.zeros(n)
            return
        self.turned[rows] = False
        self._g[rows] = self._q[rows] = self._last[rows] = 0.0

    def reset(self) -> None:
        """Clear the integrator, the estimate and the turn (call at every episode start)."""
        super().reset()
        self._restart(1)

    def loop_limits(self, omega_m: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The tables' limits, mirrored for the envs whose window is turned."""
        bottom, top = self.torque_limits(omega_m)
        turned = self.turned if self.turned.size == bottom.size else np.zeros(bottom.size, bool)
        return np.where(turned, -top, bottom), np.where(turned, -bottom, top)

    def predict(self, observation, state=None, episode_start=None, deterministic: bool = True):
        """As :meth:`RippleCompensatedPolicy.predict`, the window turned while a shift lasts."""
        obs = np.atleast_2d(np.asarray(observation, dtype=float))
        n = obs.shape[0]
        if self.turned.size != n:
            self._restart(n)
        if episode_start is not None:
            self._restart(n, np.asarray(episode_start, dtype=bool).reshape(-1))
        t_e = obs[:, self._it] * self.env.t_scale  # the torque the last period delivered (N·m)
        a = self.alpha
        self._g = (1.0 - a) * self._g + a * self._last * t_e
        self._q = (1.0 - a) * self._q + a * self._last ** 2
        turn = (self._q > self.t_min ** 2) & (self._g < -self.kappa * self._q)
        self.turned = self.turned ^ turn
        self._g[turn] = self._q[turn] = 0.0
        torque, omega, integral = self.speed_loop(obs, state, episode_start)
        torque = np.where(self.turned, torque, self.shape_torque(obs, torque, omega))
        bottom, top = self.torque_limits(omega)
        served = np.clip(np.where(self.turned, -torque, torque), bottom, top)
        self._last = np.where(self.turned, -served, served)  # the torque wanted of the period
        actions = self.torque_action(served, omega)
        return (actions[0] if np.ndim(observation) == 1 else actions), integral


def ffp_gain(omega_n: float, params: PlantParams | None = None, zeta: float = 1.0) -> float:
    """The proportional gain (N·m per m/s) of :class:`FeedforwardPPolicy` for the speed-loop
    bandwidth ``omega_n`` (rad/s): 2·ζ·ω_n·J_eq·GR/r (ζ = ``zeta``, 1 by default), with
    J_eq = J_m + k_m·m·(r/GR)² the inertia (kg·m²) seen at the motor shaft (eqs 9–11) of
    ``params`` (``EVSRM-v1``'s, ``paper_1hp_8_6``, if None)."""
    omega_n = V.number("omega_n", omega_n, lo=0.0, lo_open=True, unit="rad/s")
    zeta = V.number("zeta", zeta, lo=0.0, lo_open=True)
    return round(2.0 * zeta * omega_n * _inertia_gain(params), 1)


def _inertia_gain(params: PlantParams | None) -> float:
    """J_eq·GR/r (N·m per m/s², the motor torque per vehicle acceleration) of ``params``
    (``EVSRM-v1``'s, ``paper_1hp_8_6``, if None), J_eq = J_m + k_m·m·(r/GR)² at the motor
    shaft (eqs 9–11)."""
    p = get_preset("paper_1hp_8_6") if params is None else params
    return (p.motor.j_m + p.load_inertia) * p.drivetrain.gear_ratio / p.vehicle.r_wheel


FFP_KP = ffp_gain(TUNED["lut_ffp"]["omega_n"])
"""N·m per m/s: the proportional gain of the tuned :class:`FeedforwardPPolicy`."""


class FeedforwardPPolicy:
    """The torque interface's base alone: the env serves the nominal model's feed-forward torque
    plus K_p·(v_ref − v), K_p = :func:`ffp_gain` (ω_n), with the rollback supervision, through
    the look-up table (``EVSRMEnv(action_mode="torque", torque_feedforward=True,
    torque_kp=K_p)``), and the policy adds nothing. A classical controller (the 2-DOF one
    without its integrator), and the point a residual agent in that env starts from.

    ``omega_n`` (rad/s) and the feed-forward's ``horizon`` (s, :func:`ff_preview`) default to
    the ones tuned on the validation split (:data:`TUNED`); the env must be made with the
    instance's :attr:`env_kwargs` (``env=None`` skips the check, for the harness, which makes
    the env from them)."""

    env_kwargs = {"theta_off_deg": PROPOSED_THETA_OFF_DEG, "braking": True,
                  "action_mode": "torque", "torque_feedforward": True,
                  "torque_kp": FFP_KP, "preview_s": ff_preview(TUNED["lut_ffp"]["horizon"]),
                  "torque_ki": 0.0, "torque_shift_adaptive": False}
    """The env arguments of the tuned controller (an instance's hold its own ``torque_kp`` and
    ``preview_s``)."""

    tuned_key = "lut_ffp"

    def __init__(self, env=None, omega_n: float | None = None, horizon: float | None = None):
        tuned = TUNED[self.tuned_key]
        self.omega_n = V.number("omega_n", tuned["omega_n"] if omega_n is None else omega_n,
                                lo=0.0, lo_open=True, unit="rad/s")
        self.horizon = V.number("horizon", tuned["horizon"] if horizon is None else horizon,
                                lo=0.0, lo_open=True, unit="s")
        self.env_kwargs = {**type(self).env_kwargs, **self._gains(),
                           "preview_s": ff_preview(self.horizon)}
        if env is None:
            return
        base = env.unwrapped
        names = {"theta_off_deg": "theta_off", "preview_s": "preview"}
        got = {k: getattr(base, names.get(k, k)) for k in self.env_kwargs}
        got["preview_s"] = tuple(got["preview_s"].tolist())
        if got != self.env_kwargs:
            raise ValueError(f"{type(self).__name__} needs an env with {self.env_kwargs}, got "
                             f"{got}")

    def _gains(self) -> dict:
        """The env's gains for :attr:`omega_n`."""
        return {"torque_kp": ffp_gain(self.omega_n)}

    def reset(self) -> None:
        """Nothing to reset: the base is the env's."""

    def predict(self, observation, state=None, episode_start=None, deterministic: bool = True):
        """SB3's signature: a zero correction, shape (1,) or (n_envs, 1)."""
        obs = np.asarray(observation)
        return np.zeros(obs.shape[:-1] + (1,), dtype=np.float32), state


def ffpi_gain(omega_n: float, params: PlantParams | None = None) -> float:
    """The integral gain (N·m per m) of :class:`FeedforwardPIPolicy` for the speed-loop bandwidth
    ``omega_n`` (rad/s): ω_n²·J_eq·GR/r, the 2-DOF speed loop's K_i = ω_n²·J_eq (module
    docstring; the damping ζ sets K_p only) in the env's vehicle-speed units, J_eq as in
    :func:`ffp_gain`."""
    omega_n = V.number("omega_n", omega_n, lo=0.0, lo_open=True, unit="rad/s")
    return round(omega_n ** 2 * _inertia_gain(params), 1)


class FeedforwardPIPolicy(FeedforwardPPolicy):
    """The torque interface's two-degree-of-freedom base alone: the env serves the nominal model's
    feed-forward torque plus the PI speed loop K_p·e + K_i·∫e (e = v_ref − v, with the
    anti-windup of :class:`TwoDofPolicy`; K_p = :func:`ffp_gain`, K_i = :func:`ffpi_gain` of ω_n
    and the damping ζ), with the rollback supervision and the shift adaptation of
    :class:`ShiftAdaptivePolicy` (``EVSRMEnv(action_mode="torque", torque_feedforward=True,
    torque_kp=K_p, torque_ki=K_i, torque_shift_adaptive=True)``), through the look-up table; the
    policy adds nothing. It is ``lut_2dof_sa``'s structure without the ripple compensation, with
    gains of its own (tuned for it: ζ = 4 where ``lut_2dof_sa`` has 6, the same ω_n), computed in
    the env (from the true state rather than the float32 observation), and the point a residual
    agent in that env starts from (runs 17–18; the shipped agent's env adds ``torque_ripple``, so
    that its base is ``lut_2dof_sa``). ``omega_n`` and ``zeta`` default to :data:`TUNED`'s (ω_n = 15
    rad/s, ζ = 4: K_p as ``lut_ffp`` at 60 rad/s, the PI's zero at 1.9 rad/s), the feed-forward's
    ``horizon`` to ``lut_2dof``'s."""

    env_kwargs = {**FeedforwardPPolicy.env_kwargs,
                  "torque_kp": ffp_gain(TUNED["lut_ffpi_sa"]["omega_n"],
                                        zeta=TUNED["lut_ffpi_sa"]["zeta"]),
                  "torque_ki": ffpi_gain(TUNED["lut_ffpi_sa"]["omega_n"]),
                  "torque_shift_adaptive": True,
                  "preview_s": ff_preview(TUNED["lut_2dof"]["horizon"])}
    """The env arguments of the controller (an instance's hold its own gains and horizon)."""
    tuned_key = "lut_ffpi_sa"

    def __init__(self, env=None, omega_n: float | None = None, horizon: float | None = None,
                 zeta: float | None = None):
        tuned = TUNED[self.tuned_key]
        self.zeta = V.number("zeta", tuned["zeta"] if zeta is None else zeta, lo=0.0,
                             lo_open=True)
        super().__init__(env, omega_n, TUNED["lut_2dof"]["horizon"] if horizon is None
                         else horizon)

    def _gains(self) -> dict:
        return {"torque_kp": ffp_gain(self.omega_n, zeta=self.zeta),
                "torque_ki": ffpi_gain(self.omega_n)}


class Baseline(Protocol):
    """A controller class of :data:`BASELINES`: ``cls(env)`` makes one for ``env``, which must be
    made with the env arguments ``cls.env_kwargs``; the table-served ones take ``tables=`` too
    (the control tables of the env's plant)."""

    env_kwargs: dict

    def __call__(self, env: Any, /) -> Any: ...


BASELINES: dict[str, Baseline] = {
    "fixed": FixedAnglePolicy, "lut": LookupTablePolicy,
    "lut_preview": PreviewLookupTablePolicy, "lut_2dof": TwoDofPolicy,
    "lut_ffp": FeedforwardPPolicy, "lut_2dof_rc": RippleCompensatedPolicy,
    "lut_2dof_sa": ShiftAdaptivePolicy, "lut_ffpi_sa": FeedforwardPIPolicy}
"""The controllers by name: the paper's normal (fixed-angle) and proposed (look-up table), and
the stronger classical baselines built on the latter (preview; feed-forward + PI;
feed-forward + P in the env's torque interface; the 2-DOF one with the torque ripple
compensated from the rotor angle; that one with an angle shift detected and served through the
other window; feed-forward + PI with that detection in the env's torque interface)."""


def make_baseline(name: str, env=None, **setting):
    """The baseline ``name`` of :data:`BASELINES` with ``setting`` (e.g. ``omega_n=40``) for the
    harness. ``lut_ffp``'s and ``lut_ffpi_sa``'s gains are env arguments, so they are made
    without an env (the harness makes one from their :attr:`~FeedforwardPPolicy.env_kwargs`);
    the others read ``env`` (by
    default, or when its preview times are not the ``lut_2dof`` setting's, the one
    :func:`agents.evaluate.make_env` makes for ``name``)."""
    if name not in BASELINES:
        raise ValueError(f"unknown baseline {name!r}; use one of {sorted(BASELINES)}")
    cls = BASELINES[name]
    if isinstance(cls, type) and issubclass(cls, FeedforwardPPolicy):  # gains: env arguments
        return cls(None, **setting)
    needs: dict[str, Any] = {}
    if name in ("lut_2dof", "lut_2dof_rc", "lut_2dof_sa"):  # the feed-forward's horizon
        horizon = setting.get("horizon", TUNED["lut_2dof"]["horizon"])
        if env is not None and not _has_preview(env, horizon):
            env = None
        needs["preview_s"] = ff_preview(horizon)
    if env is None:
        from agents.evaluate import make_env

        env = make_env(name, **needs)
    return BASELINES[name](env, **setting)


CLASSICAL = ("fixed", "lut", "lut_preview", "lut_2dof", "lut_ffp", "lut_2dof_rc", "lut_2dof_sa",
             "lut_ffpi_sa")
"""The classical controllers an agent is compared with (the best per scenario, by speed RMSE).
The paper's fixed-angle controller is far behind on the cycles but was the best of the others
on the random test profiles: under an angle shift its short window [1°, 16°) brakes far less
than θ_off = 25°'s (at 20°, 300 rpm and 4 A: −0.17 against −1.77 N·m for [−5°, 25°)), so the
vehicle slows less, and it never faulted there. The shift-adaptive controller turns to the
window that motors instead."""
