"""The taxi world: Dietterich's 5x5 taxi with its rainy, fickle and continuing variants."""

from .taxi import Taxi, TaxiSettings

__all__ = ["Taxi", "TaxiSettings"]
