"""The names every part shares: wall types, range sensor kinds, controller presets (pure).

Each tuple is declared here once; CLIs, ROS params, configs and datasets use it from here.
"""

from __future__ import annotations

WALL_TYPES = ("straight", "L")
# ``both`` in a CLI or a campaign means one trial set per wall type
WALL_CHOICES = (*WALL_TYPES, "both")
SENSOR_KINDS = ("pololu", "tfmini")  # range sensor kinds (four channels each)
# where the controller's readings come from: a range sensor kind, the laser scanner's wall
# fits, or the pololu sensors and the laser fused (nodes/control/sources.py)
SOURCES = (*SENSOR_KINDS, "laser", "fused")
LASER_SOURCES = ("laser", "fused")
CONTROLLERS = ("default", "legacy")
