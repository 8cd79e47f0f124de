"""What every baseline shares: the static motor model and the one stated gain procedure.

Each is designed at **torque level**, as its own theory assumes (no actuator
dynamics), and applied through the static motor model that neglects L (the paper's
point, after Tarn et al. [2], is that this neglect costs performance):

    u = R̂ K̂_m⁻¹ τ + K̂_b q̇                     (steady state of (1), L = 0)

with the nominal motor constants (hats) the designer knows.  The laws, q̃ = q − q_d,
one module each in this package:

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

from collections.abc import Callable, Mapping
from dataclasses import dataclass
from functools import cached_property
from types import MappingProxyType
from typing import ClassVar

import numpy as np

from rled.control.model_terms import evaluate, scratch
from rled.control.proposition1 import Proposition1
from rled.control.protocol import CompiledLaw, Controller, LawKernel
from rled.core.validation import FloatArray
from rled.model.plant import Plant, armature_voltage
from rled.model.robots.protocol import Robot


@dataclass(frozen=True)
class StaticMotorModel:
    """u = R̂ K̂_m⁻¹ τ + K̂_b q̇, the motor with its inductance neglected (nominal values).

    Parameters
    ----------
    resistance : ndarray, shape (n,)
        R̂ [Ω].
    Km : ndarray, shape (n,)
        K̂_m [N m/A].
    Kb : ndarray, shape (n,)
        K̂_b [V s/rad].
    """

    resistance: FloatArray
    Km: FloatArray
    Kb: FloatArray

    @classmethod
    def of(cls, plant: Plant) -> StaticMotorModel:
        """The nominal constants of ``plant``'s drives.

        Parameters
        ----------
        plant : Plant
            The nominal plant.
        """
        d = plant.drives
        return cls(d.resistance, d.Km, d.Kb)

    def voltage(self, tau: FloatArray, dq: FloatArray) -> FloatArray:
        """Armature voltage [V] for link torque τ [N m] at rate q̇ [rad/s].

        Parameters
        ----------
        tau : ndarray, shape (n,)
            Link torque [N m].
        dq : ndarray, shape (n,)
            Link rates [rad/s].
        """
        return armature_voltage(resistance=self.resistance, Kb=self.Kb, i=tau / self.Km, dq=dq)


@dataclass(frozen=True, kw_only=True)
class TorqueGains:
    """Torque-level gains by the stated procedure (module docstring).

    Parameters
    ----------
    Kp, Kd, Ki : ndarray, shape (n,)
        K̂_mR̂⁻¹K̄_P, K̂_mR̂⁻¹K̄_V (K̂_mR̂⁻¹K̄_D with ``filtered``), εK_p.
    Gamma : ndarray, shape (p,)
        Γ_τ per gravity parameter.
    motor : StaticMotorModel
        The static map τ → u.
    """

    Kp: FloatArray
    Kd: FloatArray
    Ki: FloatArray
    Gamma: FloatArray
    motor: StaticMotorModel

    @classmethod
    def of(cls, plant: Plant, c: Proposition1, *, filtered: bool = False) -> TorqueGains:
        """The procedure applied to Proposition 1's gains ``c`` on the nominal ``plant``.

        Parameters
        ----------
        plant : Plant
            The nominal plant (what the designer knows).
        c : Proposition1
            Proposition 1's gains.
        filtered : bool
            K_d from K̄_D (a law that damps with the filter ϑ) instead of K̄_V.
        """
        motor = StaticMotorModel.of(plant)
        kmr = motor.Km / motor.resistance
        kp = kmr * c.KP
        kd = kmr * (c.KD if filtered else c.KV)
        # Γ_τ per gravity parameter j: Proposition 1's Γ of the column (i, j) times K_m/R of
        # joint i; a parameter shared by several joints takes the largest such rate
        p = plant.robot.gravity_parameters.size
        gamma = np.zeros(p)
        for col, (i, j) in enumerate(plant.columns):
            gamma[j] = max(gamma[j], kmr[i] * c.Gamma[col])
        return cls(Kp=kp, Kd=kd, Ki=c.epsilon * kp, Gamma=gamma, motor=motor)


class BaselineLaw:
    """Mixin of every baseline: its joint count from ``q_desired``, and a state (none by
    default) that starts at zero."""

    q_desired: FloatArray

    @property
    def n(self) -> int:
        """Number of joints."""
        return int(self.q_desired.size)

    @property
    def n_states(self) -> int:
        """Dimension of the law's own state (none by default)."""
        return 0

    def initial_state(self) -> FloatArray:
        """Integrators, filters and estimates start at zero."""
        return np.zeros(self.n_states)


class TorqueLaw(BaselineLaw, Controller):
    """Mixin of a torque-level law behind the static motor model.

    A subclass (a frozen dataclass) has ``q_desired`` and ``motor`` fields, ``n_states``,
    and defines ``torque(xc, q, dq)`` and ``derivative``; this supplies the rest of the
    :class:`~rled.control.protocol.Controller` protocol.
    """

    motor: StaticMotorModel

    def torque(self, xc: FloatArray, q: FloatArray, dq: FloatArray) -> FloatArray:
        """τ of the law [N m]; defined by each law.

        Parameters
        ----------
        xc : ndarray, shape (n_states,)
            The law's own state (empty for a static law).
        q, dq : ndarray, shape (n,)
            Link positions [rad] and rates [rad/s].
        """
        raise NotImplementedError

    @classmethod
    def from_proposition1(cls, plant: Plant, c: Proposition1) -> TorqueLaw:
        """The law with gains by the stated procedure (module docstring); defined by each law.

        Parameters
        ----------
        plant : Plant
            The nominal plant (what the designer knows).
        c : Proposition1
            Proposition 1's gains, from which the torque gains follow (:class:`TorqueGains`).
        """
        raise NotImplementedError

    def derivative(self, t: float, xc: FloatArray, q: FloatArray, dq: FloatArray) -> FloatArray:
        return np.zeros(0)  # a static law has no state

    def voltage(self, t: float, xc: FloatArray, q: FloatArray, dq: FloatArray) -> FloatArray:
        # u = R̂ K̂_m⁻¹ τ + K̂_b q̇ [V]
        return self.motor.voltage(self.torque(xc, q, dq), dq)

    def named_states(self, xc: FloatArray) -> Mapping[str, FloatArray]:
        return MappingProxyType({})  # none by default


class CompiledTorqueLaw(TorqueLaw):
    """Mixin of a torque-level law with a compiled form.

    A subclass also has its compiled kernels (``kernel``, and ``_torque_kernel(q, dq, xc,
    lp, model, out)``, τ [N m] from the block ``lp``) and the gains that follow R̂, K̂_m,
    K̂_b and q_d in its block (``gains``); this supplies its compiled form, and τ and the
    state's rate by those kernels (one definition for both paths).
    """

    kernel: ClassVar[LawKernel]
    _torque_kernel: ClassVar[Callable[..., None]]

    def gains(self) -> tuple[FloatArray, ...]:
        """The block's rows after R̂, K̂_m, K̂_b and q_d, n each; defined by each law."""
        raise NotImplementedError

    #: The model terms the law's kernels read
    #: (:attr:`~rled.control.protocol.CompiledLaw.uses`; none by default).
    uses: ClassVar[tuple[str, ...]] = ()

    @property
    def model(self) -> Robot | None:
        """The law's model of the robot (none by default)."""
        return None

    @cached_property
    def block(self) -> FloatArray:
        """The law's parameter block: R̂, K̂_m, K̂_b, q_d, then :meth:`gains` (n each)."""
        m = self.motor
        return np.concatenate((m.resistance, m.Km, m.Kb, self.q_desired, *self.gains()))

    def compiled_law(self) -> CompiledLaw:
        """The law's kernel and block (:class:`~rled.control.protocol.CompiledLaw`)."""
        return CompiledLaw(
            kernel=self.kernel, block=self.block, n_states=self.n_states, model=self.model,
            uses=self.uses,
        )  # fmt: skip

    def torque(self, xc: FloatArray, q: FloatArray, dq: FloatArray) -> FloatArray:
        out = np.empty(self.n)
        model = evaluate(self.model, self.uses, q, dq)
        type(self)._torque_kernel(q, dq, xc, self.block, model, out)
        return out

    def derivative(self, t: float, xc: FloatArray, q: FloatArray, dq: FloatArray) -> FloatArray:
        out = np.empty(self.n_states)
        if self.n_states:
            zero = np.zeros(self.n)
            model = evaluate(self.model, self.uses, q, dq)
            self.kernel.rate(q, dq, zero, xc, zero, self.block, model, scratch(self.n, model), out)
        return out


# -- kernels: loop form, shared with the compiled path (rled.sim.kernels) -----------------
def static_voltage(tau: FloatArray, dq: FloatArray, lp: FloatArray, out: FloatArray) -> None:
    """Kernel of u = R̂ (τ / K̂_m) + K̂_b q̇ into ``out`` (may be ``tau``) [V], R̂, K̂_m,
    K̂_b the first three rows of a torque law's block ``lp``."""
    n = dq.shape[0]
    for j in range(n):
        out[j] = lp[j] * (tau[j] / lp[n + j]) + lp[2 * n + j] * dq[j]


def no_rate(
    q: FloatArray, dq: FloatArray, i: FloatArray, xc: FloatArray, u: FloatArray,
    lp: FloatArray, model: FloatArray, work: FloatArray, out: FloatArray,
) -> None:  # fmt: skip
    """The state rate of a static law: it has no state."""
