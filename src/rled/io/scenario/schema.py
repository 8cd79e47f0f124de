"""The scenario schema: every known key per table, and the checks on tables and keys.

Every problem becomes one :class:`~rled.core.errors.ScenarioError` line that names the
key, what was expected and what was found (with a suggestion for a misspelt key).
"""

from __future__ import annotations

import re
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

from rled.control.registry import KINDS
from rled.core.errors import ScenarioError
from rled.core.validation import suggest
from rled.model.robots.registry import ROBOT_MODELS


@dataclass(frozen=True)
class Key:
    """One key of a scenario table, as the reference documents it.

    Attributes
    ----------
    name : str
        The key.
    kind : str
        Its TOML type ("per joint" lists hold one entry per joint).
    unit : str
        Its SI unit ("" for none).
    default : str
        The value taken when it is absent ("required" when it must be given).
    allowed : str
        The values accepted.
    meaning : str
        What it sets, with the paper's equation where it has one.
    """

    name: str
    kind: str
    unit: str
    default: str
    allowed: str
    meaning: str


_REQ = "required"
_PER_JOINT = "float per joint"
_POS = "> 0"
_NONNEG = "≥ 0"
_WIDTH = "float ≥ 0, per joint, or [[lo, hi], ...]"
_WIDTH_MEANING = "relative half-width of {}, or absolute intervals (nominal inside)"

#: Every table of a scenario and its keys, in the order the reference lists them.
SCHEMA: dict[str, tuple[Key, ...]] = {
    "": (
        Key("title", "string", "", "the file's name", "any", "the title figures and reports show"),
        Key("robot", "table", "", _REQ, "see [robot]", "the rigid arm, eq. (2)"),
        Key("motors", "table", "", _REQ, "see [motors]", "the drives, eq. (1)"),
        Key("controller", "table", "", _REQ, "see [controller]", "the law and its gains"),
        Key("simulation", "table", "", "all defaults", "see [simulation]", "the run"),
        Key("sensors", "table", "", "ideal sensors", "see [sensors]", "sampled loop's sensors"),
        Key("uncertainty", "table", "", "no uncertainty", "see [uncertainty]",
            "the parameter box that check, tune, frontier and montecarlo use"),
        Key("design", "table", "", "all defaults", "see [design]", "the certificate's set"),
    ),
    "robot": (
        Key("model", "string", "", _REQ, ", ".join(map(repr, ROBOT_MODELS)), "rigid-body model"),
        Key("masses", _PER_JOINT, "kg", _REQ, _POS, "link masses (planar2)"),
        Key("lengths", _PER_JOINT, "m", _REQ, _POS, "link lengths (planar2)"),
        Key("com", _PER_JOINT, "m", _REQ, _POS, "joint to centre of mass (planar2)"),
        Key("inertias", _PER_JOINT, "kg m²", _REQ, _POS, "link inertias at the centre (planar2)"),
        Key("gravity", "float", "m/s²", "9.81", _POS, "gravitational acceleration (planar2)"),
        Key("path", "string", "", _REQ, "a URDF file", "the URDF, relative to the scenario"),
        Key("joints", "list of strings", "", "every movable joint", "joint names of the URDF",
            "the driven joints (urdf)"),
        Key("locked", "table name = angle", "rad", "{}", "joint names of the URDF",
            "joints held fixed at an angle (urdf)"),
    ),
    "motors": (
        Key("torque_constant", _PER_JOINT, "N m/A", _REQ, _POS, "K_a, eq. (1)"),
        Key("back_emf_constant", _PER_JOINT, "V s/rad", "torque_constant", _POS,
            "K_e (K_b = N K_e), eq. (1)"),
        Key("resistance", _PER_JOINT, "Ω", _REQ, _POS, "armature resistance R, eq. (1)"),
        Key("inductance", _PER_JOINT, "H", _REQ, _POS, "armature inductance L, eq. (1)"),
        Key("rotor_inertia", _PER_JOINT, "kg m²", _REQ, _POS, "J, motor side, eq. (2)"),
        Key("gear_ratio", _PER_JOINT, "", _REQ, _POS, "N (θ = N q), eq. (1)-(2)"),
        Key("voltage_limit", _PER_JOINT, "V", "none", _POS, "the supply: |u| is clipped to it"),
        Key("current_limit", _PER_JOINT, "A", "none", _POS, "the driver's current rating"),
        Key("viscous_friction", _PER_JOINT, "N m s/rad", "0", _NONNEG, "viscous friction"),
        Key("coulomb_friction", _PER_JOINT, "N m", "0", _NONNEG, "Coulomb friction"),
        Key("friction_side", "string", "", "'link'", "'link', 'motor'", "where friction acts"),
        Key("friction_width", "float", "rad/s", "0.01", _POS, "tanh smoothing of Coulomb"),
    ),
    "controller": (
        Key("kind", "string", "", "'proposition1'", ", ".join(map(repr, KINDS)),
            "the law (Proposition 1 or a baseline)"),
        Key("KP", _PER_JOINT, "V/rad", _REQ, _POS, "diagonal of K̄_P, eq. (8)"),
        Key("KD", _PER_JOINT, "V/rad", _REQ, "finite", "diagonal of K̄_D, eq. (8)"),
        Key("KV", _PER_JOINT, "V s/rad", _REQ, _POS, "diagonal of K̄_V, eq. (8)"),
        Key("Gamma", "float per column of Φ, or one float", "V/rad", _REQ, _POS,
            "diagonal of Γ, eq. (8)"),
        Key("A", _PER_JOINT, "1/s", _REQ, _POS, "filter poles a_i, eq. (9)"),
        Key("B", _PER_JOINT, "", _REQ, _POS, "filter gains b_i, eq. (9)"),
        Key("epsilon", "float", "1/s", _REQ, _POS, "ε of eq. (8)"),
        Key("q_desired", _PER_JOINT, "rad", _REQ, "finite", "the set point q_d"),
        Key("sample_time", "float", "s", "continuous", _POS,
            "the sampled loop's period T (proposition1 only)"),
        Key("velocity", "string", "", "'measured'", "'measured', 'difference', 'filter'",
            "how the sampled regulator gets q̇"),
        Key("anti_windup", "bool", "", "false", "true, false",
            "stop adapting while the voltage is clipped"),
    ),
    "simulation": (
        Key("duration", "float", "s", "50", _POS, "the run's length"),
        Key("output_interval", "float", "s", "0.01", "> 0, ≤ duration",
            "the output grid (a whole multiple of sample_time)"),
        Key("initial", "table {q, dq, i}", "rad, rad/s, A", "zeros", "finite, per joint",
            "the initial state"),
        Key("solver", "string", "", "'compiled'", "'compiled', 'reference'",
            "numba's compiled path or SciPy's"),
        Key("method", "string", "", "'RODAS5P' compiled, 'LSODA' reference",
            "'RODAS5P', 'RODAS', 'LSODA' compiled; 'LSODA', 'Radau', 'BDF' reference",
            "the integrator"),
        Key("kernel", "string", "", "'auto'", "'auto', 'generated', 'generic'",
            "the Rosenbrock methods' kernels: generated per loop structure or generic"),
        Key("rtol", "float", "", "1e-8", _POS, "relative tolerance"),
        Key("atol", "float", "", "1e-10", _POS, "absolute tolerance"),
        Key("max_evaluations", "int", "", "2000000", _POS, "right-hand-side evaluation budget"),
    ),
    "simulation.initial": (
        Key("q", _PER_JOINT, "rad", "0", "finite", "initial joint positions"),
        Key("dq", _PER_JOINT, "rad/s", "0", "finite", "initial joint velocities"),
        Key("i", _PER_JOINT, "A", "0", "finite", "initial armature currents"),
    ),
    "sensors": (
        Key("counts_per_revolution", "int", "", "none (no quantization)", "1 … 2³²",
            "encoder counts per shaft revolution"),
        Key("encoder_side", "string", "", "'motor'", "'motor', 'link'", "the encoder's shaft"),
        Key("noise", "float", "rad", "0", _NONNEG, "position noise, standard deviation"),
        Key("velocity_noise", "float", "rad/s", "0", _NONNEG, "velocity noise, std"),
        Key("current_noise", "float", "A", "0", _NONNEG, "current noise, std"),
        Key("seed", "int", "", "0", _NONNEG, "the noise's seed"),
    ),
    "uncertainty": (
        Key("motors", "float", "", "0", "0 … 1", "relative half-width of K_a, R, L together"),
        Key("robot", "float", "", "0", "0 … 1", "relative half-width of masses, com, inertias"),
        *(
            Key(kind, _WIDTH, "", "motors or robot", _NONNEG, _WIDTH_MEANING.format(kind))
            for kind in ("torque_constant", "resistance", "inductance", "back_emf_constant",
                         "rotor_inertia", "masses", "com", "inertias")
        ),
    ),
    "design": (
        Key("radius", "float", "rad", "1.0", _POS, "the ball of initial errors certified"),
        Key("bounds", "string", "", "'paper'", "'paper', 'frobenius'", "the form of k_g, k_c"),
    ),
}  # fmt: skip

#: The known keys of each table (the loader's check and its suggestions).
KEYS: dict[str, tuple[str, ...]] = {t: tuple(k.name for k in keys) for t, keys in SCHEMA.items()}


# -- small checks -------------------------------------------------------------------------
def table(doc: Mapping[str, Any], key: str, *, required: bool = False) -> Mapping[str, Any]:
    """The table ``doc[key]`` with its keys checked ({} when absent and not ``required``).

    Parameters
    ----------
    doc : Mapping
        The parsed document (or an enclosing table).
    key : str
        The table's name.
    required : bool
        Whether its absence is an error.
    """
    if key not in doc:
        if required:
            expected = ", ".join(KEYS[key])
            raise ScenarioError(f"[{key}] is missing (expected a table with {expected})")
        return {}
    value = doc[key]
    if not isinstance(value, dict):
        raise ScenarioError(f"{key} must be a table; got {value!r}")
    check_keys(value, key)
    return value


def present(t: Mapping[str, Any], keys: tuple[str, ...]) -> dict[str, Any]:
    """The entries of ``t`` among ``keys`` (absent ones take the dataclass defaults).

    Parameters
    ----------
    t : Mapping
        A table.
    keys : tuple of str
        The keys to pass on.
    """
    return {k: t[k] for k in keys if k in t}


def check_keys(t: Mapping[str, Any], table: str) -> None:
    """Raise :class:`ScenarioError` for the first key of ``t`` not in :data:`KEYS` of ``table``.

    Parameters
    ----------
    t : Mapping
        The table.
    table : str
        Its name ("" for the top level).
    """
    known = KEYS[table]
    for key in t:
        if key not in known:
            full = f"{table}.{key_name(key)}" if table else key_name(key)
            raise ScenarioError(
                f"{full} is not a known key{suggest(key, known)}; "
                f"known keys{' of [' + table + ']' if table else ''}: {', '.join(known)}"
            )


def key_name(key: str) -> str:
    """``key`` as TOML writes it: bare when it can be, else a quoted, escaped basic string.

    A key may hold a newline or any other character; quoted and escaped (TOML v1.0.0,
    "Keys" and "String"), it names the key exactly and keeps an error message on one line.

    Parameters
    ----------
    key : str
        A key of the document.
    """
    if re.fullmatch(r"[A-Za-z0-9_-]+", key):
        return key
    escaped = "".join(
        {'"': '\\"', "\\": "\\\\"}.get(c, c)
        if c.isprintable()
        else (f"\\u{ord(c):04X}" if ord(c) < 0x10000 else f"\\U{ord(c):08X}")
        for c in key
    )
    return f'"{escaped}"'
