"""Writing a scenario back as TOML (``rled tune`` writes the tuned scenario)."""

from __future__ import annotations

import copy

from rled.control.proposition1 import GAIN_NAMES, Proposition1
from rled.io.scenario.scenario import Scenario


def scenario_toml(sc: Scenario, *, controller: Proposition1, title: str) -> str:
    """TOML text of ``sc`` with the gains of ``controller`` and a new title.

    Written with ``tomli_w`` (the standard library reads TOML but does not write it).

    Parameters
    ----------
    sc : Scenario
        The scenario whose document is copied.
    controller : Proposition1
        The gains (and q_d) to write into ``[controller]``.
    title : str
        The new title.
    """
    import tomli_w

    doc = copy.deepcopy(dict(sc.document))
    doc["title"] = title
    table = dict(doc.get("controller", {}))
    for key in GAIN_NAMES:
        table[key] = [float(v) for v in getattr(controller, key)]
    table["epsilon"] = float(controller.epsilon)
    table["q_desired"] = [float(v) for v in controller.q_desired]
    doc["controller"] = table
    return tomli_w.dumps(doc)
