"""`jaxhump.vehicles` is `jaxhump.model.vehicles`: the sourced vehicle presets, by this name too."""

import sys

from .model import vehicles

sys.modules[__name__] = vehicles
