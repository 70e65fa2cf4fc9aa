"""Policies that drive ``ev_srm_env``: the paper's two controllers and the stronger classical
ones (:mod:`agents.baselines`), the evaluation harness (:mod:`agents.evaluate`), the training
callbacks (:mod:`agents.callbacks`) and the paper's experiments (:mod:`agents.paper`)."""

from .baselines import (
    FeedforwardPIPolicy,
    FeedforwardPPolicy,
    FixedAnglePolicy,
    LookupTablePolicy,
    PreviewLookupTablePolicy,
    RippleCompensatedPolicy,
    ShiftAdaptivePolicy,
    TwoDofPolicy,
)

__all__ = ["FeedforwardPIPolicy", "FeedforwardPPolicy", "FixedAnglePolicy", "LookupTablePolicy",
           "PreviewLookupTablePolicy", "RippleCompensatedPolicy", "ShiftAdaptivePolicy",
           "TwoDofPolicy"]
