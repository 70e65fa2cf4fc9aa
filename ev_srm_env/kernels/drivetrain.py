"""Mechanical shaft (eq 9) and gear coupling with viscous drag (eqs 10–11)."""

from numba import njit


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
