"""Integrator settings and the output grid, shared by every simulation path."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from rled.core.errors import ParameterError
from rled.core.validation import FloatArray, positive_integer, scalar
from rled.sim.tableaus import TABLEAUS

#: ``scipy.integrate.solve_ivp`` methods of the reference path: all handle stiff problems.
METHODS = ("Radau", "BDF", "LSODA")
#: The compiled path's Rosenbrock methods in numba (:mod:`rled.sim.rosenbrock`, their
#: coefficients :mod:`rled.sim.tableaus`): RODAS5P (Steinebach 2023, order 5(4), the
#: default) and RODAS (Hairer-Wanner 1996, order 4(3)).
ROSENBROCK = tuple(TABLEAUS)
#: Integrators of the compiled path: the Rosenbrock methods and ODEPACK's LSODA through
#: ``odeint``.
COMPILED_METHODS = (*ROSENBROCK, "LSODA")

#: The Rosenbrock methods' model kernels: generated per loop structure
#: (:mod:`rled.sim.generated`) or the generic ones (:mod:`rled.sim.kernels`, with a
#: forward-difference Jacobian).
KERNELS = ("auto", "generated", "generic")
#: Simulation paths (``simulation.solver``, ``--solver``).
SOLVERS = ("compiled", "reference")


#: Loosest relative tolerance accepted (rtol 0.9 reported 20.6 s of settling for 16.5 s).
MAX_RTOL = 1e-2


@dataclass(frozen=True, kw_only=True)
class SolverOptions:
    """Which path integrates the loop, and how (the "solver object" of :func:`rled.simulate`).

    Parameters
    ----------
    solver : {"compiled", "reference"}, optional
        The compiled path (:mod:`rled.sim.compiled`: numba kernels under a Rosenbrock
        method or LSODA) or the plain SciPy one (:mod:`rled.sim.reference`, the cross-check).  A
        controller without a compiled form (no ``compiled_law()``: Tarn's law,
        backstepping, the Lyapunov wrapper) runs on the reference path
        either way, and the trajectory's ``stats.solver`` says which path ran.
        Default: "compiled", or "reference" when ``method`` is one of the reference path's only.
    method : {"RODAS5P", "RODAS", "LSODA", "Radau", "BDF"}, optional
        The integrator.  Compiled path: "RODAS5P" (Steinebach's Rodas5P, order 5(4)),
        "RODAS" (Hairer-Wanner's, order 4(3)) or "LSODA" (default: RODAS5P where the
        loop's generated kernels apply, else LSODA, :attr:`compiled_method`); reference path
        (``scipy.integrate.solve_ivp``): "LSODA" (default), "Radau" or "BDF".  A method
        the chosen path does not have is refused; ``None`` (default) is each path's
        default (:attr:`compiled_method`, :attr:`reference_method`).
    rtol, atol : float
        Relative and absolute tolerances (> 0; rtol at most :data:`MAX_RTOL`).
    max_evaluations : int
        Budget of right-hand-side evaluations; exceeding it raises
        :class:`~rled.core.errors.SimulationError` instead of running on for ever.
    divergence_limit : float
        A state component larger than this in magnitude stops the run with
        :class:`~rled.core.errors.SimulationError` (the closed loop diverged).
    kernel : {"auto", "generated", "generic"}
        The Rosenbrock methods' model kernels.  "generated": straight-line code with its
        exact Jacobian, generated for the loop's structure and compiled once (a loop the
        trace cannot specialise keeps the generic ones); a large loop such as the UR5's compiles for
        about a minute, once.  "auto" (default): the generated kernels where the trace
        is at most :data:`rled.sim.generated.MAX_NODES` nodes (compiled in seconds),
        else the generic ones.  "generic": the generic kernels with a forward-difference
        Jacobian.  ``stats.method`` says which ran.
    prefix : str
        Name used in error messages ("simulation.").
    """

    solver: str | None = None
    method: str | None = None
    rtol: float = 1e-8
    atol: float = 1e-10
    max_evaluations: int = 2_000_000
    divergence_limit: float = 1e6
    kernel: str = "auto"
    prefix: str = "simulation."

    def __post_init__(self) -> None:
        p = self.prefix
        every = COMPILED_METHODS + tuple(m for m in METHODS if m not in COMPILED_METHODS)
        if self.method is not None and (
            not isinstance(self.method, str) or self.method not in every
        ):
            raise ParameterError(
                f"{p}method must be one of {', '.join(every)}; got {self.method!r}"
            )
        if self.solver is None:
            compiled = self.method is None or self.method in COMPILED_METHODS
            object.__setattr__(self, "solver", "compiled" if compiled else "reference")
        if not isinstance(self.solver, str) or self.solver not in SOLVERS:
            raise ParameterError(
                f"{p}solver must be one of {', '.join(SOLVERS)}; got {self.solver!r}"
            )
        methods = COMPILED_METHODS if self.solver == "compiled" else METHODS
        if self.method is not None and self.method not in methods:
            raise ParameterError(
                f"{p}method = {self.method!r} is not a method of the {self.solver} path "
                f"({', '.join(methods)}); set {p}solver = "
                f"'{'reference' if self.solver == 'compiled' else 'compiled'}'"
            )
        if not isinstance(self.kernel, str) or self.kernel not in KERNELS:
            raise ParameterError(
                f"{p}kernel must be one of {', '.join(KERNELS)}; got {self.kernel!r}"
            )
        if self.kernel != "auto" and self.solver == "reference":
            raise ParameterError(
                f"{p}kernel = {self.kernel!r} names the compiled path's kernels, which the "
                f"reference path does not run; drop {p}kernel or set {p}solver = 'compiled'"
            )
        if self.kernel == "generated" and self.method == "LSODA":
            raise ParameterError(
                f"{p}kernel = 'generated' names the Rosenbrock methods' generated kernels, "
                f"which LSODA does not run; drop {p}kernel or set {p}method = 'RODAS5P'"
            )
        object.__setattr__(self, "rtol", scalar(p + "rtol", self.rtol))
        if self.rtol > MAX_RTOL:
            raise ParameterError(
                f"{p}rtol must be at most {MAX_RTOL:g} (a relative error per step of 1 %; "
                f"above it settling times and peaks mean nothing); got {self.rtol!r}"
            )
        object.__setattr__(self, "atol", scalar(p + "atol", self.atol))
        object.__setattr__(
            self, "divergence_limit", scalar(p + "divergence_limit", self.divergence_limit)
        )
        positive_integer(p + "max_evaluations", self.max_evaluations)

    @property
    def compiled_method(self) -> str | None:
        """The method the compiled path runs, or ``None`` when none was named: then each
        loop runs RODAS5P where its generated kernels apply (faster than LSODA at every
        tolerance measured, and more accurate per tolerance: docs/reference/benchmarks.md),
        else LSODA (:func:`rled.sim.rodas.resolved_method`)."""
        return None if self.method is None else str(self.method)

    @property
    def reference_method(self) -> str:
        """The method the reference path runs: ``method``, or LSODA when none was named
        or it is compiled-only (a law without a compiled form falls back to the
        reference path)."""
        return str(self.method) if self.method in METHODS else "LSODA"

    @property
    def path(self) -> str:
        """The requested path, "compiled" or "reference" (``solver``, resolved)."""
        return str(self.solver)


def solver_options(solver: str | SolverOptions) -> SolverOptions:
    """``solver`` of :func:`rled.simulate` as options: a path name gets default tolerances.

    Parameters
    ----------
    solver : {"compiled", "reference"} or SolverOptions
        A path name, or the options themselves.
    """
    if isinstance(solver, SolverOptions):
        return solver
    if not isinstance(solver, str) or solver not in SOLVERS:
        raise ParameterError(
            f"solver must be one of {', '.join(SOLVERS)} or a SolverOptions; got {solver!r}"
        )
    return SolverOptions(solver=solver)


#: Most output samples a run may ask for (each sample holds 4n + m numbers and more).
MAX_SAMPLES = 10_000_000


def check_output_size(
    duration: float,
    output_interval: float,
    *,
    names: tuple[str, str] = ("simulation.duration", "simulation.output_interval"),
) -> None:
    """Refuse, before anything is allocated, a run whose output would not fit.

    Parameters
    ----------
    duration, output_interval : float
        Simulated time and output sampling [s].
    names : (str, str)
        The keys or flags that set them, for the message.
    """
    samples = duration / output_interval + 1
    if samples > MAX_SAMPLES:
        raise ParameterError(
            f"{names[0]} / {names[1]} = {duration:g} / "
            f"{output_interval:g} s asks for {samples:.3g} output samples (at least "
            f"{samples * 8 * 4 / 1e9:.3g} GB for q, dq, i and u of one joint); at most "
            f"{MAX_SAMPLES:g}: raise {names[1]}"
        )


def output_times(duration: float, output_interval: float) -> FloatArray:
    """Validated output grid 0, Δ, 2Δ, … ≤ duration [s], shape (T,).

    Parameters
    ----------
    duration : float
        Simulated time [s], > 0.
    output_interval : float
        Grid step Δ [s], 0 < Δ ≤ duration.
    """
    duration = scalar("simulation.duration", duration)
    dt = scalar("simulation.output_interval", output_interval)
    if dt > duration:
        raise ParameterError(
            f"simulation.output_interval must not exceed simulation.duration ({duration} s); "
            f"got {dt}"
        )
    check_output_size(duration, dt)
    return np.asarray(dt * np.arange(int(np.floor(duration / dt * (1 + 1e-12))) + 1.0))
