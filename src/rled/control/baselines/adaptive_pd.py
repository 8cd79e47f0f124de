"""Kelly's adaptive PD (the paper's [7]) behind the static motor model.

The law Proposition 1 is the "linear version" of: τ = −K_p q̃ − K_d q̇ + Y(q) π̂ with
π̂̇ = Γ_τ Yᵀ(q)[−q̇ − ε q̃ / (1 + ‖q̃‖)], Y(q) the gravity regressor (g = Y π).  The
original paper could not be consulted; the form follows the paper's Sections 1 and 3.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from types import MappingProxyType

import numpy as np

from rled.control.baselines.torque import StaticMotorModel, TorqueGains, TorqueLaw
from rled.control.proposition1 import Proposition1
from rled.core.validation import FloatArray
from rled.model.plant import Plant
from rled.model.robots.protocol import Robot


@dataclass(frozen=True, kw_only=True)
class AdaptivePD(TorqueLaw):
    """Kelly's adaptive PD (the paper's [7]) behind the static motor model.

    Parameters
    ----------
    Kp, Kd : ndarray, shape (n,)
        [N m/rad], [N m s/rad].
    epsilon : float
        ε [1/s].
    Gamma : ndarray, shape (p,)
        Γ_τ per gravity parameter.
    q_desired : ndarray, shape (n,)
        q_d [rad].
    robot : Robot
        The nominal robot (its regressor Y(q)).
    motor : StaticMotorModel
        The static map τ → u.
    """

    Kp: FloatArray
    Kd: FloatArray
    epsilon: float
    Gamma: FloatArray
    q_desired: FloatArray
    robot: Robot
    motor: StaticMotorModel

    @property
    def n_states(self) -> int:
        """π̂, one per gravity parameter."""
        return int(self.Gamma.size)

    def derivative(self, t: float, xc: FloatArray, q: FloatArray, dq: FloatArray) -> FloatArray:
        # π̂̇ = Γ_τ Yᵀ(q)[−q̇ − ε q̃ / (1 + ‖q̃‖)].
        q_err = q - self.q_desired
        drive = -dq - self.epsilon * q_err / (1.0 + np.linalg.norm(q_err))
        return self.Gamma * (self.robot.gravity_regressor(q).T @ drive)

    def torque(self, xc: FloatArray, q: FloatArray, dq: FloatArray) -> FloatArray:
        # τ = −K_p q̃ − K_d q̇ + Y(q) π̂ [N m].
        return -self.Kp * (q - self.q_desired) - self.Kd * dq + self.robot.gravity_regressor(q) @ xc

    def named_states(self, xc: FloatArray) -> Mapping[str, FloatArray]:
        # ``pi_hat`` (..., p) [N m].
        return MappingProxyType({"pi_hat": xc})

    @classmethod
    def from_proposition1(cls, plant: Plant, c: Proposition1) -> AdaptivePD:
        # Gains by the stated procedure (:mod:`rled.control.baselines.torque`).
        g = TorqueGains.of(plant, c)
        return cls(
            Kp=g.Kp,
            Kd=g.Kd,
            epsilon=c.epsilon,
            Gamma=g.Gamma,
            q_desired=c.q_desired,
            robot=plant.robot,
            motor=g.motor,
        )
