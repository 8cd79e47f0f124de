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

Ẏ = Σ_k (∂Y/∂q_k) q̇_k is taken by central differences of the robot's own regressor.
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

from collections.abc import Mapping
from dataclasses import dataclass
from types import MappingProxyType

import numpy as np

from rled.control.baselines.cascade import BANDWIDTH_RATIO
from rled.control.baselines.current import CurrentLaw
from rled.control.baselines.torque import TorqueGains
from rled.control.proposition1 import Proposition1
from rled.control.protocol import measured_current
from rled.core.validation import FloatArray
from rled.model.drives import Drives
from rled.model.plant import Plant, link_inertia
from rled.model.robots.protocol import Robot

#: Relative step of the central difference of Y(q) along q̇.
STEP = 1e-6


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

    @property
    def n_states(self) -> int:
        """π̂ (p), the deviations of R̂, K̂_b, L̂ (n each) and ρ̂ (n p)."""
        p = int(self.Gamma.size)
        return p + 3 * self.n + self.n * p

    def _split(self, xc: FloatArray) -> tuple[FloatArray, FloatArray, FloatArray]:
        """π̂ (p); R̂, K̂_b, L̂ (3, n); ρ̂ (n, p)."""
        p, n = int(self.Gamma.size), self.n
        d = self.drives
        winding = np.stack([d.resistance, d.Kb, d.inductance]) + xc[p : p + 3 * n].reshape(3, n)
        return xc[:p], winding, xc[p + 3 * n :].reshape(n, p)

    def _signals(
        self, xc: FloatArray, q: FloatArray, dq: FloatArray, i: FloatArray
    ) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray, FloatArray, FloatArray]:
        """η, s, b, Φ (n, p), π̂̇ and the estimates' (R̂, K̂_b, L̂) of the module docstring."""
        pi_hat, winding, _ = self._split(xc)
        r, km = self.robot, self.drives.Km
        q_err = q - self.q_desired
        s = q_err / (1.0 + np.linalg.norm(q_err))
        y = r.gravity_regressor(q)
        eta = i - (-self.Kp * q_err - self.Kd * dq + y @ pi_hat) / km
        d = link_inertia(r, self.drives, q)
        a = np.linalg.solve(d, km * i - r.coriolis_matrix(q, dq) @ dq - self.viscous * dq)
        dpi = self.Gamma * (y.T @ (-dq - self.epsilon * s))
        h = STEP * max(1.0, float(np.abs(q).max()))
        dy = (r.gravity_regressor(q + h * dq) - r.gravity_regressor(q - h * dq)) / (2 * h)
        b = (-self.Kp * dq - self.Kd * a + dy @ pi_hat + y @ dpi) / km
        phi = (self.Kd / km)[:, None] * np.linalg.solve(d, y)
        return eta, s, b, phi, dpi, winding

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
        eta, _, b, phi, dpi, _ = self._signals(xc, q, dq, i)
        g = self.gamma
        winding = -g[:3] * eta * np.stack([i, dq, b])
        rho = -(g[3] * eta)[:, None] * phi
        return np.concatenate([dpi, winding.ravel(), rho.ravel()])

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
        eta, s, b, phi, _, (r_hat, kb_hat, l_hat) = self._signals(xc, q, dq, i)
        _, _, rho = self._split(xc)
        km = self.drives.Km
        return np.asarray(
            r_hat * i + kb_hat * dq + l_hat * b + np.sum(phi * rho, axis=1)
            - km * (dq + self.epsilon * s) - self.k * eta
        )  # fmt: skip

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
