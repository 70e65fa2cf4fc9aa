"""Policies that drive ``ev_srm_env``: the paper's two controllers (:mod:`agents.baselines`),
the evaluation harness (:mod:`agents.evaluate`) and the paper's experiments
(:mod:`agents.paper`)."""

from .baselines import FixedAnglePolicy, LookupTablePolicy

__all__ = ["FixedAnglePolicy", "LookupTablePolicy"]
