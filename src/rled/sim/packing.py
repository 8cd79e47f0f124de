"""Closed loops packed for the compiled kernels: one parameter row of numbers per loop.

A row holds the plant's per-joint rows (:data:`rled.sim.kernels.PLANT_ROWS`: drives,
friction, driver limits), the friction width, the robot's rigid-body coefficients
(:class:`rled.model.rigid_body.FourierDynamics`), the law's block
(:attr:`rled.control.protocol.CompiledLaw.block`) and, for a law with a robot model,
that model's coefficients of the terms it uses on the same term structure (g, each
column of the regressor Y, and M); the integer structure
shared by the loops of a batch goes apart (:data:`rled.sim.kernels.HEADER`).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from rled.control.model_terms import MODEL_TERMS
from rled.control.protocol import CompiledLaw, Controller, LawKernel, compiled_law
from rled.core.errors import ParameterError
from rled.core.validation import FloatArray, IntArray
from rled.model.plant import Plant
from rled.model.rigid_body import FourierDynamics
from rled.sim import kernels


@dataclass(frozen=True, kw_only=True)
class CompiledModel:
    """S closed loops of one law packed for the compiled kernels (built by :meth:`pack`).

    Parameters
    ----------
    params : ndarray, shape (S, p)
        One row per loop (module docstring).
    ints : ndarray, int, shape (r,)
        :data:`rled.sim.kernels.HEADER` and the shared rigid-body term structure.
    n, n_states : int
        Joints and the law's states.
    kernel : LawKernel
        The law's kernels.
    """

    params: FloatArray
    ints: IntArray
    n: int
    n_states: int
    kernel: LawKernel

    @property
    def width(self) -> int:
        """State size of one loop, 3n + n_states."""
        return 3 * self.n + self.n_states

    @classmethod
    def pack(cls, plants: Sequence[Plant], laws: Sequence[CompiledLaw]) -> CompiledModel:
        """Parameter rows from plants and their laws' compiled forms (one kernel, block
        size, state size and n).

        Parameters
        ----------
        plants : sequence of Plant, length S
            The plants.
        laws : sequence of CompiledLaw, length S
            Each plant's law.

        Raises
        ------
        ParameterError
            The loops differ in law, n, block or state size, or in having a gravity model.
        """
        first = laws[0]
        n = plants[0].n

        def shape(law: CompiledLaw) -> tuple[Any, ...]:
            return law.kernel, law.block.size, law.n_states, law.uses

        for p, law in zip(plants, laws, strict=True):
            if p.n != n or shape(law) != shape(first):
                raise ParameterError(
                    "a compiled batch needs one law kernel, block size, state size, model "
                    f"terms and n; got {law.kernel.name} (block {law.block.size}, "
                    f"{law.n_states} states, {law.uses}, n = {p.n}) against "
                    f"{first.kernel.name} (block {first.block.size}, {first.n_states} "
                    f"states, {first.uses}, n = {n})"
                )
        models = [law.model for law in laws if law.model is not None]
        robots = list({id(r): r for r in [p.robot for p in plants] + models}.values())
        row_of = {id(r): k for k, r in enumerate(robots)}
        fd = FourierDynamics.of(robots)
        nk, ng = fd.m_term.size, fd.g_term.size
        flags = sum(1 << MODEL_TERMS.index(u) for u in first.uses)
        regressed = bool({"regressor", "regressor_rate"} & set(first.uses))
        dynamic = bool({"dynamics", "dynamics_rate"} & set(first.uses))
        regressors = {
            id(law.model): fd.regressor_terms(law.model)
            for law in laws
            if law.model is not None and regressed
        }
        cols = next(iter(regressors.values()))[0].shape[0] if regressors else 0
        header = [n, first.n_states, nk, ng, fd.freqs.shape[0], flags, first.block.size, cols]
        ints = np.concatenate(
            (
                np.array(header, dtype=np.int64),
                fd.freqs.ravel(), fd.m_term, fd.m_row, fd.m_col, fd.g_term, fd.g_row,
            )
        ).astype(np.int64)  # fmt: skip
        rows = []
        for p, law in zip(plants, laws, strict=True):
            plant_rows = _plant_rows(p)
            k = row_of[id(p.robot)]
            model: list[Any] = []
            if law.model is not None:
                km = row_of[id(law.model)]
                model = [fd.g_a[km], fd.g_b[km]]
                if regressed:
                    ya, yb = regressors[id(law.model)]
                    model += [ya.ravel(), yb.ravel()]
                if dynamic:
                    model += [fd.m_a[km], fd.m_b[km]]
            rows.append(
                np.concatenate(
                    (
                        np.concatenate([plant_rows[r] for r in kernels.PLANT_ROWS]),
                        [plant_rows["friction_width"]],
                        fd.m_a[k], fd.m_b[k], fd.g_a[k], fd.g_b[k],
                        np.asarray(law.block, dtype=float), *model,
                    )
                )
            )  # fmt: skip
        return cls(
            params=np.ascontiguousarray(rows, dtype=float), ints=ints, n=n,
            n_states=first.n_states, kernel=first.kernel,
        )  # fmt: skip

    @classmethod
    def held(cls, plant: Plant) -> CompiledModel:
        """The plant alone under a voltage held constant (zero-order hold), no law in it
        (:data:`rled.sim.kernels.HELD`): set the last n states to the held voltage before
        each interval.

        Parameters
        ----------
        plant : Plant
            The plant.
        """
        law = CompiledLaw(kernel=kernels.HELD, block=np.zeros(0), n_states=plant.n)
        return cls.pack([plant], [law])


def _plant_rows(p: Plant) -> dict[str, Any]:
    """A plant's rows of :data:`rled.sim.kernels.PLANT_ROWS`, and its friction width."""
    d, fr = p.drives, p.friction
    zero = np.zeros(p.n)
    ilim, vlim = p.limits
    return {
        "resistance": d.resistance,
        "inductance": d.inductance,
        "Kb": d.Kb,
        "Km": d.Km,
        "reflected_inertia": d.reflected_inertia,
        "viscous_friction": zero if fr is None else fr.viscous,
        "coulomb_friction": zero if fr is None else fr.coulomb,
        "friction_ratio": np.ones(p.n) if fr is None else fr.side_ratio(d.gear_ratio),
        "current_limit": ilim,
        "voltage_limit": vlim,
        "friction_width": 1.0 if fr is None else fr.width,
    }


def laws_of(controllers: Sequence[Controller]) -> list[CompiledLaw] | None:
    """Every controller's compiled form, or ``None`` if any has none.

    Parameters
    ----------
    controllers : sequence of Controller
        The laws.
    """
    forms = [compiled_law(c) for c in controllers]
    return None if any(f is None for f in forms) else [f for f in forms if f is not None]
