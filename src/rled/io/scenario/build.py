"""Scenarios: one validated description of a study, read from TOML.

A scenario names the robot, its drives, the controller's gains, the simulation, the
parameter uncertainty and the design radius.  ``tomllib`` (standard library) parses
the file; this module checks every key once and turns every problem into one
:class:`ScenarioError` line that names the key, what was expected and what was found.

Keys (lists have one entry per joint unless stated)::

    title = "..."
    [robot]       model = "planar2", masses, lengths, com, inertias, gravity (9.81)
    [motors]      torque_constant, resistance, inductance, rotor_inertia, gear_ratio,
                  back_emf_constant (optional, defaults to torque_constant)
    [controller]  KP, KD, KV, Gamma (one per column of Φ, or one number for all), A, B,
                  epsilon, q_desired
    [motors]      optional: voltage_limit, current_limit (per joint), viscous_friction,
                  coulomb_friction (per joint), friction_side ("link"), friction_width
                  (0.01 rad/s)
    [controller]  optional: kind ("proposition1", "pd_gravity", "pid", "pi2d",
                  "adaptive_pd"), sample_time (s; absent: continuous), velocity ("measured",
                  "difference", "filter"), anti_windup (false)
    [sensors]     counts_per_revolution, encoder_side ("motor"), noise (rad),
                  velocity_noise (rad/s), seed (0); sampled loop only
    [simulation]  duration (50 s), output_interval (0.01 s),
                  initial = { q, dq, i } (zeros), solver ("compiled" or "reference"),
                  method ("LSODA", reference path), rtol (1e-8),
                  atol (1e-10), max_evaluations (2e6)
    [uncertainty] motors (0), robot (0)
    [design]      radius (1.0), bounds ("paper" or "frobenius": the form of k_g, k_c)
"""

from __future__ import annotations

import copy
import difflib
import math
import tomllib
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path
from typing import Any

import numpy as np

from rled.control.protocol import Controller
from rled.control.baselines.torque import KINDS, TorqueBaseline
from rled.control.proposition1 import Proposition1
from rled.control.sampled import VELOCITY_SOURCES, SampledProposition1
from rled.analysis.certify.uncertainty import Uncertainty
from rled.model.drives import Drives
from rled.core.errors import ParameterError, ScenarioError
from rled.model.friction import Friction
from rled.model.plant import Plant
from rled.sim.trajectory import Trajectory
from rled.model.robots.protocol import Robot, check_norm
from rled.model.robots.planar2 import PlanarTwoLink
from rled.model.robots.urdf import URDFRobot
from rled.model.sensors import Sensors
from rled.sim.compiled import simulate_compiled
from rled.sim.reference import SolverOptions, simulate
from rled.sim.zoh import simulate_sampled
from rled.core.validation import FloatArray, scalar, vector

#: The embedded scenario ``rled run`` uses when given none.
DEFAULT_SCENARIO = "paper"

_KEYS: dict[str, tuple[str, ...]] = {
    "": (
        "title",
        "robot",
        "motors",
        "controller",
        "simulation",
        "sensors",
        "uncertainty",
        "design",
    ),
    "robot": (
        "model",
        "masses",
        "lengths",
        "com",
        "inertias",
        "gravity",
        "path",
        "joints",
        "locked",
    ),
    "motors": (
        "torque_constant",
        "back_emf_constant",
        "resistance",
        "inductance",
        "rotor_inertia",
        "gear_ratio",
        "voltage_limit",
        "current_limit",
        "viscous_friction",
        "coulomb_friction",
        "friction_side",
        "friction_width",
    ),
    "controller": (
        "kind",
        "KP",
        "KD",
        "KV",
        "Gamma",
        "A",
        "B",
        "epsilon",
        "q_desired",
        "sample_time",
        "velocity",
        "anti_windup",
    ),
    "simulation": (
        "duration",
        "output_interval",
        "initial",
        "solver",
        "method",
        "rtol",
        "atol",
        "max_evaluations",
    ),
    "simulation.initial": ("q", "dq", "i"),
    "sensors": ("counts_per_revolution", "encoder_side", "noise", "velocity_noise", "seed"),
    "uncertainty": ("motors", "robot"),
    "design": ("radius", "bounds"),
}


@dataclass(frozen=True)
class Scenario:
    """A validated study: plant, controller, initial state and settings.

    Attributes
    ----------
    name : str
        Short name (embedded name or file stem), used for the output folder.
    title : str
        Human-readable description.
    plant : Plant
        Robot and drives.
    controller : Proposition1
        The regulator with its gains and Φ(q_d).
    initial_state : ndarray, shape (3n,)
        (i(0) [A], q(0) [rad], q̇(0) [rad/s]).
    duration : float
        Simulated time [s].
    output_interval : float
        Sampling period of the saved trajectory [s].
    solver : SolverOptions
        Integrator settings.
    uncertainty : Uncertainty
        Relative half-widths of the parameter box.
    radius : float
        Design radius r of condition (30), the paper's ‖x‖ < 1.
    bound_norm : str
        ``design.bounds``: the form of k_g and k_c (:data:`rled.model.robots.protocol.BOUND_NORMS`).
    kind : str
        ``controller.kind``: "proposition1" or a baseline of :mod:`rled.control.baselines.torque`
        (whose gains follow from the scenario's Proposition 1 gains).
    sample_time : float or None
        Sample time T of a sampled-data regulator [s]; ``None``: continuous time.
    velocity : str
        Velocity source of the sampled regulator ("measured", "difference", "filter").
    sensors : Sensors or None
        Encoder and noise model of the sampled loop.
    document : Mapping
        The parsed TOML document it was built from (for writing a modified copy).
    """

    name: str
    title: str
    plant: Plant
    controller: Proposition1
    initial_state: FloatArray
    duration: float
    output_interval: float
    solver: SolverOptions
    uncertainty: Uncertainty
    radius: float
    bound_norm: str = "paper"
    kind: str = "proposition1"
    sample_time: float | None = None
    velocity: str = "measured"
    sensors: Sensors | None = None
    document: Mapping[str, Any] = field(default_factory=dict, repr=False, compare=False)

    def regulator(self, kind: str) -> Controller:
        """The controller of ``kind`` ("proposition1" or a baseline) for this scenario."""
        if kind == "proposition1":
            return self.controller
        return TorqueBaseline.from_proposition1(kind, self.plant, self.controller)

    def simulate(
        self,
        controller: Controller | None = None,
        *,
        progress: Callable[[int, int], None] | None = None,
    ) -> Trajectory:
        """Run the scenario (its duration, sampling and solver) with its own regulator or
        with ``controller`` in its place.

        With ``controller.sample_time`` the scenario's Proposition 1 runs as a sampled-data
        regulator with zero-order hold (:mod:`rled.sim.zoh`); a ``controller`` given
        here always runs in continuous time.  ``progress(done, total)`` is called during
        a sampled run (the continuous one takes a fraction of a second).  A continuous
        Proposition 1 loop runs on ``simulation.solver``'s path (compiled by default);
        every other law on the reference path.
        """
        if controller is None and self.kind != "proposition1":
            controller = self.regulator(self.kind)
        if controller is None and self.sample_time is not None:
            reg = SampledProposition1(self.controller, self.sample_time, velocity=self.velocity)
            return simulate_sampled(
                self.plant,
                reg,
                self.initial_state,
                duration=self.duration,
                output_interval=self.output_interval,
                options=self.solver,
                sensors=self.sensors,
                progress=progress,
            )
        law = controller if controller is not None else self.controller
        timing = {"duration": self.duration, "output_interval": self.output_interval}
        if self.solver.solver == "compiled" and isinstance(law, Proposition1):
            return simulate_compiled(
                self.plant, law, self.initial_state, **timing, options=self.solver
            )
        return simulate(self.plant, law, self.initial_state, **timing, options=self.solver)


def embedded_scenarios() -> dict[str, str]:
    """Names of the embedded scenarios mapped to their TOML text."""
    folder = resources.files("rled") / "scenarios"
    return {
        p.name.removesuffix(".toml"): p.read_text(encoding="utf-8")
        for p in sorted(folder.iterdir(), key=lambda p: p.name.removesuffix(".toml"))
        if p.name.endswith(".toml")
    }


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
    _check_keys(doc, "")
    title = doc.get("title", name)
    if not isinstance(title, str):
        raise ScenarioError(f"title must be a string; got {title!r}")
    robot = _robot(_table(doc, "robot", required=True), base_dir)
    n = robot.n
    motors = _table(doc, "motors", required=True)
    plant = _plant(motors, robot, _drives(motors, n))
    ctrl = _table(doc, "controller", required=True)
    controller = _controller(ctrl, plant)
    kind = ctrl.get("kind", "proposition1")
    if kind not in KINDS:
        raise ScenarioError(
            f"controller.kind must be one of {', '.join(map(repr, KINDS))}; got {kind!r}"
            + _suggest(kind, KINDS)
        )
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
        t = _table(doc, "sensors")
        sensors = Sensors(
            plant.drives.gear_ratio,
            **_present(
                t, ("counts_per_revolution", "encoder_side", "noise", "velocity_noise", "seed")
            ),
        )
    sim = _table(doc, "simulation")
    duration = scalar("simulation.duration", sim.get("duration", 50.0))
    interval = scalar("simulation.output_interval", sim.get("output_interval", 0.01))
    if interval > duration:
        raise ScenarioError(
            f"simulation.output_interval must not exceed simulation.duration ({duration} s); "
            f"got {interval}"
        )
    if sample_time is not None:
        ratio = interval / sample_time
        if abs(ratio - round(ratio)) > 1e-9 * max(1.0, ratio) or round(ratio) < 1:
            raise ScenarioError(
                "simulation.output_interval must be a whole multiple of controller.sample_time "
                f"({sample_time:g} s); got {interval!r}"
            )
        if velocity not in VELOCITY_SOURCES:
            raise ScenarioError(
                f"controller.velocity must be one of {', '.join(map(repr, VELOCITY_SOURCES))}; "
                f"got {velocity!r}"
            )
    solver = SolverOptions(**_present(sim, ("solver", "method", "rtol", "atol", "max_evaluations")))
    uncertainty = Uncertainty(**_present(_table(doc, "uncertainty"), ("motors", "robot")))
    radius = scalar("design.radius", _table(doc, "design").get("radius", 1.0))
    bound_norm = _table(doc, "design").get("bounds", "paper")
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


def _planar2(t: Mapping[str, Any], base_dir: Path) -> Robot:
    for key in ("path", "joints", "locked"):
        if key in t:
            raise ScenarioError(f"robot.{key} applies to robot.model = 'urdf' only")
    v = {
        k: vector(f"robot.{k}", _required(t, "robot", k), length=2)
        for k in ("masses", "lengths", "com", "inertias")
    }
    return PlanarTwoLink(
        masses=v["masses"],
        lengths=v["lengths"],
        com=v["com"],
        inertias=v["inertias"],
        gravity_acceleration=t.get("gravity", 9.81),
    )


def _urdf(t: Mapping[str, Any], base_dir: Path) -> Robot:
    for key in t:
        if key not in ("model", "path", "joints", "locked"):
            raise ScenarioError(
                f"robot.{key} does not apply to robot.model = 'urdf' (the URDF "
                "file holds the robot's parameters)"
            )
    path = _required(t, "robot", "path")
    if not isinstance(path, str):
        raise ScenarioError(f"robot.path must be a file path string; got {path!r}")
    joints = t.get("joints")
    if joints is not None and (
        not isinstance(joints, list) or not joints or not all(isinstance(j, str) for j in joints)
    ):
        raise ScenarioError(f"robot.joints must be a list of URDF joint names; got {joints!r}")
    locked = t.get("locked", {})
    if not isinstance(locked, dict) or not all(
        isinstance(v, int | float) and not isinstance(v, bool) and math.isfinite(v)
        for v in locked.values()
    ):
        raise ScenarioError(f"robot.locked must be a table of joint angles in rad; got {locked!r}")
    return URDFRobot(
        base_dir / path,
        joints=None if joints is None else tuple(joints),
        locked=tuple((str(k), float(v)) for k, v in locked.items()),
    )


#: Robot models a scenario can name, each a builder from its [robot] table and the folder
#: relative paths start from.
ROBOT_MODELS: dict[str, Callable[[Mapping[str, Any], Path], Robot]] = {
    "planar2": _planar2,
    "urdf": _urdf,
}


def _robot(t: Mapping[str, Any], base_dir: Path) -> Robot:
    model = _required(t, "robot", "model")
    if not isinstance(model, str) or model not in ROBOT_MODELS:
        raise ScenarioError(
            f"robot.model must be one of {', '.join(map(repr, ROBOT_MODELS))}; got {model!r}"
            + _suggest(model, ROBOT_MODELS)
        )
    return ROBOT_MODELS[model](t, base_dir)


def _drives(t: Mapping[str, Any], n: int) -> Drives:
    fields = ("torque_constant", "resistance", "inductance", "rotor_inertia", "gear_ratio")
    values = {k: vector(f"motors.{k}", _required(t, "motors", k), length=n) for k in fields}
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
    elif isinstance(robot, URDFRobot) and (own := robot.friction()) is not None:
        friction = own  # the URDF's own <dynamics>, when motors.* sets none
    elif "friction_width" in t or "friction_side" in t:
        raise ScenarioError(
            "motors.friction_width and motors.friction_side need "
            "motors.viscous_friction or motors.coulomb_friction"
        )
    return Plant(
        robot,
        drives,
        friction=friction,
        voltage_limit=t.get("voltage_limit"),
        current_limit=t.get("current_limit"),
    )


def _controller(t: Mapping[str, Any], plant: Plant) -> Proposition1:
    n = plant.n
    q_d = vector(
        "controller.q_desired", _required(t, "controller", "q_desired"), length=n, sign="finite"
    )
    gains = {k: _required(t, "controller", k) for k in ("KP", "KD", "KV", "Gamma", "A", "B")}
    if isinstance(gains["Gamma"], int | float) and not isinstance(gains["Gamma"], bool):
        gains["Gamma"] = [gains["Gamma"]] * plant.m  # one number: the same for every column
    return Proposition1(
        **gains,
        epsilon=_required(t, "controller", "epsilon"),
        q_desired=q_d,
        phi_desired=plant.regressor(q_d),
        voltage_limit=plant.voltage_limit,
        anti_windup=t.get("anti_windup", False),
    )


def _initial(sim: Mapping[str, Any], n: int) -> FloatArray:
    init = sim.get("initial", {})
    if not isinstance(init, dict):
        raise ScenarioError(f"simulation.initial must be a table {{ q, dq, i }}; got {init!r}")
    _check_keys(init, "simulation.initial")
    parts = {
        k: vector(f"simulation.initial.{k}", init[k], length=n, sign="finite")
        if k in init
        else np.zeros(n)
        for k in ("i", "q", "dq")
    }
    return np.concatenate((parts["i"], parts["q"], parts["dq"]))


# -- small checks -------------------------------------------------------------------------
def _table(doc: Mapping[str, Any], key: str, *, required: bool = False) -> Mapping[str, Any]:
    if key not in doc:
        if required:
            expected = ", ".join(_KEYS[key])
            raise ScenarioError(f"[{key}] is missing (expected a table with {expected})")
        return {}
    value = doc[key]
    if not isinstance(value, dict):
        raise ScenarioError(f"{key} must be a table; got {value!r}")
    _check_keys(value, key)
    return value


def _required(t: Mapping[str, Any], table: str, key: str) -> Any:
    if key not in t:
        raise ScenarioError(f"{table}.{key} is missing")
    return t[key]


def _present(t: Mapping[str, Any], keys: tuple[str, ...]) -> dict[str, Any]:
    """The entries of ``t`` among ``keys`` (absent ones take the dataclass defaults)."""
    return {k: t[k] for k in keys if k in t}


def _check_keys(t: Mapping[str, Any], table: str) -> None:
    known = _KEYS[table]
    for key in t:
        if key not in known:
            full = f"{table}.{key}" if table else key
            raise ScenarioError(
                f"{full} is not a known key{_suggest(key, known)}; "
                f"known keys{' of [' + table + ']' if table else ''}: {', '.join(known)}"
            )


def _suggest(word: object, choices: Any) -> str:
    close = difflib.get_close_matches(str(word), list(choices), n=1, cutoff=0.5)
    return f" (did you mean {close[0]!r}?)" if close else ""


def scenario_toml(sc: Scenario, *, controller: Proposition1, title: str) -> str:
    """TOML text of ``sc`` with the gains of ``controller`` and a new title.

    Written with ``tomli_w`` (the standard library reads TOML but does not write it).
    """
    import tomli_w

    doc = copy.deepcopy(dict(sc.document))
    doc["title"] = title
    table = dict(doc.get("controller", {}))
    for key in ("KP", "KD", "KV", "Gamma", "A", "B"):
        table[key] = [float(v) for v in getattr(controller, key)]
    table["epsilon"] = float(controller.epsilon)
    table["q_desired"] = [float(v) for v in controller.q_desired]
    doc["controller"] = table
    return tomli_w.dumps(doc)
