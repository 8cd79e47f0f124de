"""Any continuous law as a sampled-data regulator, by emulation.

The textbook first design of a digital controller from a continuous one (Franklin,
Powell & Workman, *Digital Control of Dynamic Systems*, 3rd ed., 1998, Sec. 6.1-6.2):
sample q and q̇ every T, hold u_k = k(t_k, x_c,k, q_k, q̇_k) over [kT, (k + 1)T), and
advance the law's own state (integrators, filters, estimates) by forward Euler,
x_c,k+1 = x_c,k + T ẋ_c(t_k, x_c,k, q_k, q̇_k).  It is how the baselines are taken to
the sampled loop for comparison; Proposition 1 has its own Tustin form
(:mod:`rled.control.sampled`), which keeps its filter stable for every T.  Forward Euler
keeps a filter pole −a stable only for T < 2/a.

A law that measures the armature currents (``cascade``, ``tarn``, ``backstepping``)
samples i_k too, and its current loop then runs at the sample rate: the cascade's PI
loop (α = 10 R/L) with the winding's exact hold has its discrete poles on the unit
circle at T ≈ 0.23 L/R (0.87 ms on the paper's joint 2), so such a law needs a fast
sample (real drives close their current loops at 10-20 kHz).  :class:`MultirateCascade`
runs the cascade as such a drive does: its position loop every T, its current loop
every T_i = T/m.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field

import numpy as np

from rled.control.baselines.cascade import Cascade
from rled.control.protocol import Controller, measures_current
from rled.core.errors import ParameterError
from rled.core.validation import FloatArray, scalar, whole_multiple


@dataclass
class Emulated:
    """``law`` sampled every ``sample_time`` (module docstring); a
    :class:`rled.control.protocol.DiscreteController`.

    Parameters
    ----------
    law : Controller
        The continuous law.
    sample_time : float
        T [s].
    """

    law: Controller
    sample_time: float
    _xc: FloatArray = field(init=False, repr=False)
    _k: int = field(default=0, init=False, repr=False)

    def __post_init__(self) -> None:
        self.sample_time = scalar("controller.sample_time", self.sample_time)
        self._xc = self.law.initial_state()

    @property
    def n(self) -> int:
        """Number of joints it drives."""
        return self.law.n

    def reset(self) -> None:
        """Back to the law's initial state and t = 0."""
        self._xc, self._k = self.law.initial_state(), 0

    @property
    def measures_current(self) -> bool:
        """Whether the law feeds back the armature currents (then ``step`` needs ``i``)."""
        return measures_current(self.law)

    def step(self, q: FloatArray, dq: FloatArray, i: FloatArray | None = None) -> FloatArray:
        """u_k, then the state's forward-Euler step.

        Parameters
        ----------
        q : ndarray, shape (n,)
            Measured link positions [rad].
        dq : ndarray, shape (n,)
            Measured link rates [rad/s].
        i : ndarray, shape (n,), optional
            Measured armature currents [A], for a law that measures them.
        """
        t = self._k * self.sample_time
        extra = {"i": i} if self.measures_current else {}
        u = np.array(self.law.voltage(t, self._xc, q, dq, **extra))
        self._xc = self._xc + self.sample_time * self.law.derivative(t, self._xc, q, dq, **extra)
        self._k += 1
        return u

    def recorded_states(self) -> Mapping[str, FloatArray]:
        """The law's named states after the step."""
        return self.law.named_states(self._xc)


@dataclass
class MultirateCascade:
    """The cascade as a drive runs it, at two rates; a
    :class:`rled.control.protocol.DiscreteController` of sample time T_i.

    Every T = m T_i the position loop samples q and q̇ and forms i* (clamped where the
    law clamps it), held until the next position sample; every T_i the current loop
    samples i and q̇ (the drive reads its encoder at its own rate, for the back-EMF
    feed-forward) and applies the PI of :class:`~rled.control.baselines.cascade.
    Cascade` to the held i* (:meth:`~rled.control.baselines.cascade.Cascade.
    current_loop`), its integrator advanced by forward Euler at T_i, as
    :class:`Emulated` advances a law's state.  With m = 1 it is :class:`Emulated` of
    the cascade at T_i.

    Parameters
    ----------
    law : Cascade
        The continuous cascade.
    sample_time : float
        T_i, the current loop's period [s].
    position_sample_time : float
        T, the position loop's period [s]: a whole multiple of T_i.
    """

    law: Cascade
    sample_time: float
    position_sample_time: float
    _ratio: int = field(init=False, repr=False)
    _xc: FloatArray = field(init=False, repr=False)
    _ref: FloatArray = field(init=False, repr=False)
    _k: int = field(default=0, init=False, repr=False)

    def __post_init__(self) -> None:
        self.sample_time = scalar("current loop's sample time", self.sample_time)
        T = scalar("controller.sample_time", self.position_sample_time)
        self._ratio = whole_multiple(T, self.sample_time)
        if not self._ratio:
            raise ParameterError(
                f"controller.sample_time ({T:g} s) must be a whole multiple of the current "
                f"loop's sample time; got {self.sample_time:g} s"
            )
        self.reset()

    @property
    def n(self) -> int:
        """Number of joints it drives."""
        return self.law.n

    @property
    def measures_current(self) -> bool:
        """True: ``step`` needs ``i``."""
        return True

    def reset(self) -> None:
        """Back to the law's initial state, no i* held, and t = 0."""
        self._xc, self._ref, self._k = self.law.initial_state(), np.zeros(self.n), 0

    def step(self, q: FloatArray, dq: FloatArray, i: FloatArray | None = None) -> FloatArray:
        """u_k of the current loop; a new i* first where k is a multiple of m.

        Parameters
        ----------
        q : ndarray, shape (n,)
            Measured link positions [rad].
        dq : ndarray, shape (n,)
            Measured link rates [rad/s].
        i : ndarray, shape (n,)
            Measured armature currents [A].
        """
        if i is None:
            raise ParameterError("the multirate cascade measures the armature currents (i)")
        if self._k % self._ratio == 0:
            self._ref = self.law.current_reference(q, dq)
        u, rate = self.law.current_loop(self._ref, self._xc, dq, i)
        self._xc = self._xc + self.sample_time * rate
        self._k += 1
        return u

    def recorded_states(self) -> Mapping[str, FloatArray]:
        """The integrators (``current_integral``) and the held i* (``current_reference``)
        after the step."""
        return {**self.law.named_states(self._xc), "current_reference": self._ref.copy()}
