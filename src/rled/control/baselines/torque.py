"""Baseline regulators the paper argues against, on the same voltage-driven plant.

Each is designed at **torque level**, as its own theory assumes (no actuator
dynamics), and applied through the static motor model that neglects L (the paper's
point, after Tarn et al. [2], is that this neglect costs performance):

    u = R̂ K̂_m⁻¹ τ + K̂_b q̇                     (steady state of (1), L = 0)

with the nominal motor constants (hats) the designer knows.  The laws, q̃ = q − q_d:

* ``pd_gravity``  — PD plus gravity compensation (Takegaki & Arimoto 1981):
  τ = −K_p q̃ − K_d q̇ + ĝ(q), ĝ the nominal gravity model.  Globally asymptotically
  stable on the torque-driven arm for every K_p, K_d > 0.
* ``pid``         — linear PID: τ = −K_p q̃ − K_d q̇ − K_i ∫q̃.  Locally (semiglobally
  with small K_i) asymptotically stable for K_p > k_g (Kelly, Santibáñez & Loría 2005,
  the paper's [10]).
* ``pi2d``        — the PI²D of Ortega, Loría & Kelly 1995 (the paper's [9]) in the form
  the paper itself describes: a PID whose velocity is replaced by the filter
  ϑ = diag{b p/(p + a)} q and whose integral acts on q̃ − ϑ:
  τ = −K_p q̃ − K_d ϑ − K_i ∫(q̃ − ϑ).  Needs no velocity measurement.
* ``adaptive_pd`` — Kelly's adaptive PD (the paper's [7]), of which Proposition 1 is the
  "linear version": τ = −K_p q̃ − K_d q̇ + Y(q) π̂ with
  π̂̇ = Γ_τ Yᵀ(q)[−q̇ − ε q̃ / (1 + ‖q̃‖)], Y(q) the gravity regressor (g = Y π).

The original papers [7] and [9] could not be consulted while writing this; the forms
above follow the paper's own description of them (Sections 1 and 3) and are stated so
that anyone can check them.

**Gains, by one stated procedure** (``from_proposition1``): the torque each baseline
applies for a given error is the torque Proposition 1's own gains apply at steady
state through the same motor, K_m R⁻¹ × (voltage gain):
K_p = K̂_m R̂⁻¹ K̄_P, K_d = K̂_m R̂⁻¹ K̄_V (K̂_m R̂⁻¹ K̄_D for the filter of ``pi2d``, with
Proposition 1's A, B), K_i = ε K_p (the integral rate of Proposition 1's ε), and
Γ_τ = K̂_m R̂⁻¹ Γ per column (Proposition 1's adaptation speed in torque units).  No
baseline is tuned to lose, or to win.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from types import MappingProxyType

import numpy as np

from rled.control.proposition1 import Proposition1
from rled.core.errors import ParameterError
from rled.model.plant import Plant
from rled.model.robots.protocol import Robot
from rled.core.validation import FloatArray

#: Controller kinds a scenario can name (``controller.kind``).
KINDS = ("proposition1", "pd_gravity", "pid", "pi2d", "adaptive_pd")


@dataclass(frozen=True)
class StaticMotorModel:
    """u = R̂ K̂_m⁻¹ τ + K̂_b q̇, the motor with its inductance neglected (nominal values)."""

    resistance: FloatArray
    Km: FloatArray
    Kb: FloatArray

    @classmethod
    def of(cls, plant: Plant) -> StaticMotorModel:
        """The nominal constants of ``plant``'s drives."""
        d = plant.drives
        return cls(d.resistance, d.Km, d.Kb)

    def voltage(self, tau: FloatArray, dq: FloatArray) -> FloatArray:
        """Armature voltage [V] for link torque τ [N m] at rate q̇ [rad/s]."""
        return self.resistance / self.Km * tau + self.Kb * dq


@dataclass(frozen=True)
class TorqueBaseline:
    """One of the torque-level laws of the module docstring behind the static motor model.

    Attributes
    ----------
    kind : str
        "pd_gravity", "pid", "pi2d" or "adaptive_pd".
    Kp, Kd, Ki : ndarray, shape (n,)
        Torque gains [N m/rad, N m s/rad or N m/rad (pi2d), N m/(rad s)].
    A, B : ndarray, shape (n,)
        Filter of ``pi2d``.
    epsilon : float
        ε of ``adaptive_pd`` [1/s].
    Gamma : ndarray, shape (p,)
        Γ_τ of ``adaptive_pd``.
    q_desired : ndarray, shape (n,)
        q_d [rad].
    robot : Robot
        Nominal robot (gravity model and regressor for pd_gravity and adaptive_pd).
    motor : StaticMotorModel
        The static map τ → u.
    """

    kind: str
    Kp: FloatArray
    Kd: FloatArray
    Ki: FloatArray
    A: FloatArray
    B: FloatArray
    epsilon: float
    Gamma: FloatArray
    q_desired: FloatArray
    robot: Robot
    motor: StaticMotorModel

    def __post_init__(self) -> None:
        if self.kind not in KINDS[1:]:
            raise ParameterError(
                f"controller.kind must be one of {', '.join(map(repr, KINDS))}; got {self.kind!r}"
            )

    @property
    def n(self) -> int:
        """Number of joints."""
        return int(self.q_desired.size)

    @property
    def n_states(self) -> int:
        """pid: ∫q̃; pi2d: ϑ and ∫(q̃ − ϑ); adaptive_pd: π̂; pd_gravity: none."""
        return {
            "pd_gravity": 0,
            "pid": self.n,
            "pi2d": 2 * self.n,
            "adaptive_pd": int(self.Gamma.size),
        }[self.kind]

    def initial_state(self) -> FloatArray:
        """Integrators, filter and estimates start at zero."""
        return np.zeros(self.n_states)

    def derivative(self, t: float, xc: FloatArray, q: FloatArray, dq: FloatArray) -> FloatArray:
        """ẋ_c of the law."""
        q_err = q - self.q_desired
        if self.kind == "pid":
            return q_err
        if self.kind == "pi2d":
            vartheta = xc[: self.n]
            return np.concatenate((-self.A * vartheta + self.B * dq, q_err - vartheta))
        if self.kind == "adaptive_pd":
            drive = -dq - self.epsilon * q_err / (1.0 + np.linalg.norm(q_err))
            return self.Gamma * (self.robot.gravity_regressor(q).T @ drive)
        return np.zeros(0)

    def torque(self, xc: FloatArray, q: FloatArray, dq: FloatArray) -> FloatArray:
        """τ of the law [N m]."""
        q_err = q - self.q_desired
        if self.kind == "pd_gravity":
            return -self.Kp * q_err - self.Kd * dq + self.robot.gravity(q)
        if self.kind == "pid":
            return -self.Kp * q_err - self.Kd * dq - self.Ki * xc
        if self.kind == "pi2d":
            return -self.Kp * q_err - self.Kd * xc[: self.n] - self.Ki * xc[self.n :]
        return -self.Kp * q_err - self.Kd * dq + self.robot.gravity_regressor(q) @ xc

    def voltage(self, t: float, xc: FloatArray, q: FloatArray, dq: FloatArray) -> FloatArray:
        """u = R̂ K̂_m⁻¹ τ + K̂_b q̇ [V]."""
        return self.motor.voltage(self.torque(xc, q, dq), dq)

    def named_states(self, xc: FloatArray) -> Mapping[str, FloatArray]:
        """``integral``, ``vartheta`` or ``pi_hat`` blocks."""
        n = self.n
        if self.kind == "pid":
            return MappingProxyType({"integral": xc})
        if self.kind == "pi2d":
            return MappingProxyType({"vartheta": xc[..., :n], "integral": xc[..., n:]})
        if self.kind == "adaptive_pd":
            return MappingProxyType({"pi_hat": xc})
        return MappingProxyType({})

    @classmethod
    def from_proposition1(cls, kind: str, plant: Plant, c: Proposition1) -> TorqueBaseline:
        """Gains by the stated procedure of the module docstring (nominal ``plant``)."""
        motor = StaticMotorModel.of(plant)
        kmr = motor.Km / motor.resistance
        kp = kmr * c.KP
        kd = kmr * (c.KD if kind == "pi2d" else c.KV)
        # Γ_τ per gravity parameter j: Proposition 1's Γ of the column (i, j) times K_m/R of
        # joint i; a parameter shared by several joints takes the largest such rate
        p = plant.robot.gravity_parameters.size
        gamma = np.zeros(p)
        for col, (i, j) in enumerate(plant.columns):
            gamma[j] = max(gamma[j], kmr[i] * c.Gamma[col])
        return cls(
            kind=kind,
            Kp=kp,
            Kd=kd,
            Ki=c.epsilon * kp,
            A=c.A,
            B=c.B,
            epsilon=c.epsilon,
            Gamma=gamma,
            q_desired=c.q_desired,
            robot=plant.robot,
            motor=motor,
        )
