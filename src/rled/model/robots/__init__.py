"""Rigid-body robot models: the :class:`Robot` protocol and its implementations."""

from rled.model.robots.protocol import Robot
from rled.model.robots.planar2 import PlanarTwoLink

__all__ = ["PlanarTwoLink", "Robot"]
