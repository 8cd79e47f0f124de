"""Sampling plants from the scenario's uncertainty box, from one seed.

Every uncertain physical parameter is drawn uniformly and independently in its box:
K_a, R, L of each joint for ``[uncertainty] motors`` (K_e follows K_a, the
power-conservation fact) and, for ``[uncertainty] robot``, the robot's own box
parameters (each link's mass, centre-of-mass distance and inertia for the two-link arm).
All N draws come from one generator seeded with ``seed`` before anything runs, so a
sample's parameters do not depend on chunking, workers, interruption or resumption.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, replace

import numpy as np

from rled.core.errors import ParameterError
from rled.core.validation import FloatArray
from rled.io.scenario import Scenario
from rled.model.drives import Drives
from rled.model.plant import Plant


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
    half_width : float
        Relative half-width of its interval.
    """

    table: str
    key: str
    joint: int
    nominal: float
    half_width: float

    @property
    def name(self) -> str:
        """Scenario name with a 1-based joint index, e.g. ``motors.resistance[1]``."""
        return f"{self.table}.{self.key}[{self.joint + 1}]"


def uncertain_parameters(sc: Scenario) -> list[Parameter]:
    """The parameters the box varies, in a fixed order: each joint's K_a, R, L, then the
    robot's own box parameters (:meth:`rled.model.robots.protocol.Robot.box_parameters`).

    Parameters
    ----------
    sc : Scenario
        The scenario and its ``[uncertainty]``.

    Raises
    ------
    ParameterError
        The scenario has no uncertainty, or robot uncertainty on a robot model whose
        parameters cannot be varied here.
    """
    out = []
    n = sc.plant.n
    d = sc.plant.drives
    if sc.uncertainty.motors > 0:
        for key in ("torque_constant", "resistance", "inductance"):
            out += [
                Parameter(
                    table="motors", key=key, joint=j, nominal=float(getattr(d, key)[j]),
                    half_width=sc.uncertainty.motors,
                )
                for j in range(n)
            ]  # fmt: skip
    if sc.uncertainty.robot > 0:
        box = sc.plant.robot.box_parameters()
        if not box:
            raise ParameterError(
                "uncertainty.robot sampling needs a robot whose parameter box is modelled "
                "(robot.model = 'planar2'); this robot has none"
            )
        for key, values in box.items():
            out += [
                Parameter(
                    table="robot", key=key, joint=j, nominal=float(v),
                    half_width=sc.uncertainty.robot,
                )
                for j, v in enumerate(values)
            ]  # fmt: skip
    if not out:
        raise ParameterError(
            "montecarlo needs an uncertainty box: uncertainty.motors or uncertainty.robot "
            "must be above 0; got both 0"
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
    nominal = np.array([p.nominal for p in params])
    width = np.array([p.half_width for p in params])
    return np.asarray(nominal * (1.0 + width * u))


def sample_plant(plant: Plant, params: Sequence[Parameter], values: FloatArray) -> Plant:
    """``plant`` with one sample's parameter values (K_e follows K_a).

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
    drives = Drives(
        torque_constant=ka,
        resistance=m.get("resistance", d.resistance),
        inductance=m.get("inductance", d.inductance),
        rotor_inertia=d.rotor_inertia,
        gear_ratio=d.gear_ratio,
        back_emf_constant=d.back_emf_constant * ka / d.torque_constant,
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
