"""Phase faults (ev_srm_env.faults): what the physics says of an open, stuck-off or stuck-on phase,
as plant commands, scenario events and the ``fault`` randomisation."""

import math

import numpy as np
import pytest

from ev_srm_env.env import EVSRMEnv
from ev_srm_env.faults import PHASE_FAULTS, fault_kinds, fault_word
from ev_srm_env.kernels import layout as L
from ev_srm_env.plant import Plant
from ev_srm_env.reference import Scenario, make_scenario, random_scenario
from ev_srm_env.vector import EVSRMVectorEnv

DEG = math.pi / 180


PERIOD_SUB = 10_000  # sub-steps of one electrical period (60°) at 500 rpm


def _held(tables, params, faults, theta_off=16.0, i_ref=4.0):
    """Held speed 500 rpm (0.5 m/s with the paper's gear), one period to settle, then one whole
    period traced every sub-step: the plant, the result and the trace."""
    plant = Plant(params, tables)
    plant.reset(v=0.5)
    assert plant.params.motor.period / (plant.omega_m * plant.dt) == pytest.approx(PERIOD_SUB)
    kw = {"hold_speed": True, "faults": faults}
    plant.step(1 * DEG, theta_off * DEG, i_ref, PERIOD_SUB, **kw)
    res, tr = plant.step(1 * DEG, theta_off * DEG, i_ref, PERIOD_SUB, trace_every=1, **kw)
    return plant, res, tr


def _currents(plant, tr):
    return tr[:, L.TR_PHASE:L.TR_PHASE + plant.phases]


@pytest.mark.parametrize("kind", ["open", "stuck_off"])
def test_a_phase_that_cannot_be_switched_on_carries_no_current_and_the_others_go_on(
        sim, tables, kind):
    """An open phase, or one with a switch stuck off, never conducts from rest: its current and
    torque are zero, and the other three phases give 3/4 of the healthy torque at held speed
    (the phases are independent: no mutual coupling)."""
    plant, healthy, tr_ok = _held(tables, sim, 0)
    _, res, tr = _held(tables, sim, {1: kind})
    i, i_ok = _currents(plant, tr), _currents(plant, tr_ok)
    assert np.all(i[:, 1] == 0.0)
    for k in (0, 2, 3):
        assert i[:, k].max() == pytest.approx(i_ok[:, k].max(), rel=1e-9)
    assert res.t_e_mean == pytest.approx(0.75 * healthy.t_e_mean, rel=0.02)
    assert res.i_rms ** 2 == pytest.approx(0.75 * healthy.i_rms ** 2, rel=0.02)


def test_a_stuck_on_switch_leaves_a_current_into_the_generating_region(sim, tables):
    """With a switch stuck closed the phase cannot be driven down by −V_dc, only freewheel: its
    current outlives θ_off past the aligned position (30°) and brakes there. The torque turns
    negative within the period (it never does healthy), and the torque per copper loss falls
    more than fivefold (the circulating current heats the winding)."""
    plant, healthy, tr_ok = _held(tables, sim, 0)
    _, opened, _ = _held(tables, sim, {2: "open"})
    _, stuck, tr = _held(tables, sim, {2: "stuck_on"})
    m = plant.params.motor
    theta = np.mod(tr[:, L.TR_THETA] - 2 * m.stroke, m.period)  # phase 2's angle
    generating = (theta > 40 * DEG) & (theta < 58 * DEG)
    assert _currents(plant, tr_ok)[generating, 2].max() == 0.0  # healthy: demagnetised by then
    assert _currents(plant, tr)[generating, 2].max() > 1.0
    assert healthy.t_e_min > 0.0 > stuck.t_e_min
    assert opened.t_e_mean / opened.e_cu == pytest.approx(healthy.t_e_mean / healthy.e_cu, rel=0.02)
    assert stuck.t_e_mean / stuck.e_cu < 0.2 * healthy.t_e_mean / healthy.e_cu


def test_a_fault_in_mid_conduction(sim, tables):
    """A fault struck while the phase carries current: open returns it through the diodes at
    −V_dc within a millisecond or two, stuck off freewheels it at 0 V (a decay with L/R of
    several ms), so the open phase's current dies first."""
    ends = {}
    for kind in ("open", "stuck_off"):
        plant = Plant(sim, tables)
        plant.reset(v=0.0, theta=5 * DEG)  # phase 0 in its window, standing
        plant.step(-5 * DEG, 25 * DEG, 4.0, 600, hold_speed=True)
        assert plant.psi[0] > 0.0
        _, tr = plant.step(-5 * DEG, 25 * DEG, 4.0, 3000, hold_speed=True, trace_every=1,
                           faults={0: kind})
        zero = np.nonzero(tr[:, L.TR_PHASE] == 0.0)[0]
        ends[kind] = zero[0] if zero.size else tr.shape[0]
    assert ends["open"] < 1000 and ends["stuck_off"] == 3000


def test_fault_words_and_their_errors():
    word = fault_word({0: "open", 3: "stuck_on"}, 4)
    assert word == L.PHASE_OPEN + L.PHASE_STUCK_ON * 4 ** 3
    assert fault_kinds(word, 4) == {0: "open", 3: "stuck_on"}
    assert fault_word(word, 4) == word and fault_word({}, 4) == 0
    assert set(PHASE_FAULTS) == {"healthy", "open", "stuck_off", "stuck_on"}
    for bad, match in (({4: "open"}, "phase"), ({0: "shorted"}, "kind"), (4 ** 4, "word"),
                       ({True: "open"}, "phase")):
        with pytest.raises(ValueError, match=match):
            fault_word(bad, 4)
    assert fault_word(np.int64(word), 4) == word and fault_word({np.int64(3): "stuck_on"}) == \
        L.PHASE_STUCK_ON * 4 ** 3
    for bad in ("open", 1.0, False, None):
        with pytest.raises(TypeError):
            fault_word(bad, 4)
    with pytest.raises(ValueError, match="fault"):
        Plant().step(0.0, 15 * DEG, 1.0, 10, faults={7: "open"})
    with pytest.raises(TypeError):
        Plant().step(0.0, 15 * DEG, 1.0, 10, faults=False)


@pytest.mark.slow
def test_faults_as_scenario_events_in_the_env_and_the_batch():
    """A phase opens 0.5 s into a cruise: the env's info reports it from then on, the phase's
    flux is gone a few ms later and stays gone, the vehicle drives on; the batched env
    computes the same episode."""
    scenario = make_scenario("fault", 1.0, [0, 0.2, 1.0], [0, 0.3, 0.3],
                             faults=[(0.0, 0), (0.5, {1: "open"})])
    assert scenario.faults_at([0.49, 0.5]).tolist() == [0.0, float(fault_word({1: "open"}))]
    env = EVSRMEnv(scenario)
    batch = EVSRMVectorEnv(1, scenario=scenario)
    obs, info = env.reset(seed=0)
    obs_b, _ = batch.reset(seed=0)
    assert info["phase_faults"] == 0
    action = np.array([0.4, 0.6])
    psi_after = []
    for step in range(200):
        obs, _, term, trunc, info = env.step(action)
        obs_b, _, _, _, info_b = batch.step(action[None])
        np.testing.assert_array_equal(obs, obs_b[0])
        assert info["phase_faults"] == (fault_word({1: "open"}) if step >= 100 else 0)
        assert info_b["phase_faults"][0] == info["phase_faults"]
        if step >= 102:
            psi_after.append(env.plant.psi[1])
        assert not term
    assert max(psi_after) == 0.0 and env.plant.psi[[0, 2, 3]].max() > 0.0
    assert info["v"] > 0.2
    with pytest.raises(ValueError, match="phase beyond"):
        EVSRMEnv(make_scenario("x", 1.0, [0, 1], [0, 0.1], faults=[(0.0, 0), (0.5, 4 ** 5)]))


def test_bad_fault_events_are_refused():
    for faults, match in (([(0.5, 0)], "start at 0"), ([(0, 0), (0, 1)], "increase"),
                          ([(0, 0), (1, {0: "gone"})], "kind"), ("open", "pairs"),
                          ([(0, 0, 1)], "pairs"), ([(-1.0, 0)], "fault time"),
                          ([(0, 0), (1, 2.5)], "integer")):
        with pytest.raises(ValueError, match=match):
            make_scenario("x", 2.0, [0, 2], [0, 0.1], faults=faults)
    # a Scenario built by hand without faults shares one read-only default: no write leaks
    plain = make_scenario("x", 2.0, [0, 2], [0, 0.1])._replace(fault_t=Scenario._field_defaults[
        "fault_t"], fault=Scenario._field_defaults["fault"])
    with pytest.raises(ValueError, match="read-only"):
        plain.fault[0] = 1.0


def test_the_fault_randomisation():
    """``fault`` fails one phase, for good, in about half the profiles, at a time in the
    middle 80 %; the rest of each profile is what it is without the switch."""
    faulted = 0
    for seed in range(60):
        plain = random_scenario(np.random.default_rng(seed), 10.0, randomize=("load", "shift"))
        s = random_scenario(np.random.default_rng(seed), 10.0,
                            randomize=("load", "shift", "fault"), phases=3)
        for a, b in zip(plain[:-2], s[:-2], strict=True):
            assert np.array_equal(a, b) if isinstance(a, np.ndarray) else a == b
        assert not plain.faulted
        if s.faulted:
            faulted += 1
            assert s.fault_t.size == 2 and 1.0 <= s.fault_t[1] <= 9.0
            assert len(fault_kinds(int(s.fault[1]), 3)) == 1 and s.fault[1] < 4 ** 3
    assert 18 <= faulted <= 42
    with pytest.raises(ValueError, match="phases"):
        random_scenario(np.random.default_rng(0), 10.0, phases=1)
    with pytest.raises(ValueError, match="phases"):  # a fault word holds 16 phases
        random_scenario(np.random.default_rng(0), 10.0, randomize=("fault",), phases=20)
    assert not random_scenario(np.random.default_rng(0), 10.0, phases=20).faulted
    env = EVSRMEnv(randomize=("fault",), episode_s=5.0)
    kinds = set()
    for seed in range(12):
        env.reset(seed=seed)
        kinds |= set(fault_kinds(int(env.scenario.fault[-1]), 4).values())
    assert kinds  # some episodes are faulted
