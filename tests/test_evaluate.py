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
