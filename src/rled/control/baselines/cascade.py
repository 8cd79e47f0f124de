"""The industrial cascade: PD plus gravity compensation over a PI current loop per joint.

What most servo drives ship, and what a practitioner would use instead of Proposition 1
when the drive measures current.  The outer loop is the torque-level PD + ĝ of
:mod:`rled.control.baselines.pd_gravity` (Takegaki & Arimoto 1981), its gains by the
stated procedure of :mod:`rled.control.baselines.torque`; its torque becomes a current
reference through the nominal motor constant, i* = K̂_m⁻¹ τ*.  The inner loop is a PI
current controller with back-EMF feed-forward, tuned by the internal-model rule
(Harnefors & Nee, "Model-based current control of AC machines using the internal model
control method", IEEE Trans. Ind. Appl. 34(1), 1998, Sec. III, for one winding):

    u = α L̂ (i* − i) + α R̂ ∫(i* − i) dt + K̂_b q̇,

which cancels the winding's pole R/L, so that with the nominal motor the closed current
loop is i/i* = α/(s + α) for any motion: bandwidth α [rad/s].  The default,
α = 10 R̂/L̂ per joint (about 380 Hz on the paper's motors), is ten times the winding's
own corner, as drives are commonly set; it is an option, not tuned to win or lose.

Needs: position, velocity and current measurement; the gravity model and the motor's
L, R, K_m, K_b (nominal values).
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from types import MappingProxyType

import numpy as np

from rled.control.baselines.current import CurrentLaw
from rled.control.baselines.torque import StaticMotorModel, TorqueGains
from rled.control.proposition1 import Proposition1
from rled.control.protocol import measured_current
from rled.core.validation import FloatArray
from rled.model.plant import Plant, armature_voltage
from rled.model.robots.protocol import Robot

#: Default current-loop bandwidth, in units of each winding's R̂/L̂.
BANDWIDTH_RATIO = 10.0


@dataclass(frozen=True, kw_only=True)
class Cascade(CurrentLaw):
    """PD + ĝ torque loop over a PI current loop (module docstring).

    Parameters
    ----------
    Kp, Kd : ndarray, shape (n,)
        Outer-loop gains [N m/rad], [N m s/rad].
    q_desired : ndarray, shape (n,)
        q_d [rad].
    robot : Robot
        The nominal robot (its g(q)).
    motor : StaticMotorModel
        Nominal R̂, K̂_m, K̂_b.
    inductance : ndarray, shape (n,)
        Nominal L̂ [H].
    bandwidth : ndarray, shape (n,)
        α, the current loop's bandwidth [rad/s].
    """

    Kp: FloatArray
    Kd: FloatArray
    q_desired: FloatArray
    robot: Robot
    motor: StaticMotorModel
    inductance: FloatArray
    bandwidth: FloatArray

    @property
    def n_states(self) -> int:
        """The current loops' integrators ∫(i* − i) dt, one per joint."""
        return self.n

    def current_reference(self, q: FloatArray, dq: FloatArray) -> FloatArray:
        """i* = K̂_m⁻¹ (−K_p q̃ − K_d q̇ + ĝ(q)) [A].

        Parameters
        ----------
        q, dq : ndarray, shape (n,)
            Link positions [rad] and rates [rad/s].
        """
        tau = -self.Kp * (q - self.q_desired) - self.Kd * dq + self.robot.gravity(q)
        return np.asarray(tau / self.motor.Km)

    def derivative(
        self, t: float, xc: FloatArray, q: FloatArray, dq: FloatArray, i: FloatArray | None = None
    ) -> FloatArray:
        """d/dt ∫(i* − i) dt = i* − i.

        Parameters
        ----------
        t : float
            Time [s].
        xc : ndarray, shape (n,)
            The integrators.
        q, dq : ndarray, shape (n,)
            Link positions [rad] and rates [rad/s].
        i : ndarray, shape (n,)
            Measured armature currents [A] (required: the law measures them).
        """
        return self.current_reference(q, dq) - measured_current(i, "the cascade law")

    def voltage(
        self, t: float, xc: FloatArray, q: FloatArray, dq: FloatArray, i: FloatArray | None = None
    ) -> FloatArray:
        """u = α L̂ (i* − i) + α R̂ ∫(i* − i) dt + K̂_b q̇ [V].

        Parameters
        ----------
        t : float
            Time [s].
        xc : ndarray, shape (n,)
            The integrators.
        q, dq : ndarray, shape (n,)
            Link positions [rad] and rates [rad/s].
        i : ndarray, shape (n,)
            Measured armature currents [A] (required: the law measures them).
        """
        error = self.current_reference(q, dq) - measured_current(i, "the cascade law")
        a = self.bandwidth
        # eq. (1) inverted with the PI loop's current a ∫e and rate a e
        return armature_voltage(inductance=self.inductance, resistance=self.motor.resistance,
                                Kb=self.motor.Kb, i=a * xc, di=a * error, dq=dq)  # fmt: skip

    def named_states(self, xc: FloatArray) -> Mapping[str, FloatArray]:
        """The integrators, as ``current_integral``.

        Parameters
        ----------
        xc : ndarray, shape (..., n)
            The controller's state.
        """
        return MappingProxyType({"current_integral": xc})

    @classmethod
    def from_proposition1(cls, plant: Plant, c: Proposition1) -> Cascade:
        """Outer gains by the stated procedure, α = :data:`BANDWIDTH_RATIO` R̂/L̂.

        Parameters
        ----------
        plant : Plant
            The nominal plant (what the designer knows).
        c : Proposition1
            Proposition 1's gains, from which the torque gains follow.
        """
        g = TorqueGains.of(plant, c)
        d = plant.drives
        return cls(
            Kp=g.Kp, Kd=g.Kd, q_desired=c.q_desired, robot=plant.robot, motor=g.motor,
            inductance=np.array(d.inductance),
            bandwidth=BANDWIDTH_RATIO * d.resistance / d.inductance,
        )  # fmt: skip
