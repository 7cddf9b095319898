"""The city world: map files (loading, checking, drawing), the taxi on a map in hop and drive modes.

What other worlds and users may import is listed in ``__all__``.
"""

from .citymap import MAPS_DIR, CityMap, load_map, loads_map
from .drive import CityDrive, FollowEdge
from .generate import city_document, generate_city, write_city
from .hop import CityHop
from .taxi_on_map import DEFAULT_MAP, TaxiOnMap

__all__ = [
    "MAPS_DIR",
    "CityMap",
    "load_map",
    "loads_map",
    "CityDrive",
    "city_document",
    "generate_city",
    "write_city",
    "FollowEdge",
    "CityHop",
    "DEFAULT_MAP",
    "TaxiOnMap",
]
