"""The one table of ways a simulation stops early, with one message each.

Every path (reference, compiled, batch, sampled) reports a failure through
:func:`failure`, so the same cause reads the same everywhere and carries its
:class:`Failure` kind and time on the raised :class:`~rled.core.errors.SimulationError`.
"""

from __future__ import annotations

import enum

from rled.core.errors import SimulationError
from rled.sim.options import SolverOptions


class Failure(enum.Enum):
    """Why a run stopped before its end."""

    DIVERGED = "diverged"
    BUDGET = "budget exhausted"
    INTEGRATOR = "integrator failed"
    INTERRUPTED = "interrupted"


def failure(
    kind: Failure, *, t: float, path: str, options: SolverOptions, detail: str = ""
) -> SimulationError:
    """The error for a run that stopped with ``kind`` at time ``t``.

    Parameters
    ----------
    kind : Failure
        What stopped it.
    t : float
        Simulated time it stopped at [s] (NaN where the integrator does not say).
    path : str
        The path that ran ("compiled", "reference", "sampled"), named in the message.
    options : SolverOptions
        The run's settings (its limits are quoted).
    detail : str
        The integrator's own message, for ``Failure.INTEGRATOR``.
    """
    at = "" if t != t else f" at t = {t:.4g} s"  # NaN: time unknown
    messages = {
        Failure.DIVERGED: (
            f"the closed loop diverged{at} (a state exceeded {options.divergence_limit:g}; "
            f"{path} path); check the gains with the design conditions (rled check), or, for "
            "a sampled regulator, try a shorter controller.sample_time"
        ),
        Failure.BUDGET: (
            f"the solver used up simulation.max_evaluations = {options.max_evaluations} "
            f"right-hand-side evaluations{at.replace(' at', ' by')} ({path} path); loosen "
            "simulation.rtol/atol or raise simulation.max_evaluations"
        ),
        Failure.INTEGRATOR: f"the solver failed{at} ({path} path): {detail}",
        Failure.INTERRUPTED: f"the simulation was interrupted{at} ({path} path)",
    }
    return SimulationError(messages[kind], kind=kind, t=t)
