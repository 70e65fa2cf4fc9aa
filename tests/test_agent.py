"""The shipped trained agent: it loads, completes the paper's cycle, and does what the README
says it does there."""

import json

import pytest

from agents.evaluate import SHIPPED_AGENT, SB3Policy, evaluate

pytestmark = pytest.mark.slow


def test_the_shipped_agent_is_complete_and_says_how_it_was_trained():
    folder = SHIPPED_AGENT.parent
    for name in ("model.zip", "vecnormalize.pkl", "env_kwargs.json", "training.json"):
        assert (folder / name).is_file(), name
    training = json.loads((folder / "training.json").read_text())
    assert {"algo", "timesteps", "minutes", "command", "randomize"} <= set(training)
    policy = SB3Policy(SHIPPED_AGENT)
    assert type(policy.model).__name__ == training["algo"].upper()
    assert policy.normalizer is not None and policy.env_kwargs["braking"] is True


def test_the_shipped_agent_tracks_the_paper_cycle_better_than_the_lookup_table():
    """The README's figures: about 25 % lower speed RMSE than the look-up-table controller,
    with about 10 % more copper loss (the goal of no more copper loss is missed)."""
    agent, records = evaluate("agent", "paper_cycle", seeds=(0,))
    lut, _ = evaluate("lut", "paper_cycle", seeds=(0,))
    assert records[0]["time"][-1] == pytest.approx(12.0) and agent["faults"] == 0
    assert agent["rmse"] < 0.8 * lut["rmse"] and agent["e_cu"] < 1.15 * lut["e_cu"]
