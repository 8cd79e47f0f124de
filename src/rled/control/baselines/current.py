"""What the laws that measure the armature currents share (``cascade``, ``tarn``).

Such a law declares ``measures_current = True``; the simulator then passes the currents
to its ``derivative`` and ``voltage`` as the keyword ``i``
(:func:`rled.control.protocol.measures_current`); compiled, their kernels read i from the
loop state.
"""

from __future__ import annotations

from collections.abc import Mapping
from types import MappingProxyType

import numpy as np

from rled.control.baselines.torque import BaselineLaw
from rled.core.validation import FloatArray


class CurrentLaw(BaselineLaw):
    """Mixin of a law of (q, q̇, i): a subclass (a frozen dataclass) has ``q_desired`` and
    defines ``voltage(t, xc, q, dq, i=None)``; a law with state also overrides
    ``n_states``, ``derivative`` and ``named_states``."""

    #: the simulator passes the armature currents
    measures_current = True

    def derivative(
        self, t: float, xc: FloatArray, q: FloatArray, dq: FloatArray, i: FloatArray | None = None
    ) -> FloatArray:
        """No state by default.

        Parameters
        ----------
        t : float
            Time [s].
        xc : ndarray, shape (n_states,)
            The law's own state.
        q, dq : ndarray, shape (n,)
            Link positions [rad] and rates [rad/s].
        i : ndarray, shape (n,)
            Measured currents [A].
        """
        return np.zeros(0)

    def named_states(self, xc: FloatArray) -> Mapping[str, FloatArray]:
        """None by default.

        Parameters
        ----------
        xc : ndarray, shape (..., n_states)
            The law's state.
        """
        return MappingProxyType({})
