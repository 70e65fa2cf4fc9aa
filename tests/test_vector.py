"""The batched env: the same trajectories as N single envs, to the bit."""

import gymnasium as gym
import numpy as np
import pytest

import ev_srm_env  # noqa: F401
from agents.vec_env import EVSRMVecEnv
from ev_srm_env.params import DEFAULT_PRESET, PlantParams, SimParams
from ev_srm_env.reference import from_arrays
from ev_srm_env.vector import EVSRMBatch, EVSRMVectorEnv

KWARGS = dict(episode_s=1.0, randomize=("grade", "load", "mass", "wind"))
STEPS = 420  # two autoresets at 200 steps each
REST = from_arrays(np.array([0.0, 0.5, 1.0]), np.array([0.0, 0.0, 0.3]), name="rest_then_ramp")
"""1 s that starts at rest: its first 41 steps are at standstill (the 0.3 s preview)."""


def _actions(n, steps, n_act=2):
    """Random actions, some beyond the bounds (clipped), with a full-braking stretch."""
    a = np.random.default_rng(3).uniform(-1.3, 1.3, (steps, n, n_act)).astype(np.float32)
    a[50:80, :, -1] = -1.0
    return a


@pytest.mark.slow
@pytest.mark.parametrize("kwargs", [KWARGS, dict(KWARGS, braking=True,
                                                 action_mode="on_off_current"),
                                    dict(KWARGS, braking=True, action_mode="torque",
                                         obs_version=1),
                                    dict(KWARGS, braking=True, action_mode="torque",
                                         obs_version=2, reward_weights={"error_log": 0.1}),
                                    dict(KWARGS, braking=True, action_mode="torque",
                                         torque_kp=113.3, torque_ki=212.4,
                                         torque_shift_adaptive=True, torque_ripple=True,
                                         episode_s=3.0, randomize=KWARGS["randomize"]
                                         + ("shift",)),
                                    dict(KWARGS, params=PlantParams(sim=SimParams(
                                        integrator=1.0))),
                                    dict(scenario=REST, braking=True, action_mode="torque",
                                         torque_feedforward=True, torque_kp=113.3,
                                         torque_correction=0.5,
                                         torque_correction_standstill=False)],
                         ids=["angles", "on_off_current", "torque", "torque-v2",
                              "shift-adaptive-ripple", "event-driven", "standstill-off"])
def test_gymnasium_vector_env_equals_sync_vector_env_of_single_envs(kwargs):
    n = 3
    batched = gym.make_vec("EVSRM-v0", num_envs=n, vectorization_mode="vector_entry_point",
                           **kwargs)
    assert isinstance(batched, EVSRMVectorEnv)
    single = gym.make_vec("EVSRM-v0", num_envs=n, vectorization_mode="sync", **kwargs)
    o1, _ = batched.reset(seed=11)
    o2, _ = single.reset(seed=11)
    np.testing.assert_array_equal(o1, o2)
    ends, resetting = np.zeros(n, dtype=int), np.zeros(n, dtype=bool)
    for a in _actions(n, STEPS, batched.single_action_space.shape[0]):
        r1, r2 = batched.step(a), single.step(a)
        for x, y in zip(r1[:4], r2[:4], strict=True):
            np.testing.assert_array_equal(x, y)
        stepped = ~resetting  # the sync env's info of an autoreset step is its reset's
        if stepped.any():  # (a step where every sub-env resets has only the resets' infos)
            np.testing.assert_array_equal(r1[4]["e_dc"][stepped], r2[4]["e_dc"][stepped])
        resetting = r1[2] | r1[3]
        ends = ends + resetting
    assert np.all(ends >= 2)  # every sub-env ended (truncated or a fault) and autoreset
    assert o1.dtype == np.float32 and batched.observation_space.contains(r1[0])


def test_make_vec_of_v1_observes_as_the_single_v1_env():
    batched = gym.make_vec("EVSRM-v1", num_envs=2, vectorization_mode="vector_entry_point",
                           episode_s=1.0)
    single = gym.make("EVSRM-v1", episode_s=1.0)
    assert batched.single_observation_space == single.observation_space
    assert batched.batch.first.obs_fields[11:14] == ("accel_ref", "error_int", "t_ff")


@pytest.mark.slow
def test_sb3_vec_env_equals_dummy_vec_env_of_single_envs():
    from stable_baselines3.common.vec_env import DummyVecEnv

    n = 3
    batched = EVSRMVecEnv(n, **KWARGS)
    single = DummyVecEnv([lambda: gym.make("EVSRM-v0", preset=DEFAULT_PRESET, **KWARGS)
                          for _ in range(n)])
    batched.seed(4)
    single.seed(4)
    np.testing.assert_array_equal(batched.reset(), single.reset())
    for a in _actions(n, STEPS):
        (o1, r1, d1, i1), (o2, r2, d2, i2) = batched.step(a), single.step(a)
        np.testing.assert_array_equal(o1, o2)
        np.testing.assert_array_equal(r1, r2)
        np.testing.assert_array_equal(d1, d2)
        assert r1.dtype == r2.dtype == np.float32
        for x, y in zip(i1, i2, strict=True):
            assert x["v"] == y["v"] and x["distance"] == y["distance"]
            assert ("terminal_observation" in x) == ("terminal_observation" in y)
            if "terminal_observation" in y:
                np.testing.assert_array_equal(x["terminal_observation"],
                                              y["terminal_observation"])
                assert x["TimeLimit.truncated"] == y["TimeLimit.truncated"]
    assert batched.get_attr("max_steps") == [200] * n
    assert batched.env_is_wrapped(gym.Wrapper) == [False] * n


@pytest.mark.slow
def test_parallel_batch_gives_the_serial_results():
    n = 4
    serial, parallel = EVSRMBatch(n, **KWARGS), EVSRMBatch(n, parallel=True, **KWARGS)
    for batch in (serial, parallel):
        for k in range(n):
            batch.reset_one(k, seed=k)
    everyone = np.ones(n, dtype=bool)
    for a in _actions(n, 60):
        r1, r2 = serial.step(a, everyone), parallel.step(a, everyone)
        for x, y in zip(r1[:4], r2[:4], strict=True):
            np.testing.assert_array_equal(x, y)


@pytest.mark.slow
def test_sb3_checker_accepts_the_vec_env_and_vec_monitor_counts_episodes():
    from stable_baselines3.common.vec_env import VecMonitor

    venv = VecMonitor(EVSRMVecEnv(2, episode_s=1.0))
    venv.seed(0)
    venv.reset()
    coast = np.array([[0.0, -1.0]] * 2, dtype=np.float32)  # i_ref = 0: no fault can end it
    for _ in range(200):
        _, _, dones, infos = venv.step(coast)
    assert dones.all() and all("episode" in info for info in infos)
    assert infos[0]["episode"]["l"] == 200


def test_bad_input_is_refused():
    with pytest.raises(ValueError, match="num_envs"):
        EVSRMBatch(0)
    with pytest.raises(ValueError, match="render"):
        EVSRMVectorEnv(2, render_mode="rgb_array")
    env = EVSRMVectorEnv(2, episode_s=1.0)
    with pytest.raises(RuntimeError, match="reset"):
        env.step(np.zeros((2, 2)))
    env.reset(seed=0)
    with pytest.raises(ValueError, match="shape"):
        env.step(np.zeros((3, 2)))
    with pytest.raises(ValueError, match=r"sub-envs \[1\]"):
        env.step(np.array([[0.0, 0.0], [np.nan, 0.0]]))
    with pytest.raises(ValueError, match="seed"):
        env.reset(seed=[1, 2, 3])
