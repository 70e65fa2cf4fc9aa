"""Compiled kernels: ``@njit(cache=True)`` functions on floats and arrays only, SI units only.

The one entry the env calls is :func:`ev_srm_env.kernels.plant.step_plant`; the other modules hold
the pieces it is built from, one physical subsystem each.
"""

FASTMATH = {"contract"}
"""numba fast-math flags of the plant's hot path: fused multiply-adds only. They change results
at the rounding level (about 1e-14 relative over 0.5 s of a 2 µs run) and make the sub-step
about 12 % faster; no flag that assumes finite values or reorders sums is set."""
