"""Shared fixtures. Tests marked ``slow`` need the compiled kernels and are skipped when
``NUMBA_DISABLE_JIT=1`` (then the kernels run as plain Python, fine for the small cases only)."""

import os

import pytest

JIT_DISABLED = os.environ.get("NUMBA_DISABLE_JIT", "0") == "1"


def pytest_collection_modifyitems(config, items):
    if not JIT_DISABLED:
        return
    skip = pytest.mark.skip(reason="needs the compiled kernels (NUMBA_DISABLE_JIT=1)")
    for item in items:
        if "slow" in item.keywords:
            item.add_marker(skip)


@pytest.fixture(scope="session")
def params():
    from ev_srm_env.params import paper_1hp_8_6

    return paper_1hp_8_6()


@pytest.fixture(scope="session")
def tables(params):
    from ev_srm_env.magnetics import tables_from_motor

    return tables_from_motor(params)


INTEGRATORS = {"fixed": 0.0, "event": 1.0}
"""``SimParams.integrator`` values: the fixed sub-step and the event-driven integrator."""


@pytest.fixture(scope="session", params=list(INTEGRATORS), ids=list(INTEGRATORS))
def sim(request, params):
    """``paper_1hp_8_6`` (the ``params`` fixture) with each integrator: the tests that take it
    hold for both."""
    return params._replace(sim=params.sim._replace(integrator=INTEGRATORS[request.param]))
