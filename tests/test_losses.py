"""Losses beyond the paper (LossParams): converter device drops and iron loss, opt-in, in the
energy books."""

import math

import numpy as np
import pytest

from ev_srm_env.kernels import layout as L
from ev_srm_env.kernels.plant import _advance
from ev_srm_env.params import LossParams, PlantParams, eddy_conductance
from ev_srm_env.plant import Plant
from ev_srm_env.steady_state import (
    check_control_tables,
    control_fingerprint,
    load_control_tables,
    shipped_tables_path,
)

DEG = math.pi / 180
DROPS = LossParams(v_switch=1.0, v_diode=0.8)
IRON = LossParams(g_fe=0.01)  # R_fe = 100 Ω: the core takes about as much as the copper
BOTH = LossParams(v_switch=1.0, v_diode=0.8, g_fe=0.002)


def _books(plant, steps, period=2500, **kw):
    """Sum a run's outputs; returns them with the stored energies before and after."""
    before = plant.energy()
    total = np.zeros(L.N_OUT)
    for k in range(steps):
        res, _ = plant.step(-5 * DEG, 25 * DEG, 5.0 if k < 0.75 * steps else 0.0, period, **kw)
        total += np.array(res)
    return dict(zip(res._fields, total.tolist(), strict=True)), before, plant.energy()


@pytest.mark.slow
@pytest.mark.parametrize(("losses", "integrator"), [(DROPS, 0.0), (IRON, 0.0), (BOTH, 0.0),
                                                    (DROPS, 1.0)],
                         ids=["drops", "iron", "both", "drops-event"])
@pytest.mark.parametrize("faults", [0, {2: "stuck_on"}])
def test_energy_closes_with_device_drops_and_iron_loss(tables, losses, integrator, faults):
    """DC-link energy = copper + device + iron loss + electromagnetic work + Δ magnetic energy
    within 0.1 %, over 1 s from standstill that ends with the current off (so every phase
    demagnetises through the diodes or, stuck on, by freewheeling). The event-driven integrator
    has the device drops (not the iron loss: ``test_params`` checks it is refused)."""
    params = PlantParams(losses=losses)
    plant = Plant(params._replace(sim=params.sim._replace(integrator=integrator)), tables)
    t, before, after = _books(plant, 200, faults=faults, grade=0.02)
    assert t["e_dc"] > 50.0 and t["overflow"] == 0
    assert (t["e_device"] > 0.01 * t["e_dc"]) == (losses.v_switch > 0)
    assert (t["e_iron"] > 0.01 * t["e_dc"]) == (losses.g_fe > 0)
    electrical = (t["e_cu"] + t["e_device"] + t["e_iron"] + t["e_em"]
                  + after.magnetic - before.magnetic)
    assert electrical == pytest.approx(t["e_dc"], rel=1e-3)
    d_mech = (after.kinetic + after.elastic) - (before.kinetic + before.elastic)
    assert t["e_loss"] + t["e_grade"] + d_mech == pytest.approx(t["e_em"], rel=1e-3)


@pytest.mark.slow
def test_energy_closes_on_the_default_preset_with_both_losses_and_a_stuck_switch():
    """The default preset (pole arcs 21°/23° with their flat inductance zones, 15.5 V, 8 A)
    keeps the same books as ``paper_1hp_8_6`` above, within 0.1 %."""
    from ev_srm_env.params import get_preset

    plant = Plant(get_preset()._replace(losses=BOTH))
    t, before, after = _books(plant, 200, faults={2: "stuck_on"}, grade=0.02)
    assert t["e_dc"] > 50.0 and t["overflow"] == 0
    assert t["e_device"] > 0.01 * t["e_dc"] and t["e_iron"] > 0.005 * t["e_dc"]
    electrical = (t["e_cu"] + t["e_device"] + t["e_iron"] + t["e_em"]
                  + after.magnetic - before.magnetic)
    assert electrical == pytest.approx(t["e_dc"], rel=1e-3)
    d_mech = (after.kinetic + after.elastic) - (before.kinetic + before.elastic)
    assert t["e_loss"] + t["e_grade"] + d_mech == pytest.approx(t["e_em"], rel=1e-3)


def test_the_extended_version_without_losses_or_faults_is_the_paper_model(tables):
    """step_plant runs the paper's model in a compiled version of its own and the extensions in
    another (kernels.plant._advance(..., extended)): given no loss and no fault, the extended
    version computes the same trajectory to the bit (its sums to rounding) and books no device
    or iron loss. The shipped
    control tables serve the paper's model; a plant with losses (another fingerprint) refuses
    them."""
    runs = []
    for extended in (False, True):
        plant = Plant(PlantParams(), tables)
        plant.reset(v=0.2)
        plant._set_commands(-5 * DEG, 25 * DEG, 5.0, 0.0, 0.0, 0.0)
        trace = np.zeros((400, L.trace_width(plant.phases)))
        _advance(plant.state, plant.cmd, plant.p, plant.tables.current, plant.tables.torque,
                 plant.grid, 4000, plant.dt, plant.out, trace, 10, extended)
        assert plant.out[L.Y_E_DEVICE] == 0.0 and plant.out[L.Y_E_IRON] == 0.0
        runs.append((plant.out.copy(), trace, plant.state.copy()))
    (y0, trace0, x0), (y1, trace1, x1) = runs
    assert np.array_equal(x0, x1) and np.array_equal(trace0, trace1)  # the same trajectory
    assert np.allclose(y0, y1, rtol=1e-12, atol=0.0)  # sums fused differently: to rounding
    paper, lossy = Plant(PlantParams(), tables), Plant(PlantParams(losses=DROPS), tables)
    shipped = load_control_tables(shipped_tables_path("paper_1hp_8_6"))  # PlantParams()'s
    check_control_tables(paper, shipped)
    assert not np.array_equal(control_fingerprint(lossy), control_fingerprint(paper))
    with pytest.raises(ValueError, match="losses"):
        check_control_tables(lossy, shipped)


def _trace(losses, tables, n_sub=3000, **kw):
    """One held-speed run at 300 rpm traced every sub-step: result, i_k and u_k columns."""
    plant = Plant(PlantParams(losses=losses), tables)
    plant.reset(v=0.3)
    res, tr = plant.step(-5 * DEG, 25 * DEG, 4.0, n_sub, hold_speed=True, trace_every=1, **kw)
    q = plant.phases
    return plant, res, tr[:, L.TR_PHASE:L.TR_PHASE + q], tr[:, L.TR_PHASE + q:]


def test_device_loss_is_the_drop_times_the_current_that_flows(tables):
    """e_device against Σ (s·V_dc − u)·i·dt from the trace (s the link's sign, u the winding's
    voltage): the drop the conducting devices take, 2·V_sw switching on, V_sw + V_d
    freewheeling, 2·V_d returning energy, within 1 % (left-point against mean currents)."""
    plant, res, i, u = _trace(DROPS, tables)
    u_dc = plant.params.converter.u_dc
    link = np.where(u > 0.5 * u_dc, u_dc, np.where(u < -0.5 * u_dc, -u_dc, 0.0))
    drop = (link - u)[i > 0]
    assert set(np.round(np.unique(drop), 9)) <= {1.6, 1.8, 2.0}  # V_d + V_d, V_sw + V_d, 2·V_sw
    assert {1.6, 2.0} <= set(np.round(np.unique(drop), 9))  # diodes and switches both conduct
    assert np.sum((link - u) * i) * plant.dt == pytest.approx(res.e_device, rel=0.01)


def test_iron_loss_is_the_core_conductance_times_the_flux_rate_squared(tables):
    """e_iron against Σ G_fe·(dψ/dt)²·dt with dψ/dt = (u − R·i)/(1 + R·G_fe) from the traced
    winding voltage and magnetising current (the core-loss branch across the magnetising one),
    within 2 %; and the Steinmetz conversion G_fe = k_e·V/(N·A)²."""
    plant, res, i, u = _trace(IRON, tables)
    r, g = plant.params.motor.r_s, IRON.g_fe
    rate = (u - r * i) / (1.0 + r * g)
    conducting = (i > 0) | (u != 0)
    assert res.e_iron > 0.05 * res.e_cu
    assert np.sum(g * rate[conducting] ** 2) * plant.dt == pytest.approx(res.e_iron, rel=0.02)
    assert eddy_conductance(2.0, 1e-4, 100.0, 1e-4) == pytest.approx(2.0 * 1e-4 / 0.01 ** 2)
    with pytest.raises(ValueError, match="turns"):
        eddy_conductance(2.0, 1e-4, 0.0, 1e-4)


@pytest.mark.slow
def test_a_phase_decaying_through_its_core_loss_ends_at_zero_flux(tables):
    """At standstill a phase is excited, then its current reference dropped: the diodes return
    its energy until the terminal current would reverse, then the magnetising current closes
    through the core loss alone (τ = L·G_fe) and the flux ends exactly at zero (the floor),
    with the books closed: DC energy − copper − iron loss = −(the field energy it had)."""
    plant = Plant(PlantParams(losses=LossParams(g_fe=0.004)), tables)
    plant.reset(v=0.0, theta=5 * DEG)  # phase 0 inside its window, standing
    plant.step(-5 * DEG, 25 * DEG, 4.0, 1000, hold_speed=True)
    assert plant.psi[0] > 0.0
    stored = plant.energy().magnetic
    res, _ = plant.step(-5 * DEG, 25 * DEG, 0.0, 30_000, hold_speed=True)  # 60 ms
    assert np.all(plant.psi == 0.0)
    assert res.e_iron > 0.0 and res.e_dc < 0.0  # the diodes returned part of it to the link
    assert res.e_dc - res.e_cu - res.e_iron == pytest.approx(-stored, rel=1e-6)


@pytest.mark.parametrize(("losses", "match"), [
    (LossParams(v_switch=-0.1), "v_switch"), (LossParams(v_diode=math.nan), "v_diode"),
    (LossParams(g_fe=2.0), "g_fe"), (LossParams(v_switch=7.0), "half the bus voltage")])
def test_bad_losses_are_refused_by_name(losses, match):
    with pytest.raises(ValueError, match=match):
        PlantParams(losses=losses).check()
