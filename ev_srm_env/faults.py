"""Phase faults of the converter, the SRM's best-known strength: its phases are independent.

A fault state is one integer word, two bits per phase: Σ_k code_k·4^k with the codes of
:data:`PHASE_FAULTS` (``kernels.layout.PHASE_*``). What each does is in
:mod:`ev_srm_env.kernels.converter`: ``open`` (both switches open-circuit), ``stuck_off`` (one
switch open), ``stuck_on`` (one switch short-circuited). Scenarios schedule them as events
(:func:`ev_srm_env.reference.make_scenario`'s ``faults``), the ``random`` scenario draws them with
the ``fault`` randomisation, and :meth:`ev_srm_env.plant.Plant.step` takes them directly.
"""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np

from .kernels import layout as L

PHASE_FAULTS = {"healthy": L.PHASE_HEALTHY, "open": L.PHASE_OPEN,
                "stuck_off": L.PHASE_STUCK_OFF, "stuck_on": L.PHASE_STUCK_ON}
"""Fault kinds by name and their codes."""
MAX_PHASES = 16
"""Phases a fault word can describe (two bits each, within a float's exact integers)."""


def fault_word(faults: Mapping[int, str] | int, phases: int = MAX_PHASES) -> int:
    """The fault word of ``faults``, a mapping of phase index (0 … ``phases`` − 1) to a kind of
    :data:`PHASE_FAULTS` (phases not named stay healthy), or a word already (an integer,
    checked). Raises ``ValueError`` naming a bad phase, kind or word, ``TypeError`` for
    anything else (a bool, a float, a string)."""
    if isinstance(faults, bool):
        raise TypeError(f"faults must be a mapping of phase to kind or a fault word, got "
                        f"{faults!r}")
    if isinstance(faults, (int, np.integer)):
        word = int(faults)
        if not 0 <= word < 4 ** phases:
            raise ValueError(f"fault word must be in [0, 4**{phases}) for {phases} phases, got "
                             f"{word}")
        return word
    if not isinstance(faults, Mapping):
        raise TypeError(f"faults must be a mapping of phase to kind (e.g. {{1: 'open'}}) or a "
                        f"fault word, got {faults!r}")
    word = 0
    for phase, kind in faults.items():
        if (isinstance(phase, bool) or not isinstance(phase, (int, np.integer))
                or not 0 <= phase < phases):
            raise ValueError(f"fault phase must be an integer in [0, {phases}), got {phase!r}")
        if kind not in PHASE_FAULTS:
            raise ValueError(f"fault kind of phase {phase} must be one of {sorted(PHASE_FAULTS)},"
                             f" got {kind!r}")
        word |= PHASE_FAULTS[kind] << (2 * int(phase))
    return word


def fault_kinds(word: int, phases: int) -> dict[int, str]:
    """The faulted phases of ``word`` and their kinds (healthy phases left out)."""
    names = {code: name for name, code in PHASE_FAULTS.items()}
    kinds = {k: names[(int(word) >> (2 * k)) & 3] for k in range(phases)}
    return {k: kind for k, kind in kinds.items() if kind != "healthy"}
