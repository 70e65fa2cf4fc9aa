"""The paper's seven claims (sections 3.1, 3.2) hold with the default preset (``paper_8_6_arcs``)
from 0.9 to 1.1 × its bus voltage, for other seeds and cruise speeds, and with the first
calibration ``paper_1hp_8_6`` (``EVSRM-v0``/``v1``'s plant) at its own 24 V.

Each test fails if the model stops reproducing its claim; ``Claim.evidence`` says by how much.
"""

import pytest

from agents.paper import check_claims, run_experiments
from ev_srm_env.params import DEFAULT_PRESET, get_preset, paper_1hp_8_6
from ev_srm_env.plant import Plant
from ev_srm_env.steady_state import load_control_tables

pytestmark = pytest.mark.slow


@pytest.fixture(scope="module")
def runs():
    return run_experiments(seeds=(0,))  # the default preset's plant and shipped tables


@pytest.fixture(scope="module")
def claims(runs):
    return {c.number: c for c in check_claims(runs, load_control_tables())}


@pytest.mark.parametrize("number", range(1, 8))
def test_claim_holds(claims, number):
    claim = claims[number]
    assert claim.holds, f"claim {number} ({claim.text}) does not hold: {claim.evidence}"


def test_the_defaults_are_the_pole_arc_preset(runs):
    """``Plant()`` and the shipped default tables are the preset ``paper_8_6_arcs`` (15.5 V,
    8 A, arcs 21°/23°), the plant ``run_experiments`` takes when given none."""
    default = get_preset(DEFAULT_PRESET)
    assert Plant().params == default == get_preset("paper_8_6_arcs")
    assert (default.converter.u_dc, default.converter.i_max) == (15.5, 8.0)
    assert load_control_tables().fixed.i_ref[-1] == pytest.approx(default.converter.i_max)
    # the experiments ran on it: the proposed controller asks for more than paper_1hp_8_6's 6 A
    assert runs["lut", "paper_cycle"][1][0]["i_ref"].max() > 6.5


@pytest.mark.parametrize(("top", "holds"), [(0.595, False), (0.585, True)])
def test_claim_2s_margin_changes_sign_at_its_threshold(runs, top, holds):
    """The normal controller's top speed over 3.5–7 s scaled to ``top``: the claim allows it
    below 98 % of 0.6 m/s (0.588) only, so 0.595 fails and 0.585 holds."""
    key = ("fixed", "paper_cycle")
    metrics, records = runs[key]
    rec = dict(records[0])
    span = (rec["time"] > 3.5 - 1e-9) & (rec["time"] <= 7.0 + 1e-9)
    rec["v"] = rec["v"] * top / rec["v"][span].max()
    claim = check_claims({**runs, key: (metrics, [rec])}, load_control_tables())[1]
    assert claim.holds is holds and (claim.margin > 0) is holds


def test_no_episode_faults_and_the_vehicle_never_runs_away_backwards(runs):
    for (policy, scenario), (metrics, records) in runs.items():
        assert metrics["faults"] == 0, (policy, scenario)
        assert records[0]["v"].min() > -0.05, (policy, scenario)


def test_the_first_calibration_holds_every_claim_at_its_own_bus_voltage():
    """``paper_1hp_8_6`` (24 V, 6 A, half-pitch arcs; the benchmark's plant) with its shipped
    tables, seed 0: all seven hold, if narrowly (the sensitivity study's window)."""
    params = paper_1hp_8_6()
    tables = load_control_tables(plant=Plant(params))
    runs = run_experiments(seeds=(0,), params=params, tables=tables)
    failed = [(c.number, c.evidence) for c in check_claims(runs, tables, params=params)
              if not c.holds]
    assert not failed


def test_claim_5s_margin_is_the_sweep_grids_on_the_first_calibration():
    """On ``paper_1hp_8_6``, claim 5 compares constant-power ranges read off sweep speeds 50 rpm
    apart (×3.50 against ×1.67, ×2.10 of twice). Interpolating the 80 %-of-peak crossings on the
    same sweeps gives ×3.97 against ×2.13: 1.86, short of the claim's twice (docs/paper.md says
    so); the default preset's holds on both (below)."""
    from agents.paper import constant_power_ratio, power_envelopes

    proposed, fixed = power_envelopes(paper_1hp_8_6())
    grid = constant_power_ratio(proposed) / constant_power_ratio(fixed)
    exact = (constant_power_ratio(proposed, interpolate=True)
             / constant_power_ratio(fixed, interpolate=True))
    assert constant_power_ratio(proposed, interpolate=True) == pytest.approx(3.97, abs=0.01)
    assert constant_power_ratio(fixed, interpolate=True) == pytest.approx(2.13, abs=0.01)
    assert grid >= 2.0 > exact > 1.8


# The default, recalibrated on pole arcs (issue 15): the claims hold with margin, not at an edge.
ARCS = DEFAULT_PRESET
MARGIN = 0.05  # the least margin asserted; measured: 9 % (claim 2 at 1.1 × the bus voltage)


def _weak(claims):
    return [(c.number, round(c.margin, 3), c.evidence) for c in claims if c.margin < MARGIN]


@pytest.mark.parametrize("factor", [0.9, 1.0, 1.1])
def test_the_default_holds_every_claim_with_margin_at_10_percent_bus_voltage(factor):
    """The default ``paper_8_6_arcs`` (arcs 21°/23°, 15.5 V, 8 A) with its bus at 0.9, 1 and
    1.1 × 15.5 V, the control tables rebuilt at 0.9 and 1.1 ×: every claim by at least 5 %, and
    claim 5 on the interpolated crossings too (where ``paper_1hp_8_6`` misses by 7 %)."""
    from agents.paper import constant_power_ratio, power_envelopes
    from agents.sensitivity import CALIBRATIONS, params_for, run_variant

    around = dict(CALIBRATIONS[ARCS])
    around["u_dc"] = round(around["u_dc"] * factor, 6)
    claims = run_variant("u_dc", around["u_dc"], around=around)
    assert not _weak(claims)
    proposed, fixed = power_envelopes(params_for(around))
    exact = (constant_power_ratio(proposed, interpolate=True)
             / constant_power_ratio(fixed, interpolate=True))
    assert exact > 2.0 * (1 + MARGIN)


def test_the_default_holds_every_claim_for_every_seed_and_cruise_speeds_around():
    """At its own bus voltage, with its shipped tables: seeds 1 and 2 (other initial rotor
    angles), and ``paper_braking`` cruising at 0.30 and 0.46 m/s instead of Table 2's 0.38."""
    params = get_preset(ARCS)
    tables = load_control_tables(plant=Plant(params))
    runs = run_experiments(seeds=(1, 2), params=params, tables=tables)
    for n in range(2):
        assert not _weak(check_claims(runs, tables, n, params=params)), n
    for cruise in (0.30, 0.46):
        runs = run_experiments(seeds=(0,), params=params, tables=tables, cruise=cruise)
        assert not _weak(check_claims(runs, tables, cruise=cruise, params=params)), cruise
