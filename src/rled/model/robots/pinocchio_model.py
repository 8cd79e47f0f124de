"""Reading a URDF into a Pinocchio model of the actuated revolute chain.

Pinocchio parses the file; joints outside the actuated chain are locked at their angles
(``buildReducedModel``), and anything but revolute joints is refused (the paper's model
is for revolute joints).
"""

from __future__ import annotations

import math
import os
import sys
import tempfile
from collections.abc import Callable, Iterator, Mapping
from contextlib import contextmanager
from pathlib import Path
from typing import Any
from xml.etree import ElementTree

from rled.core.errors import MissingDependencyError, ParameterError, ScenarioError
from rled.core.validation import NUMBER, required


def pinocchio() -> Any:
    """The ``pinocchio`` module, imported on first use.

    Raises
    ------
    MissingDependencyError
        Pinocchio is not installed (the ``urdf`` extra).
    """
    try:
        import pinocchio as pin
    except ImportError:
        raise MissingDependencyError(
            "robot.model = 'urdf' needs Pinocchio, which is not installed: "
            "pip install 'rled[urdf]'",
            package="pin",
        ) from None
    return pin


def revolute_model(
    path: Path, joints: tuple[str, ...] | None, locked: dict[str, float], name: str
) -> Any:
    """The Pinocchio model of the chain ``joints`` of the URDF at ``path``.

    Parameters
    ----------
    path : Path
        The URDF file.
    joints : tuple of str, optional
        The actuated chain (all joints when ``None``).
    locked : dict of str to float
        Angles [rad] of locked joints (0 when not given).
    name : str
        Names the robot in messages ("robot.path").

    Raises
    ------
    MissingDependencyError
        Pinocchio is not installed.
    ParameterError
        No such file, a malformed file, an unknown joint name, or a joint that is not
        revolute.
    """
    pin = pinocchio()
    if not path.is_file():
        raise ParameterError(f"{name}: URDF file {str(path)!r} does not exist")
    check_numbers(path, name)
    with _captured_stderr() as said:
        try:
            model = pin.buildModelFromUrdf(str(path))
        except (RuntimeError, ValueError) as exc:
            error: str | None = str(exc).strip() or type(exc).__name__
        else:
            error = None
    if error is not None:
        first = (said() or error).splitlines()[0]
        raise ParameterError(f"{name}: cannot read URDF {str(path)!r} ({first})")
    if model.nv == 0:
        raise ParameterError(f"{name}: URDF {str(path)!r} has no movable joint")
    model = _reduce(model, joints, locked, str(path))
    for jid in range(1, model.njoints):
        kind = model.joints[jid].shortname()
        if "Revolute" not in kind and not kind.startswith("JointModelR"):
            raise ParameterError(
                f"{name}: joint {model.names[jid]!r} in {str(path)!r} is {kind}; the "
                "paper's model is for revolute joints only"
            )
    return model


#: The numeric attributes of the elements that enter the dynamics: (element path from a
#: link or joint, attributes, how many numbers each, whether they must be ≥ 0).
_NUMERIC = (
    ("link", "inertial/mass", ("value",), 1, True),
    ("link", "inertial/inertia", ("ixx", "ixy", "ixz", "iyy", "iyz", "izz"), 1, False),
    ("link", "inertial/origin", ("xyz", "rpy"), 3, False),
    ("joint", "origin", ("xyz", "rpy"), 3, False),
    ("joint", "axis", ("xyz",), 3, False),
    ("joint", "limit", ("lower", "upper"), 1, False),
    ("joint", "limit", ("effort", "velocity"), 1, True),
    ("joint", "dynamics", ("damping", "friction"), 1, True),
)


def check_numbers(path: Path, name: str) -> None:
    """Refuse a URDF whose dynamic parameters are not finite numbers.

    urdfdom drops an attribute it cannot read (``<mass value="nan"/>`` or ``"heavy"``)
    with a message on stderr and goes on with a default (a zero mass), so a robot
    would be certified with a link missing; here every numeric attribute of the
    inertial, joint-origin, axis, limit and dynamics elements is read first.

    Parameters
    ----------
    path : Path
        The URDF file.
    name : str
        Names the robot in messages ("robot.path").

    Raises
    ------
    ParameterError
        Naming the link or joint, the element and attribute, and the value found.
    """
    try:
        root = ElementTree.parse(path).getroot()
    except (ElementTree.ParseError, UnicodeDecodeError, OSError) as exc:
        raise ParameterError(f"{name}: cannot read URDF {str(path)!r} ({exc})") from None
    for kind, where, attrs, count, nonnegative in _NUMERIC:
        for owner in root.iter(kind):
            for element in owner.findall(where):
                for attr in attrs:
                    text = element.get(attr)
                    if text is None:
                        continue
                    parts = text.split()
                    ok = len(parts) == count and all(NUMBER.fullmatch(p) for p in parts)
                    if ok and nonnegative:
                        ok = float(parts[0]) >= 0.0
                    if not ok or not all(math.isfinite(float(p)) for p in parts):
                        what = (f"{count} finite numbers" if count > 1 else
                                "a finite number" + (" ≥ 0" if nonnegative else ""))  # fmt: skip
                        raise ParameterError(
                            f"{name}: URDF {str(path)!r}, {kind} {owner.get('name')!r}: "
                            f"<{where.rpartition('/')[2]} {attr}> must be {what}; got {text!r}"
                        )


def urdf_table(t: Mapping[str, Any]) -> tuple[str, list[str] | None, dict[str, float]]:
    """``robot.path``, ``robot.joints`` and ``robot.locked`` of a ``model = "urdf"`` table,
    validated (:class:`~rled.core.errors.ScenarioError` naming the key).

    Parameters
    ----------
    t : Mapping
        The ``[robot]`` table.
    """
    for key in t:
        if key not in ("model", "path", "joints", "locked"):
            raise ScenarioError(
                f"robot.{key} does not apply to robot.model = 'urdf' (the URDF "
                "file holds the robot's parameters)"
            )
    path = required(t, "robot", "path")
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
    return path, joints, locked


def configuration(model: Any, q: Any) -> Any:
    """Pinocchio configuration for joint angles q (cos, sin for continuous joints).

    Parameters
    ----------
    model : pinocchio.Model
        The model.
    q : ndarray, shape (nv,)
        Joint angles [rad].
    """
    import numpy as np

    if model.nq == model.nv:
        return np.array(q, dtype=float)
    out = np.empty(model.nq)
    for jid in range(1, model.njoints):
        j = model.joints[jid]
        angle = q[j.idx_v]
        if j.nq == 2:
            out[j.idx_q : j.idx_q + 2] = (math.cos(angle), math.sin(angle))
        else:
            out[j.idx_q] = angle
    return out


@contextmanager
def _captured_stderr() -> Iterator[Callable[[], str]]:
    """Capture what C++ code writes to file descriptor 2 (the URDF parser prints its
    errors there), so the user sees one line, not the parser's own lines."""
    sys.stderr.flush()
    saved = os.dup(2)
    with tempfile.TemporaryFile(mode="w+b") as sink:
        os.dup2(sink.fileno(), 2)
        text: list[str] = []
        try:
            yield lambda: "".join(text).strip()
        finally:
            os.dup2(saved, 2)
            os.close(saved)
        sink.seek(0)
        text.append(sink.read().decode(errors="replace"))


def _reduce(
    model: Any, joints: tuple[str, ...] | None, locked: dict[str, float], where: str
) -> Any:
    """Lock every joint outside ``joints`` at its ``locked`` angle (Pinocchio)."""
    import pinocchio as pin

    names = list(model.names)[1:]
    for key, given in (("robot.joints", joints or ()), ("robot.locked", locked)):
        for name in given:
            if name not in names:
                raise ParameterError(
                    f"{key}: {where} has no joint {name!r}; its joints: {', '.join(names)}"
                )
    if joints is None:
        if locked:
            raise ParameterError("robot.locked needs robot.joints (the actuated chain)")
        return model
    keep = set(joints)
    for name in keep & set(locked):
        raise ParameterError(f"robot.locked: joint {name!r} is in robot.joints")
    reference = pin.neutral(model)
    lock_ids = []
    for name in names:
        if name in keep:
            continue
        jid = model.getJointId(name)
        joint = model.joints[jid]
        angle = float(locked.get(name, 0.0))
        if joint.nq == 2:
            reference[joint.idx_q : joint.idx_q + 2] = (math.cos(angle), math.sin(angle))
        else:
            reference[joint.idx_q] = angle
        lock_ids.append(jid)
    return pin.buildReducedModel(model, lock_ids, reference)
