"""The event-driven integrator (``SimParams.integrator = 1``) against a fine fixed step, in the
plant, the env's Table-1 cycle and the steady-state sweeps; its settings' errors. The plant's
own tests run for both integrators (``tests/test_plant.py``, conftest's ``sim``)."""

import math

import numpy as np
import pytest

from agents.evaluate import make_env, make_policy, run_episode
from ev_srm_env.params import LossParams, PlantParams
from ev_srm_env.plant import Plant
from ev_srm_env.steady_state import sweep

DEG = math.pi / 180
V_TOP = 0.6
"""The paper cycle's top speed (m/s): the speed tolerance is 0.1 % of it."""


def _with(params, **sim):
    return params._replace(sim=params.sim._replace(**sim))


def _open_loop(params, tables, seconds=2.0, on=-5.0, off=25.0, i_ref=6.0):
    """From rest at θ_on/θ_off/i_ref for ``seconds`` in 5 ms calls: speeds at the calls' ends,
    the distance and the DC-link energy."""
    plant = Plant(params, tables)
    plant.reset()
    n = round(5e-3 / plant.dt)
    speeds, e_dc = [], 0.0
    for _ in range(round(seconds / 5e-3)):
        res, _ = plant.step(on * DEG, off * DEG, i_ref, n)
        speeds.append(plant.v)
        e_dc += res.e_dc
    return np.array(speeds), plant.state[4], e_dc


@pytest.mark.slow
@pytest.mark.parametrize(("on", "off"), [(-5.0, 25.0), (1.0, 16.0)])
def test_an_open_loop_run_matches_a_half_microsecond_fixed_step(params, tables, on, off):
    """2 s from rest at 6 A: the speed within 0.1 % of 0.6 m/s at every 5 ms, the distance and
    the DC-link energy within 0.05 % of the 0.5 µs fixed step's (issue 16's accuracy)."""
    ref = _open_loop(_with(params, dt=0.5e-6), tables, on=on, off=off)
    event = _open_loop(_with(params, integrator=1.0), tables, on=on, off=off)
    assert ref[0][-1] > 0.5
    assert np.max(np.abs(event[0] - ref[0])) < 1e-3 * V_TOP
    assert event[1] == pytest.approx(ref[1], rel=5e-4)
    assert event[2] == pytest.approx(ref[2], rel=5e-4)


@pytest.mark.slow
@pytest.mark.parametrize("policy", ["fixed", "lut"])
def test_the_table_1_cycle_matches_a_half_microsecond_fixed_step(params, policy):
    """The paper cycle under each of the paper's controllers through the env: the speed within
    0.1 % of 0.6 m/s at every control step, the distance and the DC-link energy within 0.05 %
    of the 0.5 µs fixed step's. The controller is built on the default env (its tables were
    built at dt = 2 µs) and drives both."""
    pol = make_policy(policy, make_env(policy, "paper_cycle"))
    runs = [run_episode(make_env(policy, "paper_cycle", params=p), pol, seed=0)
            for p in (_with(params, dt=0.5e-6), _with(params, integrator=1.0))]
    ref, event = runs
    assert np.max(np.abs(event["v"] - ref["v"])) < 1e-3 * V_TOP
    assert event["distance"][-1] == pytest.approx(ref["distance"][-1], rel=5e-4)
    assert event["e_dc"].sum() == pytest.approx(ref["e_dc"].sum(), rel=5e-4)


@pytest.mark.slow
def test_halving_the_longest_step_changes_little(params, tables):
    """The event-driven run at its default dt_max (200 µs) and at half of it: speeds within
    0.05 % of 0.6 m/s, energy within 0.05 %: the longest step is converged."""
    h = params.sim.dt_max
    assert h == 200e-6
    runs = [_open_loop(_with(params, integrator=1.0, dt_max=dt_max), tables, seconds=1.0)
            for dt_max in (h, h / 2)]
    assert np.max(np.abs(runs[0][0] - runs[1][0])) < 5e-4 * V_TOP
    assert runs[0][2] == pytest.approx(runs[1][2], rel=5e-4)


@pytest.mark.slow
def test_the_steady_state_sweep_agrees_with_a_fine_fixed_step(params, tables):
    """The look-up-table sweep at three speeds, two turn-on angles and two currents
    (θ_off = 25°) with the event-driven integrator against the 0.5 µs fixed step: mean torque
    within 1 %, RMS current within 0.5 % (the 2 µs fixed step is 1.2 % off at 400 rpm, −10°,
    2 A, where the current reaches the band at the window's start)."""
    fine, event = (sweep(Plant(p, tables), [100.0, 400.0, 800.0], [-10.0, 0.0], [2.0, 6.0], 25.0)
                   for p in (_with(params, dt=0.5e-6), _with(params, integrator=1.0)))
    assert np.all(np.abs(fine.torque) > 0.05)
    np.testing.assert_allclose(event.torque, fine.torque, rtol=0.01)
    np.testing.assert_allclose(event.i_rms, fine.i_rms, rtol=5e-3)


@pytest.mark.parametrize(("sim", "match"), [
    (dict(integrator=2.0), "SimParams.integrator"),
    (dict(integrator=0.5), "SimParams.integrator"),
    (dict(dt_max=1e-6), "SimParams.dt_max"),
    (dict(dt_max=2e-3), "SimParams.dt_max"),
    (dict(integrator=1.0, dt_max=1e-3), "SimParams.dt_max .* shaft mode"),
])
def test_bad_integrator_settings_are_refused_by_name(params, sim, match):
    with pytest.raises(ValueError, match=match):
        _with(params, **sim).check()


def test_iron_loss_with_the_event_driven_integrator_is_refused():
    params = PlantParams(losses=LossParams(g_fe=0.01))
    params.check()  # the fixed step has it
    with pytest.raises(ValueError, match=r"g_fe > 0 \(iron loss\) needs SimParams.integrator = 0"):
        _with(params, integrator=1.0).check()
