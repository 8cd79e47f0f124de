"""Parameter uncertainty: the box of plants the design must cover.

Remark 2 of the paper proposes 0.90 × the smallest and 1.10 × the largest nominal
value, i.e. a relative half-width of 0.10 on each motor parameter.  Datasheets give
different tolerances per quantity (R ±10-15 %, K_t ±10 %, L ±30 % are typical) and an
identification gives intervals, so besides the two blanket half-widths (``motors``,
``robot``) each parameter kind takes its own width, in one of three forms:

* a relative half-width δ ∈ [0, 1) for every joint (``resistance = 0.15``);
* one relative half-width per joint or link (``resistance = [0.15, 0.1]``);
* absolute intervals, one [lo, hi] per joint or link, each holding the nominal value
  (``resistance = [[2.1, 2.5], [1.1, 1.3]]``, in the parameter's SI unit).

K_a, R, L default to ``motors``; the robot kinds (masses, com, inertias) to ``robot``;
the rotor inertia to exact.  K_e follows K_a (K_e = K_a · K_e₀/K_a₀, the
power-conservation fact) unless ``back_emf_constant`` is given, which makes it an
independent parameter.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field, fields, replace
from typing import Any, TypeAlias

import numpy as np

from rled.core.errors import ParameterError
from rled.core.interval import Interval
from rled.core.validation import FloatArray, scalar
from rled.model.drives import Drives
from rled.model.plant import Plant
from rled.model.robots.protocol import RobotBounds

#: Motor parameter kinds, by their ``[motors]`` key.
MOTOR_KINDS = ("torque_constant", "resistance", "inductance", "back_emf_constant", "rotor_inertia")
#: Robot parameter kinds, by their key in a robot's ``box_parameters``.
ROBOT_KINDS = ("masses", "com", "inertias")
KINDS = MOTOR_KINDS + ROBOT_KINDS
#: Kinds that may be zero (a rotor without inertia, a centre of mass on the axis).
_MAY_BE_ZERO = ("rotor_inertia", "com")

#: One kind's width: relative (one for all, or per joint) or absolute intervals.
Width: TypeAlias = float | tuple[float, ...] | tuple[tuple[float, float], ...]


@dataclass(frozen=True)
class Uncertainty:
    """The uncertainty box, as half-widths per parameter kind.

    Parameters
    ----------
    motors : float
        Relative half-width on each joint's K_a, R and L (p ∈ [(1−δ)p₀, (1+δ)p₀]).
    robot : float
        Relative half-width on link masses, centre-of-mass distances and inertias.
    prefix : str
        Name used in error messages ("uncertainty.").
    torque_constant, resistance, inductance, back_emf_constant, rotor_inertia : Width, optional
        Per-kind widths of the motors (module docstring); they replace ``motors`` for
        that kind.
    masses, com, inertias : Width, optional
        Per-kind widths of the robot; they replace ``robot`` for that kind.
    """

    motors: float = 0.0
    robot: float = 0.0
    prefix: str = "uncertainty."
    torque_constant: Width | None = field(default=None, kw_only=True)
    resistance: Width | None = field(default=None, kw_only=True)
    inductance: Width | None = field(default=None, kw_only=True)
    back_emf_constant: Width | None = field(default=None, kw_only=True)
    rotor_inertia: Width | None = field(default=None, kw_only=True)
    masses: Width | None = field(default=None, kw_only=True)
    com: Width | None = field(default=None, kw_only=True)
    inertias: Width | None = field(default=None, kw_only=True)

    def __post_init__(self) -> None:
        for key in ("motors", "robot"):
            object.__setattr__(self, key, _relative(self.prefix + key, getattr(self, key)))
        for key in KINDS:
            value = getattr(self, key)
            if value is not None:
                object.__setattr__(self, key, _width(self.prefix + key, value))

    # -- the widths -------------------------------------------------------------------
    def width(self, kind: str) -> Width:
        """The width of ``kind`` (:data:`KINDS`), its blanket default filled in.

        Parameters
        ----------
        kind : str
            A parameter kind.
        """
        value = getattr(self, kind)
        if value is not None:
            return value  # type: ignore[no-any-return]
        if kind in ("torque_constant", "resistance", "inductance"):
            return self.motors
        if kind in ROBOT_KINDS:
            return self.robot
        return 0.0

    def uncertain(self, kind: str) -> bool:
        """Whether ``kind`` varies at all (K_e also varies with K_a when tied to it).

        Parameters
        ----------
        kind : str
            A parameter kind.
        """
        w = self.width(kind)
        if kind == "back_emf_constant" and self.back_emf_constant is None:
            return self.uncertain("torque_constant")
        if isinstance(w, float):
            return w > 0.0
        return any((x[0] < x[1]) if isinstance(x, tuple) else x > 0.0 for x in w)

    def varies_alone(self, kind: str) -> bool:
        """Whether ``kind`` varies as a parameter of its own (a K_e tied to K_a does not).

        Parameters
        ----------
        kind : str
            A parameter kind.
        """
        tied = kind == "back_emf_constant" and self.back_emf_constant is None
        return self.uncertain(kind) and not tied

    @property
    def exact(self) -> bool:
        """No parameter varies: the box is the nominal plant."""
        return not any(self.uncertain(k) for k in KINDS)

    def interval(self, kind: str, nominal: Any) -> Interval:
        """The range of ``kind`` per joint or link around ``nominal``.

        Parameters
        ----------
        kind : str
            A parameter kind (not a tied K_e: see :meth:`MotorBox.around`).
        nominal : array_like, shape (n,)
            The nominal values (SI).

        Raises
        ------
        ParameterError
            Per-joint widths of the wrong length, or an interval that excludes the
            nominal value.
        """
        p = np.asarray(nominal, dtype=float)
        w = self.width(kind)
        name = self.prefix + kind
        if not isinstance(w, float) and len(w) != p.size:
            raise ParameterError(
                f"{name} must have one entry per joint or link ({p.size}); got {len(w)}"
            )
        if isinstance(w, float) or not isinstance(w[0], tuple):
            ends = p * (1.0 - np.array(w, dtype=float)), p * (1.0 + np.array(w, dtype=float))
            return Interval(np.minimum(*ends), np.maximum(*ends))
        lo, hi = np.array(w, dtype=float).T
        for j in range(p.size):
            if not lo[j] <= p[j] <= hi[j]:
                raise ParameterError(
                    f"{name}[{j + 1}]: the interval [{lo[j]:g}, {hi[j]:g}] must hold the "
                    f"nominal value; got nominal {p[j]:g}"
                )
        return Interval(lo, hi)

    def scaled(self, kinds: tuple[str, ...], delta: float) -> Uncertainty:
        """A copy with every kind of ``kinds`` (or ``"motors"``/``"robot"``) at δ.

        Parameters
        ----------
        kinds : tuple of str
            Kinds of :data:`KINDS`, or the blanket names.
        delta : float
            The relative half-width they take.
        """
        values = {f.name: getattr(self, f.name) for f in fields(self)}
        for k in kinds:
            values[k] = delta
            if k == "motors":
                values.update({m: None for m in ("torque_constant", "resistance", "inductance")})
            if k == "robot":
                values.update({r: None for r in ROBOT_KINDS})
        return Uncertainty(**values)

    def narrowed(self, kind: str, factor: float, nominal: Any) -> Uncertainty:
        """A copy with ``kind``'s range shrunk towards the nominal value by ``factor``
        (0: known exactly; ½: half the width), kept in the form it was given.

        Parameters
        ----------
        kind : str
            A parameter kind (:data:`KINDS`).
        factor : float
            Multiplies each end's distance from the nominal value.
        nominal : array_like, shape (n,)
            The nominal values (for absolute intervals).
        """
        w = self.width(kind)
        if isinstance(w, float) or not isinstance(w[0], tuple):
            new: Width = factor * w if isinstance(w, float) else tuple(factor * float(x) for x in w)
        else:
            p = np.asarray(nominal, dtype=float)
            iv = self.interval(kind, p)
            new = tuple(
                (float(c - factor * (c - a)), float(c + factor * (b - c)))
                for a, b, c in zip(iv.lo, iv.hi, p, strict=True)
            )
        values: dict[str, Any] = {kind: new}
        return replace(self, **values)

    def relative_half_width(self, kind: str, nominal: Any) -> float:
        """The largest relative distance of ``kind``'s range from its nominal value.

        Parameters
        ----------
        kind : str
            A parameter kind (:data:`KINDS`).
        nominal : array_like, shape (n,)
            The nominal values.
        """
        p = np.asarray(nominal, dtype=float)
        iv = self.interval(kind, p)
        safe = np.where(p != 0.0, np.abs(p), 1.0)
        return float(np.max(np.maximum(p - iv.lo, iv.hi - p) / safe))

    def as_dict(self) -> dict[str, Any]:
        """The widths as given (JSON-ready): the blankets and each kind set explicitly."""
        out: dict[str, Any] = {"motors": self.motors, "robot": self.robot}
        for k in KINDS:
            value = getattr(self, k)
            if value is not None:
                out[k] = (
                    [list(x) if isinstance(x, tuple) else x for x in value]
                    if isinstance(value, tuple)
                    else value
                )
        return out

    def describe(self) -> str:
        """One line for reports: the blankets, then each kind set explicitly."""
        parts = [f"motors ±{100 * self.motors:g} %", f"robot ±{100 * self.robot:g} %"]
        for k in KINDS:
            value = getattr(self, k)
            if isinstance(value, float):
                parts.append(f"{k} ±{100 * value:g} %")
            elif value is not None and isinstance(value[0], tuple):
                parts.append(f"{k} in " + ", ".join(f"[{a:g}, {b:g}]" for a, b in value))
            elif value is not None:
                parts.append(f"{k} ±(" + ", ".join(f"{100 * v:g}" for v in value) + ") %")
        return ", ".join(parts)

    # -- what the certificate uses ----------------------------------------------------
    def reflected_inertia(self, drives: Drives) -> Interval:
        """N J N [kg m²] over the box (the rotor inertia's width).

        Parameters
        ----------
        drives : Drives
            Nominal drives.
        """
        iv = self.interval("rotor_inertia", drives.rotor_inertia)
        return Interval(drives.gear_ratio**2 * iv.lo, drives.gear_ratio**2 * iv.hi)

    def robot_box(self, plant: Plant) -> dict[str, Interval]:
        """The robot's box parameters that vary, each as an interval per link.

        Parameters
        ----------
        plant : Plant
            Nominal plant.

        Raises
        ------
        ParameterError
            A robot kind varies but the robot has no such box parameter.
        """
        params = plant.robot.box_parameters()
        out = {}
        for k in ROBOT_KINDS:
            if not self.uncertain(k):
                continue
            if k not in params:
                raise ParameterError(
                    f"{self.prefix}{k}: this robot has no {k!r} box parameter; it has "
                    f"{', '.join(params) or 'none'}"
                )
            out[k] = self.interval(k, params[k])
        return out

    def robot_bounds(self, plant: Plant, norm: str = "paper") -> RobotBounds:
        """d_m, d_M, k_g, k_c over the robot box and the rotor inertias' range.

        Parameters
        ----------
        plant : Plant
            Nominal plant.
        norm : {"paper", "frobenius"}
            Form of k_g and k_c.
        """
        return plant.robot.bounds(self.reflected_inertia(plant.drives), self.robot_box(plant), norm)

    def gravity_range(self, plant: Plant) -> Interval:
        """π (the robot's gravity parameters) over the robot box.

        Parameters
        ----------
        plant : Plant
            Nominal plant.
        """
        return Interval(*plant.robot.gravity_parameter_range(self.robot_box(plant)))


def _relative(name: str, value: Any) -> float:
    v = scalar(name, value, sign="nonnegative")
    if v >= 1.0:
        raise ParameterError(f"{name} must be a relative half-width in [0, 1); got {value!r}")
    return v


def _width(name: str, value: Any) -> Width:
    """``value`` as a :data:`Width`, or a one-line error naming ``name``."""
    if not isinstance(value, list | tuple):
        return _relative(name, value)
    if not value:
        raise ParameterError(f"{name} must be a half-width, a list of them or of [lo, hi]; got []")
    if not all(isinstance(x, list | tuple) for x in value):
        return tuple(_relative(f"{name}[{j + 1}]", x) for j, x in enumerate(value))
    out = []
    for j, pair in enumerate(value):
        where = f"{name}[{j + 1}]"
        if not isinstance(pair, list | tuple) or len(pair) != 2:
            raise ParameterError(f"{where} must be an interval [lo, hi]; got {pair!r}")
        lo = scalar(where, pair[0], sign="finite")
        hi = scalar(where, pair[1], sign="finite")
        least = 0.0 if name.rsplit(".", 1)[-1] in _MAY_BE_ZERO else math.nextafter(0.0, 1.0)
        if not least <= lo <= hi:
            raise ParameterError(
                f"{where} must be an interval [lo, hi] with {'0' if least == 0 else '0 <'} "
                f"{'≤ ' if least == 0 else ''}lo ≤ hi; got {list(pair)!r}"
            )
        out.append((lo, hi))
    return tuple(out)


@dataclass(frozen=True, kw_only=True)
class MotorBox:
    """Per-joint ranges of the lumped motor quantities Remark 2 works with.

    From the ranges of K_a, R, L and K_e (:meth:`Uncertainty.interval`), Remark 2's
    procedure needs bounds on L R⁻¹, K_b and K_m R⁻¹.  Each range below is the interval
    extension of that quantity over the box (exact up to outward rounding, as each
    parameter appears once); treating the three as independent encloses every plant of
    the box (a superset, hence sound).

    Attributes
    ----------
    x : Interval, shape (n,)
        L/R [s].
    Kb : Interval, shape (n,)
        K_b = N K_e [V s/rad].
    kmr : Interval, shape (n,)
        K_m/R = N K_a/R [N m/(V)].
    resistance : Interval, shape (n,)
        R [Ω].
    """

    x: Interval
    Kb: Interval
    kmr: Interval
    resistance: Interval

    @classmethod
    def around(cls, drives: Drives, uncertainty: Uncertainty | None = None) -> MotorBox:
        """The box of ``uncertainty`` (none: the nominal values) around ``drives``.

        Parameters
        ----------
        drives : Drives
            Nominal drives.
        uncertainty : Uncertainty, optional
            The widths.
        """
        unc = uncertainty if uncertainty is not None else Uncertainty()
        ka = unc.interval("torque_constant", drives.torque_constant)
        r = unc.interval("resistance", drives.resistance)
        inductance = unc.interval("inductance", drives.inductance)
        if unc.back_emf_constant is None:
            ke = ka * (drives.back_emf_constant / drives.torque_constant)
        else:
            ke = unc.interval("back_emf_constant", drives.back_emf_constant)
        n_gear = drives.gear_ratio
        return cls(x=inductance / r, Kb=ke * n_gear, kmr=ka * n_gear / r, resistance=r)


def nominal_values(plant: Plant, kind: str) -> FloatArray | None:
    """The nominal values of ``kind`` per joint or link (``None``: the robot has no such
    box parameter).

    Parameters
    ----------
    plant : Plant
        Nominal plant.
    kind : str
        A parameter kind (:data:`KINDS`).
    """
    if kind in ROBOT_KINDS:
        params = plant.robot.box_parameters()
        return np.asarray(params[kind]) if kind in params else None
    return np.asarray(getattr(plant.drives, kind))


def parameter_ranges(unc: Uncertainty, plant: Plant) -> dict[str, tuple[FloatArray, FloatArray]]:
    """Every uncertain physical parameter's range per joint or link, by kind.

    Parameters
    ----------
    unc : Uncertainty
        The widths.
    plant : Plant
        Nominal plant.
    """
    out: dict[str, tuple[FloatArray, FloatArray]] = {}
    for k in MOTOR_KINDS:
        if unc.varies_alone(k):
            iv = unc.interval(k, nominal_values(plant, k))
            out[k] = (iv.lo, iv.hi)
    box: Mapping[str, Interval] = unc.robot_box(plant)
    out.update({k: (iv.lo, iv.hi) for k, iv in box.items()})
    return out
