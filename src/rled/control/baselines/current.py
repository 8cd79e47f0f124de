"""What the laws that measure the armature currents share (``cascade``, ``tarn``).

Such a law declares ``measures_current = True``; the simulator then passes the currents
to its ``derivative`` and ``voltage`` as the keyword ``i``
(:func:`rled.control.protocol.measures_current`), on the reference path.
"""

from __future__ import annotations

from collections.abc import Mapping
from types import MappingProxyType

import numpy as np

from rled.core.validation import FloatArray


class CurrentLaw:
    """Mixin of a law of (q, q̇, i): a subclass (a frozen dataclass) has ``q_desired`` and
    defines ``voltage(t, xc, q, dq, i=None)``; a law with state also overrides
    ``n_states``, ``derivative`` and ``named_states``."""

    q_desired: FloatArray
    #: the simulator passes the armature currents
    measures_current = True

    @property
    def n(self) -> int:
        """Number of joints."""
        return int(self.q_desired.size)

    @property
    def n_states(self) -> int:
        """Dimension of the law's own state (none by default)."""
        return 0

    def initial_state(self) -> FloatArray:
        """The law's state starts at zero."""
        return np.zeros(self.n_states)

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
