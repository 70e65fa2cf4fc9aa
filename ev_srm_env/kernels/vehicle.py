"""Road load and longitudinal vehicle dynamics (eqs 1–7)."""

from numba import njit


@njit(cache=True)
def road_load(v, f_grade, f_load, m_g, axle, c_0, c_1, aero, v_wind):
    """Forces opposing the vehicle (N), eqs 2–4 and the bracket of eq 6.

    ``v`` velocity (m/s), ``f_grade`` = m·g·sin φ (N), ``f_load`` extra load (N) ≥ 0,
    ``m_g`` = m·g (N), ``axle`` = b_a/r² (N·s/m, eqs 3–4: F_a = b_a·ω_a/r with ω_a = V/r),
    ``c_0`` (-), ``c_1`` (s²/m²), ``aero`` = ½ρ·C_D·A_f (kg/m), ``v_wind`` head-wind V_0 (m/s).
    Constant factors come precomputed: this runs every sub-step.

    Returns ``(f_smooth, f_coulomb)``: ``f_smooth`` = axle drag + aerodynamic drag on the air
    speed V + V_0 + gravity, signed, positive backwards; ``f_coulomb`` ≥ 0 the magnitude of the
    forces that oppose motion and hold a stopped vehicle: rolling resistance m·g·(C_0 + C_1·V²)
    and the extra load. eq 6 writes the latter with sgn(V_XT); :func:`advance_velocity` applies
    them as dry friction so that they never push. Following eq 6 the rolling resistance uses m·g,
    not m·g·cos φ.
    """
    v_air = v + v_wind
    f_smooth = axle * v + aero * v_air * abs(v_air) + f_grade
    f_coulomb = m_g * (c_0 + c_1 * v * v) + f_load
    return f_smooth, f_coulomb


@njit(cache=True)
def advance_velocity(v, f_net, f_coulomb, dt_over_m):
    """One explicit step of K_m·m·dV/dt = F_TR − F_a − F_RL (eq 1) with dry friction.

    ``v`` (m/s), ``f_net`` = F_TR minus the smooth resistive forces (N), ``f_coulomb`` ≥ 0 (N),
    ``dt_over_m`` = dt/(K_m·m) (s/kg). The dry friction opposes the motion; a stopped vehicle
    stays stopped while |f_net| ≤ f_coulomb, and a velocity that would change sign within a step
    stops at zero instead, so the friction never drives the vehicle nor chatters around zero.
    Returns ``(v_new, f_friction)`` with the friction force applied (N, signed, opposing v).
    """
    if v > 0.0:
        f_fr = -f_coulomb
    elif v < 0.0:
        f_fr = f_coulomb
    elif f_net > f_coulomb:
        f_fr = -f_coulomb
    elif f_net < -f_coulomb:
        f_fr = f_coulomb
    else:
        return 0.0, -f_net
    v_new = v + (f_net + f_fr) * dt_over_m
    if v * v_new < 0.0:
        v_new = 0.0
    return v_new, f_fr
