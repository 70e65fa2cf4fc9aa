"""The per-period angle serve of :mod:`agents.period_serve`: it rebuilds the env's step exactly,
delivers the table serve's torque on no more copper, and refuses bad input."""

import importlib.util
import math
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest

from agents.evaluate import make_env, make_policy
from agents.period_serve import PeriodServe, Serve
from ev_srm_env.kernels import layout as L


def _drive(env, policy, steps):
    obs, _ = env.reset(seed=0)
    for _ in range(steps):
        obs, reward, terminated, truncated, info = env.step(policy.predict(obs)[0])
        yield obs, reward, terminated, truncated, info
        if terminated or truncated:
            return


@pytest.mark.slow
def test_re_serving_the_tables_own_choice_rebuilds_the_env_step():
    """With the choice forced to a copy of the table's serve, the wrapper re-runs every period
    from its start state and rebuilds the step: over the whole of ECE-15 the observation,
    info and history are the bare env's to the bit, the reward to rounding, and no period
    counts as re-served."""
    bare = make_env("lut_2dof_sa", "ece15")
    wrapped = PeriodServe(make_env("lut_2dof_sa", "ece15"))
    wrapped.choose = lambda x0, row, table, faults, braking, off: Serve(*table)
    steps = 0  # a policy per env: the baseline's speed loop keeps its own state
    for a, b in zip(_drive(bare, make_policy("lut_2dof_sa", bare), 10 ** 6),
                    _drive(wrapped, make_policy("lut_2dof_sa", wrapped), 10 ** 6), strict=True):
        assert np.array_equal(a[0], b[0]) and a[2:4] == b[2:4]
        assert b[1] == pytest.approx(a[1], rel=1e-12, abs=1e-15)
        assert {k: v for k, v in b[4].items() if k != "serve"} == a[4]
        steps += 1
    assert steps == bare.unwrapped.max_steps
    assert wrapped.episodes == [{"steps": steps, "reserved": 0,
                                 "saved": {"motoring": 0.0, "braking": 0.0}}]
    assert np.array_equal(np.array(bare.unwrapped._history),
                          np.array(wrapped.unwrapped._history))


@pytest.mark.slow
def test_the_serve_delivers_the_tables_torque_on_less_copper():
    """Over the whole of ECE-15: each applied serve delivers the table serve's period torque
    within 0.1 % + 0.1 mN·m (the bisection can end across a jump of the torque in i_ref, and
    such a candidate is refused), with its tail within the tolerance; a changed serve spends
    less copper over the period and its tail, in both windows, and the step reports it: the
    info's torque, current, speed (the plant's), distance (the sum of the steps'), error
    integral and reward (the plain tracking reward, −|v_ref − v|/v_scale) are the applied
    serve's, and so is the history row."""
    tolerance = 0.01
    env = PeriodServe(make_env("lut_2dof_sa", "ece15"), tail_tolerance=tolerance)
    base = env.unwrapped
    policy = make_policy("lut_2dof_sa", env)
    windows, distance, saved = set(), 0.0, 0.0
    err_int = 0.0
    for _, reward, _, _, info in _drive(env, policy, 10 ** 6):
        distance += info["distance_step"]
        err_int = (base._k[L.K_INT_DECAY] * err_int
                   + base._k[L.K_CONTROL_DT] * (info["v_ref"] - info["v"]))
        assert info["distance"] == pytest.approx(distance, rel=1e-9, abs=1e-12)
        assert base._ep[L.E_ERR_INT] == pytest.approx(err_int, rel=1e-9, abs=1e-15)
        assert reward == pytest.approx(-abs(info["v_ref"] - info["v"]) / base._k[L.K_V_SCALE],
                                       rel=1e-12, abs=1e-15)
        if info["serve"] is None:
            assert info["i_ref"] == 0.0
            continue
        table, applied = info["serve"]["table"], info["serve"]["applied"]
        assert abs(applied.t_e_mean - table.t_e_mean) <= 1e-3 * abs(table.t_e_mean) + 1e-4
        assert abs(applied.tail - table.tail) <= tolerance
        assert info["t_e_mean"] == applied.t_e_mean and info["v"] == base.plant.v
        assert math.isclose(abs(info["i_ref"]), applied.i_ref, rel_tol=1e-12)
        assert base._history[-1] == base._history_row(info)
        if applied != table:
            windows.add(info["i_ref"] < 0)
            assert applied.e_cu < table.e_cu
            saved += table.e_cu - applied.e_cu
    log = env.episodes[-1]
    assert log["steps"] == base.max_steps and log["reserved"] > 300 and windows == {False, True}
    assert sum(log["saved"].values()) == pytest.approx(saved, rel=1e-9)


def test_bad_input_is_refused():
    env = make_env("lut_2dof_sa", "ece15")
    for bad in (-0.1, math.nan, "0.01", True):
        with pytest.raises(ValueError, match="tail_tolerance"):
            PeriodServe(env, tail_tolerance=bad)
    for bad in ([], [-20.0], [0.0, math.nan], [[1.0]], ["a"]):
        with pytest.raises(ValueError, match="theta_on_deg"):
            PeriodServe(env, theta_on_deg=bad)
    with pytest.raises(ValueError, match="NormalizeObservation"):
        PeriodServe(gym.wrappers.NormalizeObservation(env))
    with pytest.raises(ValueError, match="render"):
        PeriodServe(make_env("lut_2dof_sa", "ece15", render_mode="rgb_array"))
    with pytest.raises(ValueError, match="EVSRM"):
        PeriodServe(gym.make("CartPole-v1"))


def test_the_script_refuses_a_test_scenario_and_bad_serve_arguments(capsys):
    path = Path(__file__).resolve().parents[1] / "scripts" / "headroom.py"
    spec = importlib.util.spec_from_file_location("headroom_script", path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    for argv, message in ((["--serve", "--scenarios", "udds"], "validation scenarios"),
                          (["--serve", "--tolerances", "-1"], "--tolerances"),
                          (["--serve", "--processes", "0"], "--processes"),
                          (["--serve", "--bound"], "not allowed with"),
                          (["--serve", "--braking"], "not allowed with")):
        with pytest.raises(SystemExit) as stop:
            module.main(argv)
        assert stop.value.code == 2
        assert message in capsys.readouterr().err
