"""Property-based checks of the plant over random commands and starting states."""

import math

import numpy as np
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from ev_srm_env.kernels import layout as L
from ev_srm_env.plant import Plant

DEG = math.pi / 180
_PLANTS: dict = {}


def _plant(params, tables):
    if "p" not in _PLANTS:
        _PLANTS["p"] = Plant(params, tables)
    return _PLANTS["p"]


@settings(max_examples=25, deadline=None,
          suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(theta_on=st.floats(-15, 10), width=st.floats(5, 40), i_ref=st.floats(0, 6),
       v0=st.floats(-0.2, 0.8), f_load=st.floats(0, 80), grade=st.floats(-0.1, 0.1),
       offset=st.floats(-40, 40), soft=st.booleans())
def test_any_command_keeps_the_state_physical_and_energy_balanced(params, tables, theta_on, width,
                                                                  i_ref, v0, f_load, grade,
                                                                  offset, soft):
    plant = _plant(params, tables)
    plant.p[L.P_CHOP_LEVEL] = 0.0 if soft else -1.0
    plant.reset(v=v0)
    before = plant.energy()
    res, trace = plant.step(theta_on * DEG, (theta_on + width) * DEG, i_ref, 1500,
                            f_load=f_load, grade=grade, offset=offset * DEG, trace_every=50)
    assert np.all(np.isfinite(plant.state)) and np.all(np.isfinite(trace))
    assert np.all(plant.psi >= 0.0)  # the diodes: flux, hence current, never below zero
    modes = plant.state[L.X_PSI + plant.phases:]
    assert set(modes.tolist()) <= {0.0, 1.0, 2.0, 3.0}
    d_magnetic = plant.energy().magnetic - before.magnetic
    electrical = res.e_cu + res.e_em + d_magnetic
    # floor 0.1 mJ: the torque table is linear in i on a 0.05 A grid while T ∝ i² at tiny currents
    # (≤ 3e-4 N·m absolute, far inside 0.5 % of full scale but large relative to a near-zero
    # torque), so tiny energies carry that error
    assert abs(res.e_dc - electrical) <= 5e-3 * max(abs(res.e_dc), res.e_cu) + 1e-4
    assert res.overflow == 0
    plant.p[L.P_CHOP_LEVEL] = -1.0
