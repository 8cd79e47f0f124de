"""``rled check``: every condition of Proposition 1 for one scenario, with the certificate.

Besides the conditions, the report gives the norm of the initial error state of the
proof, x(0) = (q̃, q̇, ϑ, θ̃, ρ, σ)(0), next to the certified radius:

* ϑ(0) = 0 and θ̂(0) = 0 (the regulator starts at rest), θ̃(0) = θ̂(0) − θ*;
* ξ(0) = i(0) − R⁻¹u_c(0) with u_c = −K̲_P q̃ − K̲_D ϑ + Φ(q_d)θ̂; the proof only fixes
  ρ + σ = ξ, and we take the minimum-norm split ρ(0) = σ(0) = ξ(0)/2.

θ̂ moves only inside θ̂(0) + range(ΓΦᵀ(q_d)) (from (8)), an n-dimensional subspace of
R^m.  When θ* lies outside it (m > n, as in Section 4), θ̃ = θ̂ − θ* can never vanish:
the equilibrium (0, …, 0) of (18)-(23) is not reachable, and W cannot decrease to 0.
The closed loop only sees Φ(q_d)θ̃ (eq. (20)), so the proof goes through unchanged
with θ* replaced by θ̄, the point of that subspace with Φ(q_d)θ̄ = Φ(q_d)θ*
(θ̄ = θ̂(0) + ΓΦᵀΨ⁻¹Φ(q_d)(θ* − θ̂(0)) when Ψ is invertible), and θ̂ → θ̄.  The report
therefore gives both norms: with θ* (the paper's definition) and with θ̄ (the one
the repaired argument needs).  Either way the paper's own Section 4 run starts far
outside the ball ‖x‖ < 1 that its gains certify: ‖θ*‖ ≈ 10.3 V, and the electrical
error ξ(0) = R⁻¹K̲_P q̃(0) alone is about 87 A.

Note that a ball on which dW/dt ≤ 0 is not itself an estimate of the region of
attraction: that is the largest sub-level set of W inside the ball.  "Covered" below
means the weaker, necessary statement ‖x(0)‖ < certified radius.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from rled.analysis.certify.conditions import CONDITIONS, certified_radius, evaluate
from rled.analysis.certify.remark2 import PIECES, Derived, Gains, derive, proof_voltage
from rled.control.proposition1 import Proposition1, psi
from rled.core.interval import Interval
from rled.model.uncertainty import MotorBox, Uncertainty

if TYPE_CHECKING:
    from rled.sim.scenario import Scenario
from rled.core.errors import ParameterError
from rled.core.validation import FloatArray
from rled.model.plant import Plant, adapted_parameters
from rled.model.robots.protocol import RobotBounds


@dataclass(frozen=True, kw_only=True)
class ConditionResult:
    """One row of the check table (worst case over the box)."""

    id: str
    words: str
    lhs: float
    rhs: float
    holds: bool

    @property
    def margin(self) -> float | None:
        """lhs / rhs, or ``None`` where rhs is 0 (conditions of the form "… > 0")."""
        return self.lhs / self.rhs if self.rhs != 0 else None


@dataclass(frozen=True, kw_only=True)
class InitialState:
    """Norms of the proof's initial error state x(0) (module docstring)."""

    norm: float
    norm_worst: float
    norm_effective: float
    theta_bar: FloatArray


@dataclass(frozen=True, kw_only=True)
class CheckReport:
    """Everything ``rled check`` reports.

    Attributes
    ----------
    conditions : tuple of ConditionResult
        Every condition of Proposition 1 and Remark 2, worst case over the box, as
        "lhs > rhs" with its margin.
    derived : Derived
        Remark 2's matrices (Ψ, F1-F4, K_v, K̲_P, K̲_D), each an interval over the box.
    bounds : RobotBounds
        The robot bounds the conditions use: k_g, k_c of (5)-(6), λ_m and λ_M of D(q).
    radius : float
        The certified radius, the largest r of (30) [-].
    design_radius : float
        The radius asked for (``design.radius``).
    method : str
        How the bounds were computed, in words.
    initial : InitialState
        Norms of the proof's initial error state x(0) (nominal and worst over the box).
    violations : tuple of str
        Assumptions 1-3 the plant breaks (empty when they hold).
    """

    conditions: tuple[ConditionResult, ...]
    derived: Derived
    bounds: RobotBounds
    radius: float
    design_radius: float
    method: str
    initial: InitialState
    violations: tuple[str, ...]

    @property
    def all_hold(self) -> bool:
        """Every condition certified and every assumption satisfied."""
        return all(c.holds for c in self.conditions) and not self.violations

    @property
    def covered(self) -> bool:
        """The run starts inside the certified ball, worst case (and all conditions hold)."""
        return self.all_hold and self.initial.norm_worst < self.radius


def check(
    plant: Plant,
    controller: Proposition1,
    x0: FloatArray,
    *,
    uncertainty: Uncertainty | None = None,
    radius: float = 1.0,
    bound_norm: str = "paper",
    pieces: int = PIECES,
) -> CheckReport:
    """Check Proposition 1's conditions for ``controller`` on every plant of the box.

    Parameters
    ----------
    plant : Plant
        Nominal plant (centre of the box).
    controller : Proposition1
        Gains to certify.
    x0 : ndarray, shape (3n,)
        Initial plant state (i, q, q̇), for the norm of x(0).
    uncertainty : Uncertainty, optional
        Relative half-widths (none by default).
    radius : float
        r of condition (30).
    bound_norm : {"paper", "frobenius"}
        Form of k_g and k_c (:data:`rled.model.robots.protocol.BOUND_NORMS`).
    pieces : int
        Sub-intervals of L/R (see :func:`rled.analysis.certify.remark2.derive`).
    """
    if not isinstance(plant, Plant) or not isinstance(controller, Proposition1):
        raise ParameterError(
            "check takes an rled.Plant and its rled.Proposition1 regulator (a scenario's "
            f".plant and .controller); got {type(plant).__name__}, {type(controller).__name__}"
        )
    unc = uncertainty if uncertainty is not None else Uncertainty()
    if not isinstance(unc, Uncertainty):
        raise ParameterError(
            f"uncertainty must be an rled.Uncertainty (e.g. rled.Uncertainty(motors=0.1)); "
            f"got {type(unc).__name__}"
        )
    box = MotorBox.around(plant.drives, unc)
    bounds = unc.robot_bounds(plant, bound_norm)
    gains = Gains.of(controller)
    derived = derive(gains, controller.phi_desired, box, pieces=pieces)
    values = evaluate(gains, derived, box, bounds, radius)
    rows = tuple(
        ConditionResult(
            id=cid,
            words=words,
            lhs=float(values.lhs[cid]),
            rhs=float(values.rhs[cid]),
            holds=bool(values.holds(cid)),
        )
        for cid, words in CONDITIONS
    )
    method = (
        "interval arithmetic over the uncertainty box: Remark 2 per joint with K_b at its "
        f"end points (affine), L/R cut into {pieces} sub-intervals, K_m/R as an independent "
        "factor, outward rounding; each condition's formula bounded by interval evaluation. "
        f"Robot bounds: {bounds.method}"
        if not unc.exact
        else f"nominal values (no uncertainty). Robot bounds: {bounds.method}"
    )
    return CheckReport(
        conditions=rows,
        derived=derived,
        bounds=bounds,
        radius=float(certified_radius(controller.B, bounds)),
        design_radius=radius,
        method=method,
        initial=_initial_state(plant, controller, x0, derived, unc),
        violations=_assumption_violations(plant, controller),
    )


def reachable_parameters(c: Proposition1, theta_star: FloatArray) -> FloatArray:
    """θ̄ = θ̂(0) + ΓΦᵀΨ⁻¹Φ(q_d)(θ* − θ̂(0)): where θ̂ can go, with Φ(q_d)θ̄ = Φ(q_d)θ*.

    Least squares, so a singular Ψ still gives the least-norm correction.
    """
    theta_hat0 = c.initial_state()[c.n :]
    z = np.linalg.lstsq(
        psi(c.phi_desired, c.Gamma), c.phi_desired @ (theta_star - theta_hat0), rcond=None
    )[0]
    return np.asarray(theta_hat0 + np.diag(c.Gamma) @ c.phi_desired.T @ z)


def _initial_state(
    plant: Plant, c: Proposition1, x0: FloatArray, derived: Derived, unc: Uncertainty
) -> InitialState:
    n = plant.n
    i0, q0, dq0 = x0[:n], x0[n : 2 * n], x0[2 * n :]
    xc0 = c.initial_state()
    vartheta0, theta_hat0 = xc0[:n], xc0[n:]
    q_err = q0 - c.q_desired
    r = plant.drives.resistance

    def norm(theta_err: FloatArray, xi: FloatArray) -> float:
        parts = [q_err, dq0, vartheta0, theta_err, xi / np.sqrt(2.0)]
        return float(np.sqrt(sum(np.sum(p**2) for p in parts)))

    # nominal plant: the proof's gains at the box centre
    nominal = derive(Gains.of(c), c.phi_desired, MotorBox.around(plant.drives), pieces=1)
    u_c = proof_voltage(
        nominal.KP_low.lo, nominal.KD_low.lo, q_err, vartheta0, c.phi_desired, theta_hat0
    )
    xi = i0 - u_c / r
    theta_star = plant.theta_star
    # exact also for a singular Ψ (a joint that gravity does not load): Φθ* lies in
    # range(Φ) = range(ΦΓΦᵀ), so the least-squares solve of reachable_parameters is exact
    theta_bar = reachable_parameters(c, theta_star)
    # worst case over the box: |θ*| and |ξ(0)| at their largest
    box = MotorBox.around(plant.drives, unc)
    theta_worst = adapted_parameters(box.kmr.reciprocal(), unc.gravity_range(plant), plant.columns)
    theta_err_worst = Interval(theta_hat0) - theta_worst
    xi_worst = (
        Interval(i0)
        - proof_voltage(derived.KP_low, derived.KD_low, q_err, vartheta0, c.phi_desired, theta_hat0)
        / box.resistance
    )
    return InitialState(
        norm=norm(theta_hat0 - theta_star, xi),
        norm_worst=norm(theta_err_worst.magnitude(), xi_worst.magnitude()),
        norm_effective=norm(theta_hat0 - theta_bar, xi),
        theta_bar=theta_bar,
    )


def _assumption_violations(plant: Plant, c: Proposition1) -> tuple[str, ...]:
    """Assumptions 1-3 and the model facts the proof uses, as reasons they fail."""
    out = []
    n, m = plant.n, plant.m
    if m < n:
        out.append(f"Assumption 1: Φ has m = {m} < n = {n} columns")
    phi = c.phi_desired
    if phi.shape != (n, m) or not np.allclose(phi, plant.regressor(c.q_desired), atol=1e-12):
        out.append("Assumption 1: the controller's Φ(q_d) is not the plant's regressor at q_d")
    rows_per_col = np.count_nonzero(np.abs(phi) > 0, axis=0)
    if np.any(rows_per_col > 1):
        bad = [int(k) + 1 for k in np.flatnonzero(rows_per_col > 1)]
        out.append(f"Assumption 3: columns {bad} of Φ(q_d) are non-zero in more than one row")
    psi_d = psi(phi, c.Gamma)
    off = psi_d - np.diag(np.diag(psi_d))
    if np.abs(off).max(initial=0.0) > 1e-12 * max(1.0, float(np.abs(psi_d).max())):
        out.append("Assumption 3: Ψ = Φ(q_d)ΓΦᵀ(q_d) is not diagonal")
    if np.any(np.diag(psi_d) < 0):
        out.append("Assumption 3: Ψ is not positive semidefinite")
    d = plant.drives
    if not np.allclose(d.Kb, d.Km, rtol=1e-12):
        out.append(
            "Remark 1: K_b ≠ K_m (back-emf and torque constants differ); the proof "
            "cancels terms with K_b = K_m"
        )
    return tuple(out)


def report_dict(report: CheckReport) -> dict[str, object]:
    """The ``rled check --json`` document (non-finite numbers become null)."""

    def num(v: float) -> float | None:
        return float(v) if np.isfinite(v) else None

    def interval(iv: Interval) -> dict[str, list[float | None]]:
        return {"lo": [num(v) for v in iv.lo], "hi": [num(v) for v in iv.hi]}

    d = report.derived
    return {
        "all_hold": report.all_hold,
        "radius": num(report.radius),
        "method": report.method,
        "conditions": [
            {
                "id": c.id,
                "lhs": num(c.lhs),
                "rhs": num(c.rhs),
                "holds": c.holds,
                "margin": None if c.margin is None else num(c.margin),
            }
            for c in report.conditions
        ],
        "derived": {
            "Kv": interval(d.Kv),
            "KP_low": interval(d.KP_low),
            "KD_low": interval(d.KD_low),
            "KP_prime": interval(d.KP_prime),
            "KD": interval(d.KD),
            "F2": interval(d.F2),
        },
        "bounds": {
            "k_g": report.bounds.k_g,
            "k_c": report.bounds.k_c,
            "d_m": report.bounds.d_m,
            "d_M": report.bounds.d_M,
        },
        "initial_state": {
            "norm": num(report.initial.norm),
            "norm_worst": num(report.initial.norm_worst),
            "norm_effective": num(report.initial.norm_effective),
            "covered": report.covered,
        },
        "violations": list(report.violations),
    }


def check_scenario(sc: Scenario) -> tuple[CheckReport, tuple[str, ...]]:
    """:func:`check` of a scenario's regulator over its box, and what the proof leaves out.

    The notes say where the certificate does not reach the scenario as it runs: a
    sampled regulator (the proof is for continuous time) and a voltage limit that the
    scenario's own run saturates (measured by simulating it).

    Parameters
    ----------
    sc : Scenario
        The scenario (``controller.kind`` must be "proposition1").

    Returns
    -------
    report : CheckReport
        The check.
    notes : tuple of str
        One line per caveat.
    """
    from rled.analysis.metrics import saturation_fraction

    if sc.kind != "proposition1":
        raise ParameterError(
            f"the check is for Proposition 1; the scenario has controller.kind = {sc.kind!r}"
        )
    rep = check(
        sc.plant, sc.controller, sc.initial_state, uncertainty=sc.uncertainty, radius=sc.radius,
        bound_norm=sc.bound_norm,
    )  # fmt: skip
    notes = []
    if sc.sample_time is not None:
        notes.append(
            "the certificate is for the continuous-time regulator; the sampled loop "
            "(controller.sample_time) is not covered by the proof"
        )
    if sc.plant.voltage_limit is not None:
        fraction = saturation_fraction(sc.simulate(), sc.plant.voltage_limit)
        notes += [
            f"the scenario's run saturates motors.voltage_limit on joint {j + 1} "
            f"({100 * fraction[j]:.2g} % of the samples); the proof of Proposition 1 "
            "does not cover saturation"
            for j in np.flatnonzero(fraction > 0)
        ]
    return rep, tuple(notes)
