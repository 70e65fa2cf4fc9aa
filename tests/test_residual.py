"""Residual agents (agents/residual.py): the composed action, the training wrapper and the
saved policy follow one rule, and a zero correction drives exactly as the base controller."""

import json

import gymnasium as gym
import numpy as np
import pytest
from stable_baselines3.common.vec_env import DummyVecEnv

import ev_srm_env  # noqa: F401
from agents.baselines import LookupTablePolicy
from agents.evaluate import SB3Policy, evaluate
from agents.residual import FILE_NAME, Residual, ResidualVecEnv, augment, compose

KWARGS = {"braking": True, "episode_s": 1.0, "randomize": ("grade", "load", "shift")}


def test_the_composed_action_is_the_clipped_sum():
    base = np.array([[0.8, -0.5], [-1.0, 0.0]])
    got = compose(base, np.array([[0.5, 2.0], [-0.3, -0.25]]), 0.5)
    # the correction is clipped to [-1, 1] first, the sum to the action space
    assert got.dtype == np.float32
    np.testing.assert_allclose(got, [[1.0, 0.0], [-1.0, -0.125]])
    assert augment(np.zeros(13), np.array([0.25, -1.0])).tolist() == [0.0] * 13 + [0.25, -1.0]


@pytest.mark.parametrize("kwargs, match", [
    (dict(base="pid"), "base"), (dict(scale=0.0), "scale"), (dict(scale=float("nan")), "scale"),
    (dict(space="angles"), "space")])
def test_bad_specs_are_refused(kwargs, match):
    with pytest.raises(ValueError, match=match):
        Residual(**kwargs)


def test_a_saved_spec_round_trips_and_unknown_keys_are_refused(tmp_path):
    assert Residual.load(tmp_path) is None
    Residual("lut", 0.5, "torque").save(tmp_path)
    assert Residual.load(tmp_path) == Residual("lut", 0.5, "torque")
    (tmp_path / FILE_NAME).write_text(json.dumps({"base": "lut", "gain": 2}))
    with pytest.raises(ValueError, match="gain"):
        Residual.load(tmp_path)


def _by_hand(base, space, obs, state, scale):
    """The residual rule written out for one env: (agent observation, action of a correction)."""
    if space == "action":
        action, state = base.predict(obs, state)
        return augment(obs, action), (lambda d: compose(action, d, scale)), state
    torque, omega, state = base.speed_loop(obs, state)
    t_max = np.max(base.motoring.torque)
    return (augment(obs, torque / t_max),
            lambda d: base.torque_action(torque + scale * t_max * np.clip(d[:1], -1, 1),
                                         omega)[0], state)


@pytest.mark.slow
@pytest.mark.parametrize("space", ["action", "torque"])
def test_the_training_wrapper_drives_its_envs_as_base_plus_correction(space):
    """The wrapper against a hand-written loop over a single env with the same seed: the
    observations, rewards, episode end and terminal observation agree to the bit."""
    venv = DummyVecEnv([lambda: gym.make("EVSRM-v0", **KWARGS)])
    venv.seed(5)
    spec = Residual("lut", 0.7, space)
    wrapped = ResidualVecEnv(venv, spec, gym.make("EVSRM-v0", **KWARGS))
    n_act = 2 if space == "action" else 1
    assert wrapped.observation_space.shape == (13 + n_act,)
    assert wrapped.action_space.shape == (n_act,)
    env = gym.make("EVSRM-v0", **KWARGS)
    base = LookupTablePolicy(env)
    obs, _ = env.reset(seed=5)
    got = wrapped.reset()
    corrections = np.random.default_rng(0).uniform(-1.2, 1.2, (260, 1, n_act))
    state, ends = None, 0
    for delta in corrections.astype(np.float32):
        agent_obs, action_of, state = _by_hand(base, space, obs, state, 0.7)
        np.testing.assert_array_equal(got[0], agent_obs)
        got, reward, done, infos = wrapped.step(delta)
        obs, r, terminated, truncated, _ = env.step(action_of(delta[0]))
        assert reward[0] == np.float32(r) and done[0] == (terminated or truncated)
        if done[0]:  # the episode's last observation, augmented with the base's next proposal
            ends += 1
            last = _by_hand(base, space, obs, state, 0.7)[0]
            np.testing.assert_array_equal(infos[0]["terminal_observation"], last)
            obs, _ = env.reset()
            state = None
            base.reset()
    assert ends == 1  # 200 steps per episode


@pytest.mark.slow
@pytest.mark.parametrize("space", ["action", "torque"])
def test_a_residual_agent_with_zero_correction_drives_as_its_base(tmp_path, space):
    import stable_baselines3 as sb3
    import torch

    kwargs = {"braking": True}
    env = gym.make("EVSRM-v0", **kwargs)
    spec = Residual(space=space)
    venv = ResidualVecEnv(DummyVecEnv([lambda: gym.make("EVSRM-v0", **kwargs)]), spec, env)
    model = sb3.PPO("MlpPolicy", venv, n_steps=64, batch_size=64, device="cpu", seed=0)
    with torch.no_grad():  # the mean action is 0 everywhere
        model.policy.action_net.weight.zero_()
        model.policy.action_net.bias.zero_()
    model.save(tmp_path / "model.zip")
    (tmp_path / "env_kwargs.json").write_text(json.dumps(kwargs))
    spec.save(tmp_path)
    policy = SB3Policy(tmp_path / "model.zip")
    assert policy.residual == spec and policy.normalizer is None
    agent, records = evaluate(policy, "paper_cycle", seeds=(1,))
    lut, lut_records = evaluate("lut", "paper_cycle", seeds=(1,))
    for key in ("v", "i_ref", "theta_on_deg", "e_cu"):
        np.testing.assert_array_equal(records[0][key], lut_records[0][key])
    assert agent["rmse"] == lut["rmse"]
