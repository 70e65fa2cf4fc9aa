"""Steady-state operating points of the drive at constant speed: the data behind look-up tables.

:func:`sweep` runs every combination of motor speed, turn-on angle and current reference, with a
fixed turn-off angle, in one compiled batch (:mod:`ev_srm_env.kernels.sweep`). For each point it
returns the mean torque, the torque ripple and the RMS and peak phase currents over whole
electrical periods in periodic steady state.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from pathlib import Path
from typing import Any, NamedTuple

import numpy as np

from ._validate import ArgumentTypeError
from .kernels import layout as L
from .kernels.sweep import sweep_steady_state
from .magnetics import static_torque
from .params import DEFAULT_PRESET, ConverterParams, LossParams, MotorParams, PlantParams
from .plant import Plant

DEG = math.pi / 180


class SweepResult(NamedTuple):
    """Steady-state outputs on the grid speed × θ_on × i_ref (arrays of that shape)."""

    speed_rpm: np.ndarray
    """Motor speeds (rpm), axis 0."""
    theta_on_deg: np.ndarray
    """Turn-on angles (deg), axis 1."""
    i_ref: np.ndarray
    """Current references (A), axis 2."""
    theta_off_deg: float
    """The fixed turn-off angle (deg)."""
    torque: np.ndarray
    """Mean electromagnetic torque (N·m)."""
    ripple: np.ndarray
    """Torque ripple, max − min (N·m)."""
    i_rms: np.ndarray
    """RMS phase current (A)."""
    i_peak: np.ndarray
    """Peak phase current (A)."""


def sweep(plant: Plant, speed_rpm, theta_on_deg, i_ref, theta_off_deg: float,
          periods_settle: int = 1, periods_measure: int = 1,
          progress: Callable[[int, int], None] | None = None) -> SweepResult:
    """Steady state at every (speed, θ_on, i_ref) of the given 1-D grids, with θ_off fixed.

    Speeds are in rpm (> 0), angles in degrees, currents in A (within the converter limit).
    Each window must be shorter than one period. Raises ``ValueError`` on bad grids.
    ``progress(done, total)``, if given, is called after each speed (one compiled batch each).
    """
    speeds = np.asarray(speed_rpm, dtype=float)
    ons = np.asarray(theta_on_deg, dtype=float)
    currents = np.asarray(i_ref, dtype=float)
    for name, arr in (("speed_rpm", speeds), ("theta_on_deg", ons), ("i_ref", currents)):
        if arr.ndim != 1 or arr.size == 0 or not np.all(np.isfinite(arr)):
            raise ValueError(f"{name} must be a non-empty 1-D array of finite values")
    if np.any(speeds <= 0):
        raise ValueError("speed_rpm must be > 0 (steady state needs the rotor turning)")
    period_deg = math.degrees(plant.params.motor.period)
    width = theta_off_deg - ons
    if not (math.isfinite(theta_off_deg) and np.all((width > 0) & (width < period_deg))):
        raise ValueError(f"theta_off_deg − theta_on_deg must be in (0, {period_deg:.6g}) deg for "
                         f"every θ_on, got theta_off_deg = {theta_off_deg!r}")
    if np.any(currents < 0) or np.any(currents > plant.params.converter.i_max):
        raise ValueError(f"i_ref must be in [0, {plant.params.converter.i_max}] A")
    if not (int(periods_settle) >= 0 and int(periods_measure) >= 1):
        raise ValueError("periods_settle must be ≥ 0 and periods_measure ≥ 1")
    grid = np.stack(np.meshgrid(speeds * 2 * math.pi / 60, ons * DEG, currents, indexing="ij"),
                    axis=-1).reshape(-1, 3)
    out = np.zeros((grid.shape[0], L.N_OUT))
    per_speed = ons.size * currents.size
    for k in range(speeds.size):  # points are speed-major: one batch per speed
        rows = slice(k * per_speed, (k + 1) * per_speed)
        sweep_steady_state(grid[rows], theta_off_deg * DEG, plant.p, plant.tables.current,
                           plant.tables.torque, plant.grid, plant.dt, int(periods_settle),
                           int(periods_measure), out[rows])
        if progress is not None:
            progress(k + 1, speeds.size)
    shape = (speeds.size, ons.size, currents.size)
    return SweepResult(speeds, ons, currents, float(theta_off_deg),
                       out[:, L.Y_T_MEAN].reshape(shape),
                       (out[:, L.Y_T_MAX] - out[:, L.Y_T_MIN]).reshape(shape),
                       out[:, L.Y_I_RMS].reshape(shape), out[:, L.Y_I_PEAK].reshape(shape))


# --- the look-up tables of the paper's controllers ---------------------------------------------

FIXED_ANGLES_DEG = (1.0, 16.0)
"""θ_on, θ_off (deg) of the paper's normal controller (single-phase excitation)."""
PROPOSED_THETA_OFF_DEG = 25.0
"""θ_off (deg) of the paper's proposed controller (multi-phase excitation)."""
BRAKE_THETA_ON_DEG = 1.0
"""The θ_on (deg) at which the proposed controller brakes: with θ_off = 25° the env mirrors the
window [1°, 25°) into [35°, 59°) of the falling-inductance half."""
DEFAULT_SPEEDS_RPM = tuple(float(s) for s in range(50, 851, 50))
"""Sweep speeds (rpm): 50 … 850, past the 600 rpm of eq 8's top speed, so the tables still
cover an overshoot. Below 50 rpm the tables hold their 50 rpm values (the voltage limit does not
act there)."""
DEFAULT_THETA_ON_DEG = tuple(float(a) for a in range(-15, 11))
"""Turn-on angles (deg) of the proposed controller's sweep: the env's action range, 1° apart."""
CURRENT_STEP_A = 0.5
"""Step (A) of the sweeps' current references, from one step to the converter's limit."""
TORQUE_STEP_NM = 0.1
"""Step (N·m) of the look-up table's torque commands, from 0 to one step past the proposed
sweep's largest torque."""


def currents_to_limit(i_max: float) -> tuple[float, ...]:
    """The sweeps' current references (A): :data:`CURRENT_STEP_A` steps up to the converter
    limit ``i_max`` (A, > 0), the limit itself last (0.5 … 6 A at the default's 6 A)."""
    if not (math.isfinite(i_max) and i_max > 0):
        raise ValueError(f"i_max must be a finite current > 0 A, got {i_max!r}")
    n = math.floor(i_max / CURRENT_STEP_A + 1e-9)
    steps = [CURRENT_STEP_A * k for k in range(1, n + 1)]
    return tuple(steps if steps and abs(steps[-1] - i_max) < 1e-9 else steps + [float(i_max)])


def torque_commands_past(peak: float) -> tuple[float, ...]:
    """The look-up table's torque commands (N·m): :data:`TORQUE_STEP_NM` steps from 0 to one
    step past ``peak`` (N·m, finite, ≥ 0), the proposed sweep's largest torque (0 … 4.2 at the
    default's 4.13 N·m)."""
    if not (math.isfinite(peak) and peak >= 0):
        raise ValueError(f"peak must be a finite torque ≥ 0 N·m, got {peak!r}")
    return tuple(TORQUE_STEP_NM * k for k in range(math.floor(peak / TORQUE_STEP_NM + 1e-9) + 2))


class TurnOnTable(NamedTuple):
    """The proposed controller's look-up table on the grid speed × torque command."""

    speed_rpm: np.ndarray
    """Motor speeds (rpm), axis 0."""
    torque_cmd: np.ndarray
    """Torque commands (N·m), axis 1."""
    theta_on_deg: np.ndarray
    """Chosen turn-on angle (deg)."""
    i_ref: np.ndarray
    """Chosen current reference (A)."""
    torque: np.ndarray
    """Mean torque the choice delivers (N·m): the command, or less where it is out of reach."""
    i_rms: np.ndarray
    """RMS phase current of the choice (A)."""


def _first_crossing(torque: np.ndarray, currents: np.ndarray, target: float):
    """The least current (A) whose torque reaches ``target`` along one monotone-in-prefix curve
    with the origin prepended, linearly interpolated; ``None`` if out of reach."""
    hit = np.nonzero(torque >= target)[0]
    if hit.size == 0:
        return None
    j = int(hit[0])
    t0, c0 = (0.0, 0.0) if j == 0 else (torque[j - 1], currents[j - 1])
    w = 1.0 if torque[j] == t0 else (target - t0) / (torque[j] - t0)
    return j, w, c0 + w * (currents[j] - c0)


def select_turn_on(res: SweepResult, torque_cmd) -> TurnOnTable:
    """The paper's table: for each speed and torque command, the (θ_on, i_ref) of ``res`` that
    delivers the torque with the least RMS phase current.

    Along i_ref the torque and RMS current are interpolated linearly (from 0 at 0 A), so i_ref
    is continuous and θ_on is one of the sweep's angles. Where no angle reaches the command,
    the point of the largest torque is chosen: the best the drive can do at that speed.
    """
    cmd = np.asarray(torque_cmd, dtype=float)
    if cmd.ndim != 1 or cmd.size < 2 or not np.all(np.diff(cmd) > 0) or cmd[0] < 0:
        raise ValueError("torque_cmd must be increasing, ≥ 0, with at least two values")
    shape = (res.speed_rpm.size, cmd.size)
    on, iref, torque, irms = (np.zeros(shape) for _ in range(4))
    for s in range(shape[0]):
        for k, target in enumerate(cmd):
            best = None
            for a in range(res.theta_on_deg.size):
                hit = _first_crossing(res.torque[s, a], res.i_ref, target)
                if hit is None:
                    continue
                j, w, current = hit
                r0 = 0.0 if j == 0 else res.i_rms[s, a, j - 1]
                rms = r0 + w * (res.i_rms[s, a, j] - r0)
                if best is None or rms < best[3]:
                    best = (res.theta_on_deg[a], current, target, rms)
            if best is None:  # out of reach: the largest torque at this speed
                a_top, j_top = np.unravel_index(np.argmax(res.torque[s]), res.torque[s].shape)
                best = (res.theta_on_deg[a_top], res.i_ref[j_top], res.torque[s, a_top, j_top],
                        res.i_rms[s, a_top, j_top])
            on[s, k], iref[s, k], torque[s, k], irms[s, k] = best
    if cmd[0] == 0.0:  # zero torque needs no current at any angle: keep θ_on continuous
        on[:, 0] = on[:, 1]
    return TurnOnTable(res.speed_rpm, cmd, on, iref, torque, irms)


class ControlTables(NamedTuple):
    """Everything the paper's two controllers need, from steady-state sweeps of one plant.

    ``fixed`` is the sweep at θ_on = 1°, θ_off = 16° (axis 1 has one angle) and ``fixed_brake``
    its window mirrored into the falling-inductance half, [44°, 59°). ``proposed`` is the sweep
    over θ_on at θ_off = 25° and ``proposed_brake`` the mirrored [35°, 59°). ``lut`` is
    :func:`select_turn_on` of ``proposed``. Braking torques are negative. ``fingerprint`` holds
    the motor and converter parameters and dt the sweeps were run with (see
    :func:`control_fingerprint`).
    """

    fixed: SweepResult
    fixed_brake: SweepResult
    proposed: SweepResult
    proposed_brake: SweepResult
    lut: TurnOnTable
    fingerprint: np.ndarray


def control_fingerprint(plant: Plant) -> np.ndarray:
    """The parameters a steady-state table depends on: the motor's, the converter's and the
    losses' fields, dt, and a checksum of the magnetic tables (the vehicle plays no part at
    held speed). The integrator is not part of it: tables built with the fixed step serve the
    event-driven one, whose steady states agree with a 0.5 µs fixed step's within 1 % in torque
    (``tests/test_event.py``), closer than the 2 µs step's."""
    p = plant.params
    return np.array([*p.motor, *p.converter, *p.losses, plant.dt,
                     float(np.sum(plant.tables.current)), float(np.sum(plant.tables.torque))],
                    dtype=float)


def fingerprint_matches(plant: Plant, fingerprint) -> bool:
    """Whether ``fingerprint`` (of a table or map built earlier) is ``plant``'s
    :func:`control_fingerprint`, to 1e-9 relative."""
    own, other = control_fingerprint(plant), np.asarray(fingerprint, dtype=float)
    return own.shape == other.shape and bool(np.allclose(own, other, rtol=1e-9, atol=0.0))


TORQUE_MARGIN = 3.0
"""A table torque may reach this many times the analytic model's peak static torque at the
current limit plus the band (measured magnetics differ from the model, not by ×1000)."""
CURRENT_MARGIN = 1.5
"""RMS and peak currents may reach this many times the current limit plus the band."""


def check_table_values(tables: ControlTables, origin: str = "control tables") -> ControlTables:
    """Return ``tables`` unchanged, or raise ``ValueError`` naming the part and field
    (``lut.i_ref``, ``proposed.torque``, …) whose values are implausible for the motor and
    converter of its fingerprint: axes 1-D, finite and strictly increasing (speeds > 0 rpm,
    currents in (0, i_max] A, angles within ± one period), arrays of the axes' shape and finite,
    current references in [0, i_max], RMS and peak currents in [0, 1.5·(i_max + band)], the
    look-up table's torques ≥ 0 and every |torque| ≤ 3 × the model's peak static torque."""
    if not isinstance(tables, ControlTables):
        raise ArgumentTypeError(f"control_tables must be a ControlTables, got "
                                f"{type(tables).__name__}")
    n_m, n_c = len(MotorParams._fields), len(ConverterParams._fields)
    n_fp = n_m + n_c + len(LossParams._fields) + 3
    fp = np.asarray(tables.fingerprint)
    if fp.dtype.kind != "f" or fp.shape != (n_fp,) or not np.isfinite(fp).all():
        raise ValueError(f"{origin}: fingerprint must be {n_fp} finite floats (motor, "
                         f"converter, losses, dt, two checksums), got shape {fp.shape}; tables "
                         f"saved before the pole arcs and losses were parameters: rebuild them")
    motor = MotorParams(*fp[:n_m].tolist())
    conv = ConverterParams(*fp[n_m:n_m + n_c].tolist())
    period = math.degrees(motor.period)
    i_top = conv.i_max + conv.band
    theta = np.linspace(0.0, motor.period, 721)
    t_top = TORQUE_MARGIN * float(np.max(np.abs(static_torque(theta, i_top, motor))))

    def axis(name, a, lo, hi, size=1):
        a = np.asarray(a)
        ok = (a.dtype.kind in "iuf" and a.ndim == 1 and a.size >= size and np.isfinite(a).all()
              and np.all(np.diff(a) > 0) and a.min() >= lo and a.max() <= hi)
        if not ok:
            raise ValueError(f"{origin}: {name} must be a 1-D axis of ≥ {size} finite, strictly "
                             f"increasing values in [{lo:.6g}, {hi:.6g}], got "
                             f"{np.array2string(a, threshold=8)}")
        return a.size

    def values(name, a, shape, lo, hi):
        a = np.asarray(a)
        if a.shape != shape:
            raise ValueError(f"{origin}: {name} must have the axes' shape {shape}, got {a.shape}")
        if a.dtype.kind not in "iuf" or not np.isfinite(a).all():
            raise ValueError(f"{origin}: {name} must be finite numbers")
        if a.size and (a.min() < lo or a.max() > hi):
            raise ValueError(f"{origin}: {name} must lie in [{lo:.6g}, {hi:.6g}] for this motor "
                             f"and converter, got {a.min():.6g} … {a.max():.6g}")

    for part in ("fixed", "fixed_brake", "proposed", "proposed_brake"):
        res = getattr(tables, part)
        if not isinstance(res, SweepResult):
            raise ArgumentTypeError(f"{origin}: {part} must be a SweepResult")
        shape: tuple = (axis(f"{part}.speed_rpm", res.speed_rpm, 1e-9, 1e6),
                 axis(f"{part}.theta_on_deg", res.theta_on_deg, -period, period),
                 axis(f"{part}.i_ref", res.i_ref, 1e-9, conv.i_max + 1e-9))
        if not (isinstance(res.theta_off_deg, (int, float)) and math.isfinite(res.theta_off_deg)):
            raise ValueError(f"{origin}: {part}.theta_off_deg must be a finite angle (deg)")
        values(f"{part}.torque", res.torque, shape, -t_top, t_top)
        values(f"{part}.ripple", res.ripple, shape, 0.0, 2 * t_top)
        values(f"{part}.i_rms", res.i_rms, shape, 0.0, CURRENT_MARGIN * i_top)
        values(f"{part}.i_peak", res.i_peak, shape, 0.0, CURRENT_MARGIN * i_top)
    lut = tables.lut
    if not isinstance(lut, TurnOnTable):
        raise ArgumentTypeError(f"{origin}: lut must be a TurnOnTable")
    shape = (axis("lut.speed_rpm", lut.speed_rpm, 1e-9, 1e6, size=2),
             axis("lut.torque_cmd", lut.torque_cmd, 0.0, t_top, size=2))
    values("lut.theta_on_deg", lut.theta_on_deg, shape, -period, period)
    values("lut.i_ref", lut.i_ref, shape, 0.0, conv.i_max + 1e-9)
    values("lut.torque", lut.torque, shape, 0.0, t_top)
    values("lut.i_rms", lut.i_rms, shape, 0.0, CURRENT_MARGIN * i_top)
    return tables


def check_control_tables(plant: Plant, tables: ControlTables) -> None:
    """Refuses ``tables`` whose values are implausible (:func:`check_table_values`) or that
    were built for another motor, converter, dt or magnetic tables than ``plant``'s (they would
    command the wrong currents), naming the field or the remedy."""
    check_table_values(tables)
    if not fingerprint_matches(plant, tables.fingerprint):
        raise ValueError("the control tables were built for another motor, converter, losses, "
                         "dt or magnetic tables than this env's plant: build them for it with "
                         "ev_srm_env.steady_state.build_control_tables(Plant(params, "
                         "tables))")


def build_control_tables(plant: Plant | None = None, speed_rpm=DEFAULT_SPEEDS_RPM,
                         theta_on_deg=DEFAULT_THETA_ON_DEG, i_ref=None, torque_cmd=None,
                         progress: Callable[[int, int], None] | None = None) -> ControlTables:
    """Run the four sweeps of :class:`ControlTables` on ``plant`` (default: the default
    preset's) and select the look-up table. ``i_ref`` (A) defaults to
    :func:`currents_to_limit` of the plant's converter limit, ``torque_cmd`` (N·m) to
    :func:`torque_commands_past` the proposed sweep's largest torque. ``progress(done,
    total)`` counts speeds over all four sweeps."""
    plant = Plant() if plant is None else plant
    if i_ref is None:
        i_ref = currents_to_limit(plant.params.converter.i_max)
    speeds = np.asarray(speed_rpm, dtype=float)
    period = math.degrees(plant.params.motor.period)
    on_f, off_f = FIXED_ANGLES_DEG
    jobs = [((on_f,), off_f), ((period - off_f,), period - on_f), (theta_on_deg,
            PROPOSED_THETA_OFF_DEG), ((period - PROPOSED_THETA_OFF_DEG,),
                                      period - BRAKE_THETA_ON_DEG)]
    done = [0]

    def tick(_k, _n):
        done[0] += 1
        if progress is not None:
            progress(done[0], len(jobs) * speeds.size)

    fixed, fixed_brake, proposed, proposed_brake = (
        sweep(plant, speeds, ons, i_ref, off, progress=tick) for ons, off in jobs)
    if torque_cmd is None:
        torque_cmd = torque_commands_past(float(np.max(proposed.torque)))
    return ControlTables(fixed, fixed_brake, proposed, proposed_brake,
                         select_turn_on(proposed, torque_cmd), control_fingerprint(plant))


def _build_one(job: tuple[PlantParams, dict]) -> ControlTables:
    """:func:`build_control_tables` of one design (a module-level function, so that process
    pools and Ray can ship it)."""
    params, grid = job
    return build_control_tables(Plant(params), **grid)


def build_control_tables_many(params_list, map: Callable = map, **grid) -> list[ControlTables]:
    """:func:`build_control_tables` for each :class:`~ev_srm_env.params.PlantParams` of
    ``params_list`` (a sweep over motor designs), through ``map``: the builtin (serial, the
    default), ``concurrent.futures``' ``Executor.map`` or any map with its signature (e.g. one
    over Ray tasks). ``grid`` holds the keyword arguments of :func:`build_control_tables` other
    than ``plant`` and ``progress`` (``speed_rpm``, ``theta_on_deg``, ``i_ref``,
    ``torque_cmd``). Each design's tables are those of the serial path, whatever the map (each
    job builds its own plant)."""
    params_list = list(params_list)
    bad = [n for n, p in enumerate(params_list) if not isinstance(p, PlantParams)]
    if bad:
        raise ArgumentTypeError(f"params_list must hold PlantParams; entries {bad} do not")
    unknown = sorted(set(grid) - {"speed_rpm", "theta_on_deg", "i_ref", "torque_cmd"})
    if unknown:
        raise ValueError(f"build_control_tables_many: unknown grid arguments {unknown}")
    if not callable(map):
        raise ArgumentTypeError(f"map must be callable like the builtin map, got {map!r}")
    return list(map(_build_one, [(p.check(), dict(grid)) for p in params_list]))


def save_control_tables(path, tables: ControlTables, command: str = "") -> None:
    """Write ``tables`` to an NPZ file (no pickle): ``<part>.<field>`` arrays, with the command
    that built them."""
    data: dict[str, Any] = {"fingerprint": tables.fingerprint, "command": np.array(command)}
    for part in ("fixed", "fixed_brake", "proposed", "proposed_brake", "lut"):
        for field, value in getattr(tables, part)._asdict().items():
            data[f"{part}.{field}"] = np.asarray(value)
    np.savez_compressed(path, **data)


DATA_DIR = Path(__file__).parent / "data"


def shipped_tables_path(preset: str) -> Path:
    """Where the package ships the control tables of the preset ``preset``
    (``data/control_tables_<preset>.npz``, rebuilt by ``python scripts/build_lut.py --preset
    NAME --out PATH``); the file need not exist."""
    return DATA_DIR / f"control_tables_{preset}.npz"


DEFAULT_TABLES_PATH = shipped_tables_path(DEFAULT_PRESET)
"""The shipped tables of the default preset, rebuilt by ``python scripts/build_lut.py``."""


def shipped_tables_for(plant: Plant) -> Path | None:
    """The shipped control-table file built for ``plant`` (the ``data/control_tables_*.npz``
    whose fingerprint is the plant's, :func:`fingerprint_matches`), or None where the package
    ships none for it. Raises ``ValueError`` naming a shipped file it cannot read."""
    for path in sorted(DATA_DIR.glob("control_tables_*.npz")):
        try:
            with np.load(path, allow_pickle=False) as z:
                fingerprint = z["fingerprint"] if "fingerprint" in z else None
        except (OSError, ValueError) as err:
            raise ValueError(f"{path}: unreadable control-table file ({err})") from None
        if fingerprint is not None and fingerprint_matches(plant, fingerprint):
            return path
    return None


def load_control_tables(path=None, plant: Plant | None = None) -> ControlTables:
    """Read tables written by :func:`save_control_tables`: from ``path``; or the shipped ones
    built for ``plant`` (:func:`shipped_tables_for`); or, given neither, those of the default
    preset (:data:`~ev_srm_env.params.DEFAULT_PRESET`). Raises ``ValueError`` for both
    arguments at once, for a plant the package ships no tables for (naming the remedy), for a
    missing array, or naming the field of implausible values (:func:`check_table_values`), at
    load rather than at the first use."""
    if path is not None and plant is not None:
        raise ValueError("load_control_tables: give a path or a plant, not both")
    if plant is not None:
        path = shipped_tables_for(plant)
        if path is None:
            shipped = sorted(f.stem.removeprefix("control_tables_")
                             for f in DATA_DIR.glob("control_tables_*.npz"))
            raise ValueError(f"the package ships control tables for the presets {shipped} "
                             f"only, none for this plant (another motor, converter, losses, dt "
                             f"or magnetic tables): build them with ev_srm_env.steady_state."
                             f"build_control_tables(Plant(params)) (or python scripts/"
                             f"build_lut.py --preset NAME) and pass them")
    elif path is None:
        path = DEFAULT_TABLES_PATH
    path = Path(path)
    with np.load(path, allow_pickle=False) as z:
        def part(cls, name):
            try:
                values = {f: z[f"{name}.{f}"] for f in cls._fields}
            except KeyError as err:
                raise ValueError(f"{path}: not a control-table file, missing {err}") from None
            if cls is SweepResult:
                values["theta_off_deg"] = float(values["theta_off_deg"])
            return cls(**values)

        tables = ControlTables(part(SweepResult, "fixed"), part(SweepResult, "fixed_brake"),
                               part(SweepResult, "proposed"), part(SweepResult, "proposed_brake"),
                               part(TurnOnTable, "lut"), z["fingerprint"])
    return check_table_values(tables, str(path))


def braking_sweep(plant: Plant, speed_rpm, theta_on_deg, i_ref,
                  theta_off_deg: float = PROPOSED_THETA_OFF_DEG, **kwargs) -> SweepResult:
    """:func:`sweep` in the braking windows the env mirrors from the motoring ones: for each
    θ_on (deg) of ``theta_on_deg`` the window [P − θ_off, P − θ_on) of the falling-inductance
    half (P the period, deg), a shorter one for a larger θ_on. Axis 1 holds the motoring θ_on
    each window mirrors (what the env's action names, with a negative i_ref); its torques are
    negative, but a window reaching past the unaligned position (θ_on < 0) motors at low
    current. :func:`braking_table` selects from it. Speeds in rpm, angles in degrees (θ_off of
    the motoring window), currents in A; ``kwargs`` go to :func:`sweep`. The shipped tables'
    ``proposed_brake`` is its θ_on = 1° (tested)."""
    ons = np.asarray(theta_on_deg, dtype=float)
    if ons.ndim != 1 or ons.size == 0 or not np.all(np.isfinite(ons)):
        raise ValueError("theta_on_deg must be a non-empty 1-D array of finite values")
    period = math.degrees(plant.params.motor.period)
    parts = [sweep(plant, speed_rpm, (period - theta_off_deg,), i_ref, period - on, **kwargs)
             for on in ons]
    first = parts[0]
    return SweepResult(first.speed_rpm, ons, first.i_ref, float(theta_off_deg),
                       *(np.concatenate([getattr(r, f) for r in parts], axis=1)
                         for f in ("torque", "ripple", "i_rms", "i_peak")))


def braking_table(res: SweepResult, torque_cmd) -> TurnOnTable:
    """:func:`select_turn_on` of a braking sweep (negative torques), with the braking torques
    as magnitudes: the least-RMS-current i_ref of each braking torque command (N·m, ≥ 0)."""
    return select_turn_on(res._replace(torque=-res.torque), torque_cmd)


def servo_arrays(motoring: TurnOnTable, braking: TurnOnTable) -> tuple[np.ndarray, np.ndarray]:
    """The tables of :func:`ev_srm_env.kernels.control.serve_torque`: ``servo`` of shape
    (N_SERVO, speeds, torques), rows ``SV_*`` of :mod:`ev_srm_env.kernels.layout` (motoring
    θ_on and i_ref, braking i_ref, the torques each delivers), and ``axes``, the speeds (rpm)
    then the torque commands (N·m). Both tables must share their axes."""
    if not (np.array_equal(motoring.speed_rpm, braking.speed_rpm)
            and np.array_equal(motoring.torque_cmd, braking.torque_cmd)):
        raise ValueError("the motoring and braking tables must share their speed and torque "
                         "axes")
    for name in ("speed_rpm", "torque_cmd"):
        axis = getattr(motoring, name)
        if axis.ndim != 1 or axis.size < 2 or not np.all(np.diff(axis) > 0):
            raise ValueError(f"the table's {name} axis must increase, with at least 2 values")
    servo = np.stack([motoring.theta_on_deg, motoring.i_ref, braking.i_ref, motoring.torque,
                      braking.torque]).astype(float)
    if not np.all(np.isfinite(servo)):
        raise ValueError("the servo tables contain non-finite values")
    return servo, np.concatenate([motoring.speed_rpm, motoring.torque_cmd]).astype(float)


def lut_servo(tables: ControlTables) -> tuple[np.ndarray, np.ndarray]:
    """:func:`servo_arrays` of the paper's proposed controller: its look-up table for motoring,
    and for braking the least-current i_ref of its mirrored window at θ_on =
    :data:`BRAKE_THETA_ON_DEG` (what ``EVSRMEnv(action_mode="torque")`` and
    :class:`agents.baselines.LookupTablePolicy` serve)."""
    return servo_arrays(tables.lut, braking_table(tables.proposed_brake, tables.lut.torque_cmd))


def envelope(res: SweepResult) -> tuple[np.ndarray, np.ndarray]:
    """The torque (N·m) and mechanical power (W) envelope against speed: at each speed of
    ``res`` the largest mean torque over its angles and currents."""
    torque = res.torque.reshape(res.speed_rpm.size, -1).max(axis=1)
    return torque, torque * res.speed_rpm * 2 * math.pi / 60
