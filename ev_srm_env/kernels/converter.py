"""Asymmetric half-bridge converter with hysteresis current control, one phase.

Each phase has two switches and two diodes. The phase voltage u = s·V_dc is set by the switching
function s:

========  =========================  ======  ==========================================
mode      switches                   s       when
========  =========================  ======  ==========================================
IDLE      both off, no current       0       outside the window, flux zero
ON        both on                    +1      in [θ_on, θ_off) and i below the upper band
CHOP      hard: both off (diodes)    −1      in the window after i ≥ i_ref + band/2,
          soft: one off (freewheel)  0       until i ≤ i_ref − band/2
DEMAG     both off (diodes)          −1      after θ_off, until the flux is zero
========  =========================  ======  ==========================================

The diodes block reverse current: the plant clamps the flux, hence the current, at zero. On entering
the window a phase switches on if its current is below i_ref, so i_ref = 0 excites nothing and a
reference below half the band gives one pulse per stroke.

Beyond the paper (opt-in, :class:`ev_srm_env.params.LossParams`): while current flows, the devices
in its path drop their forward voltages, so the winding sees u = s·V_dc − drop with drop = 2·V_sw
(both switches), V_sw + V_d (a switch and a diode, freewheeling) or 2·V_d (both diodes), and the
converter dissipates drop·i (:func:`device_drop`). The paper's model has no drops.

Phase faults (:func:`faulted_switching`, codes ``PHASE_*`` of :mod:`.layout`), one per phase:

* open: both switches open-circuit (a lost gate drive, or both failed open): the diodes return
  the phase's energy (s = −1) and from then on no current flows;
* stuck off: one switch open-circuit: the other and a diode can only freewheel, so s ≤ 0 and a
  phase without current stays without;
* stuck on: one switch short-circuited (closed for good): the current can no longer be driven
  down by −V_dc, only freewheel (s ≥ 0), so it outlives θ_off into the generating region.
"""

from numba import njit

from .layout import (
    P_G_FE,
    P_V_DIODES,
    P_V_FREE,
    P_V_ON,
    PHASE_OPEN,
    PHASE_STUCK_OFF,
    PHASE_STUCK_ON,
)

MODE_IDLE = 0
MODE_ON = 1
MODE_CHOP = 2
MODE_DEMAG = 3


@njit(cache=True)
def update_hysteresis(mode, i_ph, i_ref, half_band, in_window, chop_level):
    """Next converter mode and switching function s (u = s·V_dc) of one phase.

    ``mode`` is the previous MODE_*, ``i_ph`` the phase current (A), ``i_ref`` the reference (A),
    ``half_band`` half the hysteresis band (A), ``in_window`` whether the phase angle lies in
    [θ_on, θ_off), ``chop_level`` s in the chopping state (−1 hard, 0 soft).
    """
    if not in_window:
        return MODE_DEMAG, -1.0
    if i_ph >= i_ref + half_band:
        mode = MODE_CHOP
    elif i_ph <= i_ref - half_band:
        mode = MODE_ON
    elif mode != MODE_ON and mode != MODE_CHOP:
        mode = MODE_ON if i_ph < i_ref else MODE_CHOP  # entering the window within the band
    if mode == MODE_ON:
        return mode, 1.0
    return mode, chop_level


@njit(cache=True)
def faulted_switching(fault, mode, s):
    """Mode and switching function s of a faulted phase, from the healthy controller's ``mode``
    and ``s`` and the phase's ``fault`` code (``PHASE_*``; healthy returns them unchanged).

    With soft chopping (s = 0, one switch off) this takes the freewheel to run through the
    stuck switch (stuck on) or the healthy one (stuck off); if the controller chopped with the
    failed device instead, the phase would see +V_dc or −V_dc there. Hard chopping (the
    default) has no such choice."""
    if fault == PHASE_OPEN:
        return MODE_DEMAG, -1.0  # the diodes conduct while there is current; the flux clamps
    if fault == PHASE_STUCK_OFF and s > 0.0:
        return MODE_CHOP, 0.0  # the healthy switch and a diode freewheel
    if fault == PHASE_STUCK_ON and s < 0.0:
        return mode, 0.0  # the stuck switch and a diode freewheel
    return mode, s


@njit(cache=True)
def device_drop(s, v_on, v_free, v_diodes):
    """Forward voltage (V) of the devices carrying a phase current under switching function
    ``s``: ``v_on`` = 2·V_sw for s = +1, ``v_free`` = V_sw + V_d for 0, ``v_diodes`` = 2·V_d
    for −1."""
    if s > 0.0:
        return v_on
    if s < 0.0:
        return v_diodes
    return v_free


@njit(cache=True)
def window_position(theta, shift, win_start, period):
    """Phase angle θ_k = θ − shift and its distance past the window start, both in
    [0, period) (rad), from the rotor angle ``theta`` in [0, period), the phase's ``shift``
    (k·stroke, < period) and ``win_start`` (θ_on + offset, in [0, period))."""
    th = theta - shift
    if th < 0.0:
        th += period
    d = th - win_start
    if d < 0.0:
        d += period
    return th, d


@njit(cache=True)
def has_losses(p):
    """Whether the packed parameters ``p`` switch on a device drop or the iron loss."""
    return p[P_V_ON] > 0.0 or p[P_V_FREE] > 0.0 or p[P_V_DIODES] > 0.0 or p[P_G_FE] > 0.0
