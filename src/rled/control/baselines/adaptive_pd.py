"""Kelly's adaptive PD (the paper's [7]) behind the static motor model.

The law Proposition 1 is the "linear version" of: τ = −K_p q̃ − K_d q̇ + Y(q) π̂ with
π̂̇ = Γ_τ Yᵀ(q)[−q̇ − ε q̃ / (1 + ‖q̃‖)], Y(q) the gravity regressor (g = Y π).  The
original paper could not be consulted; the form follows the paper's Sections 1 and 3.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from types import MappingProxyType

import numpy as np

from rled.control.baselines.pd import pd_torque
from rled.control.baselines.torque import (
    CompiledTorqueLaw,
    StaticMotorModel,
    TorqueGains,
    static_voltage,
)
from rled.control.proposition1 import Proposition1
from rled.control.protocol import LawKernel
from rled.core.validation import FloatArray
from rled.model.plant import Plant
from rled.model.robots.protocol import Robot


def adaptive_pd_torque(
    q: FloatArray, dq: FloatArray, xc: FloatArray, lp: FloatArray, model: FloatArray,
    out: FloatArray,
) -> None:  # fmt: skip
    """Kernel of τ = −K_p q̃ − K_d q̇ + Y(q) π̂ [N m] (block: R̂, K̂_m, K̂_b, q_d, K_p,
    K_d, ε, Γ_τ; xc = π̂; Y row-major after ĝ in ``model``)."""
    pd_torque(q, dq, xc, lp, model, out)
    n, p = q.shape[0], xc.shape[0]
    for j in range(n):
        for c in range(p):
            out[j] += model[n + j * p + c] * xc[c]


def adaptive_pd_voltage(
    q: FloatArray, dq: FloatArray, i: FloatArray, xc: FloatArray, lp: FloatArray,
    model: FloatArray, work: FloatArray, out: FloatArray,
) -> None:  # fmt: skip
    """Kernel of the adaptive PD's command through the static motor model [V]."""
    adaptive_pd_torque(q, dq, xc, lp, model, out)
    static_voltage(out, dq, lp, out)


def adaptive_pd_rate(
    q: FloatArray, dq: FloatArray, i: FloatArray, xc: FloatArray, u: FloatArray,
    lp: FloatArray, model: FloatArray, work: FloatArray, out: FloatArray,
) -> None:  # fmt: skip
    """Kernel of π̂̇ = Γ_τ Yᵀ(q)[−q̇ − ε q̃ / (1 + ‖q̃‖)]."""
    n, p = q.shape[0], xc.shape[0]
    norm = 0.0
    for j in range(n):
        e = q[j] - lp[3 * n + j]
        norm += e * e
    scale = lp[6 * n] / (1.0 + math.sqrt(norm))
    for j in range(n):
        work[j] = -dq[j] - scale * (q[j] - lp[3 * n + j])
    for c in range(p):
        s = 0.0
        for j in range(n):
            s += model[n + j * p + c] * work[j]
        out[c] = lp[6 * n + 1 + c] * s


#: The adaptive PD's compiled kernels (they read Y(q) of the nominal robot).
KERNEL = LawKernel(
    voltage=adaptive_pd_voltage, rate=adaptive_pd_rate,
    name="rled.control.baselines.adaptive_pd:KERNEL",
    helpers=(pd_torque, adaptive_pd_torque, static_voltage), uses=("regressor",),
)  # fmt: skip


@dataclass(frozen=True, kw_only=True)
class AdaptivePD(CompiledTorqueLaw):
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
    kernel = KERNEL
    _torque_kernel = staticmethod(adaptive_pd_torque)
    uses = ("regressor",)

    #: The gains ``rled compare --tune`` searches: (field, how), how one of "joint"
    #: (one per joint, log-scaled), "signed" or "shared" (:mod:`rled.analysis.law_tuning`).
    searched = (("Kp", "joint"), ("Kd", "joint"), ("epsilon", "shared"), ("Gamma", "shared"))
    #: What it measures, and the model it needs (the comparison's table).
    needs = ("q, dq", "g's structure; R, K_m, K_b")

    @property
    def n_states(self) -> int:
        """π̂, one per gravity parameter."""
        return int(self.Gamma.size)

    @property
    def model(self) -> Robot:
        """The nominal robot: Y(q)."""
        return self.robot

    def gains(self) -> tuple[FloatArray, ...]:
        # K_p, K_d, then ε and Γ_τ after the motor rows and q_d
        return self.Kp, self.Kd, np.array([self.epsilon]), self.Gamma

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
