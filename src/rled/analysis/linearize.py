"""The closed loop linearised at its equilibrium: its slowest decay rate.

Used by the gain search (:mod:`rled.analysis.tune`) as a fast proxy of settling time:
the slowest closed-loop mode of Proposition 1 is about −ε.
"""

from __future__ import annotations

import numpy as np

from rled.analysis.certify.check import reachable_parameters
from rled.control.proposition1 import Proposition1
from rled.core.errors import ParameterError
from rled.core.validation import FloatArray
from rled.model.plant import Plant
from rled.sim.options import SolverOptions
from rled.sim.plan import CompiledPath, Path, plan
from rled.sim.reference import closed_loop


def decay_rate(
    plant: Plant, controller: Proposition1, *, exact: bool = True, any_size: bool = False
) -> float:
    """Slowest non-zero decay rate [1/s] of the closed loop linearised at its equilibrium.

    The equilibrium is q = q_d, q̇ = 0, i = K_m⁻¹ g(q_d), ϑ = 0, θ̂ = θ̄ (the reachable
    parameter point, see :mod:`rled.analysis.certify.check`).  The m − n directions in
    which θ̂ cannot move give zero eigenvalues and are left out.  The Jacobian is the
    exact one of the loop's generated kernels (:mod:`rled.sim.generated`) where they
    apply and ``exact`` asks for it, else central differences of the plant's and the
    regulator's own right-hand side.

    Parameters
    ----------
    plant : Plant
        The nominal plant.
    controller : Proposition1
        The regulator.
    exact : bool
        Use the generated kernels' exact Jacobian where there is one.
    any_size : bool
        Generate them for a loop of any size (``simulation.kernel = "generated"``).
    """
    c = controller
    theta_bar = reachable_parameters(c, plant.theta_star)
    y = np.concatenate(
        (
            plant.robot.gravity(c.q_desired) / plant.drives.Km,
            c.q_desired,
            np.zeros(plant.n),
            np.zeros(plant.n),
            theta_bar,
        )
    )
    eig = np.linalg.eigvals(loop_jacobian(plant, c, y, exact=exact, any_size=any_size))
    eig = eig[np.abs(eig) > 1e-7 * np.abs(eig).max()]
    return float(-eig.real.max())


def loop_jacobian(
    plant: Plant, controller: Proposition1, y: FloatArray, *, exact: bool = True,
    any_size: bool = False,
) -> FloatArray:  # fmt: skip
    """∂f/∂y of the closed loop y = (i, q, q̇, ϑ, θ̂) at y, shape (w, w).

    Parameters
    ----------
    plant : Plant
        The plant.
    controller : Proposition1
        The regulator.
    y : ndarray, shape (w,)
        The loop state.
    exact : bool
        The generated kernels' exact Jacobian where there is one (else differences).
    any_size : bool
        Generate them for a loop of any size.
    """
    if exact:
        options = SolverOptions(kernel="generated" if any_size else "auto")
        try:
            path: Path | None = plan([plant], [controller], options)
        except ParameterError:  # the loop does not trace (a limit): no exact Jacobian
            path = None
        if isinstance(path, CompiledPath) and path.kernel == "generated":
            jac = np.empty((y.size, y.size))
            path.kernels.module.jacobian(np.asarray(y, dtype=float), path.model.params[0], jac)
            return jac
    f = closed_loop(plant, controller)
    jac = np.empty((y.size, y.size))
    for k in range(y.size):
        h = 1e-6 * max(1.0, abs(y[k]))
        e = np.zeros(y.size)
        e[k] = h
        jac[:, k] = (f(0.0, y + e) - f(0.0, y - e)) / (2 * h)
    return jac
