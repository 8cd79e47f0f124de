"""Reading a scenario: TOML text → validated model objects → :class:`Scenario`.

A scenario names the robot, its drives, the controller's gains, the simulation, the
parameter uncertainty and the design radius.  ``tomllib`` (standard library) parses
the file; this module checks every key once (against :mod:`.schema`) and turns every
problem into one
:class:`ScenarioError` line that names the key, what was expected and what was found.

The keys, with their types, units, defaults and allowed values, are the records of
:data:`rled.io.scenario.schema.SCHEMA`; the documentation's scenario reference is
generated from them, so it lists exactly what this module accepts.
"""

from __future__ import annotations

import copy
import json
import re
import tomllib
from collections.abc import Mapping
from importlib import resources
from pathlib import Path
from typing import Any

import numpy as np

from rled.control.proposition1 import GAIN_NAMES, Proposition1
from rled.control.registry import law_class
from rled.control.sampled import VELOCITY_SOURCES
from rled.core.errors import ParameterError, ScenarioError
from rled.core.validation import FloatArray, required, scalar, suggest, vector, whole_multiple
from rled.io.scenario.schema import KEYS, check_keys, present, table
from rled.model.drives import Drives
from rled.model.friction import Friction
from rled.model.plant import Plant
from rled.model.robots.protocol import Robot, check_norm
from rled.model.robots.registry import ROBOT_MODELS
from rled.model.sensors import Sensors
from rled.model.uncertainty import MOTOR_KINDS, Uncertainty
from rled.sim.options import SolverOptions, check_output_size
from rled.sim.scenario import Scenario

#: The embedded scenario ``rled run`` uses when given none.
DEFAULT_SCENARIO = "paper"


def embedded_scenarios() -> dict[str, str]:
    """Names of the embedded scenarios mapped to their TOML text."""
    folder = resources.files("rled") / "scenarios"
    return {
        p.name.removesuffix(".toml"): p.read_text(encoding="utf-8")
        for p in sorted(folder.iterdir(), key=lambda p: p.name.removesuffix(".toml"))
        if p.name.endswith(".toml")
    }


def copyable_scenario(name: str) -> str:
    """The embedded scenario ``name`` as text that runs from any folder: its
    ``robot.path`` (a URDF beside it in the package) made absolute.

    Parameters
    ----------
    name : str
        An embedded scenario.
    """
    folder = Path(str(resources.files("rled") / "scenarios"))
    table, out = "", []
    for line in embedded_scenarios()[name].splitlines(keepends=True):
        header = re.match(r"\s*\[([^\]]+)\]", line)
        if header:
            table = header.group(1).strip()
        path = re.match(r'(\s*path\s*=\s*)"([^"]*)"(.*)', line, re.S)
        if table == "robot" and path and not Path(path.group(2)).is_absolute():
            target = json.dumps(str(folder / path.group(2)))
            line = f"{path.group(1)}{target}{path.group(3)}"
        out.append(line)
    return "".join(out)


def load_scenario(spec: str | Path | None = None) -> Scenario:
    """Load a scenario from a TOML file path or an embedded scenario name.

    Parameters
    ----------
    spec : str or Path, optional
        A path to a ``.toml`` file, or the name of an embedded scenario (see
        ``rled scenario``); ``None`` loads the default (the paper's Section 4).

    Raises
    ------
    ScenarioError
        The file does not exist or any key is wrong (the message names it).
    """
    spec = DEFAULT_SCENARIO if spec is None else spec
    if not isinstance(spec, str | Path):
        raise ScenarioError(
            "load_scenario takes a path to a .toml file or an embedded scenario's name "
            f"(rled.embedded_scenarios()); got {type(spec).__name__} {spec!r:.60}"
        )
    path = Path(spec)
    if path.is_file():
        try:
            text = path.read_text(encoding="utf-8")
        except (OSError, UnicodeDecodeError) as exc:
            raise ScenarioError(f"{path}: cannot read the scenario file ({exc})") from None
        return parse_scenario(text, name=path.stem, source=str(path), base_dir=path.parent)
    embedded = embedded_scenarios()
    if str(spec) in embedded:
        folder = Path(str(resources.files("rled") / "scenarios"))  # beside the URDFs
        return parse_scenario(
            embedded[str(spec)], name=str(spec), source=f"scenario {spec!r}", base_dir=folder
        )
    raise ScenarioError(
        f"scenario {str(spec)!r} is neither an existing file nor an embedded scenario "
        f"(embedded: {', '.join(embedded)})"
    )


def parse_scenario(
    text: str, *, name: str = "scenario", source: str = "<string>", base_dir: Path | None = None
) -> Scenario:
    """Parse and validate a scenario's TOML text.

    Parameters
    ----------
    text : str
        TOML document.
    name : str
        Scenario name stored in the result.
    source : str
        Where the text came from, prefixed to error messages.
    base_dir : Path, optional
        Folder that relative paths in the scenario (``robot.path``) start from; the
        current folder when omitted.

    Raises
    ------
    ScenarioError
        One line naming the key, what was expected and what was found.
    """
    if not isinstance(text, str):
        raise ScenarioError(f"{source}: a scenario is TOML text (a str); got {type(text).__name__}")
    try:
        doc = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ScenarioError(f"{source}: malformed TOML: {exc}") from None
    try:
        return _build(doc, name, base_dir if base_dir is not None else Path.cwd())
    except (ParameterError, ScenarioError) as exc:
        raise ScenarioError(f"{source}: {exc}") from None


# -- building ---------------------------------------------------------------------------
def _build(doc: Mapping[str, Any], name: str, base_dir: Path) -> Scenario:
    check_keys(doc, "")
    title = doc.get("title", name)
    if not isinstance(title, str):
        raise ScenarioError(f"title must be a string; got {title!r}")
    robot = _robot(table(doc, "robot", required=True), base_dir)
    n = robot.n
    motors = table(doc, "motors", required=True)
    plant = _plant(motors, robot, _drives(motors, n))
    ctrl = table(doc, "controller", required=True)
    controller = _controller(ctrl, plant)
    kind = ctrl.get("kind", "proposition1")
    try:
        law_class(kind)  # a built-in kind, or a law of the user's own ('module:Class')
    except ParameterError as exc:
        raise ScenarioError(str(exc)) from None
    sample_time = None
    if "sample_time" in ctrl:
        if kind != "proposition1":
            raise ScenarioError(
                "controller.sample_time is implemented for controller.kind = 'proposition1' only"
            )
        sample_time = scalar("controller.sample_time", ctrl["sample_time"])
    velocity = ctrl.get("velocity", "measured")
    if velocity != "measured" and sample_time is None:
        raise ScenarioError(
            "controller.velocity needs controller.sample_time (it chooses how "
            "the sampled regulator gets q̇)"
        )
    sensors = None
    if "sensors" in doc:
        if sample_time is None:
            raise ScenarioError(
                "[sensors] needs controller.sample_time (quantized, noisy "
                "measurements are modelled in the sampled loop only)"
            )
        t = table(doc, "sensors")
        sensors = Sensors(gear_ratio=plant.drives.gear_ratio, **present(t, KEYS["sensors"]))
    sim = table(doc, "simulation")
    duration = scalar("simulation.duration", sim.get("duration", 50.0))
    interval = scalar("simulation.output_interval", sim.get("output_interval", 0.01))
    if interval > duration:
        raise ScenarioError(
            f"simulation.output_interval must not exceed simulation.duration ({duration} s); "
            f"got {interval}"
        )
    check_output_size(duration, interval)
    if sample_time is not None:
        check_output_size(duration, sample_time)  # the sampled loop keeps every sample
        if not whole_multiple(interval, sample_time):
            raise ScenarioError(
                "simulation.output_interval must be a whole multiple of controller.sample_time "
                f"({sample_time:g} s); got {interval!r}"
            )
        if velocity not in VELOCITY_SOURCES:
            raise ScenarioError(
                f"controller.velocity must be one of {', '.join(map(repr, VELOCITY_SOURCES))}; "
                f"got {velocity!r}"
            )
    solver = SolverOptions(
        **present(sim, ("solver", "method", "kernel", "rtol", "atol", "max_evaluations"))
    )
    widths = present(table(doc, "uncertainty"), KEYS["uncertainty"])
    if "back_emf_constant" in widths and "back_emf_constant" not in motors:
        raise ScenarioError(
            "uncertainty.back_emf_constant applies when motors.back_emf_constant is given; "
            "without it K_e = K_a and follows uncertainty.torque_constant"
        )
    uncertainty = Uncertainty(**widths)
    for motor_kind in MOTOR_KINDS:  # an interval must hold its nominal value (run, check)
        if motor_kind in widths:
            uncertainty.interval(motor_kind, getattr(plant.drives, motor_kind))
    radius = scalar("design.radius", table(doc, "design").get("radius", 1.0))
    bound_norm = table(doc, "design").get("bounds", "paper")
    check_norm(bound_norm, "design.bounds")
    return Scenario(
        name=name,
        title=title,
        plant=plant,
        controller=controller,
        initial_state=_initial(sim, n),
        duration=duration,
        output_interval=interval,
        solver=solver,
        uncertainty=uncertainty,
        radius=radius,
        bound_norm=bound_norm,
        kind=kind,
        sample_time=sample_time,
        velocity=velocity,
        sensors=sensors,
        document=copy.deepcopy(dict(doc)),
    )


def _robot(t: Mapping[str, Any], base_dir: Path) -> Robot:
    model = required(t, "robot", "model")
    if not isinstance(model, str) or model not in ROBOT_MODELS:
        raise ScenarioError(
            f"robot.model must be one of {', '.join(map(repr, ROBOT_MODELS))}; got {model!r}"
            + suggest(model, ROBOT_MODELS)
        )
    return ROBOT_MODELS[model](t, base_dir)


def _drives(t: Mapping[str, Any], n: int) -> Drives:
    fields = ("torque_constant", "resistance", "inductance", "rotor_inertia", "gear_ratio")
    values = {k: vector(f"motors.{k}", required(t, "motors", k), length=n) for k in fields}
    ke = t.get("back_emf_constant")
    if ke is not None:
        ke = vector("motors.back_emf_constant", ke, length=n)
    return Drives(
        torque_constant=values["torque_constant"],
        resistance=values["resistance"],
        inductance=values["inductance"],
        rotor_inertia=values["rotor_inertia"],
        gear_ratio=values["gear_ratio"],
        back_emf_constant=ke,
    )


def _plant(t: Mapping[str, Any], robot: Robot, drives: Drives) -> Plant:
    friction = None
    if "viscous_friction" in t or "coulomb_friction" in t:
        viscous, coulomb = (
            vector(f"motors.{k}", t.get(k, [0.0] * robot.n), length=robot.n, sign="nonnegative")
            for k in ("viscous_friction", "coulomb_friction")
        )
        options = {"width": t.get("friction_width"), "side": t.get("friction_side")}
        friction = Friction(
            viscous=viscous, coulomb=coulomb, **{k: v for k, v in options.items() if v is not None}
        )
    elif (own := robot.friction()) is not None:
        friction = own  # the robot's own (a URDF's <dynamics>), when motors.* sets none
    elif "friction_width" in t or "friction_side" in t:
        raise ScenarioError(
            "motors.friction_width and motors.friction_side need "
            "motors.viscous_friction or motors.coulomb_friction"
        )
    return Plant(
        robot=robot,
        drives=drives,
        friction=friction,
        voltage_limit=t.get("voltage_limit"),
        current_limit=t.get("current_limit"),
    )


def _controller(t: Mapping[str, Any], plant: Plant) -> Proposition1:
    n = plant.n
    q_d = vector(
        "controller.q_desired", required(t, "controller", "q_desired"), length=n, sign="finite"
    )
    gains = {k: required(t, "controller", k) for k in GAIN_NAMES}
    if isinstance(gains["Gamma"], int | float) and not isinstance(gains["Gamma"], bool):
        gains["Gamma"] = [gains["Gamma"]] * plant.m  # one number: the same for every column
    return Proposition1(
        **gains,
        epsilon=required(t, "controller", "epsilon"),
        q_desired=q_d,
        phi_desired=plant.regressor(q_d),
        voltage_limit=plant.voltage_limit,
        anti_windup=t.get("anti_windup", False),
    )


def _initial(sim: Mapping[str, Any], n: int) -> FloatArray:
    init = sim.get("initial", {})
    if not isinstance(init, dict):
        raise ScenarioError(f"simulation.initial must be a table {{ q, dq, i }}; got {init!r}")
    check_keys(init, "simulation.initial")
    parts = {
        k: vector(f"simulation.initial.{k}", init[k], length=n, sign="finite")
        if k in init
        else np.zeros(n)
        for k in ("i", "q", "dq")
    }
    return np.concatenate((parts["i"], parts["q"], parts["dq"]))
