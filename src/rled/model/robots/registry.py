"""Robot models a scenario can name (``robot.model``), each a builder from its ``[robot]``
table and the folder relative paths start from.

Adding a model: write its module (a :class:`~rled.model.robots.protocol.Robot` with a
``from_table(table, base_dir)`` classmethod) and add one line here.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from pathlib import Path
from typing import Any

from rled.model.robots.planar2 import PlanarTwoLink
from rled.model.robots.protocol import Robot
from rled.model.robots.urdf import URDFRobot

#: model name -> builder(table, base_dir) -> robot.
ROBOT_MODELS: dict[str, Callable[[Mapping[str, Any], Path], Robot]] = {
    "planar2": PlanarTwoLink.from_table,
    "urdf": URDFRobot.from_table,
}
