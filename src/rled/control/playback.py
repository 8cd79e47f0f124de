"""Playing a voltage table: the sampled-data source of an identification experiment.

The user's driver plays the same table (``rled experiment`` writes it) as a zero-order
hold at the table's rate, so simulating :class:`Playback` in the sampled loop
(:func:`rled.sim.zoh.simulate_sampled`) predicts what the robot will do.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field

import numpy as np

from rled.core.validation import FloatArray, scalar


@dataclass
class Playback:
    """Applies row k of ``voltages`` over [kT, (k + 1)T), whatever the robot does
    (a :class:`rled.control.protocol.DiscreteController`); zero after the last row.

    Parameters
    ----------
    voltages : ndarray, shape (K, n)
        The table [V].
    sample_time : float
        T [s].
    """

    voltages: FloatArray
    sample_time: float
    _k: int = field(default=0, init=False, repr=False)

    def __post_init__(self) -> None:
        self.voltages = np.atleast_2d(np.asarray(self.voltages, dtype=float))
        self.sample_time = scalar("sample_time", self.sample_time)

    @property
    def n(self) -> int:
        """Number of joints it drives."""
        return int(self.voltages.shape[1])

    def reset(self) -> None:
        """Back to the first row."""
        self._k = 0

    def step(self, q: FloatArray, dq: FloatArray) -> FloatArray:
        """The next row (q and q̇ are ignored: open loop).

        Parameters
        ----------
        q : ndarray, shape (n,)
            Measured link positions [rad] (unused).
        dq : ndarray, shape (n,)
            Measured link rates [rad/s] (unused).
        """
        k = self._k
        self._k += 1
        if k >= self.voltages.shape[0]:
            return np.zeros(self.n)
        return np.array(self.voltages[k])

    def recorded_states(self) -> Mapping[str, FloatArray]:
        """No state to record."""
        return {}
