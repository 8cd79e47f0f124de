"""Exceptions and warnings raised by rled.

Every value or shape problem is a :class:`ValueError` subclass and every failed
computation a :class:`RuntimeError` subclass, so callers that do not know rled can
still catch them by the standard classes.  The command line turns any
:class:`RLEDError` into one line on stderr and exit status 2.
"""

from __future__ import annotations

from typing import Any


class RLEDError(Exception):
    """Base class of every error rled raises on purpose."""


class ParameterError(RLEDError, ValueError):
    """A physical parameter, gain or option has the wrong shape, type or value."""


class ScenarioError(RLEDError, ValueError):
    """A scenario file or table is missing, malformed, or names an unknown key."""


class MissingDependencyError(RLEDError, ImportError):
    """An optional dependency that this input needs is not installed.

    Parameters
    ----------
    message : str
        One line: what needs it and the ``pip install`` that brings it.
    package : str
        Its name on PyPI (``pin``, ``dask[distributed]``, ...).
    """

    def __init__(self, message: str, *, package: str) -> None:
        super().__init__(message)
        self.package = package


class SimulationError(RLEDError, RuntimeError):
    """The solver failed, diverged, or exceeded its step budget.

    Parameters
    ----------
    message : str
        One line: what stopped the run and what to do.
    kind : rled.sim.failures.Failure, optional
        The entry of the failure table (:mod:`rled.sim.failures`).
    t : float
        Simulated time of the failure [s] (NaN when unknown).
    """

    def __init__(self, message: str, *, kind: Any = None, t: float = float("nan")) -> None:
        super().__init__(message)
        self.kind = kind
        self.t = t


class RLEDWarning(UserWarning):
    """A suspicious but usable input (for example Ke differing from Ka)."""
