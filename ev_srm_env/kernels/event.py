"""The event-driven integrator of the plant (``SimParams.integrator = 1``): the same physics as
the fixed sub-step of :mod:`.plant`, with steps that end where something switches.

The call's span n_sub·dt is cut into equal mechanical steps of at most ``SimParams.dt_max``.
Within one the motor speed is held at ω_h, so each phase angle θ_k(τ) = θ_k(0) + ω_h·τ is
known in closed form and the phases are independent. ω_h is the step's midpoint speed
predicted from the acceleration at its start (eq 14 with the instantaneous torque, the shaft
torque of eq 9 and the rotor drag), so that the angle is second order in the step; the
mechanics then advances over the step on the mean torque (semi-implicit Euler, as for the
fixed step). Each phase is advanced through the mechanical step by electrical steps that end
at its events:

* **window edges** (θ_on + offset, θ_off + offset of the angle the converter sees): their times
  follow from θ_k(τ) exactly;
* **hysteresis crossings** (i reaching i_ref + band/2 while on, i_ref − band/2 while
  chopping): a step whose middle or end is past the band's edge is shortened to the
  crossing, located by the parabola through the currents at the step's start, middle and end,
  refined by one secant step when more than :data:`CROSSING_TOL` off, and the converter
  switches there (the fixed step switches at the first sub-step after the crossing,
  overshooting the band by up to u·dt/L); a located step still short of the edge by more
  than that does not switch, and the next step goes on to the edge;
* **the end of demagnetisation** (ψ reaching zero, the diodes blocking): located by linear
  interpolation of the flux, as the fixed step does within its sub-step;
* the end of the mechanical step.

Between events the flux follows eq 12, dψ/dt = u − R·i(θ, ψ), by Simpson's rule,
ψ₁ = ψ₀ + h·u − R·(h/6)·(i₀ + 4·i_m + i₁) (:func:`simpson_step`), solved exactly for ψ₁
because the current table is affine in ψ within a cell at the step's end angle
(i₁ = α₁ + β₁·ψ₁); i_m is looked up at the step's middle. Per step: two current and two torque
look-ups. An idle phase (no flux, outside its window) costs nothing until its window opens.

Books, per electrical step of length h, by the same rule (q_i = (h/6)·(i₀ + 4·i_m + i₁), and
likewise for i² and T_e): the DC link delivers u_link·q_i, the devices take (u_link − u)·q_i,
the copper R·q_i², so that DC energy − device − copper loss = u·q_i − R·q_i², Simpson's
∫i dψ along the step's flux update. A step that ends where the flux reaches zero has the
current falling linearly to zero (∫i dt = i₀·h/2, ∫i² dt = i₀²·h/3, the torque by the
trapezoid). The torque enters the mechanics as its mean over the mechanical step, the work
∫T_e dθ as T̄_e·ω_h·h.

Outputs: the mean torque is the time average; the torque's minimum, maximum and standard
deviation are over the instantaneous torque at the ends of the mechanical steps; the RMS
current is the time average of i²; ``Y_OVERFLOW`` counts the electrical steps that end beyond
the flux table (as the fixed step counts its sub-steps). The trace rows fall at the same times
as the fixed step's (every ``trace_every``·dt), the currents and torques interpolated linearly
within the electrical step that holds them.

The rotor must turn less than half an electrical period per mechanical step (at the default
200 µs, below 2,600 rad/s); a state beyond it (a blow-up) ends the call with a non-finite
speed, which :class:`ev_srm_env.plant.Plant` refuses. The iron loss (``LossParams.g_fe``) is
not in this integrator (``PlantParams.check`` refuses it); the device drops and the phase
faults are.
"""

import math

import numpy as np
from numba import literally, njit

from . import FASTMATH
from .books import load_state, store_outputs, store_state
from .converter import (
    MODE_CHOP,
    MODE_IDLE,
    MODE_ON,
    device_drop,
    faulted_switching,
    has_losses,
    update_hysteresis,
    window_position,
)
from .drivetrain import advance_mechanics, mechanics_constants, shaft_torque
from .layout import (
    C_F_LOAD,
    C_FAULTS,
    C_GRADE,
    C_HOLD,
    C_I_REF,
    C_OFFSET,
    C_THETA_OFF,
    C_THETA_ON,
    P_CHOP_LEVEL,
    P_DT_MAX,
    P_HALF_BAND,
    P_PERIOD,
    P_PHASES,
    P_R_S,
    P_STROKE,
    P_U_DC,
    P_V_DIODES,
    P_V_FREE,
    P_V_ON,
    TR_OMEGA,
    TR_PHASE,
    TR_T_E,
    TR_THETA,
    TR_TIME,
    TR_V,
)
from .magnetics import bilinear, current_affine, grid_cell

CROSSING_TOL = 1e-4
"""Current (A) within which a located hysteresis crossing is accepted without the secant
refinement: 0.1 mA, a fifteenth to a fiftieth of the fixed 2 µs step's overshoot of the band
(u·dt/L = 1.5–5 mA at the unaligned inductance)."""


@njit(cache=True, fastmath=FASTMATH)
def phase_sample(i_table, t_table, th, psi, inv_d_theta, inv_d_psi, inv_d_i, last_theta,
                 last_psi, last_i):
    """The current (A, clamped at 0) and torque (N·m) at the phase angle ``th`` (rad) and flux
    ``psi`` (Wb), looked up afresh (the grids' factors and last cells as for
    :func:`simpson_step`)."""
    x_th = th * inv_d_theta
    j, j_f = grid_cell(x_th, np.uint64(0), -1.0, last_theta)
    w_th = x_th - j_f
    kk, kk_f = grid_cell(max(psi, 0.0) * inv_d_psi, np.uint64(0), -1.0, last_psi)
    alpha, beta = current_affine(i_table, j, w_th, kk, kk_f, inv_d_psi)
    i_m = max(alpha + beta * psi, 0.0)
    x_i = i_m * inv_d_i
    kt, kt_f = grid_cell(x_i, np.uint64(0), -1.0, last_i)
    return i_m, bilinear(t_table, j, w_th, kt, x_i - kt_f)


@njit(cache=True, fastmath=FASTMATH)
def simpson_step(i_table, t_table, psi, i0, th_m, th1, u, r_s, h, inv_d_theta, inv_d_psi,
                 inv_d_i, last_theta, last_psi, last_i, j, j_f, kk, kk_f):
    """The flux at the end of a step of ``h`` (s) by Simpson's rule for eq 12, from the flux
    ``psi`` (Wb) and current ``i0`` (A) at its start, the phase angles ``th_m`` at its middle
    and ``th1`` at its end (rad, in [0, period)), the winding voltage ``u`` (V) and resistance
    ``r_s`` (Ω).

    ψ₁ = ψ₀ + h·u − R·(h/6)·(i₀ + 4·i_m + i₁), with i_m the current at the middle, looked up at
    the Euler half step ψ₀ + (h/2)·(u − R·i₀): that flux's O(h²) error enters ψ₁ scaled by
    (2/3)·R·h·∂i/∂ψ, at 200 µs about 2 % at the unaligned position and up to 5–6 % aligned in
    saturation (where the incremental inductance is least). i₁ = α₁ + β₁·ψ₁ within the current
    table's cell at (θ₁, ψ₁), so that ψ₁ is solved exactly. The cell is found from an Euler
    predictor and, if ψ₁ ends in another, solved once more there. The middle's look-up does
    not wait for the end's (the two chains overlap). ``inv_d_theta`` (1/rad), ``inv_d_psi``
    (1/Wb), ``inv_d_i`` (1/A) and the last cells are the grids'; ``j``/``j_f``, ``kk``/``kk_f``
    the cached cells. Returns ψ₁ (Wb, possibly negative: the caller ends the step at zero),
    i₁ before clamping (A), the angle cell and weight, the flux cell, and the current (A) and
    torque (N·m) at the middle."""
    drive = u - r_s * i0
    i_m, t_m = phase_sample(i_table, t_table, th_m, psi + 0.5 * h * drive, inv_d_theta,
                            inv_d_psi, inv_d_i, last_theta, last_psi, last_i)
    x_th = th1 * inv_d_theta
    j, j_f = grid_cell(x_th, j, j_f, last_theta)
    w_th = x_th - j_f
    kk, kk_f = grid_cell(max(psi + drive * h, 0.0) * inv_d_psi, kk, kk_f, last_psi)
    alpha, beta = current_affine(i_table, j, w_th, kk, kk_f, inv_d_psi)
    r6 = r_s * h / 6.0
    known = psi + u * h - r6 * (i0 + 4.0 * i_m)
    psi1 = (known - r6 * alpha) / (1.0 + r6 * beta)
    kk2, kk2_f = grid_cell(max(psi1, 0.0) * inv_d_psi, kk, kk_f, last_psi)
    if kk2_f != kk_f:
        kk, kk_f = kk2, kk2_f
        alpha, beta = current_affine(i_table, j, w_th, kk, kk_f, inv_d_psi)
        psi1 = (known - r6 * alpha) / (1.0 + r6 * beta)
    return psi1, alpha + beta * psi1, j, j_f, w_th, kk, kk_f, i_m, t_m


@njit(cache=True, fastmath=FASTMATH)
def crossing_fraction(i0, i_m, i1, thr):
    """Where in a step (a fraction in (0, 1]) the current first crosses ``thr`` (A): the first
    root in (0, 1] of the parabola through the currents at the step's start ``i0``, middle
    ``i_m`` and end ``i1`` (A; i0 on one side of thr, i_m or i1 on the other), or where the
    parabola has none, of the chord to the first of them past thr."""
    g = thr - i0
    d1 = i1 - i0
    b = 4.0 * (i_m - i0) - d1
    c = d1 - b  # i(s) = i0 + b·s + c·s², s the fraction of the step
    disc = b * b + 4.0 * c * g
    first = 2.0
    if disc >= 0.0:
        den = b + math.copysign(math.sqrt(disc), b)
        if den != 0.0:
            s = 2.0 * g / den  # the two roots, in the form that keeps their precision
            if 0.0 < s <= 1.0:
                first = s
            if c != 0.0:
                s = -den / (2.0 * c)
                if 0.0 < s < first and s <= 1.0:
                    first = s
    if first <= 1.0:
        return first
    if (i_m - thr) * g < 0.0:  # i_m is past thr: the chord to the middle
        return 0.5 * g / (i_m - i0)
    return g / d1


@njit(cache=True, fastmath=FASTMATH)
def phase_angle(th0, omega, tau, period):
    """The phase angle (rad, in [0, period)) at ``tau`` (s) into a mechanical step that began
    at ``th0`` (rad) with the speed ``omega`` (rad/s) held; |ω·τ| < period."""
    th = th0 + omega * tau
    if th >= period:
        th -= period
    elif th < 0.0:
        th += period
    return th


@njit(cache=True)
def advance_event(x, c, p, i_table, t_table, grid, n_sub, dt, y, trace, trace_every):
    """:func:`.plant.step_plant` with the event-driven integrator (same arguments, same
    outputs; see the module docstring). The paper's converter and the one with device drops
    or phase faults are compiled apart, as for the fixed step."""
    if c[C_FAULTS] != 0.0 or has_losses(p):
        return _advance_event(x, c, p, i_table, t_table, grid, n_sub, dt, y, trace,
                              trace_every, True)
    return _advance_event(x, c, p, i_table, t_table, grid, n_sub, dt, y, trace, trace_every,
                          False)


@njit(cache=True, fastmath=FASTMATH)
def _advance_event(x, c, p, i_table, t_table, grid, n_sub, dt, y, trace, trace_every,
                   extended):
    literally(extended)
    q = int(p[P_PHASES])
    period = p[P_PERIOD]
    stroke = p[P_STROKE]
    r_s = p[P_R_S]
    u_dc = p[P_U_DC]
    half_band = p[P_HALF_BAND]
    chop_level = p[P_CHOP_LEVEL]
    v_on = p[P_V_ON]
    v_free = p[P_V_FREE]
    v_diodes = p[P_V_DIODES]
    mech = mechanics_constants(p)
    m_g = mech[0]
    b_m, k_sh, d_sh, gear_over_r, inv_j = mech[1], mech[2], mech[3], mech[6], mech[8]

    inv_d_theta = grid[0]
    inv_d_psi = grid[1]
    inv_d_i = grid[2]
    psi_max = grid[3]
    last_theta = i_table.shape[0] - 2
    last_psi = i_table.shape[1] - 2
    last_i = t_table.shape[1] - 2

    i_ref = c[C_I_REF]
    upper = i_ref + half_band
    lower = i_ref - half_band
    fault_word = int(c[C_FAULTS])
    hold = c[C_HOLD] != 0.0
    f_load = c[C_F_LOAD]
    f_grade = m_g * math.sin(c[C_GRADE])
    width = c[C_THETA_OFF] - c[C_THETA_ON]
    win_start = c[C_THETA_ON] + c[C_OFFSET]
    win_start -= period * math.floor(win_start / period)

    theta, omega_m, twist, v, dist, time0, psis, modes = load_state(x, q)
    dist0 = dist
    cells = np.zeros((q, 3))
    i_carry = np.zeros(q)  # each phase's current (A) and torque (N·m) at the last step's end
    t_carry = np.zeros(q)
    for k in range(q):  # at the call's start, from the fluxes
        if psis[k] > 0.0:
            th0, _ = window_position(theta, k * stroke, win_start, period)
            i_carry[k], t_carry[k] = phase_sample(i_table, t_table, th0, psis[k], inv_d_theta,
                                                  inv_d_psi, inv_d_i, last_theta, last_psi,
                                                  last_i)

    span = n_sub * dt
    n_blk = 0
    if n_sub > 0:
        n_blk = max(int(math.ceil(span / p[P_DT_MAX] - 1e-9)), 1)
    h_blk = span / max(n_blk, 1)
    t_row = trace_every * dt  # the trace's sampling interval (s)
    n_rows = trace.shape[0]
    n_rec = 0

    int_t = 0.0  # ∫T_e dt (N·m·s)
    sum_t = 0.0  # sums over the instantaneous torque at the mechanical steps' ends
    sum_t2 = 0.0
    t_min = math.inf
    t_max = -math.inf
    int_i2 = 0.0  # ∫Σ_k i_k² dt (A²·s)
    i_peak = 0.0
    e_dc = 0.0
    e_cu = 0.0
    e_dev = 0.0
    e_em = 0.0
    e_loss = 0.0
    e_grade = 0.0
    int_v = 0.0
    int_omega = 0.0
    n_over = 0

    for b in range(n_blk):
        t_blk0 = b * h_blk  # the mechanical step's start within the call (s)
        # the speed held within the step: the midpoint's, predicted from the acceleration at
        # the step's start (eq 14 with the instantaneous torque), so that θ is second order
        w_h = omega_m
        if not hold:
            t_start = 0.0
            for k in range(q):
                t_start += t_carry[k]
            t_sh = shaft_torque(twist, omega_m, gear_over_r * v, k_sh, d_sh)
            w_h = omega_m + 0.5 * h_blk * (t_start - t_sh - b_m * omega_m) * inv_j
        # the trace rows of this step: times r·t_row in [t_blk0, t_blk0 + h_blk)
        r_lo = n_rec
        r_hi = n_rec
        while r_hi < n_rows and r_hi * t_row < t_blk0 + h_blk:
            r_hi += 1
        for r in range(r_lo, r_hi):
            tau_r = r * t_row - t_blk0
            trace[r, TR_TIME] = time0 + r * t_row
            trace[r, TR_THETA] = phase_angle(theta, w_h, tau_r, period)
            trace[r, TR_OMEGA] = w_h
            trace[r, TR_V] = v
            trace[r, TR_T_E] = 0.0
            for k in range(2 * q):
                trace[r, TR_PHASE + k] = 0.0
        n_rec = r_hi

        speed = abs(w_h)
        if not speed * h_blk < 0.5 * period:
            # a blown-up state (or NaN): the edges would come faster than steps can follow;
            # end the call with a non-finite state, which the Plant refuses
            omega_m = math.nan
            break
        blk_int_t = 0.0
        t_end = 0.0  # the instantaneous torque at the step's end
        for k in range(q):
            psi = psis[k]
            mode = modes[k]
            shift = k * stroke
            th0, d = window_position(theta, shift, win_start, period)
            in_win = d < width
            # time to the next window edge at the held speed
            if w_h > 0.0:
                t_edge = ((width - d) if in_win else (period - d)) / w_h
            elif w_h < 0.0:
                t_edge = (d if in_win else d - width) / speed
            else:
                t_edge = math.inf
            if psi <= 0.0 and not in_win and t_edge >= h_blk:
                modes[k] = MODE_IDLE  # no flux and no window in the step: idle throughout
                i_carry[k] = 0.0
                t_carry[k] = 0.0
                continue
            fault = (fault_word >> (2 * k)) & 3
            j_f = cells[k, 0]
            kk_f = cells[k, 1]
            kt_f = cells[k, 2]
            j = np.uint64(j_f)
            kk = np.uint64(kk_f)
            kt = np.uint64(kt_f)
            # current and torque at the step's start: the last step's end, carried over
            # (computed afresh at the call's start)
            i0 = i_carry[k]
            t0 = t_carry[k]
            tau = 0.0
            r = r_lo
            while True:
                end_edge = t_edge < h_blk
                t_stop = t_edge if end_edge else h_blk
                if psi <= 0.0 and not in_win:
                    mode = MODE_IDLE  # idle until the window opens (the trace rows stay 0)
                    if not end_edge:
                        break
                    tau = t_edge
                    while r < r_hi and r * t_row - t_blk0 < tau:
                        r += 1
                    in_win = True
                    t_edge += width / speed
                    i0 = 0.0
                    t0 = 0.0
                    continue
                # the converter at the step's start (eq 12's u for the step)
                mode, s = update_hysteresis(mode, i0, i_ref, half_band, in_win, chop_level)
                if extended:
                    mode, s = faulted_switching(fault, mode, s)
                u_link = s * u_dc
                u = u_link
                if extended and (s > 0.0 or psi > 0.0):
                    u = u_link - device_drop(s, v_on, v_free, v_diodes)
                h = t_stop - tau
                if psi <= 0.0 and u <= 0.0:
                    # no flux and no voltage to build one: nothing flows until the next event
                    h_end = h
                    psi1 = 0.0
                    i1 = 0.0
                    t1 = 0.0
                    located = False
                    q_t = 0.5 * t0 * h_end
                    q_i2 = 0.5 * i0 * i0 * h_end
                else:
                    th1 = phase_angle(th0, w_h, t_stop, period)
                    th_m = phase_angle(th0, w_h, tau + 0.5 * h, period)
                    psi1, i1u, j, j_f, w_th, kk, kk_f, i_m, t_m = simpson_step(
                        i_table, t_table, psi, i0, th_m, th1, u, r_s, h, inv_d_theta,
                        inv_d_psi, inv_d_i, last_theta, last_psi, last_i, j, j_f, kk, kk_f)
                    h_end = h
                    located = False
                    # a hysteresis crossing within the step: end the step there
                    thr = upper if mode == MODE_ON else lower
                    on = mode == MODE_ON
                    crossed = ((on and i0 < upper and (i1u >= upper or i_m >= upper))
                               or (mode == MODE_CHOP and i0 > lower
                                   and (i1u <= lower or i_m <= lower)))
                    if crossed:
                        # the crossing's bracket: the step's start and the first of its middle
                        # and end to be past the band's edge (an excursion past it within the
                        # step counts)
                        h_hi, i_hi = h, i1u
                        if (i_m >= thr) == on:
                            h_hi, i_hi = 0.5 * h, i_m
                        h_lo, i_lo = 0.0, i0
                        h_c = h * crossing_fraction(i0, i_m, i1u, thr)
                        for _ in range(2):  # the located step, then one secant refinement
                            th1 = phase_angle(th0, w_h, tau + h_c, period)
                            th_m = phase_angle(th0, w_h, tau + 0.5 * h_c, period)
                            psi_c, i_c, j, j_f, w_th, kk, kk_f, i_m, t_m = simpson_step(
                                i_table, t_table, psi, i0, th_m, th1, u, r_s, h_c,
                                inv_d_theta, inv_d_psi, inv_d_i, last_theta, last_psi, last_i,
                                j, j_f, kk, kk_f)
                            if abs(i_c - thr) <= CROSSING_TOL:
                                break
                            if (i_c < thr) == on:
                                h_lo, i_lo = h_c, i_c
                            else:
                                h_hi, i_hi = h_c, i_c
                            if i_hi == i_lo:
                                break
                            h_c = h_lo + (h_hi - h_lo) * (thr - i_lo) / (i_hi - i_lo)
                        h_end = h_c
                        psi1 = psi_c
                        i1u = i_c
                        located = True
                        # the converter switches if the step ends at the edge or past it;
                        # short of it, the next step goes on to it
                        crossed = abs(i_c - thr) <= CROSSING_TOL or (i_c >= thr) == on
                    if psi1 < 0.0:
                        # the flux ends at zero within the step: the diodes stop conducting
                        # (ψ taken as linear in τ, the current as falling linearly to zero)
                        h_end = h_end * psi / (psi - psi1)
                        q_i = 0.5 * i0 * h_end
                        q_i2 = i0 * i0 * h_end / 3.0
                        q_t = 0.5 * t0 * h_end
                        psi1 = 0.0
                        i1 = 0.0
                        t1 = 0.0
                        located = True
                        if not in_win:
                            mode = MODE_IDLE
                    else:
                        i1 = max(i1u, 0.0)
                        x_i = i1 * inv_d_i
                        kt, kt_f = grid_cell(x_i, kt, kt_f, last_i)
                        t1 = bilinear(t_table, j, w_th, kt, x_i - kt_f)
                        sixth = h_end / 6.0  # Simpson's rule, as the flux update's
                        q_i = sixth * (i0 + 4.0 * i_m + i1)
                        q_i2 = sixth * (i0 * i0 + 4.0 * i_m * i_m + i1 * i1)
                        q_t = sixth * (t0 + 4.0 * t_m + t1)
                        if i_m > i_peak:
                            i_peak = i_m
                        if crossed:
                            mode = MODE_CHOP if mode == MODE_ON else MODE_ON
                    e_dc += u_link * q_i
                    if extended:
                        e_dev += (u_link - u) * q_i
                    e_cu += r_s * q_i2
                    if psi1 > psi_max:
                        n_over += 1
                # the step's books: torque, i², peak, trace rows
                blk_int_t += q_t
                int_i2 += q_i2
                if i1 > i_peak:
                    i_peak = i1
                tau_end = tau + h_end
                while r < r_hi:
                    tau_r = r * t_row - t_blk0
                    if tau_r >= tau_end:
                        break
                    w = (tau_r - tau) / h_end if h_end > 0.0 else 0.0
                    trace[r, TR_PHASE + k] = i0 + w * (i1 - i0)
                    trace[r, TR_PHASE + q + k] = u
                    trace[r, TR_T_E] += t0 + w * (t1 - t0)
                    r += 1
                psi = psi1
                i0 = i1
                t0 = t1
                if located:
                    tau = tau_end
                    continue
                tau = t_stop
                if not end_edge:
                    break
                # at the window edge: the window opens or closes
                in_win = not in_win
                t_edge += (width if in_win else period - width) / speed
            t_end += t0
            i_carry[k] = i0
            t_carry[k] = t0
            psis[k] = psi
            modes[k] = mode
            cells[k, 0] = j_f
            cells[k, 1] = kk_f
            cells[k, 2] = kt_f

        sum_t += t_end
        sum_t2 += t_end * t_end
        if t_end < t_min:
            t_min = t_end
        if t_end > t_max:
            t_max = t_end
        int_t += blk_int_t
        t_bar = blk_int_t / h_blk
        e_em += t_bar * w_h * h_blk
        int_v += v * h_blk
        int_omega += w_h * h_blk
        dist += v * h_blk
        theta += w_h * h_blk  # eq 15 at the held speed
        theta -= period * math.floor(theta / period)
        if hold:
            continue
        omega_m, twist, v, d_loss, d_grade = advance_mechanics(
            t_bar, omega_m, twist, v, h_blk, f_grade, f_load, mech)
        e_loss += d_loss
        e_grade += d_grade

    store_state(x, psis, modes, theta, omega_m, twist, v, dist, time0 + span)
    inv_span = 1.0 / span if span > 0.0 else 0.0
    inv_n = 1.0 / max(n_blk, 1)
    mean_end = sum_t * inv_n
    store_outputs(y, int_t * inv_span, t_min if n_blk > 0 else 0.0,
                  t_max if n_blk > 0 else 0.0,
                  math.sqrt(max(sum_t2 * inv_n - mean_end * mean_end, 0.0)),
                  math.sqrt(int_i2 * inv_span / q), i_peak, e_dc, e_cu, e_em, e_loss, e_grade,
                  dist - dist0, int_v * inv_span, int_omega * inv_span, n_over, e_dev, 0.0)
    return n_rec
