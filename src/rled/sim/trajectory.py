"""Simulation results: the immutable :class:`Trajectory` of one run and :class:`Batch` of many.

Every array of a result is read-only (``flags.writeable`` is False): a result is a
record of what was simulated, not a buffer to edit.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from types import MappingProxyType

import numpy as np

from rled.core.errors import SimulationError
from rled.core.validation import FloatArray, IntArray
from rled.sim.peaks import Peaks


def _read_only(arr: FloatArray) -> FloatArray:
    """A read-only view of ``arr`` (the caller's array keeps its own flags)."""
    view = np.asarray(arr).view()
    view.setflags(write=False)
    return view


def _freeze(record: Trajectory | Batch) -> None:
    """Make a result's arrays and its state mapping read-only, in place."""
    for key in ("t", "q", "dq", "current", "voltage"):
        object.__setattr__(record, key, _read_only(getattr(record, key)))
    states = {k: _read_only(v) for k, v in record.controller_states.items()}
    object.__setattr__(record, "controller_states", MappingProxyType(states))


@dataclass(frozen=True, kw_only=True)
class HeldMethod:
    """What integrates a sampled loop's plant between samples (:class:`SolverStats`'s
    ``integrator``, ``kernel``, ``held`` and, in words, ``text``)."""

    integrator: str
    kernel: str
    held: str
    text: str


@dataclass(frozen=True, kw_only=True)
class SolverStats:
    """What the solver did.

    Parameters
    ----------
    solver : {"compiled", "reference", "sampled"}
        The path that actually ran (:func:`rled.simulate` chooses it).
    integrator : str
        The integrator that ran ("RODAS5P", "RODAS", "LSODA", "Radau", ...; for the
        sampled path,
        the one that integrated the held plant); "" for a batch with no run.
    kernel : {"generated", "generic", ""}
        The Rosenbrock method's kernel set: generated for the loop's structure, or the
        generic loop kernels; "" where no Rosenbrock method ran.
    held : {"whole", "compiled", "reference", ""}
        How the sampled path ran: the regulator's loop compiled whole with the held
        plant (numba); a Python loop over the compiled held plant; or over the plant's
        Python right-hand side (``odeint``); "" on the continuous paths.
    method : str
        All of it in words, for people ("LSODA (odeint, compiled)", "Radau", ...):
        read :attr:`integrator` and :attr:`kernel` in code, not this text.
    rtol, atol : float
        Its tolerances.
    nfev, njev, nlu : int
        Right-hand-side and Jacobian evaluations, LU decompositions (0 where not counted).
    nlu_structured : int
        Of those, the ones made by the structured LU of the loop's generated kernels
        (:mod:`rled.sim.elimination`); the rest by dense LU with partial pivoting.
    """

    solver: str
    integrator: str
    kernel: str
    held: str
    method: str
    rtol: float
    atol: float
    nfev: int
    njev: int = 0
    nlu: int = 0
    nlu_structured: int = 0


@dataclass(frozen=True, kw_only=True)
class Trajectory:
    """A closed-loop run sampled on a uniform grid (read-only arrays).

    Parameters
    ----------
    t : ndarray, shape (T,)
        Sample times [s].
    q, dq : ndarray, shape (T, n)
        Link positions [rad] and rates [rad/s].
    current : ndarray, shape (T, n)
        Armature currents i [A].
    voltage : ndarray, shape (T, n)
        Armature voltages u [V] the drivers apply (the controller's command after any
        voltage or current limit of the plant).
    controller_states : Mapping[str, ndarray]
        The controller's named state blocks, each shape (T, k) (for Proposition 1:
        ``vartheta`` and ``theta_hat``).
    stats : SolverStats
        How the run was computed, and on which path.
    peaks : Peaks, optional
        The true peaks of |u| and |i| between the samples (:mod:`rled.sim.peaks`);
        ``None`` for a hand-made record (metrics then read the samples).
    energy : ndarray, shape (n,), optional
        The electrical energy ∫ u_j i_j dt of the simulated signal [J], integrated on
        the path's own solution between the samples (each path says how); ``None`` for
        a hand-made record (metrics then use the trapezoidal rule on the samples).
    """

    t: FloatArray
    q: FloatArray
    dq: FloatArray
    current: FloatArray
    voltage: FloatArray
    controller_states: Mapping[str, FloatArray]
    stats: SolverStats
    peaks: Peaks | None = None
    energy: FloatArray | None = None

    def __post_init__(self) -> None:
        _freeze(self)
        if self.energy is not None:
            object.__setattr__(self, "energy", _read_only(self.energy))

    @property
    def n(self) -> int:
        """Number of joints."""
        return int(self.q.shape[1])


@dataclass(frozen=True, kw_only=True)
class Batch:
    """S runs on one time grid (from :func:`rled.sim.api.simulate_many`), read-only arrays.

    Parameters
    ----------
    t : ndarray, shape (T,)
        Sample times [s].
    q, dq, current, voltage : ndarray, shape (S, T, n)
        As in :class:`Trajectory`, per run; a failed run holds its last good state (or
        zeros where its path keeps none).
    controller_states : Mapping[str, ndarray]
        Named controller states, each shape (S, T, k).
    errors : tuple of (SimulationError or None), length S
        What stopped each run, or ``None``.
    stats : SolverStats
        The solver's work (shared by the runs of one compiled batch).
    peaks : tuple of (Peaks or None), length S
        Each run's true peaks (``None`` for a failed run).
    energy : ndarray, shape (S, n)
        Each run's electrical energy ∫ u_j i_j dt of the simulated signal [J] (as in
        :class:`Trajectory`; NaN for a failed run).
    """

    t: FloatArray
    q: FloatArray
    dq: FloatArray
    current: FloatArray
    voltage: FloatArray
    controller_states: Mapping[str, FloatArray]
    errors: tuple[SimulationError | None, ...]
    stats: SolverStats
    peaks: tuple[Peaks | None, ...]
    energy: FloatArray

    def __post_init__(self) -> None:
        _freeze(self)
        object.__setattr__(self, "energy", _read_only(self.energy))

    @classmethod
    def of(
        cls, runs: Sequence[Trajectory | SimulationError], t: FloatArray, n: int, path: str
    ) -> Batch:
        """Runs of one grid ``t`` stacked into a :class:`Batch` (a failed run reads as zeros;
        with every run failed there are no controller states and no work counts).

        Parameters
        ----------
        runs : list of Trajectory or SimulationError
            Each loop's run or the error that stopped it.
        t : ndarray, shape (T,)
            The output grid [s].
        n : int
            Joints.
        path : str
            The path's name, for the stats of a batch where every run failed.
        """
        errors = tuple(r if isinstance(r, SimulationError) else None for r in runs)
        done = [r for r in runs if isinstance(r, Trajectory)]
        ref = done[0] if done else None
        if ref is not None:
            t = ref.t

        def stacked(get: Callable[[Trajectory], FloatArray]) -> FloatArray:
            shape = get(ref).shape if ref is not None else (t.size, n)
            return np.stack(
                [get(r) if isinstance(r, Trajectory) else np.zeros(shape) for r in runs]
            )

        stats = (
            ref.stats
            if ref is not None
            else SolverStats(
                solver=path,
                integrator="",
                kernel="",
                held="",
                method="",
                rtol=0.0,
                atol=0.0,
                nfev=0,
            )
        )
        return cls(
            t=t,
            q=stacked(lambda r: r.q),
            dq=stacked(lambda r: r.dq),
            current=stacked(lambda r: r.current),
            voltage=stacked(lambda r: r.voltage),
            controller_states={
                k: stacked(lambda r, k=k: r.controller_states[k])  # type: ignore[misc]
                for k in (ref.controller_states if ref is not None else {})
            },
            errors=errors,
            stats=stats,
            peaks=tuple(r.peaks if isinstance(r, Trajectory) else None for r in runs),
            energy=np.array(
                [r.energy if isinstance(r, Trajectory) and r.energy is not None
                 else np.full(n, np.nan) for r in runs]
            ).reshape(len(runs), n),
        )  # fmt: skip

    @property
    def size(self) -> int:
        """Number of runs S."""
        return len(self.errors)

    def trajectory(self, s: int) -> Trajectory:
        """Run s as a :class:`Trajectory`.

        Parameters
        ----------
        s : int
            Index of the run, 0 ≤ s < S.
        """
        return Trajectory(
            t=self.t,
            q=self.q[s],
            dq=self.dq[s],
            current=self.current[s],
            voltage=self.voltage[s],
            controller_states={k: v[s] for k, v in self.controller_states.items()},
            stats=self.stats,
            peaks=self.peaks[s],
            energy=None if np.isnan(self.energy[s]).any() else self.energy[s],
        )

    def peak_arrays(self) -> tuple[FloatArray, FloatArray]:
        """True peak |u| and |i| of every run, each shape (S, n) (NaN for a failed run)."""
        return peak_arrays(self.peaks, self.q.shape[2])

    def outcomes(self) -> list[Trajectory | SimulationError]:
        """Each run's trajectory, or the error that stopped it."""
        return [e if e is not None else self.trajectory(s) for s, e in enumerate(self.errors)]


@dataclass(frozen=True, kw_only=True)
class Summaries:
    """S runs on one time grid reduced to their set-point metrics as they ran (from
    :func:`rled.sim.api.summarise_many`), read-only arrays.

    Parameters
    ----------
    rows : ndarray, shape (S, 6, n)
        Each run's metrics (:data:`rled.sim.metrics_kernel.FIELDS`: final error [rad],
        settling time [s], largest sampled |u| [V] and |i| [A], overshoot [%], and the
        energy of the simulated signal [J]); a failed run's rows are of what it
        reached (its energy, on a path that kept none, the samples' trapezoid).
    peak_voltage, peak_current : ndarray, shape (S, n)
        True peak |u| [V] and |i| [A] between the samples (NaN for a failed run).
    peaks_unresolved : ndarray of int, shape (S,)
        Each run's output intervals whose peaks could not be refined
        (:attr:`rled.sim.peaks.Peaks.unresolved`): there its peaks are lower bounds.  0
        on the Rosenbrock path, whose observer resolves every peak on its own steps.
    errors : tuple of (SimulationError or None), length S
        What stopped each run, or ``None``.
    stats : SolverStats
        The solver's work.
    """

    rows: FloatArray
    peak_voltage: FloatArray
    peak_current: FloatArray
    peaks_unresolved: IntArray
    errors: tuple[SimulationError | None, ...]
    stats: SolverStats

    def __post_init__(self) -> None:
        for key in ("rows", "peak_voltage", "peak_current", "peaks_unresolved"):
            object.__setattr__(self, key, _read_only(getattr(self, key)))


def peak_arrays(peaks: Sequence[Peaks | None], n: int) -> tuple[FloatArray, FloatArray]:
    """True peak |u| and |i| of S runs, each shape (S, n) (NaN for a run without peaks).

    Parameters
    ----------
    peaks : sequence of (Peaks or None), length S
        Each run's peaks.
    n : int
        Joints.
    """
    nan = np.full(n, np.nan)
    u = np.array([nan if p is None else p.voltage for p in peaks])
    i = np.array([nan if p is None else p.current for p in peaks])
    return u.reshape(len(peaks), n), i.reshape(len(peaks), n)
