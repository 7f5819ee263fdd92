"""Roads: the hump profiles, tyre enveloping, streets of humps and the seed's road.

Imports `core` only. Every road is an `AbstractRoad` (`road.abstract`).
"""

from ..core.lazy import submodules

__getattr__ = submodules(__name__)
