"""Joint friction: viscous plus smoothed Coulomb, on the motor or the link side.

    τ_f(v) = F_v v + F_c tanh(v / w)

with v the velocity of the side the friction acts on and w [rad/s] the width of the
smooth Coulomb approximation (tanh; it tends to F_c sign(v) as w → 0 and keeps the
right-hand side smooth for the stiff solvers).  Motor-side friction acts on the rotor,
θ̇ = N q̇, and reaches the link through the gear as N τ_f(N q̇).  Either way the
friction power q̇ᵀτ_f is non-negative: friction only dissipates.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from rled.core.errors import ParameterError
from rled.core.validation import FloatArray, scalar, vector

#: Sides the friction can act on.
SIDES = ("link", "motor")


@dataclass(frozen=True, kw_only=True)
class Friction:
    """Per-joint friction parameters.

    Parameters
    ----------
    viscous : array_like, shape (n,)
        F_v, non-negative [N m s/rad] on the chosen side.
    coulomb : array_like, shape (n,)
        F_c, non-negative [N m] on the chosen side.
    width : float
        w > 0 [rad/s], the tanh width of the Coulomb term.
    side : {"link", "motor"}
        Where the friction acts.
    prefix : str
        Name used in error messages ("motors.").
    """

    viscous: FloatArray
    coulomb: FloatArray
    width: float = 0.01
    side: str = "link"
    prefix: str = "motors."

    def __post_init__(self) -> None:
        p = self.prefix
        v = vector(p + "viscous_friction", self.viscous, sign="nonnegative")
        object.__setattr__(self, "viscous", v)
        object.__setattr__(
            self,
            "coulomb",
            vector(p + "coulomb_friction", self.coulomb, length=v.size, sign="nonnegative"),
        )
        object.__setattr__(self, "width", scalar(p + "friction_width", self.width))
        if self.side not in SIDES:
            raise ParameterError(
                f"{p}friction_side must be one of {', '.join(map(repr, SIDES))}; got {self.side!r}"
            )

    def side_ratio(self, gear_ratio: FloatArray) -> FloatArray:
        """Rate ratio from link to the friction's side, shape (n,): 1 (link) or N (motor).

        Parameters
        ----------
        gear_ratio : ndarray, shape (n,)
            N of the drives.
        """
        return np.ones(gear_ratio.size) if self.side == "link" else np.asarray(gear_ratio, float)

    def link_torque(self, dq: FloatArray, gear_ratio: FloatArray) -> FloatArray:
        """Friction torque seen at the links, shape (n,) [N m], for link rates q̇.

        Parameters
        ----------
        dq : ndarray, shape (n,)
            Link rates [rad/s].
        gear_ratio : ndarray, shape (n,)
            N of the drives.
        """
        out = np.empty(dq.size)
        friction_torque(
            dq, self.viscous, self.coulomb, self.width, self.side_ratio(gear_ratio), out
        )
        return out


def friction_torque(
    dq: FloatArray,
    viscous: FloatArray,
    coulomb: FloatArray,
    width: float,
    ratio: FloatArray,
    out: FloatArray,
) -> None:
    """Kernel: link torque r F_v r q̇ + r F_c tanh(r q̇ / w) into ``out``, shape (n,) [N m].

    ``ratio`` r is 1 for link-side friction and N for motor-side friction (module
    docstring).  Loop form so that the compiled path (:mod:`rled.sim.compiled`) compiles
    this very function; every argument is an array of shape (n,) except ``width`` [rad/s].
    """
    for j in range(dq.shape[0]):
        v = ratio[j] * dq[j]
        coulomb_part = coulomb[j] * math.tanh(v / width) if coulomb[j] != 0.0 else 0.0
        out[j] = ratio[j] * (viscous[j] * v + coulomb_part)
