import math

import numpy as np
import pytest
from reference_plant import ReferencePlant

from ev_srm_env.kernels import layout as L
from ev_srm_env.params import get_preset
from ev_srm_env.plant import Plant

DEG = math.pi / 180


@pytest.fixture()
def plant(sim, tables):
    """A plant of the default preset with each integrator (conftest's ``sim``)."""
    return Plant(sim, tables)


def _run(plant, seconds, theta_on, theta_off, i_ref, period=2500, **kw):
    """Run ``seconds`` in control periods; returns the summed energies and the last result."""
    totals = dict.fromkeys(("e_dc", "e_cu", "e_em", "e_loss", "e_grade", "overflow"), 0.0)
    for _ in range(round(seconds / (period * plant.dt))):
        res, _ = plant.step(theta_on, theta_off, i_ref, period, **kw)
        for name in totals:
            totals[name] += getattr(res, name)
    return totals, res


def test_parity_with_the_independent_reference(params, plant):
    """Compiled plant (tables, multi-rate mechanics) against the reference (Newton solve of the
    analytic magnetics, single-rate Euler) over four 2.5 ms control periods from 0.3 m/s.

    Tolerances: the tables' interpolation error (< 0.1 % of the current) shifts the hysteresis
    switching instants by a sub-step now and then, so chopping patterns drift apart; quantities
    averaged over a period agree to about a percent, the speeds to much better.
    """
    ref = ReferencePlant(params)
    plant.reset(v=0.3)
    ref.v, ref.omega_m = 0.3, plant.omega_m
    v0 = plant.v
    for _ in range(4):
        res, _ = plant.step(-5 * DEG, 25 * DEG, 5.0, 1250)
        t_ref = ref.run(-5 * DEG, 25 * DEG, 5.0, 1250)
        assert res.t_e_mean == pytest.approx(t_ref, rel=0.02)
    assert plant.v - v0 == pytest.approx(ref.v - v0, rel=0.01)
    assert plant.omega_m == pytest.approx(ref.omega_m, rel=1e-3)
    assert plant.state[L.X_DIST] == pytest.approx(ref.dist, rel=1e-3)
    assert plant.psi == pytest.approx(np.array(ref.psi), abs=0.01 * params.motor.psi_m)


@pytest.mark.slow
def test_energy_balance_over_one_second(plant):
    """DC-link energy = copper loss + electromagnetic work + Δ magnetic energy, and
    electromagnetic work = mechanical losses + work against gravity + Δ kinetic and elastic energy,
    both within 0.5 %, on a climb with an extra load."""
    plant.reset()
    before = plant.energy()
    totals, _ = _run(plant, 1.0, -5 * DEG, 25 * DEG, 6.0, grade=0.02, f_load=10.0)
    after = plant.energy()
    d_magnetic = after.magnetic - before.magnetic
    d_mech = (after.kinetic + after.elastic) - (before.kinetic + before.elastic)
    assert totals["e_dc"] > 50.0 and totals["overflow"] == 0
    assert totals["e_cu"] + totals["e_em"] + d_magnetic == pytest.approx(totals["e_dc"], rel=5e-3)
    assert totals["e_loss"] + totals["e_grade"] + d_mech == pytest.approx(totals["e_em"], rel=5e-3)
    assert totals["e_grade"] > 0.0


@pytest.mark.slow
def test_coast_down_matches_an_independent_integration_of_eq6(params, plant):
    """No excitation from 0.6 m/s against RK4 of eq 6 with the drivetrain taken rigid: motor
    inertia and motor and coupling drag referred to the wheel."""
    m, d, v = params.motor, params.drivetrain, params.vehicle
    gr2 = (d.gear_ratio / v.r_wheel) ** 2
    mass_eq = v.k_m * v.mass + m.j_m * gr2
    aero = 0.5 * v.rho_air * v.c_d * v.a_f

    def accel(speed):
        viscous = (v.b_a / v.r_wheel ** 2 + (m.b_m + d.k_coupling) * gr2) * speed
        rolling = v.mass * v.g * (v.c_0 + v.c_1 * speed ** 2)
        return -(viscous + rolling + aero * speed ** 2) / mass_eq

    plant.reset(v=0.6)
    speed, h = 0.6, 1e-4
    for _ in range(4):
        for _ in range(int(0.5 / h)):
            k1 = accel(speed)
            k2 = accel(speed + 0.5 * h * k1)
            k3 = accel(speed + 0.5 * h * k2)
            k4 = accel(speed + h * k3)
            speed += h * (k1 + 2 * k2 + 2 * k3 + k4) / 6
        _run(plant, 0.5, 1 * DEG, 16 * DEG, 0.0)
        assert plant.v == pytest.approx(speed, rel=5e-3)
    assert 0.0 < plant.v < 0.6


@pytest.mark.slow
def test_stopped_vehicle_stays_stopped_and_never_creeps_backwards(plant):
    plant.reset(v=0.3)
    _run(plant, 3.0, 1 * DEG, 16 * DEG, 0.0)
    assert plant.v == 0.0
    dist = plant.state[L.X_DIST]
    # sampled at every mechanical step (5 sub-steps): no chatter around zero
    res, trace = plant.step(1 * DEG, 16 * DEG, 0.0, 50000, trace_every=5)
    assert np.all(trace[:, L.TR_V] == 0.0) and res.distance == 0.0
    assert plant.state[L.X_DIST] == dist > 0.0


@pytest.mark.slow
def test_grade_can_drive_a_stopped_vehicle_backwards(params, plant):
    c_0 = params.vehicle.c_0
    plant.reset()
    _run(plant, 0.05, 1 * DEG, 16 * DEG, 0.0, grade=0.5 * c_0)  # let the shaft settle
    res, trace = plant.step(1 * DEG, 16 * DEG, 0.0, 50000, grade=0.5 * c_0, trace_every=5)
    assert np.all(trace[:, L.TR_V] == 0.0) and res.distance == 0.0  # held by rolling resistance
    _run(plant, 0.2, 1 * DEG, 16 * DEG, 0.0, grade=3 * c_0)   # steeper than it can hold
    assert plant.v < 0.0


def _window_mask(trace, theta_on, theta_off, period, k=0, stroke=0.0, offset=0.0):
    seen = np.mod(trace[:, L.TR_THETA] - k * stroke + offset - theta_on, period)
    return seen < theta_off - theta_on


def _chopping_intervals(trace, params, k, theta_on, theta_off, i_ref):
    """Samples of phase k from its first reach of the upper band in each window to the window's
    end, and that phase's current and voltage there."""
    m, conv = params.motor, params.converter
    q = int(m.phases)
    inside = _window_mask(trace, theta_on, theta_off, m.period, k, m.stroke)
    i_k = trace[:, L.TR_PHASE + k]
    upper = i_k >= i_ref + 0.5 * conv.band - 1e-3  # the event-driven integrator stops at the edge
    chopping = np.zeros_like(inside)
    edges = np.flatnonzero(np.diff(np.concatenate([[0], inside.astype(int), [0]])))
    for start, end in zip(edges[::2], edges[1::2], strict=True):
        first = np.flatnonzero(upper[start:end])
        if first.size:
            chopping[start + first[0]:end] = True
    return i_k[chopping], trace[chopping, L.TR_PHASE + q + k]


@pytest.mark.parametrize("speed", [0.05, 0.3])
def test_current_stays_in_the_band_while_chopping(params, plant, speed):
    """Once the current reaches the band it stays below the band's upper edge; it leaves through
    the lower edge only with +V_dc applied: at 0.3 m/s the back-EMF of the rising inductance
    exceeds the 24 V bus mid-stroke (the voltage limit of the calibration), at 0.05 m/s never.
    The fixed step overshoots the edges by up to one sub-step's change of current; the
    event-driven integrator, which locates the crossings, by less than a milliamp."""
    conv = params.converter
    i_ref, on, off = 3.0, -5 * DEG, 25 * DEG
    plant.reset(v=speed)
    _, trace = plant.step(on, off, i_ref, 40000, trace_every=1)
    assert np.all(np.isfinite(trace))
    step = conv.u_dc * plant.dt / params.motor.l_sat  # largest current change in one sub-step
    if plant.params.sim.integrator == 1.0:
        step = 1e-3
    below = []
    for k in range(plant.phases):
        i_k, u_k = _chopping_intervals(trace, params, k, on, off, i_ref)
        assert i_k.size > 500
        assert np.all(i_k <= i_ref + 0.5 * conv.band + step)
        low = i_k < i_ref - 0.5 * conv.band - step
        assert np.all(u_k[low] == conv.u_dc)
        below.append(np.mean(low))
    if speed < 0.1:
        assert max(below) == 0.0
    else:
        assert min(below) > 0.1


def test_commands_out_of_range_are_rejected_by_name(plant):
    cases = [
        (dict(theta_on=float("nan")), "theta_on"),
        (dict(i_ref=6.5), "i_ref"),
        (dict(i_ref=-0.1), "i_ref"),
        (dict(theta_off=-10 * DEG), "theta_off"),
        (dict(theta_off=70 * DEG), "theta_off"),
        (dict(f_load=-1.0), "f_load"),
        (dict(grade=2.0), "grade"),
        (dict(offset=float("inf")), "offset"),
        (dict(offset=1e20), "offset"),
        (dict(theta_on=1e20, theta_off=1e20 + 0.2), "theta_on"),
    ]
    for kw, name in cases:
        args = dict(theta_on=1 * DEG, theta_off=16 * DEG, i_ref=3.0)
        args.update(kw)
        with pytest.raises(ValueError, match=name):
            plant.step(args.pop("theta_on"), args.pop("theta_off"), args.pop("i_ref"), 10, **args)
    with pytest.raises(ValueError, match="n_sub"):
        plant.step(1 * DEG, 16 * DEG, 3.0, 0)
    with pytest.raises(ValueError, match="trace_every"):
        plant.step(1 * DEG, 16 * DEG, 3.0, 10, trace_every=-2)
    with pytest.raises(ValueError, match="finite"):
        plant.reset(v=float("nan"))


@pytest.mark.parametrize("soft", [0.0, 1.0])
def test_soft_chopping_freewheels_and_hard_chopping_reverses(params, tables, soft):
    p = params._replace(converter=params.converter._replace(soft_chopping=soft))
    plant = Plant(p, tables)
    plant.reset(v=0.1)
    _, trace = plant.step(-5 * DEG, 25 * DEG, 3.0, 20000, trace_every=1)
    inside = _window_mask(trace, -5 * DEG, 25 * DEG, p.motor.period)
    u_in = trace[inside, L.TR_PHASE + plant.phases]
    u_dc = p.converter.u_dc
    assert np.any(u_in == u_dc)
    if soft:
        assert np.any(u_in == 0.0) and not np.any(u_in == -u_dc)
    else:
        assert np.any(u_in == -u_dc) and not np.any(u_in == 0.0)
    # after θ_off both modes demagnetise at −V_dc while current flows (diodes), then rest at 0 V
    i_out = trace[~inside, L.TR_PHASE]
    u_out = trace[~inside, L.TR_PHASE + plant.phases]
    assert np.any(i_out > 0) and np.all(u_out[i_out > 0] == -u_dc)
    assert np.all(u_out[i_out == 0] == 0.0)


def _first_turn_on_angle(trace, k, stroke, period, phases):
    """True angle of phase k at its first switch-on from idle (0 V, no current) to +V_dc."""
    u = trace[:, L.TR_PHASE + phases + k]
    on = np.flatnonzero((u[1:] > 0) & (u[:-1] == 0))[0] + 1
    return np.mod(trace[on, L.TR_THETA] - k * stroke, period)


def test_phases_are_displaced_by_the_stroke_and_the_offset_delays_excitation(params, plant):
    m = params.motor
    for offset in (0.0, 10 * DEG):
        plant.reset(v=0.2, theta=20 * DEG)
        _, trace = plant.step(1 * DEG, 16 * DEG, 3.0, 40000, offset=offset, trace_every=1)
        dtheta = np.max(np.abs(np.diff(trace[:, L.TR_THETA]))[:100])
        for k in range(plant.phases):
            angle = _first_turn_on_angle(trace, k, m.stroke, m.period, plant.phases)
            # the shift delays the excitation: each phase switches on at θ_on + offset of its
            # own (true) angle
            expected = np.mod(1 * DEG + offset, m.period)
            assert abs(angle - expected) <= 2 * dtheta


@pytest.mark.parametrize("v", [0.3, -0.3])
@pytest.mark.parametrize("offset_deg", [0.0, 7.3])
def test_an_idle_phase_switches_on_at_the_first_sub_step_inside_its_window(params, plant, v,
                                                                           offset_deg):
    """The kernel skips a phase with no flux for whole mechanical blocks while its window is
    out of reach; the skip must never delay the turn-on: at either direction of rotation a
    phase switches on at the first sub-step whose angle (as the converter sees it) lies in
    [θ_on, θ_off), forwards at θ_on, backwards at θ_off."""
    m = params.motor
    on, off, offset = 2 * DEG, 17 * DEG, offset_deg * DEG
    plant.reset(v=v, theta=11 * DEG)
    _, trace = plant.step(on, off, 3.0, 80000, offset=offset, hold_speed=True, trace_every=1)
    q = plant.phases
    step = abs(trace[1, L.TR_THETA] - trace[0, L.TR_THETA])
    assert 0 < step < 1e-3
    u_dc = params.converter.u_dc
    for k in range(q):
        u = trace[:, L.TR_PHASE + q + k]
        i = trace[:, L.TR_PHASE + k]
        starts = np.flatnonzero((u[1:] == u_dc) & (u[:-1] == 0.0) & (i[:-1] == 0.0)) + 1
        assert starts.size >= 2  # the run covers several strokes of every phase
        seen = np.mod(trace[starts, L.TR_THETA] - k * m.stroke - offset, m.period)
        if v > 0:
            assert np.all((seen >= on - 1e-9) & (seen < on + step + 1e-9))
        else:
            assert np.all((seen < off + 1e-9) & (seen >= off - step - 1e-9))


def test_offset_moves_only_the_window_not_the_magnetics(plant):
    """Angles θ_on − δ, θ_off − δ seen through a delay δ excite the true window θ_on, θ_off: the
    torque is the same. Shifting the magnetics too would change it."""
    torques = []
    for delta in (0.0, 12 * DEG):
        plant.reset(v=0.2)
        res, _ = plant.step(1 * DEG - delta, 16 * DEG - delta, 4.0, 20000, offset=delta,
                            hold_speed=True)
        torques.append(res.t_e_mean)
    assert torques[0] > 0.5
    assert torques[1] == pytest.approx(torques[0], rel=1e-6)


def test_zero_current_reference_excites_nothing(plant):
    plant.reset(v=0.2)
    res, _ = plant.step(-5 * DEG, 25 * DEG, 0.0, 20000)
    assert res.e_dc == 0.0 and res.i_peak == 0.0 and np.all(plant.psi == 0.0)


@pytest.mark.slow
def test_exciting_the_falling_inductance_half_brakes_and_regenerates(plant):
    plant.reset(v=0.5)
    res, _ = plant.step(31 * DEG, 50 * DEG, 4.0, 25000)
    assert res.t_e_mean < -0.3
    assert res.e_dc < 0.0  # energy returned to the DC link
    assert plant.v < 0.5


@pytest.mark.slow
def test_halving_dt_changes_a_two_second_run_by_under_half_a_percent(params, tables):
    finals = []
    for dt in (params.sim.dt, 0.5 * params.sim.dt):
        plant = Plant(params._replace(sim=params.sim._replace(dt=dt)), tables)
        _run(plant, 2.0, 1 * DEG, 16 * DEG, 6.0, period=round(5e-3 / dt))
        finals.append(plant.v)
    assert finals[0] > 0.3
    assert finals[1] == pytest.approx(finals[0], rel=5e-3)


@pytest.mark.slow
@pytest.mark.parametrize("name", ["srm_6_4_3ph", "srm_12_8_3ph"])
def test_other_topologies_accelerate(name):
    p = get_preset(name)
    plant = Plant(p)
    half = p.motor.theta_aligned
    _run(plant, 0.3, 0.05 * half, 0.8 * half, 5.0)
    assert plant.v > 0.05


def test_held_speed_keeps_the_mechanics_and_balances_the_electrical_energy(plant):
    """Dynamometer test: speeds do not change; DC-link energy = copper loss + work delivered to
    the dynamometer + Δ magnetic energy."""
    plant.reset(v=0.2)
    omega, before = plant.omega_m, plant.energy()
    res, _ = plant.step(-5 * DEG, 25 * DEG, 4.0, 20000, hold_speed=True)
    assert plant.v == 0.2 and plant.omega_m == omega
    assert res.e_em > 0.0 and res.e_loss == 0.0
    d_magnetic = plant.energy().magnetic - before.magnetic
    assert res.e_cu + res.e_em + d_magnetic == pytest.approx(res.e_dc, rel=5e-3)
    assert plant.time == pytest.approx(20000 * plant.dt)


def test_malformed_tables_are_rejected(params, tables):
    with pytest.raises(ValueError, match="torque"):
        Plant(params, tables._replace(torque=np.ascontiguousarray(tables.torque[:20])))
    bad = tables.current.copy()
    bad[5, 5] = np.nan
    with pytest.raises(ValueError, match="non-finite"):
        Plant(params, tables._replace(current=bad))
    with pytest.raises(ValueError, match="period"):
        Plant(get_preset("srm_6_4_3ph"), tables)


@pytest.mark.filterwarnings("ignore::RuntimeWarning")  # the blow-up, run as plain Python
def test_a_numerical_blow_up_raises_instead_of_returning_nan(plant):
    plant.reset(v=0.3)
    plant.p[L.P_J_M] = 1e-12  # absurd inertia behind the validation's back
    with pytest.raises(FloatingPointError, match="non-finite"):
        for _ in range(10):
            plant.step(1 * DEG, 16 * DEG, 6.0, 2500)


@pytest.mark.slow
def test_undamped_shaft_keeps_its_energy_bounded(params, tables):
    """Semi-implicit Euler keeps a lossless shaft oscillation bounded (explicit Euler grew its
    energy 31-fold in 2 s): with no excitation the stored energy can only decay."""
    p = params._replace(drivetrain=params.drivetrain._replace(d_sh=0.0))
    plant = Plant(p, tables)
    plant.reset()
    plant.state[L.X_TWIST] = 1e-3
    e0 = plant.energy()
    _run(plant, 2.0, 1 * DEG, 16 * DEG, 0.0)
    e1 = plant.energy()
    assert e1.kinetic + e1.elastic <= e0.kinetic + e0.elastic


def test_splitting_a_run_into_calls_changes_nothing(plant):
    """With n_sub a multiple of mech_every, one call of 5000 sub-steps and ten of 500 give the
    same trajectory, bit for bit (the kernel docstring's promise to the env); the clock, which
    each call advances by n_sub·dt, agrees to rounding."""
    plant.reset(v=0.2)
    plant.step(-5 * DEG, 25 * DEG, 5.0, 5000)
    whole = plant.state.copy()
    plant.reset(v=0.2)
    for _ in range(10):
        plant.step(-5 * DEG, 25 * DEG, 5.0, 500)
    physical = np.arange(whole.size) != L.X_TIME
    assert np.array_equal(plant.state[physical], whole[physical])
    assert plant.time == pytest.approx(whole[L.X_TIME], rel=1e-14)


def test_plant_pickles_and_copies_with_its_state(plant):
    import copy
    import pickle

    plant.reset(v=0.3)
    plant.step(1 * DEG, 16 * DEG, 4.0, 1000)
    for clone in (lambda p: pickle.loads(pickle.dumps(p)), copy.deepcopy):
        twin = clone(plant)
        assert np.array_equal(twin.state, plant.state) and twin.state is not plant.state
        a, _ = twin.step(1 * DEG, 16 * DEG, 4.0, 1000)
        b, _ = plant.step(1 * DEG, 16 * DEG, 4.0, 1000)
        assert a == b
