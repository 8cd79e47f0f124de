"""The two-link planar arm moving in a vertical plane, in closed form.

Angles are measured from the downward vertical, as in the paper's g(q) (Section 4);
q2 is relative to link 1.  The equations are the standard ones for this arm, e.g.
Kelly, Santibáñez & Loría, *Control of Robot Manipulators in Joint Space*,
Springer 2005 (the paper's [10]), Chapter 5, whose Pelican arm has this structure:

    M11 = m1 lc1² + m2 (l1² + lc2² + 2 l1 lc2 cos q2) + I1 + I2
    M12 = m2 (lc2² + l1 lc2 cos q2) + I2,        M22 = m2 lc2² + I2
    C   = h [[-q̇2, -(q̇1 + q̇2)], [q̇1, 0]],     h = m2 l1 lc2 sin q2
    g   = [a sin q1 + b sin(q1 + q2), b sin(q1 + q2)],
          a = (m1 lc1 + m2 l1) g0,  b = m2 lc2 g0
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field, replace
from functools import cached_property
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from rled.core.errors import ParameterError, ScenarioError
from rled.core.interval import Interval
from rled.core.validation import FloatArray, frozen, required, scalar, vector
from rled.model.rigid_body import fourier_coefficients
from rled.model.robots.protocol import RobotBounds, check_norm


@dataclass(frozen=True, kw_only=True)
class PlanarTwoLink:
    """Two-link arm in a vertical plane (satisfies :class:`rled.model.robots.Robot`).

    Parameters
    ----------
    masses : array_like, shape (2,)
        Link masses m1, m2 [kg].
    lengths : array_like, shape (2,)
        Link lengths l1, l2 [m]; only l1 enters the dynamics, l2 is kept for drawing.
    com : array_like, shape (2,)
        Distances lc1, lc2 from each joint to its link's centre of mass [m].
    inertias : array_like, shape (2,)
        Link inertias I1, I2 about their centres of mass [kg m²].
    gravity_acceleration : float
        Gravitational acceleration g0 [m/s²] (scenario key ``robot.gravity``).
    name : str
        Names the robot in messages.
    """

    masses: FloatArray
    lengths: FloatArray
    com: FloatArray
    inertias: FloatArray
    gravity_acceleration: float = 9.81
    name: str = "planar2"
    _a: float = field(init=False, repr=False, compare=False)
    _b: float = field(init=False, repr=False, compare=False)
    _h: float = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        prefix = "robot."
        for key in ("masses", "lengths", "com", "inertias"):
            object.__setattr__(self, key, vector(prefix + key, getattr(self, key), length=2))
        g0 = scalar(prefix + "gravity", self.gravity_acceleration)
        object.__setattr__(self, "gravity_acceleration", g0)
        m1, m2 = self.masses
        lc1, lc2 = self.com
        l1 = self.lengths[0]
        object.__setattr__(self, "_a", float((m1 * lc1 + m2 * l1) * g0))
        object.__setattr__(self, "_b", float(m2 * lc2 * g0))
        object.__setattr__(self, "_h", float(m2 * l1 * lc2))

    @classmethod
    def reyes_kelly_2001(cls) -> PlanarTwoLink:
        """The direct-drive arm used in the paper's Section 4, reference [11].

        Source: F. Reyes and R. Kelly, "Experimental evaluation of model-based
        controllers on a direct-drive robot arm", *Mechatronics* 11 (2001) 267-282,
        parameter table: m = (23.902, 3.880) kg, l1 = l2 = 0.45 m,
        lc = (0.091, 0.048) m, I = (1.266, 0.093) kg m², g = 9.81 m/s².
        """
        return cls(
            masses=np.array([23.902, 3.880]),
            lengths=np.array([0.45, 0.45]),
            com=np.array([0.091, 0.048]),
            inertias=np.array([1.266, 0.093]),
            gravity_acceleration=9.81,
        )

    @classmethod
    def pelican(cls) -> PlanarTwoLink:
        """The Pelican arm of CICESE (direct drive), the case study of the paper's [10].

        Source: R. Kelly, V. Santibáñez and A. Loría, *Control of Robot Manipulators in
        Joint Space*, Springer 2005, Table 5.1: l1 = l2 = 0.26 m, lc1 = 0.0983 m,
        lc2 = 0.0229 m, m1 = 6.5225 kg, m2 = 2.0458 kg, I1 = 0.1213 kg m²,
        I2 = 0.0116 kg m², g = 9.81 m/s².  The book was not at hand: the values are
        those that four independent public reproductions of Table 5.1 agree on (one
        further code base gives I2 = 0.01616 kg m²; the majority value is kept).  Same
        angle convention as :meth:`reyes_kelly_2001` (from the downward vertical).
        """
        return cls(
            masses=np.array([6.5225, 2.0458]),
            lengths=np.array([0.26, 0.26]),
            com=np.array([0.0983, 0.0229]),
            inertias=np.array([0.1213, 0.0116]),
            gravity_acceleration=9.81,
        )

    @classmethod
    def from_table(cls, t: Mapping[str, Any], base_dir: Path) -> PlanarTwoLink:
        """The arm of a scenario's ``[robot]`` table (``model = "planar2"``).

        Parameters
        ----------
        t : Mapping
            The table: masses, lengths, com, inertias, gravity (9.81).
        base_dir : Path
            Unused (the closed form reads no file).
        """
        for key in ("path", "joints", "locked"):
            if key in t:
                raise ScenarioError(f"robot.{key} applies to robot.model = 'urdf' only")
        v = {
            k: vector(f"robot.{k}", required(t, "robot", k), length=2)
            for k in ("masses", "lengths", "com", "inertias")
        }
        return cls(
            masses=v["masses"],
            lengths=v["lengths"],
            com=v["com"],
            inertias=v["inertias"],
            gravity_acceleration=t.get("gravity", 9.81),
        )

    # -- Robot protocol ---------------------------------------------------------------
    def friction(self) -> None:
        """No friction of its own (the scenario's ``motors.*_friction`` adds any)."""
        return None

    def box_parameters(self) -> Mapping[str, FloatArray]:
        """``masses``, ``com`` and ``inertias``, the parameters :meth:`bounds` boxes."""
        return {"masses": self.masses, "com": self.com, "inertias": self.inertias}

    def with_parameters(self, values: Mapping[str, FloatArray]) -> PlanarTwoLink:
        """A copy with ``values`` (keys of :meth:`box_parameters`) in place.

        Parameters
        ----------
        values : Mapping[str, ndarray]
            Replacement values, by key of :meth:`box_parameters`.
        """
        return replace(self, **values)  # type: ignore[arg-type]

    @cached_property
    def fourier_coefficients(self) -> tuple[Any, Any]:
        """M(q) and g(q) as trigonometric-polynomial coefficients (:mod:`rled.model.rigid_body`)."""
        return fourier_coefficients(self, self.name)

    @property
    def n(self) -> int:
        """Number of joints (2)."""
        return 2

    @property
    def gravity_parameters(self) -> FloatArray:
        """π = (a, b) [N m] with g(q) = Y(q) π (see the module docstring)."""
        return frozen(np.array([self._a, self._b]))

    @property
    def regressor_pattern(self) -> NDArray[np.bool_]:
        """Structural non-zeros of Y(q): g1 uses a and b, g2 only b."""
        return np.array([[True, True], [False, True]])

    def mass_matrix(self, q: FloatArray) -> FloatArray:
        """M(q), shape (2, 2) [kg m²], link inertia only (no rotors).

        Parameters
        ----------
        q : ndarray, shape (n,)
            Link positions [rad].
        """
        m1, m2 = self.masses
        lc1, lc2 = self.com
        l1 = self.lengths[0]
        i1, i2 = self.inertias
        c2 = math.cos(q[1])
        m11 = m1 * lc1**2 + m2 * (l1**2 + lc2**2 + 2.0 * l1 * lc2 * c2) + i1 + i2
        m12 = m2 * (lc2**2 + l1 * lc2 * c2) + i2
        m22 = m2 * lc2**2 + i2
        return np.array([[m11, m12], [m12, m22]])

    def coriolis_matrix(self, q: FloatArray, dq: FloatArray) -> FloatArray:
        """C(q, q̇), shape (2, 2) [kg m²/s], Christoffel form (so Ḋ = C + Cᵀ).

        Parameters
        ----------
        q : ndarray, shape (n,)
            Link positions [rad].
        dq : ndarray, shape (n,)
            Link rates [rad/s].
        """
        h = self._h * math.sin(q[1])
        return np.array([[-h * dq[1], -h * (dq[0] + dq[1])], [h * dq[0], 0.0]])

    def gravity(self, q: FloatArray) -> FloatArray:
        """g(q), shape (2,) [N m], as printed in Section 4.

        Parameters
        ----------
        q : ndarray, shape (n,)
            Link positions [rad].
        """
        s12 = math.sin(q[0] + q[1])
        return np.array([self._a * math.sin(q[0]) + self._b * s12, self._b * s12])

    def potential_energy(self, q: FloatArray) -> float:
        """U_g(q) = a (1 - cos q1) + b (1 - cos(q1 + q2)) [J], zero hanging down.

        Parameters
        ----------
        q : ndarray, shape (n,)
            Link positions [rad].
        """
        return self._a * (1.0 - math.cos(q[0])) + self._b * (1.0 - math.cos(q[0] + q[1]))

    def gravity_regressor(self, q: FloatArray) -> FloatArray:
        """Y(q) = [[sin q1, sin(q1+q2)], [0, sin(q1+q2)]].

        Parameters
        ----------
        q : ndarray, shape (n,)
            Link positions [rad].
        """
        s12 = math.sin(q[0] + q[1])
        return np.array([[math.sin(q[0]), s12], [0.0, s12]])

    @property
    def inertial_parameters(self) -> FloatArray:
        """φ = (θ1, θ2, θ3) [kg m²] with M11 = θ1 + 2θ2 cos q2, M12 = θ3 + θ2 cos q2,
        M22 = θ3: θ1 = m1 lc1² + m2 (l1² + lc2²) + I1 + I2, θ2 = m2 l1 lc2,
        θ3 = m2 lc2² + I2 (see :meth:`mass_matrix`)."""
        (m1, m2), (lc1, lc2), (i1, i2) = self.masses, self.com, self.inertias
        l1 = self.lengths[0]
        return np.array(
            [m1 * lc1**2 + m2 * (l1**2 + lc2**2) + i1 + i2, m2 * l1 * lc2, m2 * lc2**2 + i2]
        )

    def inertial_regressor(self, q: FloatArray, dq: FloatArray, ddq: FloatArray) -> FloatArray:
        """Y_d, shape (2, 3), with M(q) q̈ + C(q, q̇) q̇ = Y_d φ (:attr:`inertial_parameters`).

        Parameters
        ----------
        q, dq, ddq : ndarray, shape (n,)
            Link positions [rad], rates [rad/s] and accelerations [rad/s²].
        """
        c2, s2 = math.cos(q[1]), math.sin(q[1])
        return np.array(
            [
                [
                    ddq[0],
                    c2 * (2 * ddq[0] + ddq[1]) - s2 * (2 * dq[0] * dq[1] + dq[1] ** 2),
                    ddq[1],
                ],
                [0.0, c2 * ddq[0] + s2 * dq[0] ** 2, ddq[0] + ddq[1]],
            ]
        )

    def gravity_gradient_bound(self) -> float:
        """k_g = n max_ij max_q |∂g_i/∂q_j| = 2 (a + b), exact for this bound.

        ∂g1/∂q1 = a cos q1 + b cos(q1+q2) reaches a + b at q = 0 and the other
        entries are ±b cos(q1+q2); n·max|entry| bounds the spectral norm
        (the paper's [10], Ch. 4).
        """
        return 2.0 * (self._a + self._b)

    def coriolis_bound(self) -> float:
        """k_c = n² max_ijk max_q |c_ijk(q)| = 4 m2 l1 lc2 (the paper's [10], Ch. 4).

        The Christoffel symbols of this arm are ±m2 l1 lc2 sin q2 or zero.
        """
        return 4.0 * self._h

    def bounds(
        self,
        reflected_inertia: Any,
        box: Mapping[str, Interval] | None = None,
        norm: str = "paper",
    ) -> RobotBounds:
        """d_m, d_M of D(q) = M(q) + diag(reflected_inertia), k_g and k_c over a box.

        D is affine in c = cos q2 for fixed parameters, λ_m is concave and λ_M convex
        in a symmetric matrix, so over all q their extremes sit at c = ±1 (exact).  For
        a 2×2 [[a, b], [b, d]], λ_m is non-decreasing in a and d and non-increasing in
        |b| (λ_M non-decreasing in all three), so interval ranges of the entries over
        the parameter box give sound bounds (exact with zero uncertainty).  k_g and k_c
        grow with every mass and centre-of-mass distance: their box maxima sit at the
        upper corner.  With ``norm = "paper"`` k_g = 2 (a + b) and k_c = 4 m2 l1 lc2 (the
        paper's values); with ``"frobenius"`` (:data:`~rled.model.robots.protocol.BOUND_NORMS`)
        k_g = ((a + b)² + 3 b²)^½, the Frobenius norm of ∂g/∂q at q = 0 (where every entry
        is largest), and k_c = 2 m2 l1 lc2, that of the four Christoffel symbols
        ±m2 l1 lc2 sin q2 at q2 = ±π/2; a = g0 (m1 lc1 + m2 l1), b = g0 m2 lc2.

        Parameters
        ----------
        reflected_inertia : ndarray or Interval, shape (2,)
            Diagonal of N J N [kg m²], or its range.
        box : Mapping[str, Interval], optional
            Ranges of ``masses``, ``com``, ``inertias`` (absent keys: nominal).
        norm : {"paper", "frobenius"}
            Form of k_g and k_c.
        """
        check_norm(norm)
        m, lc, inertia = self._box(box)
        rotors = Interval.of(reflected_inertia)
        l1 = float(self.lengths[0])
        d_m, d_M = math.inf, -math.inf
        for c in (-1.0, 1.0):
            a = (
                m[0] * lc[0].square()
                + m[1] * (lc[1] * c + l1).square()
                + inertia[0]
                + inertia[1]
                + rotors[0]
            )
            b = m[1] * lc[1] * (lc[1] + c * l1) + inertia[1]
            d = m[1] * lc[1].square() + inertia[1] + rotors[1]
            b_abs = float(b.magnitude())
            d_m = min(d_m, _eig2(float(a.lo), float(d.lo), b_abs, -1))
            d_M = max(d_M, _eig2(float(a.hi), float(d.hi), b_abs, +1))
        m1, m2 = m.hi
        lc1, lc2 = lc.hi
        g0 = self.gravity_acceleration
        if norm == "paper":
            k_g, k_c = 2.0 * g0 * (m1 * lc1 + m2 * l1 + m2 * lc2), 4.0 * m2 * l1 * lc2
            forms = "k_g = 2 g0 (m1 lc1 + m2 l1 + m2 lc2), k_c = 4 m2 l1 lc2"
        else:
            a, b = g0 * (m1 * lc1 + m2 * l1), g0 * m2 * lc2
            k_g, k_c = math.sqrt((a + b) ** 2 + 3.0 * b**2), 2.0 * m2 * l1 * lc2
            forms = "Frobenius forms k_g = ((a + b)² + 3 b²)^½, k_c = 2 m2 l1 lc2"
        exact = "sound over the robot box" if box else "exact"
        return RobotBounds(
            d_m=d_m,
            d_M=d_M,
            k_g=float(k_g),
            k_c=float(k_c),
            method=f"closed form ({exact}): λ(D) extremes at cos q2 = ±1, 2x2 eigenvalue "
            f"monotonicity in interval entries; {forms} at the box's upper corner",
        )

    def gravity_parameter_range(
        self, box: Mapping[str, Interval] | None = None
    ) -> tuple[FloatArray, FloatArray]:
        """(a, b) are increasing in every mass and distance: the box corners bound them.

        Parameters
        ----------
        box : Mapping[str, Interval], optional
            Ranges of ``masses``, ``com`` (absent keys: nominal).
        """
        m, lc, _ = self._box(box)
        return tuple(  # type: ignore[return-value]
            replace(self, masses=getattr(m, end), com=getattr(lc, end)).gravity_parameters
            for end in ("lo", "hi")
        )

    def _box(self, box: Mapping[str, Interval] | None) -> tuple[Interval, Interval, Interval]:
        """Masses, centre-of-mass distances and inertias as intervals (nominal if absent)."""
        box = box or {}
        for key in box:
            if key not in ("masses", "com", "inertias"):
                raise ParameterError(f"uncertainty.{key} is not a parameter of the two-link arm")
        return (
            box.get("masses", Interval(self.masses)),
            box.get("com", Interval(self.com)),
            box.get("inertias", Interval(self.inertias)),
        )


def _eig2(a: float, d: float, b_abs: float, sign: int) -> float:
    """Smallest (sign −1) or largest (+1) eigenvalue of [[a, b], [b, d]], rounded outwards."""
    mean, half = 0.5 * (a + d), math.hypot(0.5 * (a - d), b_abs)
    value = mean + sign * half
    return value + sign * 1e-12 * (abs(mean) + half)
