"""Magnetic tables of the SRM: flux-angle-current, torque-angle-current and current-from-flux.

The paper (section 2.3) describes the machine by its flux-angle-current table ψ(θ, i) and its
torque-angle-current table T(θ, i); the plant integrates flux (eq 12) and looks the current up,
so it also needs the inverse i(θ, ψ). Angles are electrical positions within one rotor pole pitch
(the period), θ = 0 unaligned (minimum inductance), aligned at half the period.

Analytic model (the default)
----------------------------
With f(θ) the shape function of the pole geometry (:func:`shape_function`: 0 over the unaligned
zone, rising over the overlap of the stator and rotor pole arcs, 1 over the aligned zone; with
the default arcs of half the period, f = 3x² − 2x³ of x = θ/θ_a before aligned, (period − θ)/θ_a
after it, θ_a = period/2), K1 = ψ_m − L_sat·I_m and K2 = (L_d − L_sat)/K1::

    ψ(θ, i)  = L_q·i + f·[(L_sat − L_q)·i + K1·(1 − e^(−K2·i))]
    W'(θ, i) = ∫₀ⁱ ψ di = ½·L_q·i² + f·G(i),  G(i) = ½(L_sat − L_q)·i² + K1·[i − (1 − e^(−K2·i))/K2]
    T(θ, i)  = ∂W'/∂θ at constant i = f'(θ)·G(i)

The torque is the co-energy derivative, not ½·i²·dL/dθ, which is wrong once the iron saturates.

Tables
------
:func:`build_tables` is the one pipeline: from samples of ψ (and optionally T) on a (θ, i) grid it
resamples onto uniform grids, extends each row linearly beyond the largest sampled current (the
saturated incremental inductance of the last interval), integrates the co-energy, derives the
torque by ∂W'/∂θ where none is given, and inverts ψ(i) row by row into i(θ, ψ). The flux axis of
the current table reaches the aligned flux at ``SimParams.current_span`` × the converter's current
limit, the current axis of the torque table the largest current that flux gives at any angle.
With the default grids (240 × 400) the tables' own bilinear interpolation error is below 0.5 % of
full scale (tested against the analytic model).

User data: :func:`load_flux_samples` reads NPZ or CSV files of measured or finite-element ψ(θ, i)
(and optionally T(θ, i)) covering either the full period or 0 to aligned (then mirrored:
ψ is symmetric and T antisymmetric about aligned); :func:`tables_from_file` builds the tables.
"""

from __future__ import annotations

import math
import os
from typing import NamedTuple

import numpy as np

from .params import ConverterParams, MotorParams, PlantParams, SimParams


class MagneticTables(NamedTuple):
    """Uniform-grid tables over one electrical period; rows are angles θ_j = j·period/n_theta."""

    period: float
    """Electrical period, one rotor pole pitch (rad)."""
    psi_max: float
    """Top of the flux axis of the current table (Wb)."""
    i_top: float
    """Top of the current axis of the torque, flux and co-energy tables (A)."""
    current: np.ndarray
    """i(θ, ψ) (A), shape (n_theta + 1, n_psi + 1), ψ_k = k·psi_max/n_psi."""
    torque: np.ndarray
    """T(θ, i) (N·m), shape (n_theta + 1, n_current + 1), i_k = k·i_top/n_current."""
    flux: np.ndarray
    """ψ(θ, i) (Wb) on the torque table's grid."""
    coenergy: np.ndarray
    """W'(θ, i) = ∫₀ⁱ ψ di (J) on the torque table's grid."""

    @property
    def n_theta(self) -> int:
        return self.current.shape[0] - 1

    @property
    def theta(self) -> np.ndarray:
        """Angle grid (rad)."""
        return np.linspace(0.0, self.period, self.n_theta + 1)

    @property
    def psi_grid(self) -> np.ndarray:
        """Flux grid of the current table (Wb)."""
        return np.linspace(0.0, self.psi_max, self.current.shape[1])

    @property
    def i_grid(self) -> np.ndarray:
        """Current grid of the torque, flux and co-energy tables (A)."""
        return np.linspace(0.0, self.i_top, self.torque.shape[1])

    def check(self) -> MagneticTables:
        """Return the tables unchanged, or raise ``ValueError`` naming what is malformed (the
        kernels index them without bounds checks, so this is what keeps them safe)."""
        if not (math.isfinite(self.period) and self.period > 0):
            raise ValueError(f"MagneticTables.period must be > 0 rad, got {self.period!r}")
        for name in ("psi_max", "i_top"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value > 0):
                raise ValueError(f"MagneticTables.{name} must be > 0, got {value!r}")
        rows = self.current.shape[0] if np.ndim(self.current) == 2 else -1
        for name in ("current", "torque", "flux", "coenergy"):
            table = getattr(self, name)
            if not (isinstance(table, np.ndarray) and table.ndim == 2 and table.dtype == np.float64
                    and table.flags.c_contiguous):
                raise ValueError(f"MagneticTables.{name} must be a C-contiguous 2-D float64 array")
            if table.shape[0] != rows or rows < 3 or table.shape[1] < 3:
                raise ValueError(f"MagneticTables.{name} has shape {table.shape}; all tables need "
                                 f"the same number (≥ 3) of angle rows and ≥ 3 columns")
            if not np.all(np.isfinite(table)):
                raise ValueError(f"MagneticTables.{name} contains non-finite values")
        if self.torque.shape != self.flux.shape or self.flux.shape != self.coenergy.shape:
            raise ValueError("MagneticTables.torque, flux and coenergy must share one (θ, i) grid")
        return self

    def grid(self) -> np.ndarray:
        """The kernel's grid vector [1/Δθ (1/rad), 1/Δψ (1/Wb), 1/Δi (1/A), ψ_max (Wb)]."""
        return np.array([self.n_theta / self.period, (self.current.shape[1] - 1) / self.psi_max,
                         (self.torque.shape[1] - 1) / self.i_top, self.psi_max])


# --- analytic model ---------------------------------------------------------------------------

def shape_function(theta: np.ndarray, period: float,
                   arcs: tuple[float, float] | None = None) -> tuple[np.ndarray, np.ndarray]:
    """f(θ) (-) and df/dθ (1/rad) at angles ``theta`` (rad), any real value, for a machine of
    rotor pole pitch ``period`` (rad) with stator and rotor pole ``arcs`` (β_s, β_r) (rad, in
    the same rotor angle; default half the pitch each).

    The poles start to overlap at θ_1 = θ_a − (β_s + β_r)/2 from unaligned and overlap fully at
    θ_2 = θ_a − |β_s − β_r|/2 (θ_a = period/2, aligned): f = 0 over the unaligned zone
    [0, θ_1], rises as u = (θ − θ_1)/(θ_2 − θ_1) through 3u² − 2u³ (the overlap ramp, its
    corners rounded as fringing rounds them) and is 1 over the aligned zone [θ_2, θ_a],
    mirrored after aligned. Half-period arcs leave no flat zones: f = 3x² − 2x³ over the
    whole half period, x = θ/θ_a.
    """
    theta_a = 0.5 * period
    beta_s, beta_r = (theta_a, theta_a) if arcs is None else arcs
    th1 = theta_a - 0.5 * (beta_s + beta_r)
    ramp = (theta_a - 0.5 * abs(beta_s - beta_r)) - th1
    th = np.mod(np.asarray(theta, dtype=float), period)
    before = th <= theta_a
    x = np.clip((np.where(before, th, period - th) - th1) / ramp, 0.0, 1.0)
    f = 3.0 * x ** 2 - 2.0 * x ** 3
    df = 6.0 * x * (1.0 - x) * np.where(before, 1.0, -1.0) / ramp
    return f, df


def _k1_k2(motor: MotorParams) -> tuple[float, float]:
    k1 = motor.psi_m - motor.l_sat * motor.i_m
    return k1, (motor.l_d - motor.l_sat) / k1


def flux_linkage(theta, i, motor: MotorParams) -> np.ndarray:
    """ψ(θ, i) (Wb) of the analytic model; ``theta`` (rad), ``i`` (A) ≥ 0, broadcast."""
    k1, k2 = _k1_k2(motor)
    f, _ = shape_function(theta, motor.period, motor.pole_arcs)
    i = np.asarray(i, dtype=float)
    return motor.l_q * i + f * ((motor.l_sat - motor.l_q) * i + k1 * -np.expm1(-k2 * i))


def _g_of_i(i, motor: MotorParams) -> np.ndarray:
    k1, k2 = _k1_k2(motor)
    i = np.asarray(i, dtype=float)
    return 0.5 * (motor.l_sat - motor.l_q) * i ** 2 + k1 * (i + np.expm1(-k2 * i) / k2)


def coenergy(theta, i, motor: MotorParams) -> np.ndarray:
    """W'(θ, i) = ∫₀ⁱ ψ di (J) of the analytic model; ``theta`` (rad), ``i`` (A)."""
    f, _ = shape_function(theta, motor.period, motor.pole_arcs)
    i = np.asarray(i, dtype=float)
    return 0.5 * motor.l_q * i ** 2 + f * _g_of_i(i, motor)


def static_torque(theta, i, motor: MotorParams) -> np.ndarray:
    """T(θ, i) = ∂W'/∂θ (N·m) of the analytic model; ``theta`` (rad), ``i`` (A)."""
    _, df = shape_function(theta, motor.period, motor.pole_arcs)
    return df * _g_of_i(i, motor)


def flux_span(params: PlantParams) -> float:
    """Top of the current table's flux axis: the aligned (largest) flux at current_span × i_max
    (Wb)."""
    i_span = params.sim.current_span * params.converter.i_max
    return float(flux_linkage(params.motor.theta_aligned, i_span, params.motor))


def tables_from_motor(params: PlantParams) -> MagneticTables:
    """Tables of the analytic model of ``params.motor`` on the grids of ``params.sim``."""
    params.check()
    motor, sim = params.motor, params.sim
    n_theta, n_i = int(sim.n_theta), int(sim.n_current)
    theta = np.linspace(0.0, motor.period, n_theta + 1)
    psi_max = flux_span(params)
    # ψ ≥ L_q·i at every angle, so the largest current at ψ_max is the unaligned one, ψ_max/L_q.
    i_top = psi_max / motor.l_q
    current = np.linspace(0.0, i_top, 8 * n_i + 1)  # fine rows for an accurate inversion
    th, ii = np.meshgrid(theta, current, indexing="ij")
    return build_tables(theta, current, flux_linkage(th, ii, motor), static_torque(th, ii, motor),
                        period=motor.period, psi_max=psi_max, sim=sim)


# --- the table pipeline -----------------------------------------------------------------------

def _check_samples(theta, current, psi, torque, period: float):
    theta = np.asarray(theta, dtype=float)
    current = np.asarray(current, dtype=float)
    psi = np.asarray(psi, dtype=float)
    if theta.ndim != 1 or current.ndim != 1:
        raise ValueError(f"theta and current must be 1-D, got shapes {theta.shape} and "
                         f"{current.shape}")
    if psi.shape != (theta.size, current.size):
        raise ValueError(f"psi must have shape (len(theta), len(current)) = "
                         f"{(theta.size, current.size)}, got {psi.shape}")
    if theta.size < 3 or current.size < 3:
        raise ValueError(f"need at least 3 angles and 3 currents, got {theta.size} and "
                         f"{current.size}")
    for name, arr in (("theta", theta), ("current", current), ("psi", psi)):
        if not np.all(np.isfinite(arr)):
            raise ValueError(f"{name} contains non-finite values")
    if np.any(np.diff(theta) <= 0):
        raise ValueError("theta must be strictly increasing")
    if np.any(np.diff(current) <= 0):
        raise ValueError("current must be strictly increasing")
    if abs(current[0]) > 1e-12:
        raise ValueError(f"current must start at 0 A, got {current[0]}")
    scale = np.max(np.abs(psi))
    if np.any(np.abs(psi[:, 0]) > 1e-6 * scale):
        raise ValueError("psi at zero current must be 0 Wb (an SRM has no remanent flux)")
    if np.any(np.diff(psi, axis=1) <= 0):
        row, col = np.argwhere(np.diff(psi, axis=1) <= 0)[0]
        raise ValueError(f"psi must increase strictly with current at every angle: it does not at"
                         f" theta = {math.degrees(theta[row]):.4g} deg between i = "
                         f"{current[col]:.4g} A and {current[col + 1]:.4g} A")
    tol = 1e-6 * period
    half = 0.5 * period
    if abs(theta[0]) > tol or not (abs(theta[-1] - period) <= tol or abs(theta[-1] - half) <= tol):
        raise ValueError(
            f"theta must cover one period from 0 (unaligned) to {math.degrees(period):.6g} deg, or"
            f" half of it to the aligned position {math.degrees(half):.6g} deg; got "
            f"{math.degrees(theta[0]):.6g} to {math.degrees(theta[-1]):.6g} deg")
    if torque is not None:
        torque = np.asarray(torque, dtype=float)
        if torque.shape != psi.shape:
            raise ValueError(f"torque must have the shape of psi {psi.shape}, got {torque.shape}")
        if not np.all(np.isfinite(torque)):
            raise ValueError("torque contains non-finite values")
    psi = psi.copy()
    psi[:, 0] = 0.0
    if abs(theta[-1] - half) <= tol:  # half period: mirror about aligned
        theta = np.concatenate([theta, period - theta[-2::-1]])
        psi = np.concatenate([psi, psi[-2::-1]])
        if torque is not None:
            torque = np.concatenate([torque, -torque[-2::-1]])
    elif np.max(np.abs(psi[-1] - psi[0])) > 1e-3 * scale:
        raise ValueError("psi must be periodic: the rows at 0 and at one period differ")
    return theta, current, psi, torque


def _extend_rows(x_s: np.ndarray, rows: np.ndarray, x_new: np.ndarray) -> np.ndarray:
    """Interpolate each row over ``x_s`` at ``x_new``, extending the last interval linearly."""
    slope = (rows[:, -1] - rows[:, -2]) / (x_s[-1] - x_s[-2])
    out = np.empty((rows.shape[0], x_new.size))
    for r in range(rows.shape[0]):
        out[r] = np.interp(x_new, x_s, rows[r])
    beyond = x_new > x_s[-1]
    out[:, beyond] = rows[:, -1:] + slope[:, None] * (x_new[beyond] - x_s[-1])
    return out


def _resample_theta(theta_s: np.ndarray, rows: np.ndarray, theta: np.ndarray) -> np.ndarray:
    out = np.empty((theta.size, rows.shape[1]))
    for col in range(rows.shape[1]):
        out[:, col] = np.interp(theta, theta_s, rows[:, col])
    return out


def _d_dtheta(table: np.ndarray, d_theta: float) -> np.ndarray:
    """Periodic central difference along the angle axis (rows 0 and n are the same angle)."""
    core = table[:-1]
    d = (np.roll(core, -1, axis=0) - np.roll(core, 1, axis=0)) / (2.0 * d_theta)
    return np.concatenate([d, d[:1]])


def build_tables(theta, current, psi, torque=None, *, period: float, psi_max: float,
                 sim: SimParams = SimParams()) -> MagneticTables:
    """Tables from samples ψ(θ, i) (Wb) and optionally T(θ, i) (N·m) on a (θ, i) grid.

    ``theta`` (rad) covers [0, period] or [0, period/2]; ``current`` (A) starts at 0; the flux
    axis of the current table spans [0, ``psi_max``] (Wb). Without ``torque`` it is derived from
    the co-energy; with it, the given torque is used within the sampled currents and extended
    beyond them by the co-energy of the linear extension. Raises ``ValueError`` on malformed data.
    """
    sim.check()
    if not (math.isfinite(period) and period > 0):
        raise ValueError(f"period must be > 0 rad, got {period!r}")
    if not (math.isfinite(psi_max) and psi_max > 0):
        raise ValueError(f"psi_max must be > 0 Wb, got {psi_max!r}")
    theta_s, i_s, psi_s, t_s = _check_samples(theta, current, psi, torque, period)
    n_theta, n_psi, n_i = int(sim.n_theta), int(sim.n_psi), int(sim.n_current)
    theta_u = np.linspace(0.0, period, n_theta + 1)
    d_theta = period / n_theta
    psi_rows = _resample_theta(theta_s, psi_s, theta_u)
    psi_rows[-1] = psi_rows[0]

    # current table: invert each (extended) row ψ(i) at the uniform flux grid
    psi_u = np.linspace(0.0, psi_max, n_psi + 1)
    inv_slope = (i_s[-1] - i_s[-2]) / (psi_rows[:, -1] - psi_rows[:, -2])
    i_table = np.empty((n_theta + 1, n_psi + 1))
    for r in range(n_theta + 1):
        i_table[r] = np.interp(psi_u, psi_rows[r], i_s)
        beyond = psi_u > psi_rows[r, -1]
        i_table[r, beyond] = i_s[-1] + inv_slope[r] * (psi_u[beyond] - psi_rows[r, -1])
    i_top = float(i_table[:, -1].max())

    # flux, co-energy and torque on the uniform (θ, i) grid
    i_u = np.linspace(0.0, i_top, n_i + 1)
    flux = _extend_rows(i_s, psi_rows, i_u)
    # co-energy: exact integral of the piecewise-linear ψ(i) of the fine samples, then resampled
    i_fine = np.union1d(i_s, i_u)
    psi_fine = _extend_rows(i_s, psi_rows, i_fine)
    w_fine = np.concatenate(
        [np.zeros((n_theta + 1, 1)),
         np.cumsum(0.5 * (psi_fine[:, 1:] + psi_fine[:, :-1]) * np.diff(i_fine), axis=1)], axis=1)
    w_co = np.stack([np.interp(i_u, i_fine, w_fine[r]) for r in range(n_theta + 1)])
    t_derived = _d_dtheta(w_co, d_theta)
    if t_s is None:
        t_table = t_derived
    else:
        t_rows = _resample_theta(theta_s, t_s, theta_u)
        t_rows[-1] = t_rows[0]
        t_table = _extend_rows(i_s, t_rows, i_u)
        beyond = i_u > i_s[-1]
        if np.any(beyond):
            # ∂W'/∂θ of the linear extension, anchored to the given torque at the last current
            t_at_end = np.array([np.interp(i_s[-1], i_u, t_derived[r]) for r in range(n_theta + 1)])
            t_table[:, beyond] = (t_rows[:, -1:] + t_derived[:, beyond] - t_at_end[:, None])
    return MagneticTables(period=float(period), psi_max=float(psi_max), i_top=i_top,
                          current=np.ascontiguousarray(i_table),
                          torque=np.ascontiguousarray(t_table),
                          flux=np.ascontiguousarray(flux),
                          coenergy=np.ascontiguousarray(w_co)).check()


# --- user files -------------------------------------------------------------------------------

class FluxSamples(NamedTuple):
    """Measured or finite-element magnetisation data as read from a file."""

    theta: np.ndarray
    """Angles (rad), 0 = unaligned."""
    current: np.ndarray
    """Currents (A), from 0."""
    psi: np.ndarray
    """ψ(θ, i) (Wb), shape (len(theta), len(current))."""
    torque: np.ndarray | None
    """T(θ, i) (N·m) or None."""


def save_flux_samples(path: str | os.PathLike, theta, current, psi, torque=None) -> None:
    """Write samples (θ in rad) in the format :func:`load_flux_samples` reads (.npz or .csv)."""
    path = os.fspath(path)
    theta_deg = np.degrees(np.asarray(theta, dtype=float))
    current = np.asarray(current, dtype=float)
    psi = np.asarray(psi, dtype=float)
    if path.endswith(".npz"):
        arrays = {"theta_deg": theta_deg, "current": current, "psi": psi}
        if torque is not None:
            arrays["torque"] = np.asarray(torque, dtype=float)
        np.savez(path, **arrays)
    elif path.endswith(".csv"):
        th, ii = np.meshgrid(theta_deg, current, indexing="ij")
        cols = [th.ravel(), ii.ravel(), psi.ravel()]
        header = "theta_deg,current,psi"
        if torque is not None:
            cols.append(np.asarray(torque, dtype=float).ravel())
            header += ",torque"
        np.savetxt(path, np.column_stack(cols), delimiter=",", header=header, comments="",
                   fmt="%.12g")
    else:
        raise ValueError(f"unknown file type of {path!r}: use .npz or .csv")


def load_flux_samples(path: str | os.PathLike) -> FluxSamples:
    """Read ψ(θ, i) and optionally T(θ, i) from an NPZ or CSV file.

    NPZ: arrays ``theta_deg`` (n_θ,), ``current`` (n_i,) in A, ``psi`` (n_θ, n_i) in Wb and
    optionally ``torque`` (n_θ, n_i) in N·m. CSV: a header ``theta_deg,current,psi[,torque]`` and
    one row per (angle, current) point of a full grid, in any order. Angles in degrees, 0 =
    unaligned. No pickled objects are read.
    """
    path = os.fspath(path)
    if path.endswith(".npz"):
        with np.load(path, allow_pickle=False) as data:
            missing = {"theta_deg", "current", "psi"} - set(data.files)
            if missing:
                raise ValueError(f"{path}: missing arrays {sorted(missing)} (has {data.files})")
            torque = np.array(data["torque"], dtype=float) if "torque" in data.files else None
            return FluxSamples(np.radians(np.array(data["theta_deg"], dtype=float)),
                               np.array(data["current"], dtype=float),
                               np.array(data["psi"], dtype=float), torque)
    if path.endswith(".csv"):
        with open(path, encoding="utf-8-sig") as fh:  # -sig: a byte-order mark is dropped
            header = [h.strip() for h in fh.readline().split(",")]
        required = ["theta_deg", "current", "psi"]
        if header[:3] != required or header[3:] not in ([], ["torque"]):
            raise ValueError(f"{path}: header must be 'theta_deg,current,psi[,torque]', got "
                             f"{','.join(header)!r}")
        try:
            table = np.loadtxt(path, delimiter=",", skiprows=1, ndmin=2)
        except ValueError as exc:
            raise ValueError(f"{path}: unreadable numbers: {exc}") from None
        if table.shape[1] != len(header):
            raise ValueError(f"{path}: rows have {table.shape[1]} columns, header {len(header)}")
        theta_deg = np.unique(table[:, 0])  # sorted: the axes come out increasing
        current = np.unique(table[:, 1])
        points, counts = np.unique(table[:, :2], axis=0, return_counts=True)
        if counts.max(initial=1) > 1 or points.shape[0] != theta_deg.size * current.size:
            # a repeat can fill a gap and keep the row count: name both
            have = set(map(tuple, points.tolist()))
            gaps = [(t, i) for t in theta_deg.tolist() for i in current.tolist()
                    if (t, i) not in have]

            def show(pts):
                return ", ".join(f"(theta_deg={t:g}, current={i:g})" for t, i in pts[:5]) or "none"

            raise ValueError(f"{path}: the points do not form a full grid of {theta_deg.size} "
                             f"angles × {current.size} currents: repeated "
                             f"{show(points[counts > 1].tolist())}; missing {show(gaps)}")
        order = np.lexsort((table[:, 1], table[:, 0]))
        grid = table[order]
        if not (np.array_equal(grid[:, 0].reshape(theta_deg.size, -1)[:, 0], theta_deg)
                and np.array_equal(grid[:, 1].reshape(theta_deg.size, -1)[0], current)):
            raise ValueError(f"{path}: the points do not form a full grid (repeated points?)")
        psi = grid[:, 2].reshape(theta_deg.size, current.size)
        torque = grid[:, 3].reshape(theta_deg.size, current.size) if len(header) == 4 else None
        return FluxSamples(np.radians(theta_deg), current, psi, torque)
    raise ValueError(f"unknown file type of {path!r}: use .npz or .csv")


def tables_from_file(path: str | os.PathLike, params: PlantParams) -> MagneticTables:
    """Tables built from a user's magnetisation file for the machine and converter of ``params``.

    The data must reach the converter's current limit plus half the band (the controller drives the
    current there); beyond the largest sampled current each row is extended linearly.
    """
    params.check()
    samples = load_flux_samples(path)
    conv: ConverterParams = params.converter
    need = conv.i_max + 0.5 * conv.band
    if samples.current.size and samples.current[-1] < need:
        raise ValueError(f"{os.fspath(path)}: currents reach {samples.current[-1]:.4g} A; the "
                         f"converter limit needs data up to at least {need:.4g} A")
    _, i_s, psi_s, _ = _check_samples(samples.theta, samples.current, samples.psi,
                                      samples.torque, params.motor.period)
    # as flux_span: the largest flux at current_span × i_max over all angles
    i_span = params.sim.current_span * conv.i_max
    psi_max = float(_extend_rows(i_s, psi_s, np.array([i_span])).max())
    return build_tables(samples.theta, samples.current, samples.psi, samples.torque,
                        period=params.motor.period, psi_max=psi_max, sim=params.sim)


def field_energy(tables: MagneticTables, theta: float, psi: float) -> float:
    """Magnetic field energy W(θ, ψ) = ∫₀^ψ i(θ, ψ') dψ' (J) of one phase at angle ``theta``
    (rad) and flux ``psi`` (Wb) ≥ 0.

    It integrates the current table exactly as the plant interpolates it (bilinear: affine in ψ
    within a cell at a fixed angle, extended linearly beyond the last column), so it is the
    energy the plant's books hold, with no further interpolation error.
    """
    n_theta, n_psi = tables.n_theta, tables.current.shape[1] - 1
    x = float(np.mod(theta, tables.period)) * n_theta / tables.period
    j = min(int(x), n_theta - 1)
    w = x - j
    row = (1.0 - w) * tables.current[j] + w * tables.current[j + 1]
    d_psi = tables.psi_max / n_psi
    k = min(int(psi / d_psi), n_psi - 1)
    full = d_psi * (0.5 * row[0] + row[1:k].sum() + 0.5 * row[k]) if k > 0 else 0.0
    frac = psi - k * d_psi
    return float(full + row[k] * frac + 0.5 * (row[k + 1] - row[k]) / d_psi * frac * frac)
