"""The shift-adaptive controller (agents.baselines.ShiftAdaptivePolicy): what the physics of an
angle shift says it should do, and that it is the ripple-compensated controller without one."""

import math

import numpy as np
import pytest

from agents.baselines import (
    BASELINES,
    CLASSICAL,
    TUNED,
    RippleCompensatedPolicy,
    ShiftAdaptivePolicy,
)
from agents.evaluate import episode_metrics, make_env, run_episode
from ev_srm_env.reference import make_scenario

DEG = math.pi / 180


def _shifted(shift_deg: float):
    """A cruise at 0.38 m/s from 0.5 s with a shift of ``shift_deg`` over 3–6 s, 8 s long."""
    return make_scenario("shifted", 8.0, [0, 0.5, 0.5, 8], [0, 0, 0.38, 0.38],
                         offset=[(0, 0), (3.0, shift_deg * DEG), (6.0, 0)])


def _drive(name: str, scenario):
    env = make_env(name, scenario)
    policy = BASELINES[name](env)
    turned = []
    obs, _ = env.reset(seed=0)
    policy.reset()
    record = {"v": [], "time": []}
    done = False
    while not done:
        obs, _, term, trunc, info = env.step(policy.predict(obs)[0])
        done = term or trunc
        record["v"].append(info["v"])
        record["time"].append(info["time"])
        turned.append(bool(getattr(policy, "turned", np.zeros(1))[0]))
    return np.array(record["time"]), np.array(record["v"]), np.array(turned)


@pytest.mark.slow  # episodes: the compiled kernels
def test_it_is_the_ripple_compensated_controller_when_nothing_shifts():
    """With its own speed loop (TUNED["lut_2dof_sa"]'s ω_n and ζ) given to the compensated one."""
    env = make_env("lut_2dof_sa", "ece15")
    a = episode_metrics(run_episode(env, ShiftAdaptivePolicy(env), seed=0))
    loop = {k: TUNED["lut_2dof_sa"][k] for k in ("omega_n", "zeta")}
    b = episode_metrics(run_episode(env, RippleCompensatedPolicy(env, **loop), seed=0))
    for key in ("rmse", "e_cu", "distance"):
        assert a[key] == b[key]  # to the bit: no turn, the same commands


@pytest.mark.slow  # episodes: the compiled kernels
def test_it_holds_the_cruise_through_a_shift_that_stops_the_others():
    """A 20° shift puts the motoring windows in the falling-inductance half: the ripple-
    compensated controller, commanding forward torque there, brakes to a stop; the adaptive one
    turns to the mirrored window, which now motors, holds the speed, and turns back after."""
    t, v_sa, turned = _drive("lut_2dof_sa", _shifted(20.0))
    _, v_rc, _ = _drive("lut_2dof_rc", _shifted(20.0))
    during = (t > 3.5) & (t < 6.0)
    assert np.min(v_rc[during]) < 0.05  # stopped
    assert np.min(v_sa[during]) > 0.33 and np.mean(np.abs(v_sa[during] - 0.38)) < 0.01
    assert turned[(t > 3.3) & (t < 6.0)].all()
    assert not turned[t > 6.5].any()  # turned back once the shift is gone
    assert np.mean(np.abs(v_sa[t > 6.5] - 0.38)) < 0.01


@pytest.mark.slow  # episodes: the compiled kernels
def test_a_small_shift_leaves_the_windows_as_they_are():
    """At 5° the motoring window still motors: no turn, as the gain keeps its sign."""
    t, v, turned = _drive("lut_2dof_sa", _shifted(5.0))
    assert not turned.any()
    assert np.mean(np.abs(v[(t > 3.5) & (t < 6.0)] - 0.38)) < 0.01


def test_it_is_a_registered_classical_controller_and_refuses_bad_settings():
    assert "lut_2dof_sa" in CLASSICAL and BASELINES["lut_2dof_sa"] is ShiftAdaptivePolicy
    env = make_env("lut_2dof_sa", "ece15")
    for bad in ({"tau": 0.0}, {"kappa": 1.5}, {"t_min": -0.1}):
        with pytest.raises((ValueError, TypeError), match=next(iter(bad))):
            ShiftAdaptivePolicy(env, **bad)


def test_a_new_episode_clears_only_its_own_envs_turn():
    env = make_env("lut_2dof_sa", make_scenario("step", 1.0, [0, 1], [0.3, 0.3]))
    policy = ShiftAdaptivePolicy(env)
    obs, _ = env.reset(seed=0)
    both = np.stack([obs, obs])
    policy.predict(both)
    policy.turned = np.array([True, True])
    actions, _ = policy.predict(both, episode_start=np.array([True, False]))
    assert policy.turned.tolist() == [False, True]
    assert not np.allclose(actions[0], actions[1])  # the turned env serves the other window
    with pytest.raises(ValueError, match="braking=True"):
        ShiftAdaptivePolicy(make_env("lut_2dof_sa", "ece15", braking=False))


FFP = {"braking": True, "action_mode": "torque", "torque_feedforward": True, "torque_kp": 113.3,
       "preview_s": (0.01, 0.2, 0.3)}  # run 14's base (the shipped agent's has torque_ki too)


def _base_run(scenario, **extra):
    """The torque mode's base alone (a zero action) on ``scenario``, seed 0: speeds and the
    window's turn per step."""
    import gymnasium as gym

    from ev_srm_env.kernels import layout as L

    env = gym.make("EVSRM-v1", scenario=scenario, **FFP, **extra)
    env.reset(seed=0)
    v, turned, done = [], [], False
    while not done:
        _, _, term, trunc, info = env.step(np.zeros(1, dtype=np.float32))
        done = term or trunc
        v.append(info["v"])
        turned.append(bool(env.unwrapped._ep[L.E_SA_TURNED]))
    return np.array(v), np.array(turned)


@pytest.mark.slow
def test_the_torque_modes_base_adapts_to_a_shift_as_the_classical_controller():
    """``torque_shift_adaptive=True`` puts the same turn into the env's own base, so that a
    plain SB3 agent starts from it: through the 20° shift the feed-forward + P base holds the
    cruise where, without it, it stops; without a shift it changes nothing, to the bit."""
    t = 0.005 * np.arange(1, 1601)
    during = (t > 3.5) & (t < 6.0)
    v_on, turned = _base_run(_shifted(20.0), torque_shift_adaptive=True)
    v_off, _ = _base_run(_shifted(20.0))
    assert np.min(v_off[during]) < 0.05
    assert np.min(v_on[during]) > 0.33 and turned[(t > 3.3) & (t < 6.0)].all()
    assert not turned[t > 6.5].any()
    same_on, turned = _base_run(_shifted(0.0), torque_shift_adaptive=True)
    same_off, _ = _base_run(_shifted(0.0))
    assert not turned.any()
    np.testing.assert_array_equal(same_on, same_off)


def test_the_envs_shift_adaptation_is_the_tuned_classical_one_and_needs_braking():
    import gymnasium as gym

    from ev_srm_env.env import SHIFT_ADAPTATION

    assert set(SHIFT_ADAPTATION) == {"tau", "kappa", "t_min"}  # the detector; the loop apart
    assert SHIFT_ADAPTATION == {k: TUNED["lut_2dof_sa"][k] for k in SHIFT_ADAPTATION}
    for bad in ({"action_mode": "torque"}, {"braking": True}):
        with pytest.raises(ValueError, match="torque_shift_adaptive"):
            gym.make("EVSRM-v1", torque_shift_adaptive=True, **bad)
