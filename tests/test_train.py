"""Smoke trainings with agents.train (ev-srm-train, scripts/train.py): PPO and SAC run end to
end, save, and reload."""

import importlib.util
import json
import sys
from pathlib import Path

import numpy as np
import pytest

import agents.train
import ev_srm_env.splits as splits
from agents.evaluate import SB3Policy, evaluate
from agents.residual import Residual
from ev_srm_env.reference import from_arrays
from ev_srm_env.splits import Split

pytestmark = pytest.mark.slow
ROOT = Path(__file__).resolve().parents[1]


def _script(name):
    spec = importlib.util.spec_from_file_location(name, ROOT / "scripts" / f"{name}.py")
    module = importlib.util.module_from_spec(spec)
    sys.modules[name] = module  # dataclasses resolve annotations through sys.modules
    spec.loader.exec_module(module)
    return module


def _train_module():
    return agents.train


SMALL_VALIDATION = Split("validation", ("paper_cycle",), (0,), (20_000,))
"""A validation split small enough for a smoke training (the real one: test_splits.py)."""


@pytest.mark.parametrize("algo, extra", [
    ("ppo", ["--n-envs", "2", "--hyperparams",
             '{"n_steps": 512, "batch_size": 256, "n_epochs": 2}']),
    ("ppo", ["--n-envs", "2", "--copper-budget", "0.9", "--random-drive", "0.5", "--env-kwargs",
             '{"episode_s": 2.0, "action_mode": "torque", "braking": true}', "--hyperparams",
             '{"n_steps": 256, "batch_size": 256, "n_epochs": 1}']),
    ("sac", ["--hyperparams", '{"learning_starts": 500, "train_freq": 4, "gradient_steps": 1}']),
    ("ppo", ["--n-envs", "2", "--residual", "lut", "--residual-scale", "0.5",
             "--residual-space", "torque", "--hyperparams",
             '{"n_steps": 256, "batch_size": 256, "n_epochs": 1}']),
])
def test_a_short_training_runs_saves_and_reloads(tmp_path, monkeypatch, algo, extra):
    monkeypatch.setattr(splits, "VALIDATION", SMALL_VALIDATION)
    train = _train_module()
    args = train.parse_args(["--algo", algo, "--timesteps", "2048", "--eval-freq", "1024",
                             "--out", str(tmp_path), "--env-kwargs", '{"episode_s": 2.0}',
                             "--no-progress-bar", *extra])
    result = train.train(args)
    run = result["run"]
    assert run.name == result["run_id"] == f"EVSRM-v1__{algo}__0"
    assert result["timesteps"] == 2048 and result["validations"][0][0] == 1024
    saved = json.loads((run / "args.json").read_text())
    assert saved["timesteps"] == 2048 and saved["args"]["algo"] == algo
    evals = np.load(run / "eval" / "evaluations.npz")
    assert evals["timesteps"].size >= 1 and np.all(np.isfinite(evals["results"]))
    # model selection read the validation split, and nothing else
    reference = json.loads((run / "validation_reference.json").read_text())
    assert sorted(reference) == ["paper_cycle", "random"]
    line = json.loads((run / "eval" / "validation.jsonl").read_text().splitlines()[0])
    assert sorted(line["rmse_ratio"]) == ["paper_cycle", "random"]
    torque = "--copper-budget" in extra
    assert saved["args"]["random_drive"] == (0.5 if torque else 0.0)  # training only: below,
    # the models' env arguments hold no random_drive
    if torque:  # the multiplier moved, never below 0
        lagrange = json.loads((run / "final" / "lagrangian.json").read_text())
        assert lagrange["budget"] > 0 and len(lagrange["history"]) == 4
        assert all(lam >= 0 for _, _, lam in lagrange["history"])
    for model in (run / "final" / "model.zip", run / "best" / "best_model.zip"):
        policy = SB3Policy(model)
        assert type(policy.model).__name__ == algo.upper() and policy.normalizer is not None
        # a residual agent's env has its base's arguments (braking, θ_off) under the user's
        want = {"episode_s": 2.0, "obs_version": 1, "preset": "paper_1hp_8_6"}  # v1's
        if "--residual" in extra:
            want.update(theta_off_deg=25.0, braking=True)
        if torque:
            want.update(action_mode="torque", braking=True)
        assert policy.env_kwargs == want
        # a residual agent observes its base's action too, and reloads with its base
        assert policy.residual == (Residual("lut", 0.5, "torque") if "--residual" in extra
                                   else None)
        assert policy.model.observation_space.shape == (
            (17,) if policy.residual else (15,) if torque else (16,))
    # the reloaded final model acts as the trained one did, through the harness
    metrics, records = evaluate(str(run / "final" / "model.zip"),
                                from_arrays([0, 0.5], [0.0, 0.3]), seeds=(1,))
    assert records[0]["v"].size == 100 and np.isfinite(metrics["rmse"])
    # shipped, it is the same policy; a plain agent shipped over a residual one drops its base
    shipped = tmp_path / "shipped"
    shipped.mkdir()
    Residual("fixed").save(shipped)
    assert _script("ship_agent").main([str(run), "--out", str(shipped)]) == 0
    training = json.loads((shipped / "training.json").read_text())
    assert training["algo"] == algo and training["command"].startswith("python scripts/train.py")
    policy = SB3Policy(shipped / "model.zip")
    assert policy.residual == SB3Policy(run / "best" / "best_model.zip").residual


@pytest.mark.parametrize("argv", [["--algo", "dqn"], ["--residual", "pid"], ["--seed", "9990"],
                                  ["--copper-budget", "-1"], ["--lagrange-lr", "0"],
                                  ["--residual", "lut", "--residual-scale", "-1"],
                                  ["--residual", "lut", "--residual-space", "angles"],
                                  ["--residual-scale", "0.5"], ["--residual-alone"],
                                  ["--random-drive", "2"],
                                  ["--env-kwargs", '{"random_drive": 0.5}']])
def test_bad_arguments_are_refused(argv):
    train = _train_module()
    with pytest.raises(SystemExit):
        train.parse_args(argv)


def test_rl_zoo_linear_schedules_fall_from_their_start_to_zero():
    train = _train_module()
    kwargs = train.algo_kwargs({"learning_rate": "lin_3e-4", "clip_range": 0.2}, 2)
    assert kwargs["clip_range"] == 0.2
    assert kwargs["learning_rate"](1.0) == pytest.approx(3e-4)
    assert kwargs["learning_rate"](0.25) == pytest.approx(7.5e-5)
    with pytest.raises(ValueError, match="learning_rate"):
        train.algo_kwargs({"learning_rate": "exp_3e-4"}, 2)


@pytest.mark.slow
def test_train_is_a_function_that_reports_each_validation_in_a_run_folder_of_its_own(
        tmp_path, monkeypatch):
    """agents.train.train(config, report): a mapping of Args' fields (dicts for the JSON ones),
    report told after each validation with the score the run's records hold, and a second run
    of the same seed in a new folder (_2), never over the first."""
    monkeypatch.setattr(splits, "VALIDATION", SMALL_VALIDATION)
    told = []
    config = {"algo": "ppo", "timesteps": 1024, "eval_freq": 512, "n_envs": 2,
              "out": str(tmp_path), "env_kwargs": {"episode_s": 1.0}, "progress_bar": False,
              "hyperparams": {"n_steps": 256, "batch_size": 256, "n_epochs": 1},
              "tensorboard": False, "numba_threads": 1, "parallel": False}
    first = agents.train.train(config, report=told.append)
    assert [m["timesteps"] for m in told] == [512, 1024]
    assert [(m["timesteps"], m["score"]) for m in told] == first["validations"]
    assert told[-1]["best_score"] == first["best_score"] == min(m["score"] for m in told)
    assert not (first["run"] / "tb").exists()  # no TensorBoard
    lines = (first["run"] / "eval" / "validation.jsonl").read_text().splitlines()
    assert [json.loads(line)["score"] for line in lines] == [m["score"] for m in told]
    reference = json.loads((first["run"] / "validation_reference.json").read_text())
    second = agents.train.train(config, reference=reference)
    assert second["run"] == tmp_path / "EVSRM-v1__ppo__0_2"
    assert second["validations"] == first["validations"]  # the same seed, the same run
    with pytest.raises(ValueError, match="--run-id: .* exists"):
        agents.train.train({**config, "run_id": "EVSRM-v1__ppo__0"})


@pytest.mark.parametrize("config, message", [
    ({"algo": "ppo", "timestep": 5}, "no fields of agents.train.Args"),
    ({"timesteps": "5"}, "--timesteps: int expected"),
    ({"tensorboard": 1}, "--tensorboard: bool expected"),
    ({"run_id": "a/b"}, "--run-id: a folder name"),
    ({"numba_threads": 10_000}, "--numba-threads"),
    ({"algo": "dqn"}, "--algo"),
    ({"env_kwargs": {"control_dt": -1}}, "--env-kwargs"),
])
def test_a_bad_config_is_refused_naming_the_field(config, message):
    with pytest.raises(ValueError, match=message):
        agents.train.check_args(config)
