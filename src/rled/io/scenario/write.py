"""Writing a scenario back as TOML (``rled tune`` writes the tuned scenario, ``rled
identify`` the identified one)."""

from __future__ import annotations

import copy
from collections.abc import Mapping
from typing import Any

from rled.control.proposition1 import GAIN_NAMES, Proposition1
from rled.sim.scenario import Scenario


def scenario_toml(
    sc: Scenario,
    *,
    title: str,
    controller: Proposition1 | None = None,
    motors: Mapping[str, Any] | None = None,
    uncertainty: Mapping[str, Any] | None = None,
) -> str:
    """TOML text of ``sc`` with a new title and, where given, new gains, motor values
    and uncertainty table.

    Written with ``tomli_w`` (the standard library reads TOML but does not write it).
    A URDF robot's path is written absolute, so the file works from any folder.

    Parameters
    ----------
    sc : Scenario
        The scenario whose document is copied.
    title : str
        The new title.
    controller : Proposition1, optional
        The gains (and q_d) to write into ``[controller]``.
    motors : Mapping, optional
        Keys of ``[motors]`` to replace (lists per joint); a value of ``None`` removes
        the key.
    uncertainty : Mapping, optional
        The new ``[uncertainty]`` table, whole.
    """
    import tomli_w

    doc = copy.deepcopy(dict(sc.document))
    doc["title"] = title
    robot = dict(doc.get("robot", {}))
    if robot.get("model") == "urdf":
        robot["path"] = str(sc.plant.robot.path.resolve())  # type: ignore[attr-defined]
        doc["robot"] = robot
    if controller is not None:
        table = dict(doc.get("controller", {}))
        for key in GAIN_NAMES:
            table[key] = [float(v) for v in getattr(controller, key)]
        table["epsilon"] = float(controller.epsilon)
        table["q_desired"] = [float(v) for v in controller.q_desired]
        doc["controller"] = table
    if motors is not None:
        table = dict(doc.get("motors", {}))
        for key, value in motors.items():
            if value is None:
                table.pop(key, None)
            else:
                table[key] = value
        doc["motors"] = table
    if uncertainty is not None:
        doc["uncertainty"] = dict(uncertainty)
    return tomli_w.dumps(doc)
