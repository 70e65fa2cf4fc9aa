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
    assert claim.margin > 0.0  # the margin's sign is the verdict


def test_no_episode_faults_and_the_vehicle_never_runs_away_backwards(runs):
    for (policy, scenario), (metrics, records) in runs.items():
        assert metrics["faults"] == 0, (policy, scenario)
        assert records[0]["v"].min() > -0.05, (policy, scenario)
