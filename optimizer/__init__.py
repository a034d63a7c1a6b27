"""Shimmy design optimizer: per road-adhesion case, recommend the kingpin caster and the
transition-rod stiffnesses (or any model parameters) and prove the recommendation with a fresh
full-model check.

Entry point: :func:`recommend` -> list of :class:`Recommendation` (``to_dict()`` for JSON);
robust design over an uncertain box: :func:`recommend_robust` (box: :func:`build_box`).
Knows nothing of HTTP; the service and the CLI call this API.
"""

from .errors import BoundsError, OptimizerError, OptionError
from .evaluate import REFINE, SAMPLING, VERIFY, Fidelity
from .options import PRIORITY_NAMES, RecommendOptions
from .recommend import recommend, recommend_case
from .result import Recommendation
from .robust_recommend import recommend_robust
from .space import DesignSpace, build_space, mu_case, parse_bounds_text
from .uncertainty import UncertainBox, build_box

__all__ = [
    "PRIORITY_NAMES",
    "REFINE",
    "SAMPLING",
    "VERIFY",
    "BoundsError",
    "DesignSpace",
    "Fidelity",
    "OptimizerError",
    "OptionError",
    "Recommendation",
    "RecommendOptions",
    "UncertainBox",
    "build_box",
    "build_space",
    "mu_case",
    "parse_bounds_text",
    "recommend",
    "recommend_case",
    "recommend_robust",
]
