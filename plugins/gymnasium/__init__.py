"""The Gymnasium world: any Gymnasium environment as an hrlkit simulator."""

from .adapter import GymnasiumSimulator

__all__ = ["GymnasiumSimulator"]
