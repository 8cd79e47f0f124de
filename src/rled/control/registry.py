"""Controller kinds a scenario can name (``controller.kind``): each a law class with a
``from_proposition1(plant, c)`` classmethod (its design from the nominal plant and the
scenario's Proposition 1 gains), ``searched`` (the gains ``rled compare --tune``
varies) and ``needs`` (what it measures, the model it needs).

A built-in law is one line of :data:`LAWS`.  A user's own law needs no line at all: a
kind ``"package.module:Class"`` names a class of that importable module, which is
imported and checked when the kind is first used (docs/howto/your-own-law.md).
"""

from __future__ import annotations

import importlib
from typing import Any, Protocol

from rled.control.baselines.adaptive_pd import AdaptivePD
from rled.control.baselines.backstepping import Backstepping
from rled.control.baselines.cascade import Cascade
from rled.control.baselines.cascade_pid import CascadePID
from rled.control.baselines.pd import PD
from rled.control.baselines.pd_gravity import PDGravity
from rled.control.baselines.pi2d import PI2D
from rled.control.baselines.pid import PID
from rled.control.baselines.tarn import Tarn
from rled.control.proposition1 import Proposition1
from rled.control.protocol import Controller
from rled.core.errors import ParameterError
from rled.core.validation import suggest
from rled.model.plant import Plant


class LawClass(Protocol):
    """What a kind names: a law class (module docstring)."""

    searched: tuple[tuple[str, str], ...]
    needs: tuple[str, str]

    def from_proposition1(self, plant: Plant, c: Proposition1) -> Controller:
        """The law designed for the nominal ``plant`` from Proposition 1's gains ``c``."""
        ...


#: The built-in laws, in the order ``rled compare`` runs them.
LAWS: dict[str, Any] = {
    "proposition1": Proposition1,
    "pd_gravity": PDGravity,
    "pid": PID,
    "pi2d": PI2D,
    "adaptive_pd": AdaptivePD,
    "pd": PD,
    "cascade": Cascade,
    "cascade_pid": CascadePID,
    "tarn": Tarn,
    "backstepping": Backstepping,
}

#: The built-in kinds, in the order ``rled compare`` runs them.
KINDS = tuple(LAWS)

#: What a user's law class must have.
REQUIRED = ("from_proposition1", "searched", "needs")


def law_class(kind: str, key: str = "controller.kind") -> LawClass:
    """The law class ``kind`` names: a built-in kind of :data:`KINDS`, or a class given as
    ``"module:Class"`` (imported, and checked for :data:`REQUIRED`).

    Parameters
    ----------
    kind : str
        The kind.
    key : str
        The scenario key or flag named in errors.

    Raises
    ------
    ParameterError
        Not a kind, a module that does not import, or a class without what a law has.
    """
    if isinstance(kind, str) and kind in LAWS:
        return LAWS[kind]  # type: ignore[no-any-return]
    if not isinstance(kind, str) or kind.count(":") != 1 or not all(kind.split(":")):
        raise ParameterError(
            f"{key} must be one of {', '.join(map(repr, KINDS))} or 'module:Class' (a law "
            f"of your own); got {kind!r}" + (suggest(kind, KINDS) if isinstance(kind, str) else "")
        )
    module, name = kind.split(":")
    try:
        found = getattr(importlib.import_module(module), name)
    except ImportError as exc:
        raise ParameterError(
            f"{key} = {kind!r}: cannot import {module!r} ({exc}); is its folder on the "
            "path? (PYTHONPATH=. from the folder of its file)"
        ) from None
    except AttributeError:
        raise ParameterError(f"{key} = {kind!r}: module {module!r} has no {name!r}") from None
    missing = [a for a in REQUIRED if not hasattr(found, a)]
    if missing:
        raise ParameterError(
            f"{key} = {kind!r}: a law class needs {', '.join(REQUIRED)}; it lacks "
            f"{', '.join(missing)} (docs/howto/your-own-law.md)"
        )
    return found  # type: ignore[no-any-return]


def controller(kind: str, plant: Plant, gains: Proposition1) -> Controller:
    """The controller of ``kind`` designed for the nominal ``plant`` from ``gains``.

    Parameters
    ----------
    kind : str
        A kind of :data:`KINDS` or ``"module:Class"`` (:func:`law_class`).
    plant : Plant
        The nominal plant (what the designer knows).
    gains : Proposition1
        The scenario's Proposition 1 regulator; the baselines' gains follow from it by
        the stated procedure of :mod:`rled.control.baselines.torque`.
    """
    return law_class(kind).from_proposition1(plant, gains)
