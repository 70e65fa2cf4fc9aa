"""Compiled kernels: ``@njit(cache=True)`` functions on floats and arrays only, SI units only.

The one entry the env calls is :func:`ev_srm_env.kernels.plant.step_plant`; the other modules hold
the pieces it is built from, one physical subsystem each.
"""
