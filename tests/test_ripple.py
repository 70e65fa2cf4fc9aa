"""The ripple map (:mod:`agents.ripple`) and the ripple-compensated 2-DOF controller."""

import json
import math

import numpy as np
import pytest

from agents.baselines import RippleCompensatedPolicy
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
    np.testing.assert_allclose(fresh.coef, shipped.coef, rtol=1e-9, atol=1e-12)
    assert fresh.r2 == pytest.approx(shipped.r2, abs=1e-9) and shipped.r2 > 0.8
    env = make_env("lut_2dof_rc", "ece15")
    assert shipped.check(env) is shipped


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
