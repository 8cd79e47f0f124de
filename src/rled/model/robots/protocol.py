"""The rigid-robot protocol: what the plant needs from a rigid-body model.

A robot supplies the link-side terms of eq. (2) *without* the motors: the link
inertia M(q) (the plant adds the reflected rotor inertia N J N to form D(q)),
the Coriolis/centrifugal matrix C(q, q̇), the gravity torque g(q) = ∂U_g/∂q, and a
linear gravity parameterisation g(q) = Y(q) π that the plant scales into the
regressor Φ(q) and parameter vector θ* of Assumption 1, eq. (7).
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any, Protocol, runtime_checkable

import numpy as np
from numpy.typing import NDArray

from rled.core.errors import ParameterError
from rled.core.interval import Interval

if TYPE_CHECKING:
    from rled.model.friction import Friction

FloatArray = NDArray[np.float64]


@runtime_checkable
class Robot(Protocol):
    """An n-joint revolute rigid robot (link side only, SI units, angles in rad)."""

    @property
    def n(self) -> int:
        """Number of joints."""
        ...

    @property
    def gravity_parameters(self) -> FloatArray:
        """π, shape (p,): the constant parameters of g(q) = Y(q) π [N m]."""
        ...

    @property
    def regressor_pattern(self) -> NDArray[np.bool_]:
        """Shape (n, p): True where Y_ij(q) is not identically zero."""
        ...

    def mass_matrix(self, q: FloatArray) -> FloatArray:
        """M(q), shape (n, n) [kg m²]: link inertia, symmetric positive definite."""
        ...

    def coriolis_matrix(self, q: FloatArray, dq: FloatArray) -> FloatArray:
        """C(q, q̇), shape (n, n) [kg m²/s], with Ḋ = C + Cᵀ, property (4)."""
        ...

    def gravity(self, q: FloatArray) -> FloatArray:
        """g(q) = ∂U_g/∂q, shape (n,) [N m]."""
        ...

    def potential_energy(self, q: FloatArray) -> float:
        """U_g(q) [J]."""
        ...

    def gravity_regressor(self, q: FloatArray) -> FloatArray:
        """Y(q), shape (n, p), with g(q) = Y(q) π."""
        ...

    @property
    def inertial_parameters(self) -> FloatArray:
        """φ_d, shape (P,): constants with M(q) q̈ + C(q, q̇) q̇ = Y_d(q, q̇, q̈) φ_d."""
        ...

    def inertial_regressor(self, q: FloatArray, dq: FloatArray, ddq: FloatArray) -> FloatArray:
        """Y_d(q, q̇, q̈), shape (n, P), for :attr:`inertial_parameters` (identification)."""
        ...

    def gravity_gradient_bound(self) -> float:
        """k_g of property (6) [N m/rad]: ‖∂g/∂q‖ ≤ k_g for all q."""
        ...

    def coriolis_bound(self) -> float:
        """k_c of property (5) [kg m²]: ‖C(q, y) s‖ ≤ k_c ‖y‖ ‖s‖ for all q, y, s."""
        ...

    def bounds(
        self,
        reflected_inertia: Any,
        box: Mapping[str, Interval] | None = None,
        norm: str = "paper",
    ) -> RobotBounds:
        """d_m, d_M of D = M + diag(reflected_inertia), k_g and k_c, each holding for every
        robot whose :meth:`box_parameters` lie in ``box`` (keys absent: nominal) and every
        reflected rotor inertia in ``reflected_inertia`` (an array or an
        :class:`~rled.core.interval.Interval`); ``norm`` picks the form of k_g, k_c
        (:data:`BOUND_NORMS`)."""
        ...

    def gravity_parameter_range(
        self, box: Mapping[str, Interval] | None = None
    ) -> tuple[FloatArray, FloatArray]:
        """Lower and upper bounds of π over the same box, each shape (p,)."""
        ...

    def friction(self) -> Friction | None:
        """The robot's own joint friction (a URDF's ``<dynamics>``), or ``None``."""
        ...

    def box_parameters(self) -> Mapping[str, FloatArray]:
        """The per-link parameters a robot uncertainty box varies, by scenario key
        (``masses``, ``com``, ``inertias``), each shape (n,)."""
        ...

    def with_parameters(self, values: Mapping[str, FloatArray]) -> Robot:
        """A copy with some :meth:`box_parameters` replaced (a Monte Carlo sample)."""
        ...

    @property
    def fourier_coefficients(self) -> tuple[Any, Any]:
        """M(q) and g(q) as exact trigonometric-polynomial coefficients, computed once
        (:func:`rled.model.rigid_body.fourier_coefficients`); the compiled path's model."""
        ...


#: How k_g and k_c are formed from bounds b_ij ≥ max_q |∂g_i/∂q_j| and
#: c_ijk ≥ max_q |c_ijk(q)| (Christoffel symbols of the first kind):
#:
#: * ``"paper"``: k_g = n max b_ij, k_c = n² max c_ijk, the forms the paper takes from its
#:   [10] (Kelly, Santibáñez & Loría 2005, Ch. 4) and evaluates in Section 4;
#: * ``"frobenius"``: k_g = (Σ b_ij²)^½ and k_c = (Σ c_ijk²)^½.  Sound because
#:   ‖∂g/∂q‖₂ ≤ ‖∂g/∂q‖_F, and (C(q, y)s)_k = yᵀ C_k s with C_k = [c_ijk]_ij gives
#:   ‖C(q, y)s‖ ≤ (Σ_k ‖C_k‖_F²)^½ ‖y‖ ‖s‖ (‖·‖₂ ≤ ‖·‖_F; Golub & Van Loan, *Matrix
#:   Computations*, 4th ed., §2.3).  Never larger than the paper's forms, and n^½ to
#:   n^{3/2} times smaller when few entries are large, as on six-joint arms.
BOUND_NORMS = ("paper", "frobenius")


def check_norm(norm: object, name: str = "norm") -> None:
    """Raise :class:`ParameterError`, naming ``name``, unless ``norm`` is in :data:`BOUND_NORMS`."""
    if norm not in BOUND_NORMS:
        raise ParameterError(
            f"{name} must be one of {', '.join(map(repr, BOUND_NORMS))}; got {norm!r}"
        )


@dataclass(frozen=True, kw_only=True)
class RobotBounds:
    """Configuration-space constants of the robot-plus-rotor inertia D(q) = M(q) + N J N.

    Attributes
    ----------
    d_m : float
        A lower bound of min_q λ_m(D(q)) [kg m²] (over the uncertainty box too).
    d_M : float
        An upper bound of max_q λ_M(D(q)) [kg m²].
    k_g : float
        Property (6) constant [N m/rad].
    k_c : float
        Property (5) constant [kg m²].
    method : str
        How the bounds were obtained, and whether they are exact.
    """

    d_m: float
    d_M: float
    k_g: float
    k_c: float
    method: str
