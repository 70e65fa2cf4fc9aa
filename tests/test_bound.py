"""The envelope bound (agents.bound): its drivetrain model against the plant, its dynamic
programme against a closed form, the angle shift's effect on the envelope, and the bound below
the controllers."""

import math

import numpy as np
import pytest

from agents.bound import Envelope, reach, torque_envelope, tracking_bound, widen
from agents.evaluate import evaluate, make_env
from ev_srm_env.reference import from_arrays

SPEEDS = (20.0, 100.0, 300.0, 600.0, 850.0)


slow = pytest.mark.slow  # sweeps and episodes: the compiled kernels


@pytest.fixture(scope="module")
def envelope() -> Envelope:
    """A coarse envelope at no angle shift (θ_on 5° apart), widened by 10 % for the coarseness."""
    return widen(torque_envelope(speed_rpm=SPEEDS, offset_deg=(0.0,), theta_on_step_deg=5.0),
                 0.1)


@slow
def test_the_rigid_drivetrain_coasts_down_as_the_plant():
    env = make_env(None, from_arrays([0, 2], [0.5, 0.5]))
    base = env.unwrapped
    env.reset(seed=0)
    base.plant.reset(v=0.5)
    zero = Envelope(np.array(SPEEDS), np.array([0.0]), np.zeros((1, 5)), np.zeros((1, 5)))
    v_model, action = 0.5, base.physical_to_action(0.0, 0.0)  # no current: the drive coasts
    for _ in range(200):
        v_plant = env.step(action)[4]["v"]
        v_model = reach(base.plant.params, zero, v_model, base.control_dt)[1]
    assert 0.0 < v_plant < 0.5
    assert v_model == pytest.approx(v_plant, rel=5e-3)  # the shaft's twist neglected


@slow
def test_the_envelope_does_not_understate_the_drive_under_one_action():
    """Full current at θ_on = −10° from standstill: the rigid model on that one action's
    envelope accelerates at least as fast as the plant over 0.3 s, to 2 % (at speed the plant's
    currents lag its speed, giving it a little more than the steady state)."""
    one = torque_envelope(speed_rpm=SPEEDS, offset_deg=(0.0,), theta_on_range_deg=(-10, -10),
                          currents=(6.0,), braking=False)
    env = make_env(None, "paper_cycle")
    base = env.unwrapped
    env.reset(seed=0)
    action = base.physical_to_action(-10.0, 6.0)
    v_model = 0.0
    for _ in range(60):
        v_plant = env.step(action)[4]["v"]
        v_model = reach(base.plant.params, one, v_model, base.control_dt)[1]
        assert v_model >= 0.98 * v_plant
    assert v_plant > 0.5


@slow
def test_the_dynamic_programme_finds_the_full_acceleration_below_a_step(envelope):
    """Below a reference it cannot reach in time, the best trajectory is full torque until it
    gets there (the greedy one, by comparison of trajectories), then holding it."""
    env = make_env(None, from_arrays([0, 1], [0.5, 0.5]))
    out = tracking_bound(env, envelope, seed=0, path=True)
    base = env.unwrapped
    v, greedy = 0.0, []
    for _ in range(base.max_steps):
        v = min(reach(base.plant.params, envelope, v, base.control_dt)[1], 0.5)
        greedy.append(v)
    greedy = np.array(greedy)
    assert np.max(np.abs(out["v"] - greedy)) < 2e-3  # a few grid steps (0.5 mm/s)
    rmse = math.sqrt(np.mean((out["v_ref"] - greedy) ** 2))
    assert out["rmse"] == pytest.approx(rmse, rel=0.02)
    assert out["rmse"] == pytest.approx(math.sqrt(np.mean((out["v_ref"] - out["v"]) ** 2)),
                                        rel=1e-3)


@slow
def test_a_reference_the_drive_can_follow_gives_no_floor(envelope):
    """The cost to go is exact within each period's reachable speeds, so a slow ramp the drive
    follows easily gives a bound far below the speed grid's 0.5 mm/s."""
    env = make_env(None, from_arrays([0, 1, 10], [0, 0, 0.3]))
    assert tracking_bound(env, envelope, seed=0)["rmse"] < 2e-5


@slow
def test_the_bound_is_below_the_fixed_angle_and_2dof_controllers(envelope):
    env = make_env(None, "paper_cycle")
    bound = tracking_bound(env, envelope, seed=0)["rmse"]
    for name in ("fixed", "lut_2dof"):
        assert bound < evaluate(name, "paper_cycle", seeds=(0,))[0]["rmse"]
    assert bound > 0.005  # the cycle's steps are beyond the drive: a real floor


@slow
def test_a_shift_of_half_a_period_turns_the_motoring_window_into_a_brake():
    """The converter sees θ − δ: at δ = 30°, half the 60° period, every motoring window of the
    env's range acts in the falling-inductance half and brakes; the mirrored braking window then
    gives the only forward torque."""
    motoring = torque_envelope(speed_rpm=(100.0, 400.0), offset_deg=(0.0, 30.0), braking=False)
    both = torque_envelope(speed_rpm=(100.0, 400.0), offset_deg=(0.0, 30.0), braking=True)
    assert np.all(motoring.t_hi[0] > 1.0)
    # shifted, no motoring window beats coasting (0), and they brake hard
    assert np.all(motoring.t_hi[1] == 0.0) and np.all(motoring.t_lo[1] < -1.0)
    assert np.all(both.t_hi[1] > 0.1)
    np.testing.assert_array_equal(both.t_hi[0], motoring.t_hi[0])  # braking never motors here
    assert np.all(motoring.t_lo[0] == 0.0)  # unshifted, the least is no current: coasting


def test_bad_arguments_are_refused():
    envelope = Envelope(np.array(SPEEDS), np.array([0.0]), np.ones((1, 5)), -np.ones((1, 5)))
    with pytest.raises(ValueError, match="margin"):
        widen(envelope, -0.1)
    with pytest.raises(ValueError, match="offset_deg"):
        torque_envelope(offset_deg=(70.0,))
    with pytest.raises(ValueError, match="theta_on_step_deg"):
        torque_envelope(theta_on_step_deg=0.0)
    with pytest.raises(ValueError, match="speed_rpm"):
        torque_envelope(speed_rpm=(300.0, 100.0))
    with pytest.raises(ValueError, match="outside the envelope"):  # paper_braking shifts 30°
        tracking_bound(make_env(None, "paper_braking"), envelope)
    env = make_env(None, "paper_cycle")
    with pytest.raises(ValueError, match="resolution"):
        tracking_bound(env, envelope, resolution=0.0)
    with pytest.raises(ValueError, match="PATH_LIMIT"):
        tracking_bound(make_env(None, "udds"), envelope, path=True, resolution=1e-5)
