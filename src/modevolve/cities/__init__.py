"""Cities: zone sets, peak travel-time and OD-frequency matrices (package data or a folder)."""

from modevolve.cities.city import BUILTIN_CITIES, City, load_city

__all__ = ["BUILTIN_CITIES", "City", "load_city"]
