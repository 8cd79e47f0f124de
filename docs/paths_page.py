"""The table of simulation paths, written by asking :func:`rled.sim.plan.plan` itself.

Each row is a loop and the options a user sets; the cell is what ``plan`` resolves
(:meth:`rled.sim.plan.Path.describe`) or the one line it refuses with. Resolving traces a
loop and writes its kernel module but compiles nothing, so the table costs seconds.
"""

from __future__ import annotations

from dataclasses import replace
from typing import Any

import numpy as np

import rled
from rled.control.emulated import Emulated
from rled.core.errors import ParameterError
from rled.sim.plan import plan

#: The options of each column: (heading, SolverOptions keywords).
OPTIONS: tuple[tuple[str, dict[str, Any]], ...] = (
    ("default", {}),
    ('`method = "LSODA"`', {"method": "LSODA"}),
    ('`kernel = "generic"`', {"kernel": "generic"}),
    ('`kernel = "generated"`', {"kernel": "generated"}),
    ('`solver = "reference"`', {"solver": "reference"}),
    ('`solver = "reference"`, `method = "Radau"`', {"solver": "reference", "method": "Radau"}),
)


def _loops() -> list[tuple[str, rled.Plant, Any]]:
    sc = rled.load_scenario("paper")
    limited = replace(sc.plant, voltage_limit=np.full(2, 24.0))
    sampled = rled.SampledProposition1(sc.controller, 1e-3)
    return [
        ("Proposition 1", sc.plant, sc.controller),
        ("Proposition 1, 24 V supply", limited, sc.controller),
        *((f"`{kind}`", sc.plant, sc.regulator(kind)) for kind in
          ("pd_gravity", "pid", "cascade", "tarn", "backstepping")),
        ("Proposition 1 sampled at 1 ms", sc.plant, sampled),
        ("`pid` sampled at 1 ms (emulated)", sc.plant, Emulated(law=sc.regulator("pid"),
                                                                  sample_time=1e-3)),
    ]  # fmt: skip


def _cell(plant: rled.Plant, law: Any, keywords: dict[str, Any]) -> str:
    try:
        options = rled.SolverOptions(**keywords)
        path, _, what = plan([plant], [law], options).describe().partition(" path: ")
        return f"**{path}**: {what}"
    except ParameterError as exc:
        return f"**refused**: {exc}"


def paths_table() -> str:
    """The Markdown table: one row per loop, one column per option set."""
    head = "| loop | " + " | ".join(h for h, _ in OPTIONS) + " |"
    rows = [head, "|" + "---|" * (len(OPTIONS) + 1)]
    for name, plant, law in _loops():
        cells = (_cell(plant, law, kw).replace("|", "\\|") for _, kw in OPTIONS)
        rows.append(f"| {name} | " + " | ".join(cells) + " |")
    return "\n".join(rows) + "\n"
