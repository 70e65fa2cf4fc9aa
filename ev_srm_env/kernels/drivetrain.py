"""Mechanical shaft (eq 9) and gear coupling with viscous drag (eqs 10–11), and the mechanical
step of the rotor, shaft and vehicle that both integrators take."""

from numba import njit

from . import FASTMATH
from .layout import (
    P_AERO,
    P_B_A,
    P_B_M,
    P_C_0,
    P_C_1,
    P_D_SH,
    P_G,
    P_GEAR,
    P_J_M,
    P_K_C,
    P_K_M,
    P_K_SH,
    P_MASS,
    P_R_WHEEL,
    P_V_WIND,
)
from .vehicle import advance_velocity, road_load


@njit(cache=True)
def shaft_torque(twist, omega_m, omega_l, k_sh, d_sh):
    """Shaft torque T_sh = K_sh·∫(ω_m − ω_l)dt + D_sh·(ω_m − ω_l) (N·m), eq 9.

    ``twist`` is ∫(ω_m − ω_l)dt (rad), ``omega_m`` and ``omega_l`` the motor-end and load-end
    speeds (rad/s), ``k_sh`` (N·m/rad), ``d_sh`` (N·m·s/rad).
    """
    return k_sh * twist + d_sh * (omega_m - omega_l)


@njit(cache=True)
def coupling_torque(t_in, omega_in, gear_ratio, k_c):
    """Tractive torque at the wheel T_TR = GR·(T_m − K·ω_m) (N·m), eq 10.

    ``t_in`` is the torque into the coupling (N·m; the shaft torque here), ``omega_in`` its speed
    (rad/s; GR times the wheel speed, eq 11), ``gear_ratio`` GR (-), ``k_c`` K (N·m·s/rad).
    """
    return gear_ratio * (t_in - k_c * omega_in)


@njit(cache=True)
def mechanics_constants(p):
    """The mechanics' parameters from the packed vector ``p`` (layout ``P_*``), with the
    divisions hoisted out of the integrators' loops, as the tuple :func:`advance_mechanics`
    takes: m·g (N), b_m (N·m·s/rad), K_sh (N·m/rad), D_sh (N·m·s/rad), GR (-), K
    (N·m·s/rad), GR/r (1/m), 1/r (1/m), 1/J_m (1/(kg·m²)), 1/(K_m·m) (1/kg), b_a/r² (N·s/m),
    c_0 (-), c_1 (s²/m²), ½ρ·C_D·A_f (kg/m), the head-wind (m/s)."""
    r_wheel = p[P_R_WHEEL]
    mass = p[P_MASS]
    gear = p[P_GEAR]
    return (mass * p[P_G], p[P_B_M], p[P_K_SH], p[P_D_SH], gear, p[P_K_C], gear / r_wheel,
            1.0 / r_wheel, 1.0 / p[P_J_M], 1.0 / (p[P_K_M] * mass),
            p[P_B_A] / (r_wheel * r_wheel), p[P_C_0], p[P_C_1], p[P_AERO], p[P_V_WIND])


@njit(cache=True, fastmath=FASTMATH)
def advance_mechanics(t_bar, omega_m, twist, v, h_m, f_grade, f_load, mech):
    """One mechanical step of ``h_m`` (s) at the mean electromagnetic torque ``t_bar`` (N·m):
    rotor eq 14, shaft eq 9, coupling eqs 10–11, tractive force eq 5, vehicle eqs 1–6.

    States: ``omega_m`` (rad/s), ``twist`` (rad), ``v`` (m/s). Forces: ``f_grade`` = m·g·sin φ,
    ``f_load`` (N). ``mech``: the parameters of :func:`mechanics_constants`.

    Semi-implicit Euler: the speeds from the forces at the start, then the twist from the new
    speeds, which keeps the shaft oscillator's energy bounded (explicit Euler pumps it).
    Returns the new ``(omega_m, twist, v)``, the mechanical dissipation and the work against
    gravity over the step (J)."""
    (m_g, b_m, k_sh, d_sh, gear, k_c, gear_over_r, inv_r, inv_j, inv_m_eff, axle, c_0, c_1,
     aero, v_wind) = mech
    omega_l = gear_over_r * v
    slip = omega_m - omega_l
    t_sh = shaft_torque(twist, omega_m, omega_l, k_sh, d_sh)
    f_tr = coupling_torque(t_sh, omega_l, gear, k_c) * inv_r
    f_smooth, f_coulomb = road_load(v, f_grade, f_load, m_g, axle, c_0, c_1, aero, v_wind)
    v_new, f_fr = advance_velocity(v, f_tr - f_smooth, f_coulomb, h_m * inv_m_eff)
    e_loss = ((b_m * omega_m * omega_m + d_sh * slip * slip + k_c * omega_l * omega_l)
              + (f_smooth - f_grade - f_fr) * v) * h_m
    e_grade = f_grade * v * h_m
    omega_m += (t_bar - t_sh - b_m * omega_m) * h_m * inv_j
    twist += (omega_m - gear_over_r * v_new) * h_m
    return omega_m, twist, v_new, e_loss, e_grade
