"""Bad input, refused clearly: every constructor argument, file, table and action; stepping past
an episode's end; copies of batched envs that continue exactly; random actions and scenarios
that keep the observation in its space."""

import copy
import functools
import math
import pickle

import gymnasium as gym
import numpy as np
import pytest

import ev_srm_env  # noqa: F401
from agents.vec_env import EVSRMVecEnv
from ev_srm_env import magnetics as M
from ev_srm_env import reference as R
from ev_srm_env import steady_state as S
from ev_srm_env.env import EVSRMEnv
from ev_srm_env.kernels import layout as L
from ev_srm_env.params import VehicleParams
from ev_srm_env.vector import EVSRMBatch, EVSRMVectorEnv

TORQUE = dict(action_mode="torque", braking=True)
SHORT = R.from_arrays([0.0, 0.05, 0.1], [0.0, 0.3, 0.3], name="short")  # 20 steps of 5 ms


# --- constructor arguments -----------------------------------------------------------------
@pytest.mark.parametrize("kwargs, error, field", [
    (dict(episode_s="20"), TypeError, "episode_s"),
    (dict(episode_s=None), TypeError, "episode_s"),
    (dict(episode_s=True), TypeError, "episode_s"),
    (dict(episode_s=4000.0), ValueError, "episode_s"),  # above the 3600 s bound
    (dict(control_dt="5e-3"), TypeError, "control_dt"),
    (dict(control_dt=5e-3 + 1j), TypeError, "control_dt"),
    (dict(theta_off_deg=None), TypeError, "theta_off_deg"),
    (dict(theta_on_range_deg=("a", 10.0)), TypeError, "theta_on_range_deg"),
    (dict(theta_on_range_deg=5.0), TypeError, "theta_on_range_deg"),
    (dict(theta_off_range_deg=(None, 30.0), action_mode="on_off_current"), TypeError,
     "theta_off_range_deg"),
    (dict(reward_weights={"i_rms": 1e300}), ValueError, "reward_weights"),
    (dict(reward_weights={"i_rms": True}), TypeError, "reward_weights"),
    (dict(reward_weights="i_rms"), TypeError, "reward_weights"),
    (dict(preview_s=(0.1, 0.2, 0.3 + 1j)), TypeError, "preview_s"),
    (dict(preview_s="abc"), TypeError, "preview_s"),
    (dict(overspeed_factor="2"), TypeError, "overspeed_factor"),
    (dict(overspeed_factor=1e300), ValueError, "overspeed_factor"),
    (dict(randomize="grade"), TypeError, "randomize"),
    (dict(action_mode=None), ValueError, "action_mode"),
    (dict(braking=1), TypeError, "braking"),
    (dict(obs_version=1.0), TypeError, "obs_version"),
    (dict(obs_version="1"), TypeError, "obs_version"),
    (dict(torque_feedforward="yes", **TORQUE), TypeError, "torque_feedforward"),
    (dict(torque_kp="1", **TORQUE), TypeError, "torque_kp"),
    (dict(torque_ki="1", **TORQUE), TypeError, "torque_ki"),
    (dict(random_drive=0.5j), TypeError, "random_drive"),
    (dict(params="paper_1hp_8_6"), TypeError, "params"),
    (dict(tables=np.zeros(3)), TypeError, "tables"),
    (dict(control_tables="shipped", **TORQUE), TypeError, "control_tables"),
    (dict(scenario=5), TypeError, "scenario"),
])
def test_bad_constructor_argument_is_refused_by_name(params, tables, kwargs, error, field):
    kw = dict(params=params, tables=tables)
    kw.update(kwargs)
    with pytest.raises(error, match=field):
        EVSRMEnv(**kw)


def test_numpy_scalars_are_accepted_where_numbers_are(params, tables):
    env = EVSRMEnv(params=params, tables=tables, episode_s=np.int64(20),
                   control_dt=np.float32(5e-3), theta_off_deg=np.float32(25.0),
                   theta_on_range_deg=np.array([-15.0, 10.0]), braking=np.True_,
                   obs_version=np.int64(1), overspeed_factor=np.int64(2),
                   random_drive=np.float64(0.5), reward_weights={"i_rms": np.float32(0.1)})
    assert env.episode_s == 20.0 and env.braking is True and env.obs_version == 1
    assert env.n_sub == 2500 and env.weights["i_rms"] == pytest.approx(0.1)
    torque = EVSRMEnv(params=params, tables=tables, torque_kp=np.int64(5), **TORQUE)
    assert torque.torque_kp == 5.0
    batch = EVSRMBatch(np.int64(2), np.False_, params=params, tables=tables)
    assert batch.num_envs == 2


@pytest.mark.parametrize("args, kwargs, error, field", [
    ((2.0,), {}, TypeError, "num_envs"),
    ((0,), {}, ValueError, "num_envs"),
    ((2, "yes"), {}, TypeError, "parallel"),
    ((2,), dict(episode_s="1"), TypeError, "episode_s"),
])
def test_bad_batch_argument_is_refused_by_name(args, kwargs, error, field):
    with pytest.raises(error, match=field):
        EVSRMBatch(*args, **kwargs)
    with pytest.raises(error, match=field):
        EVSRMVectorEnv(*args, **kwargs)


@pytest.mark.parametrize("make, error, field", [
    (lambda: R.from_arrays([0.0, 4000.0], [0.0, 0.5]), ValueError, "duration"),
    (lambda: R.from_arrays([0.0, 1.0], [0.0, 1e300]), ValueError, "speed"),
    (lambda: R.from_arrays(["0", "1"], [0.0, 0.5]), TypeError, "time"),
    (lambda: R.from_arrays([0.0, 1.0], [0.0, 0.5j]), TypeError, "speed"),
    (lambda: R.make_scenario("x", "1", [0, 1], [0, 0]), TypeError, "duration"),
    (lambda: R.random_scenario(np.random.default_rng(0), 1e5), ValueError, "duration"),
])
def test_bad_scenario_is_refused_by_name(make, error, field):
    with pytest.raises(error, match=field):
        make()


def test_scenario_accepts_numpy_scalars():
    s = R.make_scenario("x", np.float32(1.0), [0, 1], [0, 0.5])
    assert s.duration == 1.0


@pytest.mark.parametrize("field, value, error", [
    ("mass", "50", TypeError),
    ("mass", True, TypeError),
    ("mass", 50 + 0j, TypeError),
    ("mass", -1.0, ValueError),
])
def test_bad_params_field_is_refused_by_name(params, field, value, error):
    bad = params._replace(vehicle=params.vehicle._replace(**{field: value}))
    with pytest.raises(error, match=f"VehicleParams.{field}"):
        bad.check()


def test_params_accept_numpy_scalars(params):
    veh = params.vehicle._replace(mass=np.float32(50.0), c_0=np.int64(0))
    assert isinstance(veh.check(), VehicleParams)


# --- files ---------------------------------------------------------------------------------
def _grid_csv(rows):
    return "theta_deg,current,psi\n" + "".join(f"{t},{i},{p}\n" for t, i, p in rows)


def test_flux_csv_with_a_point_missing_and_another_repeated_is_refused(tmp_path):
    rows = [(t, i, 0.01 * i) for t in (0, 30, 60) for i in (0, 1, 2)]
    rows[4] = rows[5]  # (30°, 1 A) missing, (30°, 2 A) twice: the counts still match
    (tmp_path / "gap.csv").write_text(_grid_csv(rows))
    with pytest.raises(ValueError, match=r"repeated.*theta_deg=30.*current=2.*missing.*current=1"):
        M.load_flux_samples(tmp_path / "gap.csv")
    rows = [(t, i, 0.01 * i) for t in (0, 30, 60) for i in (0, 1, 2)]
    (tmp_path / "full.csv").write_text(_grid_csv(rows[::-1]))  # any order loads
    samples = M.load_flux_samples(tmp_path / "full.csv")
    assert np.all(np.diff(samples.theta) > 0) and np.all(np.diff(samples.current) > 0)


def test_speed_csv_with_a_byte_order_mark_loads(tmp_path):
    path = tmp_path / "bom.csv"
    path.write_bytes("\ufefftime_s,speed_mps\n0,0\n1,0.5\n".encode())
    s = R.from_csv(path)
    assert s.duration == 1.0 and s.v_max == 0.5


@pytest.mark.parametrize("text, match", [
    ("time_s,speed_mps\n0,0\n1,abc\n", "line 3"),
    ("time_s,speed_mps\n0,0\n1\n", "line 3"),
    ("time_s,speed_mps\n0,0\n4000,0.5\n", "duration"),
    ("time_s,speed_mps\n0,0\n1,-0.5\n", "speed"),
])
def test_bad_speed_csv_is_refused_naming_the_row(tmp_path, text, match):
    path = tmp_path / "bad.csv"
    path.write_text(text)
    with pytest.raises(ValueError, match=match):
        R.from_csv(path)


# --- control tables ------------------------------------------------------------------------
def _lut(tables, **changes):
    return tables._replace(lut=tables.lut._replace(**changes))


def _bad_tables():
    t = S.load_control_tables()
    lut, prop = t.lut, t.proposed
    hundred = lut.i_ref.copy()
    hundred[3, 10] = 100.0
    return [
        ("reversed speed axis", _lut(t, speed_rpm=lut.speed_rpm[::-1].copy()), "lut.speed_rpm"),
        ("100 A entry", _lut(t, i_ref=hundred), "lut.i_ref"),
        ("negated currents", _lut(t, i_ref=-lut.i_ref), "lut.i_ref"),
        ("torque x1000", _lut(t, torque=lut.torque * 1000), "lut.torque"),
        ("misshaped", _lut(t, theta_on_deg=lut.theta_on_deg[:, :-1].copy()), "lut.theta_on_deg"),
        ("sweep currents reversed", t._replace(proposed=prop._replace(i_ref=prop.i_ref[::-1])),
         "proposed.i_ref"),
        ("sweep torque x1000", t._replace(proposed=prop._replace(torque=prop.torque * 1000)),
         "proposed.torque"),
        ("NaN", _lut(t, i_rms=np.where(lut.i_rms > 3, np.nan, lut.i_rms)), "lut.i_rms"),
    ]


@pytest.mark.parametrize("case", range(8))
def test_implausible_control_tables_are_refused_at_load(tmp_path, case):
    _, bad, field = _bad_tables()[case]
    path = tmp_path / "bad.npz"
    S.save_control_tables(path, bad)
    with pytest.raises(ValueError, match=field.replace(".", r"\.")):
        S.load_control_tables(path)
    with pytest.raises(ValueError, match=field.replace(".", r"\.")):
        S.check_control_tables(EVSRMEnv().plant, bad)


def test_the_shipped_control_tables_pass():
    S.check_control_tables(EVSRMEnv().plant, S.load_control_tables())


# --- actions --------------------------------------------------------------------------------
@pytest.mark.parametrize("action, error", [
    ([True, False], TypeError),
    (np.array([True, False]), TypeError),
    ([0.5 + 1j, 0.0], TypeError),
    ("ab", TypeError),
    ([None, 0.0], TypeError),
    ([math.nan, 0.0], ValueError),  # NaN or inf: refused, as documented
    ([math.inf, 0.0], ValueError),
    ([0.0, 0.0, 0.0], ValueError),
])
def test_bad_action_is_refused(params, tables, action, error):
    env = EVSRMEnv(params=params, tables=tables)
    env.reset(seed=0)
    with pytest.raises(error, match="action"):
        env.step(action)


def test_bad_batch_actions_are_refused():
    env = EVSRMVectorEnv(2, episode_s=1.0)
    env.reset(seed=0)
    with pytest.raises(TypeError, match="actions"):
        env.step(np.ones((2, 2), dtype=bool))
    with pytest.raises(TypeError, match="actions"):
        env.step(np.ones((2, 2), dtype=complex))


def test_absurd_speeds_and_weights_keep_rewards_finite(params, tables):
    weights = dict.fromkeys(("i_rms", "ripple", "action_change", "error_sq", "action_sq",
                             "error_log"), 1e6)
    env = EVSRMEnv(params=params, tables=tables, scenario=R.from_arrays([0, 0.1], [100.0, 100.0]),
                   reward_weights=weights)
    env.reset(seed=0)
    env.plant.state[L.X_V] = -100.0  # as far from the reference as a state can be made
    _, reward, terminated, _, _ = env.step([1.0, 1.0])
    assert math.isfinite(reward) and terminated


# --- stepping past the end ------------------------------------------------------------------
def test_step_after_truncation_names_reset(params, tables):
    env = EVSRMEnv(params=params, tables=tables, scenario=SHORT)
    env.reset(seed=0)
    truncated = False
    for _ in range(env.max_steps):
        *_, truncated, _ = env.step([0.0, 0.0])
    assert truncated
    with pytest.raises(RuntimeError, match=r"reset\(\)"):
        env.step([0.0, 0.0])
    env.reset(seed=1)
    env.step([0.0, 0.0])  # a new episode steps again


def test_step_after_a_fault_names_reset(params, tables):
    env = EVSRMEnv(params=params, tables=tables, scenario=SHORT)
    env.reset(seed=0)
    env.plant.state[L.X_V] = 5.0  # over-speed at once
    _, _, terminated, _, info = env.step([0.0, 0.0])
    assert terminated and info["fault"] == "overspeed"
    with pytest.raises(RuntimeError, match=r"reset\(\)"):
        env.step([0.0, 0.0])


def test_batch_refuses_to_step_a_vehicle_past_its_end(params, tables):
    batch = EVSRMBatch(2, params=params, tables=tables, scenario=SHORT)
    active = np.ones(2, dtype=bool)
    with pytest.raises(RuntimeError, match=r"reset_one\(\)"):
        batch.step(np.zeros((2, 2)), active)  # never reset
    batch.reset_one(0)
    batch.reset_one(1)
    for _ in range(20):
        batch.step(np.zeros((2, 2)), active)
    with pytest.raises(RuntimeError, match=r"sub-envs \[0, 1\].*reset_one\(\)"):
        batch.step(np.zeros((2, 2)), active)
    batch.reset_one(1)
    batch.step(np.zeros((2, 2)), np.array([False, True]))  # the reset one steps on


def test_a_batch_pickled_with_other_array_layouts_is_refused(params, tables):
    """The compiled step does not check its bounds: a batch whose episode or control arrays
    are not this version's width (pickled by another version) is refused on unpickling."""
    batch = EVSRMBatch(2, params=params, tables=tables, scenario=SHORT)
    state = batch.__getstate__()
    pickle.loads(pickle.dumps(batch))  # this version's own: accepted
    for key, cut in (("ep", lambda a: a[:, :-1]), ("k", lambda a: a[:-1])):
        old = dict(state, **{key: cut(state[key])})
        with pytest.raises(ValueError, match="another version of ev_srm_env"):
            EVSRMBatch.__new__(EVSRMBatch).__setstate__(old)


def test_checked_envs_still_pass_the_checkers():
    from gymnasium.utils.env_checker import check_env
    from stable_baselines3.common.env_checker import check_env as sb3_check_env

    env = gym.make("EVSRM-v1", scenario=SHORT)
    check_env(env.unwrapped)
    sb3_check_env(env, warn=True)


# --- copies of batched envs -----------------------------------------------------------------
def _clone(env, how):
    return copy.deepcopy(env) if how == "deepcopy" else pickle.loads(pickle.dumps(env))


def _equal(x, y):
    if isinstance(x, dict):
        assert x.keys() == y.keys()
        for key in x:
            _equal(x[key], y[key])
    elif isinstance(x, (list, tuple)):
        assert len(x) == len(y)
        for a, b in zip(x, y, strict=True):
            _equal(a, b)
    else:
        np.testing.assert_array_equal(x, y)


@pytest.mark.slow
@pytest.mark.parametrize("how", ["deepcopy", "pickle"])
def test_copied_gymnasium_batch_continues_to_the_bit(how):
    env = gym.make_vec("EVSRM-v1", num_envs=3, vectorization_mode="vector_entry_point",
                       scenario=SHORT)
    env.reset(seed=5)
    rng = np.random.default_rng(0)
    for _ in range(7):  # mid-episode
        env.step(rng.uniform(-1, 1, (3, 2)))
    twin = _clone(env, how)
    ends = 0
    for _ in range(50):  # two autoresets at 20 steps each
        a = rng.uniform(-1.2, 1.2, (3, 2))
        r1, r2 = env.step(a), twin.step(a)
        _equal(r1, r2)
        ends += int(r1[3].any())
    assert ends == 2


@pytest.mark.slow
@pytest.mark.parametrize("how", ["deepcopy", "pickle"])
def test_copied_sb3_batch_continues_to_the_bit(how):
    env = EVSRMVecEnv(3, scenario=SHORT)
    env.seed(5)
    env.reset()
    rng = np.random.default_rng(0)
    for _ in range(7):
        env.step(rng.uniform(-1, 1, (3, 2)))
    twin = _clone(env, how)
    ends = 0
    for _ in range(50):
        a = rng.uniform(-1.2, 1.2, (3, 2))
        r1, r2 = env.step(a), twin.step(a)
        _equal(r1, r2)
        ends += int(r1[2].any())
    assert ends == 2


# --- random actions and scenarios -----------------------------------------------------------
hypothesis = pytest.importorskip("hypothesis")
st = hypothesis.strategies

_ACTION = st.one_of(st.sampled_from([-1.0, 1.0, 0.0, -1e300, 1e300, 1.5, -1.5]),
                    st.floats(-3.0, 3.0, allow_nan=False))


@st.composite
def _episodes(draw):
    mode = draw(st.sampled_from(["on_current", "on_off_current", "torque"]))
    n_act = {"on_current": 2, "on_off_current": 3, "torque": 1}[mode]
    n = draw(st.integers(2, 4))
    times = np.cumsum([0.0] + draw(st.lists(st.floats(0.0, 0.1), min_size=n - 1,
                                            max_size=n - 1)))
    times[-1] = max(times[-1], 0.02)
    speeds = draw(st.lists(st.floats(0.0, 1.0), min_size=n, max_size=n))
    actions = draw(st.lists(st.lists(_ACTION, min_size=n_act, max_size=n_act), min_size=1,
                            max_size=30))
    kw = dict(action_mode=mode, braking=draw(st.booleans()) or mode == "torque",
              obs_version=draw(st.sampled_from([0, 1])))
    return R.from_arrays(times, speeds), kw, actions, draw(st.integers(0, 2**31))


@pytest.mark.slow
@hypothesis.settings(max_examples=20, deadline=None)
@hypothesis.given(_episodes())
def test_random_actions_keep_observations_in_the_space(episode):
    scenario, kw, actions, seed = episode
    env = EVSRMEnv(scenario=scenario, **kw)
    obs, _ = env.reset(seed=seed)
    assert env.observation_space.contains(obs)
    for a in actions:
        obs, reward, terminated, truncated, _ = env.step(np.array(a))
        assert env.observation_space.contains(obs) and np.isfinite(obs).all()
        assert math.isfinite(reward)
        if terminated or truncated:
            obs, _ = env.reset()
    with pytest.raises(ValueError, match="action"):
        env.step(np.full(env.n_act, np.nan))


# --- the spawn start method -----------------------------------------------------------------
@pytest.mark.slow
def test_the_module_qualified_id_works_in_spawned_workers():
    make = functools.partial(gym.make, "ev_srm_env:EVSRM-v1", episode_s=1.0)
    envs = gym.vector.AsyncVectorEnv([make, make], context="spawn")
    try:
        obs, _ = envs.reset(seed=0)
        obs, reward, *_ = envs.step(np.zeros((2, 2), dtype=np.float32))
        assert obs.shape == (2, 16) and np.isfinite(reward).all()
    finally:
        envs.close()


def test_a_scenario_built_by_hand_is_checked(params, tables):
    good = R.paper_cycle()
    with pytest.raises(ValueError, match="duration"):
        EVSRMEnv(params=params, tables=tables, scenario=good._replace(duration=1e7))
    with pytest.raises(ValueError, match="speed"):
        EVSRMEnv(params=params, tables=tables,
                 scenario=good._replace(speed_v=good.speed_v * 1e300))
    with pytest.raises(ValueError, match="load"):
        EVSRMEnv(params=params, tables=tables, scenario=good._replace(load_f=np.array([np.nan])))


def test_set_reward_weights_checks_and_keeps_the_others(params, tables):
    env = EVSRMEnv(params=params, tables=tables, reward_weights={"i_rms": 0.5})
    env.set_reward_weights({"ripple": 0.2})
    assert env.weights["i_rms"] == 0.5 and env.weights["ripple"] == 0.2
    with pytest.raises(TypeError, match="reward_weights"):
        env.set_reward_weights("ripple")
    with pytest.raises(ValueError, match="reward_weights"):
        env.set_reward_weights({"ripple": 1e300})


# --- model files ---------------------------------------------------------------------------
@pytest.mark.parametrize("text", [
    '__import__("os").system("true")', "nn.Module.__subclasses__()", "dict(a=open('x'))",
    "(1).__class__", "dict(**{'a': 1})", "lambda: 0", "nn.functional.relu", "[x for x in ()]"])
def test_hyperparameter_expressions_run_no_code(text):
    from agents.train import parse_expression

    with pytest.raises(ValueError, match="policy_kwargs"):
        parse_expression(text)


def test_hyperparameter_expressions_read_what_rl_zoo_writes():
    import torch

    from agents.train import parse_expression

    assert parse_expression("dict(net_arch=dict(pi=[64], vf=[64]), activation_fn=nn.Tanh, "
                            "log_std_init=-3.5, ortho_init=False)") == {
        "net_arch": {"pi": [64], "vf": [64]}, "activation_fn": torch.nn.Tanh,
        "log_std_init": -3.5, "ortho_init": False}
    assert parse_expression("{'norm_obs': True, 'clip_obs': 10.0}", "normalize") == {
        "norm_obs": True, "clip_obs": 10.0}


def test_a_models_env_arguments_must_be_the_envs(tmp_path):
    import json
    import shutil

    from agents.evaluate import SHIPPED_AGENT, find_model

    folder = tmp_path / "agent"
    shutil.copytree(SHIPPED_AGENT.parent, folder)
    kwargs = json.loads((folder / "env_kwargs.json").read_text())
    assert find_model(folder).env_kwargs == kwargs
    (folder / "env_kwargs.json").write_text(json.dumps({**kwargs, "max_episode_steps": 5}))
    with pytest.raises(ValueError, match=r"env_kwargs.json: \['max_episode_steps'\]"):
        find_model(folder)
    (folder / "env_kwargs.json").write_text("[1, 2]")
    with pytest.raises(ValueError, match="env_kwargs.json: env arguments must be a mapping"):
        find_model(folder)


def test_an_episode_cut_short_by_a_wrapper_is_refused():
    from gymnasium.wrappers import TimeLimit

    from agents.evaluate import run_episode

    env = TimeLimit(gym.make("EVSRM-v1", scenario=SHORT), max_episode_steps=5)
    with pytest.raises(ValueError, match="ended after 5 of its 20 steps"):
        run_episode(env, lambda obs: np.zeros(2, dtype=np.float32), seed=0)
    record = run_episode(gym.make("EVSRM-v1", scenario=SHORT),
                         lambda obs: np.zeros(2, dtype=np.float32), seed=0)
    assert record["v"].size == 20

    class SkipTwo(gym.Wrapper):
        def step(self, action):
            out = self.env.step(action)
            return out if out[2] or out[3] else self.env.step(action)

    with pytest.raises(ValueError, match="stepped the env 20 times in 10 steps"):
        run_episode(SkipTwo(gym.make("EVSRM-v1", scenario=SHORT)),
                    lambda obs: np.zeros(2, dtype=np.float32), seed=0)
    # a fault ends an episode early and is no wrapper's doing: over-speed at full current
    fast = R.from_arrays([0.0, 5.0], [0.05, 0.05], name="slow_reference")
    faulted = run_episode(gym.make("EVSRM-v1", scenario=fast, overspeed_factor=1.5),
                          lambda obs: np.array([0.0, 1.0], dtype=np.float32), seed=0)
    assert faulted["fault"] and faulted["v"].size < 1000


def test_a_models_training_scenario_is_left_to_the_harness(tmp_path):
    import json
    import shutil

    from agents.evaluate import SHIPPED_AGENT, find_model

    folder = tmp_path / "agent"
    shutil.copytree(SHIPPED_AGENT.parent, folder)
    kwargs = json.loads((folder / "env_kwargs.json").read_text())
    (folder / "env_kwargs.json").write_text(json.dumps(
        {**kwargs, "scenario": "random", "randomize": ["grade"], "random_drive": 0.5}))
    assert find_model(folder).env_kwargs == kwargs
    (folder / "env_kwargs.json").write_text("{")
    with pytest.raises(ValueError, match="env_kwargs.json: not JSON"):
        find_model(folder)


def test_dict_valued_hyperparameters_are_taken_or_refused_by_name():
    from agents.train import algo_kwargs, normalize_kwargs

    assert normalize_kwargs({"normalize": {"norm_reward": False}}) == {"norm_reward": False}
    assert normalize_kwargs({"normalize": "True"}) == {} and normalize_kwargs({}) is None
    assert algo_kwargs({"policy_kwargs": {"net_arch": [64]}}, 1)["policy_kwargs"] == {
        "net_arch": [64]}
    for hp, field in (({"normalize": "3"}, "normalize"), ({"policy_kwargs": "[64]"},
                                                           "policy_kwargs"),
                      ({"learning_rate": "lin_abc"}, "learning_rate")):
        with pytest.raises(ValueError, match=field):
            algo_kwargs(hp, 1) if field != "normalize" else normalize_kwargs(hp)
