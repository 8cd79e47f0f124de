"""Reference closed-loop simulation with SciPy's stiff integrators (the cross-check).

The closed loop of Section 4 has modes from about −0.2 to −186 and −101 ± 555j 1/s:
explicit methods are held to tiny steps by stability, so only implicit or
stiffness-switching methods are offered (``Radau``, ``BDF``, ``LSODA`` of
``scipy.integrate.solve_ivp``).  The right-hand side is the plant's own
(:meth:`rled.model.plant.Plant.dynamics`, the kernels the compiled path compiles) and
the controller's; :func:`rled.simulate` is the public entry point.

The peaks of |u| and |i| and the electrical energy ∫ u_j i_j dt are those of the
solver's own dense output between its steps (:mod:`rled.sim.peaks`; the energy by
Gauss–Legendre quadrature on every step, :func:`step_energy`), not of the samples.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
from scipy.integrate import solve_ivp

from rled.control.protocol import Controller, measures_current
from rled.core.interrupts import check as check_interrupt
from rled.core.validation import FloatArray, vector
from rled.model.plant import Plant
from rled.sim.failures import Failure, failure
from rled.sim.options import SolverOptions, output_times
from rled.sim.peaks import true_peaks
from rled.sim.trajectory import SolverStats, Trajectory

#: Gauss–Legendre nodes per solver step of the energy's quadrature (exact for a
#: polynomial power of degree 5 on the step; Radau's dense output is a cubic).
ENERGY_NODES = 3


class _BudgetExceededError(Exception):
    def __init__(self, t: float) -> None:
        self.t = t


def simulate_reference(
    plant: Plant,
    controller: Controller,
    x0: FloatArray,
    *,
    duration: float,
    output_interval: float,
    options: SolverOptions,
) -> Trajectory:
    """Simulate the closed loop eq. (1)-(2) with ``controller`` from ``x0`` on SciPy.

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
    options : SolverOptions
        Integrator settings (method, tolerances, budget, divergence limit).

    Returns
    -------
    Trajectory
        Samples at 0, Δ, 2Δ, … ≤ duration.

    Raises
    ------
    SimulationError
        The solver failed, the state diverged, or the evaluation budget ran out.
    """
    opts = options
    n = plant.n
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
            method=opts.reference_method,
            t_eval=t_eval,
            rtol=opts.rtol,
            atol=opts.atol,
            events=diverged,
            dense_output=True,
        )
    except _BudgetExceededError as exc:
        raise failure(Failure.BUDGET, t=exc.t, path="reference", options=opts) from None
    check_interrupt()
    if sol.status == 1:
        raise failure(Failure.DIVERGED, t=float(sol.t_events[0][0]), path="reference", options=opts)
    if sol.status != 0 or not np.all(np.isfinite(sol.y)):
        t_fail = float(sol.t[-1]) if sol.t.size else float("nan")
        raise failure(
            Failure.INTEGRATOR, t=t_fail, path="reference", options=opts,
            detail=f"{opts.reference_method}: {sol.message}",
        )  # fmt: skip
    y = sol.y.T
    q, dq, xc = y[:, n : 2 * n], y[:, 2 * n : 3 * n], y[:, 3 * n :]
    u = _applied(plant, controller, sol.t, y)

    def segment(k: int, ta: float, tb: float, count: int) -> tuple[FloatArray, ...]:
        times = np.linspace(ta, tb, count)
        states = sol.sol(times).T  # the solver's own dense output between its steps
        return times, np.abs(_applied(plant, controller, times, states)), np.abs(states[:, :n])

    peaks = true_peaks(sol.t, u, y[:, :n], segment)  # type: ignore[arg-type]
    energy = step_energy(sol.sol.ts, sol.sol, lambda t, x: _applied(plant, controller, t, x), n)
    stats = SolverStats(
        solver="reference", integrator=opts.reference_method, kernel="", held="",
        method=opts.reference_method, rtol=opts.rtol, atol=opts.atol,
        nfev=int(sol.nfev), njev=int(sol.njev), nlu=int(sol.nlu),
    )  # fmt: skip
    return Trajectory(
        t=sol.t,
        q=q,
        dq=dq,
        current=y[:, :n],
        voltage=u,
        controller_states=dict(controller.named_states(xc)),
        stats=stats,
        peaks=peaks,
        energy=energy,
    )


def step_energy(
    steps: FloatArray,
    dense: Callable[[FloatArray], FloatArray],
    applied: Callable[[FloatArray, FloatArray], FloatArray],
    n: int,
) -> FloatArray:
    """∫ u_j i_j dt over a solver's steps, by :data:`ENERGY_NODES`-point Gauss–Legendre
    quadrature on each step of its dense output [J], shape (n,).

    Parameters
    ----------
    steps : ndarray, shape (K + 1,)
        The solver's step boundaries [s], increasing.
    dense : callable
        ``dense(times)`` -> states (w, len(times)), the solver's dense output.
    applied : callable
        ``applied(times, states)`` -> the applied voltages (len(times), n), states
        (len(times), w) whose first n are the currents.
    n : int
        Joints.
    """
    nodes, weights = np.polynomial.legendre.leggauss(ENERGY_NODES)
    h = np.diff(steps)
    times = (steps[:-1, None] + 0.5 * h[:, None] * (nodes[None] + 1.0)).ravel()
    if times.size == 0:
        return np.zeros(n)
    states = dense(times).T
    power = (applied(times, states) * states[:, :n]).reshape(h.size, ENERGY_NODES, n)
    return np.asarray(np.einsum("k,s,skj->j", weights, 0.5 * h, power))


def _applied(plant: Plant, controller: Controller, t: FloatArray, y: FloatArray) -> FloatArray:
    """The voltages the drivers apply at the stacked states y (T, 3n + k), shape (T, n)."""
    n = plant.n
    i, q, dq, xc = y[:, :n], y[:, n : 2 * n], y[:, 2 * n : 3 * n], y[:, 3 * n :]
    extra = measures_current(controller)
    return np.array(
        [
            plant.applied_voltage(
                y[k, : 3 * n],
                controller.voltage(tk, xc[k], q[k], dq[k], **({"i": i[k]} if extra else {})),
            )
            for k, tk in enumerate(t)
        ]
    ).reshape(len(t), n)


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
    extra = measures_current(controller)  # the law reads the currents too

    def rhs(t: float, y: FloatArray) -> FloatArray:
        count[0] += 1
        if count[0] > budget:
            raise _BudgetExceededError(t)
        x, xc = y[:n3], y[n3:]
        q, dq = x[n : 2 * n], x[2 * n :]
        kw = {"i": x[:n]} if extra else {}
        u = controller.voltage(t, xc, q, dq, **kw)
        return np.concatenate((plant._dynamics(x, u), controller.derivative(t, xc, q, dq, **kw)))

    return rhs
