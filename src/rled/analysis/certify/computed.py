"""A certificate computed for the given gains (``rled check --certificate computed``).

The paper's certificate (Proposition 1 with Remark 2) is derived for every gain set that
meets its conditions; this one is computed for one gain set, over the scenario's box of
motor parameters, in three steps (issue 31):

1. **A quadratic Lyapunov function from convex optimisation.**  In the error coordinates
   of :mod:`rled.analysis.certify.error_loop`, scaled by the peaks of the nominal run
   (z = x / s), V = zᵀ P z with P from the linear matrix inequalities
   𝓜̃ᵀP + P𝓜̃ + 2αP ≼ 0, P ≽ I, at the box's vertices and at configurations the
   nominal run visits and the set will hold (the simulation-guided choice of Topcu,
   Packard & Seiler, "Local stability analysis using simulations and sum-of-squares
   programming", Automatica 44(10), 2008; robust over vertices as in Topcu, Packard,
   Seiler & Balas, "Robust region-of-attraction estimation", IEEE TAC 55(1), 2010),
   α maximised by bisection, λ_max(P) minimised; solved by cvxpy with Clarabel.  This
   step only proposes P: nothing below trusts it.
2. **A sound verification.**  The level c is the largest V(x(0)) over the box, enclosed
   in interval arithmetic, so {V ≤ c} holds every plant's initial state.  On that set
   |q̃_j|² ≤ μ_j c and |q̇_j|² ≤ ν_j c, each μ, ν proved by a definiteness test
   (:func:`rled.core.interval_matrix.negative_definite` of aaᵀ − μP).  Along the loop
   ẋ = 𝓜(q, θ, q̇)x exactly (the Coriolis term C(q, y)q̇ with y = q̇, error_loop's
   quasi-LPV form), so V̇ = zᵀ(𝓜̃ᵀP + P𝓜̃)z, and V̇ ≤ −2αV on the set if
   𝓜̃ᵀP + P𝓜̃ + 2αP ≼ 0 for every q in the q-box of the set, every |y_j| ≤ (ν_j c)^½
   and every plant of the box: a branch and bound over boxes of q, each enclosed in
   interval arithmetic (outward rounding) at every vertex of y's box and every corner of
   θ, and tested by the definiteness test, splitting what fails.  The rate climbs the
   ladder :data:`LADDER` of fractions of the design's α while the proof holds, with one
   P solved for :data:`MARGIN` of it (room for the enclosures' width).
3. **What it certifies.**  V(t) ≤ c e^{−2αt} for every plant, so joint j is inside its
   band b_j (2 % of its step) once μ_j c e^{−2αt} ≤ b_j²: the settling bound
   T = max_j ln(μ_j c / b_j²) / (2α).  The command u = w* + a_jᵀx (a_j
   :meth:`ErrorLoop.voltage_rows`) stays within |w*_j| + (μ_u,j c)^½ on the set, for
   every plant: where that is at most the supply, the limiter never acts and the
   certificate covers the limited loop.

4. **Its scope: every limit the scenario has.**  The drive's limits act on the loop only
   where the state reaches them, so the certificate covers the limited loop where its set
   keeps every plant away from them, joint by joint: |u_j| ≤ |w*_j| + (μ_u,j c)^½ within
   the supply of joint j (the lower of ``umax`` and ``motors.voltage_limit``), and
   |i_j| ≤ |i*_j| + (μ_i,j c)^½ within ``motors.current_limit`` (i* = K_m⁻¹g(q_d) over the
   box).  Where a plant of the box needs more than a limit to hold q_d, nothing is
   computed: the limiter acts at the target.  A sampled scenario (``controller.sample_time``)
   runs the Tustin recursion of :mod:`rled.control.sampled`, which this continuous-time
   certificate does not cover (its emulation bound T* is for a held voltage with the law's
   states integrated exactly, :mod:`rled.analysis.certify.emulation`): it is computed and
   reported for the continuous loop, and the scenario is not certified.  Each limit or
   sample time outside the certificate is one line of :attr:`ComputedCertificate.scope`,
   naming the joint and the limit; :attr:`ComputedCertificate.certified` needs none.

What it does not cover is said in the report: Coulomb friction (refused), a robot box
(the rigid-body parameters are the nominal ones).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import TYPE_CHECKING

import numpy as np

from rled.analysis.certify.branch_bound import branch_and_bound
from rled.analysis.certify.computed_record import (
    ComputedCertificate,
    Limits,
    limits_of,
    unproved,
)
from rled.analysis.certify.emulation import sample_time_bound, sampled_bounds
from rled.analysis.certify.error_loop import ErrorLoop, error_states
from rled.analysis.certify.lmi import Design
from rled.analysis.certify.motor_box import free_entries, motor_box, vertices
from rled.analysis.metrics import SETTLING_BAND
from rled.core.errors import ParameterError, SimulationError
from rled.core.interval import Interval, up
from rled.core.interval_matrix import matmul, quadratic_bound
from rled.core.validation import FloatArray, positive_integer, scalar
from rled.model.uncertainty import Uncertainty

if TYPE_CHECKING:
    from rled.control.proposition1 import Proposition1
    from rled.model.plant import Plant
    from rled.sim.scenario import Scenario

#: Fractions of the design's α the verification climbs while the proof holds (the
#: highest proved is kept), and the one it falls back to where the first fails.
LADDER = (0.5, 0.65, 0.8, 0.85, 0.9)
FALLBACK = 0.25
#: The rate, as a fraction of the design's α, P is solved for on the ladder: room for the
#: enclosures' width (the fallback's P is solved halfway between its α and the design's).
MARGIN = 0.95
#: Times the design is refined on the q-box of a failed verification, per α.
REFINEMENTS = 2
#: Most corners of the motor box tested (2⁹: three parameters of three joints).
MAX_VERTICES = 512


def certify_scenario(
    sc: Scenario,
    *,
    umax: float | None = None,
    max_cells: int = 2000,
    on_start: Callable[[], None] | None = None,
    progress: Callable[[str], None] | None = None,
) -> ComputedCertificate:
    """:func:`certify` of a scenario's Proposition 1 regulator over its box, from its
    initial state, guided by its nominal run: the scaling s is each error coordinate's
    peak along it, and the convex step's configurations are points of it and q_d.

    Parameters
    ----------
    sc : Scenario
        The scenario (``controller.kind = "proposition1"``).  A sampled one is certified
        only for the loop it runs: its continuous loop is computed and reported, and
        :attr:`ComputedCertificate.scope` says why the sampled loop is not covered.
    umax : float, optional
        The supply [V]; each joint's is the lower of it and ``motors.voltage_limit``
        (default: ``motors.voltage_limit`` alone).
    max_cells : int
        Budget of the branch and bound.
    on_start : callable, optional
        Called once the scenario is accepted, before the computation (a command announces
        its work there, so that a refusal is its only line).
    progress : callable, optional
        Told, in a few words, of each convex solve and verification as it starts.
    """
    if umax is not None:
        umax = scalar("umax", umax)
    max_cells = positive_integer("max_cells", max_cells)
    prepared = _accepted(sc)
    loop, theta, _ = prepared
    c, n = sc.controller, sc.plant.n
    limits = limits_of(sc.plant, umax, sc.sample_time)
    step = np.abs(c.q_desired - sc.initial_state[n : 2 * n])
    band = SETTLING_BAND * np.where(step > 0, step, 1.0)
    if on_start is not None:
        on_start()
    unscaled = np.full(5 * n, np.nan)
    beyond = _beyond_at_target(loop, theta, limits)
    if beyond:
        return unproved(n, unscaled, band, limits, math.nan, beyond)
    try:
        run = sc.simulate(controller=c)  # the continuous loop, also where the scenario samples
    except SimulationError as err:
        why = f"the nominal run, which guides the certificate, failed: {err}"
        return unproved(n, unscaled, band, limits, math.nan, why)
    x = error_states(sc.plant, c, run)
    s = np.max(np.abs(x), axis=0)
    floor = np.maximum(1e-3 * np.max(s.reshape(5, -1), axis=1), 1e-9)
    s = np.maximum(s, np.repeat(floor, n))
    picks = np.linspace(0, run.t.size - 1, 9).astype(int)
    samples = np.vstack([run.q[picks], c.q_desired[None]])
    return _certify(
        prepared,
        sc.initial_state,
        scale=s,
        samples=samples,
        band=band,
        limits=limits,
        max_cells=max_cells,
        progress=progress,
    )


def validate_scenario(sc: Scenario, *, umax: float | None = None) -> None:
    """Refuse, before any work, a scenario no gains of it can be certified for: a search
    for certified gains (``rled tune --certificate computed``) asks this first.

    Parameters
    ----------
    sc : Scenario
        The scenario.
    umax : float, optional
        The supply [V] (each joint's: the lower of it and ``motors.voltage_limit``).

    Raises
    ------
    ParameterError
        Not a scenario, not Proposition 1, a robot box, an uncertain rotor inertia,
        Coulomb friction, a motor box of more than :data:`MAX_VERTICES` corners, a
        sampled loop, or a plant of the box that needs more than a limit to hold q_d.
    """
    loop, theta, _ = _accepted(sc)
    if sc.sample_time is not None:
        raise ParameterError(
            f"the computed certificate is for the continuous loop; the scenario samples at "
            f"controller.sample_time = {sc.sample_time:g} s, which it does not cover: drop "
            "controller.sample_time to search gains for the continuous loop"
        )
    beyond = _beyond_at_target(loop, theta, limits_of(sc.plant, umax, None))
    if beyond:
        raise ParameterError(f"no gains can meet this budget: {beyond}")


def _accepted(sc: Scenario) -> Prepared:
    """:func:`validate_scenario`, returning what :func:`_certify` needs."""
    from rled.sim.scenario import Scenario

    if not isinstance(sc, Scenario):
        raise ParameterError(
            f"the computed certificate takes a Scenario (rled.load_scenario(...)); got "
            f"{type(sc).__name__}"
        )
    if sc.kind != "proposition1":
        raise ParameterError(
            f"the computed certificate is for Proposition 1; the scenario has "
            f"controller.kind = {sc.kind!r}"
        )
    return _prepared(sc.plant, sc.controller, sc.uncertainty)


def certify(
    plant: Plant,
    controller: Proposition1,
    x0: FloatArray,
    *,
    uncertainty: Uncertainty | None = None,
    scale: FloatArray,
    samples: FloatArray,
    band: FloatArray,
    umax: float | None = None,
    max_cells: int = 2000,
    sample_time: float | None = None,
) -> ComputedCertificate:
    """The computed certificate (module docstring) of ``controller`` on ``plant``'s box.

    Parameters
    ----------
    plant : Plant
        The nominal plant, with its drive limits (``voltage_limit``, ``current_limit``).
    controller : Proposition1
        The gains.
    x0 : ndarray, shape (3n,)
        The initial plant state (i, q, q̇).
    uncertainty : Uncertainty, optional
        The box (motor widths; a robot width is refused); none: the nominal plant.
    scale : ndarray, shape (5n,)
        The state scaling s (positive).
    samples : ndarray, shape (k, n)
        Configurations the convex step starts from (those the run visits).
    band : ndarray, shape (n,)
        The settling bands [rad].
    umax : float, optional
        A supply [V]: each joint's voltage bound is held against the lower of it and the
        plant's ``voltage_limit``.
    max_cells : int
        Budget of q-boxes for each verification.
    sample_time : float, optional
        The sample time the loop runs at [s] (module docstring, step 4).
    """
    unc = uncertainty if uncertainty is not None else Uncertainty()
    prepared = _prepared(plant, controller, unc)
    limits = limits_of(plant, umax, sample_time)
    band = np.asarray(band, dtype=float)
    beyond = _beyond_at_target(prepared[0], prepared[1], limits)
    if beyond:
        return unproved(plant.n, scale, band, limits, math.nan, beyond)
    return _certify(
        prepared, x0, scale=scale, samples=samples, band=band, limits=limits, max_cells=max_cells
    )


#: What a certificate is computed on: the error loop, θ's box, its corners.
Prepared = tuple[ErrorLoop, Interval, Interval]


def _prepared(plant: Plant, controller: Proposition1, unc: Uncertainty) -> Prepared:
    """The error loop, θ's box and its corners, or the refusal of what the certificate
    does not cover (a robot box, an uncertain rotor inertia, Coulomb friction, too many
    corners): every refusal made before any work."""
    if unc.robot or any(getattr(unc, k) is not None for k in ("masses", "com", "inertias")):
        raise ParameterError(
            "the computed certificate covers the motor box only; set uncertainty.robot = 0 "
            "(the rigid-body parameters are taken as the nominal ones)"
        )
    if unc.rotor_inertia is not None:
        raise ParameterError(
            "the computed certificate takes the rotor inertia as exact; drop "
            "uncertainty.rotor_inertia"
        )
    theta, tied = motor_box(plant, unc)
    count = 2 ** len(free_entries(theta, tied))
    if count > MAX_VERTICES:
        raise ParameterError(
            f"the computed certificate tests every corner of the motor box; this box has "
            f"{count} (at most {MAX_VERTICES}): give fewer parameters a width"
        )
    loop = ErrorLoop(plant, controller)
    return loop, theta, vertices(plant, theta, tied)


def _certify(
    prepared: Prepared,
    x0: FloatArray,
    *,
    scale: FloatArray,
    samples: FloatArray,
    band: FloatArray,
    limits: Limits,
    max_cells: int,
    progress: Callable[[str], None] | None = None,
) -> ComputedCertificate:
    """Steps 1-4 of the module docstring on a prepared loop whose target is within the
    limits (:func:`_beyond_at_target`); ``progress`` told of each stage as it starts."""
    loop, theta, corners = prepared
    plant = loop.plant
    tell = progress or (lambda stage: None)
    design = Design(loop, np.asarray(scale, dtype=float), corners, np.atleast_2d(samples), progress)
    top = design.largest_alpha()
    Found = tuple[ComputedCertificate | None, FloatArray | None]

    def attempt(fraction: float, margin: float, p: FloatArray | None) -> Found:
        """The verification at α = fraction·top with P (solved at rate margin·top: room for
        the enclosures' width), P refined on the q-box of a failure; the verdict (None: no
        P) and the P it ended with."""
        if p is None:
            return None, None
        for _ in range(REFINEMENTS):
            tell(f"verifying alpha = {fraction * top:.3g} (branch and bound)")
            found = _verify(
                loop,
                p,
                design.scale,
                theta,
                corners,
                x0,
                fraction * top,
                band,
                limits,
                max_cells,
                top,
            )
            if found.holds or not design.add_range(found.q_range):
                break
            refined = design.lyapunov(margin * top)
            if refined is None:
                break
            p = refined
        return found, p

    first, p = attempt(LADDER[0], MARGIN, design.lyapunov(MARGIN * top))
    if first is None or not first.holds:
        low = 0.5 * (1 + FALLBACK)
        fallback, _ = attempt(FALLBACK, low, design.lyapunov(low * top))
        last = fallback if fallback is not None else first
    else:
        last = first
        for fraction in LADDER[1:]:
            higher, p = attempt(fraction, MARGIN, p)
            if higher is None or not higher.holds:
                break
            last = higher
    if last is None:
        return unproved(plant.n, design.scale, band, limits, top, _infeasible(design, corners))
    return last


def _beyond_at_target(loop: ErrorLoop, theta: Interval, limits: Limits) -> str:
    """:meth:`Limits.beyond_at_target` of the loop's equilibrium over θ's box."""
    i_star, w_star = loop.equilibrium(theta)
    return limits.beyond_at_target(up(i_star.magnitude()), up(w_star.magnitude()))


def _infeasible(design: Design, corners: Interval) -> str:
    """Why no P was found: an unstable corner (named), or LMIs infeasible at every rate."""
    if design.unstable is None:
        return (
            "no quadratic Lyapunov function decreases on the pool of configurations and "
            "corners at any rate tried (the LMIs are infeasible)"
        )
    v, rate = design.unstable
    names = ("K_a", "R", "1/L", "K_e")
    corner = 0.5 * (corners.lo[v] + corners.hi[v])
    where = "; ".join(
        f"{name} = {', '.join(f'{x:.4g}' for x in row)}"
        for name, row in zip(names, corner, strict=True)
    )
    return (
        f"the linearisation at q_d does not decay on the corner {where} of the motor box "
        f"(spectral abscissa {rate:.3g} 1/s): no Lyapunov function exists there"
    )


def _verify(
    loop: ErrorLoop,
    p: FloatArray,
    s: FloatArray,
    theta: Interval,
    corners: Interval,
    x0: FloatArray,
    alpha: float,
    band: FloatArray,
    limits: Limits,
    max_cells: int,
    design: float,
) -> ComputedCertificate:
    """Steps 2-4 of the module docstring for this P and α."""
    n = loop.n
    pi = Interval(p)
    z0 = loop.initial(x0, theta) / Interval(s)
    level = float((z0 * matmul(pi, z0[:, None])[:, 0]).sum(axis=0).hi)
    qd = loop.controller.q_desired
    mu_q = np.array([_extent(p, s, n + j) for j in range(n)])
    reach = np.sqrt(mu_q * level) * (1 + 1e-12)
    q_range = np.stack([qd - reach, qd + reach], axis=1)
    # |q̇_j| ≤ r_j on the set: the range of y in C(q, y) (error_loop's quasi-LPV form)
    rates = np.sqrt([_extent(p, s, 2 * n + j) * level for j in range(n)]) * (1 + 1e-12)
    fixed = Interval(2 * alpha) * pi
    cells, failure, holds = branch_and_bound(loop, p, s, corners, q_range, rates, fixed, max_cells)
    # what the set certifies: |u_j| ≤ |w*_j| + (μ_u,j c)^½, |i_j| ≤ |i*_j| + (μ_i,j c)^½
    rows = loop.voltage_rows() * s[None, :]
    i_star, w_star = loop.equilibrium(theta)
    mu_u = np.array([quadratic_bound(p, np.outer(r, r)) for r in rows])
    volts = up(w_star.magnitude() + np.sqrt(mu_u * level) * (1 + 1e-12))
    mu_i = np.array([_extent(p, s, j) for j in range(n)])
    amps = up(i_star.magnitude() + np.sqrt(mu_i * level) * (1 + 1e-12))
    reach_band = float(np.max(mu_q * level / band**2))
    settle = math.log(max(reach_band, 1.0)) / (2 * alpha) if holds and alpha > 0 else math.inf
    sampling = (math.nan,) * 3
    if holds:
        sampling = sampled_bounds(loop, p, s, theta, corners, q_range, rates)
    return ComputedCertificate(
        holds=holds,
        alpha=alpha,
        P=p,
        scale=s,
        level=level,
        q_range=q_range,
        settling_bound=settle,
        band=band,
        voltage_bound=volts,
        supply=limits.supply,
        current_bound=amps,
        current_limit=limits.current,
        sample_time=limits.sample_time,
        cells=cells,
        failure=failure,
        design_alpha=design,
        sample_time_bound=sample_time_bound(alpha, *sampling) if holds else 0.0,
        sampling=sampling,
    )


def _extent(p: FloatArray, s: FloatArray, k: int) -> float:
    """The least μ proved with x_k² ≤ μ V, for the coordinate x_k = s_k z_k."""
    e = np.zeros(p.shape[0])
    e[k] = s[k]
    return quadratic_bound(p, np.outer(e, e))
