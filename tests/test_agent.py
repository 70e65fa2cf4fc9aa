"""The shipped trained agent: complete, runnable under plain SB3 as the README shows, and what
the README's benchmark says it is on the test split."""

import json

import gymnasium as gym
import numpy as np
import pytest

import ev_srm_env  # noqa: F401
from agents.evaluate import SHIPPED_AGENT, SB3Policy, evaluate

pytestmark = pytest.mark.slow
FOLDER = SHIPPED_AGENT.parent


def test_the_shipped_agent_is_complete_and_says_how_it_was_trained():
    for name in ("model.zip", "vecnormalize.pkl", "env_kwargs.json", "training.json"):
        assert (FOLDER / name).is_file(), name
    assert not (FOLDER / "residual.json").exists()  # a plain agent: the env serves its torque
    training = json.loads((FOLDER / "training.json").read_text())
    assert {"algo", "timesteps", "minutes", "command", "randomize", "env_id"} <= set(training)
    assert training["minutes"] <= 60 and training["env_id"] == "EVSRM-v1"
    policy = SB3Policy(SHIPPED_AGENT)
    assert type(policy.model).__name__ == training["algo"].upper()
    assert policy.env_kwargs["action_mode"] == "torque" and policy.env_kwargs["braking"] is True


def test_the_shipped_agents_base_is_the_tuned_lut_2dof_sa():
    """Its env's base: ``lut_2dof_sa``'s tuned PI in the env's units, its shift detection and
    its ripple compensation, and no correction at standstill (the docs' description of the
    agent)."""
    from agents.baselines import TUNED, ffp_gain, ffpi_gain

    kw = json.loads((FOLDER / "env_kwargs.json").read_text())
    tuned = TUNED["lut_2dof_sa"]
    assert kw["torque_kp"] == ffp_gain(tuned["omega_n"], zeta=tuned["zeta"]) == 169.9
    assert kw["torque_ki"] == ffpi_gain(tuned["omega_n"]) == 212.4
    assert kw["torque_feedforward"] and kw["torque_shift_adaptive"] and kw["torque_ripple"]
    assert kw["preview_s"][0] == TUNED["lut_2dof"]["horizon"]
    assert kw["torque_correction"] == 0.5 and kw["torque_correction_standstill"] is False


def test_plain_sb3_runs_the_shipped_agent_as_the_harness_does():
    """The README's snippet: PPO.load, gym.make and VecNormalize.load on the shipped files
    drive the same episode as the harness (same seed: the same speeds, to the bit)."""
    from stable_baselines3 import PPO
    from stable_baselines3.common.vec_env import DummyVecEnv, VecNormalize

    kwargs = json.loads((FOLDER / "env_kwargs.json").read_text())
    venv = VecNormalize.load(str(FOLDER / "vecnormalize.pkl"), DummyVecEnv(
        [lambda: gym.make("EVSRM-v1", scenario="us06", **kwargs)]))
    venv.training, venv.norm_reward = False, False
    model = PPO.load(FOLDER / "model.zip", device="cpu")
    venv.seed(0)
    obs, done, speeds = venv.reset(), False, []
    while not done:
        action, _ = model.predict(obs, deterministic=True)
        obs, _, dones, infos = venv.step(action)
        done = bool(dones[0])
        speeds.append(infos[0]["v"])
    _, records = evaluate("agent", "us06", seeds=(0,))
    np.testing.assert_array_equal(np.array(speeds), records[0]["v"])


def test_the_shipped_agent_cuts_its_bases_error_on_a_validation_cycle():
    """The distilled correction (docs/benchmark.md): on ECE-15 (validation, seed 0) the agent
    tracks at most 0.6 × its base alone (the same env with a zero correction, lut_2dof_sa in
    the env), at no more than 2 % more copper and with no fault."""
    kwargs = json.loads((FOLDER / "env_kwargs.json").read_text())
    agent, _ = evaluate("agent", "ece15", seeds=(0,))
    base, _ = evaluate(lambda obs: np.zeros(1, dtype=np.float32), "ece15", seeds=(0,),
                       env_kwargs=kwargs)
    assert agent["faults"] == base["faults"] == 0
    assert agent["rmse"] < 0.6 * base["rmse"]
    assert agent["e_cu"] < 1.02 * base["e_cu"]
