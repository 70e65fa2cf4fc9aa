"""The sensitivity study's machinery (agents.sensitivity): variants, their tables, and one edge
of the window the README states."""

import math
import re

import pytest

from agents.sensitivity import STUDY, run_variant, tables_for
from ev_srm_env.plant import Plant
from ev_srm_env.steady_state import check_control_tables


def test_every_parameter_studies_its_default_and_moves_what_it_names():
    from ev_srm_env.params import paper_1hp_8_6

    base = paper_1hp_8_6()
    for name, p in STUDY.items():
        assert p.default in p.values, name
        if p.apply is not None:
            assert p.apply(base, p.default) == base, name  # the default value is the preset
    assert STUDY["u_dc"].apply(base, 26.4).converter.u_dc == 26.4
    arcs = STUDY["arcs"].apply(base, 8.0).motor
    assert (arcs.beta_s + arcs.beta_r) / 2 == pytest.approx(base.motor.theta_aligned
                                                             - math.radians(8.0))


def test_tables_that_do_not_depend_on_the_variant_are_the_shipped_ones_relabelled():
    """Held-speed sweeps see no rotor friction or coupling drag: the drag variant reuses the
    shipped tables, accepted by its plant."""
    from ev_srm_env.params import paper_1hp_8_6

    params = STUDY["drag"].apply(paper_1hp_8_6(), 2.0)
    tables = tables_for(params, rebuild=False)
    check_control_tables(Plant(params), tables)


def test_bad_variants_are_refused():
    with pytest.raises(ValueError, match="unknown study parameter"):
        run_variant("voltage", 24.0)
    with pytest.raises(ValueError, match="u_dc"):
        run_variant("u_dc", -1.0)


@pytest.mark.slow
def test_a_flat_unaligned_zone_lets_the_normal_angles_reach_top_speed():
    """An 8° unaligned flat zone (pole arcs 21°/23°): the current under the fixed angles 1°/16°
    rises before the inductance does, so the normal controller reaches past 0.6 m/s and claim 2
    fails (the edge of the window the README states); the proposed controller still
    accelerates faster (claim 1)."""
    claims = {c.number: c for c in run_variant("arcs", 8.0)}
    assert not claims[2].holds and claims[1].holds
    normal = float(re.search(r"([\d.]+) vs ([\d.]+) m/s", claims[2].evidence).group(2))
    assert normal > 0.6


@pytest.mark.slow
def test_claim_5_measures_the_constant_power_range_past_the_tables_speeds():
    """The control tables stop at 850 rpm. A slow machine (an 8° flat zone either side of
    unaligned, a 16 V bus) keeps its power far beyond: claim 5's own envelopes reach 2000 rpm,
    and there the proposed controller's range is over 1.4× what the tables' speeds would show."""
    from agents.paper import constant_power_ratio, power_envelopes
    from ev_srm_env.params import paper_1hp_8_6

    params = STUDY["u_dc"].apply(STUDY["arcs"].apply(paper_1hp_8_6(), 8.0), 16.0).check()
    proposed, _ = power_envelopes(params)
    assert proposed.speed_rpm.max() == 2000.0
    keep = proposed.speed_rpm <= 850.0
    cut = proposed._replace(speed_rpm=proposed.speed_rpm[keep], torque=proposed.torque[keep])
    assert constant_power_ratio(proposed) > 1.4 * constant_power_ratio(cut)


def test_a_candidate_calibration_moves_the_studied_values_with_it():
    """``--around``: the bus voltage is studied at 0.8–1.2 × the candidate's (so ±10 % is
    among them), the other parameters at their values with the candidate's added."""
    from agents.sensitivity import study_values

    assert study_values("u_dc") == STUDY["u_dc"].values
    assert study_values("u_dc", {"u_dc": 15.0}) == (12.0, 13.5, 15.0, 16.5, 18.0)
    assert study_values("cruise", {"cruise": 0.40}) == (0.30, 0.34, 0.38, 0.40, 0.42, 0.46, 0.50)
    with pytest.raises(ValueError, match="unknown study parameter 'arc'"):
        run_variant("cruise", 0.38, around={"arc": 8.0})


@pytest.mark.parametrize(("around", "message"), [(["arc=8"], "unknown parameter 'arc'"),
                                                 (["u_dc=fast"], "needs a number")])
def test_the_script_refuses_a_bad_candidate_by_name(around, message, capsys):
    import sys
    from pathlib import Path

    sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "scripts"))
    import sensitivity

    with pytest.raises(SystemExit) as err:
        sensitivity.main(["--around", *around])
    assert err.value.code == 2 and message in capsys.readouterr().err


def test_each_calibration_is_its_preset():
    """``--preset NAME`` studies around ``CALIBRATIONS[NAME]``: those study values applied to
    the default preset are the preset itself, field for field."""
    from agents.sensitivity import CALIBRATIONS, params_for
    from ev_srm_env.params import PRESETS, get_preset

    assert set(CALIBRATIONS) <= set(PRESETS)
    for name, settings in CALIBRATIONS.items():
        assert params_for(settings) == get_preset(name), name


def test_a_preset_and_a_candidate_are_not_studied_at_once():
    import subprocess
    import sys
    from pathlib import Path

    out = subprocess.run([sys.executable, "scripts/sensitivity.py", "--preset", "paper_8_6_arcs",
                          "--around", "u_dc=15"], capture_output=True, text=True,
                         cwd=Path(__file__).parents[1])
    assert out.returncode == 2 and "give one of them" in out.stderr
