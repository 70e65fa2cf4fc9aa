"""The evaluation harness: metrics from records, tables, any kind of policy."""

import math

import numpy as np
import pytest

from agents.evaluate import (
    RECORD_FIELDS,
    episode_metrics,
    evaluate,
    make_env,
    make_policy,
    step_times,
    write_table,
)
from ev_srm_env.reference import from_arrays


def _record(n=100, dt=0.01):
    rec = {k: np.zeros(n) for k in RECORD_FIELDS}
    rec["time"] = dt * np.arange(1, n + 1)
    rec["fault"] = ""
    return rec


def test_step_times_of_a_ramp_response():
    rec = _record()
    rec["v_ref"][20:] = 1.0  # the step is first seen by the step that ends at 0.21 s
    rec["v"] = np.clip((rec["time"] - 0.20) / 0.5, 0.0, 1.0)  # ramps to 1 in 0.5 s
    ((level, t98),) = step_times(rec["time"], rec["v_ref"], rec["v"])
    assert level == 1.0 and t98 == pytest.approx(0.49, abs=0.006)
    rec["v"][:] = 0.5
    assert step_times(rec["time"], rec["v_ref"], rec["v"]) == [(1.0, math.inf)]


def test_metrics_are_the_sums_and_norms_of_the_record():
    rec = _record(4)
    rec["v_ref"] = np.array([1.0, 1.0, 1.0, 1.0])
    rec["v"] = np.array([1.0, 0.0, 1.0, 1.0])
    rec["e_dc"] = np.array([10.0, -2.0, 5.0, -1.0])
    rec["e_cu"] = np.array([1.0, 1.0, 1.0, 1.0])
    rec["i_rms"] = np.array([3.0, 4.0, 0.0, 0.0])
    rec["distance"] = np.array([250.0, 500.0, 750.0, 1000.0])
    m = episode_metrics(rec)
    assert m["rmse"] == pytest.approx(0.5) and m["max_error"] == 1.0
    assert m["e_dc"] == 12.0 and m["e_regen"] == 3.0 and m["e_cu"] == 4.0
    assert m["wh_per_km"] == pytest.approx(12.0 / 3600)
    assert m["i_rms"] == pytest.approx(2.5)  # sqrt((9 + 16)/4)


def test_any_policy_kind_runs_through_the_same_path_and_the_table_is_written(tmp_path):
    scenario = from_arrays([0, 0.05], [0.0, 0.0])
    coast = np.array([0.0, -1.0], dtype=np.float32)  # i_ref = 0 A
    mean, records = evaluate(lambda obs: coast, scenario, seeds=(0, 1))
    assert mean["seeds"] == 2 and len(records) == 2 and mean["distance"] == 0.0
    assert records[0]["i_ref"].tolist() == [0.0] * 10
    text = write_table([("coast", "standstill", mean)], tmp_path / "t.md", tmp_path / "t.csv")
    assert "| coast | standstill |" in text and (tmp_path / "t.csv").read_text().count("\n") == 2
    with pytest.raises(ValueError, match="seeds"):
        evaluate(lambda obs: coast, scenario, seeds=())
    with pytest.raises(ValueError, match="baseline"):
        make_env("pid", "paper_cycle")
    with pytest.raises(ValueError, match="no model file"):
        make_policy(str(tmp_path / "missing.zip"), None)
    with pytest.raises(ValueError, match="a policy is"):
        make_policy(42, None)


def test_a_saved_sb3_model_with_its_normalisation_runs_through_the_harness(tmp_path):
    from stable_baselines3 import PPO
    from stable_baselines3.common.vec_env import DummyVecEnv, VecNormalize

    scenario = from_arrays([0, 0.03], [0.0, 0.0])
    venv = VecNormalize(DummyVecEnv([lambda: make_env(None, scenario)]))
    model = PPO("MlpPolicy", venv, n_steps=8, batch_size=8, seed=0, device="cpu")
    model.save(tmp_path / "model.zip")
    venv.obs_rms.mean[:] = 0.25  # statistics that change the normalised observation
    venv.save(tmp_path / "vecnormalize.pkl")
    policy = make_policy(str(tmp_path / "model.zip"), None)
    assert type(policy.model).__name__ == "PPO" and policy.normalizer is not None
    obs = np.zeros(16, dtype=np.float32)  # EVSRM-v1, the harness's env
    expected, _ = model.predict(venv.normalize_obs(obs), deterministic=True)
    np.testing.assert_array_equal(policy.predict(obs)[0], expected)
    mean, records = evaluate(str(tmp_path / "model.zip"), scenario, seeds=(3,))
    assert len(records[0]["v"]) == 6 and mean["seeds"] == 1


def _dump_like_rl_zoo(path, mapping):
    """As rl-zoo3's ExperimentManager writes config.yml and args.yml: an OrderedDict, dumped."""
    from collections import OrderedDict

    import yaml

    path.write_text(yaml.dump(OrderedDict(sorted(mapping.items()))))


def _saved(tmp_path, layout, wrapper=None):
    """One untrained PPO with changed normalisation statistics, saved in ``layout``; returns
    (the path to load, the model, the VecNormalize it was made with)."""
    import gymnasium as gym
    from stable_baselines3 import PPO
    from stable_baselines3.common.vec_env import DummyVecEnv, VecNormalize

    from agents.evaluate import _wrapper

    wrap = _wrapper(wrapper) or (lambda env: env)
    venv = VecNormalize(DummyVecEnv([lambda: wrap(gym.make("EVSRM-v1", episode_s=2.0))]))
    model = PPO("MlpPolicy", venv, n_steps=8, batch_size=8, seed=0, device="cpu")
    venv.obs_rms.mean[:] = 0.25  # statistics that change the normalised observation
    venv.obs_rms.var[:] = 4.0
    if layout == "ev-srm-env":
        model.save(tmp_path / "model.zip")
        venv.save(tmp_path / "vecnormalize.pkl")
        (tmp_path / "env_kwargs.json").write_text('{"episode_s": 2.0, "obs_version": 1}')
        return tmp_path / "model.zip", model, venv
    if layout == "sb3":
        model.save(tmp_path / "model.zip")
        return tmp_path / "model.zip", model, venv
    run = tmp_path / "logs" / "ppo" / "EVSRM-v1_1"  # rl-zoo3's run folder, its config inside
    (run / "EVSRM-v1").mkdir(parents=True)
    model.save(run / "EVSRM-v1.zip")
    venv.save(run / "EVSRM-v1" / "vecnormalize.pkl")
    _dump_like_rl_zoo(run / "EVSRM-v1" / "config.yml", {
        "n_timesteps": 100, "policy": "MlpPolicy", "env_wrapper": wrapper,
        "normalize": "{'norm_obs': True, 'norm_reward': False}"})
    _dump_like_rl_zoo(run / "EVSRM-v1" / "args.yml", {
        "algo": "ppo", "env": "EVSRM-v1", "seed": 0, "env_kwargs": {"scenario": "random"}})
    (run / "EVSRM-v1" / "env_kwargs.yml").write_text("episode_s: 2.0\n")  # a Hub download's
    return run, model, venv


def test_an_rl_zoo3_run_of_v2_loads_onto_v2s_plant_and_another_id_is_refused(tmp_path):
    """The harness makes EVSRM-v1 with the run's id's registered arguments, so a run of
    EVSRM-v2 acts on the default preset; a run of another env is refused by name."""
    run, _, _ = _saved(tmp_path, "rl-zoo3")
    conf = run / "EVSRM-v1"
    args = (conf / "args.yml").read_text()
    assert args.count("- EVSRM-v1\n") == 1  # rl-zoo3 dumps an OrderedDict: [env, EVSRM-v1]
    (conf / "args.yml").write_text(args.replace("- EVSRM-v1\n", "- EVSRM-v2\n"))
    policy = make_policy(str(run), None)
    assert policy.env_kwargs["preset"] == "paper_8_6_arcs"
    (conf / "args.yml").write_text(args.replace("- EVSRM-v1\n", "- CartPole-v1\n"))
    with pytest.raises(ValueError, match="an rl-zoo3 run of 'CartPole-v1', not of EVSRM-v0"):
        make_policy(str(run), None)


@pytest.mark.parametrize("layout", ["ev-srm-env", "sb3", "rl-zoo3"])
def test_every_saved_layout_loads_and_acts_as_sb3_predicts_on_the_same_observations(tmp_path,
                                                                                    layout):
    path, model, venv = _saved(tmp_path, layout)
    policy = make_policy(str(path), None)
    assert policy.files.layout == layout
    normalised = layout != "sb3"  # a plain model file has no statistics with it
    assert (policy.normalizer is not None) == normalised
    if normalised:  # SB3's own VecNormalize, frozen
        assert not policy.normalizer.training and not policy.normalizer.norm_reward
    # the training's env arguments (rl-zoo3's training scenario left to the harness)
    want = {"obs_version": 1} if layout == "sb3" else {"episode_s": 2.0, "obs_version": 1}
    if layout == "rl-zoo3":  # its args.yml names the id: the id's registered arguments too
        want["preset"] = "paper_1hp_8_6"
    assert policy.env_kwargs == want
    observations = np.random.default_rng(0).normal(size=(5, 16)).astype(np.float32)
    for obs in observations:
        expected, _ = model.predict(venv.normalize_obs(obs) if normalised else obs,
                                    deterministic=True)
        np.testing.assert_array_equal(policy.predict(obs)[0], expected)
    raw = model.predict(observations, deterministic=True)[0]
    assert not np.array_equal(raw, model.predict(venv.normalize_obs(observations),
                                                 deterministic=True)[0])
    # the line the command prints names the layout and the files read
    assert {"ev-srm-env": "vecnormalize.pkl", "sb3": "nothing beside it",
            "rl-zoo3": "EVSRM-v1/config.yml"}[layout] in policy.source
    mean, records = evaluate(policy, from_arrays([0, 0.03], [0.0, 0.0]), seeds=(3,))
    assert len(records[0]["v"]) == 6 and mean["seeds"] == 1


def test_an_rl_zoo_run_applies_its_env_wrapper_prefers_its_best_model_and_is_checked(tmp_path):
    from agents.evaluate import SB3Policy

    # rl-zoo3's list form, one wrapper with arguments: the observation gains the time (17)
    wrapper = [{"gymnasium.wrappers.TimeLimit": {"max_episode_steps": 400}},
               "gymnasium.wrappers.TimeAwareObservation"]
    run, model, venv = _saved(tmp_path, "rl-zoo3", wrapper)
    policy = SB3Policy(run)
    assert policy.files.model.name == "EVSRM-v1.zip" and "no best_model.zip" in policy.source
    assert policy.model.observation_space.shape == (17,)
    _, records = evaluate(policy, from_arrays([0, 0.03], [0.0, 0.0]), seeds=(0,))
    assert len(records[0]["v"]) == 6
    model.save(run / "best_model.zip")
    assert SB3Policy(run).files.model.name == "best_model.zip"
    # the wrapper is what makes the spaces fit
    _dump_like_rl_zoo(run / "EVSRM-v1" / "config.yml", {"normalize": True})
    with pytest.raises(ValueError, match="observation_space has shape"):
        SB3Policy(run)
    (run / "EVSRM-v1" / "vecnormalize.pkl").unlink()
    with pytest.raises(ValueError, match="vecnormalize.pkl is missing"):
        SB3Policy(run)
    _dump_like_rl_zoo(run / "EVSRM-v1" / "config.yml", {"normalize": False})
    _dump_like_rl_zoo(run / "EVSRM-v1" / "args.yml", {"algo": "tqc", "env": "EVSRM-v1"})
    with pytest.raises(ValueError, match="tqc"):
        SB3Policy(run / "best_model.zip")
    with pytest.raises(ValueError, match="no model in the folder"):
        SB3Policy(tmp_path)
