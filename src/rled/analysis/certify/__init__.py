"""Gain design: parameter uncertainty (and, later, the stability conditions)."""

from rled.analysis.certify.uncertainty import Uncertainty

__all__ = ["Uncertainty"]
