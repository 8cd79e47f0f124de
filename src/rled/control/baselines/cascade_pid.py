"""The cascade servo drives ship: a PID position loop with anti-windup over the PI current
loop.

:mod:`rled.control.baselines.cascade` has PD + ĝ outside; with the nominal K̂_m its
gravity compensation leaves an offset that no gains remove.  A drive's position loop
integrates the error instead, so this law adds the integral to the outer loop, with
gravity feed-forward kept (the common "PID plus feed-forward"):

    τ* = −K_p q̃ − K_d q̇ − K_i z + ĝ(q),   ż = q̃,   i* = K̂_m⁻¹ τ*,
    u  = α L̂ (i* − i) + α R̂ ∫(i* − i) dt + K̂_b q̇,

the inner loop being the cascade's PI current controller with the internal-model rule
(Harnefors & Nee 1998; α = 10 R̂/L̂ by default).  With the drive's limits
(``motors.current_limit`` clamps i* to ±I, ``motors.voltage_limit`` clips u to ±U) both
integrators are driven back by back-calculation (Åström & Hägglund, *Advanced PID
Control*, ISA 2006, Sec. 3.5): the current loop's as in the cascade, and the position
loop's by the torque the clamp removed,

    ż = q̃ − (τ_c − τ*) / (K_i T_t),   τ_c = K̂_m clamp(i*, ±I),   T_t = (T_i T_d)^½,

with T_i = K_p/K_i and T_d = K_d/K_p, the tracking time the same book suggests.  Its
gains by the stated procedure of :mod:`rled.control.baselines.torque`: K_p, K_d of PD + g,
K_i = ε K_p (as the PID baseline).

Needs: position, velocity and current measurement; g(q) and the motor's L, R, K_m, K_b
(nominal values).
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from functools import cached_property
from types import MappingProxyType

import numpy as np

from rled.control.baselines.cascade import BANDWIDTH_RATIO
from rled.control.baselines.current import CurrentLaw
from rled.control.baselines.torque import StaticMotorModel, TorqueGains
from rled.control.model_terms import evaluate, scratch
from rled.control.proposition1 import Proposition1
from rled.control.protocol import CompiledLaw, LawKernel, measured_current
from rled.core.validation import FloatArray
from rled.model.plant import Plant
from rled.model.robots.protocol import Robot


def pid_reference(
    q: FloatArray,
    dq: FloatArray,
    xc: FloatArray,
    lp: FloatArray,
    model: FloatArray,
    out: FloatArray,
) -> None:
    """Kernel of the unclamped i* = K̂_m⁻¹ (−K_p q̃ − K_d q̇ − K_i z + ĝ(q)) [A] (block: R̂,
    K̂_m, K̂_b, q_d, K_p, K_d, L̂, α, K_i, T_t, I, U; state: ∫(i* − i), z)."""
    n = q.shape[0]
    for j in range(n):
        tau = (
            -lp[4 * n + j] * (q[j] - lp[3 * n + j])
            - lp[5 * n + j] * dq[j]
            - lp[8 * n + j] * xc[n + j]
            + model[j]
        )
        out[j] = tau / lp[n + j]


def pid_cascade_voltage(
    q: FloatArray,
    dq: FloatArray,
    i: FloatArray,
    xc: FloatArray,
    lp: FloatArray,
    model: FloatArray,
    work: FloatArray,
    out: FloatArray,
) -> None:
    """Kernel of u [V]: the PI current loop on i* clamped to ±I, clipped to ±U."""
    n = q.shape[0]
    pid_reference(q, dq, xc, lp, model, out)
    for j in range(n):
        a, limit, supply = lp[7 * n + j], lp[10 * n + j], lp[11 * n + j]
        ref = min(max(out[j], -limit), limit)
        v = lp[6 * n + j] * (a * (ref - i[j])) + lp[j] * (a * xc[j]) + lp[2 * n + j] * dq[j]
        out[j] = min(max(v, -supply), supply)


def pid_cascade_rate(
    q: FloatArray,
    dq: FloatArray,
    i: FloatArray,
    xc: FloatArray,
    u: FloatArray,
    lp: FloatArray,
    model: FloatArray,
    work: FloatArray,
    out: FloatArray,
) -> None:
    """Kernel of the two integrators' rates, each with its back-calculation (module
    docstring): out[:n] = d/dt ∫(i* − i), out[n:] = ż."""
    n = q.shape[0]
    pid_reference(q, dq, xc, lp, model, out)
    for j in range(n):
        a, inductance, limit, supply = lp[7 * n + j], lp[6 * n + j], lp[10 * n + j], lp[11 * n + j]
        raw = out[j]
        ref = min(max(raw, -limit), limit)
        e = ref - i[j]
        v = inductance * (a * e) + lp[j] * (a * xc[j]) + lp[2 * n + j] * dq[j]
        clipped = min(max(v, -supply), supply)
        out[j] = e + (clipped - v) / (a * inductance)
        removed = lp[n + j] * (ref - raw)  # τ_c − τ*, zero while i* is inside ±I
        out[n + j] = (q[j] - lp[3 * n + j]) - removed / (lp[8 * n + j] * lp[9 * n + j])


#: The PID cascade's compiled kernels (they read i from the loop state).
KERNEL = LawKernel(
    voltage=pid_cascade_voltage,
    rate=pid_cascade_rate,
    name="rled.control.baselines.cascade_pid:KERNEL",
    helpers=(pid_reference,),
    uses=("gravity",),
)


@dataclass(frozen=True, kw_only=True)
class CascadePID(CurrentLaw):
    """PID + ĝ position loop over a PI current loop, with anti-windup (module docstring).

    Parameters
    ----------
    Kp, Kd, Ki : ndarray, shape (n,)
        Outer-loop gains [N m/rad], [N m s/rad], [N m/(rad s)], positive.
    q_desired : ndarray, shape (n,)
        q_d [rad].
    robot : Robot
        The nominal robot (its g(q)).
    motor : StaticMotorModel
        Nominal R̂, K̂_m, K̂_b.
    inductance : ndarray, shape (n,)
        Nominal L̂ [H].
    bandwidth : ndarray, shape (n,)
        α, the current loop's bandwidth [rad/s].
    current_limit : ndarray, shape (n,), optional
        I, the clamp of i* [A] (the drive's rating; none: no clamp).
    supply : ndarray, shape (n,), optional
        U, the clip of u [V] (none: no clip).
    """

    Kp: FloatArray
    Kd: FloatArray
    Ki: FloatArray
    q_desired: FloatArray
    robot: Robot
    motor: StaticMotorModel
    inductance: FloatArray
    bandwidth: FloatArray
    current_limit: FloatArray | None = None
    supply: FloatArray | None = None

    #: The gains ``rled compare --tune`` searches: (field, how), how one of "joint"
    #: (one per joint, log-scaled), "signed" or "shared" (:mod:`rled.analysis.law_tuning`).
    searched = (("Kp", "joint"), ("Kd", "joint"), ("Ki", "joint"), ("bandwidth", "joint"))
    #: What it measures, and the model it needs (the comparison's table).
    needs = ("q, dq, i", "g(q); L, R, K_m, K_b")

    @property
    def n_states(self) -> int:
        """The current loops' integrators, then the position loops' z."""
        return 2 * self.n

    @cached_property
    def block(self) -> FloatArray:
        """The parameter block: R̂, K̂_m, K̂_b, q_d, K_p, K_d, L̂, α, K_i, T_t, I, U (n each;
        I and U ``inf`` where not set)."""
        m = self.motor
        tracking = np.sqrt(self.Kd / self.Ki)  # (T_i T_d)^½ = (K_p/K_i · K_d/K_p)^½
        limits = [
            np.full(self.n, np.inf) if x is None else np.asarray(x, dtype=float)
            for x in (self.current_limit, self.supply)
        ]
        return np.concatenate(
            [
                m.resistance,
                m.Km,
                m.Kb,
                self.q_desired,
                self.Kp,
                self.Kd,
                self.inductance,
                self.bandwidth,
                self.Ki,
                tracking,
                *limits,
            ]
        )

    def compiled_law(self) -> CompiledLaw:
        """The law's kernel, block and gravity model."""
        return CompiledLaw(
            kernel=KERNEL,
            block=self.block,
            n_states=self.n_states,
            model=self.robot,
            uses=("gravity",),
        )

    def _inputs(
        self, q: FloatArray, dq: FloatArray, i: FloatArray | None
    ) -> tuple[FloatArray, FloatArray, FloatArray]:
        """The kernels' measured currents, model terms at (q, q̇) and scratch."""
        model = evaluate(self.robot, KERNEL.uses, q, dq)
        return measured_current(i, "the PID cascade"), model, scratch(self.n, model)

    def voltage(
        self, t: float, xc: FloatArray, q: FloatArray, dq: FloatArray, i: FloatArray | None = None
    ) -> FloatArray:
        """u [V] (module docstring).

        Parameters
        ----------
        t : float
            Time [s].
        xc : ndarray, shape (2n,)
            The integrators.
        q, dq : ndarray, shape (n,)
            Link positions [rad] and rates [rad/s].
        i : ndarray, shape (n,)
            Measured armature currents [A] (required: the law measures them).
        """
        current, model, work = self._inputs(q, dq, i)
        out = np.empty(self.n)
        KERNEL.voltage(q, dq, current, xc, self.block, model, work, out)
        return out

    def derivative(
        self, t: float, xc: FloatArray, q: FloatArray, dq: FloatArray, i: FloatArray | None = None
    ) -> FloatArray:
        """The integrators' rates (module docstring).

        Parameters
        ----------
        t : float
            Time [s].
        xc : ndarray, shape (2n,)
            The integrators.
        q, dq : ndarray, shape (n,)
            Link positions [rad] and rates [rad/s].
        i : ndarray, shape (n,)
            Measured armature currents [A] (required: the law measures them).
        """
        current, model, work = self._inputs(q, dq, i)
        out = np.empty(self.n_states)  # the rate forms u itself: its u argument is unread
        KERNEL.rate(q, dq, current, xc, out, self.block, model, work, out)
        return out

    def named_states(self, xc: FloatArray) -> Mapping[str, FloatArray]:
        """The integrators, as ``current_integral`` and ``position_integral``.

        Parameters
        ----------
        xc : ndarray, shape (..., 2n)
            The controller's state.
        """
        n = self.n
        return MappingProxyType({"current_integral": xc[..., :n], "position_integral": xc[..., n:]})

    @classmethod
    def from_proposition1(cls, plant: Plant, c: Proposition1) -> CascadePID:
        """K_p, K_d by the stated procedure, K_i = ε K_p, α = 10 R̂/L̂; the drive's own
        limits where the plant states them.

        Parameters
        ----------
        plant : Plant
            The nominal plant (what the designer knows).
        c : Proposition1
            Proposition 1's gains, from which the torque gains follow.
        """
        g = TorqueGains.of(plant, c)
        d = plant.drives
        current, voltage = (x if np.isfinite(x).any() else None for x in plant.limits)
        return cls(
            Kp=g.Kp,
            Kd=g.Kd,
            Ki=c.epsilon * g.Kp,
            q_desired=c.q_desired,
            robot=plant.robot,
            motor=g.motor,
            inductance=np.array(d.inductance),
            bandwidth=BANDWIDTH_RATIO * d.resistance / d.inductance,
            current_limit=current,
            supply=voltage,
        )
