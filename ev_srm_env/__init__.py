"""ev-srm-env: an electric vehicle driven by a switched reluctance motor, as a simulation for
reinforcement learning.

The physics core is the compiled plant (:mod:`ev_srm_env.kernels`) of the paper in
``shared/paper.md``: a 4-phase 8/6 SRM with nonlinear flux and torque tables, an asymmetric
half-bridge with hysteresis current control, the shaft and gear coupling, and the longitudinal
vehicle dynamics. :class:`~ev_srm_env.plant.Plant` drives it from Python, and importing the
package registers the Gymnasium environments ``EVSRM-v0``, ``EVSRM-v1`` and ``EVSRM-v2``
(:class:`~ev_srm_env.env.EVSRMEnv`; v1 observes the reference acceleration and a speed-error
integral as well; ``obs_version=2`` adds the measured rotor angle's phase within a stroke; v2 is
v1 on the default preset ``paper_8_6_arcs``, v0 and v1 keep ``paper_1hp_8_6``).
"""

from gymnasium.envs.registration import register, registry

from .faults import fault_word
from .magnetics import MagneticTables, tables_from_file, tables_from_motor
from .params import DEFAULT_PRESET, PRESETS, LossParams, PlantParams, get_preset, paper_1hp_8_6
from .plant import PeriodResult, Plant
from .warmup import warmup

__version__ = "0.1.0"

# Gymnasium 1.x loads no entry points: registration happens on import. The episode's time limit
# is the scenario's, applied by the env itself (truncation), so no TimeLimit is registered. An
# id's plant is pinned: v0 and v1 keep the preset they were made with (the benchmark's), v2
# takes the default (DEFAULT_PRESET).
if "EVSRM-v0" not in registry:
    register(id="EVSRM-v0", entry_point="ev_srm_env.env:EVSRMEnv",
             vector_entry_point="ev_srm_env.vector:EVSRMVectorEnv",
             kwargs={"preset": "paper_1hp_8_6"})
if "EVSRM-v1" not in registry:  # v0 with the reference acceleration and error integral observed
    register(id="EVSRM-v1", entry_point="ev_srm_env.env:EVSRMEnv",
             vector_entry_point="ev_srm_env.vector:EVSRMVectorEnv",
             kwargs={"obs_version": 1, "preset": "paper_1hp_8_6"})
if "EVSRM-v2" not in registry:  # v1 on the default preset, paper_8_6_arcs
    register(id="EVSRM-v2", entry_point="ev_srm_env.env:EVSRMEnv",
             vector_entry_point="ev_srm_env.vector:EVSRMVectorEnv",
             kwargs={"obs_version": 1, "preset": "paper_8_6_arcs"})

__all__ = [
    "DEFAULT_PRESET",
    "PRESETS",
    "LossParams",
    "MagneticTables",
    "PeriodResult",
    "Plant",
    "PlantParams",
    "fault_word",
    "get_preset",
    "paper_1hp_8_6",
    "tables_from_file",
    "tables_from_motor",
    "warmup",
]
