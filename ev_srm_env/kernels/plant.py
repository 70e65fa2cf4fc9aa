"""``step_plant``: the SRM drive train and vehicle advanced by many sub-steps in one call.

Per sub-step of ``dt`` and per phase k (paper section 2.3):

* phase angle θ_k = θ − k·stroke within one rotor pole pitch (θ = 0 unaligned);
* current i_k = i(θ_k, ψ_k) from the current table (the inverse of the flux-angle-current table);
* converter: hysteresis current control in the window [θ_on, θ_off) of the angle the
  converter sees (θ_k − offset: the shift delays the excitation), −V_dc after it until the
  flux is zero (:mod:`.converter`);
* flux dψ_k/dt = u_k − R·i_k, eq 12, clamped at zero (the diodes block reverse current);
* torque T_e = Σ_k T(θ_k, i_k), eq 13, from the torque-angle-current table.

Mechanics: rotor J·dω_m/dt = T_e − T_sh − B·ω_m (eq 14, the shaft torque as the load), θ from eq 15;
shaft torque from eq 9 with load-end speed ω_l = GR·V/r (eq 11); wheel torque from eq 10 and
tractive force F_TR = T_TR/r (eq 5); vehicle eq 1/6 with the road load of eqs 2–4
(:mod:`.vehicle`).

Integration is multi-rate: the fluxes by explicit Euler every sub-step ``dt`` (the hysteresis
band needs it), the mechanical states by semi-implicit Euler every ``SimParams.mech_every``
sub-steps with the mean electromagnetic torque of those sub-steps (the mechanics is three orders
of magnitude slower: the shaft mode is 100 Hz), θ advancing every sub-step at the held ω_m. The
work ∫T_e·ω_m dt is summed as the mechanics sees it. A call ends with a full mechanical update,
so a call of n_sub sub-steps is self-contained; n_sub a multiple of mech_every makes the split
of a run into calls irrelevant.

Speed: the loop runs over mechanical blocks of mech_every sub-steps, within which ω_m is held,
so the phases are independent and each phase's sub-steps run in a tight loop with its flux,
mode and table cells in registers; the block's torques are summed per sub-step in phase order
(the same sums as a phase-inner loop). A phase with no flux whose window lies outside the arc
the rotor sweeps in the block is skipped for the whole block. The table cells are cached per
phase (:func:`.magnetics.grid_cell`) and the current look-up is written as i = α + β·ψ within
the cell, so the flux update is one multiply-add on its loop-carried chain. Fused
multiply-adds are allowed (:data:`ev_srm_env.kernels.FASTMATH`). No allocation inside the loop.
``python scripts/benchmark.py`` measures it.

Energy books: over a sub-step the DC link delivers u·ī·dt and the winding dissipates R·i·ī·dt,
with ī the mean of the current at the ends of the sub-step. Since ψ advances with R·i at the
start (explicit Euler) and i is affine in ψ within a table cell, DC energy − copper loss equals
∫i dψ exactly; the left-point sum u·i·dt would carry a bias of ½·Δi·Δψ per sub-step, which piles
up while chopping.
"""

import math

import numpy as np
from numba import literally, njit

from . import FASTMATH
from .books import load_state, store_outputs, store_state
from .converter import (
    MODE_IDLE,
    device_drop,
    faulted_switching,
    has_losses,
    update_hysteresis,
    window_position,
)
from .drivetrain import advance_mechanics, mechanics_constants
from .event import advance_event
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
    P_G_FE,
    P_HALF_BAND,
    P_INTEGRATOR,
    P_MECH_EVERY,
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

PSI_FLOOR = 1e-9
"""Flux linkage (Wb) below which a phase decaying through its core-loss conductance alone is
taken as demagnetised (the decay is exponential and would never end; the energy left is < 1 nJ)."""


@njit(cache=True, fastmath=FASTMATH)
def flux_step_end(psi, psi_new, i_ph, alpha, beta, dt, stop):
    """The sub-step's length h (s), the flux at its end (Wb), the mean magnetising current over
    it (A) and whether the flux ended at zero, from the flux ``psi`` at its start, the
    ``psi_new`` the update gave, the current ``i_ph`` = α + β·ψ at the start (``alpha`` A,
    ``beta`` A/Wb: the current table's cell) and ``dt`` (s). A flux the update takes below
    zero (or any, with ``stop``) ends at zero within the sub-step: the diodes stop conducting
    there. Otherwise i is affine in ψ within the cell, so ∫i dψ = ī·Δψ exactly and the energy
    books balance for this scheme."""
    if psi_new < 0.0 or stop:
        h = dt * psi / (psi - psi_new) if psi_new < 0.0 else dt
        return h, 0.0, 0.5 * i_ph, True
    return dt, psi_new, 0.5 * (i_ph + max(alpha + beta * psi_new, 0.0)), False


@njit(cache=True, fastmath=FASTMATH)
def extended_substep(p, fault, mode, s, psi, i_ph, alpha, beta, in_win, dt):
    """One phase's sub-step with what the paper leaves out (:class:`~ev_srm_env.params.LossParams`
    and phase faults): the converter's mode and switching function ``s`` after the ``fault``
    (``PHASE_*``), the devices' forward drops, the core-loss conductance G_fe.

    From the phase's flux ``psi`` (Wb), magnetising current ``i_ph`` = α + β·ψ (A; ``alpha`` A,
    ``beta`` A/Wb, the current table's cell), whether it is ``in_win``, and the sub-step ``dt``
    (s). Returns the mode, the winding voltage u (V), the new flux (Wb), and the sub-step's
    DC-link energy, device loss, copper loss and iron loss (J).

    With G_fe the terminal current is i + i_fe, i_fe = G_fe·dψ/dt, so eq 12 becomes
    dψ/dt = (u − R·i)/(1 + R·G_fe). When the terminal current would reverse the diodes block it:
    the terminals open and the magnetising current closes through the core loss alone,
    dψ/dt = −i/G_fe, down to :data:`PSI_FLOOR`. Per sub-step the books close exactly:
    DC energy − device − copper − iron loss = ∫i dψ = Δψ·ī (ī the mean magnetising current).
    """
    mode, s = faulted_switching(fault, mode, s)
    r_s = p[P_R_S]
    g_fe = p[P_G_FE]
    u_link = s * p[P_U_DC]
    u = u_link  # the winding's voltage: the link's less the drops of the conducting devices
    if s > 0.0 or psi > 0.0:
        u = u_link - device_drop(s, p[P_V_ON], p[P_V_FREE], p[P_V_DIODES])
    psi_new = psi + (u - r_s * i_ph) * dt / (1.0 + r_s * g_fe)
    i_core = g_fe * (psi_new - psi) / dt  # G_fe·dψ/dt, the core-loss current
    opened = g_fe > 0.0 and i_ph + i_core < 0.0
    if opened:
        psi_new = psi - i_ph * dt / g_fe
        u_link = 0.0
        u = -i_ph / g_fe
    # a decay through the core loss alone ends at the floor
    h, psi_new, i_mid, ended = flux_step_end(psi, psi_new, i_ph, alpha, beta, dt,
                                             opened and psi_new < PSI_FLOOR)
    if ended and not in_win:
        mode = MODE_IDLE
    i_t = 0.0 if opened else i_mid + i_core  # the terminal current's mean
    return (mode, u, psi_new, u_link * i_t * h, (u_link - u) * i_t * h,
            r_s * (i_ph + i_core) * i_t * h, (psi_new - psi) * (i_t - i_mid))


@njit(cache=True)
def step_plant(x, c, p, i_table, t_table, grid, n_sub, dt, y, trace, trace_every):
    """Advance the plant state ``x`` in place by ``n_sub`` sub-steps of ``dt`` (s).

    Arguments (layouts in :mod:`ev_srm_env.kernels.layout`):

    * ``x`` state (rad, rad/s, rad, m/s, m, s, Wb per phase, mode per phase), updated in place;
    * ``c`` commands held for the call: θ_on, θ_off (rad), i_ref (A), extra load (N), grade (rad),
      angle offset (rad), hold-speed flag (1 = dynamometer test: mechanics frozen), the phase
      faults' word;
    * ``p`` packed parameters (SI);
    * ``i_table`` current i(θ, ψ) (A), ``t_table`` torque T(θ, i) (N·m), rows over one period;
    * ``grid`` [1/Δθ (1/rad), 1/Δψ (1/Wb), 1/Δi (1/A), ψ_max of the current table (Wb)];
    * ``y`` outputs, overwritten with the accumulations over this call (J, N·m, A, m, m/s);
    * ``trace`` (rows × 5+2q) filled every ``trace_every`` ≥ 1 sub-steps while rows last
      (pass zero rows for none).

    Returns the number of trace rows written. The paper's model runs in a compiled version of
    its own; with device drops, iron loss or a phase fault, a second version takes the phases
    that have them through :func:`extended_substep` (so that the paper's keeps its speed).
    With ``SimParams.integrator`` = 1 the call goes to the event-driven integrator,
    :func:`.event.advance_event`, instead.
    """
    if p[P_INTEGRATOR] != 0.0:
        return advance_event(x, c, p, i_table, t_table, grid, n_sub, dt, y, trace, trace_every)
    if c[C_FAULTS] != 0.0 or has_losses(p):
        return _advance(x, c, p, i_table, t_table, grid, n_sub, dt, y, trace, trace_every, True)
    return _advance(x, c, p, i_table, t_table, grid, n_sub, dt, y, trace, trace_every, False)


@njit(cache=True, fastmath=FASTMATH)
def _advance(x, c, p, i_table, t_table, grid, n_sub, dt, y, trace, trace_every, extended):
    """:func:`step_plant`, compiled once for each value of ``extended`` (a literal: the
    paper's version has no trace of the extensions)."""
    literally(extended)
    q = int(p[P_PHASES])
    period = p[P_PERIOD]
    stroke = p[P_STROKE]
    r_s = p[P_R_S]
    u_dc = p[P_U_DC]
    half_band = p[P_HALF_BAND]
    chop_level = p[P_CHOP_LEVEL]
    mech = mechanics_constants(p)
    m_g = mech[0]
    m_every = int(p[P_MECH_EVERY])
    losses = has_losses(p)
    # constant factors, hoisted: no division or sine inside the loop
    r_dt = r_s * dt

    inv_d_theta = grid[0]
    inv_d_psi = grid[1]
    inv_d_i = grid[2]
    psi_max = grid[3]
    last_theta = i_table.shape[0] - 2  # last cells of the grids
    last_psi = i_table.shape[1] - 2
    last_i = t_table.shape[1] - 2

    i_ref = c[C_I_REF]
    fault_word = int(c[C_FAULTS])
    hold = c[C_HOLD] != 0.0
    f_load = c[C_F_LOAD]
    f_grade = m_g * math.sin(c[C_GRADE])
    width = c[C_THETA_OFF] - c[C_THETA_ON]
    # The angle shift delays the excitation (paper §3.2): the converter sees θ_k − offset, so the
    # window [θ_on, θ_off) of the seen angle is [θ_on + offset, θ_off + offset) of the true one.
    win_start = c[C_THETA_ON] + c[C_OFFSET]
    win_start -= period * math.floor(win_start / period)

    theta, omega_m, twist, v, dist, time0, psis, modes = load_state(x, q)
    dist0 = dist
    cells = np.zeros((q, 3))  # cached angle row, flux and current columns per phase

    sum_t = 0.0
    sum_t2 = 0.0
    t_min = math.inf
    t_max = -math.inf
    sum_i2 = 0.0
    i_peak = 0.0
    e_dc = 0.0
    e_cu = 0.0
    e_em = 0.0
    e_extra = np.zeros(2)  # device and iron loss (J)
    e_loss = 0.0
    e_grade = 0.0
    sum_v = 0.0
    sum_omega = 0.0
    n_over = 0
    n_rows = trace.shape[0]
    n_rec = 0
    countdown = 0

    th_blk = np.empty(m_every)  # rotor angle at each sub-step of a mechanical block
    t_blk = np.empty(m_every)  # electromagnetic torque at each sub-step of the block
    row_blk = np.empty(m_every, np.int64)  # trace row of each sub-step, −1 for none
    over_blk = np.empty(m_every, np.bool_)
    n0 = 0
    while n0 < n_sub:
        nb = min(m_every, n_sub - n0)
        # θ at the held speed (eq 15) and the trace rows of the block's sub-steps
        blk_rows = False
        for m in range(nb):
            th_blk[m] = theta
            t_blk[m] = 0.0
            over_blk[m] = False
            row_blk[m] = -1
            if n_rec < n_rows:
                if countdown == 0:
                    row_blk[m] = n_rec
                    blk_rows = True
                    n_rec += 1
                    countdown = trace_every
                countdown -= 1
            theta += omega_m * dt
            if theta >= period:
                theta -= period
            elif theta < 0.0:
                theta += period
        sweep = abs(omega_m) * dt * (nb + 1) + 1e-9  # arc of the block, with a rounding margin
        for k in range(q):
            psi = psis[k]
            shift = k * stroke
            if psi <= 0.0:
                _, d = window_position(th_blk[0], shift, win_start, period)
                if d >= width + sweep and d <= period - sweep:
                    # no flux and no window in the block: idle throughout
                    modes[k] = MODE_IDLE
                    if blk_rows:
                        for m in range(nb):
                            if row_blk[m] >= 0:
                                trace[row_blk[m], TR_PHASE + k] = 0.0
                                trace[row_blk[m], TR_PHASE + q + k] = 0.0
                    continue
            mode = modes[k]
            fault = (fault_word >> (2 * k)) & 3
            plain = not extended or (fault == 0 and not losses)  # the paper's converter
            j_f = cells[k, 0]
            kk_f = cells[k, 1]
            kt_f = cells[k, 2]
            j = np.uint64(j_f)
            kk = np.uint64(kk_f)
            kt = np.uint64(kt_f)
            for m in range(nb):
                th, d = window_position(th_blk[m], shift, win_start, period)
                in_win = d < width
                row = row_blk[m]
                if psi <= 0.0 and not in_win:
                    mode = MODE_IDLE
                    if row >= 0:
                        trace[row, TR_PHASE + k] = 0.0
                        trace[row, TR_PHASE + q + k] = 0.0
                    continue
                x_th = th * inv_d_theta
                j, j_f = grid_cell(x_th, j, j_f, last_theta)
                w_th = x_th - j_f
                kk, kk_f = grid_cell(psi * inv_d_psi, kk, kk_f, last_psi)
                alpha, beta = current_affine(i_table, j, w_th, kk, kk_f, inv_d_psi)
                i_ph = alpha + beta * psi
                if i_ph < 0.0:
                    i_ph = 0.0
                if psi > psi_max:
                    over_blk[m] = True
                mode, s = update_hysteresis(mode, i_ph, i_ref, half_band, in_win, chop_level)
                if plain:
                    u = s * u_dc
                    # eq 12, ψ += (u − R·i)·dt with i = α + β·ψ: one multiply-add on the flux's
                    # chain
                    psi_new = psi * (1.0 - beta * r_dt) + (u - r_s * alpha) * dt
                    h, psi_new, i_mid, ended = flux_step_end(psi, psi_new, i_ph, alpha, beta, dt,
                                                             False)
                    if ended and not in_win:
                        mode = MODE_IDLE
                    e_dc += u * i_mid * h
                    e_cu += r_s * i_ph * i_mid * h
                else:
                    mode, u, psi_new, d_dc, d_dev, d_cu, d_fe = extended_substep(
                        p, fault, mode, s, psi, i_ph, alpha, beta, in_win, dt)
                    e_dc += d_dc
                    e_cu += d_cu
                    e_extra[0] += d_dev  # in memory: the common path keeps its registers
                    e_extra[1] += d_fe
                psi = psi_new
                x_i = i_ph * inv_d_i
                kt, kt_f = grid_cell(x_i, kt, kt_f, last_i)
                t_blk[m] += bilinear(t_table, j, w_th, kt, x_i - kt_f)  # eq 13, phase by phase
                sum_i2 += i_ph * i_ph
                if i_ph > i_peak:
                    i_peak = i_ph
                if row >= 0:
                    trace[row, TR_PHASE + k] = i_ph
                    trace[row, TR_PHASE + q + k] = u
            psis[k] = psi
            modes[k] = mode
            cells[k, 0] = j_f
            cells[k, 1] = kk_f
            cells[k, 2] = kt_f
        blk_t = 0.0
        for m in range(nb):
            t_e = t_blk[m]
            if over_blk[m]:
                n_over += 1
            row = row_blk[m]
            if row >= 0:
                trace[row, TR_TIME] = time0 + (n0 + m) * dt
                trace[row, TR_THETA] = th_blk[m]
                trace[row, TR_OMEGA] = omega_m
                trace[row, TR_V] = v
                trace[row, TR_T_E] = t_e
            sum_t += t_e
            sum_t2 += t_e * t_e
            if t_e < t_min:
                t_min = t_e
            if t_e > t_max:
                t_max = t_e
            blk_t += t_e
        n0 += nb

        # mechanics over the block of nb sub-steps: eqs 9–11, 14, 1–6
        h_m = nb * dt
        t_bar = blk_t / nb
        e_em += t_bar * omega_m * h_m
        sum_v += v * nb
        sum_omega += omega_m * nb
        dist += v * h_m
        if hold:
            continue
        omega_m, twist, v, d_loss, d_grade = advance_mechanics(
            t_bar, omega_m, twist, v, h_m, f_grade, f_load, mech)
        e_loss += d_loss
        e_grade += d_grade

    store_state(x, psis, modes, theta, omega_m, twist, v, dist,
                time0 + n_sub * dt)  # exact: summing the sub-steps would drift
    inv_n = 1.0 / max(n_sub, 1)
    mean_t = sum_t * inv_n
    store_outputs(y, mean_t, t_min if n_sub > 0 else 0.0, t_max if n_sub > 0 else 0.0,
                  math.sqrt(max(sum_t2 * inv_n - mean_t * mean_t, 0.0)),
                  math.sqrt(sum_i2 * inv_n / q), i_peak, e_dc, e_cu, e_em, e_loss, e_grade,
                  dist - dist0, sum_v * inv_n, sum_omega * inv_n, n_over, e_extra[0],
                  e_extra[1])
    return n_rec
