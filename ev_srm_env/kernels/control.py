"""One control period of ``EVSRM-v0`` compiled: action → commands → plant → observation, reward.

:func:`control_step` is the env's step for one vehicle, with the physics in
:func:`.plant.step_plant`: it clips and maps the normalised action to θ_on, θ_off and i_ref
(mirroring the window into the falling-inductance half for a negative i_ref), or serves a
torque command from the look-up tables (:func:`serve_torque`, the torque mode), applies the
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
    A_T_CMD,
    A_THETA_OFF,
    A_THETA_ON,
    C_F_LOAD,
    C_FAULTS,
    C_GRADE,
    C_HOLD,
    C_I_REF,
    C_OFFSET,
    C_THETA_OFF,
    C_THETA_ON,
    E_BASE_INT,
    E_DISTANCE,
    E_ERR_INT,
    E_MAX_STEPS,
    E_SA_G,
    E_SA_LAST,
    E_SA_Q,
    E_SA_TURNED,
    E_STEP,
    E_V_FAULT,
    FAULT_BACKWARDS,
    FAULT_NONE,
    FAULT_OVERSPEED,
    FAULT_PENALTY_STEPS,
    K_A_SCALE,
    K_BRAKE_ON,
    K_BRAKING,
    K_CONTROL_DT,
    K_FF_AERO,
    K_FF_AXLE,
    K_FF_C0,
    K_FF_C1,
    K_FF_INERTIA,
    K_FF_LEVER,
    K_FF_MG,
    K_FF_PREVIEW,
    K_FF_VISCOUS,
    K_I_MAX,
    K_INT_DECAY,
    K_N_ACT,
    K_N_EXTRA,
    K_OBS_LIMIT,
    K_OFF,
    K_OFF_HI,
    K_OFF_LO,
    K_OMEGA_SCALE,
    K_ON_HI,
    K_ON_LO,
    K_PERIOD_DEG,
    K_RIPPLE,
    K_RIPPLE_COEF,
    K_RIPPLE_T_MAX,
    K_RIPPLE_W_MAX,
    K_SA_ALPHA,
    K_SA_KAPPA,
    K_SA_T_MIN,
    K_STANDSTILL_OFF,
    K_STROKE,
    K_T_CMD_MAX,
    K_T_SCALE,
    K_TORQUE,
    K_TORQUE_FF,
    K_TORQUE_KI,
    K_TORQUE_KP,
    K_V_SCALE,
    K_W_ACTION_SQ,
    K_W_CHANGE,
    K_W_ERROR_LOG,
    K_W_ERROR_SQ,
    K_W_I_RMS,
    K_W_RIPPLE,
    N_RIPPLE_COEF,
    RIPPLE_HARMONICS,
    RIPPLE_OMEGA_S,
    RIPPLE_T_MIN,
    S_ACCEL,
    S_F_LOAD,
    S_FAULTS,
    S_GRADE,
    S_OFFSET,
    S_PREVIEW,
    S_V_REF,
    SV_BRAKE_I_REF,
    SV_BRAKE_TORQUE,
    SV_I_REF,
    SV_THETA_ON,
    SV_TORQUE,
    TR_PHASE,
    X_OMEGA,
    X_PSI,
    X_THETA,
    X_V,
    Y_DIST,
    Y_I_RMS,
    Y_T_MAX,
    Y_T_MEAN,
    Y_T_MIN,
)
from .plant import step_plant

DEG = math.pi / 180
ERROR_LOG_SCALE = 1e-3
"""m/s: the speed error at which the ``error_log`` reward term, ln(1 + |v_ref − v|/scale), is
ln 2: below it the term is nearly linear, above it logarithmic, so halving a 0.4 mm/s error
pays as much as halving a 40 mm/s one."""
ROLLBACK_SPEED = 0.01
"""m/s: below −ROLLBACK_SPEED, with a forward reference and a backward torque in the last
period, the torque mode's base commands nothing (the classical controllers' rollback
supervision, :data:`agents.baselines.ROLLBACK_SPEED`)."""


@njit(cache=True)
def _clip(value, limit):
    return min(max(value, -limit), limit)


@njit(cache=True)
def observe(x, y, sched, ep, prev, k, obs):
    """Write the observation (float32 ``obs``) of state ``x``, last outputs ``y`` (zero after a
    reset), ``sched`` (rows × N_SCHEDULE) at step ``ep[E_STEP]`` (the last row after the end),
    and the previous normalised action ``prev``. ``k`` holds the control constants. With
    ``k[K_N_EXTRA] = 3`` (``EVSRM-v1``) the reference acceleration, the leaky speed-error
    integral ``ep[E_ERR_INT]`` and the nominal feed-forward torque (:func:`feedforward_torque`)
    come before the previous action; with 5 (``obs_version=2``) also the sine and cosine of the
    measured rotor angle's phase within a stroke, 2π·(θ − offset)/stroke (θ rad, the position
    sensor reading θ less the angle shift ``sched[row, S_OFFSET]`` that the next period's
    converter sees; stroke = ``k[K_STROKE]`` rad)."""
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
    extra = int(k[K_N_EXTRA])
    if extra >= 3:
        obs[11] = _clip(sched[row, S_ACCEL] / k[K_A_SCALE], lim)
        obs[12] = _clip(ep[E_ERR_INT] / vs, lim)  # m over v_scale·1 s
        t_ff = feedforward_torque(k, 1.0, v_ref, sched[row, S_PREVIEW], sched[row, S_GRADE],
                                  sched[row, S_F_LOAD])
        obs[13] = _clip(t_ff / k[K_T_SCALE], lim)
    if extra == 5:
        phase = stroke_phase(k, x[X_THETA], sched[row, S_OFFSET])
        obs[14] = math.sin(phase)
        obs[15] = math.cos(phase)
    for j in range(prev.size):
        obs[11 + extra + j] = _clip(prev[j], lim)


@njit(cache=True)
def feedforward_torque(k, k_ff, v_ref, v_preview, grade, f_load):
    """The motor torque (N·m) the nominal model needs along the reference: eq 6 and the
    drivetrain (eqs 9–11, 14 at a rigid shaft) inverted,

    T_ff = k_ff·J_eq·(GR/r)·a + (b_m + K)·(GR/r)·V
           + (r/GR)·[b_a·V/r² + ½ρC_DA_f·V² + m·g·sin φ + (m·g·(C_0 + C_1·V²) + F_load)·[V > 0]]

    with V = ``v_ref`` (m/s), a = (``v_preview`` − V)/t_p the reference's slope over the first
    preview time (m/s at t + t_p, so a step asks for its acceleration t_p ahead), ``grade`` φ
    (rad) and ``f_load`` (N) as measured, ``k_ff`` a gain on the inertia term (1: the model's),
    and the nominal parameters in the control constants ``k`` (``K_FF_*``). No head-wind: the
    nominal V_0 is 0."""
    a = (v_preview - v_ref) / k[K_FF_PREVIEW]
    force = (k[K_FF_AXLE] * v_ref + k[K_FF_AERO] * v_ref * abs(v_ref)
             + k[K_FF_MG] * math.sin(grade))
    if v_ref > 1e-3:  # dry friction only while the reference moves (a stopped vehicle is held)
        force += k[K_FF_MG] * (k[K_FF_C0] + k[K_FF_C1] * v_ref * v_ref) + f_load
    return k_ff * k[K_FF_INERTIA] * a + k[K_FF_VISCOUS] * v_ref + k[K_FF_LEVER] * force


@njit(cache=True)
def feedforward_torques(k, k_ff, v_ref, v_preview, grade, f_load, out):
    """:func:`feedforward_torque` for arrays of one length, into ``out`` (N·m)."""
    for n in range(v_ref.size):
        out[n] = feedforward_torque(k, k_ff, v_ref[n], v_preview[n], grade[n], f_load[n])


@njit(cache=True)
def _axis_position(axes, first, n, x):
    """Fractional index of ``x`` along the increasing axis ``axes[first:first + n]``, clamped to
    [0, n − 1] (as ``np.interp(x, axis, arange(n))``)."""
    if x <= axes[first]:
        return 0.0
    if x >= axes[first + n - 1]:
        return n - 1.0
    j = 0
    while axes[first + j + 1] <= x:  # n ≤ a few dozen: a scan beats a bisection
        j += 1
    a = axes[first + j]
    return j + (x - a) / (axes[first + j + 1] - a)


@njit(cache=True)
def _bilinear(servo, m, fs, fk):
    """Bilinear interpolation of table ``servo[m]`` (speed × torque) at fractional indices."""
    n_s, n_t = servo.shape[1], servo.shape[2]
    s0 = min(int(fs), n_s - 2)
    k0 = min(int(fk), n_t - 2)
    ws, wk = fs - s0, fk - k0
    return ((1.0 - ws) * ((1.0 - wk) * servo[m, s0, k0] + wk * servo[m, s0, k0 + 1])
            + ws * ((1.0 - wk) * servo[m, s0 + 1, k0] + wk * servo[m, s0 + 1, k0 + 1]))


@njit(cache=True)
def servo_limits(servo, axes, omega_m, braking):
    """The least and largest torque (N·m) the servo tables deliver at motor speed ``omega_m``
    (rad/s): (−braking reach or 0 when ``braking`` is false, motoring reach)."""
    n_s, n_t = servo.shape[1], servo.shape[2]
    fs = _axis_position(axes, 0, n_s, abs(omega_m) * 30.0 / math.pi)
    s0 = min(int(fs), n_s - 2)
    ws = fs - s0
    top = (1.0 - ws) * servo[SV_TORQUE, s0, n_t - 1] + ws * servo[SV_TORQUE, s0 + 1, n_t - 1]
    bottom = 0.0
    if braking:
        bottom = -((1.0 - ws) * servo[SV_BRAKE_TORQUE, s0, n_t - 1]
                   + ws * servo[SV_BRAKE_TORQUE, s0 + 1, n_t - 1])
    return bottom, top


@njit(cache=True)
def serve_torque(servo, axes, t_cmd, omega_m, braking, brake_on_deg, phys):
    """Serve the torque command ``t_cmd`` (N·m) at motor speed ``omega_m`` (rad/s) from the
    servo tables (the paper's look-up table, §2.4: the least-RMS-current (θ_on, i_ref) of each
    torque and speed, from steady-state simulation). Writes θ_on (deg), i_ref (A) and the
    command, clipped to :func:`servo_limits`, into ``phys``. A negative command (``braking``)
    is served at θ_on = ``brake_on_deg`` with a negative i_ref, which the control step mirrors
    into the falling-inductance half. ``servo`` is (N_SERVO, speeds, torques) and ``axes`` the
    speeds (rpm) then the torque commands (N·m) of its axes. The θ_off is the caller's."""
    n_s, n_t = servo.shape[1], servo.shape[2]
    bottom, top = servo_limits(servo, axes, omega_m, braking)
    torque = min(max(t_cmd, bottom), top)
    fs = _axis_position(axes, 0, n_s, abs(omega_m) * 30.0 / math.pi)
    fk = _axis_position(axes, n_s, n_t, abs(torque))
    if torque < 0.0:
        phys[A_THETA_ON] = brake_on_deg
        phys[A_I_REF] = -_bilinear(servo, SV_BRAKE_I_REF, fs, fk)
    else:
        phys[A_THETA_ON] = _bilinear(servo, SV_THETA_ON, fs, fk)
        phys[A_I_REF] = _bilinear(servo, SV_I_REF, fs, fk)
    phys[A_T_CMD] = torque


@njit(cache=True)
def stroke_phase(k, theta, offset):
    """The measured rotor angle's phase within a stroke (rad, in [0, 2π)): 2π·((θ − offset) mod
    stroke)/stroke, θ the rotor position (rad), ``offset`` the angle shift the converter sees
    (rad) and stroke = ``k[K_STROKE]`` (rad)."""
    return 2.0 * math.pi * ((theta - offset) % k[K_STROKE]) / k[K_STROKE]


@njit(cache=True)
def ripple_regressors(phase, omega, torque, stroke, control_dt, out):
    """Write into ``out`` (N_RIPPLE_COEF,) the ripple model's regressors (:mod:`ev_srm_env.ripple`)
    for a period starting at stroke phase ``phase`` φ (rad) at motor speed ``omega`` ω (rad/s)
    under the command ``torque`` T* (N·m), for a stroke of ``stroke`` rad and a control period
    of ``control_dt`` T_s (s): with the period's span Δ = 2π·|ω|·T_s/stroke (rad),

        1, T*, then for h = 1…RIPPLE_HARMONICS and g ∈ (T*, T*², T*·ω/ω_s): g·S_h, g·C_h,
        S_h = [cos hφ − cos h(φ + Δ)]/(hΔ),   C_h = [sin h(φ + Δ) − sin hφ]/(hΔ),

    ω_s = RIPPLE_OMEGA_S (60 rad/s). The fit (:func:`ev_srm_env.ripple.features`) and the
    compensation (:func:`ripple_deviation`) both use these."""
    span = max(2.0 * math.pi * abs(omega) * control_dt / stroke, 1e-9)
    out[0] = 1.0
    out[1] = torque
    j = 2
    for h in range(1, RIPPLE_HARMONICS + 1):
        mean_sin = (math.cos(h * phase) - math.cos(h * (phase + span))) / (h * span)
        mean_cos = (math.sin(h * (phase + span)) - math.sin(h * phase)) / (h * span)
        for n in range(3):
            g = torque if n == 0 else (torque * torque if n == 1
                                       else torque * omega / RIPPLE_OMEGA_S)
            out[j] = g * mean_sin
            out[j + 1] = g * mean_cos
            j += 2


@njit(cache=True)
def ripple_regressors_many(phase, omega, torque, stroke, control_dt, out):
    """:func:`ripple_regressors` for arrays ``phase`` (rad), ``omega`` (rad/s) and ``torque``
    (N·m) of one length n; ``out`` (n, N_RIPPLE_COEF) receives the rows."""
    for n in range(phase.size):
        ripple_regressors(phase[n], omega[n], torque[n], stroke, control_dt, out[n])


@njit(cache=True)
def ripple_deviation(k, phase, omega, torque):
    """δ (N·m), the deviation of a control period's mean torque from the command ``torque``
    T* (N·m) that the ripple map in ``k[K_RIPPLE_COEF:]`` (N·m per regressor) predicts for a
    period starting at stroke phase ``phase`` φ (rad) at motor speed ``omega`` ω (rad/s): its
    coefficients times :func:`ripple_regressors` (stroke ``k[K_STROKE]`` rad, the control period
    ``k[K_CONTROL_DT]`` s, the map's); 0 outside the fitted ranges (T* in [RIPPLE_T_MIN,
    ``k[K_RIPPLE_T_MAX]``] N·m, ω in [0, ``k[K_RIPPLE_W_MAX]``] rad/s)."""
    if not (RIPPLE_T_MIN <= torque <= k[K_RIPPLE_T_MAX] and 0.0 <= omega <= k[K_RIPPLE_W_MAX]):
        return 0.0
    x = np.empty(N_RIPPLE_COEF)
    ripple_regressors(phase, omega, torque, k[K_STROKE], k[K_CONTROL_DT], x)
    d = 0.0
    for j in range(N_RIPPLE_COEF):
        d += k[K_RIPPLE_COEF + j] * x[j]
    return d


@njit(cache=True)
def serve_torque_action(k, servo, axes, a, x, y, sched, step, ep, phys):
    """Serve the torque mode's action ``a`` (normalised, within [−1, 1]) at state ``x``, last
    outputs ``y``, schedule row ``step`` (the step's start) and episode variables ``ep``: the
    command a·``k[K_T_CMD_MAX]`` plus the base, a two-degree-of-freedom speed controller with
    the vehicle-speed error e = v_ref − v (m/s):

        base = T_ff + K_p·e + I,   I ← clip(I + K_i·T_s·e, bottom − T_ff, top − T_ff)

    T_ff the nominal :func:`feedforward_torque` with ``k[K_TORQUE_FF]``, K_p = ``k[K_TORQUE_KP]``
    (N·m per m/s), K_i = ``k[K_TORQUE_KI]`` (N·m per m, the integrator ``ep[E_BASE_INT]``),
    T_s = ``k[K_CONTROL_DT]`` and [bottom, top] the tables' reach at the present motor speed. The
    integrator is frozen while K_p·e + I + T_ff saturates in the error's direction (anti-windup,
    as :class:`agents.baselines.TwoDofPolicy`'s speed loop, whose gains in motor units are
    K_p·r/GR and K_i·r/GR). The base is clipped to the reach, and is 0 with the integrator held
    while the last period's torque drives the vehicle backwards against a forward reference
    (rollback supervision). Writes ``phys`` as :func:`serve_torque`, θ_off included.

    With the shift adaptation on (``k[K_SA_ALPHA]`` > 0) the sign of the torque gain is
    estimated from the last period's delivered torque and wanted torque (``ep[E_SA_*]``,
    updated): g ← (1 − α)·g + α·T_last·T_e, q ← (1 − α)·q + α·T_last²; when g < −κ·q with
    q > t_min², the window turns (or turns back) and the estimate restarts. While turned, the
    reach (and the anti-windup's limits) is the tables' mirrored, and −(base + correction) is
    served: a forward torque through the braking window, as
    :class:`agents.baselines.ShiftAdaptivePolicy` does.

    With the ripple compensation on (``k[K_RIPPLE]``) the torque wanted T* (base + correction)
    becomes T* − δ(φ, ω, T*) (:func:`ripple_deviation`, φ (rad) the :func:`stroke_phase` of the
    measured rotor angle θ − offset at the step's start, ω = ``x[X_OMEGA]`` rad/s), except while the
    window is turned (the map was fitted on the normal windows):
    :class:`agents.baselines.ShiftAdaptivePolicy`'s compensation."""
    turned = False
    if k[K_SA_ALPHA] > 0.0:
        alpha = k[K_SA_ALPHA]
        ep[E_SA_G] = (1.0 - alpha) * ep[E_SA_G] + alpha * ep[E_SA_LAST] * y[Y_T_MEAN]
        ep[E_SA_Q] = (1.0 - alpha) * ep[E_SA_Q] + alpha * ep[E_SA_LAST] * ep[E_SA_LAST]
        if ep[E_SA_Q] > k[K_SA_T_MIN] * k[K_SA_T_MIN] and ep[E_SA_G] < -k[K_SA_KAPPA] * ep[E_SA_Q]:
            ep[E_SA_TURNED] = 0.0 if ep[E_SA_TURNED] > 0.0 else 1.0
            ep[E_SA_G] = 0.0
            ep[E_SA_Q] = 0.0
        turned = ep[E_SA_TURNED] > 0.0
    braking = k[K_BRAKING] > 0.0
    bottom, top = servo_limits(servo, axes, x[X_OMEGA], braking)
    if turned:  # what the other window can be asked for, as a torque wanted
        bottom, top = -top, -bottom
    ff = 0.0
    if k[K_TORQUE_FF] > 0.0:  # the action corrects the model's torque
        ff = feedforward_torque(k, 1.0, sched[step, S_V_REF], sched[step, S_PREVIEW],
                                sched[step, S_GRADE], sched[step, S_F_LOAD])
    error = sched[step, S_V_REF] - x[X_V]
    # driven backwards against a forward reference by the last period's torque
    rollback = x[X_V] < -ROLLBACK_SPEED and sched[step, S_V_REF] >= 0.0 and y[Y_T_MEAN] < 0.0
    base = ff + k[K_TORQUE_KP] * error  # and a proportional loop
    if k[K_TORQUE_KI] > 0.0:  # and an integral one, with anti-windup
        integral = ep[E_BASE_INT]
        raw = base + integral
        if not (rollback or (raw > top and error > 0.0) or (raw < bottom and error < 0.0)):
            integral += k[K_TORQUE_KI] * k[K_CONTROL_DT] * error
        integral = min(max(integral, bottom - ff), top - ff)
        ep[E_BASE_INT] = integral
        base += integral
    if base != 0.0 and rollback:
        base = 0.0  # the base supervises: it commands nothing
    if base != 0.0:  # within reach, so that a full correction can always reverse it
        base = min(max(base, bottom), top)
    wanted = base + a * k[K_T_CMD_MAX]
    if k[K_RIPPLE] > 0.0 and not turned:  # the period's ripple compensated
        phase = stroke_phase(k, x[X_THETA], sched[step, S_OFFSET])
        wanted -= ripple_deviation(k, phase, x[X_OMEGA], wanted)
    if k[K_SA_ALPHA] > 0.0:
        wanted = min(max(wanted, bottom), top)
        ep[E_SA_LAST] = wanted
    serve_torque(servo, axes, -wanted if turned else wanted, x[X_OMEGA], braking, k[K_BRAKE_ON],
                 phys)
    phys[A_THETA_OFF] = k[K_OFF]


@njit(cache=True)
def serve_torques(servo, axes, t_cmd, omega_m, braking, brake_on_deg, phys):
    """:func:`serve_torque` for arrays ``t_cmd`` (N·m) and ``omega_m`` (rad/s) of one length;
    ``phys`` (n, N_PHYSICAL) receives the rows."""
    for n in range(t_cmd.size):
        serve_torque(servo, axes, t_cmd[n], omega_m[n], braking, brake_on_deg, phys[n])


@njit(cache=True)
def servo_limits_many(servo, axes, omega_m, braking, bottom, top):
    """:func:`servo_limits` for an array ``omega_m`` (rad/s), into ``bottom`` and ``top``."""
    for n in range(omega_m.size):
        bottom[n], top[n] = servo_limits(servo, axes, omega_m[n], braking)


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
    phys[A_T_CMD] = 0.0


@njit(cache=True)
def at_standstill(x, sched, step):
    """Whether the vehicle of state ``x`` is at standstill in schedule row ``step``: the
    reference and its three previews (m/s) are 0 and the speed x[X_V] is below
    :data:`ROLLBACK_SPEED` in magnitude. With ``k[K_STANDSTILL_OFF]`` the control step ignores
    the action there (a correction has nothing to track at rest)."""
    ref = sched[step, S_V_REF]
    for j in range(3):
        ref = max(ref, sched[step, S_PREVIEW + j])
    return ref <= 0.0 and abs(x[X_V]) < ROLLBACK_SPEED


@njit(cache=True)
def action_gated(k, x, sched, step):
    """Whether the control step ignores the action in schedule row ``step`` (the action taken
    as 0): with ``k[K_STANDSTILL_OFF]``, at standstill (:func:`at_standstill`)."""
    return k[K_STANDSTILL_OFF] > 0.0 and at_standstill(x, sched, step)


@njit(cache=True)
def tracking_reward(k, v_ref, v, y):
    """The step reward's terms of the period's outcome: −|v_ref − v|/v_scale (speeds m/s at the
    step's end), the optional squared and logarithmic error terms and the RMS-current and
    ripple penalties of the outputs ``y`` (layout ``Y_*``), weighted by ``k``'s ``K_W_*``.
    :func:`control_step` subtracts the action's change and size terms from it."""
    err = abs(v_ref - v) / k[K_V_SCALE]
    return (-err - k[K_W_ERROR_SQ] * err * err
            - k[K_W_ERROR_LOG] * math.log1p(abs(v_ref - v) / ERROR_LOG_SCALE)
            - k[K_W_I_RMS] * (y[Y_I_RMS] / k[K_I_MAX]) ** 2
            - k[K_W_RIPPLE] * (y[Y_T_MAX] - y[Y_T_MIN]) / k[K_T_SCALE])


@njit(cache=True)
def period_fault(v, v_fault):
    """The fault a control period ending at vehicle speed ``v`` (m/s) ends the episode with:
    FAULT_OVERSPEED above ``v_fault`` (m/s), FAULT_BACKWARDS below −0.2 m/s, else FAULT_NONE."""
    if v > v_fault:
        return FAULT_OVERSPEED
    if v < -0.2:
        return FAULT_BACKWARDS
    return FAULT_NONE


@njit(cache=True)
def control_step(x, c, p, i_table, t_table, grid, dt, n_sub, y, trace, trace_every, sched, ep,
                 prev, k, servo, axes, action, phys, obs):
    """One control period of one vehicle.

    ``action`` (K_N_ACT,) normalised, finite (the caller checks), clipped here to [−1, 1]. In
    the torque mode (``k[K_TORQUE]``) it is one torque command, ``action·k[K_T_CMD_MAX]`` N·m
    (plus a base, :func:`serve_torque_action`'s: the nominal :func:`feedforward_torque` at the
    step's start with ``k[K_TORQUE_FF]``, ``k[K_TORQUE_KP]``·(v_ref − v) and the integral of
    ``k[K_TORQUE_KI]``·(v_ref − v), clipped to the tables' reach, and 0 while the last period's
    torque drives the vehicle backwards against a forward reference),
    served by the tables ``servo`` and ``axes`` (:func:`serve_torque`; unused otherwise).
    ``phys`` receives θ_on, θ_off (deg), i_ref (A) and the torque command (N·m); ``x``, ``c``,
    ``p``, the tables, ``grid``,
    ``dt`` (s), ``n_sub``, ``y``, ``trace`` and ``trace_every`` are as for :func:`step_plant`;
    ``ep`` the episode variables, ``prev`` the previous action (updated), ``obs`` the next
    observation (written). Returns ``(reward, fault, trace_rows, finite)``.
    """
    n_act = int(k[K_N_ACT])
    change = 0.0
    size = 0.0
    step = int(ep[E_STEP])  # the schedule in force during this step: its start time
    off = action_gated(k, x, sched, step)
    for j in range(n_act):
        a = 0.0 if off else min(max(action[j], -1.0), 1.0)
        change += (a - prev[j]) ** 2
        size += a * a
        prev[j] = a
    change = change / 4.0
    size = size / n_act
    if k[K_TORQUE] > 0.0:
        serve_torque_action(k, servo, axes, prev[0], x, y, sched, step, ep, phys)
    else:
        to_physical(k, prev, phys)
    theta_on, theta_off, i_ref = phys[A_THETA_ON], phys[A_THETA_OFF], phys[A_I_REF]
    if i_ref >= 0.0:
        start, stop = theta_on, theta_off
    else:  # regenerative braking: the window mirrored into the falling-inductance half
        start, stop = k[K_PERIOD_DEG] - theta_off, k[K_PERIOD_DEG] - theta_on
    c[C_THETA_ON] = start * DEG
    c[C_THETA_OFF] = stop * DEG
    c[C_I_REF] = abs(i_ref)
    c[C_F_LOAD] = sched[step, S_F_LOAD]
    c[C_OFFSET] = sched[step, S_OFFSET]
    c[C_GRADE] = sched[step, S_GRADE]
    c[C_HOLD] = 0.0
    c[C_FAULTS] = sched[step, S_FAULTS]
    rows = step_plant(x, c, p, i_table, t_table, grid, n_sub, dt, y, trace, trace_every)
    finite = True
    for j in range(x.size):
        if not math.isfinite(x[j]):
            finite = False
    ep[E_STEP] = step + 1
    ep[E_DISTANCE] += y[Y_DIST]
    v = x[X_V]
    v_ref = sched[min(step + 1, int(ep[E_MAX_STEPS])), S_V_REF]
    ep[E_ERR_INT] = k[K_INT_DECAY] * ep[E_ERR_INT] + k[K_CONTROL_DT] * (v_ref - v)
    observe(x, y, sched, ep, prev, k, obs)
    reward = (tracking_reward(k, v_ref, v, y)
              - k[K_W_CHANGE] * change - k[K_W_ACTION_SQ] * size)
    fault = period_fault(v, ep[E_V_FAULT])
    if fault != FAULT_NONE:
        # the worst step reward for each step left (at most FAULT_PENALTY_STEPS): ending an
        # episode by a fault must never pay, when every step's reward is ≤ 0
        worst = (2.0 + 4.0 * k[K_W_ERROR_SQ] + k[K_W_I_RMS] + k[K_W_RIPPLE] + k[K_W_CHANGE]
                 + k[K_W_ACTION_SQ]
                 + k[K_W_ERROR_LOG] * math.log1p(2.0 * k[K_V_SCALE] / ERROR_LOG_SCALE))
        left = min(ep[E_MAX_STEPS] - ep[E_STEP], FAULT_PENALTY_STEPS)
        reward -= worst * max(left, 1.0)
    return reward, fault, rows, finite


@njit(cache=True)
def _batch_row(n, x, c, p, i_table, t_table, grid, dt, n_sub, y, sched, ep, prev, k, servo,
               axes, actions, phys, obs, rewards, faults, finite):
    no_trace = np.zeros((0, TR_PHASE + x.shape[1] - X_PSI))
    r, f, _, ok = control_step(x[n], c[n], p[n], i_table, t_table, grid, dt, n_sub, y[n],
                               no_trace, 1, sched[n], ep[n], prev[n], k, servo, axes,
                               actions[n], phys[n], obs[n])
    rewards[n], faults[n], finite[n] = r, f, ok


@njit(cache=True)
def control_steps(x, c, p, i_table, t_table, grid, dt, n_sub, y, sched, ep, prev, k, servo,
                  axes, actions, active, phys, obs, rewards, faults, finite):
    """:func:`control_step` for every vehicle with ``active[n]``: rows n of ``x``, ``c``, ``p``,
    ``y``, ``sched`` (N × rows × N_SCHEDULE), ``ep``, ``prev``, ``actions``, ``phys``, ``obs``;
    ``rewards``, ``faults`` and ``finite`` receive the results. Serial."""
    for n in range(x.shape[0]):
        if active[n]:
            _batch_row(n, x, c, p, i_table, t_table, grid, dt, n_sub, y, sched, ep, prev, k,
                       servo, axes, actions, phys, obs, rewards, faults, finite)


@njit(cache=True, parallel=True)
def control_steps_parallel(xs, cs, ps, i_table, t_table, grid, dt, n_sub, ys, scheds, eps,
                           prevs, k, servo, axes, actions, active, physs, observations, rewards,
                           faults, finite):
    """:func:`control_steps` with the vehicles spread over numba's threads (opt-in). Each
    vehicle's arithmetic is the same, so are the results. (The plural argument names are
    deliberate: with control_step's own names numba's parfor lowering failed with a
    duplicate-argument error.)"""
    for n in prange(xs.shape[0]):
        if active[n]:
            _batch_row(n, xs, cs, ps, i_table, t_table, grid, dt, n_sub, ys, scheds, eps, prevs,
                       k, servo, axes, actions, physs, observations, rewards, faults, finite)
