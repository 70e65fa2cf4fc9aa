"""The torque interface (``action_mode="torque"``), EVSRM-v1's and v2's observations, the
feed-forward baseline, and the copper-loss multiplier."""

import math

import gymnasium as gym
import numpy as np
import pytest

import ev_srm_env  # noqa: F401
from agents.baselines import LookupTablePolicy, TwoDofPolicy
from agents.evaluate import evaluate, make_env, run_episode, sign_changes
from ev_srm_env.env import EVSRMEnv
from ev_srm_env.reference import from_arrays
from ev_srm_env.steady_state import braking_table, load_control_tables

TORQUE = {"action_mode": "torque", "braking": True}


def _numpy_command(table, brake, rpm, torque):
    """An independent NumPy serve of one torque command (N·m) at ``rpm``: limits, then
    bilinear interpolation by np.interp along both axes."""
    top = np.interp(rpm, table.speed_rpm, table.torque[:, -1])
    bottom = -np.interp(rpm, brake.speed_rpm, brake.torque[:, -1])
    t = min(max(torque, bottom), top)
    src = brake if t < 0 else table

    def at(values):
        fs = np.interp(rpm, src.speed_rpm, np.arange(src.speed_rpm.size))
        fk = np.interp(abs(t), src.torque_cmd, np.arange(src.torque_cmd.size))
        s0 = min(int(fs), src.speed_rpm.size - 2)
        k0 = min(int(fk), src.torque_cmd.size - 2)
        ws, wk = fs - s0, fk - k0
        return ((1 - ws) * ((1 - wk) * values[s0, k0] + wk * values[s0, k0 + 1])
                + ws * ((1 - wk) * values[s0 + 1, k0] + wk * values[s0 + 1, k0 + 1]))

    return (1.0, -at(brake.i_ref)) if t < 0 else (at(table.theta_on_deg), at(table.i_ref))


def test_the_compiled_servo_serves_the_look_up_table():
    tables = load_control_tables()
    brake = braking_table(tables.proposed_brake, tables.lut.torque_cmd)
    env = EVSRMEnv(scenario="paper_cycle", **TORQUE)
    rng = np.random.default_rng(0)
    for _ in range(300):
        rpm, torque = rng.uniform(0, 900), rng.uniform(-5, 5)
        env.plant.state[1] = rpm * math.pi / 30  # X_OMEGA: the servo reads the motor speed
        action = env.torque_to_action(torque)  # float32: serve what it holds
        phys = env.action_to_physical(action)
        on, i_ref = _numpy_command(tables.lut, brake, rpm, float(action[0]) * env.t_cmd_max)
        assert phys.theta_on_deg == pytest.approx(on, abs=1e-9)
        assert phys.i_ref == pytest.approx(i_ref, abs=1e-9)
        assert phys.theta_off_deg == 25.0


def test_without_braking_a_negative_torque_coasts():
    env = EVSRMEnv(scenario="paper_cycle", action_mode="torque")
    assert env.action_to_physical([-1.0]).i_ref == 0.0


@pytest.mark.slow
def test_the_lut_controller_drives_the_same_through_the_torque_interface():
    """The look-up-table controller sends its torque command to a torque-mode env, which
    serves it from the same tables: the same drive as θ_on and i_ref sent directly, up to the
    float32 rounding of the actions."""
    direct, _ = evaluate("lut", "paper_cycle", seeds=(0,))
    env = make_env("lut", "paper_cycle", action_mode="torque")
    record = run_episode(env, LookupTablePolicy(env), seed=0)
    assert record["time"].size == 2400 and not record["fault"]
    from agents.evaluate import episode_metrics

    served = episode_metrics(record)
    assert served["rmse"] == pytest.approx(direct["rmse"], rel=0.02)
    assert served["e_cu"] == pytest.approx(direct["e_cu"], rel=0.02)
    # the torque commanded is in info, within the tables' reach
    assert np.all(np.abs(record["t_e_mean"]) < 5.0)


@pytest.mark.slow
def test_torque_mode_passes_both_checkers():
    from gymnasium.utils.env_checker import check_env
    from stable_baselines3.common.env_checker import check_env as sb3_check

    env = gym.make("EVSRM-v1", scenario="paper_cycle", **TORQUE).unwrapped
    check_env(env, skip_render_check=True)
    sb3_check(env, warn=True)
    assert env.action_space.shape == (1,) and env.observation_space.shape == (15,)
    assert env.obs_fields[-1] == "prev_t_cmd"


def test_torque_mode_refuses_what_it_cannot_serve(params, tables):
    with pytest.raises(ValueError, match="theta_off_deg"):
        EVSRMEnv(params=params, tables=tables, theta_off_deg=20.0, **TORQUE)
    with pytest.raises(ValueError, match="control_tables serve"):
        EVSRMEnv(params=params, tables=tables, control_tables=load_control_tables())
    with pytest.raises(ValueError, match="another motor"):
        EVSRMEnv(params=params._replace(converter=params.converter._replace(u_dc=30.0)),
                 **TORQUE)
    with pytest.raises(ValueError, match="θ_on span"):
        EVSRMEnv(params=params, tables=tables, theta_on_range_deg=(-5.0, 10.0), **TORQUE)
    env = EVSRMEnv(params=params, tables=tables, **TORQUE)
    with pytest.raises(ValueError, match="torque_to_action"):
        env.physical_to_action(0.0, 3.0)
    with pytest.raises(ValueError, match="finite"):
        env.torque_to_action(math.nan)
    with pytest.raises(ValueError, match="needs action_mode"):
        EVSRMEnv(params=params, tables=tables).torque_to_action(1.0)
    with pytest.raises(ValueError, match="obs_version"):
        EVSRMEnv(params=params, tables=tables, obs_version=3)
    np.testing.assert_allclose(env.torque_to_action([env.t_cmd_max, -10.0]), [[1.0], [-1.0]])


@pytest.mark.slow
def test_v2_observes_the_measured_rotor_angle_within_a_stroke_and_otherwise_v1(params, tables):
    """angle_sin, angle_cos = sin, cos of 2π·(θ − offset)/stroke, θ the plant's rotor angle and
    offset the angle shift in force (paper_braking's 20° and 30° events); every other field as
    v1's on the same seed and actions."""
    kw = dict(scenario="paper_braking", params=params, tables=tables, torque_feedforward=True,
              torque_kp=47.2, **TORQUE)
    v1, v2 = EVSRMEnv(obs_version=1, **kw), EVSRMEnv(obs_version=2, **kw)
    assert v2.obs_fields == v1.obs_fields[:14] + ("angle_sin", "angle_cos") + v1.obs_fields[14:]
    stroke = params.motor.stroke
    o1, _ = v1.reset(seed=4)
    o2, _ = v2.reset(seed=4)
    offsets = set()
    for k in range(2480):  # 12.4 s: through the 20° shift (10–12 s) into the 30° one
        phase = 2 * math.pi * (v2.plant.state[0] - v2._schedule[v2._row, 5]) / stroke
        assert o2[14] == pytest.approx(math.sin(phase), abs=1e-6)
        assert o2[15] == pytest.approx(math.cos(phase), abs=1e-6)
        np.testing.assert_array_equal(np.delete(o2, [14, 15]), o1)
        a = np.array([0.1 if k % 40 < 30 else -0.1], dtype=np.float32)
        o1, *_ = v1.step(a)
        o2, _, _, _, info = v2.step(a)
        offsets.add(round(info["offset_deg"], 6))
    assert offsets == {0.0, 20.0, 30.0}


@pytest.mark.slow
def test_v1_observes_the_reference_acceleration_and_the_error_integral(params, tables):
    """On a ramp the acceleration field is its slope; the integral follows its recursion
    I ← e^(−Δt/τ)·I + Δt·(v_ref − v) from the speeds in info; the feed-forward field is the
    2-DOF controller's."""
    scenario = from_arrays([0, 0.2, 1.2, 1.5], [0, 0, 0.5, 0.5])  # 0.5 m/s² from 0.2 s
    env = EVSRMEnv(scenario=scenario, params=params, tables=tables, obs_version=1)
    obs, _ = env.reset(seed=0)
    assert obs[11] == 0.0 and obs[12] == 0.0
    decay, integral = math.exp(-env.control_dt / 2.0), 0.0
    for k in range(1, 160):
        obs, _, _, _, info = env.step(env.physical_to_action(-5.0, 3.0 if k < 100 else 0.0))
        integral = decay * integral + env.control_dt * (info["v_ref"] - info["v"])
        assert obs[12] == pytest.approx(integral / env.v_scale, rel=1e-5, abs=1e-7)
        t = info["time"]
        slope = 0.5 if 0.2 <= t < 1.2 - env.control_dt / 2 else 0.0
        assert obs[11] == pytest.approx(slope, abs=1e-6), t
    assert obs[14:].tolist() == pytest.approx(env.physical_to_action(-5.0, 0.0).tolist())
    # t_ff is the 2-DOF controller's feed-forward at k_ff = 1, in units of T_scale
    ff = TwoDofPolicy(make_env("lut_2dof", scenario, preview_s=(0.1, 0.2, 0.3)), k_ff=1.0,
                      preview=0.0, horizon=0.1)  # the env's default preview times
    assert obs[13] * env.t_scale == pytest.approx(float(ff.feedforward(obs[None])[0]), rel=1e-5)


@pytest.mark.slow
def test_the_feed_forward_carries_the_cruise_torque():
    """On the flat cruise of paper_braking (1–4.5 s at 0.38 m/s) the 2-DOF controller's model
    of the road load and drivetrain carries the torque: its integrator holds less than a
    fifth of it. The paper's controller, with no model, ends with its integrator holding about
    what the model gives."""
    env = make_env("lut_2dof", "paper_braking")

    def drive(policy, seconds=4.4):
        """The last observation and the PI's integrator after ``seconds`` of the episode."""
        obs, _ = env.reset(seed=0)
        state = None
        for _ in range(int(seconds / env.unwrapped.control_dt)):
            action, state = policy.predict(obs, state)
            obs, *_ = env.step(action)
        return obs, state

    policy = TwoDofPolicy(env)
    obs, state = drive(policy)
    ff = float(policy.feedforward(np.atleast_2d(obs))[0])
    # 16 N of road load (rolling 4.9 N, axle 11.4 N) × r/GR and 0.06 N·m of motor-side drag
    assert ff == pytest.approx(0.216, abs=0.005)
    assert abs(state[0]) < 0.2 * ff
    _, state = drive(LookupTablePolicy(env))
    assert state[0] == pytest.approx(ff, rel=0.3)  # the PI alone ends where the model starts


def test_the_feed_forward_asks_for_the_inertia_torque_of_a_ramp():
    env = make_env("lut_2dof", "paper_cycle", preview_s=(0.1, 0.2, 0.3))
    policy = TwoDofPolicy(env, k_ff=1.0, horizon=0.1)
    base = env.unwrapped
    obs = np.zeros((2, len(base.obs_fields)))
    obs[:, 1] = 0.3 / base.v_scale
    obs[0, 3] = 0.3 / base.v_scale            # cruise
    obs[1, 3] = (0.3 + 0.1) / base.v_scale    # 1 m/s² over the 0.1 s preview
    ff = policy.feedforward(obs)
    p = base.base_params
    gr_r = p.drivetrain.gear_ratio / p.vehicle.r_wheel
    inertia = (p.motor.j_m + p.vehicle.k_m * p.vehicle.mass / gr_r ** 2) * gr_r
    assert ff[1] - ff[0] == pytest.approx(inertia * 1.0, rel=1e-9)


def test_sign_changes_count_motoring_braking_switches():
    assert sign_changes(np.array([1.0, -1.0, 0.0, -2.0, 3.0])) == pytest.approx(100 * 2 / 4)
    assert sign_changes(np.array([1.0])) == 0.0


@pytest.mark.slow
def test_reward_weights_can_change_between_steps_in_single_and_batched_envs(params, tables):
    from agents.vec_env import EVSRMVecEnv

    env = EVSRMEnv(scenario="paper_cycle", params=params, tables=tables, **TORQUE)
    twin = EVSRMEnv(scenario="paper_cycle", params=params, tables=tables,
                    reward_weights={"i_rms": 2.0}, **TORQUE)
    env.reset(seed=1)
    twin.reset(seed=1)
    env.set_reward_weights({"i_rms": 2.0})
    for _ in range(5):
        assert env.step([0.5])[1] == twin.step([0.5])[1]
    with pytest.raises(ValueError, match="reward_weights"):
        env.set_reward_weights({"i_rms": -1.0})
    batch = EVSRMVecEnv(2, scenario="paper_cycle", params=params, tables=tables, **TORQUE)
    batch.seed(1)
    batch.reset()
    batch.env_method("set_reward_weights", {"i_rms": 2.0})
    twin.reset(seed=1)
    r_twin = [twin.step([0.5])[1] for _ in range(3)]
    r_batch = [batch.step(np.full((2, 1), 0.5, dtype=np.float32))[1][0] for _ in range(3)]
    np.testing.assert_allclose(r_batch, r_twin, rtol=1e-6)


def test_the_copper_multiplier_rises_over_budget_and_never_goes_below_zero():
    from agents.callbacks import CopperLagrangian

    calls = []

    class Venv:
        def env_method(self, name, weights):
            calls.append(weights["i_rms"])

    cb = CopperLagrangian(budget=0.01, lam=0.1, lr=0.05, i_max=6.0)
    venv = Venv()
    logger = type("Logger", (), {"record": lambda self, key, value: None})()
    cb.model = type("Model", (), {"get_env": lambda self: venv, "logger": logger})()
    cb._on_training_start()
    for n, i_rms in enumerate([1.2] + [0.0] * 10):  # 4× the budget, then none spent
        cb.locals = {"infos": [{"i_rms": i_rms}, {"i_rms": i_rms}]}
        cb._on_step()
        cb._on_rollout_end()
        if n == 0:  # (1.2/6)² = 0.04 per step, four times the budget
            assert cb.lam == pytest.approx(0.1 + 0.05 * (0.04 / 0.01 - 1))
    assert calls[0] == 0.1 and calls[-1] == 0.0 and cb.lam == 0.0
    assert [lam for _, _, lam in cb.history][1:6] == pytest.approx([0.2, 0.15, 0.1, 0.05, 0.0])
    with pytest.raises(ValueError, match="budget"):
        CopperLagrangian(budget=0.0, lam=0.1, lr=0.05, i_max=6.0)


@pytest.mark.slow
def test_with_the_feed_forward_a_zero_action_commands_the_model_torque(params, tables):
    env = EVSRMEnv(scenario="ece15", params=params, tables=tables, obs_version=1,
                   torque_feedforward=True, **TORQUE)
    obs, _ = env.reset(seed=0)
    served = []
    for _ in range(400):
        t_ff = float(obs[13]) * env.t_scale  # the observation's feed-forward at the step start
        obs, _, _, _, info = env.step([0.0])
        served.append((info["t_cmd"], t_ff))
    served = np.array(served)
    assert np.abs(served[:, 1]).max() > 0.3  # the cycle accelerates within these 2 s
    np.testing.assert_allclose(served[:, 0], served[:, 1], rtol=1e-5, atol=1e-6)


def test_the_feed_forward_option_is_refused_where_it_means_nothing(params, tables):
    with pytest.raises(ValueError, match="torque_feedforward applies"):
        EVSRMEnv(params=params, tables=tables, torque_feedforward=True)
    with pytest.raises(ValueError, match="True or False"):
        EVSRMEnv(params=params, tables=tables, torque_feedforward=1, **TORQUE)
    env = EVSRMEnv(params=params, tables=tables, torque_feedforward=True, **TORQUE)
    with pytest.raises(ValueError, match="whole torque"):
        LookupTablePolicy(env)


@pytest.mark.slow
def test_the_proportional_term_adds_its_gain_times_the_speed_error(params, tables):
    kw = dict(scenario="ece15", params=params, tables=tables, obs_version=1,
              torque_feedforward=True, **TORQUE)
    env, twin = EVSRMEnv(torque_kp=20.0, **kw), EVSRMEnv(**kw)
    obs, _ = env.reset(seed=0)
    twin.reset(seed=0)
    for _ in range(300):
        error = float(obs[2]) * env.v_scale  # v_ref − v at the step's start
        twin_action = twin.torque_to_action(20.0 * error)  # the same command, from outside
        served = twin.action_to_physical(twin_action)
        phys = env.action_to_physical([0.0])
        assert phys.i_ref == pytest.approx(served.i_ref, rel=1e-4, abs=1e-6)
        obs, _, _, _, info = env.step([0.0])
        twin.step(twin_action)
        twin.plant.state[:] = env.plant.state  # keep the twin on the same trajectory
    with pytest.raises(ValueError, match="torque_kp"):
        EVSRMEnv(params=params, tables=tables, torque_kp=5.0)
    with pytest.raises(ValueError, match="torque_kp"):
        EVSRMEnv(params=params, tables=tables, torque_kp=-1.0, **TORQUE)


def test_a_full_correction_reverses_a_saturated_base_and_its_size_is_charged(params, tables):
    """With a base the correction spans ±2·T_max: a proportional base saturated forwards
    (a large speed error) still brakes at action −1; ``action_sq`` charges w·a²."""
    kw = dict(scenario=from_arrays([0, 2.0], [0.6, 0.6]), params=params, tables=tables,
              torque_kp=200.0, **TORQUE)
    env = EVSRMEnv(**kw)
    env.reset(seed=0)
    assert env.t_cmd_max == pytest.approx(2 * EVSRMEnv(params=params, tables=tables,
                                                       **TORQUE).t_cmd_max)
    assert env.action_to_physical([0.0]).i_ref > 5.0  # 200 N·m/(m/s) × 0.6 m/s: at the limit
    assert env.action_to_physical([-1.0]).i_ref < 0.0  # reversed: braking
    charged = EVSRMEnv(reward_weights={"action_sq": 0.5}, **kw)
    charged.reset(seed=0)
    r0, r1 = env.step([0.4])[1], charged.step([0.4])[1]
    assert r0 - r1 == pytest.approx(0.5 * 0.4 ** 2, rel=1e-5)


def test_the_base_supervises_a_rollback_as_the_classical_controllers_do(params, tables):
    """Rolling backwards against a forward reference, with the last period's torque acting
    backwards, the base commands nothing; with a forward torque it drives again."""
    env = EVSRMEnv(scenario=from_arrays([0, 2.0], [0.3, 0.3]), params=params, tables=tables,
                   torque_feedforward=True, torque_kp=47.2, **TORQUE)
    env.reset(seed=0)
    assert env.action_to_physical([0.0]).i_ref > 0.0  # 0.3 m/s behind: the base drives
    env.plant.state[3] = -0.05  # X_V: rolling back
    env._y[0] = -0.5  # Y_T_MEAN: the last period's torque acted backwards
    assert env.action_to_physical([0.0]).i_ref == 0.0
    env._y[0] = 0.5  # it pulls forwards: the base drives again
    assert env.action_to_physical([0.0]).i_ref > 0.0


def test_the_feed_forward_p_controller_is_the_torque_interfaces_base(params, tables):
    from agents.baselines import FFP_KP, TUNED, FeedforwardPPolicy, ffp_gain

    gr_r = params.drivetrain.gear_ratio / params.vehicle.r_wheel
    j_eq = params.motor.j_m + params.vehicle.k_m * params.vehicle.mass / gr_r ** 2
    omega_n = TUNED["lut_ffp"]["omega_n"]
    assert FFP_KP == pytest.approx(2 * omega_n * j_eq * gr_r, rel=1e-3)
    assert ffp_gain(25.0) == pytest.approx(2 * 25.0 * j_eq * gr_r, rel=1e-3)
    assert FeedforwardPPolicy(omega_n=25.0).env_kwargs["torque_kp"] == ffp_gain(25.0)
    with pytest.raises(ValueError, match="omega_n"):
        ffp_gain(-1.0)
    env = EVSRMEnv(params=params, tables=tables, **FeedforwardPPolicy.env_kwargs)
    with pytest.raises(ValueError, match="FeedforwardPPolicy needs an env"):
        FeedforwardPPolicy(env, omega_n=40.0)  # its gain is the env's
    with pytest.raises(ValueError, match="FeedforwardPPolicy needs an env"):
        FeedforwardPPolicy(env, horizon=0.1)  # and so is its feed-forward's horizon
    policy = FeedforwardPPolicy(env)
    action, _ = policy.predict(np.zeros((3, 15)))
    assert action.shape == (3, 1) and not action.any()
    with pytest.raises(ValueError, match="FeedforwardPPolicy needs"):
        FeedforwardPPolicy(EVSRMEnv(params=params, tables=tables, **TORQUE))


@pytest.mark.slow
def test_the_integral_term_makes_the_base_the_2dof_speed_loop():
    """With ``torque_ki`` the base is :class:`TwoDofPolicy`'s speed loop (feed-forward + PI,
    its anti-windup) in the env's units, K_p·r/GR and K_i·r/GR: a zero correction drives ECE-15
    as the policy does from outside, to the float32 observation's resolution."""
    kw = dict(scenario="ece15", theta_off_deg=25.0, preview_s=(0.01, 0.2, 0.3), **TORQUE)
    outside = gym.make("EVSRM-v1", **kw)
    policy = TwoDofPolicy(outside, omega_n=25.0, preview=0.0, k_ff=1.0, horizon=0.01)
    p = outside.unwrapped.base_params
    j_gr_r = (p.motor.j_m + p.load_inertia) * p.drivetrain.gear_ratio / p.vehicle.r_wheel
    inside = gym.make("EVSRM-v1", torque_feedforward=True, torque_kp=2 * 25.0 * j_gr_r,
                      torque_ki=25.0 ** 2 * j_gr_r, **kw)
    plain = gym.make("EVSRM-v1", torque_feedforward=True, torque_kp=2 * 25.0 * j_gr_r, **kw)
    obs, _ = outside.reset(seed=0)
    inside.reset(seed=0)
    plain.reset(seed=0)
    v_out, v_in, v_p, v_ref = [], [], [], []
    done = False
    while not done:
        obs, _, term, trunc, info = outside.step(policy.predict(obs)[0])
        v_out.append(info["v"])
        v_ref.append(info["v_ref"])
        v_in.append(inside.step(np.zeros(1, np.float32))[4]["v"])
        v_p.append(plain.step(np.zeros(1, np.float32))[4]["v"])
        done = term or trunc
    v_out, v_in, v_p, v_ref = map(np.asarray, (v_out, v_in, v_p, v_ref))
    assert np.abs(v_in - v_out).max() < 2e-4
    rmse = [float(np.sqrt(np.mean((v - v_ref) ** 2))) for v in (v_out, v_in, v_p)]
    assert rmse[1] == pytest.approx(rmse[0], rel=0.01)
    assert np.abs(v_p - v_in).max() > 10 * np.abs(v_in - v_out).max()  # the integral acts


def test_the_integral_term_does_not_wind_up_while_the_base_saturates(params, tables):
    """A 0.6 m/s step saturates the base for the first periods: its integrator stays at 0
    there (frozen), and is never beyond the tables' reach less the feed-forward."""
    from ev_srm_env.kernels import layout as L

    env = EVSRMEnv(scenario=from_arrays([0, 1.0], [0.6, 0.6]), params=params, tables=tables,
                   torque_kp=47.2, torque_ki=590.1, **TORQUE)
    env.reset(seed=0)
    integral = []
    for _ in range(150):
        error = 0.6 - env.plant.state[L.X_V]
        env.step([0.0])
        integral.append((error, env._ep[L.E_BASE_INT]))
    top = float(np.max(load_control_tables().lut.torque))  # the reach at any speed
    saturated = [i for e, i in integral if 47.2 * e > top]
    assert len(saturated) >= 5 and all(i == 0.0 for i in saturated)
    assert all(abs(i) <= top + 1e-9 for _, i in integral)
    assert any(i != 0.0 for _, i in integral)  # it integrates once out of saturation
    env = EVSRMEnv(scenario=from_arrays([0, 1.0], [0.3, 0.3]), params=params, tables=tables,
                   torque_kp=47.2, torque_ki=590.1, **TORQUE)
    env.reset(seed=0)
    env.plant.reset(v=0.5)  # 0.2 m/s too fast: the base saturates braking (−9.4 N·m)
    for _ in range(5):
        env.step([0.0])
        assert env._ep[L.E_BASE_INT] == 0.0
    with pytest.raises(ValueError, match="torque_ki"):
        EVSRMEnv(params=params, tables=tables, torque_ki=5.0)
    with pytest.raises(ValueError, match="torque_ki"):
        EVSRMEnv(params=params, tables=tables, torque_ki=-1.0, **TORQUE)
    assert EVSRMEnv(params=params, tables=tables, torque_ki=5.0, torque_correction=0.5,
                    **TORQUE).t_cmd_max == 0.5  # an integral alone is a base to correct


def test_the_feed_forward_pi_controller_is_the_torque_interfaces_pi_base(params, tables):
    from agents.baselines import (
        CLASSICAL,
        TUNED,
        FeedforwardPIPolicy,
        FeedforwardPPolicy,
        ffp_gain,
        ffpi_gain,
        make_baseline,
    )

    gr_r = params.drivetrain.gear_ratio / params.vehicle.r_wheel
    j_eq = params.motor.j_m + params.vehicle.k_m * params.vehicle.mass / gr_r ** 2
    assert ffpi_gain(25.0) == pytest.approx(25.0 ** 2 * j_eq * gr_r, rel=1e-3)
    kw = FeedforwardPIPolicy.env_kwargs
    omega_n, zeta = TUNED["lut_ffpi_sa"]["omega_n"], TUNED["lut_ffpi_sa"]["zeta"]
    assert kw["torque_kp"] == ffp_gain(omega_n, zeta=zeta) == pytest.approx(
        2 * zeta * omega_n * j_eq * gr_r, abs=0.05)
    assert kw["torque_ki"] == ffpi_gain(omega_n)
    assert (kw["torque_kp"], kw["torque_ki"]) == (113.3, 212.4)  # the documented tuned gains
    assert kw["torque_shift_adaptive"] and "lut_ffpi_sa" in CLASSICAL
    assert make_baseline("lut_ffpi_sa", omega_n=40.0).env_kwargs["torque_ki"] == ffpi_gain(40.0)
    env = EVSRMEnv(params=params, tables=tables, **kw)
    with pytest.raises(ValueError, match="FeedforwardPIPolicy needs an env"):
        FeedforwardPIPolicy(env, omega_n=40.0)
    without = {**kw, "torque_ki": 0.0}
    with pytest.raises(ValueError, match="FeedforwardPIPolicy needs an env"):
        FeedforwardPIPolicy(EVSRMEnv(params=params, tables=tables, **without))
    action, _ = FeedforwardPIPolicy(env).predict(np.zeros((2, 15)))
    assert action.shape == (2, 1) and not action.any()
    with pytest.raises(ValueError, match="FeedforwardPPolicy needs an env"):
        FeedforwardPPolicy(env)  # the P controller refuses the PI base
    with pytest.raises(TypeError, match="omega_n"):
        FeedforwardPIPolicy(omega_n=True)
    with pytest.raises(ValueError, match="whole torque"):  # a PI on top of the env's integral
        LookupTablePolicy(EVSRMEnv(params=params, tables=tables, torque_ki=10.0, **TORQUE))


def test_torque_correction_sets_the_corrections_range(params, tables):
    base = {"action_mode": "torque", "braking": True, "torque_feedforward": True,
            "torque_kp": 47.2, "theta_off_deg": 25.0}
    wide = EVSRMEnv(params=params, tables=tables, **base)
    fine = EVSRMEnv(params=params, tables=tables, torque_correction=1.0, **base)
    plain = EVSRMEnv(params=params, tables=tables, action_mode="torque", braking=True)
    assert wide.t_cmd_max == pytest.approx(2 * plain.t_cmd_max) and fine.t_cmd_max == 1.0
    assert fine.torque_to_action(0.5)[0] == pytest.approx(0.5)
    for env in (wide, fine):  # the same correction, 0.5 N·m, on the same base
        env.reset(seed=0)
    _, _, _, _, i_wide = wide.step(wide.torque_to_action(0.5))
    _, _, _, _, i_fine = fine.step(fine.torque_to_action(0.5))
    assert i_fine["t_cmd"] == pytest.approx(i_wide["t_cmd"], abs=1e-6) and i_fine["t_cmd"] > 0
    with pytest.raises(ValueError, match="torque_correction"):
        EVSRMEnv(params=params, tables=tables, action_mode="torque", braking=True,
                 torque_correction=1.0)
    with pytest.raises(ValueError, match="torque_correction"):
        EVSRMEnv(params=params, tables=tables, torque_correction=-1.0, **base)


def test_the_correction_is_off_at_standstill_only_when_asked(params, tables):
    # 0.5 s at rest, then a ramp: the steps are at standstill until the preview (0.3 s ahead)
    # sees the ramp
    scenario = from_arrays(np.array([0.0, 0.5, 1.5, 2.0]), np.array([0.0, 0.0, 0.5, 0.5]),
                           name="rest_then_ramp")
    base = {"action_mode": "torque", "braking": True, "torque_feedforward": True,
            "torque_kp": 47.2, "theta_off_deg": 25.0, "torque_correction": 0.5,
            "scenario": scenario, "obs_version": 1}
    gated = EVSRMEnv(params=params, tables=tables, torque_correction_standstill=False, **base)
    plain = EVSRMEnv(params=params, tables=tables, **base)
    runs = {}
    for name, env, a in (("gated", gated, 1.0), ("zero", plain, 0.0), ("plain", plain, 1.0)):
        env.reset(seed=0)
        rows, still = [], []
        for _ in range(60):
            still.append(env.standstill)
            obs, _, _, _, info = env.step(np.array([a]))
            rows.append((info["v"], info["t_cmd"], info["e_cu"], obs[-1]))
        runs[name] = (np.array(rows), np.array(still))
    rows, still = runs["gated"]
    n = int(np.argmin(still))  # the first step that is not at standstill
    # at 5 ms, step 41 (0.205 s) is the first whose 0.3 s preview lies past 0.5 s
    assert n == 41 and not still[n:].any()
    # at standstill the gated env drives as the zero action does, and observes a zero action
    np.testing.assert_array_equal(rows[:n, :3], runs["zero"][0][:n, :3])
    assert np.all(rows[:n, 3] == 0.0) and rows[n, 3] == 1.0
    # the plain env applies the correction there (copper spent at rest), the gated one after
    assert runs["plain"][0][:n, 2].sum() > 10 * rows[:n, 2].sum() + 1e-9
    assert rows[n, 1] == pytest.approx(runs["plain"][0][n, 1], abs=0.6) and (
        rows[n, 1] > runs["zero"][0][n, 1] + 0.4)
    with pytest.raises(ValueError, match="torque_correction_standstill"):
        EVSRMEnv(params=params, tables=tables, action_mode="torque", braking=True,
                 torque_feedforward=True, torque_correction_standstill=False)
    with pytest.raises(TypeError, match="torque_correction_standstill"):
        EVSRMEnv(params=params, tables=tables, torque_correction_standstill="no",
                 **{k: v for k, v in base.items() if k != "scenario"})
