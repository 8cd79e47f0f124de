"""rled: rigid-link electrically-driven robots.

Models of rigid robots driven by brushed DC motors through gears (eq. (1)-(2) of
Hernández-Guzmán, Santibáñez & Herrera, "Control of Rigid Robots Equipped with Brushed
DC-Motors as Actuators"), the voltage-level adaptive regulator of their Proposition 1,
and closed-loop simulation.
"""

from rled.control import Controller, OpenLoop, Proposition1
from rled.control.baselines.torque import TorqueBaseline
from rled.control.sampled import SampledProposition1
from rled.analysis.certify import Uncertainty
from rled.model.drives import Drives
from rled.core.errors import ParameterError, RLEDError, RLEDWarning, ScenarioError, SimulationError
from rled.model.friction import Friction
from rled.model.plant import Plant
from rled.sim.trajectory import Metrics, SolverStats, Trajectory, metrics
from rled.model.robots import PlanarTwoLink, Robot
from rled.model.robots.urdf import URDFRobot
from rled.io.scenario.build import Scenario, embedded_scenarios, load_scenario, parse_scenario
from rled.model.sensors import Sensors
from rled.sim import SolverOptions, simulate
from rled.sim.zoh import simulate_sampled

__all__ = [
    "Controller",
    "Drives",
    "Friction",
    "Metrics",
    "OpenLoop",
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
    "TorqueBaseline",
    "Trajectory",
    "URDFRobot",
    "Uncertainty",
    "embedded_scenarios",
    "load_scenario",
    "metrics",
    "parse_scenario",
    "simulate",
    "simulate_sampled",
]
