"""An adaptive backstepping law for the RLED robot that measures current (issue 18).

The RLED literature's adaptive laws that measure current (Burg, Dawson, Hu & de Queiroz,
IEEE TAC 41(7), 1996; Dawson, Hu & Burg, *Nonlinear Control of Electric Machinery*,
1998) were not at hand, so their exact forms are not reproduced.  This law is the
overparameterised adaptive backstepping design of Kanellakopoulos, Kokotović & Morse
("Systematic design of adaptive controllers for feedback linearizable systems", IEEE
TAC 36(11), 1991; Krstić, Kanellakopoulos & Kokotović, *Nonlinear and Adaptive Control
Design*, Wiley 1995, Sec. 4.2) applied to eqs. (1)-(2) for regulation, derived here.
Its first step is Kelly's adaptive PD (the paper's [7], as in
:mod:`rled.control.baselines.adaptive_pd`) at torque level; its second step makes the
current follow that torque's current while adapting the winding's L, R, K_b.

With q̃ = q − q_d, s = q̃/(1 + ‖q̃‖), D = M + N J N and F the viscous friction:

step 1:  i* = K_m⁻¹(−K_p q̃ − K_d q̇ + Y(q) π̂),   π̂̇ = Γ Yᵀ(q)(−q̇ − ε s),
         η = i − i*, and eq. (2) reads D q̈ + (C + F) q̇ = −K_p q̃ − K_d q̇ + Y π̃ + K_m η.
         Kelly's V₁ = ½q̇ᵀDq̇ + ½q̃ᵀK_p q̃ + ½π̃ᵀΓ⁻¹π̃ + ε sᵀD q̇ then has
         V̇₁ = W₁ + (q̇ + ε s)ᵀK_m η, W₁ his (η-free) derivative; with ε = 0,
         W₁ = −q̇ᵀ(K_d + F) q̇.
step 2:  q̈ = a − D⁻¹Y π with a = D⁻¹(K_m i − (C + F) q̇), so di*/dt = b + Φ π with
         b = K_m⁻¹(−K_p q̇ − K_d a + Ẏ π̂ + Y π̂̇) and Φ = K_m⁻¹K_d D⁻¹Y (n × p).
         Eq. (1) per joint: L_j η̇_j = u_j − R_j i_j − K_b,j q̇_j − L_j b_j − φ_jᵀρ_j with
         ρ_j = L_j π (the overparameterisation: ρ_j estimated apart from π).  The law

         u_j = R̂_j i_j + K̂_b,j q̇_j + L̂_j b_j + φ_jᵀρ̂_j − K_m,j(q̇_j + ε s_j) − k_j η_j,
         dR̂_j/dt = −γ_R,j η_j i_j,  dK̂_b,j/dt = −γ_b,j η_j q̇_j,
         dL̂_j/dt = −γ_L,j η_j b_j,  dρ̂_j/dt = −γ_ρ,j η_j φ_j,

         makes V₂ = V₁ + ½ Σ_j [L_j η_j² + R̃_j²/γ_R,j + K̃_b,j²/γ_b,j + L̃_j²/γ_L,j
         + ‖ρ̃_j‖²/γ_ρ,j] decrease as V̇₂ = W₁ − Σ_j k_j η_j².

Ẏ = Σ_k (∂Y/∂q_k) q̇_k, D, Cq̇ and Y are terms of the law's robot model
(:mod:`rled.control.model_terms`): Ẏ exact on the compiled path, by central differences
of the robot's own regressor on the reference path.
The proof needs D, C, F and K_m exact and adapts the rest: g (through π), L, R, K_b.

Gains by one stated procedure, none tuned to lose: K_p, K_d, Γ and ε those of the
adaptive PD (:mod:`rled.control.baselines.torque`); k_j = α L̂_j with α =
:data:`rled.control.baselines.cascade.BANDWIDTH_RATIO` R̂_j/L̂_j, the cascade's current
bandwidth; each adaptation gain γ_X,j = X̂_j²/(L̂_j I_j²), so that a relative error of
one in an estimate weighs in V₂ as a current error I_j = K_p,j · (1 rad)/K_m,j does (for
ρ_j, X̂_j = L̂_j ‖π̂₀‖).  The winding estimates start at the nominal values (the state
holds their deviations), π̂ and ρ̂ at zero, as the adaptive PD's π̂ does.

Needs: position, velocity and current measurement; D, C, F and K_m; g's structure.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from functools import cached_property
from types import MappingProxyType

import numpy as np

from rled.control.baselines.cascade import BANDWIDTH_RATIO
from rled.control.baselines.current import CurrentLaw
from rled.control.baselines.torque import TorqueGains
from rled.control.model_terms import evaluate, model_offsets, scratch
from rled.control.proposition1 import Proposition1
from rled.control.protocol import CompiledLaw, LawKernel, measured_current
from rled.core.linalg import cholesky_solve
from rled.core.validation import FloatArray
from rled.model.drives import Drives
from rled.model.plant import Plant
from rled.model.robots.protocol import Robot

#: The terms of its robot model the law reads.
USES = ("regressor", "regressor_rate", "dynamics")


def backstepping_signals(
    q: FloatArray, dq: FloatArray, i: FloatArray, xc: FloatArray, lp: FloatArray,
    model: FloatArray, work: FloatArray,
) -> None:  # fmt: skip
    """Kernel of the module docstring's η, s, b (n each), π̂̇ (p) and Φ (n × p, row-major)
    into ``work`` (in that order, Φ at 3n + np), from the block q_d, R, K_b, L, K_m,
    N J N, F, K_p, K_d, k, γ_R, γ_b, γ_L, γ_ρ (n each), ε, Γ (p); q̈'s a = D⁻¹(K_m i −
    (C + F) q̇) and D⁻¹Y by Cholesky solves, D = M̂ + N J N."""
    n = q.shape[0]
    p, oy, ody, om, oc, _, _ = model_offsets(n, model.shape[0])
    eta, s, b = work[:n], work[n : 2 * n], work[2 * n : 3 * n]
    dpi, phi = work[3 * n : 3 * n + p], work[3 * n + n * p : 3 * n + 2 * n * p]
    o = 3 * n + 2 * n * p
    d = work[o : o + n * n].reshape((n, n))
    rhs, sol = work[o + n * n : o + n * n + n], work[o + n * n + n : o + n * n + 2 * n]
    eps = lp[14 * n]
    norm = 0.0
    for j in range(n):
        e = q[j] - lp[j]
        norm += e * e
    scale = 1.0 / (1.0 + math.sqrt(norm))
    for j in range(n):
        e = q[j] - lp[j]
        s[j] = e * scale
        torque = -lp[7 * n + j] * e - lp[8 * n + j] * dq[j]
        for c in range(p):
            torque += model[oy + j * p + c] * xc[c]
        eta[j] = i[j] - torque / lp[4 * n + j]
    for c in range(p):
        acc = 0.0
        for j in range(n):
            acc += model[oy + j * p + c] * (-dq[j] - eps * s[j])
        dpi[c] = lp[14 * n + 1 + c] * acc
    for col in range(-1, p):  # -1: a = D⁻¹(K_m i − (C + F) q̇); then D⁻¹ Y's columns
        for j in range(n):
            for k in range(n):
                d[j, k] = model[om + j * n + k]
            d[j, j] += lp[5 * n + j]
            if col < 0:
                rhs[j] = lp[4 * n + j] * i[j] - model[oc + j] - lp[6 * n + j] * dq[j]
            else:
                rhs[j] = model[oy + j * p + col]
        cholesky_solve(d, rhs, sol)
        for j in range(n):
            if col < 0:
                acc = -lp[7 * n + j] * dq[j] - lp[8 * n + j] * sol[j]
                for c in range(p):
                    acc += model[ody + j * p + c] * xc[c] + model[oy + j * p + c] * dpi[c]
                b[j] = acc / lp[4 * n + j]
            else:
                phi[j * p + col] = lp[8 * n + j] / lp[4 * n + j] * sol[j]


def backstepping_voltage(
    q: FloatArray, dq: FloatArray, i: FloatArray, xc: FloatArray, lp: FloatArray,
    model: FloatArray, work: FloatArray, out: FloatArray,
) -> None:  # fmt: skip
    """Kernel of u_j = R̂_j i_j + K̂_b,j q̇_j + L̂_j b_j + φ_jᵀρ̂_j − K_m,j(q̇_j + ε s_j) −
    k_j η_j [V] (block as :func:`backstepping_signals`'; state π̂, the deviations of R̂,
    K̂_b, L̂, then ρ̂)."""
    n = q.shape[0]
    backstepping_signals(q, dq, i, xc, lp, model, work)
    p = model_offsets(n, model.shape[0])[0]
    eps = lp[14 * n]
    for j in range(n):
        u = ((lp[n + j] + xc[p + j]) * i[j] + (lp[2 * n + j] + xc[p + n + j]) * dq[j]
             + (lp[3 * n + j] + xc[p + 2 * n + j]) * work[2 * n + j]
             - lp[4 * n + j] * (dq[j] + eps * work[n + j]) - lp[9 * n + j] * work[j])  # fmt: skip
        for c in range(p):
            u += work[3 * n + n * p + j * p + c] * xc[p + 3 * n + j * p + c]
        out[j] = u


def backstepping_rate(
    q: FloatArray, dq: FloatArray, i: FloatArray, xc: FloatArray, u: FloatArray,
    lp: FloatArray, model: FloatArray, work: FloatArray, out: FloatArray,
) -> None:  # fmt: skip
    """Kernel of (π̂̇, dR̂/dt, dK̂_b/dt, dL̂/dt, ρ̂̇) of the module docstring."""
    n = q.shape[0]
    backstepping_signals(q, dq, i, xc, lp, model, work)
    p = model_offsets(n, model.shape[0])[0]
    for c in range(p):
        out[c] = work[3 * n + c]
    for j in range(n):
        eta = work[j]
        out[p + j] = -lp[10 * n + j] * eta * i[j]
        out[p + n + j] = -lp[11 * n + j] * eta * dq[j]
        out[p + 2 * n + j] = -lp[12 * n + j] * eta * work[2 * n + j]
        for c in range(p):
            out[p + 3 * n + j * p + c] = -lp[13 * n + j] * eta * work[3 * n + n * p + j * p + c]


#: The backstepping law compiled (it reads i from the loop state and its model's Y, Ẏ,
#: M̂ and Ĉq̇).
KERNEL = LawKernel(
    voltage=backstepping_voltage, rate=backstepping_rate,
    name="rled.control.baselines.backstepping:KERNEL",
    helpers=(model_offsets, cholesky_solve, backstepping_signals), uses=USES,
)  # fmt: skip


@dataclass(frozen=True, kw_only=True)
class Backstepping(CurrentLaw):
    """Overparameterised adaptive backstepping (module docstring).

    Parameters
    ----------
    Kp, Kd : ndarray, shape (n,)
        Step 1's gains [N m/rad], [N m s/rad].
    epsilon : float
        ε [1/s] of Kelly's update.
    Gamma : ndarray, shape (p,)
        Γ per gravity parameter.
    k : ndarray, shape (n,)
        The current-error gains k_j [V/A].
    gamma : ndarray, shape (4, n)
        γ_R, γ_b, γ_L, γ_ρ per joint.
    q_desired : ndarray, shape (n,)
        q_d [rad].
    robot : Robot
        The nominal robot (D, C and the regressor Y).
    drives : Drives
        The nominal motors (K_m, N J N exact; L, R, K_b the estimates' start).
    viscous : ndarray, shape (n,)
        The viscous friction F [N m s/rad], seen at the links (Coulomb friction is not
        modelled).
    """

    Kp: FloatArray
    Kd: FloatArray
    epsilon: float
    Gamma: FloatArray
    k: FloatArray
    gamma: FloatArray
    q_desired: FloatArray
    robot: Robot
    drives: Drives
    viscous: FloatArray

    #: The gains ``rled compare --tune`` searches: (field, how), how one of "joint"
    #: (one per joint, log-scaled), "signed" or "shared" (:mod:`rled.analysis.law_tuning`).
    searched = (
        ("Kp", "joint"),
        ("Kd", "joint"),
        ("epsilon", "shared"),
        ("Gamma", "shared"),
        ("k", "joint"),
        ("gamma", "shared"),
    )
    #: What it measures, and the model it needs (the comparison's table).
    needs = ("q, dq, i", "M, C, K_m, F, N J N; g's structure (g, L, R, K_b adapted)")

    @property
    def n_states(self) -> int:
        """π̂ (p), the deviations of R̂, K̂_b, L̂ (n each) and ρ̂ (n p)."""
        p = int(self.Gamma.size)
        return p + 3 * self.n + self.n * p

    @cached_property
    def block(self) -> FloatArray:
        """q_d, R, K_b, L, K_m, N J N, F, K_p, K_d, k, γ_R, γ_b, γ_L, γ_ρ (n each), ε, Γ."""
        d = self.drives
        return np.concatenate((
            self.q_desired, d.resistance, d.Kb, d.inductance, d.Km, d.reflected_inertia,
            self.viscous, self.Kp, self.Kd, self.k, np.ravel(self.gamma), [self.epsilon],
            self.Gamma,
        ))  # fmt: skip

    def compiled_law(self) -> CompiledLaw:
        """The law's kernel (:data:`KERNEL`), block and robot model."""
        return CompiledLaw(kernel=KERNEL, block=self.block, n_states=self.n_states,
                           model=self.robot, uses=USES)  # fmt: skip

    def derivative(
        self, t: float, xc: FloatArray, q: FloatArray, dq: FloatArray, i: FloatArray | None = None
    ) -> FloatArray:
        """(π̂̇, dR̂/dt, dK̂_b/dt, dL̂/dt, ρ̂̇) of the module docstring.

        Parameters
        ----------
        t : float
            Time [s].
        xc : ndarray, shape (n_states,)
            The estimates.
        q, dq : ndarray, shape (n,)
            Link positions [rad] and rates [rad/s].
        i : ndarray, shape (n,)
            Measured armature currents [A] (required: the law measures them).
        """
        i = measured_current(i, "the backstepping law")
        out, model = np.empty(self.n_states), evaluate(self.robot, USES, q, dq)
        backstepping_rate(q, dq, i, xc, np.zeros(self.n), self.block, model,
                          scratch(self.n, model), out)  # fmt: skip
        return out

    def voltage(
        self, t: float, xc: FloatArray, q: FloatArray, dq: FloatArray, i: FloatArray | None = None
    ) -> FloatArray:
        """u of the module docstring [V].

        Parameters
        ----------
        t : float
            Time [s].
        xc : ndarray, shape (n_states,)
            The estimates.
        q, dq : ndarray, shape (n,)
            Link positions [rad] and rates [rad/s].
        i : ndarray, shape (n,)
            Measured armature currents [A] (required: the law measures them).
        """
        i = measured_current(i, "the backstepping law")
        out, model = np.empty(self.n), evaluate(self.robot, USES, q, dq)
        backstepping_voltage(q, dq, i, xc, self.block, model, scratch(self.n, model), out)
        return out

    def named_states(self, xc: FloatArray) -> Mapping[str, FloatArray]:
        """``pi_hat`` (..., p); ``resistance``, ``back_emf``, ``inductance`` (..., n), the
        estimates themselves; ``rho_hat`` (..., n p).

        Parameters
        ----------
        xc : ndarray, shape (..., n_states)
            The law's state.
        """
        p, n = int(self.Gamma.size), self.n
        d = self.drives
        nominal = (d.resistance, d.Kb, d.inductance)
        names = ("resistance", "back_emf", "inductance")
        states = {"pi_hat": xc[..., :p], "rho_hat": xc[..., p + 3 * n :]}
        for j, (name, x0) in enumerate(zip(names, nominal, strict=True)):
            states[name] = x0 + xc[..., p + j * n : p + (j + 1) * n]
        return MappingProxyType(states)

    @classmethod
    def from_proposition1(cls, plant: Plant, c: Proposition1) -> Backstepping:
        """Gains by the stated procedure of the module docstring.

        Parameters
        ----------
        plant : Plant
            The nominal plant (what the designer knows).
        c : Proposition1
            Proposition 1's gains, from which the torque gains follow.
        """
        g = TorqueGains.of(plant, c)
        d = plant.drives
        n = plant.robot.n
        current = g.Kp / d.Km  # I_j: the current K_p asks per radian [A]
        energy = d.inductance * current**2
        pi0 = float(np.linalg.norm(plant.robot.gravity_parameters)) or 1.0
        scales = np.stack([d.resistance, d.Kb, d.inductance, d.inductance * pi0])
        f = plant.friction
        viscous = np.zeros(n) if f is None else f.viscous * f.side_ratio(d.gear_ratio) ** 2
        return cls(
            Kp=g.Kp, Kd=g.Kd, epsilon=c.epsilon, Gamma=g.Gamma,
            k=BANDWIDTH_RATIO * d.resistance, gamma=scales**2 / energy,
            q_desired=c.q_desired, robot=plant.robot, drives=d, viscous=np.array(viscous),
        )  # fmt: skip
