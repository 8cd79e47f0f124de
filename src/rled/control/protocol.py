"""The controller protocols: continuous laws u = k(t, x_c, q, q̇) and sampled regulators.

A continuous controller owns its state x_c (filters, integrators), exposes its
derivative and its voltage output, and knows nothing of the solver: the simulator
stacks the plant state and x_c and calls both on every right-hand-side evaluation.
A controller the compiled path can run says so by giving its compiled form,
``compiled_law()`` (:class:`CompiledController`): a :class:`CompiledLaw`, its parameters
as one block of numbers and the :class:`LawKernel` that reads them (its voltage and
state-rate functions in loop form, which numba compiles into the closed loop's kernels);
others run on the reference path.

A law that also measures the armature currents (a servo drive's current loop, the RLED
laws that need i) says so with ``measures_current = True``; its ``derivative`` and
``voltage`` then take the currents as a keyword, ``i`` (:func:`measures_current`), and
its compiled kernels read the currents from the loop state.

A discrete (sampled-data) regulator has a sample time, keeps its state inside, and is
driven by ``reset()`` and ``step(q, q̇) -> u`` once per sample; the simulator holds u
between samples (zero-order hold).
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any, Protocol, TypeGuard, runtime_checkable

from rled.control.model_terms import MODEL_TERMS
from rled.core.errors import RLEDError
from rled.core.validation import FloatArray

if TYPE_CHECKING:
    from rled.model.robots.protocol import Robot


@dataclass(frozen=True, eq=False)
class LawKernel:
    """A law's compiled kernels: plain functions in loop form (scalars and 1-D arrays,
    loops, arithmetic) that numba compiles into the closed loop and the kernel tracer
    (:mod:`rled.sim.trace`) can run on symbols.

    ``voltage(q, dq, i, xc, lp, model, work, out)`` writes the commanded voltage u, shape
    (n,) [V], and ``rate(q, dq, i, xc, u, lp, model, work, out)`` the rate of the law's
    state, shape (n_states,), for link positions q, rates q̇ and armature currents i (n,),
    the law's state xc (n_states,), its parameter block ``lp`` (:attr:`CompiledLaw.block`),
    the terms of its robot model it uses (:attr:`CompiledLaw.uses`) at (q, q̇), the
    command u and scratch ``work`` (:func:`rled.control.model_terms.law_work_size`).
    ``model`` is the buffer of :mod:`rled.control.model_terms` (ĝ, Y, Ẏ, M̂, Ĉq̇ and the
    rate of the inverse dynamics); a term a law does not use is zeros (p = 0 without the
    regressor).

    Parameters
    ----------
    voltage, rate : callable
        The two functions (module-level functions of an importable module).
    name : str
        ``module:attribute`` where this kernel is found (generated kernel modules import
        it from there).
    helpers : tuple of callable
        Loop-form functions the two call (compiled with them).
    uses : tuple of str
        The model terms the two may read (:attr:`CompiledLaw.uses`); a kernel that
        reads none is compiled without them.
    """

    voltage: Callable[..., None]
    rate: Callable[..., None]
    name: str
    helpers: tuple[Callable[..., Any], ...] = ()
    uses: tuple[str, ...] = ()


@dataclass(frozen=True, kw_only=True, eq=False)
class CompiledLaw:
    """A continuous law in compiled form: its kernel and its numbers.

    Parameters
    ----------
    kernel : LawKernel
        The functions that read :attr:`block`.
    block : ndarray, shape (b,)
        The law's parameters, in the layout its kernel reads.
    n_states : int
        Size of the law's state x_c.
    model : Robot, optional
        The law's model of the robot (its nominal one): the compiled loop evaluates the
        terms of it the law uses and passes them to the kernel.
    uses : tuple of str
        Which, of :data:`rled.control.model_terms.MODEL_TERMS`.
    """

    kernel: LawKernel
    block: FloatArray
    n_states: int
    model: Robot | None = None
    uses: tuple[str, ...] = ()

    def __post_init__(self) -> None:
        known = MODEL_TERMS
        if (any(u not in self.kernel.uses for u in self.uses)
                or (self.model is None) != (not self.uses)):  # fmt: skip
            raise RLEDError(
                f"a compiled law's model terms must be some of its kernel's "
                f"{self.kernel.uses} (of {known}), with a model; got {self.uses!r} with "
                f"{'no ' if self.model is None else ''}model"
            )


@runtime_checkable
class Controller(Protocol):
    """Continuous-time voltage-level feedback law for an n-joint RLED plant."""

    @property
    def n(self) -> int:
        """Number of joints it drives."""
        ...

    @property
    def n_states(self) -> int:
        """Dimension of its own state x_c (0 for a static law)."""
        ...

    def initial_state(self) -> FloatArray:
        """x_c(0), shape (n_states,)."""
        ...

    def derivative(self, t: float, xc: FloatArray, q: FloatArray, dq: FloatArray) -> FloatArray:
        """ẋ_c, shape (n_states,): the rate of the controller's own state.

        Parameters
        ----------
        t : float
            Time [s].
        xc : ndarray, shape (n_states,)
            The controller's own state x_c.
        q, dq : ndarray, shape (n,)
            Link positions [rad] and rates [rad/s].
        """
        ...

    def voltage(self, t: float, xc: FloatArray, q: FloatArray, dq: FloatArray) -> FloatArray:
        """u, shape (n,) [V]: the commanded armature voltages.

        Parameters
        ----------
        t : float
            Time [s].
        xc : ndarray, shape (n_states,)
            The controller's own state x_c.
        q, dq : ndarray, shape (n,)
            Link positions [rad] and rates [rad/s].
        """
        ...

    def named_states(self, xc: FloatArray) -> Mapping[str, FloatArray]:
        """x_c split into named blocks (e.g. ``theta_hat``), each shape (..., k).

        Parameters
        ----------
        xc : ndarray, shape (..., n_states)
            The controller's state (any leading axes, e.g. time).
        """
        ...


@runtime_checkable
class CompiledController(Controller, Protocol):
    """A continuous law the compiled path can run: it gives its compiled form."""

    def compiled_law(self) -> CompiledLaw:
        """The law's kernel and parameter block (:class:`CompiledLaw`)."""
        ...


@runtime_checkable
class DiscreteController(Protocol):
    """A sampled-data regulator: ``reset()``, then ``step(q, q̇) -> u`` every T seconds.

    One that sets ``measures_current = True`` (:func:`measures_current`) also gets the
    measured armature currents, as ``step(q, q̇, i=i)``."""

    @property
    def n(self) -> int:
        """Number of joints it drives."""
        ...

    @property
    def sample_time(self) -> float:
        """T [s]."""
        ...

    def reset(self) -> None:
        """Back to its initial state."""
        ...

    def step(self, q: FloatArray, dq: FloatArray) -> FloatArray:
        """u_k, shape (n,) [V], from the measured q_k [rad] and q̇_k [rad/s]."""
        ...

    def recorded_states(self) -> Mapping[str, FloatArray]:
        """The states to record after a step, by name (e.g. ``theta_hat``, shape (m,))."""
        ...


def compiled_law(controller: Controller | DiscreteController) -> CompiledLaw | None:
    """The compiled form ``controller`` gives, or ``None`` (it runs on SciPy's path).

    Parameters
    ----------
    controller : Controller or DiscreteController
        Any controller.
    """
    # attribute look-ups, not isinstance on the protocols: a runtime protocol check walks
    # every member and cost about 0.3 ms per simulate call (profiled)
    form = getattr(controller, "compiled_law", None)
    return None if form is None or is_discrete(controller) else form()


def measures_current(controller: Controller | DiscreteController) -> bool:
    """Whether ``controller`` feeds back the armature currents: its ``derivative`` and
    ``voltage`` take them as the keyword ``i``, shape (n,) [A].

    Parameters
    ----------
    controller : Controller or DiscreteController
        Any controller.
    """
    return bool(getattr(controller, "measures_current", False))


def measured_current(i: FloatArray | None, law: str) -> FloatArray:
    """``i``, for a law that measures the currents; an :class:`RLEDError` naming ``law``
    where the caller passed none (a path that does not feed currents back).

    Parameters
    ----------
    i : ndarray, shape (n,), optional
        The currents the simulator passed [A].
    law : str
        The law, for the message.
    """
    if i is None:
        raise RLEDError(
            f"{law} measures the armature currents; this simulation path does not pass "
            "them (run it on the reference path, continuous time)"
        )
    return i


def is_discrete(controller: Controller | DiscreteController) -> TypeGuard[DiscreteController]:
    """Whether ``controller`` is a :class:`DiscreteController` (it has a sample time and
    ``step``): the sampled loop runs it.

    Parameters
    ----------
    controller : Controller or DiscreteController
        Any controller.
    """
    return hasattr(controller, "sample_time") and callable(getattr(controller, "step", None))
