"""Reference closed-loop simulation with SciPy's stiff integrators.

The closed loop of Section 4 has modes from about −0.2 to −186 and −101 ± 555j 1/s:
explicit methods are held to tiny steps by stability, so only implicit or
stiffness-switching methods are offered (``Radau``, ``BDF``, ``LSODA`` of
``scipy.integrate.solve_ivp``).  Plant, controller and solver meet only here.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from types import MappingProxyType

import numpy as np
from scipy.integrate import solve_ivp

from rled.control.protocol import Controller
from rled.core.errors import ParameterError, SimulationError
from rled.model.plant import Plant
from rled.sim.trajectory import SolverStats, Trajectory
from rled.core.validation import FloatArray, scalar, vector

#: Methods accepted by :func:`simulate`: all handle stiff problems.
METHODS = ("Radau", "BDF", "LSODA")

#: Simulation paths (``simulation.solver``, ``--solver``).
SOLVERS = ("compiled", "reference")


@dataclass(frozen=True)
class SolverOptions:
    """Integrator settings.

    Parameters
    ----------
    solver : {"compiled", "reference"}
        Which path runs Proposition 1's continuous loop and the plant of the
        sampled-data loop: the compiled one (:mod:`rled.sim.compiled`, LSODA) or the
        plain SciPy one of this module (the cross-check).  Baselines and ``--lyapunov``
        always use the reference path.
    method : {"Radau", "BDF", "LSODA"}
        ``scipy.integrate.solve_ivp`` method of the reference path.
    rtol, atol : float
        Relative and absolute tolerances (> 0).
    max_evaluations : int
        Budget of right-hand-side evaluations; exceeding it raises
        :class:`SimulationError` instead of running on for ever.
    divergence_limit : float
        A state component larger than this in magnitude stops the run with
        :class:`SimulationError` (the closed loop diverged).
    prefix : str
        Name used in error messages ("simulation.").
    """

    solver: str = "compiled"
    method: str = "LSODA"
    rtol: float = 1e-8
    atol: float = 1e-10
    max_evaluations: int = 2_000_000
    divergence_limit: float = 1e6
    prefix: str = "simulation."

    def __post_init__(self) -> None:
        p = self.prefix
        if not isinstance(self.solver, str) or self.solver not in SOLVERS:
            raise ParameterError(
                f"{p}solver must be one of {', '.join(SOLVERS)}; got {self.solver!r}"
            )
        if not isinstance(self.method, str) or self.method not in METHODS:
            raise ParameterError(
                f"{p}method must be one of {', '.join(METHODS)}; got {self.method!r}"
            )
        object.__setattr__(self, "rtol", scalar(p + "rtol", self.rtol))
        object.__setattr__(self, "atol", scalar(p + "atol", self.atol))
        object.__setattr__(
            self, "divergence_limit", scalar(p + "divergence_limit", self.divergence_limit)
        )
        if (
            isinstance(self.max_evaluations, bool)
            or not isinstance(self.max_evaluations, int)
            or self.max_evaluations <= 0
        ):
            raise ParameterError(
                f"{p}max_evaluations must be a positive integer; got {self.max_evaluations!r}"
            )


class _BudgetExceededError(Exception):
    def __init__(self, t: float) -> None:
        self.t = t


def simulate(
    plant: Plant,
    controller: Controller,
    x0: FloatArray,
    *,
    duration: float,
    output_interval: float = 0.01,
    options: SolverOptions | None = None,
) -> Trajectory:
    """Simulate the closed loop eq. (1)-(2) with ``controller`` from ``x0``.

    Parameters
    ----------
    plant : Plant
        The RLED plant.
    controller : Controller
        Voltage-level feedback; its state starts at ``controller.initial_state()``.
    x0 : array_like, shape (3n,)
        Initial plant state (i [A], q [rad], q̇ [rad/s]).
    duration : float
        Simulated time [s], > 0.
    output_interval : float
        Sampling period of the returned trajectory [s], 0 < output_interval ≤ duration.
    options : SolverOptions, optional
        Integrator settings (defaults: LSODA, rtol 1e-8, atol 1e-10).

    Returns
    -------
    Trajectory
        Samples at 0, Δ, 2Δ, … ≤ duration.

    Raises
    ------
    SimulationError
        The solver failed, the state diverged, or the evaluation budget ran out.
    """
    opts = options if options is not None else SolverOptions()
    n = plant.n
    if controller.n != n:
        raise ParameterError(f"controller drives {controller.n} joints but the plant has {n}")
    x0 = vector("initial state", x0, length=3 * n, sign="finite", per="(i, q, dq)")
    t_eval = output_times(duration, output_interval)
    y0 = np.concatenate((x0, controller.initial_state()))
    rhs = closed_loop(plant, controller, opts.max_evaluations)

    def diverged(t: float, y: FloatArray) -> float:
        return opts.divergence_limit - float(np.max(np.abs(y)))

    diverged.terminal = True  # type: ignore[attr-defined]
    try:
        sol = solve_ivp(
            rhs,
            (0.0, duration),
            y0,
            method=opts.method,
            t_eval=t_eval,
            rtol=opts.rtol,
            atol=opts.atol,
            events=diverged,
        )
    except _BudgetExceededError as exc:
        raise SimulationError(
            f"the solver used up simulation.max_evaluations = {opts.max_evaluations} "
            f"right-hand-side evaluations by t = {exc.t:.4g} s; loosen simulation.rtol/atol "
            "or raise simulation.max_evaluations"
        ) from None
    if sol.status == 1:
        t_div = float(sol.t_events[0][0])
        raise SimulationError(
            f"the closed loop diverged at t = {t_div:.4g} s (a state exceeded "
            f"{opts.divergence_limit:g}); check the gains with the design conditions"
        )
    if sol.status != 0 or not np.all(np.isfinite(sol.y)):
        raise SimulationError(f"the solver ({opts.method}) failed: {sol.message}")
    y = sol.y.T
    q, dq, xc = y[:, n : 2 * n], y[:, 2 * n : 3 * n], y[:, 3 * n :]
    u = np.array(
        [
            plant.applied_voltage(y[k, : 3 * n], controller.voltage(tk, xc[k], q[k], dq[k]))
            for k, tk in enumerate(sol.t)
        ]
    ).reshape(len(sol.t), n)
    stats = SolverStats(
        opts.method, opts.rtol, opts.atol, int(sol.nfev), int(sol.njev), int(sol.nlu)
    )
    return Trajectory(
        t=sol.t,
        q=q,
        dq=dq,
        current=y[:, :n],
        voltage=u,
        controller_states=MappingProxyType(dict(controller.named_states(xc))),
        solver=stats,
    )


def output_times(duration: float, output_interval: float) -> FloatArray:
    """Validated output grid 0, Δ, 2Δ, … ≤ duration [s], shape (T,)."""
    duration = scalar("simulation.duration", duration)
    dt = scalar("simulation.output_interval", output_interval)
    if dt > duration:
        raise ParameterError(
            f"simulation.output_interval must not exceed simulation.duration ({duration} s); "
            f"got {dt}"
        )
    return np.asarray(dt * np.arange(int(np.floor(duration / dt * (1 + 1e-12))) + 1.0))


def closed_loop(
    plant: Plant, controller: Controller, budget: int | None = None
) -> Callable[[float, FloatArray], FloatArray]:
    """Right-hand side f(t, y) of the stacked state y = (x, x_c), trusting its inputs.

    ``budget`` caps the number of evaluations (exceeding it raises inside the solver).
    """
    budget = budget if budget is not None else 2**62
    n3 = 3 * plant.n
    n = plant.n
    count = [0]

    def rhs(t: float, y: FloatArray) -> FloatArray:
        count[0] += 1
        if count[0] > budget:
            raise _BudgetExceededError(t)
        x, xc = y[:n3], y[n3:]
        q, dq = x[n : 2 * n], x[2 * n :]
        u = controller.voltage(t, xc, q, dq)
        return np.concatenate((plant._dynamics(x, u), controller.derivative(t, xc, q, dq)))

    return rhs
