"""Parameter uncertainty: relative half-widths of the box the design must cover.

Remark 2 of the paper proposes 0.90 × the smallest and 1.10 × the largest nominal
value, i.e. a relative half-width of 0.10 on each motor parameter.
"""

from __future__ import annotations

from dataclasses import dataclass

from rled.core.errors import ParameterError
from rled.core.interval import Interval
from rled.core.validation import scalar
from rled.model.drives import Drives


@dataclass(frozen=True)
class Uncertainty:
    """Relative half-widths, each in [0, 1).

    Parameters
    ----------
    motors : float
        On each joint's K_a, R and L, independently (p ∈ [(1−δ)p₀, (1+δ)p₀]).
    robot : float
        On link masses, centre-of-mass distances and inertias.
    prefix : str
        Name used in error messages ("uncertainty.").
    """

    motors: float = 0.0
    robot: float = 0.0
    prefix: str = "uncertainty."

    def __post_init__(self) -> None:
        for key in ("motors", "robot"):
            value = scalar(self.prefix + key, getattr(self, key), sign="nonnegative")
            if value >= 1.0:
                raise ParameterError(
                    f"{self.prefix}{key} must be a relative half-width in [0, 1); got {value!r}"
                )
            object.__setattr__(self, key, value)


@dataclass(frozen=True, kw_only=True)
class MotorBox:
    """Per-joint ranges of the lumped motor quantities Remark 2 works with.

    With K_a, R, L each in [(1−δ)p₀, (1+δ)p₀] independently (and K_e = K_a, the
    power-conservation fact, unless the scenario gives K_e), Remark 2's procedure
    needs bounds on L R⁻¹, K_b and K_m R⁻¹.  Each range below is the exact range of
    that quantity over the box; treating the three as independent encloses every
    plant of the box (a superset, hence sound).

    Attributes
    ----------
    x : Interval, shape (n,)
        L/R [s].
    Kb : Interval, shape (n,)
        K_b = N K_e [V s/rad].
    kmr : Interval, shape (n,)
        K_m/R = N K_a/R [N m/(V)].
    resistance : Interval, shape (n,)
        R [Ω].
    """

    x: Interval
    Kb: Interval
    kmr: Interval
    resistance: Interval

    @classmethod
    def around(cls, drives: Drives, relative: float) -> MotorBox:
        """The box of half-width ``relative`` around ``drives``' nominal values."""
        lo, hi = 1.0 - relative, 1.0 + relative
        x0 = drives.inductance / drives.resistance
        kmr0 = drives.Km / drives.resistance
        return cls(
            x=Interval(x0 * lo / hi, x0 * hi / lo),
            Kb=Interval(drives.Kb * lo, drives.Kb * hi),
            kmr=Interval(kmr0 * lo / hi, kmr0 * hi / lo),
            resistance=Interval(drives.resistance * lo, drives.resistance * hi),
        )
