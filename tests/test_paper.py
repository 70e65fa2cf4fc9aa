"""The paper's seven claims (sections 3.1, 3.2) hold with the default preset.

Each test fails if the model stops reproducing its claim; ``Claim.evidence`` says by how much.
"""

import pytest

from agents.paper import check_claims, run_experiments
from ev_srm_env.steady_state import load_control_tables

pytestmark = pytest.mark.slow


@pytest.fixture(scope="module")
def runs():
    return run_experiments(seeds=(0,))


@pytest.fixture(scope="module")
def claims(runs):
    return {c.number: c for c in check_claims(runs, load_control_tables())}


@pytest.mark.parametrize("number", range(1, 8))
def test_claim_holds(claims, number):
    claim = claims[number]
    assert claim.holds, f"claim {number} ({claim.text}) does not hold: {claim.evidence}"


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
