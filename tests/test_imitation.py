"""The agent distilled from an iterative-learning oracle (:mod:`agents.imitation`,
``scripts/distill.py``): the oracle improves on its base, the fit recovers a known function, the
student is an ordinary SB3 model that the harness and ``ship_agent.py`` take, and bad input is
refused by name."""

import importlib.util
import json
import sys
from pathlib import Path

import numpy as np
import pytest

import ev_srm_env.splits as splits
from agents import imitation as im
from agents.callbacks import benchmark_score, best_classical, split_metrics
from agents.evaluate import SB3Policy, evaluate, make_benchmark_env
from ev_srm_env.reference import from_arrays
from ev_srm_env.splits import Split

ROOT = Path(__file__).resolve().parents[1]
SHORT = {**im.ENV_KWARGS, "episode_s": 4.0}
"""The distilled agent's env on 4 s profiles (800 periods), for speed."""


def _script(name):
    spec = importlib.util.spec_from_file_location(name, ROOT / "scripts" / f"{name}.py")
    module = importlib.util.module_from_spec(spec)
    sys.modules[name] = module
    spec.loader.exec_module(module)
    return module


def _zero(obs):
    return np.zeros(1, dtype=np.float32)


@pytest.mark.slow
def test_the_oracle_starts_at_its_base_and_learns_a_correction_that_cuts_the_error():
    """Its first run is the base alone (the env with a zero correction, as the harness runs it:
    the same RMSE and copper); three learning runs after it on a training profile cut the RMSE
    below 0.6× with no fault, and the best run's actions are those it applied."""
    env = make_benchmark_env(**im.TRAINING_PROFILES, **SHORT)
    try:
        out = im.oracle_episode(env, seed=7, iterations=4, gain=0.3)
    finally:
        env.close()
    alone, records = evaluate(_zero, "random", seeds=[7],
                              env_kwargs={**SHORT, "randomize": (), "random_drive": 1.0})
    assert out["rmse"][0] == alone["rmse"]
    assert out["e_cu"][0] == pytest.approx(float(records[0]["e_cu"].sum()), rel=1e-12)
    assert out["best"] > 0 and out["rmse"][out["best"]] < 0.6 * out["rmse"][0]
    assert out["faults"] == [""] * 4
    assert out["obs"].shape == (800, 17) and out["actions"].shape == (800, 1)
    assert out["steps"] == 4 * 800
    assert np.all(np.abs(out["actions"]) <= 1.0) and np.any(out["actions"] != 0.0)


def test_the_oracle_labels_standstill_with_a_zero_correction_where_the_env_ignores_it():
    """In the agent's env (``torque_correction_standstill=False``) a step at standstill ignores
    the action, so the oracle applies and labels 0 there, even around a student that asks for a
    correction; the same oracle in an env without the gate labels the student's action."""
    scenario = from_arrays(np.array([0.0, 0.5, 1.5, 2.0]), np.array([0.0, 0.0, 0.5, 0.5]))
    out = {}
    for gate in (False, True):
        env = make_benchmark_env(scenario=scenario, **{
            **im.ENV_KWARGS, "torque_correction_standstill": not gate})
        try:
            out[gate] = im.oracle_episode(env, seed=0, iterations=2, gain=0.3,
                                          student=lambda obs: np.array([0.3]))
        finally:
            env.close()
    gated, plain = out[True]["actions"][:, 0], out[False]["actions"][:, 0]
    # at 5 ms with the 0.3 s preview, steps 0–40 are at standstill
    assert np.all(gated[:41] == 0.0) and np.all(plain[:41] != 0.0)
    assert np.all(gated[41:] != 0.0)


def test_the_fit_recovers_a_known_correction_and_saves_an_sb3_model(tmp_path):
    """Least squares on actions that are a smooth function of two observation fields, with the
    grade and the extra load constant at 0 (as on the unrandomised training profiles): R² >
    0.95 on held-out groups; the constant fields are ignored (a grade the data never had
    leaves the action as it is); the saved folder loads with PPO.load (plain SB3) and with the
    harness's SB3Policy, whose deterministic action is the fitted network's mean, to float32
    rounding."""
    import torch
    from stable_baselines3 import PPO

    rng = np.random.default_rng(0)
    obs = rng.uniform(-1, 1, (6000, 17)).astype(np.float32)
    obs[:, 9:11] = 0.0
    actions = 0.6 * np.sin(2.0 * obs[:, 14]) * (0.5 + 0.5 * obs[:, 6])
    model, normalizer, report = im.fit_policy(obs, actions, SHORT, np.repeat(np.arange(60), 100),
                                              epochs=40, seed=1)
    assert report["r2"] > 0.95 and report["samples"] == 6000 and report["held_out"] == 600
    assert report["ignored"] == ["grade", "f_load"]
    folder = im.save_student(tmp_path / "s", model, normalizer, SHORT, {"r2": report["r2"]})
    assert PPO.load(folder / "model.zip", device="cpu").observation_space.shape == (17,)
    policy = SB3Policy(folder)
    got = np.array([policy.predict(o)[0][0] for o in obs[:50]])
    with torch.no_grad():
        x = torch.as_tensor(normalizer.normalize_obs(obs[:50]))
        mean = model.policy.action_net(model.policy.mlp_extractor.forward_actor(x)).numpy()
    np.testing.assert_allclose(got, np.clip(mean[:, 0], -1, 1), atol=1e-6)
    graded = obs[:50].copy()
    graded[:, 9] = 2.0  # a 0.2 rad grade, which the data never had
    np.testing.assert_array_equal([policy.predict(o)[0][0] for o in graded], got)


@pytest.mark.parametrize("call, message", [
    (lambda: im.fit_policy(np.zeros((20, 17)), np.zeros(19), SHORT), "must match"),
    (lambda: im.fit_policy(np.full((20, 17), np.nan), np.zeros(20), SHORT), "finite"),
    (lambda: im.fit_policy(np.zeros((20, 5)), np.zeros(20), SHORT), "fields"),
    (lambda: im.fit_policy(np.zeros((20, 17)), np.zeros(20), SHORT, epochs=0), "epochs"),
    (lambda: im.collect(SHORT, [20_000]), "training seeds"),
    (lambda: im.collect(SHORT, []), "training seeds"),
    (lambda: im.collect(SHORT, [0], iterations=0), "iterations"),
    (lambda: im.collect(SHORT, [0], copper_budget=5.0), "copper_budget"),
    (lambda: im.collect({**SHORT, "random_drive": 0.5}, [0]), "training profiles"),
    (lambda: im.collect({"episode_s": 4.0}, [0]), "torque_correction"),
    (lambda: im.fit_policy(np.zeros((20, 17)), np.zeros(20), SHORT, groups=[0]), "groups"),
])
def test_bad_input_is_refused(call, message):
    with pytest.raises(ValueError, match=message):
        call()


def test_the_best_run_is_the_least_rmse_within_the_budget_among_the_fault_free():
    runs = [{"rmse": 3.0, "e_cu": 10.0, "fault": ""}, {"rmse": 1.0, "e_cu": 12.0, "fault": ""},
            {"rmse": 2.0, "e_cu": 10.5, "fault": ""}, {"rmse": 0.5, "e_cu": 9.0, "fault": "x"}]
    assert im.select_run(runs) == 1                   # no budget: the least RMSE, no fault
    assert im.select_run(runs, budget=11.0) == 2      # within 11 J
    assert im.select_run(runs, budget=9.5) == 0       # none within: the least copper
    assert im.select_run([{**r, "fault": "x"} for r in runs]) == 3  # all faulted: all count
    with pytest.raises(ValueError, match="at least one run"):
        im.select_run([])


def test_the_oracle_refuses_an_env_without_a_correction_and_bad_settings():
    env = make_benchmark_env(scenario="ece15")
    with pytest.raises(ValueError, match="torque_correction"):
        im.oracle_episode(env, 0)
    env.close()
    env = make_benchmark_env(scenario="ece15", **SHORT)
    with pytest.raises(ValueError, match="iterations"):
        im.oracle_episode(env, 0, iterations=0)
    with pytest.raises(ValueError, match="gain"):
        im.oracle_episode(env, 0, gain=2.0)
    with pytest.raises(ValueError, match="one finite action"):
        im.oracle_episode(env, 0, iterations=1, student=lambda o: np.zeros(2))
    env.close()


@pytest.mark.slow
def test_the_script_distils_scores_on_validation_and_ships(tmp_path, monkeypatch):
    """Two rounds (the second around the first student, DAgger) on 4 s profiles, scored on a
    small validation split in its env and with no correction at standstill, the better
    counting; the run folder has the layout ship_agent.py takes (the best student's env
    arguments those of its better score), which leaves no stale record of an earlier agent,
    and the shipped folder runs in the harness."""
    monkeypatch.setattr(splits, "VALIDATION", Split("validation", ("ece15",), (0,), ()))
    distill = _script("distill")
    code = distill.main(["--seeds", "2", "--round-seeds", "1", "--rounds", "2",
                         "--iterations", "2", "--epochs", "2", "--processes", "1",
                         "--env-kwargs", json.dumps(SHORT), "--out", str(tmp_path)])
    assert code == 0
    run = tmp_path / "EVSRM-v1__distill__0"
    lines = (run / "eval" / "validation.jsonl").read_text().splitlines()
    assert [json.loads(s)["round"] for s in lines] == [0, 1]
    scores = [json.loads(s)["score"] for s in lines]
    best = json.loads(lines[int(np.argmin(scores))])
    assert best["env_change"] in ({}, {"torque_correction_standstill": False})
    kwargs = json.loads((run / "best" / "env_kwargs.json").read_text())
    assert kwargs == {**SHORT, **best["env_change"]}
    # the score kept is the better of the two variants: the other scores no better
    if best["env_change"]:  # kept without the correction at rest: the other is with it
        other = {"torque_correction_standstill": True}
    else:
        other = {"torque_correction_standstill": False}
    assert sorted(best["variants"]) == ["in its env", "no correction at standstill"]
    assert best["score"] == min(best["variants"].values())
    again = benchmark_score(split_metrics(str(run / "best" / "best_model.zip"),
                                          splits.VALIDATION, other),
                            best_classical(splits.VALIDATION, SHORT))
    assert again["score"] >= best["score"] - 1e-12
    evals = np.load(run / "eval" / "evaluations.npz")
    assert list(evals["timesteps"]) == [2 * 2 * 800, 2 * 3 * 800]
    assert np.allclose(-evals["results"][:, 0], scores)
    ship = _script("ship_agent")
    (tmp_path / "shipped").mkdir()
    (tmp_path / "shipped" / "lagrangian.json").write_text("{}")  # a PPO agent's, shipped before
    assert ship.main([str(run), "--out", str(tmp_path / "shipped")]) == 0
    assert not (tmp_path / "shipped" / "lagrangian.json").exists()  # no stale record stays
    training = json.loads((tmp_path / "shipped" / "training.json").read_text())
    assert training["best_validation_score"] == pytest.approx(min(scores))
    assert training["method"].startswith("distilled")
    assert "scripts/distill.py" in training["command"]
    metrics, _ = evaluate(str(tmp_path / "shipped"), "ece15", seeds=[0])
    assert metrics["faults"] == 0 and np.isfinite(metrics["rmse"])


def test_the_script_refuses_bad_arguments(tmp_path, capsys):
    distill = _script("distill")
    for argv, message in ((["--rounds", "0"], "--rounds"), (["--gain", "0"], "--gain"),
                          (["--seeds", "20000"], "training split"),
                          (["--env-kwargs", "{"], "not JSON"),
                          (["--env-kwargs", "[1]"], "a JSON object"),
                          (["--env-kwargs", '{"scenario": "ece15"}'], "--env-kwargs"),
                          (["--env-kwargs", '{"obs_version": 2}'], "torque_correction"),
                          (["--seed", "-1"], "--seed")):
        with pytest.raises(SystemExit) as stop:
            distill.main([*argv, "--out", str(tmp_path)])
        assert stop.value.code == 2
        assert message in capsys.readouterr().err
