"""The rigid-link electrically-driven plant, eq. (1)-(2).

State x = (i, q, q̇) ∈ R^{3n} (armature currents [A], link angles [rad], link rates
[rad/s]) and input u ∈ R^n (armature voltages [V]):

    L di/dt = u − R i − K_b q̇                       (1)
    D(q) q̈ = K_m i − C(q, q̇) q̇ − g(q),  D = M + N J N   (2)

The plant also builds the regressor of Assumption 1, eq. (7): R K_m⁻¹ g(q) = Φ(q) θ*,
with one block of columns per joint (Assumption 3's structure), from the robot's
gravity parameterisation g(q) = Y(q) π: every structurally non-zero Y_ij gives one
column of Φ whose only non-zero entry is Φ[i, col] = Y_ij(q), and θ*_col = R_i π_j / K_mi.
For the two-link arm this is exactly the paper's (33).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from rled.core.errors import ParameterError
from rled.core.linalg import cholesky_solve
from rled.core.validation import FloatArray, frozen, vector
from rled.model.drives import Drives
from rled.model.friction import Friction
from rled.model.robots.protocol import Robot


def link_inertia(robot: Robot, drives: Drives, q: FloatArray) -> FloatArray:
    """D(q) = M(q) + N J N, shape (n, n) [kg m²], eq. (2): the robot's inertia with the
    rotors reflected through the gears (the one definition the plant and the controllers
    that model it call).

    Parameters
    ----------
    robot : Robot
        The rigid-body model (M(q), without rotors).
    drives : Drives
        The motors and gears (N J N).
    q : ndarray, shape (n,)
        Link positions [rad].
    """
    d = robot.mass_matrix(q)
    add_reflected_inertia(d, drives.reflected_inertia)
    return d


def armature_voltage(
    *, resistance: Any, Kb: Any, i: Any, dq: Any, inductance: Any = 0.0, di: Any = 0.0
) -> FloatArray:
    """u = L di/dt + R i + K_b q̇, eq. (1) solved for the voltage [V], shape (n,): what a
    law that models the motor commands for the current i and its rate (the one
    definition the controllers that invert eq. (1) call).

    Parameters
    ----------
    resistance, Kb : array_like, shape (n,)
        R [Ω] and K_b [V s/rad] (a law's estimates or the plant's values).
    i : array_like, shape (n,)
        Armature current [A].
    dq : array_like, shape (n,)
        Link rates [rad/s].
    inductance : array_like, shape (n,)
        L [H]; 0 (the default) for the static motor model.
    di : array_like, shape (n,)
        di/dt [A/s].
    """
    return np.asarray(
        np.asarray(inductance) * di + np.asarray(resistance) * i + np.asarray(Kb) * dq,
        dtype=float,
    )


@dataclass(frozen=True, kw_only=True)
class Plant:
    """A rigid robot with one brushed DC drive per joint: the plant of equations (1)-(2).

    Parameters
    ----------
    robot : Robot
        Link-side rigid-body model.
    drives : Drives
        Motors and gears, one per joint.
    friction : Friction, optional
        Joint friction (none by default: the paper's model).
    voltage_limit : array_like, shape (n,), optional
        The drivers' supply: the applied voltage is clipped to ±voltage_limit [V].
    current_limit : array_like, shape (n,), optional
        A driver current limit [A]: at |i_j| ≥ limit the driver lowers the voltage to
        R i_j + K_b q̇_j whenever it would push the current further (di_j/dt = 0).

    The paper's model and proof have none of these; with them, Proposition 1's
    certificate no longer applies.
    """

    robot: Robot
    drives: Drives
    friction: Friction | None = None
    voltage_limit: FloatArray | None = None
    current_limit: FloatArray | None = None
    _columns: tuple[tuple[int, int], ...] = field(init=False, repr=False, compare=False)
    _limits: tuple[FloatArray, FloatArray] = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        self.drives.check_joints(self.robot.n)
        n = self.robot.n
        if self.friction is not None and self.friction.viscous.size != n:
            raise ParameterError(
                f"motors.viscous_friction must have {n} non-negative entries, one per joint; "
                f"got {self.friction.viscous.tolist()}"
            )
        for key in ("voltage_limit", "current_limit"):
            if getattr(self, key) is not None:
                object.__setattr__(self, key, vector(f"motors.{key}", getattr(self, key), length=n))
        limits = tuple(
            np.full(n, math.inf) if getattr(self, k) is None else getattr(self, k)
            for k in ("current_limit", "voltage_limit")
        )
        object.__setattr__(self, "_limits", limits)
        pattern = np.asarray(self.robot.regressor_pattern, dtype=bool)
        cols = tuple((int(i), int(j)) for i, j in np.argwhere(pattern))
        object.__setattr__(self, "_columns", cols)

    @property
    def n(self) -> int:
        """Number of joints."""
        return self.robot.n

    @property
    def m(self) -> int:
        """Number of columns of Φ (entries of θ*), m ≥ n."""
        return len(self._columns)

    def inertia(self, q: FloatArray) -> FloatArray:
        """D(q) = M(q) + N J N, shape (n, n) [kg m²], eq. (2).

        Parameters
        ----------
        q : ndarray, shape (n,)
            Link positions [rad].
        """
        return link_inertia(self.robot, self.drives, q)

    def dynamics(self, x: FloatArray, u: FloatArray) -> FloatArray:
        """ẋ = f(x, u) of eq. (1)-(2).

        Parameters
        ----------
        x : ndarray, shape (3n,)
            State (i [A], q [rad], q̇ [rad/s]).
        u : ndarray, shape (n,)
            Armature voltages [V].

        Returns
        -------
        ndarray, shape (3n,)
            (di/dt [A/s], q̇ [rad/s], q̈ [rad/s²]).
        """
        x = np.asarray(x, dtype=float)
        u = np.asarray(u, dtype=float)
        if x.shape != (3 * self.n,) or u.shape != (self.n,):
            raise ValueError(
                f"x must have shape ({3 * self.n},) and u shape ({self.n},); "
                f"got {x.shape} and {u.shape}"
            )
        return self._dynamics(x, u)

    def _dynamics(self, x: FloatArray, u: FloatArray) -> FloatArray:
        """Unchecked kernel of :meth:`dynamics` (the reference path's hot path): the very
        kernels of eq. (1) and (2) the compiled path compiles."""
        n = self.n
        i, q, dq = x[:n], x[n : 2 * n], x[2 * n :]
        dr = self.drives
        if self.voltage_limit is not None or self.current_limit is not None:
            u = self.applied_voltage(x, u)
        out = np.empty(3 * n)
        armature_rate(u, i, dq, dr.resistance, dr.Kb, dr.inductance, out[:n])
        out[n : 2 * n] = dq
        link_acceleration(
            dr.Km, i, self.robot.coriolis_matrix(q, dq) @ dq, self.robot.gravity(q),
            self.friction_torque(dq), dr.reflected_inertia, self.robot.mass_matrix(q),
            np.empty(n), out[2 * n :],
        )  # fmt: skip
        return out

    def applied_voltage(self, x: FloatArray, u: FloatArray) -> FloatArray:
        """The voltage the drivers actually apply for the command u, shape (n,) [V].

        First the current limit (hold the current where it would grow past the limit),
        then the supply limit (clip to ±voltage_limit).

        Parameters
        ----------
        x : ndarray, shape (3n,)
            Plant state (i [A], q [rad], q̇ [rad/s]).
        u : ndarray, shape (n,)
            Commanded voltage [V].
        """
        n = self.n
        out = np.empty(n)
        dr = self.drives
        drive_voltage(u, x[:n], x[2 * n :], dr.resistance, dr.Kb, *self._limits, out)
        return out

    @property
    def limits(self) -> tuple[FloatArray, FloatArray]:
        """(current limit [A], voltage limit [V]), each shape (n,), ``inf`` where none."""
        return self._limits

    def friction_torque(self, dq: FloatArray) -> FloatArray:
        """Friction torque at the links, shape (n,) [N m] (zeros without friction).

        Parameters
        ----------
        dq : ndarray, shape (n,)
            Link rates [rad/s].
        """
        if self.friction is None:
            return np.zeros(self.n)
        return self.friction.link_torque(dq, self.drives.gear_ratio)

    # -- Assumption 1 (7) ------------------------------------------------------------
    def regressor(self, q: FloatArray) -> FloatArray:
        """Φ(q), shape (n, m), with R K_m⁻¹ g(q) = Φ(q) θ*, eq. (7) and (33).

        Φ depends only on the robot's structure (which terms appear in g), not on
        any parameter value, so the controller may use it.

        Parameters
        ----------
        q : ndarray, shape (n,)
            Link positions [rad].
        """
        y = self.robot.gravity_regressor(np.asarray(q, dtype=float))
        phi = np.zeros((self.n, self.m))
        for col, (i, j) in enumerate(self._columns):
            phi[i, col] = y[i, j]
        return phi

    @property
    def theta_star(self) -> FloatArray:
        """θ*, shape (m,) [V]: the unknown parameters of eq. (7), (33)."""
        scale = self.drives.resistance / self.drives.Km
        return frozen(
            np.asarray(adapted_parameters(scale, self.robot.gravity_parameters, self._columns))
        )

    @property
    def columns(self) -> tuple[tuple[int, int], ...]:
        """For each column of Φ: (joint i, gravity parameter j), Assumption 3's blocks."""
        return self._columns

    # -- energy (for the power balance of the motor-robot system) ---------------------
    def stored_energy(self, x: FloatArray) -> float:
        """½ q̇ᵀ D(q) q̇ + U_g(q) + ½ iᵀ L i [J].

        Parameters
        ----------
        x : ndarray, shape (3n,)
            Plant state (i [A], q [rad], q̇ [rad/s]).
        """
        n = self.n
        i, q, dq = x[:n], x[n : 2 * n], x[2 * n :]
        kinetic = 0.5 * dq @ self.inertia(q) @ dq
        magnetic = 0.5 * np.sum(self.drives.inductance * i**2)
        return float(kinetic + self.robot.potential_energy(q) + magnetic)


def adapted_parameters(r_over_km: Any, pi: Any, columns: tuple[tuple[int, int], ...]) -> Any:
    """θ*_col = (R_i / K_mi) π_j for each column (joint i, parameter j) of Φ, eq. (7), (33).

    Parameters
    ----------
    r_over_km : ndarray or Interval, shape (n,)
        R K_m⁻¹ per joint [Ω A/(N m)] (an :class:`~rled.core.interval.Interval` for a box).
    pi : ndarray or Interval, shape (p,)
        The robot's gravity parameters π [N m].
    columns : tuple of (int, int)
        :attr:`Plant.columns`.

    Returns
    -------
    ndarray or Interval, shape (m,)
        θ* [V] (an enclosure when the inputs are intervals).
    """
    joints = [i for i, _ in columns]
    params = [j for _, j in columns]
    return r_over_km[joints] * pi[params]


# -- kernels: loop form, shared with the compiled path (rled.sim.kernels) -----------------
def add_reflected_inertia(mass: FloatArray, reflected: FloatArray) -> None:
    """Kernel: D = M + N J N in place of ``mass`` (n, n), ``reflected`` = diag N J N (n,),
    eq. (2)."""
    for j in range(reflected.shape[0]):
        mass[j, j] += reflected[j]


def link_acceleration(
    Km: FloatArray,
    i: FloatArray,
    coriolis: FloatArray,
    gravity: FloatArray,
    friction: FloatArray,
    reflected: FloatArray,
    mass: FloatArray,
    work: FloatArray,
    out: FloatArray,
) -> None:
    """Kernel of eq. (2): q̈ = D(q)⁻¹ (K_m i − C(q, q̇)q̇ − g(q) − τ_f) into ``out`` [rad/s²].

    D = M + N J N is formed in ``mass`` (overwritten by its Cholesky factor: D is
    symmetric positive definite, property (3)).

    Parameters
    ----------
    Km, i : ndarray, shape (n,)
        K_m = N K_a [N m/A] and the armature currents [A].
    coriolis, gravity, friction : ndarray, shape (n,)
        C(q, q̇)q̇, g(q) and the friction torque at the links [N m].
    reflected : ndarray, shape (n,)
        diag N J N [kg m²].
    mass : ndarray, shape (n, n)
        M(q) [kg m²] (overwritten).
    work : ndarray, shape (n,)
        Scratch.
    out : ndarray, shape (n,)
        Receives q̈.
    """
    add_reflected_inertia(mass, reflected)
    for j in range(i.shape[0]):
        work[j] = Km[j] * i[j] - coriolis[j] - gravity[j] - friction[j]
    cholesky_solve(mass, work, out)


def armature_rate(
    u: FloatArray,
    i: FloatArray,
    dq: FloatArray,
    resistance: FloatArray,
    Kb: FloatArray,
    inductance: FloatArray,
    out: FloatArray,
) -> None:
    """Kernel of eq. (1): di/dt = L⁻¹(u − R i − K_b q̇) into ``out``, all shape (n,) [A/s]."""
    for j in range(u.shape[0]):
        out[j] = (u[j] - resistance[j] * i[j] - Kb[j] * dq[j]) / inductance[j]


def drive_voltage(
    u: FloatArray,
    i: FloatArray,
    dq: FloatArray,
    resistance: FloatArray,
    Kb: FloatArray,
    current_limit: FloatArray,
    voltage_limit: FloatArray,
    out: FloatArray,
) -> None:
    """Kernel: the voltage the drivers apply for the command ``u`` into ``out`` [V].

    First the current limit: at |i_j| ≥ limit the driver applies R_j i_j + K_bj q̇_j
    whenever u_j would push the current further (di_j/dt = 0 by eq. (1)); then the
    supply clips to ±voltage_limit.  ``inf`` entries mean no limit.  All shape (n,).
    """
    for j in range(u.shape[0]):
        v = u[j]
        hold = resistance[j] * i[j] + Kb[j] * dq[j]
        push = v - hold
        if (i[j] >= current_limit[j] and push > 0.0) or (i[j] <= -current_limit[j] and push < 0.0):
            v = hold
        out[j] = min(max(v, -voltage_limit[j]), voltage_limit[j])
