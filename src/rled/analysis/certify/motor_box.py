"""The box of motor parameters θ = (K_a, R, 1/L, K_e) per joint the computed certificate
covers (:mod:`rled.analysis.certify.computed`), and its corners."""

from __future__ import annotations

import itertools
from typing import TYPE_CHECKING

import numpy as np

from rled.core.interval import Interval

if TYPE_CHECKING:
    from rled.model.plant import Plant
    from rled.model.uncertainty import Uncertainty


def motor_box(plant: Plant, uncertainty: Uncertainty) -> tuple[Interval, bool]:
    """θ's box (K_a, R, 1/L, K_e per joint), shape (4, n), from the scenario's widths, and
    whether K_e is tied to K_a (K_e = K_a K_e₀/K_a₀, as in
    :class:`~rled.model.uncertainty.MotorBox`, unless the box gives K_e apart)."""
    d = plant.drives
    ka = uncertainty.interval("torque_constant", d.torque_constant)
    tied = uncertainty.back_emf_constant is None
    ke = (
        ka * (d.back_emf_constant / d.torque_constant)
        if tied
        else uncertainty.interval("back_emf_constant", d.back_emf_constant)
    )
    rows = [
        ka,
        uncertainty.interval("resistance", d.resistance),
        uncertainty.interval("inductance", d.inductance).reciprocal(),
        ke,
    ]
    return Interval(np.stack([r.lo for r in rows]), np.stack([r.hi for r in rows])), tied


def vertices(plant: Plant, theta: Interval, tied: bool) -> Interval:
    """The corners of θ's box, shape (V, 4, n): every end of K_a, R, 1/L (and K_e where it
    is free); a tied K_e is K_a's corner times K_e₀/K_a₀, enclosed.  𝓜 being
    multi-affine in θ, a test convex in 𝓜 that holds at every corner holds on the box."""
    lo, hi = theta.lo, theta.hi
    free = free_entries(theta, tied)
    ratio = Interval(plant.drives.back_emf_constant / plant.drives.torque_constant)
    out_lo, out_hi = [], []
    for signs in itertools.product((0, 1), repeat=len(free)):
        v = lo.copy()
        for (k, j), sgn in zip(free, signs, strict=True):
            v[k, j] = hi[k, j] if sgn else lo[k, j]
        corner = Interval(v)
        if tied:
            ke = corner[0] * ratio
            corner = Interval(np.vstack([v[:3], ke.lo[None]]), np.vstack([v[:3], ke.hi[None]]))
        out_lo.append(corner.lo)
        out_hi.append(corner.hi)
    return Interval(np.array(out_lo), np.array(out_hi))


def free_entries(theta: Interval, tied: bool) -> list[tuple[int, int]]:
    """The (parameter, joint) entries of θ's box with a width (a tied K_e has none of its
    own)."""
    rows = 3 if tied else 4
    lo, hi = theta.lo, theta.hi
    return [(k, j) for k in range(rows) for j in range(lo.shape[1]) if lo[k, j] < hi[k, j]]
