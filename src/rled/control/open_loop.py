"""An open-loop voltage source: u = v(t), no feedback, no state.

Used for physics checks (the power balance of the motor-robot system with u = 0)
and for open-loop voltage profiles compared against other simulators.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass
from types import MappingProxyType

import numpy as np

from rled.core.validation import FloatArray


@dataclass(frozen=True)
class OpenLoop:
    """Applies ``profile(t)`` [V], shape (n,), whatever the robot does.

    Parameters
    ----------
    n : int
        Number of joints.
    profile : callable, optional
        t [s] -> u [V], shape (n,); ``None`` applies u = 0 (armatures shorted).
    """

    n: int
    profile: Callable[[float], FloatArray] | None = None

    @property
    def n_states(self) -> int:
        """No internal state."""
        return 0

    def initial_state(self) -> FloatArray:
        """Empty state."""
        return np.zeros(0)

    def derivative(self, t: float, xc: FloatArray, q: FloatArray, dq: FloatArray) -> FloatArray:
        """Empty derivative.

        Parameters
        ----------
        t : float
            Time [s].
        xc : ndarray, shape (..., n_states)
            The controller's own state.
        q : ndarray, shape (n,)
            Link positions [rad].
        dq : ndarray, shape (n,)
            Link rates [rad/s].
        """
        return np.zeros(0)

    def voltage(self, t: float, xc: FloatArray, q: FloatArray, dq: FloatArray) -> FloatArray:
        """u = profile(t), or zeros.

        Parameters
        ----------
        t : float
            Time [s].
        xc : ndarray, shape (..., n_states)
            The controller's own state.
        q : ndarray, shape (n,)
            Link positions [rad].
        dq : ndarray, shape (n,)
            Link rates [rad/s].
        """
        if self.profile is None:
            return np.zeros(self.n)
        return np.asarray(self.profile(t), dtype=float)

    def named_states(self, xc: FloatArray) -> Mapping[str, FloatArray]:
        """No named states.

        Parameters
        ----------
        xc : ndarray, shape (..., n_states)
            The controller's own state.
        """
        return MappingProxyType({})
