"""Brushed DC motors with gears, one per joint: the electrical side of eq. (1).

Each joint i has an armature circuit L_i di_i/dt + R_i i_i + K_e,i θ̇_i = u_i driving
its link through a gear θ_i = N_i q_i.  On the link side this gives eq. (1)-(2) with

    K_m = N K_a   (torque constant seen at the link, τ = K_m i),
    K_b = K_e N   (back-emf constant seen at the link),
    N J N         (rotor inertia reflected to the link, added to M(q) to form D(q)).

Power conservation in a brushed DC motor gives K_e = K_a in SI units (the paper,
Section 2), so K_b = K_m; the paper's proof relies on it (Remark 1).
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass
from typing import Any

import numpy as np

from rled.core.errors import ParameterError, RLEDWarning
from rled.core.validation import FloatArray, frozen, vector

#: Relative mismatch between K_e and K_a above which :class:`Drives` warns.
KE_KA_TOLERANCE = 0.01


#: Shortest electrical time constant L/R accepted [s]: below it the compiled path's peak
#: observer and the reference path part (L = 1e-15 H: a peak |i| of 133 A against 68 A);
#: at 1e-7 s both give the same peak, and a real brushed motor's L/R is 1e-5 s or more.
MIN_TIME_CONSTANT = 1e-7


@dataclass(frozen=True, kw_only=True)
class Drives:
    """Per-joint brushed DC motor and gear parameters, SI units.

    Parameters
    ----------
    torque_constant : array_like, shape (n,)
        K_a [N m/A].
    resistance : array_like, shape (n,)
        Armature resistance R [Ω].
    inductance : array_like, shape (n,)
        Armature inductance L [H].
    rotor_inertia : array_like, shape (n,)
        Rotor inertia J [kg m²] (motor side).
    gear_ratio : array_like, shape (n,)
        N [-], θ = N q.
    back_emf_constant : array_like, shape (n,), optional
        K_e [V s/rad]; defaults to ``torque_constant`` (K_e = K_a).  A value that
        differs from K_a by more than 1 % is accepted with an :class:`RLEDWarning`:
        the paper's proof needs K_b = K_m.
    prefix : str
        Name used for these parameters in error messages ("motors.").
    """

    torque_constant: FloatArray
    resistance: FloatArray
    inductance: FloatArray
    rotor_inertia: FloatArray
    gear_ratio: FloatArray
    back_emf_constant: Any = None
    prefix: str = "motors."

    def __post_init__(self) -> None:
        ka = vector(self.prefix + "torque_constant", self.torque_constant)
        n = ka.size
        object.__setattr__(self, "torque_constant", ka)
        for key in ("resistance", "inductance", "rotor_inertia", "gear_ratio"):
            object.__setattr__(self, key, vector(self.prefix + key, getattr(self, key), length=n))
        tau = self.inductance / self.resistance
        if np.any(tau < MIN_TIME_CONSTANT):
            j = int(np.argmin(tau))
            raise ParameterError(
                f"{self.prefix}inductance: L/R of joint {j + 1} is {tau[j]:.3g} s; rled "
                f"integrates electrical time constants from {MIN_TIME_CONSTANT:g} s (a brushed "
                f"motor's is 1e-5 s or more); got L = {self.inductance.tolist()}"
            )
        if self.back_emf_constant is None:
            ke = ka
        else:
            ke = vector(self.prefix + "back_emf_constant", self.back_emf_constant, length=n)
            mismatch = np.abs(ke - ka) / ka
            if np.any(mismatch > KE_KA_TOLERANCE):
                warnings.warn(
                    f"{self.prefix}back_emf_constant differs from {self.prefix}torque_constant "
                    f"by up to {100 * mismatch.max():.1f} % (expected equal in SI units, "
                    "K_e = K_a); the stability proof assumes K_b = K_m",
                    RLEDWarning,
                    stacklevel=3,
                )
        object.__setattr__(self, "back_emf_constant", ke)

    @classmethod
    def baldor_mt4060(cls) -> Drives:
        """The paper's Section 4 motors with gear ratio N = diag(15, 15).

        Source: Baldor Electric Company, Catalog BR1202 (2002), p. G-11, models
        MT-4060-ALYBE (joint 1) and MT-4060-BLYBE (joint 2), as printed in the paper:
        K_a = K_e = (0.573, 0.382) N m/A, R = (2.3, 1.2) Ω,
        J = (12.43e-4, 12.43e-4) kg m², L = (9.6e-3, 4.6e-3) H.
        """
        return cls(
            torque_constant=np.array([0.573, 0.382]),
            resistance=np.array([2.3, 1.2]),
            inductance=np.array([9.6e-3, 4.6e-3]),
            rotor_inertia=np.array([12.43e-4, 12.43e-4]),
            gear_ratio=np.array([15.0, 15.0]),
        )

    @property
    def n(self) -> int:
        """Number of drives (joints)."""
        return int(self.torque_constant.size)

    @property
    def Km(self) -> FloatArray:
        """K_m = N K_a, shape (n,) [N m/A], eq. (2)."""
        return frozen(self.gear_ratio * self.torque_constant)

    @property
    def Kb(self) -> FloatArray:
        """K_b = K_e N, shape (n,) [V s/rad], eq. (1)."""
        return frozen(self.gear_ratio * self.back_emf_constant)

    @property
    def reflected_inertia(self) -> FloatArray:
        """Diagonal of N J N, shape (n,) [kg m²], added to M(q) in D(q)."""
        return frozen(self.gear_ratio**2 * self.rotor_inertia)

    def check_joints(self, n: int) -> None:
        """Raise :class:`ParameterError` unless there is one drive per joint of an n-joint robot.

        Parameters
        ----------
        n : int
            Number of joints of the robot.
        """
        if self.n != n:
            raise ParameterError(
                f"{self.prefix}torque_constant must have {n} positive entries, one per joint; "
                f"got {self.torque_constant.tolist()}"
            )
