"""Scenarios: the schema of a scenario file, building the model objects from it, the
:class:`Scenario` record, and writing a modified copy back."""

from rled.io.scenario.build import (
    DEFAULT_SCENARIO,
    copyable_scenario,
    embedded_scenarios,
    load_scenario,
    parse_scenario,
)
from rled.io.scenario.write import scenario_toml
from rled.sim.scenario import Scenario

__all__ = [
    "DEFAULT_SCENARIO",
    "Scenario",
    "copyable_scenario",
    "embedded_scenarios",
    "load_scenario",
    "parse_scenario",
    "scenario_toml",
]
