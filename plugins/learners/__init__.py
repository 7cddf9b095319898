"""The learners: domain-free algorithms, one per module, each readable against its equations.

What experiments and users may import is listed in ``__all__``.
"""

from .active_policy_search import POLICY_SEARCH_TRANSFORM, ActivePolicySearchLearner, default_n_init
from .maxq_q import MaxQQ
from .mb_maxq import MBMaxQ
from .primitive_value import PrimitiveValue, ReturnValue
from .q_learning import QLearning
from .rar import RAR
from .vnav import VNav

__all__ = [
    "POLICY_SEARCH_TRANSFORM",
    "ActivePolicySearchLearner",
    "default_n_init",
    "MaxQQ",
    "MBMaxQ",
    "PrimitiveValue",
    "ReturnValue",
    "QLearning",
    "RAR",
    "VNav",
]
