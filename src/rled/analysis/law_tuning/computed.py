"""Proposition 1 tuned under the computed certificate (``rled tune --certificate computed``,
issue 31).

The paper's certificate admits nothing faster than its ε cap allows (13.85 s at ±10 %);
the computed one (:mod:`rled.analysis.certify.computed`) proves, where it can, gains that
a search finds without any certificate.  Three steps:

1. **The fast search**: :func:`~rled.analysis.law_tuning.search.tune_law` for
   Proposition 1 to the budget over the box (the scenario's own gains among its start),
   no certificate.
2. **Its winner certified**: the computed certificate over the scenario's box, from its
   initial state, its set within the supply (so the limiter never acts on any plant of
   the box and the certificate covers the limited loop).
3. **Shrunk toward what certifies** where it is not: the gains on the segment from the
   scenario's own (s = 0) to the winner's (s = 1), geometric in each positive gain and
   linear in K̄_D (which may change sign), bisected on s :data:`HALVINGS` times between
   the last s certified and the first that is not.  Where the scenario's own gains do
   not certify either, nothing is returned, and the error says why (a quadratic V's set
   must hold the initial state: a step as large as Section 4's is out of its reach).

The gains found are then judged like every law on the verification plants
(:func:`~rled.analysis.law_tuning.budget.verdict`): the worst settling printed beside the
certified bound is measured, on every corner of the box and random plants.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, replace
from typing import TYPE_CHECKING

import numpy as np

from rled.analysis.certify.computed import certify_scenario, validate_scenario
from rled.analysis.certify.computed_record import ComputedCertificate
from rled.analysis.law_tuning.budget import (
    DEFAULT_CURRENT,
    Budget,
    Verdict,
    box_plants,
    verdict,
)
from rled.analysis.law_tuning.search import SearchSettings, searched_gains, tune_law
from rled.control.proposition1 import GAIN_NAMES, Proposition1
from rled.core.errors import ParameterError, RLEDError

if TYPE_CHECKING:
    from rled.sim.scenario import Scenario

#: Bisections of the segment where the fast search's winner does not certify.
HALVINGS = 4
#: The verdict's row.
LABEL = "proposition1 (computed)"


@dataclass(frozen=True, kw_only=True)
class ComputedTune:
    """What ``rled tune --certificate computed`` found: the gains, their verdicts on the
    box's plants and their computed certificate.

    Parameters
    ----------
    controller : Proposition1
        The certified gains.
    verdict : Verdict
        They, judged on the verification plants.
    fast : Verdict
        The fast search's winner (no certificate), judged on the same plants.
    certificate : ComputedCertificate
        The certificate of the gains found.
    blend : float
        s of the gains found on the segment (1: the fast search's own, 0: the scenario's).
    certifications : int
        Certificates computed.
    """

    controller: Proposition1
    verdict: Verdict
    fast: Verdict
    certificate: ComputedCertificate
    blend: float
    certifications: int


def budget_of(sc: Scenario, supply: float) -> Budget:
    """The budget of the computed tune: ``supply`` [V], the scenario's current limit
    (its smallest joint's, else :data:`~rled.analysis.law_tuning.budget.DEFAULT_CURRENT`),
    its duration as the horizon.

    Parameters
    ----------
    sc : Scenario
        The scenario.
    supply : float
        The supply [V].
    """
    least = float(sc.plant.limits[0].min())  # every joint held to its smallest rating
    current = least if np.isfinite(least) else DEFAULT_CURRENT
    return Budget(supply=supply, current=current, horizon=sc.duration)


def segment(near: Proposition1, far: Proposition1, s: float) -> Proposition1:
    """The gains a fraction ``s`` of the way from ``near`` to ``far``: geometric in each
    gain that is positive at both ends, linear in the others (K̄_D may change sign),
    each end's own gains exactly at s = 0 and s = 1; q_d and Φ(q_d) are ``near``'s.

    Parameters
    ----------
    near, far : Proposition1
        The ends (s = 0 and s = 1).
    s : float
        The fraction, in [0, 1].
    """
    out: dict[str, object] = {}
    for name in (*GAIN_NAMES, "epsilon"):
        a = np.asarray(getattr(near, name), dtype=float)
        b = np.asarray(getattr(far, name), dtype=float)
        if s in (0.0, 1.0):
            v = a if s == 0.0 else b
        else:
            v = a * (b / a) ** s if np.all(a > 0) and np.all(b > 0) else a + s * (b - a)
        out[name] = float(v) if name == "epsilon" else v
    return replace(near, **out)  # type: ignore[arg-type]


def computed_tune(
    sc: Scenario,
    *,
    budget: Budget,
    settings: SearchSettings,
    halvings: int = HALVINGS,
    max_cells: int = 2000,
    progress: Callable[[str, int, int], None] | None = None,
) -> ComputedTune:
    """Search the fastest gains over the box, certify the winner with the computed
    certificate, and shrink toward the scenario's gains until they certify (the three
    steps of this module's docstring).

    Parameters
    ----------
    sc : Scenario
        The scenario (Proposition 1, continuous time): its box, initial state and gains.
    budget : Budget
        The limits of the fast search and of the verdicts; its supply is the one the
        certificate's set must lie within.
    settings : SearchSettings
        The fast search's budget.
    halvings : int
        Bisections of the segment.
    max_cells : int
        Budget of each certificate's branch and bound.
    progress : callable, optional
        Called as ``progress(stage, done, total)``, stage "search" or "certify".

    Raises
    ------
    RLEDError
        Neither the fast search's winner nor the scenario's own gains certify.
    """
    if not isinstance(budget, Budget) or not isinstance(settings, SearchSettings):
        raise ParameterError(
            "computed_tune takes a Budget and SearchSettings (rled.analysis.law_tuning); "
            f"got {type(budget).__name__}, {type(settings).__name__}"
        )
    validate_scenario(sc, umax=budget.supply)  # its refusals before the search
    report = progress or (lambda stage, done, total: None)
    verification = box_plants(
        sc, corners=None, random_plants=settings.random_plants, seed=settings.seed
    )
    fast = tune_law(
        sc,
        kind="proposition1",
        budget=budget,
        settings=settings,
        verification=verification,
        progress=lambda done, total: report("search", done, total),
    )
    far = fast.controller
    if not isinstance(far, Proposition1):  # tune_law returns the law it was asked for
        raise RLEDError("the fast search returned no Proposition 1 gains")
    total = 2 + halvings
    made: list[ComputedCertificate] = []

    def certified(s: float) -> ComputedCertificate | None:
        cert = certify_scenario(
            replace(sc, controller=segment(sc.controller, far, s)),
            umax=budget.supply,
            max_cells=max_cells,
        )
        made.append(cert)
        report("certify", len(made), total)
        return cert if cert.certified else None  # within every limit too

    best, s_best = certified(1.0), 1.0
    if best is None:
        refused = made[-1]
        best, s_best = certified(0.0), 0.0
        if best is None:
            raise RLEDError(
                "the computed certificate proves neither the fast search's gains "
                f"({_why(refused)}) nor the scenario's own ({_why(made[-1])}); its set must "
                "hold the initial state: start nearer q_d, or narrow the box"
            )
        lo, hi = 0.0, 1.0
        for _ in range(halvings):
            mid = 0.5 * (lo + hi)
            found = certified(mid)
            if found is None:
                hi = mid
            else:
                lo, best, s_best = mid, found, mid
    report("certify", total, total)
    c = segment(sc.controller, far, s_best)
    if s_best == 1.0:  # the fast search's own gains, already judged on the same plants
        judged = replace(fast, label=LABEL, certified=True)
    else:
        judged = verdict(
            sc,
            "proposition1",
            LABEL,
            c,
            searched_gains(c, "proposition1"),
            budget,
            verification,
            certified=True,
        )
    return ComputedTune(
        controller=c,
        verdict=judged,
        fast=fast,
        certificate=best,
        blend=s_best,
        certifications=len(made),
    )


def _why(cert: ComputedCertificate) -> str:
    """Why a certificate was refused, in a few words."""
    if not cert.holds:
        return f"not proved: {cert.failure}"
    return "; ".join(cert.scope)
