"""The controller protocol: a dynamic output-feedback law u = k(t, x_c, q, q̇).

A controller owns its state x_c (filters, integrators), exposes its derivative and
its voltage output, and knows nothing of the solver.  The simulator stacks the plant
state and x_c and calls both functions on every right-hand-side evaluation.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Protocol, runtime_checkable

from rled.core.validation import FloatArray


@runtime_checkable
class Controller(Protocol):
    """Voltage-level feedback law for an n-joint RLED plant."""

    @property
    def n(self) -> int:
        """Number of joints it drives."""
        ...

    @property
    def n_states(self) -> int:
        """Dimension of its own state x_c (0 for a static law)."""
        ...

    def initial_state(self) -> FloatArray:
        """x_c(0), shape (n_states,)."""
        ...

    def derivative(self, t: float, xc: FloatArray, q: FloatArray, dq: FloatArray) -> FloatArray:
        """ẋ_c, shape (n_states,), from time [s], own state, q [rad] and q̇ [rad/s]."""
        ...

    def voltage(self, t: float, xc: FloatArray, q: FloatArray, dq: FloatArray) -> FloatArray:
        """u, shape (n,) [V]."""
        ...

    def named_states(self, xc: FloatArray) -> Mapping[str, FloatArray]:
        """Split x_c, shape (..., n_states), into named blocks (e.g. ``theta_hat``)."""
        ...
