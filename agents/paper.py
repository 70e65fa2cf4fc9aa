"""The paper's experiments (Tables 1 and 2, figs 7–10) with the two baselines, and its claims.

:func:`run_experiments` runs both controllers on ``paper_cycle`` and ``paper_braking`` through
the evaluation harness. :func:`check_claims` tests the paper's seven claims on those records and
on the steady-state tables. Each claim is a :class:`Claim` that says whether it holds and with
which numbers. ``ev-srm-reproduce`` (:mod:`agents.commands.reproduce`) draws the figures and
writes the tables, and ``tests/test_paper.py`` asserts every claim.
"""

from __future__ import annotations

import functools
import math
from typing import NamedTuple

import numpy as np

from ev_srm_env.params import PlantParams, get_preset
from ev_srm_env.steady_state import (
    DEFAULT_THETA_ON_DEG,
    FIXED_ANGLES_DEG,
    PROPOSED_THETA_OFF_DEG,
    ControlTables,
    SweepResult,
    envelope,
    sweep,
)

from .evaluate import episode_metrics, evaluate

POLICIES = {"fixed": "normal controller (θ_on 1°, θ_off 16°)",
            "lut": "proposed controller (look-up table, θ_off 25°)"}
SCENARIOS = ("paper_cycle", "paper_braking")
CRUISE = 0.38
"""m/s: the cruise reference of ``paper_braking`` (:func:`ev_srm_env.reference.paper_braking`)."""


class Claim(NamedTuple):
    """One of the paper's claims, as measured here."""

    number: int
    text: str
    holds: bool
    evidence: str
    margin: float
    """By how much it holds: the smallest of its conditions' margins, > 0 exactly when it
    holds. A comparison's margin is the share by which a quantity beats its threshold, e.g.
    (t_normal − t_proposed)/t_normal; a reference reached or held within a tolerance (claims
    2 and 6) counts the share of the tolerance left, at most 1."""


def _over(a: float, b: float) -> float:
    """The share by which ``a`` exceeds ``b`` ≥ 0: a/b − 1 (± inf or 0 for b = 0)."""
    if b == 0.0:
        return math.inf if a > 0.0 else (0.0 if a == 0.0 else -math.inf)
    return a / b - 1.0


def _under(a: float, b: float) -> float:
    """The share by which ``a`` ≥ 0 stays below ``b`` ≥ 0: 1 − a/b (0 or −inf for b = 0)."""
    if b == 0.0:
        return 0.0 if a == 0.0 else -math.inf
    return 1.0 - a / b


def _secs(t: float) -> str:
    """A time (s) for a claim's evidence: ``0.220 s``, or ``never`` for inf."""
    return f"{t:.3f} s" if math.isfinite(t) else "never"


def _claim(number: int, text: str, margins, evidence: str) -> Claim:
    margin = float(min(m if m == m else -math.inf for m in margins))  # NaN (inf/inf): fails
    return Claim(number, text, margin > 0.0, evidence, margin)


def run_experiments(seeds=(0,), progress=None, params=None, tables: ControlTables | None = None,
                    cruise: float = CRUISE) -> dict[tuple[str, str], tuple[dict, list[dict]]]:
    """Both baselines on both paper scenarios: ``{(policy, scenario): (metrics, records)}``.
    ``progress``: as :func:`agents.evaluate.evaluate`'s (told of each of the 4 × ``len(seeds)``
    episodes). A variant of the plant: its ``params`` (:class:`~ev_srm_env.params.PlantParams`)
    with the control ``tables`` built for it, and ``paper_braking``'s ``cruise`` speed (m/s);
    the default preset's plant (:data:`~ev_srm_env.params.DEFAULT_PRESET`, not ``EVSRM-v1``'s
    ``paper_1hp_8_6``) and its shipped tables by default."""
    from ev_srm_env.reference import Scenario, paper_braking

    env_kwargs = {"params": get_preset() if params is None else params}
    scenarios: dict[str, str | Scenario] = {"paper_cycle": "paper_cycle",
                                            "paper_braking": paper_braking(cruise)}
    return {(pol, sc): evaluate(pol, scenarios[sc], seeds=seeds, env_kwargs=env_kwargs,
                                progress=progress, tables=tables)
            for sc in SCENARIOS for pol in POLICIES}


def _at(record: dict, t: float) -> int:
    """Index of the first step that ends at or after ``t`` (s)."""
    return int(np.searchsorted(record["time"], t - 1e-9))


def time_to(record: dict, start: float, cond) -> float:
    """Seconds from ``start`` until ``cond(v)`` first holds (``inf`` if never)."""
    k = _at(record, start)
    hit = np.nonzero(cond(record["v"][k:]))[0]
    return float(record["time"][k + hit[0]] - start) if hit.size else math.inf


ENVELOPE_RPM = tuple(float(s) for s in range(50, 2001, 50))
"""Speeds (rpm) of the envelopes claim 5 measures: to 2000 rpm, 3.3 × eq 8's 600 rpm, so that
the end of the sweep does not cut a constant-power range short (the control tables stop at
850 rpm, enough for control, not for the range of a slow machine)."""


@functools.lru_cache(maxsize=16)
def power_envelopes(params: PlantParams) -> tuple[SweepResult, SweepResult]:
    """Steady-state sweeps at the current limit over :data:`ENVELOPE_RPM` for the torque and
    power envelopes of claim 5: the proposed controller's θ_on range at θ_off = 25°, and the
    fixed angles 1°/16°."""
    from ev_srm_env.plant import Plant

    plant = Plant(params)
    i_max = [params.converter.i_max]
    return (sweep(plant, ENVELOPE_RPM, DEFAULT_THETA_ON_DEG, i_max, PROPOSED_THETA_OFF_DEG),
            sweep(plant, ENVELOPE_RPM, FIXED_ANGLES_DEG[:1], i_max, FIXED_ANGLES_DEG[1]))


def constant_power_ratio(res, fraction: float = 0.8, interpolate: bool = False) -> float:
    """The constant-power speed ratio of an envelope: the highest over the lowest speed at which
    the power is at least ``fraction`` of its peak, over the sweep's speeds (claim 5's measure).
    With ``interpolate`` the two speeds are instead where the power crosses that level, linear
    between the sweep's speeds: the last rise through it before the peak and the first fall
    through it after (the sweep's ends where it does not cross), so that the ratio does not jump
    with the grid."""
    _, power = envelope(res)
    level = fraction * power.max()
    if not interpolate:
        speeds = res.speed_rpm[power >= level]
        return float(speeds.max() / speeds.min())
    s, peak = res.speed_rpm, int(np.argmax(power))
    below = np.nonzero(power[:peak] < level)[0]
    low = s[0]
    if below.size:
        j = below[-1]
        low = s[j] + (level - power[j]) / (power[j + 1] - power[j]) * (s[j + 1] - s[j])
    after = np.nonzero(power[peak:] < level)[0]
    high = s[-1]
    if after.size:
        j = peak + after[0]
        high = s[j - 1] + (power[j - 1] - level) / (power[j - 1] - power[j]) * (s[j] - s[j - 1])
    return float(high / low)


def check_claims(runs: dict, tables: ControlTables, seed_index: int = 0,
                 cruise: float = CRUISE, params: PlantParams | None = None) -> list[Claim]:
    """The paper's seven claims (sections 3.1 and 3.2) on the records of
    :func:`run_experiments` (those of its ``seed_index``-th seed, ``paper_braking`` at its
    ``cruise`` speed, m/s), on the steady-state ``tables`` and on the power envelopes of the
    plant of ``params`` (default: the default preset; :func:`power_envelopes`), each with its
    margin."""
    rec = {key: recs[seed_index] for key, (_, recs) in runs.items()}
    met = {key: episode_metrics(r) for key, r in rec.items()}
    fc, lc = rec["fixed", "paper_cycle"], rec["lut", "paper_cycle"]
    fb, lb = rec["fixed", "paper_braking"], rec["lut", "paper_braking"]
    claims = []

    t98_f = dict(met["fixed", "paper_cycle"]["t98"])
    t98_l = dict(met["lut", "paper_cycle"]["t98"])
    claims.append(_claim(1, "the proposed controller accelerates faster (98 % of each step)",
                         [_under(t98_l[lv], t98_f[lv]) for lv in (0.3, 0.6)],
                        "; ".join(f"{lv} m/s in {_secs(t98_l[lv])} vs {_secs(t98_f[lv])}"
                                  for lv in (0.3, 0.6))))

    top = {name: float(r["v"][_at(r, 3.5):_at(r, 7.0)].max()) for name, r in (("f", fc),
                                                                              ("l", lc))}
    claims.append(_claim(2, "it reaches a higher vehicle velocity; the normal one cannot reach "
                            "0.6 m/s", [min((top["l"] - 0.98 * 0.6) / (0.02 * 0.6), 1.0),
                                        _under(top["f"], 0.98 * 0.6)],
                        f"top speed over 3.5–7 s {top['l']:.3f} vs {top['f']:.3f} m/s"))

    # the first acceleration: both at the current limit from rest
    k0, k1 = _at(fc, 1.0), _at(fc, 1.0 + min(t98_f[0.3], t98_l[0.3]))
    torque = {name: float(np.mean(r["t_e_mean"][k0:k1])) for name, r in (("f", fc), ("l", lc))}
    peak = {name: float(np.mean(r["i_ref"][k0:k1])) for name, r in (("f", fc), ("l", lc))}
    six = [int(np.argmin(np.abs(tables.fixed.speed_rpm - s))) for s in (300.0, 600.0)]
    sweep_ratio = [float(tables.proposed.torque[s, :, -1].max() / tables.fixed.torque[s, 0, -1])
                   for s in six]
    claims.append(_claim(3, "more motor torque with the same phase current (steady state at the "
                            "same i_ref; in the cycle's first acceleration, with less)",
                         [_over(torque["l"], 1.1 * torque["f"]),
                          1e-9 + _under(peak["l"], peak["f"]), min(sweep_ratio) / 2.0 - 1.0],
                        f"first acceleration at i_ref {peak['l']:.2f} vs {peak['f']:.2f} A: mean "
                        f"torque {torque['l']:.3f} vs {torque['f']:.3f} N·m; steady state at "
                        f"{tables.fixed.i_ref[-1]:g} A:"
                        f" ×{sweep_ratio[0]:.1f} at 300 rpm, ×{sweep_ratio[1]:.1f} at 600 rpm"))

    dist = (met["lut", "paper_cycle"]["distance"], met["fixed", "paper_cycle"]["distance"])
    claims.append(_claim(4, "greater distance over the cycle", [_over(dist[0], dist[1])],
                        f"{dist[0]:.3f} vs {dist[1]:.3f} m"))

    proposed, fixed = power_envelopes(get_preset() if params is None else params)
    cpsr = (constant_power_ratio(proposed), constant_power_ratio(fixed))
    peak_p = (envelope(proposed)[1].max(), envelope(fixed)[1].max())
    claims.append(_claim(5, "an extended constant-power region on the torque/power–speed envelope",
                         [_over(cpsr[0], 2 * cpsr[1])],
                        f"speed range at ≥ 80 % of peak power ×{cpsr[0]:.2f} vs ×{cpsr[1]:.2f} "
                        f"(peak power {peak_p[0]:.0f} vs {peak_p[1]:.0f} W)"))

    sag = {name: float(np.mean(r["v"][_at(r, 6.0):_at(r, 10.0)])) for name, r in (("f", fb),
                                                                                 ("l", lb))}
    claims.append(_claim(6, "it holds the cruise speed under the extra 60 N load; the normal one "
                            "sags", [1.0 - abs(sag["l"] - cruise) / 0.01,
                                     (cruise - 0.03 - sag["f"]) / 0.03],
                         f"mean speed over 6–10 s {sag['l']:.3f} vs {sag['f']:.3f} m/s "
                         f"(reference {cruise:g})"))

    v10 = {name: float(r["v"][_at(r, 10.0) - 1]) for name, r in (("f", fb), ("l", lb))}
    brake = {name: time_to(r, 10.0, lambda v, n=name: v < 0.5 * v10[n])
             for name, r in (("f", fb), ("l", lb))}
    back = {name: time_to(r, 14.0, lambda v: v >= 0.98 * cruise) for name, r in (("f", fb),
                                                                                 ("l", lb))}
    claims.append(_claim(7, "it responds faster to the shifted angle and re-accelerates faster "
                            "when it ends", [_under(brake["l"], brake["f"]),
                                             _under(back["l"], back["f"])],
                         f"speed halved {_secs(brake['l'])} vs {_secs(brake['f'])} after the "
                         f"shift; 98 % of {cruise:g} m/s {_secs(back['l'])} vs "
                         f"{_secs(back['f'])} after it ends"))
    return claims


def waveform(record: dict, t: float, plant=None) -> np.ndarray:
    """Phase currents and voltages at the operating point of ``record`` at time ``t`` (s): its
    θ_on, θ_off, i_ref and motor speed, held in a dynamometer run (``plant``, default preset)
    for one settling and one traced electrical period. Returns the trace (layout ``TR_*``:
    time, θ, ω_m, V, T_e, then each phase's current (A) and voltage (V)), time from 0."""
    from ev_srm_env import Plant

    plant = Plant() if plant is None else plant
    k = _at(record, t)
    omega = float(record["omega_m"][k])
    if omega <= 0:
        raise ValueError(f"the motor is not turning at t = {t} s")
    on, off, i_ref = (float(record[f][k]) for f in ("theta_on_deg", "theta_off_deg", "i_ref"))
    if i_ref < 0:  # braking: the env's mirrored window
        period = math.degrees(plant.params.motor.period)
        on, off = period - off, period - on
    p = plant.params
    plant.reset(v=omega * p.vehicle.r_wheel / p.drivetrain.gear_ratio)
    n = int(math.ceil(p.motor.period / (omega * plant.dt)))
    plant.step(math.radians(on), math.radians(off), abs(i_ref), n, hold_speed=True)
    _, trace = plant.step(math.radians(on), math.radians(off), abs(i_ref), n, hold_speed=True,
                          trace_every=5)
    trace[:, 0] -= trace[0, 0]
    return trace
