"""An independent, slow reference of the plant, written from the paper's equations.

It shares nothing with the compiled kernels but the parameter tuples: the current comes from a
Newton solve of the analytic ψ(θ, i) = ψ (no tables), the torque from the closed-form co-energy
derivative, the converter from the switching table, and every state advances together by plain
explicit Euler each sub-step (no multi-rate mechanics). Python floats, one sub-step at a time.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

from ev_srm_env.params import PlantParams


def _shape(theta: float, period: float) -> tuple[float, float]:
    """f(θ) = 3x² − 2x³ and df/dθ, x the normalised distance from unaligned."""
    th = theta % period
    half = 0.5 * period
    if th <= half:
        x, sign = th / half, 1.0
    else:
        x, sign = (period - th) / half, -1.0
    return 3 * x * x - 2 * x ** 3, sign * 6 * x * (1 - x) / half


def flux(theta: float, i: float, p: PlantParams) -> float:
    m = p.motor
    k1 = m.psi_m - m.l_sat * m.i_m
    k2 = (m.l_d - m.l_sat) / k1
    f, _ = _shape(theta, m.period)
    return m.l_q * i + f * ((m.l_sat - m.l_q) * i + k1 * (1 - math.exp(-k2 * i)))


def current(theta: float, psi: float, p: PlantParams) -> float:
    """Solve ψ(θ, i) = psi by Newton from i = 0 (ψ is concave in i: monotone convergence)."""
    if psi <= 0.0:
        return 0.0
    m = p.motor
    k1 = m.psi_m - m.l_sat * m.i_m
    k2 = (m.l_d - m.l_sat) / k1
    f, _ = _shape(theta, m.period)
    i = 0.0
    for _ in range(100):
        g = flux(theta, i, p) - psi
        dg = m.l_q + f * ((m.l_sat - m.l_q) + k1 * k2 * math.exp(-k2 * i))
        step = g / dg
        i -= step
        if abs(step) < 1e-13:
            break
    return i


def torque(theta: float, i: float, p: PlantParams) -> float:
    m = p.motor
    k1 = m.psi_m - m.l_sat * m.i_m
    k2 = (m.l_d - m.l_sat) / k1
    _, df = _shape(theta, m.period)
    g = 0.5 * (m.l_sat - m.l_q) * i * i + k1 * (i - (1 - math.exp(-k2 * i)) / k2)
    return df * g


@dataclass
class ReferencePlant:
    params: PlantParams
    theta: float = 0.0
    omega_m: float = 0.0
    twist: float = 0.0
    v: float = 0.0
    dist: float = 0.0
    psi: list[float] = field(default_factory=list)
    on: list[int] = field(default_factory=list)  # 1 switched on, 0 chopping, -1 outside window
    e_dc: float = 0.0

    def __post_init__(self):
        q = int(self.params.motor.phases)
        self.psi = [0.0] * q
        self.on = [-1] * q

    def run(self, theta_on, theta_off, i_ref, n_sub, f_load=0.0, grade=0.0, offset=0.0):
        """Advance n_sub sub-steps; returns the mean electromagnetic torque (N·m)."""
        p = self.params
        m, c, d, veh = p.motor, p.converter, p.drivetrain, p.vehicle
        dt = p.sim.dt
        q = int(m.phases)
        period = m.period
        hb = 0.5 * c.band
        sum_t = 0.0
        for _ in range(n_sub):
            t_e = 0.0
            new_psi = list(self.psi)
            for k in range(q):
                th = (self.theta - k * m.stroke) % period
                seen = (th + offset - theta_on) % period
                in_window = seen < theta_off - theta_on
                i = current(th, self.psi[k], p)
                if in_window:
                    if self.on[k] < 0:  # entering the window
                        self.on[k] = 1 if i < i_ref else 0
                    if i >= i_ref + hb:
                        self.on[k] = 0
                    elif i <= i_ref - hb:
                        self.on[k] = 1
                    if self.on[k] == 1:
                        u = c.u_dc
                    else:
                        u = 0.0 if c.soft_chopping else -c.u_dc
                else:
                    self.on[k] = -1
                    u = -c.u_dc if self.psi[k] > 0 else 0.0
                new_psi[k] = max(self.psi[k] + (u - m.r_s * i) * dt, 0.0)
                self.e_dc += u * i * dt
                t_e += torque(th, i, p)
            # mechanics, eqs 9-11, 14-15, 1-6
            omega_l = d.gear_ratio * self.v / veh.r_wheel
            t_sh = d.k_sh * self.twist + d.d_sh * (self.omega_m - omega_l)
            f_tr = d.gear_ratio * (t_sh - d.k_coupling * omega_l) / veh.r_wheel
            v_air = self.v + veh.v_wind
            f_other = (veh.b_a * omega_l / d.gear_ratio / veh.r_wheel
                       + 0.5 * veh.rho_air * veh.c_d * veh.a_f * v_air * abs(v_air)
                       + veh.mass * veh.g * math.sin(grade))
            f_dry = veh.mass * veh.g * (veh.c_0 + veh.c_1 * self.v ** 2) + f_load
            f_net = f_tr - f_other
            m_eff = veh.k_m * veh.mass
            if self.v == 0.0 and abs(f_net) <= f_dry:
                v_new = 0.0
            else:
                direction = math.copysign(1.0, self.v if self.v != 0.0 else f_net)
                v_new = self.v + (f_net - direction * f_dry) / m_eff * dt
                if v_new * self.v < 0.0:
                    v_new = 0.0
            omega_new = self.omega_m + (t_e - t_sh - m.b_m * self.omega_m) / m.j_m * dt
            self.twist += (self.omega_m - omega_l) * dt
            self.theta = (self.theta + self.omega_m * dt) % period
            self.dist += self.v * dt
            self.omega_m, self.v, self.psi = omega_new, v_new, new_psi
            sum_t += t_e
        return sum_t / n_sub
