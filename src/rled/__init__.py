"""rled: rigid-link electrically-driven robots.

Models of rigid robots driven by brushed DC motors through gears (eq. (1)-(2) of
Hernández-Guzmán, Santibáñez & Herrera, "Control of Rigid Robots Equipped with Brushed
DC-Motors as Actuators"), the voltage-level adaptive regulator of their Proposition 1,
and closed-loop simulation.

The names below load lazily (PEP 562): ``import rled`` imports none of numba,
scipy.integrate, Pinocchio, MuJoCo, Dask or Matplotlib; each loads when first used.
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING, Any

#: Public name -> module that defines it.
_EXPORTS = {
    "AdaptivePD": "rled.control.baselines.adaptive_pd",
    "Batch": "rled.sim.trajectory",
    "CheckReport": "rled.analysis.certify.check",
    "ComputedCertificate": "rled.analysis.certify.computed_record",
    "ComputedTune": "rled.analysis.law_tuning.computed",
    "CompiledRegulator": "rled.export.loader",
    "Controller": "rled.control.protocol",
    "DiscreteController": "rled.control.protocol",
    "Drives": "rled.model.drives",
    "Failure": "rled.sim.failures",
    "Friction": "rled.model.friction",
    "Metrics": "rled.analysis.metrics",
    "MissingDependencyError": "rled.core.errors",
    "OpenLoop": "rled.control.open_loop",
    "PD": "rled.control.baselines.pd",
    "PDGravity": "rled.control.baselines.pd_gravity",
    "PI2D": "rled.control.baselines.pi2d",
    "PID": "rled.control.baselines.pid",
    "ParameterError": "rled.core.errors",
    "PlanarTwoLink": "rled.model.robots.planar2",
    "Plant": "rled.model.plant",
    "Proposition1": "rled.control.proposition1",
    "RLEDError": "rled.core.errors",
    "RLEDWarning": "rled.core.errors",
    "Robot": "rled.model.robots.protocol",
    "SampledProposition1": "rled.control.sampled",
    "Scenario": "rled.io.scenario",
    "ScenarioError": "rled.core.errors",
    "Sensors": "rled.model.sensors",
    "SimulationError": "rled.core.errors",
    "SolverOptions": "rled.sim.options",
    "SolverStats": "rled.sim.trajectory",
    "Trajectory": "rled.sim.trajectory",
    "TuneResult": "rled.analysis.tune",
    "TuneSettings": "rled.analysis.tune",
    "URDFRobot": "rled.model.robots.urdf",
    "Uncertainty": "rled.model.uncertainty",
    "certify_scenario": "rled.analysis.certify.computed",
    "check": "rled.analysis.certify.check",
    "computed_tune": "rled.analysis.law_tuning.computed",
    "controller": "rled.control.registry",
    "embedded_scenarios": "rled.io.scenario",
    "load_scenario": "rled.io.scenario",
    "metrics": "rled.analysis.metrics",
    "parse_scenario": "rled.io.scenario",
    "simulate": "rled.sim.api",
    "simulate_many": "rled.sim.api",
    "summarise_many": "rled.sim.api",
    "tune": "rled.analysis.tune",
}

__all__ = [
    "PD",
    "PI2D",
    "PID",
    "AdaptivePD",
    "Batch",
    "CheckReport",
    "CompiledRegulator",
    "ComputedCertificate",
    "ComputedTune",
    "Controller",
    "DiscreteController",
    "Drives",
    "Failure",
    "Friction",
    "Metrics",
    "MissingDependencyError",
    "OpenLoop",
    "PDGravity",
    "ParameterError",
    "PlanarTwoLink",
    "Plant",
    "Proposition1",
    "RLEDError",
    "RLEDWarning",
    "Robot",
    "SampledProposition1",
    "Scenario",
    "ScenarioError",
    "Sensors",
    "SimulationError",
    "SolverOptions",
    "SolverStats",
    "Trajectory",
    "TuneResult",
    "TuneSettings",
    "URDFRobot",
    "Uncertainty",
    "certify_scenario",
    "check",
    "computed_tune",
    "controller",
    "embedded_scenarios",
    "load_scenario",
    "metrics",
    "parse_scenario",
    "simulate",
    "simulate_many",
    "summarise_many",
    "tune",
]


def __getattr__(name: str) -> Any:
    """Import the module of a public name on first use (PEP 562)."""
    if name not in _EXPORTS:
        raise AttributeError(f"module 'rled' has no attribute {name!r}")
    value = getattr(importlib.import_module(_EXPORTS[name]), name)
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(__all__))


if TYPE_CHECKING:
    from rled.analysis.certify.check import CheckReport, check
    from rled.analysis.certify.computed import certify_scenario
    from rled.analysis.certify.computed_record import ComputedCertificate
    from rled.analysis.law_tuning.computed import ComputedTune, computed_tune
    from rled.analysis.metrics import Metrics, metrics
    from rled.analysis.tune import TuneResult, TuneSettings, tune
    from rled.control.baselines.adaptive_pd import AdaptivePD
    from rled.control.baselines.pd import PD
    from rled.control.baselines.pd_gravity import PDGravity
    from rled.control.baselines.pi2d import PI2D
    from rled.control.baselines.pid import PID
    from rled.control.open_loop import OpenLoop
    from rled.control.proposition1 import Proposition1
    from rled.control.protocol import Controller, DiscreteController
    from rled.control.registry import controller
    from rled.control.sampled import SampledProposition1
    from rled.core.errors import (
        MissingDependencyError,
        ParameterError,
        RLEDError,
        RLEDWarning,
        ScenarioError,
        SimulationError,
    )
    from rled.export.loader import CompiledRegulator
    from rled.io.scenario import Scenario, embedded_scenarios, load_scenario, parse_scenario
    from rled.model.drives import Drives
    from rled.model.friction import Friction
    from rled.model.plant import Plant
    from rled.model.robots.planar2 import PlanarTwoLink
    from rled.model.robots.protocol import Robot
    from rled.model.robots.urdf import URDFRobot
    from rled.model.sensors import Sensors
    from rled.model.uncertainty import Uncertainty
    from rled.sim.api import simulate, simulate_many, summarise_many
    from rled.sim.failures import Failure
    from rled.sim.options import SolverOptions
    from rled.sim.trajectory import Batch, SolverStats, Trajectory
