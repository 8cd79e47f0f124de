"""PD plus gravity compensation (Takegaki & Arimoto 1981), behind the static motor model.

τ = −K_p q̃ − K_d q̇ + ĝ(q), ĝ the nominal gravity model: globally asymptotically
stable on the torque-driven arm for every K_p, K_d > 0.
"""

from __future__ import annotations

from dataclasses import dataclass

from rled.control.baselines.torque import StaticMotorModel, TorqueGains, TorqueLaw
from rled.control.proposition1 import Proposition1
from rled.core.validation import FloatArray
from rled.model.plant import Plant
from rled.model.robots.protocol import Robot


@dataclass(frozen=True, kw_only=True)
class PDGravity(TorqueLaw):
    """PD plus gravity compensation (Takegaki & Arimoto 1981), behind the static motor model.

    Parameters
    ----------
    Kp, Kd : ndarray, shape (n,)
        [N m/rad], [N m s/rad].
    q_desired : ndarray, shape (n,)
        q_d [rad].
    robot : Robot
        The nominal robot (its g(q)).
    motor : StaticMotorModel
        The static map τ → u.
    """

    Kp: FloatArray
    Kd: FloatArray
    q_desired: FloatArray
    robot: Robot
    motor: StaticMotorModel

    def torque(self, xc: FloatArray, q: FloatArray, dq: FloatArray) -> FloatArray:
        # τ = −K_p q̃ − K_d q̇ + ĝ(q) [N m].
        return -self.Kp * (q - self.q_desired) - self.Kd * dq + self.robot.gravity(q)

    @classmethod
    def from_proposition1(cls, plant: Plant, c: Proposition1) -> PDGravity:
        # Gains by the stated procedure (:mod:`rled.control.baselines.torque`).
        g = TorqueGains.of(plant, c)
        return cls(Kp=g.Kp, Kd=g.Kd, q_desired=c.q_desired, robot=plant.robot, motor=g.motor)
