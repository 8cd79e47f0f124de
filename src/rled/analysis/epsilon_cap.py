"""The ε cap: the largest ε for which some gain set satisfies every condition.

Settling under Proposition 1 is set by ε (the slowest closed-loop mode is about −ε), and
the conditions cap it: with the voltage limit pinning K̄_P,j ≤ umax/|q̃_j(0)| and (30)
pinning B from below, (28b) and (29b) bound ε from above, and the bound shrinks as the
uncertainty box grows.  This module finds that cap from the certificate alone, with no
simulation: ``scipy.optimize.differential_evolution`` (seeded, vectorised over the
population) maximises ε over the same log-gain space as ``rled tune``
(:class:`rled.analysis.gain_space.GainSpace`), every candidate that misses a condition
penalised by its gaps.  A local search follows: random steps of the other gains around
the winner, each candidate's ε pushed by bisection to the last value the certificate
accepts with its other gains fixed.

The result is a lower bound of the true cap (a search can miss the best gains, never
certify a bad one: the winner is re-checked by :func:`rled.analysis.certify.check.check`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np
from scipy.optimize import differential_evolution

from rled.analysis.certify.conditions import CONDITIONS, evaluate
from rled.analysis.certify.remark2 import derive
from rled.analysis.gain_space import GainSpace, gaps
from rled.control.proposition1 import Proposition1
from rled.core.errors import ParameterError, RLEDError
from rled.core.validation import FloatArray, positive_integer, scalar
from rled.model.plant import Plant
from rled.model.uncertainty import MotorBox, Uncertainty

if TYPE_CHECKING:
    from rled.sim.scenario import Scenario

#: A condition whose two sides are within this relative distance at the cap is binding.
BINDING = 1e-3
#: The search spans [g / SPREAD, g · SPREAD] of the scenario's gains g: far wider than
#: ``rled tune``'s (30), so that the cap is the certificate's, not the space's edge.
SPREAD = 100.0
#: Bisection steps on log ε (the bracket of ≈ 14 shrinks to 14 · 2⁻²⁴ ≈ 1e-6).
BISECTIONS = 24
#: Local search after the global one: rounds, and candidates per round.
LOCAL_ROUNDS, LOCAL_TRIALS = 60, 32


@dataclass(frozen=True, kw_only=True)
class EpsilonCap:
    """The largest certifiable ε found, and what attains it.

    Parameters
    ----------
    max_epsilon : float
        The cap [1/s].
    controller : Proposition1
        Gains that satisfy every condition with ε = ``max_epsilon``.
    binding : tuple of str
        Ids of the conditions (:data:`rled.analysis.certify.conditions.CONDITIONS`) within
        :data:`BINDING` of failing there.
    umax : float
        The voltage limit the K̄_P cap used [V].
    radius : float
        r of condition (30).
    candidates : int
        Gain sets checked.
    """

    max_epsilon: float
    controller: Proposition1
    binding: tuple[str, ...]
    umax: float
    radius: float
    candidates: int


def max_epsilon(
    plant: Plant,
    controller: Proposition1,
    x0: FloatArray,
    *,
    uncertainty: Uncertainty,
    umax: float,
    radius: float = 1.0,
    bound_norm: str = "paper",
    seed: int = 0,
    generations: int = 300,
    spread: float = SPREAD,
) -> EpsilonCap:
    """The ε cap over the box (module docstring).

    Parameters
    ----------
    plant : Plant
        Nominal plant (centre of the box).
    controller : Proposition1
        The scenario's gains: the centre of the search space; q_d and Φ(q_d) are kept.
    x0 : ndarray, shape (3n,)
        Initial plant state (its position error caps K̄_P).
    uncertainty : Uncertainty
        The box.
    umax : float
        Largest |u| at t = 0 [V].
    radius : float
        r of condition (30).
    bound_norm : {"paper", "frobenius"}
        Form of k_g and k_c.
    seed : int
        Seed of the search.
    generations : int
        Differential-evolution generations.
    spread : float
        Each gain is searched within [g / spread, g · spread] of the scenario's.

    Raises
    ------
    RLEDError
        No gain set in the space satisfies the conditions.
    """
    umax, radius = scalar("--umax", umax), scalar("--radius", radius)
    positive_integer("--generations", generations)
    n = plant.n
    box = MotorBox.around(plant.drives, uncertainty)
    bounds = uncertainty.robot_bounds(plant, bound_norm)
    space = GainSpace(controller, x0[n : 2 * n] - controller.q_desired, spread, umax)
    checked = [0]

    def certified(x: FloatArray) -> FloatArray:
        checked[0] += x.shape[0]
        return np.asarray(gaps(space, controller, box, bounds, radius, x).sum(axis=0) == 0.0)

    def objective(xt: FloatArray) -> FloatArray:
        x = xt.T
        total = gaps(space, controller, box, bounds, radius, x).sum(axis=0)
        checked[0] += x.shape[0]
        return np.where(total == 0.0, -np.exp(x[:, -1]), 10.0 + total)

    rng = np.random.default_rng(seed)
    d = space.lo.size
    init = rng.uniform(space.lo, space.hi, size=(15 * d, d))
    init[0] = space.start
    hi = space.hi.copy()
    hi[-1] = np.log(1e6)  # ε itself is not tied to the scenario's value
    de = differential_evolution(
        objective, list(zip(space.lo, hi, strict=True)), init=init, vectorized=True,
        updating="deferred", seed=seed, maxiter=generations, tol=0.0, polish=False,
        mutation=(0.5, 1.0), recombination=0.9,
    )  # fmt: skip
    if de.fun >= 0.0:
        raise RLEDError(
            f"no gain set satisfies every condition over the uncertainty box with radius "
            f"{radius:g} and K̄_P within umax = {umax:g} V; try a smaller radius, less "
            "uncertainty or a larger --umax"
        )

    def push(x: FloatArray) -> FloatArray:
        """log ε of each candidate x (S, d) pushed by bisection to the last value the
        certificate accepts with the other gains fixed (−inf where even x's fails)."""
        lo_e = np.where(certified(x), x[:, -1], -np.inf)
        hi_e = np.full(x.shape[0], hi[-1])
        for _ in range(BISECTIONS):
            mid = np.where(np.isfinite(lo_e), 0.5 * (lo_e + hi_e), x[:, -1])
            trial = x.copy()
            trial[:, -1] = mid
            ok = certified(trial) & np.isfinite(lo_e)
            lo_e, hi_e = np.where(ok, mid, lo_e), np.where(ok, hi_e, mid)
        return lo_e

    best = np.array(de.x, dtype=float)
    best[-1] = push(best[None, :])[0]
    step = 0.05  # local search: vectorised random steps of the other gains, ε pushed
    for _ in range(LOCAL_ROUNDS):
        trials = best + step * rng.normal(size=(LOCAL_TRIALS, d))
        trials[:, :-1] = np.clip(trials[:, :-1], space.lo[:-1], hi[:-1])
        trials[:, -1] = best[-1]
        pushed = push(trials)
        k = int(np.argmax(pushed))
        if pushed[k] > best[-1]:
            best = trials[k]
            best[-1] = pushed[k]
            step = min(0.2, step * 1.5)
        else:
            step = max(1e-3, step * 0.7)
    lo_e = best[-1]
    winner = space.controller(controller, best)
    g = space.gains(best[None, :])
    with np.errstate(all="ignore"):
        v = evaluate(g, derive(g, controller.phi_desired, box), box, bounds, radius)
    binding = tuple(
        cid for cid, _ in CONDITIONS
        if math.isfinite(float(v.rhs[cid][0])) and float(v.rhs[cid][0]) != 0.0
        and float(v.lhs[cid][0]) - float(v.rhs[cid][0]) <= BINDING * abs(float(v.rhs[cid][0]))
    )  # fmt: skip
    return EpsilonCap(
        max_epsilon=float(np.exp(lo_e)), controller=winner, binding=binding, umax=umax,
        radius=radius, candidates=checked[0],
    )  # fmt: skip


def scenario_umax(sc: Scenario, umax: float | None) -> float:
    """The voltage limit of the search: ``umax``, else ``motors.voltage_limit`` (its
    smallest entry), else the peak |u| of the scenario's own run (as ``rled tune``).

    Parameters
    ----------
    sc : Scenario
        The scenario.
    umax : float, optional
        Given on the command line.
    """
    from rled.analysis.metrics import metrics

    if umax is not None:
        return scalar("--umax", umax)
    limit = sc.plant.voltage_limit
    if limit is not None and np.all(np.isfinite(limit)):
        return float(np.min(limit))
    return float(metrics(sc.simulate(), sc.controller.q_desired).peak_voltage.max())


def scenario_max_epsilon(
    sc: Scenario, *, umax: float | None = None, radius: float | None = None, seed: int = 0
) -> EpsilonCap:
    """:func:`max_epsilon` for a scenario (its box, radius and bound form), the winner
    checked again by :func:`rled.analysis.certify.check.check`.

    Parameters
    ----------
    sc : Scenario
        The scenario (``controller.kind`` must be "proposition1").
    umax : float, optional
        Voltage limit [V] (default: :func:`scenario_umax`).
    radius : float, optional
        r of condition (30) (default: ``design.radius``).
    seed : int
        Seed of the search.
    """
    from rled.analysis.certify.check import check

    if sc.kind != "proposition1":
        raise ParameterError(
            f"the ε cap is for Proposition 1; the scenario has controller.kind = {sc.kind!r}"
        )
    cap = max_epsilon(
        sc.plant, sc.controller, sc.initial_state, uncertainty=sc.uncertainty,
        umax=scenario_umax(sc, umax), radius=sc.radius if radius is None else radius,
        bound_norm=sc.bound_norm, seed=seed,
    )  # fmt: skip
    rep = check(
        sc.plant, cap.controller, sc.initial_state, uncertainty=sc.uncertainty,
        radius=cap.radius, bound_norm=sc.bound_norm,
    )  # fmt: skip
    failing = [c.id for c in rep.conditions if not c.holds]
    if failing:  # the search and the check are one evaluation; this guards the glue
        raise RLEDError(f"the ε cap's gains fail {', '.join(failing)} in rled check")
    return cap
