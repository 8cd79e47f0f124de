"""The log-gain space that ``rled tune`` and the ε cap search, and each candidate's gaps to
the certificate (:mod:`rled.analysis.certify.conditions`)."""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from rled.analysis.certify.conditions import CONDITIONS, evaluate, gap
from rled.analysis.certify.remark2 import Gains, derive
from rled.control.proposition1 import Proposition1
from rled.core.validation import FloatArray
from rled.model.robots.protocol import RobotBounds
from rled.model.uncertainty import MotorBox


class GainSpace:
    """Log-gain coordinates x = log(KP, KD, KV, Gamma, A, B, ε) of a search, within
    [g / spread, g · spread] of the scenario's gains g, K̄_P,j capped by umax/|q̃_j(0)|
    (the voltage at t = 0).

    Parameters
    ----------
    c : Proposition1
        The scenario's gains (the centre).
    q_err0 : ndarray, shape (n,)
        q(0) − q_d [rad].
    spread : float
        Each gain is searched within [g / spread, g · spread].
    umax : float
        Largest allowed |u| at t = 0 [V].
    """

    def __init__(self, c: Proposition1, q_err0: FloatArray, spread: float, umax: float) -> None:
        self.n, self.m = c.n, c.m
        centre = np.concatenate(
            (c.KP, np.maximum(np.abs(c.KD), 1.0), c.KV, c.Gamma, c.A, c.B, [c.epsilon])
        )
        self.lo = np.log(centre / spread)
        self.hi = np.log(centre * spread)
        cap = np.where(np.abs(q_err0) > 0, umax / np.maximum(np.abs(q_err0), 1e-300), np.inf)
        self.hi[: self.n] = np.minimum(self.hi[: self.n], np.log(cap))
        self.lo[: self.n] = np.minimum(self.lo[: self.n], self.hi[: self.n] - 1.0)
        self.start = np.clip(np.log(centre), self.lo, self.hi)

    def gains(self, x: FloatArray) -> Gains:
        """The gains of candidates x, shape (..., d)."""
        e = np.exp(x)
        n, m = self.n, self.m
        return Gains(
            KP=e[..., :n],
            KD=e[..., n : 2 * n],
            KV=e[..., 2 * n : 3 * n],
            Gamma=e[..., 3 * n : 3 * n + m],
            A=e[..., 3 * n + m : 4 * n + m],
            B=e[..., 4 * n + m : 5 * n + m],
            epsilon=e[..., -1],
        )

    def controller(self, base: Proposition1, x: FloatArray) -> Proposition1:
        """``base`` with the gains of one candidate x, shape (d,)."""
        g = self.gains(x)
        return replace(
            base, KP=g.KP, KD=g.KD, KV=g.KV, Gamma=g.Gamma, A=g.A, B=g.B, epsilon=float(g.epsilon)
        )


def gaps(
    space: GainSpace, controller: Proposition1, box: MotorBox, bounds: RobotBounds,
    radius: float, x: FloatArray, *, compiled: bool = True,
) -> FloatArray:  # fmt: skip
    """How far each candidate misses each condition: max(0, 1 − lhs/rhs) (or a scaled
    −lhs where rhs is 0), shape (len(CONDITIONS), S) for S candidates x (S, d); all
    zero for a certified candidate.

    Parameters
    ----------
    space : GainSpace
        The log-gain coordinates.
    controller : Proposition1
        Supplies Φ(q_d).
    box : MotorBox
        The motor box.
    bounds : RobotBounds
        d_m, d_M, k_g, k_c over the robot box.
    radius : float
        r of condition (30).
    x : ndarray, shape (S, d)
        Candidates.
    compiled : bool
        Evaluate the population in the compiled kernel
        (:mod:`rled.analysis.certify.compiled`), else in numpy's vectorised interval
        arithmetic; the two give the same gaps to the bit.
    """
    g = space.gains(x)
    if compiled:
        from rled.analysis.certify.compiled import certified_gaps

        return certified_gaps(g, controller.phi_desired, box, bounds, radius)
    with np.errstate(all="ignore"):
        v = evaluate(g, derive(g, controller.phi_desired, box), box, bounds, radius)
        return np.array([gap(v.lhs[cid], v.rhs[cid]) for cid, _ in CONDITIONS])
