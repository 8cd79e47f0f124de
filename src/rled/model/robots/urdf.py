"""Robots from URDF files; Pinocchio (``pin``) does the rigid-body algorithms.

Why Pinocchio: it is the well-kept reference implementation of CRBA, RNEA, the
Coriolis matrix and the joint-torque regressor, from wheels; nothing here re-derives
rigid-body dynamics.

* D without rotors, C(q, q̇), g(q), U_g(q): ``crba``, ``computeCoriolisMatrix``,
  ``computeGeneralizedGravity``, ``computePotentialEnergy``, for the URDF's gravity
  (−z by default).  Joint angles are the API's coordinates; a ``continuous`` joint
  (Pinocchio stores cos, sin) is converted.
* The gravity parameterisation g = Y(q)π (Assumption 1): the joint-torque regressor
  at q̇ = q̈ = 0 is linear in every body's dynamic parameters; its independent columns
  (pivoted QR over random configurations) are Y(q), and π is the matching base
  combination of the URDF's parameters (least squares, exact to rounding; checked).
  Base parameters that are zero in the file are left out, and each column is scaled to
  a unit sum of Fourier coefficient magnitudes (sign: π > 0), so that Γ means the same
  as for the closed form: the two-link arm gives exactly (33).
* Joint ``<dynamics damping friction>`` of the file: link-side viscous and Coulomb
  friction (:meth:`URDFRobot.friction`), used when the scenario sets none.
* Bounds, sound: for revolute chains every entry of D(q) is a trigonometric
  polynomial of degree ≤ 2 in each joint angle, and U_g of degree ≤ 1.  Their
  coefficients come from an FFT on a 5ⁿ (3ⁿ) grid, and the degree claim is verified
  at random configurations before any bound is used.  Then max_q |c_ijk| of the
  Christoffel symbols and max_q |∂g_i/∂q_j| are at most the sums of their coefficients'
  magnitudes (triangle inequality), and k_c, k_g are formed from these in the paper's
  form (n² max, n max) or the Frobenius one (:data:`~rled.model.robots.protocol.BOUND_NORMS`).
  d_m, d_M are the extreme eigenvalues on a uniform grid widened by a Lipschitz
  margin, Σ_k (h/2) max‖∂D/∂q_k‖_F, the latter again bounded by coefficients, then
  tightened by branch and bound on the cells whose margin reaches past the best value
  (:func:`rled.model.robots.trig_bounds.refined_minimum`, within a budget of evaluations);
  d_m is at least min N J N (Weyl, M(q) ⪰ 0).  Over a box of link masses,
  centre-of-mass distances and inertias, :mod:`rled.model.robots.urdf_box` widens them.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field, replace
from functools import cached_property
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from rled.core.dependence import dependence
from rled.core.errors import ParameterError, RLEDError
from rled.core.interval import Interval
from rled.core.validation import FloatArray, frozen
from rled.model.friction import Friction
from rled.model.rigid_body import fourier_coefficients, trig_coefficients
from rled.model.robots import urdf_box
from rled.model.robots.pinocchio_model import configuration, revolute_model, urdf_table
from rled.model.robots.protocol import RobotBounds, check_norm
from rled.model.robots.trig_bounds import derivative_bounds, eigenvalue_bounds


@dataclass(frozen=True, kw_only=True)
class URDFRobot:
    """A revolute-joint robot read from a URDF file (satisfies :class:`rled.model.robots.Robot`).

    Parameters
    ----------
    path : str or Path
        The URDF file.
    joints : sequence of str, optional
        The actuated chain, by URDF joint name; every other joint is locked at its
        angle in ``locked`` (0 rad when not given).  All joints when omitted.
    locked : mapping of str to float, optional
        Angles [rad] of the locked joints.
    name : str
        For messages ("robot.path").
    overrides : tuple of (str, tuple of float)
        Body parameters replacing the file's (:meth:`with_parameters`): ``masses``,
        ``com`` (distance; direction kept), ``inertias`` (largest principal moment; I_c
        scaled), one value per body of the reduced model.
    """

    path: Path
    joints: tuple[str, ...] | None = None
    locked: tuple[tuple[str, float], ...] = ()
    name: str = "robot.path"
    overrides: tuple[tuple[str, tuple[float, ...]], ...] = ()
    _model: Any = field(init=False, repr=False, compare=False)
    _data: Any = field(init=False, repr=False, compare=False)
    _cols: NDArray[np.int_] = field(init=False, repr=False, compare=False)
    _pi: FloatArray = field(init=False, repr=False, compare=False)
    _scale: FloatArray = field(init=False, repr=False, compare=False)
    _pattern: NDArray[np.bool_] = field(init=False, repr=False, compare=False)
    _transfer: FloatArray = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        path = Path(self.path)
        object.__setattr__(self, "path", path)
        model = revolute_model(path, self.joints, dict(self.locked), self.name)
        urdf_box.apply(model, dict(self.overrides))
        object.__setattr__(self, "_model", model)
        object.__setattr__(self, "_data", model.createData())
        rng = np.random.default_rng(0)
        samples = rng.uniform(-np.pi, np.pi, size=(8, self.n))
        for q in samples:
            if np.linalg.eigvalsh(self.mass_matrix(q)).min() <= 1e-12:
                raise ParameterError(
                    f"{self.name}: D(q) of {str(path)!r} is singular at q = {q.round(3).tolist()} "
                    "(a link with zero mass or inertia?)"
                )
        self._build_regressor(rng)

    def __reduce__(self) -> tuple[Any, tuple[Any, ...]]:
        return (_rebuild, (self.path, self.joints, self.locked, self.name, self.overrides))

    @classmethod
    def from_table(cls, t: Mapping[str, Any], base_dir: Path) -> URDFRobot:
        """The robot of a scenario's ``[robot]`` table (``model = "urdf"``).

        Parameters
        ----------
        t : Mapping
            The table: path (relative to ``base_dir``), joints, locked.
        base_dir : Path
            The folder relative paths start from (the scenario file's).
        """
        path, joints, locked = urdf_table(t)
        return cls(
            path=base_dir / path,
            joints=None if joints is None else tuple(joints),
            locked=tuple((str(k), float(v)) for k, v in locked.items()),
        )

    # -- configuration ----------------------------------------------------------------
    @property
    def n(self) -> int:
        """Number of joints."""
        return int(self._model.nv)

    def _config(self, q: FloatArray) -> FloatArray:
        """Pinocchio configuration for joint angles q (cos, sin for continuous joints)."""
        return np.asarray(configuration(self._model, q), dtype=float)

    # -- Robot protocol -----------------------------------------------------------------
    def mass_matrix(self, q: FloatArray) -> FloatArray:
        """M(q), shape (n, n) [kg m²] (crba; symmetric).

        Parameters
        ----------
        q : ndarray, shape (n,)
            Link positions [rad].
        """
        import pinocchio as pin

        m = np.array(pin.crba(self._model, self._data, self._config(q))).reshape(self.n, self.n)
        return np.asarray(np.triu(m) + np.triu(m, 1).T, dtype=float)

    def coriolis_matrix(self, q: FloatArray, dq: FloatArray) -> FloatArray:
        """C(q, q̇), shape (n, n), with Ḋ = C + Cᵀ.

        Parameters
        ----------
        q : ndarray, shape (n,)
            Link positions [rad].
        dq : ndarray, shape (n,)
            Link rates [rad/s].
        """
        import pinocchio as pin

        c = pin.computeCoriolisMatrix(self._model, self._data, self._config(q), dq)
        return np.array(c).reshape(self.n, self.n)

    def gravity(self, q: FloatArray) -> FloatArray:
        """g(q), shape (n,) [N m].

        Parameters
        ----------
        q : ndarray, shape (n,)
            Link positions [rad].
        """
        import pinocchio as pin

        g = pin.computeGeneralizedGravity(self._model, self._data, self._config(q))
        return np.array(g).reshape(self.n)

    def potential_energy(self, q: FloatArray) -> float:
        """U_g(q) [J] (Pinocchio's zero).

        Parameters
        ----------
        q : ndarray, shape (n,)
            Link positions [rad].
        """
        import pinocchio as pin

        return float(pin.computePotentialEnergy(self._model, self._data, self._config(q)))

    def _full_regressor(
        self, q: FloatArray, dq: FloatArray | None = None, ddq: FloatArray | None = None
    ) -> FloatArray:
        import pinocchio as pin

        z = np.zeros(self.n)
        y = pin.computeJointTorqueRegressor(
            self._model, self._data, self._config(q), z if dq is None else dq,
            z if ddq is None else ddq,
        )  # fmt: skip
        return np.array(y).reshape(self.n, -1)  # Pinocchio returns 1-D for one joint

    @property
    def inertial_parameters(self) -> FloatArray:
        """φ, shape (10 b,): every body's (m, m c, I_o) (``toDynamicParameters``)."""
        return np.concatenate(
            [self._model.inertias[k].toDynamicParameters() for k in range(1, self._model.njoints)]
        )

    def inertial_regressor(self, q: FloatArray, dq: FloatArray, ddq: FloatArray) -> FloatArray:
        """Y_d, shape (n, 10 b), with M(q) q̈ + C(q, q̇) q̇ = Y_d φ: Pinocchio's joint-torque
        regressor less its part at q̇ = q̈ = 0 (gravity).

        Parameters
        ----------
        q, dq, ddq : ndarray, shape (n,)
            Link positions [rad], rates [rad/s] and accelerations [rad/s²].
        """
        return self._full_regressor(q, dq, ddq) - self._full_regressor(q)

    def _build_regressor(self, rng: np.random.Generator) -> None:
        """Independent gravity columns (:func:`rled.core.dependence.dependence`) and their
        base parameters π."""
        qs = rng.uniform(-np.pi, np.pi, size=(6 * self.n + 10, self.n))
        stack = np.vstack([self._full_regressor(q) for q in qs])
        # the base parameters: columns kept in file order, the dependent ones absorbed,
        # so that which of two collinear columns stands for them is not left to rounding
        dep = dependence(stack, tolerance=1e-9)
        cols, transfer = dep.kept, dep.transfer
        full_pi = self.inertial_parameters
        pi = transfer @ full_pi
        g_stack = np.concatenate([self.gravity(q) for q in qs])
        if not np.allclose(
            stack[:, cols] @ pi,
            g_stack,
            rtol=1e-8,
            atol=1e-9 * max(1.0, float(np.abs(g_stack).max())),
        ):
            raise RLEDError(
                f"{self.name}: the gravity regressor of {str(self.path)!r} does not reproduce g(q)"
            )
        # a base parameter that is zero in the file (a centre of mass on a joint axis, say)
        # is treated as absent, so the two-link arm's Φ is exactly (33)
        keep = np.abs(pi) > 1e-12 * np.abs(pi).max()
        cols, pi, transfer = cols[keep], pi[keep], transfer[keep]
        object.__setattr__(self, "_cols", cols)
        object.__setattr__(self, "_scale", np.ones(cols.size))
        # unit scale per column (Σ|Fourier coefficient| = 1, so sin q1 stays sin q1) with the
        # sign that makes π positive: Γ then means what it means for the closed-form (33)
        coef, _ = self._coefficients(self.gravity_regressor, degree=1)
        size = np.abs(coef).sum(axis=tuple(range(self.n))).max(axis=0)
        scale = size * np.sign(pi)
        pi = pi * scale
        pattern = np.zeros((self.n, cols.size), dtype=bool)
        for q in qs:
            pattern |= np.abs(self._full_regressor(q)[:, cols]) > 1e-12
        object.__setattr__(self, "_scale", scale)
        object.__setattr__(self, "_pi", frozen(pi))
        object.__setattr__(self, "_transfer", transfer * scale[:, None])
        object.__setattr__(self, "_pattern", pattern)

    @property
    def gravity_parameters(self) -> FloatArray:
        """π, shape (p,), with g(q) = Y(q) π."""
        return self._pi

    @property
    def regressor_pattern(self) -> NDArray[np.bool_]:
        """Shape (n, p): which Y_ij are not identically zero."""
        return self._pattern.copy()

    def gravity_regressor(self, q: FloatArray) -> FloatArray:
        """Y(q), shape (n, p), each column scaled to unit coefficient sum.

        Parameters
        ----------
        q : ndarray, shape (n,)
            Link positions [rad].
        """
        return np.asarray(self._full_regressor(q)[:, self._cols] / self._scale)

    def gravity_parameter_range(
        self, box: Mapping[str, Interval] | None = None
    ) -> tuple[FloatArray, FloatArray]:
        """π ± |T| w over the box (:mod:`rled.model.robots.urdf_box`).

        Parameters
        ----------
        box : Mapping[str, Interval], optional
            Ranges of :meth:`box_parameters` (absent keys: nominal).
        """
        if not box:
            return self._pi, self._pi
        spread = np.abs(self._transfer) @ urdf_box.parameter_widths(self._model, box)
        return self._pi - spread, self._pi + spread

    def box_parameters(self) -> Mapping[str, FloatArray]:
        """Per body of the reduced model: ``masses`` [kg], ``com`` (centre-of-mass
        distance from the joint frame's origin) [m] and ``inertias`` (largest principal
        moment about the centre of mass) [kg m²]."""
        return urdf_box.body_parameters(self._model)

    def with_parameters(self, values: Mapping[str, FloatArray]) -> URDFRobot:
        """A copy with ``values`` (keys of :meth:`box_parameters`) in place (``self``
        when empty).

        Parameters
        ----------
        values : Mapping[str, ndarray]
            Replacement values, by key of :meth:`box_parameters`.
        """
        if not values:
            return self
        merged = dict(self.overrides) | {k: tuple(float(x) for x in v) for k, v in values.items()}
        return replace(self, overrides=tuple(sorted(merged.items())))

    def friction(self) -> Friction | None:
        """The URDF's ``<dynamics damping friction>`` as link-side friction, if any is set."""
        damping = np.array(self._model.damping, dtype=float)
        coulomb = np.array(self._model.friction, dtype=float)
        if not (np.any(damping > 0) or np.any(coulomb > 0)):
            return None
        return Friction(viscous=damping, coulomb=coulomb, side="link", prefix="robot.urdf ")

    def gravity_gradient_bound(self) -> float:
        """k_g of property (6) in the paper's form (see :meth:`bounds`)."""
        return _norm_forms(*self._derivative_bounds[:2], "paper")[0]

    def coriolis_bound(self) -> float:
        """k_c of property (5) in the paper's form (see :meth:`bounds`)."""
        return _norm_forms(*self._derivative_bounds[:2], "paper")[1]

    @cached_property
    def fourier_coefficients(self) -> tuple[Any, Any]:
        """M(q) and g(q) as trigonometric-polynomial coefficients (:mod:`rled.model.rigid_body`)."""
        return fourier_coefficients(self, f"{self.name}: {str(self.path)!r}")

    # -- bounds -------------------------------------------------------------------------
    def bounds(
        self,
        reflected_inertia: Any,
        box: Mapping[str, Interval] | None = None,
        norm: str = "paper",
    ) -> RobotBounds:
        """d_m, d_M, k_g, k_c from trigonometric-polynomial coefficients (module docstring),
        widened over the parameter ``box`` (:mod:`rled.model.robots.urdf_box`); ``norm``
        picks the form of k_g, k_c (:data:`~rled.model.robots.protocol.BOUND_NORMS`).  The
        eigenvalue bounds are computed once per rotor inertia.

        Parameters
        ----------
        reflected_inertia : ndarray or Interval, shape (n,)
            Diagonal of N J N [kg m²], or its range (d_m at its lower, d_M at its upper
            end: D grows with it).
        box : Mapping[str, Interval], optional
            Ranges of :meth:`box_parameters` (absent keys: nominal).
        norm : {"paper", "frobenius"}
            Form of k_g and k_c (:data:`~rled.model.robots.protocol.BOUND_NORMS`).
        """
        check_norm(norm)
        rotors = Interval.of(reflected_inertia)
        low, high = urdf_box.loewner_ends(box or {})
        d_m, _, how = self.with_parameters(low)._eigenvalues(rotors.lo)
        _, d_M, _ = self.with_parameters(high)._eigenvalues(rotors.hi)
        c_max, b_max, _ = self._derivative_bounds
        boxed = ""
        if box:
            e, c, b = self._basis_majorants
            w = urdf_box.parameter_widths(self._model, box, com_only=True)
            spread = float(np.linalg.norm(np.tensordot(w, e, axes=1), 2))
            d_m = max(d_m - spread, float(np.min(rotors.lo)))  # Weyl: M(q) ⪰ 0
            d_M += spread
            w = urdf_box.parameter_widths(self._model, box)
            c_max = c_max + np.tensordot(w, c, axes=1)
            b_max = b_max + np.tensordot(w, b, axes=1)
            boxed = f"; over the parameter box (urdf_box), ±{spread:.3g} kg m² for the com"
        k_g, k_c = _norm_forms(c_max, b_max, norm)
        return RobotBounds(
            d_m=d_m,
            d_M=d_M,
            k_g=k_g,
            k_c=k_c,
            method=(
                f"trigonometric-polynomial coefficients of D(q) (degree 2 per joint) and "
                f"U_g (degree 1), verified at random q; k_g, k_c ({norm} form) by the "
                f"triangle inequality on coefficients; {how}{boxed}"
            ),
        )

    def _eigenvalues(self, rotors: FloatArray) -> tuple[float, float, str]:
        """(d_m, d_M, how) of D = M + diag(rotors), cached by the rotors' bytes."""
        rotors = np.asarray(rotors, dtype=float)
        key = rotors.tobytes()
        if key not in self._eigenvalue_bounds:
            self._eigenvalue_bounds[key] = eigenvalue_bounds(
                self.fourier_coefficients[0], self._derivative_bounds[2], rotors
            )
        return self._eigenvalue_bounds[key]

    @cached_property
    def _basis_majorants(self) -> tuple[Any, Any, Any]:
        """:func:`urdf_box.basis_majorants` of ∂M/∂φ and ∂U_g/∂φ, computed once."""
        return urdf_box.basis_majorants(self._model, self._data, self._config, self._coefficients)

    @cached_property
    def _derivative_bounds(self) -> tuple[FloatArray, FloatArray, FloatArray]:
        """:func:`trig_bounds.derivative_bounds` of M(q) and U_g(q), computed once."""
        u_coef, u_freqs = self._coefficients(
            lambda q: np.array([[self.potential_energy(q)]]), degree=1
        )
        return derivative_bounds(self.fourier_coefficients[0], u_coef, u_freqs)

    @cached_property
    def _eigenvalue_bounds(self) -> dict[bytes, tuple[float, float, str]]:
        return {}  # :meth:`_eigenvalues` by the rotors' bytes

    def _coefficients(self, fn: Any, degree: int) -> tuple[Any, NDArray[np.int_]]:
        """FFT coefficients of a matrix-valued trig polynomial and their frequencies."""
        return trig_coefficients(fn, self.n, degree, f"{self.name}: {str(self.path)!r}")


def _norm_forms(c_max: FloatArray, b_max: FloatArray, norm: str) -> tuple[float, float]:
    """(k_g, k_c) from entry bounds: n max, n² max (paper) or Frobenius (BOUND_NORMS)."""
    n = b_max.shape[0]
    if norm == "paper":
        return n * float(b_max.max()), n * n * float(c_max.max())
    return float(np.sqrt((b_max**2).sum())), float(np.sqrt((c_max**2).sum()))


def _rebuild(path: Path, joints: Any, locked: Any, name: str, overrides: Any) -> URDFRobot:
    """Unpickle a :class:`URDFRobot` (Pinocchio models do not pickle; rebuild from the file)."""
    return URDFRobot(path=path, joints=joints, locked=locked, name=name, overrides=overrides)
