"""How far the paper's seven claims hold when the calibration moves: one parameter at a time.

The bus voltage, ``paper_braking``'s cruise speed, the pole arcs, the assumed drag terms and the
current limit are calibrations or assumptions (:mod:`ev_srm_env.params`), not the paper's
figures. The study's axes are values around :data:`BASE` (``paper_1hp_8_6``, the first
calibration); a calibrated preset is a point of them (:data:`CALIBRATIONS`: the default
``paper_8_6_arcs`` is arcs 8°, 15.5 V, 8 A). :func:`run_variant` moves one of them around a
preset (:data:`STUDY` names them and their values), rebuilds the control tables where the
sweep depends on it (motor and converter:
:func:`ev_srm_env.steady_state.build_control_tables`), runs both controllers on
``paper_cycle`` and ``paper_braking`` and returns each claim's margin
(:attr:`agents.paper.Claim.margin`, > 0 holds). ``python scripts/sensitivity.py`` runs the study.
"""

from __future__ import annotations

import functools
import math
from collections.abc import Callable, Mapping
from typing import NamedTuple

from ev_srm_env.params import PlantParams, get_preset
from ev_srm_env.plant import Plant
from ev_srm_env.steady_state import (
    ControlTables,
    build_control_tables,
    control_fingerprint,
    load_control_tables,
    shipped_tables_for,
    shipped_tables_path,
)

from .paper import CRUISE, Claim, check_claims, run_experiments

DEG = math.pi / 180

BASE = "paper_1hp_8_6"
"""The preset the study's axes start from (its :data:`STUDY` defaults: 24 V, half-pitch arcs,
6 A, the assumed drag)."""


def _bus(p: PlantParams, value: float) -> PlantParams:
    return p._replace(converter=p.converter._replace(u_dc=value))


def _arcs(p: PlantParams, value: float) -> PlantParams:
    """``value``: the flat zone (deg) either side of the unaligned position of an 8/6 machine;
    β_r = β_s + 2° (a 1° aligned plateau either side), except 0: the default half-pitch
    arcs."""
    if value == 0.0:
        return p
    beta_s = 29.0 - value
    return p._replace(motor=p.motor._replace(beta_s=beta_s * DEG, beta_r=(beta_s + 2.0) * DEG))


def _drag(p: PlantParams, value: float) -> PlantParams:
    d = get_preset(BASE)
    return p._replace(motor=p.motor._replace(b_m=value * d.motor.b_m),
                      drivetrain=p.drivetrain._replace(k_coupling=value * d.drivetrain.k_coupling))


def _limit(p: PlantParams, value: float) -> PlantParams:
    return p._replace(converter=p.converter._replace(i_max=value))


class Parameter(NamedTuple):
    """One axis of the study."""

    label: str
    """What moves, with its unit."""
    axis: str
    """A short form of the label, for a figure's axis."""
    values: tuple[float, ...]
    """The values studied; :attr:`default` among them."""
    default: float
    apply: Callable[[PlantParams, float], PlantParams] | None
    """The preset with the value; None for the cruise speed (a scenario's, not the plant's)."""
    tables: bool
    """Whether the control tables depend on it (they are rebuilt)."""


STUDY = {
    "u_dc": Parameter("bus voltage (V)", "bus voltage (V)", (19.2, 21.6, 24.0, 26.4, 28.8), 24.0,
                      _bus, True),
    "cruise": Parameter("paper_braking's cruise speed (m/s)", "cruise speed (m/s)",
                        (0.30, 0.34, 0.38, 0.42, 0.46, 0.50), CRUISE, None, False),
    "arcs": Parameter("flat zone either side of unaligned (deg; pole arcs β_s = 29° − zone, "
                      "β_r = β_s + 2°)", "flat zone past unaligned (deg)", (0.0, 2.0, 5.0, 8.0),
                      0.0, _arcs, True),
    "drag": Parameter("rotor friction and coupling drag (× the assumed values)",
                      "drag (× assumed)", (0.0, 0.5, 1.0, 2.0), 1.0, _drag, False),
    "i_max": Parameter("current limit (A)", "current limit (A)", (5.0, 6.0, 7.0), 6.0, _limit,
                       True),
}
"""The study's parameters, one at a time around :data:`BASE` (or a calibrated preset)."""


CALIBRATIONS: dict[str, dict[str, float]] = {
    "paper_8_6_arcs": {"arcs": 8.0, "u_dc": 15.5, "i_max": 8.0},
}
"""The calibrated presets other than :data:`BASE`, as :data:`STUDY` values around it
(``--preset`` of ``scripts/sensitivity.py``, :data:`~ev_srm_env.params.DEFAULT_PRESET` by
default): :func:`params_for` of each is the preset (a test checks)."""


def params_for(settings: Mapping[str, float]) -> PlantParams:
    """:data:`BASE` with :data:`STUDY`'s parameters at ``settings``' values (the cruise speed is
    a scenario's, not the plant's)."""
    params = get_preset(BASE)
    for key, v in settings.items():
        _check_value(key, v)
        apply = STUDY[key].apply
        if apply is not None:
            params = apply(params, v)
    return params.check()


def tables_for(params: PlantParams, rebuild: bool) -> ControlTables:
    """Control tables for ``params``: the shipped ones where the sweep does not depend on what
    moved (held-speed sweeps see neither the vehicle, the coupling nor the rotor friction: the
    shipped tables with ``params``' fingerprint), those the package ships for ``params`` (a
    calibrated preset's), else built (:func:`~ev_srm_env.steady_state.build_control_tables`'
    grids: the currents to the limit, the torque commands past the proposed sweep's peak)."""
    if not rebuild:
        base = load_control_tables(shipped_tables_path(BASE))
        return base._replace(fingerprint=control_fingerprint(Plant(params)))
    return _built_tables(params)


@functools.lru_cache(maxsize=8)
def _built_tables(params: PlantParams) -> ControlTables:
    """Tables for ``params``, the shipped ones where there are (cached: a study's variants
    share them)."""
    plant = Plant(params)
    if shipped_tables_for(plant) is not None:
        return load_control_tables(plant=plant)
    return build_control_tables(plant)


def study_values(name: str, around: Mapping[str, float] | None = None) -> tuple[float, ...]:
    """The values :data:`STUDY` moves ``name`` through around a candidate (``around``, as in
    :func:`run_variant`): the bus voltage at 0.8–1.2 × the candidate's (±10 % among them), the
    others at their listed values with the candidate's added."""
    around = around or {}
    if name == "u_dc":
        center = around.get("u_dc", STUDY["u_dc"].default)
        return tuple(round(center * f, 6) for f in (0.8, 0.9, 1.0, 1.1, 1.2))
    values = set(STUDY[name].values)
    if name in around:
        values.add(around[name])
    return tuple(sorted(values))


def _check_value(name: str, value: float) -> None:
    if name not in STUDY:
        raise ValueError(f"unknown study parameter {name!r}; use one of {sorted(STUDY)}")
    if not math.isfinite(value) or value < 0:
        raise ValueError(f"{name} must be a finite value ≥ 0, got {value!r}")


def run_variant(name: str, value: float, seeds=(0,),
                around: Mapping[str, float] | None = None) -> list[Claim]:
    """The seven claims with :data:`STUDY`'s parameter ``name`` at ``value``, the others at
    ``around``'s values where it names them (a candidate calibration; ``{"arcs": 8.0, "u_dc":
    15.0}``) and :data:`BASE`'s elsewhere, on the first of ``seeds``."""
    settings = dict(around or {})
    settings[name] = value
    params = params_for(settings)
    cruise = settings.get("cruise", CRUISE)
    rebuild = any(STUDY[k].tables and v != STUDY[k].default for k, v in settings.items())
    tables = tables_for(params, rebuild)
    runs = run_experiments(seeds=seeds, params=params, tables=tables, cruise=cruise)
    return check_claims(runs, tables, cruise=cruise, params=params)
