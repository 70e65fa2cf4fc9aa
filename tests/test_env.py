import copy
import math
import pickle
import warnings

import gymnasium as gym
import numpy as np
import pytest

import ev_srm_env  # noqa: F401  (registers EVSRM-v0)
from ev_srm_env import reference as R
from ev_srm_env.env import EVSRMEnv
from ev_srm_env.kernels import layout as L

SHORT = R.from_arrays([0, 0.1, 0.1, 0.4], [0, 0, 0.3, 0.3], name="short")


@pytest.fixture()
def env(params, tables):
    # 1 ms control period keeps the small cases quick with the JIT disabled too
    return EVSRMEnv(scenario=SHORT, control_dt=1e-3, params=params, tables=tables)


def test_registered_under_both_ids():
    for env_id in ("EVSRM-v0", "ev_srm_env:EVSRM-v0"):
        env = gym.make(env_id, scenario=SHORT)
        assert isinstance(env.unwrapped, EVSRMEnv)
        env.close()


def test_each_id_pins_its_plant_and_v2_is_v1_on_the_default_preset():
    """v0 and v1 keep ``paper_1hp_8_6`` (24 V, 6 A; the benchmark's plant), v2 and
    ``EVSRMEnv()`` take the default preset (15.5 V, 8 A) with v1's observation; a ``params``
    given to ``gym.make`` replaces the id's, also in the batched env."""
    from ev_srm_env.params import DEFAULT_PRESET, get_preset, paper_1hp_8_6

    plants = {}
    for env_id in ("EVSRM-v0", "EVSRM-v1", "EVSRM-v2"):
        env = gym.make(env_id, scenario=SHORT)
        plants[env_id] = env.unwrapped.plant.params
        assert env.unwrapped.obs_version == (0 if env_id == "EVSRM-v0" else 1)
        env.close()
    assert plants["EVSRM-v0"] == plants["EVSRM-v1"] == paper_1hp_8_6()
    assert plants["EVSRM-v2"] == get_preset(DEFAULT_PRESET) == EVSRMEnv(scenario=SHORT).plant.params
    assert (plants["EVSRM-v2"].converter.u_dc, plants["EVSRM-v2"].converter.i_max) == (15.5, 8.0)
    env = gym.make("EVSRM-v1", scenario=SHORT, params=get_preset())
    assert env.unwrapped.plant.params == plants["EVSRM-v2"]
    env.close()
    assert EVSRMEnv(scenario=SHORT, preset="paper_1hp_8_6").plant.params == paper_1hp_8_6()
    with pytest.raises(ValueError, match="preset: unknown preset 'paper_9'"):
        gym.make("EVSRM-v2", preset="paper_9")
    with pytest.raises(ValueError, match="preset: unknown preset 'nope'"):  # even beside params
        EVSRMEnv(scenario=SHORT, params=paper_1hp_8_6(), preset="nope")
    with pytest.raises(TypeError, match="preset must be a preset's name"):
        EVSRMEnv(preset=24.0)
    batch = gym.make_vec("EVSRM-v1", num_envs=2, vectorization_mode="vector_entry_point")
    assert all(e.plant.params == paper_1hp_8_6() for e in batch.unwrapped.batch.envs)
    batch.close()


def test_gymnasium_and_sb3_checkers_pass_without_warnings():
    from gymnasium.utils.env_checker import check_env
    from stable_baselines3.common.env_checker import check_env as sb3_check_env

    env = gym.make("EVSRM-v0", scenario=SHORT, control_dt=1e-3).unwrapped  # with its spec
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        check_env(env)
        sb3_check_env(env, warn=True)


def _rollout(env, actions, seed=None):
    obs, _ = env.reset(seed=seed)
    out = [obs]
    for a in actions:
        obs, *_ = env.step(a)
        out.append(obs)
    return np.array(out), env.plant.state.copy()


def test_same_seed_same_episode_and_unseeded_resets_continue_the_stream(env):
    actions = [np.array([0.3, 0.8], np.float32)] * 20
    a_obs, a_state = _rollout(env, actions, seed=7)
    b_obs, b_state = _rollout(env, actions, seed=7)
    assert np.array_equal(a_obs, b_obs) and np.array_equal(a_state, b_state)
    # reset() without a seed draws on from the same stream: reproducible, and not a repeat
    def initial_angles():
        angles = []
        for _ in range(3):
            env.reset()
            angles.append(env.plant.state[0])  # the rotor angle drawn at reset
        return angles

    env.reset(seed=7)
    first = initial_angles()
    env.reset(seed=7)
    assert initial_angles() == first and len(set(first)) == 3


def test_bad_actions_raise_and_out_of_range_ones_clip(env):
    env.reset(seed=0)
    with pytest.raises(ValueError, match="finite"):
        env.step(np.array([np.nan, 0.0]))
    with pytest.raises(ValueError, match="shape"):
        env.step(np.zeros(3))
    with pytest.raises(ValueError, match="finite"):
        env.step(np.array([np.inf, 0.0]))
    assert env.action_to_physical([5.0, -9.0]) == env.action_to_physical([1.0, -1.0])
    # clipped in step as well: the same episode as with the clipped action
    twin = copy.deepcopy(env)
    assert np.array_equal(env.step([5.0, -9.0])[0], twin.step([1.0, -1.0])[0])
    assert env.action_to_physical([-1.0, 1.0]) == (-15.0, 25.0, 6.0)
    assert np.allclose(env.physical_to_action(-15.0, 6.0), [-1.0, 1.0])
    # arrays convert row by row, as the scalars do
    on, i = np.array([-15.0, -2.5, 10.0, 30.0]), np.array([6.0, 0.0, 3.0, 9.0])
    rows = env.physical_to_action(on, i)
    assert rows.shape == (4, 2) and rows.dtype == np.float32
    assert np.array_equal(rows, np.stack([env.physical_to_action(a, b)
                                          for a, b in zip(on, i, strict=True)]))
    with pytest.raises(ValueError, match="do not broadcast"):
        env.physical_to_action(on, i[:2])
    with pytest.raises(ValueError, match="i_ref must be finite.*index 1"):
        env.physical_to_action(on, np.array([1.0, np.nan, 0.0, 0.0]))
    with pytest.raises(ValueError, match="theta_on_deg must be a number"):
        env.physical_to_action("a", 1.0)


@pytest.mark.parametrize("kwargs, match", [
    (dict(control_dt=1.2345e-3), "control_dt"),
    (dict(theta_off_deg=-20.0), "theta_off_deg"),
    (dict(theta_on_range_deg=(10.0, -15.0)), "theta_on_range_deg"),
    (dict(reward_weights={"speed": 1.0}), "reward_weights"),
    (dict(reward_weights={"i_rms": -1.0}), "reward_weights"),
    (dict(scenario="nope"), "unknown scenario"),
    (dict(render_mode="video"), "render_mode"),
    (dict(overspeed_factor=0.5), "overspeed_factor"),
    (dict(theta_on_range_deg=(-70.0, 10.0), theta_off_deg=-15.0), "theta_on_range_deg"),
    (dict(theta_off_deg=5.0), "theta_off_deg"),          # inside the θ_on range
    (dict(preview_s=(0.1, 0.2, float("inf"))), "preview_s"),
])
def test_bad_arguments_raise(params, tables, kwargs, match):
    with pytest.raises(ValueError, match=match):
        EVSRMEnv(params=params, tables=tables, **kwargs)


@pytest.mark.slow
def test_random_actions_with_extremes_stay_finite_and_inside_the_space(env):
    rng = np.random.default_rng(0)
    env.reset(seed=1)
    corners = [np.array(c, np.float32) for c in ([-1, -1], [-1, 1], [1, 1], [1, -1])]
    for n in range(400):
        a = corners[n % 4] if n % 3 == 0 else rng.uniform(-1, 1, 2).astype(np.float32)
        obs, reward, terminated, truncated, info = env.step(a)
        assert env.observation_space.contains(obs) and np.all(np.isfinite(obs))
        assert isinstance(reward, float) and np.isfinite(reward)
        assert type(terminated) is bool and type(truncated) is bool
        if terminated or truncated:
            env.reset()


@pytest.mark.slow
def test_episode_truncates_at_the_end_of_the_scenario(env):
    env.reset(seed=0)
    steps, truncated = 0, False
    while not truncated:
        _, _, terminated, truncated, info = env.step(env.physical_to_action(-5.0, 4.0))
        assert not terminated
        steps += 1
    assert steps == 400 and info["time"] == pytest.approx(0.4)


def _first_reward(params, tables, theta_on, i_ref, **weights):
    env = EVSRMEnv(scenario=SHORT, control_dt=1e-3, params=params, tables=tables,
                   reward_weights=weights)
    env.reset(seed=0)
    return env.step(env.physical_to_action(theta_on, i_ref))[1]


def test_reward_is_zero_while_tracking_a_standstill_and_each_weight_penalises(params, tables):
    # v_ref = 0 and no current: perfect tracking
    assert _first_reward(params, tables, 0.0, 0.0) == 0.0
    base = _first_reward(params, tables, -5.0, 6.0)
    for term in ("i_rms", "ripple", "action_change"):
        assert _first_reward(params, tables, -5.0, 6.0, **{term: 1.0}) < base - 1e-5, term


def _cruise_rewards(params, tables, term, weights):
    """The first step's reward at 0.3 m/s of reference from rest, full current, for each
    weight of the reward term ``term``."""
    cruise = R.from_arrays([0, 1.0], [0.3, 0.3], name="cruise")
    rewards = []
    for w in weights:
        env = EVSRMEnv(scenario=cruise, params=params, tables=tables, reward_weights={term: w})
        env.reset(seed=0)
        rewards.append(env.step(env.physical_to_action(-5.0, 6.0))[1])
    return rewards


def test_the_squared_error_term_adds_its_weight_times_the_squared_normalised_error(params,
                                                                                   tables):
    rewards = _cruise_rewards(params, tables, "error_sq", (0.0, 2.0))
    e = -rewards[0]  # |v_ref − v|/v_scale, the only term without weights
    assert 0.3 < e < 0.6
    assert rewards[1] == pytest.approx(-e - 2.0 * e * e, rel=1e-12)


def test_the_log_error_term_adds_its_weight_times_ln_1_plus_the_error_over_1_mm_s(params,
                                                                                 tables):
    """−w·ln(1 + |v_ref − v|/1 mm/s), on top of the linear term; and a fault's penalty covers
    its worst case, ln(1 + 2·v_scale/1 mm/s) per step left."""
    rewards = _cruise_rewards(params, tables, "error_log", (0.0, 0.5))
    e = -rewards[0] * 0.6  # |v_ref − v| (m/s): the linear term is normalised by v_scale
    assert rewards[1] == pytest.approx(rewards[0] - 0.5 * math.log1p(e / 1e-3), rel=1e-12)
    slow = R.from_arrays([0, 2.0], [0.05, 0.05], name="creep")
    penalties = []
    for w in (0.0, 0.5):
        env = EVSRMEnv(scenario=slow, params=params, tables=tables, reward_weights={"error_log": w})
        env.reset(seed=0)
        env.plant.state[L.X_V] = 1.0  # over the over-speed threshold: a fault at once
        _, reward, terminated, _, _ = env.step(env.physical_to_action(-5.0, 0.0))
        assert terminated
        penalties.append(reward)
    per_step = 0.5 * math.log1p(2 * env.v_scale / 1e-3)
    assert penalties[0] - penalties[1] > 200 * per_step  # 200 steps left, plus the step's own


def test_overspeed_terminates_with_the_reason(params, tables):
    slow = R.from_arrays([0, 2.0], [0.05, 0.05], name="creep")
    env = EVSRMEnv(scenario=slow, control_dt=5e-3, params=params, tables=tables)
    env.reset(seed=0)
    for _ in range(400):
        _, reward, terminated, truncated, info = env.step(env.physical_to_action(-5.0, 6.0))
        if terminated:
            break
    assert terminated and info["fault"] == "overspeed" and not truncated
    # the fault step pays the worst step reward (2) for each step left, at most 200
    tracking = -abs(info["v_ref"] - info["v"]) / env.v_scale
    left = min(env.max_steps - env._steps, 200)
    assert reward == pytest.approx(tracking - 2.0 * left)


def test_info_carries_the_physical_quantities(env):
    env.reset(seed=0)
    _, _, _, _, info = env.step(env.physical_to_action(-5.0, 5.0))
    for key in ("time", "v", "v_ref", "omega_m", "theta_on_deg", "theta_off_deg", "i_ref",
                "t_e_mean", "t_e_ripple", "i_rms", "i_peak", "e_dc", "e_cu", "distance"):
        assert key in info and np.isfinite(info[key])
    assert info["theta_on_deg"] == pytest.approx(-5.0) and info["theta_off_deg"] == 25.0


def test_env_pickles_and_deep_copies_mid_episode(env):
    env.reset(seed=3)
    for _ in range(10):
        env.step(env.physical_to_action(-5.0, 5.0))
    for clone in (lambda e: pickle.loads(pickle.dumps(e)), copy.deepcopy):
        twin = clone(env)
        a = env.physical_to_action(0.0, 3.0)
        assert np.array_equal(twin.step(a)[0], env.step(a)[0])


@pytest.mark.slow
def test_common_wrappers_work(params, tables):
    base = EVSRMEnv(scenario=SHORT, control_dt=5e-3, params=params, tables=tables)
    env = gym.wrappers.RecordEpisodeStatistics(
        gym.wrappers.NormalizeObservation(gym.wrappers.TimeLimit(base, max_episode_steps=50)))
    env.reset(seed=0)
    done, steps = False, 0
    while not done:
        _, _, terminated, truncated, info = env.step(env.action_space.sample())
        done = terminated or truncated
        steps += 1
    assert steps == 50 and info["episode"]["l"] == 50


def test_paper_scenarios_are_what_their_docstrings_say():
    cycle = R.paper_cycle()
    assert cycle.duration == 12.0
    assert cycle.speed([0.5, 1.0, 2.0, 3.5, 5.0, 9.0, 11.5]).tolist() == pytest.approx(
        [0.0, 0.3, 0.3, 0.6, 0.6, 0.3, 0.0])
    braking = R.paper_braking()
    assert braking.duration == 15.0 and braking.speed(5.0) == pytest.approx(0.38)
    deg = np.pi / 180
    expected = {3.0: (0, 0), 5.0: (60, 0), 11.0: (60, 20 * deg), 13.0: (60, 30 * deg),
                14.5: (0, 0)}
    for t, (load, offset) in expected.items():
        f, o, g = braking.disturbances(t)
        assert (f, g) == (load, 0.0) and o == pytest.approx(offset)


def test_user_profiles_are_validated(tmp_path):
    with pytest.raises(ValueError, match="never decrease"):
        R.from_arrays([0, 2, 1], [0, 1, 1])
    with pytest.raises(ValueError, match="≥ 0"):
        R.from_arrays([0, 1], [0, -0.1])
    with pytest.raises(ValueError, match="non-finite"):
        R.from_arrays([0, 1], [0, np.nan])
    path = tmp_path / "drive.csv"
    path.write_text("time_s,speed_mps\n0,0\n1,0.2\n3,0.2\n")
    profile = R.from_csv(path)
    assert profile.duration == 3.0 and profile.speed(0.5) == pytest.approx(0.1)
    (tmp_path / "bad.csv").write_text("t,v\n0,0\n")
    with pytest.raises(ValueError, match="header"):
        R.from_csv(tmp_path / "bad.csv")


def test_observation_fields_hold_the_state_the_reference_and_the_last_action(env):
    env.reset(seed=0)
    a = np.array([0.25, -0.5], np.float32)
    for _ in range(150):  # into the 0.3 m/s step at 0.1 s
        obs, *_ = env.step(a)
    v, t = env.plant.v, env.plant.time
    assert obs[0] == pytest.approx(v / 0.6, rel=1e-5)
    assert obs[1] == pytest.approx(SHORT.speed(t) / 0.6, rel=1e-5)
    assert obs[2] == pytest.approx((SHORT.speed(t) - v) / 0.6, rel=1e-4, abs=1e-6)
    assert obs[3] == pytest.approx(SHORT.speed(t + 0.1) / 0.6, rel=1e-5)
    assert obs[11:13].tolist() == pytest.approx(a.tolist())


def test_step_before_reset_is_refused(params, tables):
    env = EVSRMEnv(scenario=SHORT, params=params, tables=tables)
    with pytest.raises(RuntimeError, match="reset"):
        env.step(np.zeros(2, np.float32))


@pytest.mark.slow
def test_scenario_events_reach_the_plant_exactly_at_their_step(params, tables):
    """paper_braking at 5 ms: the reference step at 1 s shows at step 200, the 60 N load acts
    from step 901 (4.5 s), the 20° and 30° shifts from steps 2001 and 2401."""
    # open loop at 3 A the vehicle passes 2 × 0.38 m/s (a fault, which ends the episode)
    env = EVSRMEnv(scenario="paper_braking", params=params, tables=tables, overspeed_factor=10.0)
    env.reset(seed=0)
    seen = {}
    for n in range(1, 2402):
        obs, _, _, _, info = env.step(env.physical_to_action(-5.0, 3.0))
        seen[n] = (obs[1] * 0.6, info["f_load"], info["offset_deg"])
    assert seen[199][0] == 0.0 and seen[200][0] == pytest.approx(0.38)
    assert seen[900][1] == 0.0 and seen[901][1] == 60.0
    assert seen[2000][2] == 0.0 and seen[2001][2] == pytest.approx(20.0)
    assert seen[2400][2] == pytest.approx(20.0) and seen[2401][2] == pytest.approx(30.0)


def _distance(scenario):
    return float(np.trapezoid(scenario.speed_v, scenario.speed_t))


@pytest.mark.parametrize("make, seconds, km, kmh", [
    (R.ece15, 195.0, 1.013, 50.0), (R.eudc, 400.0, 6.955, 120.0), (R.nedc, 1180.0, 11.007, 120.0)])
def test_regulation_cycles_match_the_regulation(make, seconds, km, kmh):
    unscaled = make(speed_scale=1.0, time_scale=1.0)  # the regulation's own speeds and times
    assert unscaled.duration == seconds
    assert _distance(unscaled) / 1000 == pytest.approx(km, rel=2e-3)
    assert unscaled.v_max * 3.6 == pytest.approx(kmh)


def test_kinematic_scaling_keeps_the_accelerations():
    reg = R.ece15(speed_scale=1.0, time_scale=1.0)
    scaled = R.ece15()  # top speed to 0.6 m/s, time alike
    assert scaled.v_max == pytest.approx(0.6)
    assert scaled.duration == pytest.approx(195.0 * 0.6 / (50 / 3.6))

    def accels(s):
        dt = np.diff(s.speed_t)
        return np.diff(s.speed_v)[dt > 0] / dt[dt > 0]

    assert np.allclose(accels(scaled), accels(reg))
    assert np.max(accels(reg)) == pytest.approx(15 / 3.6 / 4, rel=1e-6)  # 1.04 m/s², phase 2
    with pytest.raises(ValueError, match="speed_scale"):
        R.ece15(speed_scale=-1.0)


def test_random_scenario_is_seeded_and_stays_within_the_vehicle_limits():
    a = R.random_scenario(np.random.default_rng(5), randomize=("grade", "load"))
    b = R.random_scenario(np.random.default_rng(5), randomize=("grade", "load"))
    c = R.random_scenario(np.random.default_rng(6))
    assert all(np.array_equal(x, y) for x, y in zip(a[2:], b[2:], strict=True))
    assert not np.array_equal(a.speed_v, c.speed_v)
    for seed in range(50):
        s = R.random_scenario(np.random.default_rng(seed), randomize=("grade", "load"))
        assert s.duration == 20.0 and 0.0 <= s.speed_v.min() and s.v_max <= 0.6
        dt, dv = np.diff(s.speed_t), np.diff(s.speed_v)
        assert np.all(np.abs(dv[dt > 0] / dt[dt > 0]) <= 1.0 + 1e-9)
        assert np.all(np.abs(s.grade) <= 0.03) and np.all((s.load_f >= 0) & (s.load_f <= 60))
    assert a.load_f.max() >= 10.0 and np.any(a.grade != 0.0)
    with pytest.raises(ValueError, match="randomize"):
        R.random_scenario(np.random.default_rng(0), randomize=("gravity",))
    # angle-shift events: 5–35°, the rest of the seed's profile unchanged
    shifted = R.random_scenario(np.random.default_rng(5), randomize=("grade", "load", "shift"))
    assert all(np.array_equal(x, y) for x, y in
               zip((a.speed_t, a.speed_v, a.load_f, a.grade), (shifted.speed_t, shifted.speed_v,
                                                             shifted.load_f, shifted.grade),
                   strict=True))
    events = np.degrees(shifted.offset[shifted.offset != 0])
    assert events.size and np.all((events >= 5) & (events <= 35)) and not np.any(a.offset)


OLD_PROFILES_SHA256 = "575d093d376a2286f396a86bcbc71c36758236b335d731efe546283276b7ca2f"
"""The profiles of seeds 0–4 (grade, load, shift) as commit f5a5fff drew them, before drive
segments existed (the validation and test blocks were drawn so)."""


def test_random_drive_segments_are_regulation_like_and_off_by_default(params, tables):
    import hashlib

    digest = hashlib.sha256()
    for seed in range(5):
        s = R.random_scenario(np.random.default_rng(seed), randomize=("grade", "load", "shift"))
        for a in (s.speed_t, s.speed_v, s.load_f, s.grade, s.offset):
            digest.update(np.round(np.asarray(a, float), 12).tobytes())
    assert digest.hexdigest() == OLD_PROFILES_SHA256  # drive = 0: the profiles as they were
    for seed in range(20):
        s = R.random_scenario(np.random.default_rng(seed), drive=1.0)
        dt, dv = np.diff(s.speed_t), np.diff(s.speed_v)
        assert s.duration == 20.0 and 0.0 <= s.speed_v.min() and s.v_max <= 0.6
        assert np.all(dt[1:] > 0)  # no steps: a continuous speed, after the opening stop
        assert np.all(np.abs(dv[1:] / dt[1:]) <= R.DRIVE_A_MAX + 1e-9)
        assert np.median(dt[1:]) < 0.1  # breakpoints every 20–100 ms
    t = np.arange(0.0, 20.0, 0.005)
    a = np.abs(np.diff(np.interp(t, s.speed_t, s.speed_v))) / 0.005
    assert 0.2 < a.mean() < 1.0  # like the scaled regulation cycles (ECE-15: 0.28 m/s²)
    with pytest.raises(ValueError, match="drive"):
        R.random_scenario(np.random.default_rng(0), drive=1.5)
    env = EVSRMEnv(random_drive=0.5, params=params, tables=tables)
    plain = EVSRMEnv(params=params, tables=tables)
    env.reset(seed=3)
    plain.reset(seed=3)
    assert not np.array_equal(env.scenario.speed_v, plain.scenario.speed_v)
    assert np.median(np.diff(env.scenario.speed_t)) < np.median(np.diff(plain.scenario.speed_t))
    with pytest.raises(ValueError, match="random_drive"):
        EVSRMEnv(scenario="paper_cycle", random_drive=0.5, params=params, tables=tables)
    with pytest.raises(ValueError, match="random_drive"):
        EVSRMEnv(random_drive=-0.1, params=params, tables=tables)


def test_random_env_draws_its_profile_and_vehicle_from_np_random(params, tables):
    env = EVSRMEnv(randomize=("mass", "wind", "load"), params=params, tables=tables)
    env.reset(seed=11)
    first = (env.scenario.speed_v.copy(), env.plant.params.vehicle.mass)
    env.reset(seed=11)
    assert np.array_equal(env.scenario.speed_v, first[0])
    assert env.plant.params.vehicle.mass == first[1]
    env.reset()  # the stream goes on: a new episode
    assert not np.array_equal(env.scenario.speed_v, first[0])
    assert 40.0 <= env.plant.params.vehicle.mass <= 60.0
    assert env.max_steps == 4000
    with pytest.raises(ValueError, match="random"):
        EVSRMEnv(scenario="paper_cycle", randomize=("mass",), params=params, tables=tables)


def test_set_params_refuses_a_new_motor(params, tables):
    env = EVSRMEnv(scenario=SHORT, params=params, tables=tables)
    with pytest.raises(ValueError, match="motor"):
        env.plant.set_params(params._replace(motor=params.motor._replace(r_s=3.0)))


def _make_short():
    return gym.make("EVSRM-v0", scenario=SHORT, control_dt=1e-3)


def test_gymnasium_sync_vector_env():
    envs = gym.vector.SyncVectorEnv([_make_short for _ in range(3)])
    obs, _ = envs.reset(seed=[1, 2, 3])
    for _ in range(5):
        obs, rew, term, trunc, _ = envs.step(envs.action_space.sample())
    assert obs.shape == (3, 13) and np.all(np.isfinite(obs)) and rew.shape == (3,)
    envs.close()


@pytest.mark.slow
def test_async_and_subprocess_vector_envs():
    from stable_baselines3.common.env_util import make_vec_env
    from stable_baselines3.common.vec_env import DummyVecEnv, SubprocVecEnv

    envs = gym.vector.AsyncVectorEnv([_make_short for _ in range(2)])
    obs, _ = envs.reset(seed=0)
    obs, *_ = envs.step(envs.action_space.sample())
    assert obs.shape == (2, 13)
    envs.close()
    for cls in (DummyVecEnv, SubprocVecEnv):
        venv = make_vec_env("EVSRM-v0", n_envs=2, vec_env_cls=cls, seed=0,
                            env_kwargs=dict(scenario=SHORT, control_dt=1e-3))
        venv.reset()
        obs, rew, done, info = venv.step(np.zeros((2, 2), np.float32))
        assert obs.shape == (2, 13) and np.all(np.isfinite(obs))
        venv.close()


def test_rgb_array_render_is_a_dashboard_frame(params, tables):
    env = EVSRMEnv(scenario=SHORT, control_dt=5e-3, params=params, tables=tables,
                   render_mode="rgb_array")
    env.reset(seed=0)
    for _ in range(20):
        env.step(env.physical_to_action(-5.0, 4.0))
    frame = env.render()
    assert frame.dtype == np.uint8 and frame.ndim == 3 and frame.shape[2] == 3
    assert frame.shape[0] > 200 and frame.shape[1] > 300 and frame.std() > 5  # not blank
    env.close()


def test_braking_regenerates_through_the_mirrored_window(params, tables):
    """A negative i_ref with braking=True excites [60° − θ_off, 60° − θ_on): negative torque, the
    kinetic energy paying part of the copper loss (DC energy < copper loss; at 0.4 m/s and 4 A
    the braking power is below the loss), and a faster stop than coasting."""
    speeds = {}
    for name, i_ref in (("coast", 0.0), ("brake", -4.0)):
        env = EVSRMEnv(scenario=SHORT, params=params, tables=tables, braking=True)
        env.reset(seed=0)
        env.plant.reset(v=0.4)
        e_dc = e_cu = torque = 0.0
        for _ in range(40):
            _, _, _, _, info = env.step(env.physical_to_action(-5.0, i_ref))
            e_dc += info["e_dc"]
            e_cu += info["e_cu"]
            torque += info["t_e_mean"]
        speeds[name] = env.plant.v
        if name == "brake":
            assert torque < 0.0 and e_dc < 0.9 * e_cu and info["i_ref"] == pytest.approx(-4.0)
    assert speeds["brake"] < speeds["coast"] - 0.05
    assert EVSRMEnv(scenario=SHORT, params=params, tables=tables,
                    braking=True).action_to_physical([0.0, -1.0]).i_ref == -6.0


def test_on_off_current_mode_adds_the_turn_off_angle(params, tables):
    env = EVSRMEnv(scenario=SHORT, control_dt=1e-3, action_mode="on_off_current",
                   params=params, tables=tables)
    assert env.action_space.shape == (3,) and env.observation_space.shape == (14,)
    assert env.action_to_physical([1.0, -1.0, 1.0]) == (10.0, 11.0, 6.0)
    a = env.physical_to_action(0.0, 3.0, theta_off_deg=30.0)
    assert env.action_to_physical(a) == pytest.approx((0.0, 30.0, 3.0), abs=1e-5)
    env.reset(seed=0)
    obs, _, _, _, info = env.step(a)
    assert info["theta_off_deg"] == pytest.approx(30.0, abs=1e-4)
    assert obs[11:].tolist() == pytest.approx(a.tolist())
    with pytest.raises(ValueError, match="theta_off_deg"):
        env.physical_to_action(0.0, 3.0)
    with pytest.raises(ValueError, match="theta_off_range_deg"):
        EVSRMEnv(action_mode="on_off_current", theta_off_range_deg=(5.0, 30.0), params=params,
                 tables=tables)
    with pytest.raises(ValueError, match="action_mode"):
        EVSRMEnv(action_mode="angles", params=params, tables=tables)


def test_on_off_current_mode_passes_the_checkers():
    from gymnasium.utils.env_checker import check_env
    from stable_baselines3.common.env_checker import check_env as sb3_check_env

    env = gym.make("EVSRM-v0", scenario=SHORT, control_dt=1e-3, action_mode="on_off_current",
                   braking=True).unwrapped
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        check_env(env)
        sb3_check_env(env, warn=True)


def test_trajectory_exports_to_csv(env, tmp_path):
    from ev_srm_env.env import HISTORY_FIELDS

    env.reset(seed=0)
    for _ in range(30):
        _, _, _, _, info = env.step(env.physical_to_action(-5.0, 4.0))
    path = tmp_path / "episode.csv"
    assert env.export_csv(path) == 30
    with open(path, encoding="utf-8") as fh:
        assert fh.readline().strip() == ",".join(HISTORY_FIELDS)
    data = np.loadtxt(path, delimiter=",", skiprows=1)
    assert data.shape == (30, len(HISTORY_FIELDS))
    last = dict(zip(HISTORY_FIELDS, data[-1], strict=True))
    assert last["time"] == pytest.approx(0.03) and last["v"] == pytest.approx(info["v"])
    assert last["distance"] == pytest.approx(info["distance"])
