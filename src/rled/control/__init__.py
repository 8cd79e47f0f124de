"""Voltage-level controllers for RLED robots."""

from rled.control.protocol import Controller
from rled.control.open_loop import OpenLoop
from rled.control.proposition1 import Proposition1

__all__ = ["Controller", "OpenLoop", "Proposition1"]
