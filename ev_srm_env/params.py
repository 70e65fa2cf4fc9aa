"""Plant parameters: NamedTuples of floats per subsystem, SI units, with presets and validation.

Every field is a float in SI units (counts such as the number of phases are integral floats so the
compiled kernels see one type). Each subsystem has a ``check()`` method that returns the tuple
unchanged or raises ``ValueError`` naming the offending field; :meth:`PlantParams.check` checks all
of them plus the cross-subsystem conditions.

Presets
-------
:data:`DEFAULT_PRESET` is :func:`paper_8_6_arcs`, the calibration on pole arcs (below):
``Plant()``, ``EVSRMEnv()``, ``EVSRM-v2`` and the paper reproduction take it. ``EVSRM-v0`` and
``EVSRM-v1`` keep :func:`paper_1hp_8_6`, the plant the benchmark's classical gains, ripple map and
shipped agent were tuned and trained on, so that an id's dynamics never change.

Preset :func:`paper_1hp_8_6`: the first calibration (``EVSRM-v0``, ``EVSRM-v1``)
-------------------------------------------------------------------------------
* Vehicle: the appendix of the paper (m = 50 kg, K_m = 1.1, r = 0.1 m, b_a = 0.3, C_0 = 0.01,
  C_1 ≪ C_0, ρ = 1.225 kg/m³, C_D = 0.3, A_f = 0.5 m², V_0 = 0). The gear ratio is computed from
  eq 8 with N_m,max = 600 rpm and v_max = 0.6 m/s: GR = π·600·0.1 / (30·0.6) = 10.47.
* Motor: a 1 HP class 4-phase 8/6 SRM (R = 2.15 Ω, L_q = 15 mH, L_d = 0.30 H, L_sat = 5 mH,
  I_m = 6 A, ψ_m = 0.29 Wb, J = 0.004 kg·m², B = 5e-4 N·m·s/rad). With the magnetisation model of
  :mod:`ev_srm_env.magnetics` these give a peak static torque of 3.30 N·m at 6 A. The paper
  gives none of these values: they are assumed, chosen so that the machine's torque and
  inductance ratio L_d/L_q = 20 are those of a small 8/6 machine and the paper's claims hold at
  24 V (the sensitivity study, ``python scripts/sensitivity.py --preset paper_1hp_8_6``,
  states how far they hold).
  The pole arcs default to half the rotor pole pitch each (no flat inductance zones), the
  profile this calibration was made with; literature-typical 8/6 arcs (β_s ≈ 21°, β_r ≈ 23°,
  inside Lawrenson's feasible triangle β_s ≥ stroke, β_r ≥ β_s, β_s + β_r ≤ 2π/N_r) give a flat
  unaligned zone of 8° either side, with which the calibration fails (the study's ``arcs``
  rows).
  "1 HP" is the paper's label for the machine class, not this model's rating: on the paper's
  50 kg vehicle at up to 0.6 m/s (600 rpm) the drive delivers at most about 110 W of shaft
  power, a seventh of 1 HP (746 W): the largest period-mean T_e·ω_m of the look-up-table
  controller on ``paper_cycle`` and ``paper_braking`` is 105 and 110 W, of the fixed-angle one
  62 W (``agents.evaluate.evaluate("lut", "paper_braking")``'s record, ``t_e_mean·omega_m``).
  At 600 rpm 746 W would need 11.9 N·m, 3.6 × the peak static torque.
* Converter: 24 V DC bus, 6 A phase current limit, 0.1 A hysteresis band (total).
  The bus voltage is a calibration: the paper gives no voltage. With this motor and a 50 kg vehicle
  at 0.6 m/s the drive is voltage-limited near top speed only for a bus of about 22–26 V (the
  project's calibration study); that voltage limit is what separates the paper's two controllers,
  fixed angles (θ_on = 1°, θ_off = 16°) against an advanced turn-on with θ_off = 25°. At 200 V the
  current reaches 6 A within L_q·I/V_dc = 0.45 ms of turn-on, under 2° even at 600 rpm, so the
  advance buys little and both controllers behave almost identically (the calibration study's
  finding; the closed-loop controllers will confirm it on the paper's cycle).
* Drivetrain: a shaft (eq 9) tuned to a natural frequency of 100 Hz with damping ratio 0.7
  (:func:`shaft_for_mode`), far above the ≈ 10 rad/s (1.6 Hz) speed loop and well damped; a
  coupling viscous drag (eq 10) of 1e-3 N·m·s/rad (assumed: 0.06 N·m, about 4 W, at 600 rpm).

Preset :func:`paper_8_6_arcs`: the calibration on pole arcs
--------------------------------------------------------------
The default (:data:`DEFAULT_PRESET`). :func:`paper_1hp_8_6` needs half-pitch arcs (no flat
inductance zone), which no real 8/6 machine has, and its claims fail at +10 % bus voltage. This
preset is the same vehicle, drivetrain and magnetisation curve on a machine with pole arcs,
recalibrated so that the paper's seven claims hold with margin:

* Pole arcs β_s = 21°, β_r = 23°: inside Lawrenson's feasible triangle for an 8/6 machine
  (β_s ≥ the 15° stroke so that the machine self-starts from any angle, β_r ≥ β_s,
  β_s + β_r ≤ 60° the rotor pole pitch; P. J. Lawrenson et al., "Variable-speed switched
  reluctance motors", IEE Proc. B 127(4), 1980), near its usual design point (β_s a little
  over the stroke, β_r a little over β_s). They leave a flat unaligned zone of 8° either side of
  θ = 0 and a 1° aligned plateau either side of 30°.
* Bus voltage 15.5 V: assumed, chosen so that all seven claims hold with at least 9 % margin
  (seed 0) from 0.9 × to 1.1 × that voltage, the control tables rebuilt at each
  (``python scripts/sensitivity.py``; ``tests/test_paper.py`` asserts
  5 %). With the
  flat zone the current rises faster after the fixed angles' 1° turn-on, so the voltage that
  keeps the normal controller short of 0.6 m/s (claim 2) is lower than paper_1hp_8_6's 24 V.
* Current limit 8 A: assumed, chosen so that claim 5 holds at ±10 % bus voltage on the sweep's
  grid and on the interpolated crossings both (at 6 A it changes sign between neighbouring
  voltages). The peak static torque is 6.3 N·m at 8 A (4.7 at 6 A, against paper_1hp_8_6's 3.3:
  the same aligned curve reached over a shorter overlap ramp).

Other presets (:func:`srm_6_4_3ph`, :func:`srm_12_8_3ph`) are illustrative machines of other
topologies on the same vehicle; they are not calibrated to hardware.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any, NamedTuple

from ._validate import number


def _require(ok: bool, name: str, rule: str, value: float) -> None:
    if not ok:
        raise ValueError(f"{name} must be {rule}, got {value!r}")


def _check_finite(obj: NamedTuple) -> None:
    """Every field a finite real number (NumPy scalars too; not a bool, complex or string)."""
    cls = type(obj).__name__
    for field, value in zip(obj._fields, obj, strict=True):
        number(f"{cls}.{field}", value)


def _is_integral(x: float) -> bool:
    return float(x).is_integer()


def gear_ratio_eq8(n_max_rpm: float, v_max: float, r_wheel: float) -> float:
    """Gear ratio from eq 8, GR = π·N_m,max·r / (30·v_max); rpm, m/s, m → (-)."""
    if not (n_max_rpm > 0 and v_max > 0 and r_wheel > 0):
        raise ValueError(f"gear_ratio_eq8 needs positive n_max_rpm, v_max, r_wheel, got "
                         f"{n_max_rpm!r}, {v_max!r}, {r_wheel!r}")
    return math.pi * n_max_rpm * r_wheel / (30.0 * v_max)


def shaft_for_mode(f_n: float, zeta: float, j_motor: float, j_load: float) -> tuple[float, float]:
    """Shaft stiffness (N·m/rad) and damping (N·m·s/rad) giving a two-mass mode of ``f_n`` Hz.

    The mode of two inertias (kg·m²) joined by the shaft of eq 9 has ω_n² = K_sh / J_eff and
    damping ratio ζ = D_sh / (2·ω_n·J_eff), with J_eff = J_m·J_l / (J_m + J_l).
    """
    if not (f_n > 0 and zeta >= 0 and j_motor > 0 and j_load > 0):
        raise ValueError(f"shaft_for_mode needs f_n > 0, zeta ≥ 0 and positive inertias, got "
                         f"{f_n!r}, {zeta!r}, {j_motor!r}, {j_load!r}")
    j_eff = j_motor * j_load / (j_motor + j_load)
    omega_n = 2 * math.pi * f_n
    return omega_n ** 2 * j_eff, 2 * zeta * omega_n * j_eff


# The paper's drivetrain: eq 8 with 600 rpm, 0.6 m/s, r = 0.1 m; shaft mode 100 Hz, ζ = 0.7 between
# the 1 HP motor (J = 0.004 kg·m²) and the 50 kg vehicle (K_m = 1.1) referred to the motor shaft.
_PAPER_GEAR = gear_ratio_eq8(600.0, 0.6, 0.1)
_PAPER_K_SH, _PAPER_D_SH = shaft_for_mode(100.0, 0.7, 0.004,
                                          1.1 * 50.0 * 0.1 ** 2 / _PAPER_GEAR ** 2)


class MotorParams(NamedTuple):
    """Switched reluctance motor (paper section 2.3) and its magnetisation model.

    The magnetisation curve at the aligned position is ``L_sat·i + K1·(1 − exp(−K2·i))`` with
    ``K1 = psi_m − l_sat·i_m`` and ``K2 = (l_d − l_sat)/K1`` (see :mod:`ev_srm_env.magnetics`).
    """

    phases: float = 4.0
    """Number of phases q (-)."""
    stator_poles: float = 8.0
    """Stator pole count N_s (-); a multiple of 2·q."""
    rotor_poles: float = 6.0
    """Rotor pole count N_r (-); the electrical period is one rotor pole pitch 2π/N_r."""
    r_s: float = 2.15
    """Phase winding resistance R (Ω)."""
    l_q: float = 15e-3
    """Unaligned (minimum) inductance L_q (H)."""
    l_d: float = 0.30
    """Aligned unsaturated inductance L_d (H): slope of ψ(i) at i = 0, aligned."""
    l_sat: float = 5e-3
    """Aligned saturated incremental inductance L_sat (H): slope of ψ(i) at high current."""
    i_m: float = 6.0
    """Current at which the aligned flux linkage is ``psi_m`` (A)."""
    psi_m: float = 0.29
    """Aligned flux linkage at ``i_m`` (Wb)."""
    j_m: float = 0.004
    """Rotor inertia J (kg·m²), eq 14."""
    b_m: float = 5e-4
    """Rotor viscous friction (N·m·s/rad), the K·ω_m term of eq 14."""
    beta_s: float = 0.0
    """Stator pole arc β_s (rad), or 0 with ``beta_r`` 0: half the rotor pole pitch each (the
    default). The arcs set the inductance profile's zones
    (:func:`ev_srm_env.magnetics.shape_function`): flat at L_q for θ_a − (β_s + β_r)/2 either
    side of unaligned (2π/N_r − β_s − β_r in all), the overlap ramp, flat at the aligned curve
    over |β_s − β_r|. Half-pitch arcs leave no flat zone (the profile of the calibration)."""
    beta_r: float = 0.0
    """Rotor pole arc β_r (rad), or 0 with ``beta_s`` 0 (see ``beta_s``)."""

    @property
    def pole_arcs(self) -> tuple[float, float]:
        """(β_s, β_r) (rad), half the rotor pole pitch each where they are 0."""
        if self.beta_s == 0.0 and self.beta_r == 0.0:
            return 0.5 * self.period, 0.5 * self.period
        return self.beta_s, self.beta_r

    @property
    def period(self) -> float:
        """Electrical period: one rotor pole pitch 2π/N_r (rad)."""
        return 2.0 * math.pi / self.rotor_poles

    @property
    def theta_aligned(self) -> float:
        """Aligned position, half the rotor pole pitch (rad); θ = 0 is unaligned."""
        return 0.5 * self.period

    @property
    def stroke(self) -> float:
        """Angle between consecutive phases, 2π/(N_r·q) (rad): 15° for an 8/6 machine."""
        return self.period / self.phases

    def check(self) -> MotorParams:
        _check_finite(self)
        n = "MotorParams."
        _require(_is_integral(self.phases) and self.phases >= 2, n + "phases", "an integer ≥ 2",
                 self.phases)
        _require(_is_integral(self.stator_poles) and self.stator_poles % (2 * self.phases) == 0,
                 n + "stator_poles", "a multiple of 2·phases", self.stator_poles)
        _require(_is_integral(self.rotor_poles) and self.rotor_poles >= 2
                 and self.rotor_poles % 2 == 0 and self.rotor_poles != self.stator_poles,
                 n + "rotor_poles", "an even integer ≥ 2 different from stator_poles",
                 self.rotor_poles)
        _require(self.r_s > 0, n + "r_s", "> 0 Ω", self.r_s)
        _require(self.l_q > 0, n + "l_q", "> 0 H", self.l_q)
        _require(self.l_d > self.l_q, n + "l_d", f"> l_q = {self.l_q} H", self.l_d)
        _require(0 < self.l_sat < self.l_d, n + "l_sat", f"in (0, l_d = {self.l_d}) H", self.l_sat)
        _require(self.i_m > 0, n + "i_m", "> 0 A", self.i_m)
        _require(self.psi_m > self.l_sat * self.i_m, n + "psi_m",
                 f"> l_sat·i_m = {self.l_sat * self.i_m} Wb (K1 > 0)", self.psi_m)
        _require(self.j_m > 0, n + "j_m", "> 0 kg·m²", self.j_m)
        _require(self.b_m >= 0, n + "b_m", "≥ 0 N·m·s/rad", self.b_m)
        if (self.beta_s, self.beta_r) != (0.0, 0.0):  # both 0: the default, half-pitch arcs
            for field in ("beta_s", "beta_r"):
                value = getattr(self, field)
                _require(0 < value <= self.period, n + field, f"in (0, {self.period:.6g}] rad "
                         f"(one rotor pole pitch), or both arcs 0", value)
            _require(self.beta_s + self.beta_r <= self.period * (1 + 1e-12),
                     n + "beta_s + beta_r", f"≤ the rotor pole pitch {self.period:.6g} rad (the "
                     f"poles may not overlap at the unaligned position)",
                     self.beta_s + self.beta_r)
        return self


class ConverterParams(NamedTuple):
    """Asymmetric half-bridge converter with hysteresis current control."""

    u_dc: float = 24.0
    """DC-link voltage V_dc (V); a calibration, see the module docstring."""
    i_max: float = 6.0
    """Phase current limit (A): the largest current reference accepted."""
    band: float = 0.1
    """Total width of the hysteresis band (A): the current chops within i_ref ± band/2."""
    soft_chopping: float = 0.0
    """0: hard chopping (−V_dc in the off state); 1: soft chopping (0 V, freewheel)."""

    def check(self) -> ConverterParams:
        _check_finite(self)
        n = "ConverterParams."
        _require(self.u_dc > 0, n + "u_dc", "> 0 V", self.u_dc)
        _require(self.i_max > 0, n + "i_max", "> 0 A", self.i_max)
        _require(0 < self.band < self.i_max, n + "band", f"in (0, i_max = {self.i_max}) A",
                 self.band)
        _require(self.soft_chopping in (0.0, 1.0), n + "soft_chopping", "0 or 1",
                 self.soft_chopping)
        return self


class DrivetrainParams(NamedTuple):
    """Mechanical shaft (eq 9) and gear coupling (eqs 10–11) between motor and wheels."""

    gear_ratio: float = _PAPER_GEAR
    """Gear ratio GR (-), eq 8: π·N_m,max·r / (30·v_max) with 600 rpm, 0.1 m, 0.6 m/s = 10.47."""
    k_coupling: float = 1e-3
    """Coupling viscous drag constant K (N·m·s/rad), eq 10; assumed, the paper gives none."""
    k_sh: float = _PAPER_K_SH
    """Shaft stiffness K_sh (N·m/rad), eq 9: the paper preset's 100 Hz mode (≈ 879 N·m/rad)."""
    d_sh: float = _PAPER_D_SH
    """Shaft damping D_sh (N·m·s/rad), eq 9: damping ratio 0.7 of that mode (≈ 1.96)."""

    def check(self) -> DrivetrainParams:
        _check_finite(self)
        n = "DrivetrainParams."
        _require(self.gear_ratio > 0, n + "gear_ratio", "> 0", self.gear_ratio)
        _require(self.k_coupling >= 0, n + "k_coupling", "≥ 0 N·m·s/rad", self.k_coupling)
        _require(self.k_sh > 0, n + "k_sh", "> 0 N·m/rad", self.k_sh)
        _require(self.d_sh >= 0, n + "d_sh", "≥ 0 N·m·s/rad", self.d_sh)
        return self


class VehicleParams(NamedTuple):
    """Longitudinal vehicle dynamics, eqs 1–7; values from the paper's appendix.

    The road grade φ and the extra load force are commands of each control period, not
    parameters (a driving scenario changes them).
    """

    mass: float = 50.0
    """Total vehicle mass m (kg)."""
    k_m: float = 1.1
    """Rotational inertia coefficient K_m (-), 1.08 ≤ K_m ≤ 1.1 in the paper."""
    r_wheel: float = 0.1
    """Wheel radius r (m)."""
    b_a: float = 0.3
    """Axle drag torque constant b_a (N·m·s/rad), eq 3."""
    c_0: float = 0.01
    """Rolling resistance coefficient C_0 (-), 0.004–0.02 in the paper."""
    c_1: float = 1e-4
    """Speed-squared rolling resistance coefficient C_1 (s²/m²), ≪ C_0 (assumed)."""
    rho_air: float = 1.225
    """Air density ρ (kg/m³)."""
    c_d: float = 0.3
    """Aerodynamic drag coefficient C_D (-), 0.2–0.4 in the paper."""
    a_f: float = 0.5
    """Frontal area A_f (m²)."""
    v_wind: float = 0.0
    """Head-wind velocity V_0 (m/s), positive against the direction of travel; neglected."""
    g: float = 9.81
    """Gravitational acceleration (m/s²)."""

    def check(self) -> VehicleParams:
        _check_finite(self)
        n = "VehicleParams."
        _require(self.mass > 0, n + "mass", "> 0 kg", self.mass)
        _require(self.k_m >= 1.0, n + "k_m", "≥ 1", self.k_m)
        _require(self.r_wheel > 0, n + "r_wheel", "> 0 m", self.r_wheel)
        for field in ("b_a", "c_0", "c_1", "rho_air", "c_d", "a_f"):
            value = getattr(self, field)
            _require(value >= 0, n + field, "≥ 0", value)
        _require(self.g > 0, n + "g", "> 0 m/s²", self.g)
        return self


class LossParams(NamedTuple):
    """Losses beyond the paper, off by default (the paper's model has neither).

    * Converter conduction: the forward voltages of the switches and diodes in the current's
      path (:mod:`ev_srm_env.kernels.converter`), booked as ``e_device``. Typical values for the
      MOSFETs or IGBTs and fast diodes of a 24 V, 6 A drive are 0.5–1.5 V (a MOSFET's
      R_ds,on·i, an IGBT's V_ce,sat; the diodes' V_F); the drop is a constant, not R_ds,on·i.
    * Iron (core) loss: a conductance G_fe across each phase's magnetising branch, so the core
      draws G_fe·(dψ/dt)² per phase, the eddy-current term of the Steinmetz-type (Bertotti)
      loss model p = k_e·(dB/dt)² per unit volume with B = ψ/(N·A): G_fe = k_e·V_fe/(N·A)²
      (:func:`eddy_conductance`). Booked as ``e_iron``. It follows each phase's flux waveform,
      which in an SRM is far from sinusoidal, and so charges the fast flux changes of chopping
      and demagnetisation. The hysteresis controller, ``i_rms``, ``i_peak`` and the trace see
      the magnetising current, not the terminal current with the core's share. The hysteresis
      term (∝ B_peak^α per cycle) and excess loss are not modelled; nor is the iron loss's
      share in the pole yokes of neighbouring phases.
    """

    v_switch: float = 0.0
    """Forward voltage of one conducting switch V_sw (V); 0 in the paper's model."""
    v_diode: float = 0.0
    """Forward voltage of one conducting diode V_d (V); 0 in the paper's model."""
    g_fe: float = 0.0
    """Core-loss conductance G_fe per phase (S); 0 (no iron loss) in the paper's model."""

    def check(self) -> LossParams:
        _check_finite(self)
        n = "LossParams."
        for field in ("v_switch", "v_diode"):
            value = getattr(self, field)
            _require(0.0 <= value <= 10.0, n + field, "in [0, 10] V", value)
        _require(0.0 <= self.g_fe <= 1.0, n + "g_fe", "in [0, 1] S (R_fe ≥ 1 Ω)", self.g_fe)
        return self


def eddy_conductance(k_e: float, core_volume: float, turns: float, pole_area: float) -> float:
    """Core-loss conductance G_fe (S) of :class:`LossParams` from the eddy-current coefficient
    ``k_e`` (W·s²/(T²·m³): p = k_e·(dB/dt)²), the iron volume ``core_volume`` (m³) the phase's
    flux passes, its ``turns`` (-) and the ``pole_area`` (m²) the flux crosses:
    G_fe·(dψ/dt)² = k_e·V·(dB/dt)² with ψ = N·A·B."""
    for name, value in (("k_e", k_e), ("core_volume", core_volume), ("turns", turns),
                        ("pole_area", pole_area)):
        _require(math.isfinite(value) and value > 0.0, "eddy_conductance: " + name, "> 0", value)
    return k_e * core_volume / (turns * pole_area) ** 2


class SimParams(NamedTuple):
    """Numerical settings: the sub-step and the sizes of the magnetic tables."""

    dt: float = 2e-6
    """Plant sub-step (s). Halving it changes a 2 s run's final speed by < 0.5 % (tested)."""
    mech_every: float = 5.0
    """Sub-steps per mechanical step (-): the mechanics advances every mech_every·dt = 10 µs on
    the mean torque of those sub-steps; its fastest mode (the 100 Hz shaft) spans ≈ 1000 of them."""
    n_theta: float = 240.0
    """Intervals of the uniform angle grid over one electrical period (-)."""
    n_psi: float = 400.0
    """Intervals of the uniform flux grid of the current table i(θ, ψ) (-)."""
    n_current: float = 400.0
    """Intervals of the uniform current grid of the torque and flux tables (-)."""
    current_span: float = 1.5
    """The flux grid reaches the aligned flux at ``current_span × i_max`` (-)."""
    integrator: float = 0.0
    """0: the fixed sub-step ``dt`` (the default and the reference); 1: event-driven
    (:mod:`ev_srm_env.kernels.event`): steps up to ``dt_max`` that end at the switching
    instants (window edges and hysteresis crossings located within the step, the end of
    demagnetisation), a flux update by Simpson's rule. Either way a call of n sub-steps spans
    n·dt."""
    dt_max: float = 200e-6
    """The event-driven integrator's longest step (s), also its mechanical step (the mechanics
    at the mean torque over it). Unused by the fixed step. Chosen as the longest of 50, 100
    and 200 µs (all within the accuracy limits of ``python scripts/benchmark.py --only event``)
    that the shaft check below allows with margin for the randomised mass (≤ 205 µs at ×0.8)."""

    def check(self) -> SimParams:
        _check_finite(self)
        n = "SimParams."
        _require(0 < self.dt <= 1e-4, n + "dt", "in (0, 1e-4] s", self.dt)
        _require(_is_integral(self.mech_every) and 1 <= self.mech_every <= 100,
                 n + "mech_every", "an integer in [1, 100]", self.mech_every)
        for field in ("n_theta", "n_psi", "n_current"):
            value = getattr(self, field)
            _require(_is_integral(value) and 16 <= value <= 20000, n + field,
                     "an integer in [16, 20000]", value)
        _require(self.current_span >= 1.1, n + "current_span", "≥ 1.1", self.current_span)
        _require(self.integrator in (0.0, 1.0), n + "integrator", "0 (fixed step) or 1 "
                 "(event-driven)", self.integrator)
        _require(self.dt <= self.dt_max <= 1e-3, n + "dt_max", f"in [dt = {self.dt}, 1e-3] s",
                 self.dt_max)
        return self


class PlantParams(NamedTuple):
    """All parameters of the drive train and vehicle."""

    motor: MotorParams = MotorParams()
    converter: ConverterParams = ConverterParams()
    drivetrain: DrivetrainParams = DrivetrainParams()
    vehicle: VehicleParams = VehicleParams()
    sim: SimParams = SimParams()
    losses: LossParams = LossParams()

    def check(self) -> PlantParams:
        """Check every field and the numerical resolution of the hysteresis band."""
        cls: Any  # mypy joins the six classes into one without check(); each has its own
        for sub, cls in zip(self, (MotorParams, ConverterParams, DrivetrainParams, VehicleParams,
                                   SimParams, LossParams), strict=True):
            if not isinstance(sub, cls):
                raise ValueError(f"PlantParams field must be a {cls.__name__}, got {sub!r}")
            sub.check()
        # The mechanical step must resolve the shaft mode (semi-implicit Euler is stable for
        # ω_n·h < 2; ω_n·h ≤ 0.2 keeps its frequency and damping within a percent or so).
        f_n, zeta = self.shaft_mode()
        event = self.sim.integrator == 1.0
        h_mech = self.sim.dt_max if event else self.sim.dt * self.sim.mech_every
        name = "dt_max" if event else "mech_every·dt"
        if 2 * math.pi * f_n * h_mech > 0.2 or 2 * zeta * 2 * math.pi * f_n * h_mech > 0.2:
            raise ValueError(
                f"SimParams.{name} = {h_mech:.3g} s is too coarse for the {f_n:.4g} Hz "
                f"shaft mode (ζ = {zeta:.3g}): use {name} ≤ "
                f"{0.2 / (2 * math.pi * f_n * max(1.0, 2 * zeta)):.3g} s")
        if event and self.losses.g_fe > 0.0:
            raise ValueError("LossParams.g_fe > 0 (iron loss) needs SimParams.integrator = 0: "
                             "the event-driven integrator has no core-loss branch")
        # One sub-step at full voltage on the smallest incremental inductance must move the
        # current by well under the band, or the hysteresis controller is not resolved.
        di_step = self.converter.u_dc * self.sim.dt / min(self.motor.l_sat, self.motor.l_q)
        if di_step > 0.5 * self.converter.band:
            dt_ok = 0.5 * self.converter.band * min(self.motor.l_sat, self.motor.l_q) / (
                self.converter.u_dc)
            raise ValueError(
                f"SimParams.dt = {self.sim.dt} s is too coarse for u_dc = {self.converter.u_dc} V:"
                f" one sub-step moves the current by {di_step:.3g} A, more than half the "
                f"{self.converter.band} A hysteresis band; use dt ≤ {dt_ok:.3g} s")
        for field in ("v_switch", "v_diode"):
            drop = 2 * getattr(self.losses, field)
            if drop >= 0.5 * self.converter.u_dc:
                raise ValueError(f"LossParams.{field}: two devices' drop ({drop:g} V) must stay "
                                 f"below half the bus voltage u_dc = {self.converter.u_dc} V")
        return self

    @property
    def load_inertia(self) -> float:
        """Vehicle inertia referred to the motor shaft, K_m·m·r²/GR² (kg·m²)."""
        v, d = self.vehicle, self.drivetrain
        return v.k_m * v.mass * v.r_wheel ** 2 / d.gear_ratio ** 2

    def shaft_mode(self) -> tuple[float, float]:
        """Natural frequency (Hz) and damping ratio (-) of the two-mass shaft mode (eq 9)."""
        j_m, j_l = self.motor.j_m, self.load_inertia
        j_eff = j_m * j_l / (j_m + j_l)
        omega_n = math.sqrt(self.drivetrain.k_sh / j_eff)
        return omega_n / (2 * math.pi), self.drivetrain.d_sh / (2 * omega_n * j_eff)


def _assemble(motor: MotorParams, converter: ConverterParams, vehicle: VehicleParams,
              f_shaft: float = 100.0, zeta_shaft: float = 0.7) -> PlantParams:
    """Gear ratio from eq 8 (600 rpm, 0.6 m/s) and a shaft tuned to ``f_shaft`` Hz, ``zeta``."""
    gear = gear_ratio_eq8(600.0, 0.6, vehicle.r_wheel)
    j_load = vehicle.k_m * vehicle.mass * vehicle.r_wheel ** 2 / gear ** 2
    k_sh, d_sh = shaft_for_mode(f_shaft, zeta_shaft, motor.j_m, j_load)
    drivetrain = DrivetrainParams(gear_ratio=gear, k_coupling=1e-3, k_sh=k_sh, d_sh=d_sh)
    return PlantParams(motor, converter, drivetrain, vehicle, SimParams()).check()


def paper_1hp_8_6() -> PlantParams:
    """The first calibration (``EVSRM-v0``, ``EVSRM-v1``, the benchmark's plant): the paper's
    vehicle on a calibrated "1 HP" class 4-phase 8/6 SRM with half-pitch pole arcs at 24 V;
    ``PlantParams()``'s field defaults."""
    return PlantParams().check()


def paper_8_6_arcs() -> PlantParams:
    """The default (:data:`DEFAULT_PRESET`): the paper's vehicle on :func:`paper_1hp_8_6`'s 8/6
    SRM with pole arcs 21°/23°, recalibrated: a 15.5 V bus and an 8 A limit (see the module
    docstring)."""
    d = PlantParams()
    motor = d.motor._replace(beta_s=math.radians(21.0), beta_r=math.radians(23.0))
    return d._replace(motor=motor, converter=d.converter._replace(u_dc=15.5, i_max=8.0)).check()


def srm_6_4_3ph() -> PlantParams:
    """An illustrative 3-phase 6/4 SRM (30° stroke) on the paper's vehicle; not calibrated."""
    motor = MotorParams(phases=3.0, stator_poles=6.0, rotor_poles=4.0, r_s=1.8, l_q=12e-3,
                        l_d=0.25, l_sat=5e-3, i_m=6.0, psi_m=0.26, j_m=0.004, b_m=5e-4)
    return _assemble(motor, ConverterParams(), VehicleParams())


def srm_12_8_3ph() -> PlantParams:
    """An illustrative 3-phase 12/8 SRM (15° stroke) on the paper's vehicle; not calibrated."""
    motor = MotorParams(phases=3.0, stator_poles=12.0, rotor_poles=8.0, r_s=1.6, l_q=10e-3,
                        l_d=0.22, l_sat=5e-3, i_m=6.0, psi_m=0.21, j_m=0.004, b_m=5e-4)
    return _assemble(motor, ConverterParams(), VehicleParams())


PRESETS: dict[str, Callable[[], PlantParams]] = {
    "paper_1hp_8_6": paper_1hp_8_6,
    "paper_8_6_arcs": paper_8_6_arcs,
    "srm_6_4_3ph": srm_6_4_3ph,
    "srm_12_8_3ph": srm_12_8_3ph,
}


DEFAULT_PRESET = "paper_8_6_arcs"
"""The preset of ``Plant()``, ``EVSRMEnv()``, ``EVSRM-v2`` and the paper reproduction (the
scripts' ``--preset`` default); ``EVSRM-v0`` and ``EVSRM-v1`` keep ``paper_1hp_8_6``."""


def get_preset(name: str = DEFAULT_PRESET) -> PlantParams:
    """The preset called ``name`` (one of :data:`PRESETS`; the default preset if omitted)."""
    try:
        return PRESETS[name]()
    except KeyError:
        raise ValueError(f"unknown preset {name!r}; choose one of {sorted(PRESETS)}") from None
