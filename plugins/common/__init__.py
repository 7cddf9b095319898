"""The common world: terminations, abstractions, rewards, domains, behaviours and policies for any simulator."""

from .behaviours import ConstantAction, Controller
from .policies import LinearTanhPolicy

__all__ = ["ConstantAction", "Controller", "LinearTanhPolicy"]
