"""Tarn et al.'s nonlinear feedback with the motor dynamics: exact linearisation of the
third-order model (the paper's [2]: T. J. Tarn, A. K. Bejczy, X. Yun, Z. Li, "Effect of
motor dynamics on nonlinear feedback robot arm control", IEEE Trans. Robot. Autom. 7(1),
1991).

The paper was not at hand; the law below is the exact input-output linearisation of
eqs. (1)-(2) that [2] describes (output q, relative degree three per joint), derived
here.  With τ_id(q, q̇, q̈) = D(q) q̈ + C(q, q̇) q̇ + g(q) the nominal inverse dynamics,
eq. (2) gives q̈ = D⁻¹(K_m i − C q̇ − g) (from the measured current), and
differentiating it once, K_m di/dt = D q⃛ + (∂τ_id/∂q) q̇ + (∂τ_id/∂q̇) q̈.  Asking
q⃛ = v and using eq. (1):

    u = L K_m⁻¹ [D v + (∂τ_id/∂q) q̇ + (∂τ_id/∂q̇) q̈] + R i + K_b q̇,
    v = −k₂ q̈ − k₁ q̇ − k₀ q̃,

so that with the nominal model every joint's error obeys e⃛ + k₂ ë + k₁ ė + k₀ e = 0.
The rate of τ_id along the motion, (∂τ_id/∂q) q̇ + (∂τ_id/∂q̇) q̈ = P q̈ + r, is a term of
the law's robot model (:mod:`rled.control.model_terms`): exact on the compiled path, by
central differences of the robot's own M, C, g on the reference path, so any robot model
serves.

Gains by one stated procedure: a triple pole at −λ_j per joint, k₀ = λ³, k₁ = 3λ²,
k₂ = 3λ, with λ_j the natural frequency of the torque-level PD + g design,
(K_p,j / D_jj(q_d))^½ (the gains of :mod:`rled.control.baselines.torque`): the same
outer speed, none tuned to lose.

Needs: position, velocity and current measurement; the exact model (M, C, g and L, R,
K_m, K_b).
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import numpy as np

from rled.control.baselines.current import CurrentLaw
from rled.control.baselines.torque import TorqueGains, no_rate
from rled.control.model_terms import evaluate, model_offsets, scratch
from rled.control.proposition1 import Proposition1
from rled.control.protocol import CompiledLaw, LawKernel, measured_current
from rled.core.linalg import cholesky_solve
from rled.core.validation import FloatArray
from rled.model.drives import Drives
from rled.model.plant import Plant
from rled.model.robots.protocol import Robot

#: The terms of its robot model the law reads.
USES = ("gravity", "dynamics", "dynamics_rate")


def tarn_voltage(
    q: FloatArray, dq: FloatArray, i: FloatArray, xc: FloatArray, lp: FloatArray,
    model: FloatArray, work: FloatArray, out: FloatArray,
) -> None:  # fmt: skip
    """Kernel of u = L K_m⁻¹ [D v + P q̈ + r] + R i + K_b q̇ [V] (module docstring; eq. (1)
    solved for u as in :func:`rled.model.plant.armature_voltage`), the block λ, q_d, L,
    R, K_b, K_m, N J N (n each): q̈ = D⁻¹(K_m i − Cq̇ − g) by a Cholesky solve, D = M̂ +
    N J N."""
    n = q.shape[0]
    _, _, _, om, oc, op, orr = model_offsets(n, model.shape[0])
    d = work[: n * n].reshape((n, n))
    rhs, ddq = work[n * n : n * n + n], work[n * n + n : n * n + 2 * n]
    for j in range(n):
        for k in range(n):
            d[j, k] = model[om + j * n + k]
        d[j, j] += lp[6 * n + j]
        rhs[j] = lp[5 * n + j] * i[j] - model[oc + j] - model[j]
    cholesky_solve(d, rhs, ddq)
    for j in range(n):
        lam = lp[j]
        rhs[j] = (
            -3.0 * lam * ddq[j] - 3.0 * lam * lam * dq[j] - lam * lam * lam * (q[j] - lp[n + j])
        )
    for j in range(n):
        torque_rate = lp[6 * n + j] * rhs[j] + model[orr + j]
        for k in range(n):
            torque_rate += model[om + j * n + k] * rhs[k] + model[op + j * n + k] * ddq[k]
        out[j] = (lp[2 * n + j] * (torque_rate / lp[5 * n + j]) + lp[3 * n + j] * i[j]
                  + lp[4 * n + j] * dq[j])  # fmt: skip


#: Tarn's law compiled (it reads i from the loop state and its model's M̂, Ĉq̇, ĝ and rate).
KERNEL = LawKernel(voltage=tarn_voltage, rate=no_rate, name="rled.control.baselines.tarn:KERNEL",
                   helpers=(model_offsets, cholesky_solve), uses=USES)  # fmt: skip


@dataclass(frozen=True, kw_only=True)
class Tarn(CurrentLaw):
    """Exact linearisation of the third-order model (module docstring).

    Parameters
    ----------
    poles : ndarray, shape (n,)
        λ_j of the triple pole per joint [1/s].
    q_desired : ndarray, shape (n,)
        q_d [rad].
    robot : Robot
        The nominal robot.
    drives : Drives
        The nominal motors (L, R, K_m, K_b, N J N).
    """

    poles: FloatArray
    q_desired: FloatArray
    robot: Robot
    drives: Drives

    #: The gains ``rled compare --tune`` searches: (field, how), how one of "joint"
    #: (one per joint, log-scaled), "signed" or "shared" (:mod:`rled.analysis.law_tuning`).
    searched = (("poles", "joint"),)
    #: What it measures, and the model it needs (the comparison's table).
    needs = ("q, dq, i", "the exact model: M, C, g; L, R, K_m, K_b")

    @cached_property
    def block(self) -> FloatArray:
        """λ, q_d, L, R, K_b, K_m, N J N (n each)."""
        d = self.drives
        return np.concatenate((self.poles, self.q_desired, d.inductance, d.resistance, d.Kb,
                               d.Km, d.reflected_inertia))  # fmt: skip

    def compiled_law(self) -> CompiledLaw:
        """The law's kernel (:data:`KERNEL`), block and robot model."""
        return CompiledLaw(kernel=KERNEL, block=self.block, n_states=0, model=self.robot,
                           uses=USES)  # fmt: skip

    def voltage(
        self, t: float, xc: FloatArray, q: FloatArray, dq: FloatArray, i: FloatArray | None = None
    ) -> FloatArray:
        """u of the module docstring [V].

        Parameters
        ----------
        t : float
            Time [s].
        xc : ndarray, shape (0,)
            No state.
        q, dq : ndarray, shape (n,)
            Link positions [rad] and rates [rad/s].
        i : ndarray, shape (n,)
            Measured currents [A] (required: the law measures them).
        """
        i = measured_current(i, "Tarn's law")
        out, model = np.empty(self.n), evaluate(self.robot, USES, q, dq)
        tarn_voltage(q, dq, i, xc, self.block, model, scratch(self.n, model), out)
        return out

    @classmethod
    def from_proposition1(cls, plant: Plant, c: Proposition1) -> Tarn:
        """λ_j = (K_p,j / D_jj(q_d))^½ from the stated torque gains (module docstring).

        Parameters
        ----------
        plant : Plant
            The nominal plant (what the designer knows, here exactly).
        c : Proposition1
            Proposition 1's gains, from which K_p follows.
        """
        kp = TorqueGains.of(plant, c).Kp
        d = plant.inertia(c.q_desired)
        return cls(
            poles=np.sqrt(kp / np.diag(d)), q_desired=c.q_desired, robot=plant.robot,
            drives=plant.drives,
        )  # fmt: skip
