"""The Lyapunov function W of (24), its derivative along the closed loop, and bound (27).

W needs the proof's split of the electrical error ξ = i − R⁻¹u_c into ρ + σ, (18)-(19).
Only ξ is a function of the plant and controller states, so :class:`ProofStates` wraps
the regulator and integrates ρ by (18) next to it (it does not change u); σ = ξ − ρ.
ρ(0) = σ(0) = ξ(0)/2, the minimum-norm split (see :mod:`rled.analysis.certify.check`).

``dW`` is the exact time derivative: the gradient of W dotted with the closed-loop
vector field of the *original* equations (1)-(2), (8)-(9) (no finite differences), with
Ḋ = C + Cᵀ, property (4).  ``bound27`` is the right side of (27) at the same state,
with the proof's gains of the simulated plant and its robot constants.  The proof rests
on dW ≤ bound27.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from types import MappingProxyType

import numpy as np

from rled.analysis.certify.remark2 import Derived, Gains, derive, proof_voltage
from rled.control.proposition1 import Proposition1
from rled.core.validation import FloatArray
from rled.model.plant import Plant
from rled.model.robots.protocol import RobotBounds
from rled.model.uncertainty import MotorBox
from rled.sim.trajectory import Trajectory


@dataclass(frozen=True)
class ProofStates:
    """Proposition 1 plus the proof's ρ of (18) as extra (analysis-only) state."""

    inner: Proposition1
    plant: Plant
    rho0: FloatArray

    @property
    def n(self) -> int:
        """Number of joints."""
        return self.inner.n

    @property
    def n_states(self) -> int:
        """The regulator's states and ρ."""
        return self.inner.n_states + self.n

    def initial_state(self) -> FloatArray:
        """(ϑ(0), θ̂(0), ρ(0))."""
        return np.concatenate((self.inner.initial_state(), self.rho0))

    def derivative(self, t: float, xc: FloatArray, q: FloatArray, dq: FloatArray) -> FloatArray:
        """Regulator derivative and L ρ̇ = −Rρ − K_b[q̇ + ε(q̃ − ϑ)], (18)."""
        k, c, d = self.inner.n_states, self.inner, self.plant.drives
        rho = xc[k:]
        drive = dq + c.epsilon * ((q - c.q_desired) - xc[: self.n])
        rho_dot = (-d.resistance * rho - d.Kb * drive) / d.inductance
        return np.concatenate((c.derivative(t, xc[:k], q, dq), rho_dot))

    def voltage(self, t: float, xc: FloatArray, q: FloatArray, dq: FloatArray) -> FloatArray:
        """The regulator's u, unchanged."""
        return self.inner.voltage(t, xc[: self.inner.n_states], q, dq)

    def named_states(self, xc: FloatArray) -> Mapping[str, FloatArray]:
        """The regulator's blocks and ``rho``."""
        out = dict(self.inner.named_states(xc[..., : self.inner.n_states]))
        out["rho"] = xc[..., self.inner.n_states :]
        return MappingProxyType(out)


def with_proof_states(plant: Plant, controller: Proposition1, x0: FloatArray) -> ProofStates:
    """Wrap ``controller`` with ρ(0) = ξ(0)/2 for the plant state ``x0`` = (i, q, q̇)."""
    lyap = Lyapunov.of(plant, controller)
    n = plant.n
    xc0 = controller.initial_state()
    xi0 = lyap.xi(x0[:n], x0[n : 2 * n], xc0[:n], xc0[n:])
    return ProofStates(inner=controller, plant=plant, rho0=0.5 * xi0)


@dataclass(frozen=True)
class LyapunovValues:
    """W, dW/dt and the right side of (27), each shape (T,)."""

    W: FloatArray
    dW: FloatArray
    bound27: FloatArray


@dataclass(frozen=True, kw_only=True)
class Lyapunov:
    """W (24) and (27) for one plant and regulator (the proof's gains at that plant)."""

    plant: Plant
    controller: Proposition1
    derived: Derived
    bounds: RobotBounds

    @classmethod
    def of(cls, plant: Plant, controller: Proposition1, bound_norm: str = "paper") -> Lyapunov:
        """Build with the exact plant (no uncertainty); ``bound_norm`` as in
        :func:`rled.analysis.certify.check.check`."""
        derived = derive(
            Gains.of(controller),
            controller.phi_desired,
            MotorBox.around(plant.drives),
            pieces=1,
        )
        bounds = plant.robot.bounds(plant.drives.reflected_inertia, norm=bound_norm)
        return cls(plant=plant, controller=controller, derived=derived, bounds=bounds)

    def xi(
        self, i: FloatArray, q: FloatArray, vartheta: FloatArray, theta_hat: FloatArray
    ) -> FloatArray:
        """ξ = i − R⁻¹u_c, u_c = −K̲_P q̃ − K̲_D ϑ + Φ(q_d)θ̂."""
        c, d = self.controller, self.derived
        u_c = proof_voltage(
            d.KP_low.lo, d.KD_low.lo, q - c.q_desired, vartheta, c.phi_desired, theta_hat
        )
        return np.asarray(i - u_c / self.plant.drives.resistance)

    def at(
        self,
        i: FloatArray,
        q: FloatArray,
        dq: FloatArray,
        vartheta: FloatArray,
        theta_hat: FloatArray,
        rho: FloatArray,
    ) -> tuple[float, float, float]:
        """(W, dW/dt, bound27) at one state of the closed loop (with ρ)."""
        p, c, dv = self.plant, self.controller, self.derived
        rob, drv = p.robot, p.drives
        eps, B = c.epsilon, c.B
        kpp, kd, kv = dv.KP_prime.lo, dv.KD.lo, dv.Kv.lo
        kpl, kdl = dv.KP_low.lo, dv.KD_low.lo
        q_d = c.q_desired
        g_d = rob.gravity(q_d)
        delta = q_d + g_d / kpp
        d1 = -0.5 * g_d @ (g_d / kpp) - rob.potential_energy(q_d)
        cols = [k for k, _ in p.columns]
        gamma_prime_inv = drv.Km[cols] / (drv.resistance[cols] * c.Gamma)
        q_err = q - q_d
        theta_err = theta_hat - p.theta_star
        xi = self.xi(i, q, vartheta, theta_hat)
        sigma = xi - rho
        D = p.inertia(q)
        Cm = rob.coriolis_matrix(q, dq)
        D_dot = Cm + Cm.T
        Ddq = D @ dq
        L, R, Km, Kb = drv.inductance, drv.resistance, drv.Km, drv.Kb

        W = (
            0.5 * dq @ Ddq
            + 0.5 * np.sum(kd / B * vartheta**2)
            + d1
            + 0.5 * np.sum(kpp * (q - delta) ** 2)
            + rob.potential_energy(q)
            + eps * (q_err @ Ddq - vartheta @ Ddq)
            + 0.5 * np.sum(gamma_prime_inv * theta_err**2)
            + 0.5 * np.sum(L * rho**2)
            + 0.5 * np.sum(Km / kv * L * sigma**2)
        )

        # the closed loop, from the original equations
        xc = np.concatenate((vartheta, theta_hat))
        u = c.voltage(0.0, xc, q, dq)
        xdot = p._dynamics(np.concatenate((i, q, dq)), u)
        di, ddq = xdot[: p.n], xdot[2 * p.n :]
        ctrl_dot = c.derivative(0.0, xc, q, dq)
        dvartheta, dtheta = ctrl_dot[: p.n], ctrl_dot[p.n :]
        drho = (-R * rho - Kb * (dq + eps * (q_err - vartheta))) / L
        du_c = proof_voltage(kpl, kdl, dq, dvartheta, c.phi_desired, dtheta)  # u_c is linear
        dsigma = di - du_c / R - drho
        Dddq = D @ ddq

        dW = (
            dq @ Dddq
            + 0.5 * dq @ D_dot @ dq
            + np.sum(kd / B * vartheta * dvartheta)
            + np.sum(kpp * (q - delta) * dq)
            + rob.gravity(q) @ dq
            + eps * (dq @ Ddq + q_err @ D_dot @ dq + q_err @ Dddq)
            - eps * (dvartheta @ Ddq + vartheta @ D_dot @ dq + vartheta @ Dddq)
            + np.sum(gamma_prime_inv * theta_err * dtheta)
            + np.sum(L * rho * drho)
            + np.sum(Km / kv * L * sigma * dsigma)
        )

        return float(W), float(dW), self.bound27(q_err, dq, vartheta, rho, sigma)

    def bound27(
        self,
        q_err: FloatArray,
        dq: FloatArray,
        vartheta: FloatArray,
        rho: FloatArray,
        sigma: FloatArray,
    ) -> float:
        """The right side of (27) at a state."""
        c, dv, b = self.controller, self.derived, self.bounds
        eps, A, B = c.epsilon, c.A, c.B
        kpp, kd, kv = dv.KP_prime.lo, dv.KD.lo, dv.Kv.lo
        drv = self.plant.drives
        lm_kdab = np.min(kd * A / B)
        nq, nv, nr = np.linalg.norm(q_err), np.linalg.norm(vartheta), np.linalg.norm(rho)
        ndq, ns = np.linalg.norm(dq), np.linalg.norm(sigma)
        q1 = np.array(
            [
                [2 * kpp.min() - 2 * b.k_g, -kpp.max() - kd.max() - b.k_g, 0.0],
                [-kpp.max() - kd.max() - b.k_g, lm_kdab / (2 * eps), 0.0],
                [0.0, 0.0, 2 / eps * drv.resistance.min()],
            ]
        )
        q2 = np.array(
            [
                [lm_kdab / (2 * eps), -A.max() * b.d_M, 0.0],
                [-A.max() * b.d_M, B.min() * b.d_m, 0.0],
                [0.0, 0.0, 2 / eps * np.min(drv.Km / kv * drv.resistance)],
            ]
        )
        w = np.array([nq, nv, nr])
        z = np.array([nv, ndq, ns])
        return float(
            -eps / 2 * w @ q1 @ w
            - eps / 2 * z @ q2 @ z
            - eps * (0.5 * B.min() * b.d_m - b.d_M - b.k_c * nv - b.k_c * nq) * ndq**2
            - (0.5 * lm_kdab - eps * kd.max()) * nv**2
        )

    def along(self, traj: Trajectory) -> LyapunovValues:
        """W, dW and bound27 at every sample of a run made with :class:`ProofStates`."""
        s = traj.controller_states
        vals = np.array(
            [
                self.at(
                    traj.current[k],
                    traj.q[k],
                    traj.dq[k],
                    s["vartheta"][k],
                    s["theta_hat"][k],
                    s["rho"][k],
                )
                for k in range(traj.t.size)
            ]
        ).reshape(-1, 3)
        return LyapunovValues(W=vals[:, 0], dW=vals[:, 1], bound27=vals[:, 2])


@dataclass(frozen=True, kw_only=True)
class Verdict:
    """Where the inequality dW ≤ bound27 that the proof rests on fails along a run.

    Parameters
    ----------
    samples : int
        Samples checked.
    violations : int
        Samples with dW > bound27.
    first : int or None
        Index of the first such sample (``None``: it holds everywhere).
    """

    samples: int
    violations: int
    first: int | None

    @property
    def holds(self) -> bool:
        """dW ≤ bound27 at every sample."""
        return self.violations == 0


def verdict(values: LyapunovValues) -> Verdict:
    """Check dW ≤ bound27 (27) at every sample.

    Parameters
    ----------
    values : LyapunovValues
        From :meth:`Lyapunov.along`.
    """
    bad = np.flatnonzero(values.dW > values.bound27)
    return Verdict(
        samples=int(values.W.size),
        violations=int(bad.size),
        first=int(bad[0]) if bad.size else None,
    )
