"""Scenario files: defaults, and one clear error line for every kind of bad input."""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np
import pytest

import rled
from rled import RLEDWarning, ScenarioError

PAPER = rled.embedded_scenarios()["paper"]


def edit(old: str, new: str, text: str = PAPER) -> str:
    """The paper's TOML with one line changed (fails loudly if ``old`` is not there)."""
    assert old in text, old
    return text.replace(old, new, 1)


def test_embedded_default_parses() -> None:
    sc = rled.parse_scenario(PAPER, name="paper")
    assert sc.plant.n == 2 and sc.plant.m == 3
    assert sc.uncertainty.motors == 0.10 and sc.radius == 1.0


def test_missing_optional_values_take_defaults() -> None:
    text = PAPER.split("[simulation]")[0]  # no [simulation], [uncertainty], [design]
    sc = rled.parse_scenario(text)
    np.testing.assert_array_equal(sc.initial_state, np.zeros(6))
    assert sc.output_interval == 0.01 and sc.duration == 50.0
    assert sc.uncertainty.motors == 0.0 and sc.uncertainty.robot == 0.0 and sc.radius == 1.0
    assert sc.solver.method is None
    assert (sc.solver.compiled_method, sc.solver.reference_method) == (None, "LSODA")
    assert sc.solver.kernel == "auto"


def test_initial_state_order() -> None:
    sc = rled.parse_scenario(
        edit(
            "initial = { q = [0.0, 0.0], dq = [0.0, 0.0], i = [0.0, 0.0] }",
            "initial = { q = [0.1, 0.2], dq = [0.3, 0.4], i = [0.5, 0.6] }",
        )
    )
    np.testing.assert_array_equal(sc.initial_state, [0.5, 0.6, 0.1, 0.2, 0.3, 0.4])


BAD = [
    (
        "resistance = [2.3, 1.2]",
        "resistance = [-2.3, 1.2]",
        r"motors\.resistance must have 2 positive entries, one per joint; got \[-2\.3, 1\.2\]$",
    ),
    (
        "resistance = [2.3, 1.2]",
        "resistance = [2.3]",
        r"motors\.resistance must have 2 positive entries, one per joint; got \[2\.3\]$",
    ),
    (
        "resistance = [2.3, 1.2]",
        'resistance = "2.3"',
        r"motors\.resistance must have 2 positive entries, one per joint; got '2\.3'$",
    ),
    ("resistance = [2.3, 1.2]", "resistance = [true, 1.2]", r"motors\.resistance must have 2"),
    (
        "inductance = [9.6e-3, 4.6e-3]",
        "inductance = [nan, 4.6e-3]",
        r"motors\.inductance must have 2 positive entries.*got \[nan, 0\.0046\]$",
    ),
    ("gear_ratio = [15.0, 15.0]", "gear_ratio = [inf, 15.0]", r"motors\.gear_ratio must have 2"),
    (
        "rotor_inertia = [12.43e-4, 12.43e-4]",
        "rotor_inertia = [0.0, 12.43e-4]",
        r"motors\.rotor_inertia must have 2 positive entries",
    ),
    (
        "masses = [23.902, 3.880]",
        "masses = [23.902, 3.880, 1.0]",
        r"robot\.masses must have 2 positive entries, one per joint; got \[23\.902, 3\.88, 1\.0\]",
    ),
    ("gravity = 9.81", "gravity = -9.81", r"robot\.gravity must be a positive number; got -9\.81"),
    (
        'model = "planar2"',
        'model = "planar3"',
        r"robot\.model must be one of 'planar2', 'urdf'; got 'planar3' "
        r"\(did you mean 'planar2'\?\)",
    ),
    ('model = "planar2"', "model = 2", r"robot\.model must be one of 'planar2', 'urdf'; got 2"),
    ("epsilon = 0.27", "epsilon = 0.0", r"controller\.epsilon must be a positive number; got 0\.0"),
    ("epsilon = 0.27", 'epsilon = "small"', r"controller\.epsilon must be a positive number"),
    ("KP = [200.0, 200.0]", "KP = [200.0, -1.0]", r"controller\.KP must have 2 positive entries"),
    ("KD = [250.0, 250.0]", "KD = [250.0, nan]", r"controller\.KD must have 2 finite entries"),
    ("A = [110.0, 110.0]", "A = [110.0]", r"controller\.A must have 2 positive entries"),
    (
        "Gamma = [500.0, 500.0, 500.0]",
        "Gamma = [500.0, 500.0]",
        r"controller\.Gamma must have 3 positive entries, one per parameter; "
        r"got \[500\.0, 500\.0\]",
    ),
    ("q_desired = [", "q_desired = [0.1, ", r"controller\.q_desired must have 2 finite entries"),
    ("duration = 50.0", "duration = 0", r"simulation\.duration must be a positive number; got 0"),
    (
        "output_interval = 0.01",
        "output_interval = 60.0",
        r"simulation\.output_interval must not exceed simulation\.duration",
    ),
    ("q = [0.0, 0.0], dq", "q = [0.0], dq", r"simulation\.initial\.q must have 2 finite entries"),
    (
        "i = [0.0, 0.0] }",
        "i = [0.0, 0.0], x = 1 }",
        r"simulation\.initial\.x is not a known key; "
        r"known keys of \[simulation\.initial\]: q, dq, i",
    ),
    (
        "duration = 50.0",
        'duration = 50.0\nmethod = "RK45"',
        r"simulation\.method must be one of RODAS5P, RODAS, LSODA, Radau, BDF; got 'RK45'",
    ),
    (
        "motors = 0.10",
        "motors = 1.5",
        r"uncertainty\.motors must be a relative half-width in \[0, 1\); got 1\.5",
    ),
    ("robot = 0.0", "robot = -0.1", r"uncertainty\.robot must be a non-negative number"),
    ("radius = 1.0", "radius = 0.0", r"design\.radius must be a positive number; got 0\.0"),
    (
        "radius = 1.0",
        'radius = 1.0\nbounds = "spectral"',
        r"design\.bounds must be one of 'paper', 'frobenius'; got 'spectral'",
    ),
    (
        "resistance = [2.3, 1.2]",
        "resistence = [2.3, 1.2]",
        r"motors\.resistence is not a known key \(did you mean 'resistance'\?\)",
    ),
    (
        "[controller]",
        "[controler]",
        r"controler is not a known key \(did you mean 'controller'\?\)",
    ),
    ("KV = [90.0, 90.0]", "Kv = [90.0, 90.0]", r"controller\.Kv is not a known key"),
    ('title = "', 'title = 3  # "', r"title must be a string; got 3"),
]


@pytest.mark.parametrize(("old", "new", "message"), BAD, ids=[b[2][:40] for b in BAD])
def test_bad_value_named_in_one_line(old: str, new: str, message: str) -> None:
    with pytest.raises(ScenarioError, match=message) as info:
        rled.parse_scenario(edit(old, new), source="my.toml")
    text = str(info.value)
    assert text.startswith("my.toml: ") and "\n" not in text


def test_missing_key_and_table() -> None:
    with pytest.raises(ScenarioError, match=r"motors\.inductance is missing"):
        rled.parse_scenario(edit("inductance = [9.6e-3, 4.6e-3]", ""))
    no_motors = re.sub(r"\[motors\].*?(?=\[controller\])", "", PAPER, flags=re.S)
    with pytest.raises(ScenarioError, match=r"\[motors\] is missing"):
        rled.parse_scenario(no_motors)
    with pytest.raises(ScenarioError, match=r"robot must be a table; got 3"):
        rled.parse_scenario("robot = 3\n")


def test_malformed_toml_gives_line_number() -> None:
    line = 1 + PAPER.splitlines().index(next(x for x in PAPER.splitlines() if "gravity" in x))
    with pytest.raises(ScenarioError, match=rf"my\.toml: malformed TOML: .*at line {line}\b"):
        rled.parse_scenario(edit("gravity = 9.81", "gravity == 9.81"), source="my.toml")


def test_missing_file(tmp_path: Path) -> None:
    with pytest.raises(ScenarioError, match="is neither an existing file nor an embedded scenario"):
        rled.load_scenario(tmp_path / "nope.toml")


def test_file_scenario_named_after_stem(tmp_path: Path) -> None:
    path = tmp_path / "my_arm.toml"
    path.write_text(PAPER)
    assert rled.load_scenario(path).name == "my_arm"


def test_back_emf_mismatch_warns_but_loads() -> None:
    text = edit(
        "gear_ratio = [15.0, 15.0]", "gear_ratio = [15.0, 15.0]\nback_emf_constant = [0.6, 0.382]"
    )
    with pytest.warns(RLEDWarning, match=r"differs .* by up to 4\.7 %"):
        sc = rled.parse_scenario(text)
    np.testing.assert_array_equal(sc.plant.drives.Kb, [9.0, 15 * 0.382])
