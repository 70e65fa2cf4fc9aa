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
from agents.residual import FILE_NAME, Residual, ResidualController, augment, compose
from agents.vec_env import ResidualVecEnv

KWARGS = {"braking": True, "randomize": ("grade", "load", "shift")}


def test_the_composed_action_is_the_clipped_sum():
    base = np.array([[0.8, -0.5], [-1.0, 0.0]])
    got = compose(base, np.array([[0.5, 2.0], [-0.3, -0.25]]), 0.5)
    # the correction is clipped to [-1, 1] first, the sum to the action space
    assert got.dtype == np.float32
    np.testing.assert_allclose(got, [[1.0, 0.0], [-1.0, -0.125]])
    assert augment(np.zeros(13), np.array([0.25, -1.0])).tolist() == [0.0] * 13 + [0.25, -1.0]


@pytest.mark.parametrize("kwargs, match", [
    (dict(base="pid"), "base"), (dict(scale=0.0), "scale"), (dict(scale=float("nan")), "scale"),
    (dict(scale=True), "scale"), (dict(space="angles"), "space")])
def test_bad_specs_are_refused(kwargs, match):
    with pytest.raises(ValueError, match=match):
        Residual(**kwargs)


def test_a_saved_spec_round_trips_and_bad_files_are_named(tmp_path):
    assert Residual.load(tmp_path) is None
    Residual("lut", 0.5, "torque").save(tmp_path)
    assert Residual.load(tmp_path) == Residual("lut", 0.5, "torque")
    for text, match in [('{"base": "lut", "scale": 1, "gain": 2}', "unknown keys"),
                        ('{"space": "torque"}', "missing keys"), ('["lut"]', "JSON object"),
                        ('{"base": "lut", "scale": -1}', "scale"), ("{", "Expecting")]:
        (tmp_path / FILE_NAME).write_text(text)
        with pytest.raises(ValueError, match=match) as err:
            Residual.load(tmp_path)
        assert FILE_NAME in str(err.value)


@pytest.mark.parametrize("space", ["action", "torque"])
def test_corrections_of_the_wrong_shape_or_not_finite_are_refused(space):
    env = gym.make("EVSRM-v0", braking=True)
    controller = ResidualController(Residual(space=space), env)
    obs, _ = env.reset(seed=0)
    n = controller.n_actions
    _, one, _ = controller.observe(obs)
    _, many, _ = controller.observe(np.stack([obs, obs, obs]))
    assert controller.act(one, np.zeros(n)).shape == (2,)
    assert controller.act(many, np.zeros((3, n))).shape == (3, 2)
    for context, bad in [(one, np.zeros(n + 1)), (many, np.zeros(n)), (many, np.zeros((3, 5)))]:
        with pytest.raises(ValueError, match="shape"):
            controller.act(context, bad)
    with pytest.raises(ValueError, match="finite"):
        controller.act(one, np.full(n, np.nan))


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
    """The wrapper over two envs whose episodes end at different steps, against hand-written
    loops over single envs with the same seeds: the observations, rewards, episode ends and
    terminal observations agree to the bit."""
    lengths = (1.0, 1.5)  # 200 and 300 steps
    venv = DummyVecEnv([lambda s=s: gym.make("EVSRM-v0", episode_s=s, **KWARGS)
                        for s in lengths])
    venv.seed(5)
    spec = Residual("lut", 0.7, space)
    wrapped = ResidualVecEnv(venv, spec, gym.make("EVSRM-v0", **KWARGS))
    n_act = 2 if space == "action" else 1
    assert wrapped.observation_space.shape == (13 + n_act,)
    assert wrapped.action_space.shape == (n_act,)
    envs = [gym.make("EVSRM-v0", episode_s=s, **KWARGS) for s in lengths]
    bases = [LookupTablePolicy(e) for e in envs]
    obs = [e.reset(seed=5 + k)[0] for k, e in enumerate(envs)]
    got = wrapped.reset()
    corrections = np.random.default_rng(0).uniform(-1.2, 1.2, (330, 2, n_act))
    states, ends = [None, None], [0, 0]
    for delta in corrections.astype(np.float32):
        actions = []
        for k in range(2):
            agent_obs, action_of, states[k] = _by_hand(bases[k], space, obs[k], states[k], 0.7)
            np.testing.assert_array_equal(got[k], agent_obs)
            actions.append(action_of(delta[k]))
        got, reward, done, infos = wrapped.step(delta)
        for k in range(2):
            obs[k], r, terminated, truncated, _ = envs[k].step(actions[k])
            assert reward[k] == np.float32(r) and done[k] == (terminated or truncated)
            if done[k]:  # the last observation, augmented with the base's next proposal
                ends[k] += 1
                last = _by_hand(bases[k], space, obs[k], states[k], 0.7)[0]
                np.testing.assert_array_equal(infos[k]["terminal_observation"], last)
                obs[k], _ = envs[k].reset()
                states[k] = None
                bases[k].reset()
    assert ends == [1, 1]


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
    # an evaluation may not change what the base was built on
    with pytest.raises(ValueError, match="braking"):
        evaluate(policy, "paper_cycle", env_kwargs={"braking": False})
    # a residual.json that does not fit the model is named
    Residual(space="torque" if space == "action" else "action").save(tmp_path)
    with pytest.raises(ValueError, match="residual.json"):
        SB3Policy(tmp_path / "model.zip")
    (tmp_path / FILE_NAME).unlink()
    with pytest.raises(ValueError, match="plain agent"):
        SB3Policy(tmp_path / "model.zip")


def test_without_the_proposal_the_action_is_the_whole_command():
    env = gym.make("EVSRM-v0", braking=True)
    obs, _ = env.reset(seed=0)
    obs = obs.copy()
    obs[env.unwrapped.obs_fields.index("v_ref")] = 0.3  # an error: the PI proposes a torque
    alone = ResidualController(Residual(space="torque", add_proposal=False), env)
    added = ResidualController(Residual(space="torque"), env)
    agent_obs, context, _ = alone.observe(obs)
    assert context[0] > 0.5 and agent_obs[-1] == np.float32(context[0] / alone.torque_max)
    # δ·T_max alone, served by the tables; with the proposal added, the PI's torque on top
    half = alone.base.torque_action(np.array([0.5 * alone.torque_max]), np.array([context[1]]))
    np.testing.assert_array_equal(alone.act(context, np.array([0.5])), half[0])
    assert not np.array_equal(added.act(context, np.array([0.5])), half[0])
    plain = ResidualController(Residual(space="action", scale=0.5, add_proposal=False), env)
    _, context, _ = plain.observe(obs)
    np.testing.assert_array_equal(plain.act(context, np.array([1.0, -0.5])), [0.5, -0.25])
    with pytest.raises(ValueError, match="add_proposal"):
        Residual(add_proposal="no")
