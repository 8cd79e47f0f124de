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
The directional derivative of τ_id is taken by central differences of the robot's own
M, C, g (step 1e-6 relative), so any robot model serves.  Gains by one stated
procedure: a triple pole at −λ_j per joint, k₀ = λ³, k₁ = 3λ², k₂ = 3λ, with λ_j the
natural frequency of the torque-level PD + g design, (K_p,j / D_jj(q_d))^½ (the gains
of :mod:`rled.control.baselines.torque`): the same outer speed, none tuned to lose.

Needs: position, velocity and current measurement; the exact model (M, C, g and L, R,
K_m, K_b).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from rled.control.baselines.current import CurrentLaw
from rled.control.baselines.torque import TorqueGains
from rled.control.proposition1 import Proposition1
from rled.control.protocol import measured_current
from rled.core.validation import FloatArray
from rled.model.drives import Drives
from rled.model.plant import Plant, armature_voltage, link_inertia
from rled.model.robots.protocol import Robot

#: Relative step of the central difference of τ_id.
STEP = 1e-6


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

    def inverse_dynamics(self, q: FloatArray, dq: FloatArray, ddq: FloatArray) -> FloatArray:
        """τ_id = D(q) q̈ + C(q, q̇) q̇ + g(q) [N m], D with the rotors.

        Parameters
        ----------
        q, dq, ddq : ndarray, shape (n,)
            Link positions, rates and accelerations.
        """
        r = self.robot
        d = link_inertia(r, self.drives, q)
        return np.asarray(d @ ddq + r.coriolis_matrix(q, dq) @ dq + r.gravity(q))

    def acceleration(self, q: FloatArray, dq: FloatArray, i: FloatArray) -> FloatArray:
        """q̈ = D⁻¹(K_m i − C q̇ − g), the model's acceleration at the measured current.

        Parameters
        ----------
        q, dq : ndarray, shape (n,)
            Link positions [rad] and rates [rad/s].
        i : ndarray, shape (n,)
            Measured currents [A].
        """
        r = self.robot
        d = link_inertia(r, self.drives, q)
        rhs = self.drives.Km * i - r.coriolis_matrix(q, dq) @ dq - r.gravity(q)
        return np.asarray(np.linalg.solve(d, rhs))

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
        lam = self.poles
        ddq = self.acceleration(q, dq, i)
        v = -3 * lam * ddq - 3 * lam**2 * dq - lam**3 * (q - self.q_desired)
        h = STEP * max(1.0, float(np.abs(q).max()))
        rate = (
            self.inverse_dynamics(q + h * dq, dq + h * ddq, ddq)
            - self.inverse_dynamics(q - h * dq, dq - h * ddq, ddq)
        ) / (2 * h)
        d = link_inertia(self.robot, self.drives, q)
        di = (d @ v + rate) / self.drives.Km
        dr = self.drives
        return armature_voltage(inductance=dr.inductance, resistance=dr.resistance, Kb=dr.Kb,
                                i=i, di=di, dq=dq)  # fmt: skip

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
