import math

import pytest

from ev_srm_env import params as P


def test_gear_ratio_follows_eq8(params):
    # eq 8: π·600·0.1 / (30·0.6) = 10.47, and it maps 0.6 m/s to 600 rpm (eqs 16-17)
    assert params.drivetrain.gear_ratio == pytest.approx(10.472, abs=1e-3)
    omega_m = params.drivetrain.gear_ratio * 0.6 / params.vehicle.r_wheel
    assert omega_m * 60 / (2 * math.pi) == pytest.approx(600.0)


def test_shaft_mode_is_well_damped_and_far_above_the_speed_loop(params):
    f_n, zeta = params.shaft_mode()
    assert f_n == pytest.approx(100.0)
    assert zeta == pytest.approx(0.7)
    assert 2 * math.pi * f_n > 50 * 10.0  # 10 rad/s speed loop


def test_default_preset_is_the_defaults_and_topologies_are_parameters():
    assert P.paper_1hp_8_6() == P.PlantParams()
    strokes = {name: math.degrees(P.get_preset(name).motor.stroke) for name in P.PRESETS}
    assert strokes == pytest.approx({"paper_1hp_8_6": 15.0, "paper_8_6_arcs": 15.0,
                                     "srm_6_4_3ph": 30.0, "srm_12_8_3ph": 15.0})
    assert P.get_preset("srm_6_4_3ph").motor.phases == 3


def test_the_pole_arc_preset_is_paper_1hp_8_6_with_its_arcs_bus_and_limit():
    """Only what its docstring says moves: arcs 21°/23° (inside Lawrenson's feasible triangle:
    β_s ≥ the stroke, β_r ≥ β_s, β_s + β_r ≤ the rotor pole pitch), 15.5 V, 8 A."""
    d, a = P.paper_1hp_8_6(), P.get_preset("paper_8_6_arcs")
    beta_s, beta_r = (math.degrees(x) for x in a.motor.pole_arcs)
    assert (beta_s, beta_r) == pytest.approx((21.0, 23.0))
    assert math.degrees(a.motor.stroke) <= beta_s <= beta_r
    assert beta_s + beta_r <= math.degrees(a.motor.period)
    assert (a.converter.u_dc, a.converter.i_max) == (15.5, 8.0)
    assert a.motor._replace(beta_s=0.0, beta_r=0.0) == d.motor
    assert a.converter._replace(u_dc=d.converter.u_dc, i_max=d.converter.i_max) == d.converter
    assert (a.vehicle, a.drivetrain, a.sim, a.losses) == (d.vehicle, d.drivetrain, d.sim,
                                                           d.losses)


@pytest.mark.parametrize("sub, field, value", [
    ("motor", "r_s", -1.0),
    ("motor", "l_d", 0.01),          # below l_q
    ("motor", "psi_m", 0.02),        # K1 ≤ 0
    ("motor", "phases", 2.5),
    ("motor", "stator_poles", 10.0),  # not a multiple of 2·phases
    ("motor", "j_m", float("nan")),
    ("converter", "u_dc", 0.0),
    ("converter", "band", 7.0),
    ("converter", "soft_chopping", 0.5),
    ("drivetrain", "k_sh", -5.0),
    ("vehicle", "mass", float("inf")),
    ("vehicle", "k_m", 0.9),
    ("vehicle", "c_0", -0.01),
    ("sim", "dt", 0.0),
    ("sim", "n_theta", 10.0),
    ("sim", "mech_every", 0.0),
])
def test_invalid_field_is_rejected_by_name(params, sub, field, value):
    bad = params._replace(**{sub: getattr(params, sub)._replace(**{field: value})})
    with pytest.raises(ValueError, match=field):
        bad.check()


def test_non_number_field_is_rejected(params):
    bad = params._replace(vehicle=params.vehicle._replace(mass="50"))
    with pytest.raises(ValueError, match="mass"):
        bad.check()


def test_coarse_dt_for_the_bus_voltage_is_rejected(params):
    # 200 V at 2 µs moves the current by 0.08 A per sub-step, more than half the 0.1 A band
    high_voltage = params._replace(converter=params.converter._replace(u_dc=200.0))
    with pytest.raises(ValueError, match="dt"):
        high_voltage.check()
    high_voltage._replace(sim=high_voltage.sim._replace(dt=2e-7)).check()


def test_unknown_preset_names_the_choices():
    with pytest.raises(ValueError, match="paper_1hp_8_6"):
        P.get_preset("nope")


def test_mechanical_step_too_coarse_for_the_shaft_is_rejected(params):
    j_load = params.load_inertia
    k_sh, d_sh = P.shaft_for_mode(300.0, 0.7, params.motor.j_m, j_load)
    stiff = params._replace(drivetrain=params.drivetrain._replace(k_sh=k_sh, d_sh=d_sh),
                            sim=params.sim._replace(dt=1e-5, mech_every=100.0))
    with pytest.raises(ValueError, match="mech_every"):
        stiff.check()
