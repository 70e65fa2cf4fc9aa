"""The shipped trained agent: it loads, completes the paper's cycle, and does what the README
says it does there."""

import json

import pytest

from agents.evaluate import SHIPPED_AGENT, SB3Policy, evaluate
from agents.residual import Residual

pytestmark = pytest.mark.slow


def test_the_shipped_agent_is_complete_and_says_how_it_was_trained():
    folder = SHIPPED_AGENT.parent
    for name in ("model.zip", "vecnormalize.pkl", "env_kwargs.json", "residual.json",
                 "training.json"):
        assert (folder / name).is_file(), name
    training = json.loads((folder / "training.json").read_text())
    assert {"algo", "timesteps", "minutes", "command", "randomize"} <= set(training)
    policy = SB3Policy(SHIPPED_AGENT)
    assert type(policy.model).__name__ == training["algo"].upper()
    assert policy.normalizer is not None and policy.env_kwargs["braking"] is True
    # it commands the torque itself, served by the look-up table
    assert policy.residual == Residual("lut", 1.0, "torque", add_proposal=False)
    assert "--residual-alone" in training["command"]


@pytest.mark.parametrize("scenario, rmse, copper", [
    ("paper_cycle", 0.77, 1.2),    # README: 28 % lower RMSE, 16 % more copper loss
    ("paper_braking", 0.25, 0.4),  # README: 81 % lower RMSE, 66 % less copper loss
])
def test_the_shipped_agent_tracks_better_than_the_lookup_table(scenario, rmse, copper):
    """The README's figures (seeds 0–2 there; seed 0 here: 26 % and 81 % lower RMSE, 17 % more
    and 66 % less copper loss): better tracking on both of the paper's scenarios, more copper
    loss on the cycle (the goal is missed there) and a third of the look-up table's on the
    braking experiment, where the agent drives through the shifted angle."""
    agent, records = evaluate("agent", scenario, seeds=(0,))
    lut, _ = evaluate("lut", scenario, seeds=(0,))
    assert agent["faults"] == 0 and records[0]["time"][-1] == pytest.approx(
        {"paper_cycle": 12.0, "paper_braking": 15.0}[scenario])
    assert agent["rmse"] < rmse * lut["rmse"] and agent["e_cu"] < copper * lut["e_cu"]
