"""What the computed certificate proved, and the limits it answers to: the record of
:mod:`rled.analysis.certify.computed` (its module docstring has the method; step 4 is
the scope read here)."""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np

from rled.core.validation import FloatArray

if TYPE_CHECKING:
    from rled.model.plant import Plant


@dataclass(frozen=True, kw_only=True)
class ComputedCertificate:
    """The computed certificate of one gain set over one box
    (:mod:`rled.analysis.certify.computed`).

    Parameters
    ----------
    holds : bool
        Whether V̇ ≤ −2αV was proved on the whole set, for every plant.
    alpha : float
        The rate α [1/s] proved (the design's, where nothing was).
    P : ndarray, shape (5n, 5n)
        V = zᵀPz, z = x / scale.
    scale : ndarray, shape (5n,)
        The state scaling s (units of ĩ [A], q̃ [rad], q̇ [rad/s], ϑ [rad], w̃ [V]).
    level : float
        c: the set {V ≤ c} holds every plant's initial state.
    q_range : ndarray, shape (n, 2)
        The box of q the set lies in [rad].
    settling_bound : float
        T [s]: every plant of the box inside its band from T on (inf where not proved).
    band : ndarray, shape (n,)
        The bands b_j [rad].
    voltage_bound : ndarray, shape (n,)
        The largest |u_j| on the set, over the box [V] (NaN: no set).
    supply : ndarray, shape (n,)
        Each joint's supply the voltage bound is held against [V]: the lower of the
        ``umax`` asked and ``motors.voltage_limit`` (inf: none).
    current_bound : ndarray, shape (n,)
        The largest |i_j| on the set, over the box [A] (NaN: no set).
    current_limit : ndarray, shape (n,)
        ``motors.current_limit`` [A] (inf: none).
    sample_time : float or None
        The scenario's ``controller.sample_time`` [s] (None: continuous time).
    cells : int
        Boxes of (q, θ) the branch and bound tested.
    failure : str
        Where the proof gave out (empty when it holds).
    design_alpha : float
        The α the convex step reached on its samples [1/s].
    sample_time_bound : float
        T* [s]: the voltage held over any T < T* keeps every plant stable from the set
        (:mod:`rled.analysis.certify.emulation`); 0 where nothing was proved.
    sampling : tuple of float
        (β, h, ℓ), what T* rests on: V̇ ≤ −2αV + 2β√V|e|, |ė| ≤ h√V + ℓ|e| (NaN: none).
    """

    holds: bool
    alpha: float
    P: FloatArray
    scale: FloatArray
    level: float
    q_range: FloatArray
    settling_bound: float
    band: FloatArray
    voltage_bound: FloatArray
    supply: FloatArray
    current_bound: FloatArray
    current_limit: FloatArray
    sample_time: float | None
    cells: int
    failure: str
    design_alpha: float
    sample_time_bound: float
    sampling: tuple[float, float, float]

    @property
    def within_limits(self) -> bool | None:
        """Whether the set keeps every plant within every joint's supply and current
        limit, so that no limiter acts (None: the scenario has no limit)."""
        if not (np.isfinite(self.supply).any() or np.isfinite(self.current_limit).any()):
            return None
        return bool(
            np.all(self.voltage_bound <= self.supply)
            and np.all(self.current_bound < self.current_limit)
        )

    @property
    def scope(self) -> tuple[str, ...]:
        """What the scenario runs that the certificate does not cover, one line each
        (step 4 of :mod:`rled.analysis.certify.computed`): a joint whose set reaches its
        supply or its current limit (NaN bounds, where nothing was proved, are not
        compared), a sample time.  Empty where it covers the scenario's loop."""
        out = []
        for j in range(self.supply.size):
            if self.voltage_bound[j] > self.supply[j]:
                out.append(
                    f"joint {j + 1}: |u| reaches {self.voltage_bound[j]:.4g} V on the set, "
                    f"beyond its supply {self.supply[j]:.4g} V: the voltage limiter may act"
                )
            if self.current_bound[j] >= self.current_limit[j]:  # it acts at |i| = limit
                out.append(
                    f"joint {j + 1}: |i| reaches {self.current_bound[j]:.4g} A on the set, "
                    f"beyond motors.current_limit = {self.current_limit[j]:.4g} A: the "
                    "current limiter may act"
                )
        if self.sample_time is not None:
            t, star = self.sample_time, self.sample_time_bound
            where = f"T* = {star:.3g} s is below T" if star <= t else f"T < T* = {star:.3g} s"
            out.append(
                f"the scenario samples at T = {t:g} s, and this certificate is for the "
                f"continuous loop ({where}, but T* covers a held voltage with the law's "
                "states integrated exactly, not the Tustin recursion that runs)"
            )
        return tuple(out)

    @property
    def certified(self) -> bool:
        """The verdict: V̇ ≤ −2αV proved on the set, and nothing the scenario runs outside
        the certificate (:attr:`scope` empty: no limiter acts, continuous time)."""
        return self.holds and not self.scope

    def as_dict(self) -> dict[str, Any]:
        """A report of plain values, arrays as lists (inf and NaN kept: the command line
        prints them as null, :func:`rled.io.files.json_ready`)."""
        beta, h, ell = self.sampling
        return {
            "certificate": "computed",
            "certified": self.certified,
            "holds": self.holds,
            "alpha": self.alpha,
            "design_alpha": self.design_alpha,
            "level": self.level,
            "settling_bound": self.settling_bound,
            "band": self.band.tolist(),
            "q_range": self.q_range.tolist(),
            "voltage_bound": self.voltage_bound.tolist(),
            "supply": self.supply.tolist(),
            "current_bound": self.current_bound.tolist(),
            "current_limit": self.current_limit.tolist(),
            "within_limits": self.within_limits,
            "sample_time": self.sample_time,
            "scope": list(self.scope),
            "cells": self.cells,
            "failure": self.failure,
            "sample_time_bound": self.sample_time_bound,
            "sampling": {"beta": beta, "h": h, "ell": ell},
            "scale": self.scale.tolist(),
            "P": self.P.tolist(),
        }


@dataclass(frozen=True)
class Limits:
    """What a certificate's set is held against, per joint (step 4 of
    :mod:`rled.analysis.certify.computed`).

    Parameters
    ----------
    supply : ndarray, shape (n,)
        The supply [V] (inf: none).
    current : ndarray, shape (n,)
        The current limit [A] (inf: none).
    sample_time : float or None
        The scenario's sample time [s] (None: continuous time).
    """

    supply: FloatArray
    current: FloatArray
    sample_time: float | None

    def beyond_at_target(self, i_star: FloatArray, w_star: FloatArray) -> str:
        """Where a plant of the box needs more than a joint's limit to hold q_d (its
        limiter then acts at the target, and no set around it is free of it): why, else
        ''.

        Parameters
        ----------
        i_star, w_star : ndarray, shape (n,)
            Upper bounds of |i*| = |K_m⁻¹g(q_d)| [A] and |w*| = |R i*| [V] over the box.
        """
        for j in range(i_star.size):
            if i_star[j] > self.current[j]:
                return (
                    f"joint {j + 1} needs up to {i_star[j]:.4g} A (g(q_d)/K_m) on the box to "
                    f"hold q_d, beyond motors.current_limit = {self.current[j]:.4g} A: the "
                    "limiter acts at the target"
                )
            if w_star[j] > self.supply[j]:
                return (
                    f"joint {j + 1} needs up to {w_star[j]:.4g} V (R g(q_d)/K_m) on the box "
                    f"to hold q_d, beyond its supply {self.supply[j]:.4g} V: the limiter acts "
                    "at the target"
                )
        return ""


def limits_of(plant: Plant, umax: float | None, sample_time: float | None) -> Limits:
    """The limits a certificate on ``plant`` answers to: each joint's supply the lower of
    ``umax`` and ``motors.voltage_limit``, ``motors.current_limit``, the sample time."""
    current, voltage = plant.limits
    supply = voltage if umax is None else np.minimum(voltage, umax)
    return Limits(np.asarray(supply, dtype=float), np.asarray(current, dtype=float), sample_time)


def unproved(
    n: int, scale: FloatArray, band: FloatArray, limits: Limits, design: float, failure: str
) -> ComputedCertificate:
    """The record of a certificate that proved nothing, saying why.

    Parameters
    ----------
    n : int
        Joints.
    scale : ndarray, shape (5n,)
        The state scaling (NaN where none was made).
    band : ndarray, shape (n,)
        The settling bands [rad].
    limits : Limits
        The limits it answers to.
    design : float
        The α the convex step reached [1/s] (NaN: not run).
    failure : str
        Why nothing was proved.
    """
    return ComputedCertificate(
        holds=False,
        alpha=0.0,
        P=np.full((5 * n, 5 * n), np.nan),
        scale=np.asarray(scale),
        level=math.nan,
        q_range=np.full((n, 2), np.nan),
        settling_bound=math.inf,
        band=band,
        voltage_bound=np.full(n, np.nan),
        supply=limits.supply,
        current_bound=np.full(n, np.nan),
        current_limit=limits.current,
        sample_time=limits.sample_time,
        cells=0,
        design_alpha=design,
        sample_time_bound=0.0,
        sampling=(math.nan,) * 3,
        failure=failure,
    )
