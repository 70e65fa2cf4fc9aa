"""The iterative-learning oracle of :mod:`agents.headroom`: what it finds about the classical
controllers' error on a validation cycle, and its errors on bad input."""

import importlib.util
from pathlib import Path

import numpy as np
import pytest

from agents.evaluate import evaluate, make_env
from agents.headroom import SequencePolicy, learn_sequence, replay


@pytest.mark.slow
def test_the_2dof_controllers_cycle_error_is_a_repeatable_disturbance_locked_to_the_rotor_angle():
    """On ECE-15 (validation), seed 0: the first run is the tuned 2-DOF controller itself; six
    learning runs cut its RMSE below 0.6× at no more than 1 % more copper (the error repeats);
    the sequence learned for seed 0 makes seed 3 (another stroke phase: 5.1° against 8.2°)
    worse than the controller alone (the error is locked to the rotor angle)."""
    out = learn_sequence("ece15", seed=0, iterations=6, gain=0.3)
    alone, _ = evaluate("lut_2dof", "ece15", seeds=[0])
    first, best = out["history"][0], out["history"][out["best"]]
    assert first["rmse"] == pytest.approx(alone["rmse"], rel=1e-12)
    assert best["rmse"] < 0.6 * first["rmse"]
    assert best["e_cu"] < 1.01 * first["e_cu"]
    assert out["faults"] == [""] * 6
    other = replay("ece15", 3, out["sequence"])
    assert other["rmse"] > replay("ece15", 3, np.zeros(1))["rmse"]


def test_bad_input_is_refused():
    with pytest.raises(ValueError, match="iterations"):
        learn_sequence("ece15", iterations=0)
    with pytest.raises(ValueError, match="gain"):
        learn_sequence("ece15", gain=1.5)
    env = make_env("lut_2dof", "ece15")
    with pytest.raises(ValueError, match="finite"):
        SequencePolicy(env, [0.0, np.nan])
    policy = SequencePolicy(env, [0.1])
    obs = np.zeros((2, len(env.unwrapped.obs_fields)))
    with pytest.raises(ValueError, match="one env"):
        policy.feedforward(obs)


def test_the_script_refuses_a_test_scenario(capsys):
    path = Path(__file__).resolve().parents[1] / "scripts" / "headroom.py"
    spec = importlib.util.spec_from_file_location("headroom_script", path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    with pytest.raises(SystemExit) as stop:
        module.main(["--scenarios", "udds"])
    assert stop.value.code == 2
    assert "validation scenarios" in capsys.readouterr().err
