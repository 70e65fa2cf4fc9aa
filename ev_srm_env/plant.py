"""The plant as a Python object: validates commands at the boundary, owns state and buffers, and
calls the compiled :func:`ev_srm_env.kernels.plant.step_plant`.

Everything here is SI (radians, A, N, s); degrees appear only in the env and in plots.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import NamedTuple

import numpy as np

from .faults import fault_word
from .kernels import layout as L
from .kernels.plant import step_plant
from .magnetics import MagneticTables, field_energy, tables_from_motor
from .params import PlantParams, get_preset


def pack_params(params: PlantParams) -> np.ndarray:
    """The kernel's parameter vector (layout ``P_*`` of :mod:`ev_srm_env.kernels.layout`)."""
    m, c, d, v = params.motor, params.converter, params.drivetrain, params.vehicle
    p = np.empty(L.N_PARAMS)
    p[L.P_PHASES] = m.phases
    p[L.P_PERIOD] = m.period
    p[L.P_STROKE] = m.stroke
    p[L.P_R_S] = m.r_s
    p[L.P_J_M] = m.j_m
    p[L.P_B_M] = m.b_m
    p[L.P_U_DC] = c.u_dc
    p[L.P_HALF_BAND] = 0.5 * c.band
    p[L.P_CHOP_LEVEL] = 0.0 if c.soft_chopping else -1.0
    p[L.P_GEAR] = d.gear_ratio
    p[L.P_K_C] = d.k_coupling
    p[L.P_K_SH] = d.k_sh
    p[L.P_D_SH] = d.d_sh
    p[L.P_MASS] = v.mass
    p[L.P_K_M] = v.k_m
    p[L.P_R_WHEEL] = v.r_wheel
    p[L.P_B_A] = v.b_a
    p[L.P_C_0] = v.c_0
    p[L.P_C_1] = v.c_1
    p[L.P_AERO] = 0.5 * v.rho_air * v.c_d * v.a_f
    p[L.P_V_WIND] = v.v_wind
    p[L.P_G] = v.g
    p[L.P_MECH_EVERY] = params.sim.mech_every
    p[L.P_INTEGRATOR] = params.sim.integrator
    p[L.P_DT_MAX] = params.sim.dt_max
    losses = params.losses
    p[L.P_V_ON] = 2.0 * losses.v_switch
    p[L.P_V_FREE] = losses.v_switch + losses.v_diode
    p[L.P_V_DIODES] = 2.0 * losses.v_diode
    p[L.P_G_FE] = losses.g_fe
    return p


class PeriodResult(NamedTuple):
    """What one :meth:`Plant.step` accumulated (layout ``Y_*``), SI units."""

    t_e_mean: float
    """Mean electromagnetic torque (N·m)."""
    t_e_min: float
    """Smallest electromagnetic torque (N·m)."""
    t_e_max: float
    """Largest electromagnetic torque (N·m); ripple = t_e_max − t_e_min."""
    t_e_std: float
    """Standard deviation of the electromagnetic torque (N·m)."""
    i_rms: float
    """RMS phase current, mean square over all phases (A)."""
    i_peak: float
    """Peak phase current (A)."""
    e_dc: float
    """Net energy drawn from the DC link (J), negative when regenerating."""
    e_cu: float
    """Copper loss (J)."""
    e_em: float
    """Electromagnetic work ∫T_e·ω_m dt (J)."""
    e_loss: float
    """Mechanical dissipation in drivetrain and road load, extra load included (J)."""
    e_grade: float
    """Work against gravity (J)."""
    distance: float
    """Distance travelled (m), signed."""
    v_mean: float
    """Mean vehicle velocity (m/s)."""
    omega_mean: float
    """Mean motor speed (rad/s)."""
    overflow: float
    """Sub-steps in which a flux left the current table (extrapolated); 0 in normal use."""
    e_device: float
    """Conduction loss of the converter's switches and diodes (J); 0 without
    :class:`~ev_srm_env.params.LossParams` drops."""
    e_iron: float
    """Iron (core) loss (J); 0 without a :class:`~ev_srm_env.params.LossParams` conductance."""


class StoredEnergy(NamedTuple):
    """Energy held in the plant's state (J)."""

    kinetic: float
    """½·J·ω_m² + ½·K_m·m·V²."""
    elastic: float
    """½·K_sh·twist² of the shaft."""
    magnetic: float
    """Σ_k (ψ_k·i_k − W'_k) of the phase windings."""


class Plant:
    """One vehicle driven by an SRM: the compiled plant with validated commands.

    ``Plant(params, tables)`` takes the default preset
    (:data:`~ev_srm_env.params.DEFAULT_PRESET`) and the analytic tables of its motor by
    default. :meth:`step` holds the commands for ``n_sub`` sub-steps of ``params.sim.dt`` and
    returns a :class:`PeriodResult`.
    """

    def __init__(self, params: PlantParams | None = None, tables: MagneticTables | None = None):
        self.params = (get_preset() if params is None else params).check()
        self.tables = tables_from_motor(self.params) if tables is None else tables.check()
        if abs(self.tables.period - self.params.motor.period) > 1e-9:
            raise ValueError(
                f"tables cover a period of {math.degrees(self.tables.period):.6g} deg but the "
                f"motor's is {math.degrees(self.params.motor.period):.6g} deg")
        self.phases = int(self.params.motor.phases)
        self.dt = float(self.params.sim.dt)
        self.p = pack_params(self.params)
        self.grid = self.tables.grid()
        self.state = np.zeros(L.state_size(self.phases))
        self.cmd = np.zeros(L.N_CMD)
        self.out = np.zeros(L.N_OUT)
        self._no_trace = np.zeros((0, L.trace_width(self.phases)))
        self.reset()

    def set_params(self, params: PlantParams) -> None:
        """Swap the drivetrain, vehicle or converter parameters (domain randomisation); the motor
        and the numerical settings must stay, since the tables were built for them."""
        params = params.check()
        if params.motor != self.params.motor or params.sim != self.params.sim:
            raise ValueError("set_params cannot change the motor or the sim settings: the "
                             "magnetic tables and buffers were built for them; make a new Plant")
        self.params = params
        self.p[:] = pack_params(params)

    def adopt_buffers(self, state: np.ndarray, p: np.ndarray) -> None:
        """Keep the state and the packed parameters in the given arrays (rows of a batch's
        arrays, so that many plants step in one compiled call); their contents are copied in."""
        if state.shape != self.state.shape or p.shape != self.p.shape or state.dtype != float:
            raise ValueError(f"buffers must be float64 of shapes {self.state.shape} and "
                             f"{self.p.shape}")
        state[:] = self.state
        p[:] = self.p
        self.state, self.p = state, p

    def reset(self, v: float = 0.0, theta: float = 0.0) -> None:
        """Rest state with vehicle velocity ``v`` (m/s), the motor turning with it (eqs 11, 16),
        no flux, and rotor angle ``theta`` (rad)."""
        if not (math.isfinite(v) and math.isfinite(theta)):
            raise ValueError(f"reset needs finite v and theta, got {v!r}, {theta!r}")
        d, veh = self.params.drivetrain, self.params.vehicle
        self.state[:] = 0.0
        self.state[L.X_V] = v
        self.state[L.X_OMEGA] = d.gear_ratio * v / veh.r_wheel
        self.state[L.X_THETA] = theta % self.params.motor.period

    def step(self, theta_on: float, theta_off: float, i_ref: float, n_sub: int, *,
             f_load: float = 0.0, grade: float = 0.0, offset: float = 0.0,
             hold_speed: bool = False, trace_every: int = 0,
             faults: Mapping[int, str] | int = 0) -> tuple[PeriodResult, np.ndarray | None]:
        """Advance ``n_sub`` sub-steps with the commands held: turn-on and turn-off angles (rad,
        relative to each phase's unaligned position), current reference (A), extra load force (N,
        opposing motion), grade (rad) and the angle shift that delays the excitation (rad: the
        converter sees θ − offset, like a lagging position sensor). ``hold_speed`` runs a
        dynamometer test: the speeds stay as they are, the rotor turns at ω_m, and ``e_em`` is the
        work delivered to the dynamometer (the mechanical losses are then not accumulated).

        ``faults`` are the phase faults in force (:func:`ev_srm_env.faults.fault_word`: a mapping
        such as ``{1: "open"}``, or a word); none by default.

        With ``trace_every`` = m > 0 also returns every m-th sub-step as rows of
        time, θ, ω_m, V, T_e, i_k, u_k (layout ``TR_*``; u_k the winding's voltage); otherwise
        ``None``.
        """
        self._set_commands(theta_on, theta_off, i_ref, f_load, grade, offset)
        self.cmd[L.C_FAULTS] = fault_word(faults, self.phases)
        self.cmd[L.C_HOLD] = 1.0 if hold_speed else 0.0
        n_sub = _positive_int(n_sub, "n_sub")
        every = _positive_int(trace_every, "trace_every") if trace_every else 1
        trace = (np.zeros((-(-n_sub // every), L.trace_width(self.phases))) if trace_every
                 else self._no_trace)
        rows = step_plant(self.state, self.cmd, self.p, self.tables.current, self.tables.torque,
                          self.grid, n_sub, self.dt, self.out, trace, every)
        if not math.isfinite(float(self.state.sum())):  # any NaN or inf makes the sum so
            raise FloatingPointError(f"the plant state became non-finite: {self.state.tolist()}")
        return PeriodResult(*self.out.tolist()), (trace[:rows] if trace_every else None)

    def _set_commands(self, theta_on, theta_off, i_ref, f_load, grade, offset) -> None:
        values = (theta_on, theta_off, i_ref, f_load, grade, offset)
        try:  # the common case in one pass: every value a finite real number
            finite = all(math.isfinite(x) for x in values) and not any(
                isinstance(x, bool) for x in values)
        except TypeError:
            finite = False
        if not finite:
            names = ("theta_on", "theta_off", "i_ref", "f_load", "grade", "offset")
            for name, value in zip(names, values, strict=True):
                if (isinstance(value, bool) or not isinstance(value, (int, float, np.floating,
                                                                       np.integer))
                        or not math.isfinite(value)):
                    raise ValueError(f"{name} must be a finite number, got {value!r}")
        period, i_max = self.params.motor.period, self.params.converter.i_max
        # angles beyond a period or two are almost surely a unit mistake, and would lose
        # precision in the kernel's wrap
        for name, value, limit in (("theta_on", theta_on, period), ("theta_off", theta_off,
                                   2 * period), ("offset", offset, period)):
            if abs(value) > limit:
                raise ValueError(f"{name} must be within ±{limit:.6g} rad, got {value!r} "
                                 f"(radians, relative to the unaligned position)")
        if not 0.0 < theta_off - theta_on < period:
            raise ValueError(f"theta_off − theta_on must be in (0, {period:.6g}) rad (one period),"
                             f" got theta_on = {theta_on!r}, theta_off = {theta_off!r}")
        if not 0.0 <= i_ref <= i_max:
            raise ValueError(
                f"i_ref must be in [0, {i_max}] A (the converter limit), got {i_ref!r}")
        if f_load < 0.0:
            raise ValueError(f"f_load must be ≥ 0 N (it opposes motion), got {f_load!r}")
        if not abs(grade) < 0.5 * math.pi:
            raise ValueError(f"grade must be in (−π/2, π/2) rad, got {grade!r}")
        self.cmd[L.C_THETA_ON] = theta_on
        self.cmd[L.C_THETA_OFF] = theta_off
        self.cmd[L.C_I_REF] = i_ref
        self.cmd[L.C_F_LOAD] = f_load
        self.cmd[L.C_GRADE] = grade
        self.cmd[L.C_OFFSET] = offset

    @property
    def v(self) -> float:
        """Vehicle velocity (m/s)."""
        return float(self.state[L.X_V])

    @property
    def omega_m(self) -> float:
        """Motor speed (rad/s)."""
        return float(self.state[L.X_OMEGA])

    @property
    def time(self) -> float:
        """Simulated time (s)."""
        return float(self.state[L.X_TIME])

    @property
    def psi(self) -> np.ndarray:
        """Phase flux linkages (Wb), a copy."""
        return self.state[L.X_PSI:L.X_PSI + self.phases].copy()

    def phase_angles(self) -> np.ndarray:
        """True electrical angle of each phase within the period (rad)."""
        m = self.params.motor
        return np.mod(self.state[L.X_THETA] - np.arange(self.phases) * m.stroke, m.period)

    def energy(self) -> StoredEnergy:
        """Energy stored in the state: kinetic, shaft-elastic and magnetic (J)."""
        m, d, veh = self.params.motor, self.params.drivetrain, self.params.vehicle
        s = self.state
        kinetic = 0.5 * m.j_m * s[L.X_OMEGA] ** 2 + 0.5 * veh.k_m * veh.mass * s[L.X_V] ** 2
        magnetic = sum(field_energy(self.tables, th, psi)
                       for th, psi in zip(self.phase_angles(), self.psi, strict=True))
        return StoredEnergy(float(kinetic), float(0.5 * d.k_sh * s[L.X_TWIST] ** 2),
                            float(magnetic))


def _positive_int(value, name: str) -> int:
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < 1:
        raise ValueError(f"{name} must be a positive integer, got {value!r}")
    return int(value)
