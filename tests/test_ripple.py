"""The ripple map (:mod:`ev_srm_env.ripple`, fitted by :mod:`agents.ripple`), the ripple-compensated
2-DOF controller, and the torque mode's compensation (``torque_ripple``)."""

import json
import math

import gymnasium as gym
import numpy as np
import pytest

from agents.baselines import TUNED, RippleCompensatedPolicy, ShiftAdaptivePolicy
from agents.evaluate import evaluate, make_env
from agents.ripple import HARMONICS, MAP_PATH, features, fit_ripple_map, load_ripple_map
from ev_srm_env.params import paper_1hp_8_6

STROKE, DT = math.radians(15.0), 5e-3


def test_a_period_covering_whole_strokes_averages_every_harmonic_to_zero():
    """At ω = stroke/T_s a period covers one stroke exactly: each harmonic's mean is 0, and the
    two mean-offset columns stay; over a hundredth of a stroke the means are the harmonics at
    the period's start."""
    phase = np.linspace(0.0, 2 * math.pi, 7, endpoint=False)
    one_stroke = features(phase, STROKE / DT, np.full(7, 1.0), STROKE, DT)
    assert one_stroke.shape == (7, 2 + 6 * HARMONICS)
    np.testing.assert_allclose(one_stroke[:, 2:], 0.0, atol=1e-12)
    np.testing.assert_allclose(one_stroke[:, :2], 1.0)
    slow = features(phase, 1e-4 * STROKE / DT, np.full(7, 1.0), STROKE, DT)
    np.testing.assert_allclose(slow[:, 2], np.sin(phase), atol=1e-3)   # T·mean sin(φ)
    np.testing.assert_allclose(slow[:, 3], np.cos(phase), atol=1e-3)   # T·mean cos(φ)


def test_the_map_compensates_inside_its_fitted_ranges_only():
    m = load_ripple_map()
    phase, omega = np.full(4, 1.0), np.array([5.0, 5.0, 5.0, m.omega_max + 1.0])
    torque = np.array([0.0, 0.5, m.torque_max + 0.1, 0.5])
    d = m.deviation(phase, omega, torque)
    assert d[0] == 0.0 and d[2] == 0.0 and d[3] == 0.0 and d[1] != 0.0


@pytest.mark.slow
def test_the_shipped_map_is_what_the_fit_gives_and_names_its_plant():
    """``python scripts/fit_ripple.py`` reproduces the shipped file (the fit is deterministic),
    and the map explains most of the period-mean torque's deviation on the held-out seed."""
    shipped, fresh = load_ripple_map(), fit_ripple_map()
    # the least squares runs on OpenBLAS, whose kernels differ by CPU (DYNAMIC_ARCH): the
    # same data fit on another machine differs in the eighth digit (2e-8 seen), nowhere near
    # a coefficient's meaning (N·m per regressor, ~1e-3 and up)
    np.testing.assert_allclose(fresh.coef, shipped.coef, rtol=1e-6, atol=1e-12)
    assert fresh.r2 == pytest.approx(shipped.r2, abs=1e-9) and shipped.r2 > 0.8
    env = make_env("lut_2dof_rc", "ece15")
    assert shipped.check(env) is shipped


@pytest.mark.slow
def test_a_map_fitted_on_the_default_preset_serves_ev_srm_v2_and_not_v1():
    """The shipped map is EVSRM-v1's plant's: EVSRM-v2 refuses it, naming the remedy, and takes
    one fitted on its plant (measured: R² 0.70 on the held-out seed, 0.87 for the shipped)."""
    from ev_srm_env.params import get_preset

    with pytest.raises(ValueError, match=r"fit_ripple_map\(params=\.\.\.\)"):
        gym.make("EVSRM-v2", action_mode="torque", torque_ripple=True)
    fitted = fit_ripple_map(params=get_preset())
    assert fitted.r2 > 0.5
    env = gym.make("EVSRM-v2", action_mode="torque", torque_ripple=fitted)
    assert fitted.check(env) is fitted
    with pytest.raises(ValueError, match="fitted on another motor"):
        fitted.check(make_env("lut_2dof_rc", "ece15"))


@pytest.mark.slow
def test_the_compensated_controller_tracks_the_validation_cycles_better_at_no_more_copper():
    """ECE-15 and EUDC (validation, seeds 0–2): at least 12 % less speed RMSE than the 2-DOF
    controller it compensates, at no more copper loss."""
    for scenario in ("ece15", "eudc"):
        plain, _ = evaluate("lut_2dof", scenario, seeds=(0, 1, 2))
        comp, _ = evaluate("lut_2dof_rc", scenario, seeds=(0, 1, 2))
        assert comp["rmse"] < 0.88 * plain["rmse"], scenario
        assert comp["e_cu"] <= plain["e_cu"], scenario


def test_bad_maps_and_envs_are_refused(tmp_path):
    with pytest.raises(ValueError, match="obs_version=2"):
        RippleCompensatedPolicy(make_env("lut_2dof", "ece15"))
    other = paper_1hp_8_6()
    other = other._replace(motor=other.motor._replace(r_s=2.5))
    with pytest.raises(ValueError, match="another motor"):
        load_ripple_map().check(make_env("lut_2dof_rc", "ece15", params=other))
    bad = tmp_path / "map.json"
    bad.write_text("{}")
    with pytest.raises(ValueError, match="not a ripple map"):
        load_ripple_map(bad)
    data = json.loads(MAP_PATH.read_text())
    data["coef"] = data["coef"][:-1]
    bad.write_text(json.dumps(data))
    with pytest.raises(ValueError, match="coef"):
        load_ripple_map(bad)
    with pytest.raises(ValueError, match="two seeds"):
        fit_ripple_map(seeds=(0,))


def test_the_compiled_deviation_is_the_maps_features_times_its_coefficients():
    """:func:`ev_srm_env.kernels.control.ripple_deviation` against the NumPy model, inside and
    outside the fitted ranges, with the env's packed constants."""
    from ev_srm_env.kernels.control import ripple_deviation

    m = load_ripple_map()
    k = gym.make("EVSRM-v1", action_mode="torque", torque_ripple=True).unwrapped._k
    rng = np.random.default_rng(0)
    phase = rng.uniform(0.0, 2 * math.pi, 400)
    omega = rng.uniform(-5.0, 1.2 * m.omega_max, 400)
    torque = rng.uniform(-0.5, 1.2 * m.torque_max, 400)
    compiled = np.array([ripple_deviation(k, *x) for x in zip(phase, omega, torque, strict=True)])
    np.testing.assert_allclose(compiled, m.deviation(phase, omega, torque), rtol=1e-12,
                               atol=1e-14)
    assert np.count_nonzero(compiled) > 200 and np.count_nonzero(compiled == 0.0) > 50


def _lut_2dof_sa_in_the_env(scenario: str, ripple: bool):
    """The torque mode's base with ``lut_2dof_sa``'s speed loop, shift adaptation and (if
    ``ripple``) its ripple compensation, in the env's units K_p·r/GR and K_i·r/GR."""
    from agents.baselines import _inertia_gain

    tuned = TUNED["lut_2dof_sa"]
    env = make_env("lut_2dof_sa", scenario)
    j_gr_r = _inertia_gain(env.unwrapped.base_params)  # unrounded, as the policy's own gains
    kw = {k: v for k, v in ShiftAdaptivePolicy.env_kwargs.items() if k != "theta_off_deg"}
    return env, gym.make("EVSRM-v1", scenario=scenario, **kw, action_mode="torque",
                         torque_feedforward=True,
                         torque_kp=2 * tuned["zeta"] * tuned["omega_n"] * j_gr_r,
                         torque_ki=tuned["omega_n"] ** 2 * j_gr_r, torque_shift_adaptive=True,
                         torque_ripple=ripple)


@pytest.mark.slow
@pytest.mark.parametrize(("scenario", "gap_max"), [("ece15", 2e-4), ("paper_braking", 1e-3)])
def test_with_the_ripple_compensation_the_torque_modes_base_is_lut_2dof_sa(scenario, gap_max):
    """A zero correction drives as :class:`ShiftAdaptivePolicy` does from outside, to the
    float32 observation's resolution (m/s): on ECE-15 (no shift), and through paper_braking's
    20° and 30° shifts, where the window turns at the same periods and the compensation pauses
    (the rounding grows to 0.6 mm/s in the turns' transients); the RMSE agrees to 0.1 %;
    without the compensation the base drives ECE-15 measurably otherwise."""
    from ev_srm_env.kernels.layout import E_SA_TURNED

    outside, inside = _lut_2dof_sa_in_the_env(scenario, True)
    _, plain = _lut_2dof_sa_in_the_env(scenario, False)
    policy = ShiftAdaptivePolicy(outside)
    obs, _ = outside.reset(seed=0)
    policy.reset()
    inside.reset(seed=0)
    plain.reset(seed=0)
    v = {"out": [], "in": [], "plain": [], "ref": []}
    turned = {"out": [], "in": []}
    done = False
    while not done:
        obs, _, term, trunc, info = outside.step(policy.predict(obs)[0])
        v["out"].append(info["v"])
        v["ref"].append(info["v_ref"])
        v["in"].append(inside.step(np.zeros(1, np.float32))[4]["v"])
        v["plain"].append(plain.step(np.zeros(1, np.float32))[4]["v"])
        turned["out"].append(bool(policy.turned[0]))
        turned["in"].append(bool(inside.unwrapped._ep[E_SA_TURNED]))
        done = term or trunc
    v = {key: np.asarray(x) for key, x in v.items()}
    gap = np.abs(v["in"] - v["out"]).max()
    rmse = {key: float(np.sqrt(np.mean((v[key] - v["ref"]) ** 2))) for key in ("out", "in")}
    assert gap < gap_max, gap
    assert rmse["in"] == pytest.approx(rmse["out"], rel=1e-3)
    assert turned["in"] == turned["out"] and any(turned["in"]) == (scenario == "paper_braking")
    if scenario == "ece15":  # the compensation acts (at 0.38 m/s cruise it hardly does)
        assert np.abs(v["plain"] - v["in"]).max() > 10 * gap


def test_the_torque_modes_ripple_compensation_refuses_what_it_cannot_serve(tmp_path):
    with pytest.raises(ValueError, match="torque_ripple compensates the torque mode"):
        gym.make("EVSRM-v1", torque_ripple=True)
    with pytest.raises(TypeError, match="torque_ripple"):
        gym.make("EVSRM-v1", action_mode="torque", torque_ripple=1.5)
    with pytest.raises(ValueError, match="not a ripple map"):
        gym.make("EVSRM-v1", action_mode="torque", torque_ripple=tmp_path / "none.json")
    with pytest.raises(ValueError, match="another motor, converter"):
        gym.make("EVSRM-v1", action_mode="torque", torque_ripple=True, control_dt=2.5e-3)
    env = gym.make("EVSRM-v1", action_mode="torque", torque_ripple=str(MAP_PATH))
    assert env.unwrapped.ripple_map.coef.tolist() == load_ripple_map().coef.tolist()
    assert gym.make("EVSRM-v1", action_mode="torque").unwrapped.ripple_map is None

