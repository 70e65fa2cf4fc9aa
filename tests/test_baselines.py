"""The look-up tables and the paper's two controllers as policies."""

import math

import numpy as np
import pytest

from agents.baselines import FixedAnglePolicy, LookupTablePolicy
from agents.evaluate import episode_metrics, evaluate, make_env, make_policy, run_episode
from ev_srm_env import Plant
from ev_srm_env.reference import from_arrays
from ev_srm_env.steady_state import (
    DEFAULT_TABLES_PATH,
    SweepResult,
    control_fingerprint,
    load_control_tables,
    save_control_tables,
    select_turn_on,
    sweep,
)


@pytest.fixture(scope="module")
def shipped():
    """The shipped tables of ``EVSRM-v1``'s plant, the one ``make_env`` makes."""
    from ev_srm_env.params import paper_1hp_8_6

    return load_control_tables(plant=Plant(paper_1hp_8_6()))


@pytest.fixture(scope="module", params=["paper_8_6_arcs", "paper_1hp_8_6"])
def preset(request):
    """The presets whose control tables the package ships: the default and EVSRM-v1's."""
    return request.param


@pytest.fixture(scope="module")
def each_shipped(preset):
    return load_control_tables(plant=_plant(preset))


def _plant(preset):
    from ev_srm_env.params import get_preset

    return Plant(get_preset(preset))


def _toy_sweep():
    """Two speeds × two angles × three currents with known answers."""
    torque = np.array([[[1.0, 2.0, 3.0], [0.5, 1.5, 2.5]],
                       [[0.2, 0.4, 0.5], [0.3, 0.6, 0.8]]])
    i_rms = np.array([[[1.0, 2.0, 3.0], [0.4, 1.2, 2.0]],
                      [[1.0, 2.0, 3.0], [0.5, 1.0, 1.5]]])
    return SweepResult(np.array([100.0, 500.0]), np.array([-5.0, 1.0]), np.array([2.0, 4.0, 6.0]),
                       25.0, torque, np.zeros_like(torque), i_rms, np.zeros_like(torque))


def test_selection_takes_the_least_rms_current_that_reaches_the_torque():
    lut = select_turn_on(_toy_sweep(), [0.0, 1.0, 2.0, 3.0])
    # 100 rpm, 1 N·m: angle −5° needs 2 A at 1.0 A rms; 1° needs 3 A (halfway 0.5→1.5 N·m)
    # at 0.8 A rms, so 1° wins
    assert (lut.theta_on_deg[0, 1], lut.i_ref[0, 1], lut.i_rms[0, 1]) == (1.0, 3.0, 0.8)
    # 2 N·m: −5° at 4 A (2.0 A rms) vs 1° at 5 A (1.6 A rms)
    assert (lut.theta_on_deg[0, 2], lut.i_ref[0, 2]) == (1.0, 5.0)
    # 3 N·m only −5° reaches, at 6 A
    assert (lut.theta_on_deg[0, 3], lut.i_ref[0, 3], lut.torque[0, 3]) == (-5.0, 6.0, 3.0)
    # 500 rpm: 1 N·m is out of reach, so the largest torque (0.8 at 1°, 6 A) is chosen
    assert (lut.theta_on_deg[1, 1], lut.i_ref[1, 1], lut.torque[1, 1]) == (1.0, 6.0, 0.8)
    # zero torque takes no current, with the angle of the next command (no jump at 0)
    assert lut.i_ref[0, 0] == 0.0 and lut.theta_on_deg[0, 0] == lut.theta_on_deg[0, 1]
    with pytest.raises(ValueError, match="torque_cmd"):
        select_turn_on(_toy_sweep(), [1.0, 0.5])


def test_shipped_tables_are_the_selection_of_their_own_sweep(each_shipped, preset):
    shipped = each_shipped
    again = select_turn_on(shipped.proposed, shipped.lut.torque_cmd)
    for a, b in zip(again, shipped.lut, strict=True):
        np.testing.assert_array_equal(a, b)
    assert np.array_equal(shipped.fingerprint, control_fingerprint(_plant(preset)))


@pytest.mark.slow
def test_shipped_tables_match_a_fresh_sweep_of_their_plant(each_shipped, preset):
    """If the physics changes, the package data is stale: rebuild it with
    ``scripts/build_lut.py --preset NAME --out ev_srm_env/data/control_tables_NAME.npz``."""
    plant = _plant(preset)
    s = int(np.argmin(np.abs(each_shipped.proposed.speed_rpm - 300.0)))
    for res in each_shipped[:4]:
        fresh = sweep(plant, res.speed_rpm[s:s + 1], res.theta_on_deg, res.i_ref,
                      res.theta_off_deg)
        np.testing.assert_allclose(fresh.torque[0], res.torque[s], rtol=1e-6, atol=1e-9)
        np.testing.assert_allclose(fresh.i_rms[0], res.i_rms[s], rtol=1e-6, atol=1e-9)


@pytest.mark.slow
def test_table_entries_deliver_their_torque_in_the_plant(each_shipped, preset):
    """An independent check of the selection and its interpolation along the 0.5 A current
    grid: run the chosen (θ_on, i_ref) at constant speed and get the commanded torque back."""
    shipped = each_shipped
    lut, plant = shipped.lut, _plant(preset)
    errors = []
    for s in range(0, lut.speed_rpm.size, 2):
        for k in range(3, lut.torque_cmd.size, 4):
            if lut.torque[s, k] < lut.torque_cmd[k]:
                continue  # out of reach at this speed: the table holds the largest torque
            got = sweep(plant, [lut.speed_rpm[s]], [lut.theta_on_deg[s, k]], [lut.i_ref[s, k]],
                        shipped.proposed.theta_off_deg).torque[0, 0, 0]
            errors.append(abs(got / lut.torque_cmd[k] - 1))
    # measured: 28 entries in reach, median 1.3 %, worst 5.4 % (the default, whose steeper
    # overlap ramp the 0.5 A grid interpolates less well); 50, 0.3 % and 7.9 % (paper_1hp_8_6)
    count, median = {"paper_8_6_arcs": (25, 0.02), "paper_1hp_8_6": (30, 0.01)}[preset]
    assert len(errors) > count
    assert np.median(errors) < median and max(errors) < 0.10


def test_tables_round_trip_and_bad_files_are_named(shipped, tmp_path):
    path = tmp_path / "t.npz"
    save_control_tables(path, shipped, command="test")
    back = load_control_tables(path)
    np.testing.assert_array_equal(back.lut.i_ref, shipped.lut.i_ref)
    assert back.fixed.theta_off_deg == shipped.fixed.theta_off_deg == 16.0
    np.savez(tmp_path / "bad.npz", x=np.zeros(2))
    with pytest.raises(ValueError, match="missing"):
        load_control_tables(tmp_path / "bad.npz")
    assert DEFAULT_TABLES_PATH.is_file()


def test_policies_refuse_an_env_they_do_not_fit(shipped):
    with pytest.raises(ValueError, match="theta_off_deg=16"):
        FixedAnglePolicy(make_env(None, "paper_cycle"), shipped)
    with pytest.raises(ValueError, match="theta_off_deg=25"):
        LookupTablePolicy(make_env("fixed", "paper_cycle"), shipped)
    with pytest.raises(ValueError, match="on_current"):
        LookupTablePolicy(make_env("lut", "paper_cycle", action_mode="on_off_current"), shipped)
    with pytest.raises(ValueError, match="theta_on_range"):
        LookupTablePolicy(make_env("lut", "paper_cycle", theta_on_range_deg=(-5.0, 10.0)),
                          shipped)
    from ev_srm_env.params import paper_1hp_8_6

    p = paper_1hp_8_6()
    other = p._replace(converter=p.converter._replace(u_dc=48.0))
    with pytest.raises(ValueError, match="another motor"):
        LookupTablePolicy(make_env("lut", "paper_cycle", params=other), shipped)


def test_predict_is_sb3_shaped_and_its_state_is_the_integrator(shipped):
    env = make_env("lut", "paper_cycle")
    pol = LookupTablePolicy(env, shipped)
    obs, _ = env.reset(seed=0)
    names = env.unwrapped.obs_fields
    obs = obs.copy()
    obs[names.index("v_ref")] = 0.5  # 0.3 m/s of error at rest: full torque
    action, state = pol.predict(obs)
    assert action.shape == (2,) and action.dtype == np.float32 and state.shape == (1,)
    assert env.action_space.contains(action)
    phys = env.unwrapped.action_to_physical(action)
    assert phys.i_ref == pytest.approx(6.0, abs=0.05)  # the torque limit at rest is 6 A's
    # saturated in the error's direction: the integrator is frozen (anti-windup)
    _, again = pol.predict(obs, state=state)
    assert again == state
    small = obs.copy()
    small[names.index("v_ref")] = 0.01  # 6 mm/s of error: far from saturation
    batch, state2 = pol.predict(np.stack([small, small]), state=None)
    assert batch.shape == (2, 2) and state2.shape == (2,)
    # the integrator grows by K_i·T_s·e under a constant error, and episode_start clears it
    _, grown = pol.predict(np.stack([small, small]), state=state2)
    error = 0.01 * env.unwrapped.v_scale * pol.speed_ratio
    np.testing.assert_allclose(grown - state2, pol.ki * pol.ts * error)
    _, cleared = pol.predict(np.stack([small, small]), state=grown, episode_start=[True, False])
    assert cleared[0] < cleared[1]
    pol.reset()
    with pytest.raises(ValueError, match="observation"):
        pol.predict(np.zeros(5))


def test_negative_torque_brakes_only_when_the_env_allows_it(shipped):
    for braking in (True, False):
        env = make_env("fixed", "paper_cycle", braking=braking)
        pol = FixedAnglePolicy(env, shipped)
        theta_on, i_ref = pol.command(np.array([-0.5, 0.5]), np.array([30.0, 30.0]))
        assert i_ref[1] > 0 and theta_on[1] == 1.0
        assert (i_ref[0] < 0) if braking else (i_ref[0] == 0.0)
        low, high = pol.torque_limits(np.array([30.0]))
        assert high[0] > 2.0 and ((low[0] < -1.0) if braking else (low[0] == 0.0))


@pytest.mark.slow
@pytest.mark.parametrize("name", ["fixed", "lut"])
def test_a_small_step_overshoots_as_the_pi_design_says(name):
    """Critically damped poles at ω_n = 10 rad/s with the PI's zero at ω_n/2: a small step
    overshoots by e^(−2) = 13.5 % at t = 2/ω_n = 0.2 s. This checks the gains and the inertia
    they were designed on against the plant."""
    scenario = from_arrays([0, 0.5, 2.0, 2.0, 3.0], [0, 0.3, 0.3, 0.32, 0.32])
    env = make_env(name, scenario)
    rec = run_episode(env, make_policy(name, env), seed=0)
    k = int(np.searchsorted(rec["time"], 2.0))
    rel = (rec["v"][k:] - 0.32) / 0.02
    assert rel.max() == pytest.approx(math.exp(-2), abs=0.03)
    assert rec["time"][k + int(np.argmax(rel))] - 2.0 == pytest.approx(0.2, abs=0.03)


def test_sb3_evaluate_policy_takes_a_baseline(shipped):
    from stable_baselines3.common.evaluation import evaluate_policy
    from stable_baselines3.common.monitor import Monitor

    env = Monitor(make_env("fixed", from_arrays([0, 0.05], [0.0, 0.0])))
    mean, _ = evaluate_policy(FixedAnglePolicy(env, shipped), env, n_eval_episodes=1)
    assert mean == 0.0  # at rest, tracking a standstill: the reward is 0 every step


def test_preview_leans_the_setpoint_towards_the_reference_ahead(shipped):
    env = make_env("lut", "paper_cycle")
    names = env.unwrapped.obs_fields
    obs, _ = env.reset(seed=0)
    obs = obs.copy()
    obs[names.index("v_ref")], obs[names.index("preview_1")] = 0.0, 0.5
    plain, _ = LookupTablePolicy(env, shipped).predict(obs)
    ahead, _ = LookupTablePolicy(env, shipped, preview=0.3).predict(obs)
    # the plain controller sees no error; with preview, 0.3 × 0.5 of v_scale of it
    assert env.unwrapped.action_to_physical(plain).i_ref == 0.0
    assert env.unwrapped.action_to_physical(ahead).i_ref > 1.0
    for bad in (-0.1, 1.5, float("nan")):
        with pytest.raises(ValueError, match="preview"):
            LookupTablePolicy(env, shipped, preview=bad)


@pytest.mark.slow
def test_preview_cuts_the_paper_cycle_error_at_no_more_copper_loss(shipped):
    """The docstring's figure: w = 0.3 cuts the RMSE by about 28 % with about 4 % less copper
    loss on the paper's cycle (seed 0)."""
    env = make_env("lut", "paper_cycle")
    plain = episode_metrics(run_episode(env, LookupTablePolicy(env, shipped), seed=0))
    ahead = episode_metrics(run_episode(env, LookupTablePolicy(env, shipped, preview=0.3),
                                        seed=0))
    assert ahead["rmse"] == pytest.approx(0.72 * plain["rmse"], rel=0.05)
    assert ahead["e_cu"] == pytest.approx(0.96 * plain["e_cu"], rel=0.02)


def test_tuned_settings_are_the_tuning_records_choice():
    """agents.baselines.TUNED holds the settings the tuning records lead to under the tuning's
    own rule (tune_baselines.choose), over a grid that brackets each choice: the full run's
    results/baseline_tuning.csv, and ``--only``'s results/tuning_*/baseline_tuning.csv for the
    controllers tuned later (each controller in one record, every setting of its grid once)."""
    import csv
    from pathlib import Path

    from agents.baselines import TUNED
    from agents.commands.tune_baselines import GRID, choose, settings

    results = Path(__file__).resolve().parents[1] / "results"
    rows, ref_faults = [], set()
    for path in [results / "baseline_tuning.csv", *sorted(results.glob("tuning_*/*.csv"))]:
        with open(path, newline="") as f:
            table = list(csv.DictReader(f))
        ref_faults.add(int(next(r["faults"] for r in table if r["controller"] == "lut")))
        rows += [(r["controller"], {k: float(r[k]) for k in GRID[r["controller"]][0]},
                  float(r["rmse_ratio"]), float(r["copper_ratio"]), int(r["faults"]))
                 for r in table if r["controller"] in GRID]
    assert len(ref_faults) == 1  # every record measured the same reference
    ref_faults = ref_faults.pop()
    for name, setting in TUNED.items():
        assert choose(rows, name, ref_faults) == setting, name
        assert [r[1] for r in rows if r[0] == name] == settings(name), name
        for key, value in setting.items():  # not at the grid's upper edge
            assert value < max(v for stage in GRID[name] for v in stage[key]) \
                or key != "omega_n", (name, key)
        first = [r for r in rows if r[0] == name][:len(settings(name, stages=1))]
        for stage in GRID[name][1:]:  # a later stage holds the first one's choice
            held = {k: v[0] for k, v in stage.items() if len(v) == 1}
            assert held.items() <= choose(first, name, ref_faults).items(), (name, held)
    sa_loop = {k: v[0] for k, v in GRID["lut_2dof_sa"][0].items() if k in ("omega_n", "zeta")}
    assert sa_loop == TUNED["lut_2dof_rc"]  # the detector was tuned on lut_2dof_rc's loop
    assert choose([("x", {"a": 1.0}, 0.5, 1.01, 0)], "x", 0) is None  # over the copper


def test_the_tuning_grids_stages_name_the_same_arguments(monkeypatch):
    from agents.commands import tune_baselines

    assert tune_baselines.settings("lut_2dof_rc")[:2] == [{"omega_n": 25.0, "zeta": 1.0},
                                                         {"omega_n": 30.0, "zeta": 1.0}]
    sa = tune_baselines.settings("lut_2dof_sa")  # the chosen detector's ω_n 25, ζ 1 once
    assert len(sa) == 36 + 20 - 1 + 4 and len({tuple(s.items()) for s in sa}) == len(sa)
    monkeypatch.setitem(tune_baselines.GRID, "x", ({"a": (1.0,)}, {"b": (2.0,)}))
    with pytest.raises(ValueError, match=r"GRID\['x'\]: every stage names \['a'\]"):
        tune_baselines.settings("x")


@pytest.mark.slow
def test_a_short_feed_forward_horizon_cuts_the_cycle_error_to_a_quarter():
    """ff_preview's docstring: on ECE-15 the feed-forward + P controller's speed RMSE with the
    reference's slope over 0.01 s is about a quarter of the one over 0.1 s (0.43 against 1.70
    mm/s at ω_n = 60 rad/s), at about the same copper loss."""
    from agents.baselines import make_baseline

    (short, _), (long, _) = (evaluate(make_baseline("lut_ffp", omega_n=60.0, horizon=h),
                                      "ece15") for h in (0.01, 0.1))
    assert short["rmse"] == pytest.approx(0.25 * long["rmse"], rel=0.15)
    assert short["e_cu"] == pytest.approx(long["e_cu"], rel=0.03)


def test_the_feed_forward_horizon_is_the_envs_first_preview_time():
    from agents.baselines import TUNED, TwoDofPolicy, ff_preview, make_baseline

    assert ff_preview(0.03) == (0.03, 0.2, 0.3)
    for bad in (0.0, 0.2, -1.0, float("nan")):
        with pytest.raises(ValueError, match="horizon"):
            ff_preview(bad)
    policy = make_baseline("lut_2dof", make_env("lut"), horizon=0.03)  # makes its own env
    assert policy.env.preview.tolist() == [0.03, 0.2, 0.3]
    assert policy.env_kwargs["preview_s"] == (0.03, 0.2, 0.3)
    assert TwoDofPolicy.env_kwargs["preview_s"] == ff_preview(TUNED["lut_2dof"]["horizon"])
    with pytest.raises(ValueError, match="preview_s=\\(0.03, 0.2, 0.3\\)"):
        TwoDofPolicy(make_env("lut"), horizon=0.03)


SHIPPED = sorted(p.stem.removeprefix("control_tables_")
                 for p in DEFAULT_TABLES_PATH.parent.glob("control_tables_*.npz"))


def test_the_package_ships_tables_for_the_calibrated_presets_only():
    from agents.sensitivity import CALIBRATIONS

    assert SHIPPED == sorted({"paper_1hp_8_6", *CALIBRATIONS})


@pytest.mark.slow
@pytest.mark.parametrize("preset", SHIPPED)
def test_each_shipped_table_file_is_a_fresh_build_of_its_preset(preset):
    """``build_lut.py --preset NAME`` rebuilds ``data/control_tables_NAME.npz``: the same grids
    (currents to the limit, torque commands past the proposed peak), the same selection, the
    same sweep at 300 rpm; and a plant of that preset finds the file by itself."""
    from ev_srm_env.params import get_preset
    from ev_srm_env.steady_state import currents_to_limit, shipped_tables_path, torque_commands_past

    params = get_preset(preset)
    plant = Plant(params)
    tables = load_control_tables(shipped_tables_path(preset))
    assert np.array_equal(tables.fingerprint, control_fingerprint(plant))
    assert tuple(tables.proposed.i_ref) == currents_to_limit(params.converter.i_max)
    assert tuple(tables.lut.torque_cmd) == torque_commands_past(tables.proposed.torque.max())
    again = select_turn_on(tables.proposed, tables.lut.torque_cmd)
    for a, b in zip(again, tables.lut, strict=True):
        np.testing.assert_array_equal(a, b)
    s = int(np.argmin(np.abs(tables.proposed.speed_rpm - 300.0)))
    for res in tables[:4]:
        fresh = sweep(plant, res.speed_rpm[s:s + 1], res.theta_on_deg, res.i_ref,
                      res.theta_off_deg)
        np.testing.assert_allclose(fresh.torque[0], res.torque[s], rtol=1e-6, atol=1e-9)
    found = load_control_tables(plant=plant)
    np.testing.assert_array_equal(found.lut.i_ref, tables.lut.i_ref)


def test_the_env_and_baselines_find_a_presets_shipped_tables_and_refuse_a_plant_without():
    """With no tables given, the torque mode and the paper's controllers serve the shipped
    tables of the env's preset (to 8 A, reaching 3.82 N·m, for ``paper_8_6_arcs`` in an
    ``EVSRM-v1`` env); a preset the package ships none for is refused with the remedy, not
    served another's."""
    from ev_srm_env.env import EVSRMEnv
    from ev_srm_env.params import get_preset

    params = get_preset("paper_8_6_arcs")
    env = EVSRMEnv(params=params, scenario="paper_cycle", action_mode="torque", braking=True)
    found = load_control_tables(plant=env.plant)
    assert found.proposed.i_ref[-1] == 8.0  # paper_1hp_8_6's stop at 6 A
    assert env.t_cmd_max == pytest.approx(float(found.lut.torque.max()))
    first = load_control_tables(plant=Plant(get_preset("paper_1hp_8_6")))
    assert abs(env.t_cmd_max - float(first.lut.torque.max())) > 0.1
    policy = LookupTablePolicy(make_env("lut", "paper_cycle", params=params))
    np.testing.assert_array_equal(policy.motoring.i_ref, found.lut.i_ref)
    for policy_name in ("fixed", "lut"):
        with pytest.raises(ValueError, match="ships control tables for the presets"):
            make_policy(policy_name, make_env(policy_name, "paper_cycle",
                                              params=get_preset("srm_6_4_3ph")))
    with pytest.raises(ValueError, match="a path or a plant, not both"):
        load_control_tables(DEFAULT_TABLES_PATH, plant=env.plant)


def test_an_unreadable_shipped_table_file_is_named(tmp_path, monkeypatch):
    import ev_srm_env.steady_state as S

    (tmp_path / "control_tables_broken.npz").write_bytes(b"not a zip")
    monkeypatch.setattr(S, "DATA_DIR", tmp_path)
    with pytest.raises(ValueError, match="control_tables_broken.npz: unreadable"):
        S.load_control_tables(plant=Plant())


@pytest.mark.slow
def test_the_lut_controller_drives_the_pole_arc_preset_from_its_shipped_tables():
    from ev_srm_env.params import get_preset

    metrics, _ = evaluate("lut", "paper_cycle", seeds=(0,),
                          env_kwargs={"params": get_preset("paper_8_6_arcs")})
    assert metrics["faults"] == 0 and metrics["rmse"] < 0.05
