import math

import numpy as np
import pytest

from ev_srm_env import magnetics as M
from ev_srm_env.plant import Plant
from ev_srm_env.steady_state import sweep

DEG = math.pi / 180


@pytest.fixture()
def plant(params, tables):
    return Plant(params, tables)


def test_a_sweep_point_is_the_held_speed_plant_over_whole_periods(plant):
    res = sweep(plant, [300.0], [-5.0], [4.0], 25.0)
    omega = 300 * 2 * math.pi / 60
    m_every = int(plant.params.sim.mech_every)
    n = math.ceil(plant.params.motor.period / (omega * plant.dt) / m_every) * m_every
    plant.reset(v=omega * plant.params.vehicle.r_wheel / plant.params.drivetrain.gear_ratio)
    plant.step(-5 * DEG, 25 * DEG, 4.0, n, hold_speed=True)
    one, _ = plant.step(-5 * DEG, 25 * DEG, 4.0, n, hold_speed=True)
    assert res.torque[0, 0, 0] == one.t_e_mean
    assert res.i_rms[0, 0, 0] == one.i_rms


@pytest.mark.slow
def test_low_speed_torque_is_the_coenergy_loop_of_a_flat_current(params, plant):
    """At low speed the current is flat at i_ref across the window, so the mean torque is
    q·[W'(θ_off, i) − W'(θ_on, i)]/period (∫T dθ at constant current), within a few percent
    for the current's rise and tail."""
    m = params.motor
    res = sweep(plant, [20.0], [2.0], [4.0], 20.0)
    loop = m.phases * (M.coenergy(20 * DEG, 4.0, m) - M.coenergy(2 * DEG, 4.0, m)) / m.period
    assert res.torque[0, 0, 0] == pytest.approx(float(loop), rel=0.02)
    # one settling period is periodic steady state: two give the same answer
    again = sweep(plant, [20.0], [2.0], [4.0], 20.0, periods_settle=2, periods_measure=2)
    assert again.torque[0, 0, 0] == pytest.approx(res.torque[0, 0, 0], rel=1e-9)


def test_sweep_shapes_physics_and_bad_grids(plant):
    res = sweep(plant, [100.0, 500.0], [-5.0, 1.0], [2.0, 6.0], 25.0)
    assert res.torque.shape == (2, 2, 2)
    # more current never less torque; strictly more at low speed, while at 500 rpm with a 1°
    # turn-on the current cannot even reach 2 A (voltage-limited), so the two are equal
    assert np.all(res.torque[:, :, 1] >= res.torque[:, :, 0])
    assert np.all(res.torque[0, :, 1] > 2 * res.torque[0, :, 0])
    assert res.torque[1, 1, 1] == res.torque[1, 1, 0]
    # at 500 rpm the advanced turn-on gives more torque than 1° (the voltage limit)
    assert res.torque[1, 0, 1] > 1.2 * res.torque[1, 1, 1]
    with pytest.raises(ValueError, match="speed_rpm"):
        sweep(plant, [0.0], [1.0], [2.0], 16.0)
    with pytest.raises(ValueError, match="theta_off"):
        sweep(plant, [100.0], [1.0], [2.0], 80.0)
    with pytest.raises(ValueError, match="i_ref"):
        sweep(plant, [100.0], [1.0], [7.0], 16.0)


@pytest.mark.slow
def test_the_braking_sweep_is_the_tables_braking_window_and_a_shorter_one_brakes_on_less():
    """:func:`braking_sweep` at θ_on = 1° is the shipped tables' braking sweep [35°, 59°); at
    400 rpm a braking torque of 0.5 N·m takes at least 10 % less i_rms² in a shorter mirrored
    window (a larger θ_on: the current stops before the inductance has fallen, where a braking
    ampere gives less torque)."""
    from ev_srm_env.params import paper_1hp_8_6
    from ev_srm_env.steady_state import (
        DEFAULT_THETA_ON_DEG,
        braking_sweep,
        braking_table,
        load_control_tables,
    )

    bench = Plant(paper_1hp_8_6())
    shipped = load_control_tables(plant=bench).proposed_brake
    mine = braking_sweep(bench, shipped.speed_rpm, [1.0], shipped.i_ref)
    for field in ("torque", "i_rms", "i_peak"):
        np.testing.assert_allclose(getattr(mine, field), getattr(shipped, field), rtol=1e-9,
                                   atol=1e-12)
    res = braking_sweep(bench, [400.0], DEFAULT_THETA_ON_DEG, shipped.i_ref)
    assert res.theta_on_deg.tolist() == list(DEFAULT_THETA_ON_DEG)
    assert np.all(res.torque[:, DEFAULT_THETA_ON_DEG.index(1.0):] <= 0)  # windows up to 59°
    best = braking_table(res, [0.0, 0.5])
    own = braking_table(braking_sweep(bench, [400.0], [1.0], shipped.i_ref), [0.0, 0.5])
    assert best.torque[0, 1] == pytest.approx(0.5) == own.torque[0, 1]
    assert best.theta_on_deg[0, 1] > 1.0
    assert best.i_rms[0, 1] ** 2 < 0.9 * own.i_rms[0, 1] ** 2
    with pytest.raises(ValueError, match="theta_on_deg"):
        braking_sweep(bench, [400.0], [], shipped.i_ref)
    with pytest.raises(ValueError, match="theta_off_deg"):
        braking_sweep(bench, [400.0], [-40.0], shipped.i_ref)
