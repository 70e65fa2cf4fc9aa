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
"""

from numba import njit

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
