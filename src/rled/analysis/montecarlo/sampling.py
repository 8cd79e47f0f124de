"""Sampling plants from the scenario's uncertainty box, from one seed.

Every uncertain physical parameter is drawn uniformly and independently in its range
(:func:`rled.model.uncertainty.parameter_ranges`): K_a, R, L (and K_e when
``back_emf_constant`` is given, else K_e follows K_a, the power-conservation fact) and
the rotor inertia of each joint, and the robot's box parameters (each link's mass,
centre-of-mass distance and inertia).  All N draws come from one generator seeded with
``seed`` before anything runs, so a sample's parameters do not depend on chunking,
workers, interruption or resumption.
"""

from __future__ import annotations

import warnings
from collections.abc import Sequence
from dataclasses import dataclass, replace

import numpy as np

from rled.core.errors import ParameterError, RLEDWarning
from rled.core.validation import FloatArray
from rled.model.drives import Drives
from rled.model.plant import Plant
from rled.model.uncertainty import MOTOR_KINDS, parameter_ranges
from rled.sim.scenario import Scenario


@dataclass(frozen=True, kw_only=True)
class Parameter:
    """One uncertain parameter.

    Parameters
    ----------
    table : {"motors", "robot"}
        Its scenario table.
    key : str
        Its key in that table.
    joint : int
        Joint (or link) index, 0-based.
    nominal : float
        The nominal value (SI).
    lo, hi : float
        Its range (SI).
    """

    table: str
    key: str
    joint: int
    nominal: float
    lo: float
    hi: float

    @property
    def name(self) -> str:
        """Scenario name with a 1-based joint index, e.g. ``motors.resistance[1]``."""
        return f"{self.table}.{self.key}[{self.joint + 1}]"


def uncertain_parameters(sc: Scenario) -> list[Parameter]:
    """The parameters the box varies, in a fixed order: each joint's K_a, R, L (then K_e
    and the rotor inertia where they vary), then the robot's box parameters
    (:meth:`rled.model.robots.protocol.Robot.box_parameters`), joints fastest.

    Parameters
    ----------
    sc : Scenario
        The scenario and its ``[uncertainty]``.

    Raises
    ------
    ParameterError
        The scenario has no uncertainty, or a width that does not fit its parameter.
    """
    nominal: dict[str, object] = dict(vars(sc.plant.drives)) | dict(sc.plant.robot.box_parameters())
    out = []
    for key, (lo, hi) in parameter_ranges(sc.uncertainty, sc.plant).items():
        values = np.asarray(nominal[key], dtype=float)
        table = "motors" if key in MOTOR_KINDS else "robot"
        out += [
            Parameter(
                table=table, key=key, joint=j, nominal=float(values[j]), lo=float(lo[j]),
                hi=float(hi[j]),
            )
            for j in range(values.size)
            if hi[j] > lo[j]
        ]  # fmt: skip
    if not out:
        raise ParameterError(
            "montecarlo needs an uncertainty box: some [uncertainty] width must be above 0; "
            "got none"
        )
    return out


def draw(params: Sequence[Parameter], samples: int, seed: int) -> FloatArray:
    """All parameter values, shape (samples, len(params)), uniform in the box.

    Parameters
    ----------
    params : sequence of Parameter
        From :func:`uncertain_parameters`.
    samples : int
        N.
    seed : int
        Seed of the one generator every draw comes from.
    """
    rng = np.random.default_rng(seed)
    u = rng.uniform(-1.0, 1.0, size=(samples, len(params)))
    lo = np.array([p.lo for p in params])
    hi = np.array([p.hi for p in params])
    return np.asarray(lo + 0.5 * (u + 1.0) * (hi - lo))


def sample_plant(plant: Plant, params: Sequence[Parameter], values: FloatArray) -> Plant:
    """``plant`` with one sample's parameter values (K_e follows K_a unless drawn).

    Parameters
    ----------
    plant : Plant
        The nominal plant.
    params : sequence of Parameter
        From :func:`uncertain_parameters`.
    values : ndarray, shape (len(params),)
        One row of :func:`draw`.
    """
    d, robot = plant.drives, plant.robot
    fields: dict[str, dict[str, FloatArray]] = {"motors": {}, "robot": {}}
    for p, v in zip(params, values, strict=True):
        table = fields[p.table]
        if p.key not in table:
            source = vars(d) if p.table == "motors" else robot.box_parameters()
            table[p.key] = np.array(source[p.key], dtype=float)
        table[p.key][p.joint] = v
    m = fields["motors"]
    ka = m.get("torque_constant", d.torque_constant)
    with warnings.catch_warnings():  # a K_e drawn apart from K_a: the box the user gave
        warnings.simplefilter("ignore", RLEDWarning)
        drives = Drives(
            torque_constant=ka,
            resistance=m.get("resistance", d.resistance),
            inductance=m.get("inductance", d.inductance),
            rotor_inertia=m.get("rotor_inertia", d.rotor_inertia),
            gear_ratio=d.gear_ratio,
            back_emf_constant=m.get(
                "back_emf_constant", d.back_emf_constant * ka / d.torque_constant
            ),
        )
    if fields["robot"]:
        robot = robot.with_parameters(fields["robot"])
    return replace(plant, robot=robot, drives=drives)


def sample_scenario(sc: Scenario, params: Sequence[Parameter], values: FloatArray) -> Scenario:
    """``sc`` with one sample's parameter values in its plant (:func:`sample_plant`).

    Parameters
    ----------
    sc : Scenario
        The scenario.
    params : sequence of Parameter
        From :func:`uncertain_parameters`.
    values : ndarray, shape (len(params),)
        One row of :func:`draw`.
    """
    return replace(sc, plant=sample_plant(sc.plant, params, values))
