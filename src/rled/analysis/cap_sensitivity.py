"""Which parameter's uncertainty costs most: the ε cap's sensitivity to each kind's width.

For each parameter kind the scenario's box varies (K_a, R, L, K_e where independent,
the rotor inertia, the robot's masses, centres of mass, inertias), the ε cap
(:func:`rled.analysis.epsilon_cap.max_epsilon`) is found again with that kind's range
halved and with it known exactly, every other kind kept.  The slope
(cap(half) − cap) / (δ/2), with δ the kind's largest relative half-width, is the
sensitivity of the cap to that half-width; the gains say what measuring the kind twice
as well, or exactly, buys.

A narrower box never lowers the true cap (every gain set certified on the wider box is
certified on the narrower one: the interval bounds are inclusion-monotone), so each
narrowed cap is at least the scenario's; a search that found less (it is a lower bound
of the cap) is raised to the scenario's cap.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import TYPE_CHECKING

from rled.analysis.epsilon_cap import max_epsilon, scenario_umax
from rled.core.errors import ParameterError
from rled.model.uncertainty import KINDS, Uncertainty, nominal_values

if TYPE_CHECKING:
    from rled.sim.scenario import Scenario


@dataclass(frozen=True, kw_only=True)
class KindSensitivity:
    """The cap's response to one parameter kind's width.

    Parameters
    ----------
    kind : str
        The kind (:data:`rled.model.uncertainty.KINDS`).
    half_width : float
        Its largest relative half-width in the scenario's box.
    cap_halved : float
        ε cap with its range halved [1/s].
    cap_exact : float
        ε cap with it known exactly [1/s].
    slope : float
        (cap_halved − cap) / (half_width / 2) [1/s per unit of relative half-width].
    """

    kind: str
    half_width: float
    cap_halved: float
    cap_exact: float
    slope: float


@dataclass(frozen=True, kw_only=True)
class Sensitivity:
    """The scenario's ε cap and each kind's effect on it, largest gain first.

    Parameters
    ----------
    cap : float
        ε cap of the scenario's box [1/s].
    kinds : tuple of KindSensitivity
        Sorted by ``cap_exact`` (what knowing the kind exactly buys), descending.
    """

    cap: float
    kinds: tuple[KindSensitivity, ...]


def varied_kinds(unc: Uncertainty) -> tuple[str, ...]:
    """The kinds ``unc`` varies on their own (a K_e tied to K_a is not one).

    Parameters
    ----------
    unc : Uncertainty
        The box.
    """
    return tuple(k for k in KINDS if unc.varies_alone(k))


def cap_sensitivity(
    sc: Scenario,
    *,
    umax: float | None = None,
    radius: float | None = None,
    seed: int = 0,
    progress: Callable[[int, int], None] | None = None,
) -> Sensitivity:
    """The ε cap's sensitivity to each kind's width in the scenario's box.

    Parameters
    ----------
    sc : Scenario
        The scenario (``controller.kind`` must be "proposition1").
    umax : float, optional
        Voltage limit [V] (default: :func:`rled.analysis.epsilon_cap.scenario_umax`).
    radius : float, optional
        r of condition (30) (default: ``design.radius``).
    seed : int
        Seed of every search.
    progress : callable, optional
        ``progress(done, total)`` after each search.

    Raises
    ------
    ParameterError
        The scenario's box varies nothing, or its controller is not Proposition 1.
    """
    if sc.kind != "proposition1":
        raise ParameterError(
            f"the ε cap is for Proposition 1; the scenario has controller.kind = {sc.kind!r}"
        )
    kinds = varied_kinds(sc.uncertainty)
    if not kinds:
        raise ParameterError(
            "the sensitivity needs an uncertainty box: some [uncertainty] width must be "
            "above 0; got none"
        )
    limit = scenario_umax(sc, umax)
    r = sc.radius if radius is None else radius
    total, done = 1 + 2 * len(kinds), 0

    def cap_of(unc: Uncertainty) -> float:
        nonlocal done
        found = max_epsilon(
            sc.plant, sc.controller, sc.initial_state, uncertainty=unc, umax=limit,
            radius=r, bound_norm=sc.bound_norm, seed=seed,
        ).max_epsilon  # fmt: skip
        done += 1
        if progress is not None:
            progress(done, total)
        return found

    base = cap_of(sc.uncertainty)
    out = []
    for k in kinds:
        nominal = nominal_values(sc.plant, k)
        delta = sc.uncertainty.relative_half_width(k, nominal)
        halved = max(base, cap_of(sc.uncertainty.narrowed(k, 0.5, nominal)))
        exact = max(halved, cap_of(sc.uncertainty.narrowed(k, 0.0, nominal)))
        out.append(
            KindSensitivity(
                kind=k, half_width=delta, cap_halved=halved, cap_exact=exact,
                slope=(halved - base) / (0.5 * delta),
            )
        )  # fmt: skip
    out.sort(key=lambda s: s.cap_exact, reverse=True)
    return Sensitivity(cap=base, kinds=tuple(out))
