"""The industrial cascade: PD plus gravity compensation over a PI current loop per joint.

What most servo drives ship, and what a practitioner would use instead of Proposition 1
when the drive measures current.  The outer loop is the torque-level PD + ĝ of
:mod:`rled.control.baselines.pd_gravity` (Takegaki & Arimoto 1981), its gains by the
stated procedure of :mod:`rled.control.baselines.torque`; its torque becomes a current
reference through the nominal motor constant, i* = K̂_m⁻¹ τ*.  The inner loop is a PI
current controller with back-EMF feed-forward, tuned by the internal-model rule
(Harnefors & Nee, "Model-based current control of AC machines using the internal model
control method", IEEE Trans. Ind. Appl. 34(1), 1998, Sec. III, for one winding):

    u = α L̂ (i* − i) + α R̂ ∫(i* − i) dt + K̂_b q̇,

which cancels the winding's pole R/L, so that with the nominal motor the closed current
loop is i/i* = α/(s + α) for any motion: bandwidth α [rad/s].  The default,
α = 10 R̂/L̂ per joint (about 380 Hz on the paper's motors), is ten times the winding's
own corner, as drives are commonly set; it is an option, not tuned to win or lose.

An industrial drive also limits both loops: it clamps the current reference to the
drive's rating, |i*_j| ≤ I_j, and clips its output to the supply, |u_j| ≤ U_j, with
back-calculation anti-windup (Åström & Hägglund, *Advanced PID Control*, ISA 2006,
Ch. 3): the integrator is driven back by the clipped excess,

    d/dt ∫ = (i* − i) + (u − v)/(α L̂),   v the unclipped output, u = clip(v, ±U),

a tracking time constant equal to the PI's integral time L̂/R̂.  (Conditional
integration, the other common scheme, switches the integrator on and off at the
limit, which a variable-step integrator then chatters on.)  ``current_limit`` and
``supply`` turn these on (none by default, as the stated procedure designs it).

Needs: position, velocity and current measurement; the gravity model and the motor's
L, R, K_m, K_b (nominal values).
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from functools import cached_property
from types import MappingProxyType

import numpy as np

from rled.control.baselines.current import CurrentLaw
from rled.control.baselines.torque import StaticMotorModel, TorqueGains
from rled.control.model_terms import evaluate, scratch
from rled.control.proposition1 import Proposition1
from rled.control.protocol import CompiledLaw, LawKernel, measured_current
from rled.core.validation import FloatArray
from rled.model.plant import Plant
from rled.model.robots.protocol import Robot

#: Default current-loop bandwidth, in units of each winding's R̂/L̂.
BANDWIDTH_RATIO = 10.0


def current_reference(
    q: FloatArray, dq: FloatArray, lp: FloatArray, model: FloatArray, out: FloatArray
) -> None:
    """Kernel of i* = K̂_m⁻¹ (−K_p q̃ − K_d q̇ + ĝ(q)) [A] (block: R̂, K̂_m, K̂_b, q_d,
    K_p, K_d, L̂, α)."""
    n = q.shape[0]
    for j in range(n):
        tau = -lp[4 * n + j] * (q[j] - lp[3 * n + j]) - lp[5 * n + j] * dq[j] + model[j]
        out[j] = tau / lp[n + j]


def cascade_voltage(
    q: FloatArray, dq: FloatArray, i: FloatArray, xc: FloatArray, lp: FloatArray,
    model: FloatArray, work: FloatArray, out: FloatArray,
) -> None:  # fmt: skip
    """Kernel of u = α L̂ (i* − i) + α R̂ ∫(i* − i) dt + K̂_b q̇ [V]: eq. (1) inverted with
    the PI loop's current α ∫e and rate α e (:func:`rled.model.plant.armature_voltage`)."""
    n = q.shape[0]
    current_reference(q, dq, lp, model, out)
    for j in range(n):
        a = lp[7 * n + j]
        out[j] = lp[6 * n + j] * (a * (out[j] - i[j])) + lp[j] * (a * xc[j]) + lp[2 * n + j] * dq[j]


def cascade_rate(
    q: FloatArray, dq: FloatArray, i: FloatArray, xc: FloatArray, u: FloatArray,
    lp: FloatArray, model: FloatArray, work: FloatArray, out: FloatArray,
) -> None:  # fmt: skip
    """Kernel of d/dt ∫(i* − i) dt = i* − i."""
    current_reference(q, dq, lp, model, out)
    for j in range(q.shape[0]):
        out[j] -= i[j]


#: The cascade's compiled kernels (they read i from the loop state).
KERNEL = LawKernel(
    voltage=cascade_voltage,
    rate=cascade_rate,
    name="rled.control.baselines.cascade:KERNEL",
    helpers=(current_reference,),
    uses=("gravity",),
)


def limited_reference(
    q: FloatArray, dq: FloatArray, lp: FloatArray, model: FloatArray, out: FloatArray
) -> None:
    """Kernel of i* clamped to ±I (block as :func:`current_reference`'s, then I, U)."""
    n = q.shape[0]
    current_reference(q, dq, lp, model, out)
    for j in range(n):
        out[j] = min(max(out[j], -lp[8 * n + j]), lp[8 * n + j])


def limited_voltage(
    q: FloatArray, dq: FloatArray, i: FloatArray, xc: FloatArray, lp: FloatArray,
    model: FloatArray, work: FloatArray, out: FloatArray,
) -> None:  # fmt: skip
    """Kernel of the limited cascade's u: :func:`cascade_voltage`'s with the clamped i*,
    clipped to ±U [V]."""
    n = q.shape[0]
    limited_reference(q, dq, lp, model, out)
    for j in range(n):
        a = lp[7 * n + j]
        v = lp[6 * n + j] * (a * (out[j] - i[j])) + lp[j] * (a * xc[j]) + lp[2 * n + j] * dq[j]
        out[j] = min(max(v, -lp[9 * n + j]), lp[9 * n + j])


def limited_rate(
    q: FloatArray, dq: FloatArray, i: FloatArray, xc: FloatArray, u: FloatArray,
    lp: FloatArray, model: FloatArray, work: FloatArray, out: FloatArray,
) -> None:  # fmt: skip
    """Kernel of the limited cascade's d/dt ∫ = (i* − i) + (u − v)/(α L̂), with the
    clamped i* (back-calculation, module docstring)."""
    n = q.shape[0]
    limited_reference(q, dq, lp, model, out)
    for j in range(n):
        e = out[j] - i[j]
        a, inductance = lp[7 * n + j], lp[6 * n + j]
        v = inductance * (a * e) + lp[j] * (a * xc[j]) + lp[2 * n + j] * dq[j]
        clipped = min(max(v, -lp[9 * n + j]), lp[9 * n + j])
        out[j] = e + (clipped - v) / (a * inductance)


#: The limited cascade's compiled kernels (i* clamp, output clip, back-calculation).
LIMITED_KERNEL = LawKernel(
    voltage=limited_voltage,
    rate=limited_rate,
    name="rled.control.baselines.cascade:LIMITED_KERNEL",
    helpers=(current_reference, limited_reference),
    uses=("gravity",),
)


@dataclass(frozen=True, kw_only=True)
class Cascade(CurrentLaw):
    """PD + ĝ torque loop over a PI current loop (module docstring).

    Parameters
    ----------
    Kp, Kd : ndarray, shape (n,)
        Outer-loop gains [N m/rad], [N m s/rad].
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
        I, the clamp of i* [A] (the drive's rating).
    supply : ndarray, shape (n,), optional
        U, the clip of u [V], with anti-windup (module docstring).
    """

    Kp: FloatArray
    Kd: FloatArray
    q_desired: FloatArray
    robot: Robot
    motor: StaticMotorModel
    inductance: FloatArray
    bandwidth: FloatArray
    current_limit: FloatArray | None = None
    supply: FloatArray | None = None

    #: The gains ``rled compare --tune`` searches: (field, how), how one of "joint"
    #: (one per joint, log-scaled), "signed" or "shared" (:mod:`rled.analysis.law_tuning`).
    searched = (("Kp", "joint"), ("Kd", "joint"), ("bandwidth", "joint"))
    #: What it measures, and the model it needs (the comparison's table).
    needs = ("q, dq, i", "g(q); L, R, K_m, K_b")

    @property
    def limited(self) -> bool:
        """Whether the i* clamp or the output clip is on."""
        return self.current_limit is not None or self.supply is not None

    @property
    def kernel(self) -> LawKernel:
        """:data:`LIMITED_KERNEL` when :attr:`limited`, else :data:`KERNEL`."""
        return LIMITED_KERNEL if self.limited else KERNEL

    @property
    def n_states(self) -> int:
        """The current loops' integrators ∫(i* − i) dt, one per joint."""
        return self.n

    @cached_property
    def block(self) -> FloatArray:
        """The law's parameter block: R̂, K̂_m, K̂_b, q_d, K_p, K_d, L̂, α (n each), then
        I and U (``inf`` where not set) when :attr:`limited`."""
        m = self.motor
        rows = [m.resistance, m.Km, m.Kb, self.q_desired, self.Kp, self.Kd, self.inductance,
                self.bandwidth]  # fmt: skip
        if self.limited:
            rows += [np.full(self.n, np.inf) if x is None else np.asarray(x, dtype=float)
                     for x in (self.current_limit, self.supply)]  # fmt: skip
        return np.concatenate(rows)

    def compiled_law(self) -> CompiledLaw:
        """The law's kernel (:attr:`kernel`), block and gravity model."""
        return CompiledLaw(kernel=self.kernel, block=self.block, n_states=self.n,
                           model=self.robot, uses=("gravity",))  # fmt: skip

    def current_reference(self, q: FloatArray, dq: FloatArray) -> FloatArray:
        """i* = K̂_m⁻¹ (−K_p q̃ − K_d q̇ + ĝ(q)) [A], clamped to ±I where set.

        Parameters
        ----------
        q, dq : ndarray, shape (n,)
            Link positions [rad] and rates [rad/s].
        """
        out = np.empty(self.n)
        reference = limited_reference if self.limited else current_reference
        reference(q, dq, self.block, evaluate(self.robot, KERNEL.uses, q, dq), out)
        return out

    def current_loop(
        self, i_ref: FloatArray, xc: FloatArray, dq: FloatArray, i: FloatArray
    ) -> tuple[FloatArray, FloatArray]:
        """The current loop alone, driven by an i* given from outside (the multirate
        loop's, held between position samples): u and d/dt ∫, by the law's own kernels.

        The kernels form i* from (q, q̇) themselves; at q = q_d with the model's ĝ
        replaced by K̂_m i* + K_d q̇ they form exactly the given i* (re-clamping a
        clamped i* changes nothing), so the PI loop, its clip and its anti-windup have
        one definition.

        Parameters
        ----------
        i_ref : ndarray, shape (n,)
            i* [A].
        xc : ndarray, shape (n,)
            The integrators.
        dq : ndarray, shape (n,)
            Link rates [rad/s] (the back-EMF feed-forward).
        i : ndarray, shape (n,)
            Measured armature currents [A].
        """
        model = self._held_model.copy()
        model[: self.n] = self.motor.Km * i_ref + self.Kd * dq
        u, rate, work = np.empty(self.n), np.empty(self.n), scratch(self.n, model)
        self.kernel.voltage(self.q_desired, dq, i, xc, self.block, model, work, u)
        self.kernel.rate(self.q_desired, dq, i, xc, u, self.block, model, work, rate)
        return u, rate

    @cached_property
    def _held_model(self) -> FloatArray:
        """A model buffer of the law's layout (its gravity entries overwritten by
        :meth:`current_loop`)."""
        return evaluate(self.robot, KERNEL.uses, self.q_desired, np.zeros(self.n))

    def derivative(
        self, t: float, xc: FloatArray, q: FloatArray, dq: FloatArray, i: FloatArray | None = None
    ) -> FloatArray:
        """d/dt ∫(i* − i) dt = i* − i.

        Parameters
        ----------
        t : float
            Time [s].
        xc : ndarray, shape (n,)
            The integrators.
        q, dq : ndarray, shape (n,)
            Link positions [rad] and rates [rad/s].
        i : ndarray, shape (n,)
            Measured armature currents [A] (required: the law measures them).
        """
        out, model = np.empty(self.n), evaluate(self.robot, KERNEL.uses, q, dq)
        self.kernel.rate(q, dq, measured_current(i, "the cascade law"), xc, out, self.block,
                         model, scratch(self.n, model), out)  # fmt: skip
        return out

    def voltage(
        self, t: float, xc: FloatArray, q: FloatArray, dq: FloatArray, i: FloatArray | None = None
    ) -> FloatArray:
        """u = α L̂ (i* − i) + α R̂ ∫(i* − i) dt + K̂_b q̇ [V].

        Parameters
        ----------
        t : float
            Time [s].
        xc : ndarray, shape (n,)
            The integrators.
        q, dq : ndarray, shape (n,)
            Link positions [rad] and rates [rad/s].
        i : ndarray, shape (n,)
            Measured armature currents [A] (required: the law measures them).
        """
        out, model = np.empty(self.n), evaluate(self.robot, KERNEL.uses, q, dq)
        self.kernel.voltage(q, dq, measured_current(i, "the cascade law"), xc, self.block,
                            model, scratch(self.n, model), out)  # fmt: skip
        return out

    def named_states(self, xc: FloatArray) -> Mapping[str, FloatArray]:
        """The integrators, as ``current_integral``.

        Parameters
        ----------
        xc : ndarray, shape (..., n)
            The controller's state.
        """
        return MappingProxyType({"current_integral": xc})

    @classmethod
    def from_proposition1(cls, plant: Plant, c: Proposition1) -> Cascade:
        """Outer gains by the stated procedure, α = :data:`BANDWIDTH_RATIO` R̂/L̂; the
        drive's own limits where the plant states them (``motors.current_limit`` clamps
        i*, ``motors.voltage_limit`` clips u with anti-windup), none otherwise.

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
            Kp=g.Kp, Kd=g.Kd, q_desired=c.q_desired, robot=plant.robot, motor=g.motor,
            inductance=np.array(d.inductance),
            bandwidth=BANDWIDTH_RATIO * d.resistance / d.inductance,
            current_limit=current, supply=voltage,
        )  # fmt: skip
