"""Robot bounds over a parameter box (issue 13): the closed-form arm and a URDF robot,
each checked against robots drawn from the box, whose exact extremes come from
independent formulas (the arm's closed form, eigenvalues on a dense grid of q2)."""

from __future__ import annotations

import itertools
import json
from pathlib import Path

import numpy as np
import pytest

import rled
from rled.cli import main
from rled.core.interval import Interval
from rled.model.robots.urdf import URDFRobot

URDF = Path(rled.__file__).parent / "scenarios" / "reyes_kelly_2001.urdf"
ARM = rled.PlanarTwoLink.reyes_kelly_2001()
ROTORS = np.array([225 * 12.43e-4] * 2)
#: relative widths per kind and link
WIDTHS = {"masses": np.array([0.1, 0.05]), "com": np.array([0.08, 0.1]),
          "inertias": np.array([0.1, 0.2])}  # fmt: skip
ROTOR_WIDTH = 0.1
Q2 = np.linspace(-np.pi, np.pi, 721)  # D depends on q2 only; its extremes are at 0, ±π


#: the same without centre-of-mass uncertainty (D's bounds then come from the box's ends)
FIXED_COM = WIDTHS | {"com": np.zeros(2)}


def relative_box(
    nominal: dict[str, np.ndarray], widths: dict[str, np.ndarray]
) -> dict[str, Interval]:
    return {k: Interval(nominal[k] * (1 - w), nominal[k] * (1 + w)) for k, w in widths.items()}


def exact_extremes(robot: rled.PlanarTwoLink, rotors: np.ndarray) -> tuple[float, float]:
    """min and max over q of the eigenvalues of M(q) + diag(rotors), on the grid."""
    eig = np.array([np.linalg.eigvalsh(robot.mass_matrix(np.array([0.0, q])) + np.diag(rotors))
                    for q in Q2])  # fmt: skip
    return float(eig[:, 0].min()), float(eig[:, -1].max())


def exact_k(robot: rled.PlanarTwoLink) -> tuple[float, float]:
    """Paper forms, from Section 4's formulas: k_g = 2 g (m1 lc1 + m2 l1 + m2 lc2),
    k_c = 4 m2 l1 lc2."""
    (m1, m2), (lc1, lc2), l1 = robot.masses, robot.com, robot.lengths[0]
    g = robot.gravity_acceleration
    return 2 * g * (m1 * lc1 + m2 * l1 + m2 * lc2), 4 * m2 * l1 * lc2


def factors(
    rng: np.random.Generator, widths: dict[str, np.ndarray] = WIDTHS
) -> list[dict[str, np.ndarray]]:
    """Corners (every third) and random points of the box, as relative factors."""
    out = []
    for signs in itertools.islice(itertools.product([-1.0, 1.0], repeat=8), 0, None, 3):
        s = np.array(signs)
        out.append({"masses": 1 + s[:2] * widths["masses"], "com": 1 + s[2:4] * widths["com"],
                    "inertias": 1 + s[4:6] * widths["inertias"],
                    "rotors": 1 + s[6:] * ROTOR_WIDTH})  # fmt: skip
    for _ in range(20):
        out.append({k: 1 + rng.uniform(-1, 1, 2) * w for k, w in widths.items()}
                   | {"rotors": 1 + rng.uniform(-1, 1, 2) * ROTOR_WIDTH})  # fmt: skip
    return out


def arm_sample(f: dict[str, np.ndarray]) -> rled.PlanarTwoLink:
    return rled.PlanarTwoLink(masses=ARM.masses * f["masses"], lengths=ARM.lengths,
                              com=ARM.com * f["com"], inertias=ARM.inertias * f["inertias"],
                              gravity_acceleration=ARM.gravity_acceleration)  # fmt: skip


def assert_encloses(bounds: rled.RobotBounds, pi: tuple[np.ndarray, np.ndarray],
                    rng: np.random.Generator, widths: dict[str, np.ndarray]) -> None:  # fmt: skip
    for f in factors(rng, widths):
        sample = arm_sample(f)
        d_m, d_M = exact_extremes(sample, ROTORS * f["rotors"])
        k_g, k_c = exact_k(sample)
        assert bounds.d_m <= d_m and d_M <= bounds.d_M
        assert k_g <= bounds.k_g * (1 + 1e-12) and k_c <= bounds.k_c * (1 + 1e-12)
        assert np.all(pi[0] <= sample.gravity_parameters * (1 + 1e-12))
        assert np.all(sample.gravity_parameters <= pi[1] * (1 + 1e-12))


def test_closed_form_box_encloses_every_arm_of_it(rng: np.random.Generator) -> None:
    box = relative_box(dict(ARM.box_parameters()), WIDTHS)
    rotors = Interval(ROTORS * (1 - ROTOR_WIDTH), ROTORS * (1 + ROTOR_WIDTH))
    b = ARM.bounds(rotors, box)
    assert_encloses(b, ARM.gravity_parameter_range(box), rng, WIDTHS)
    # and it is not vacuous: within 10 % of the extremes the samples reach
    lowest = min(exact_extremes(arm_sample(f), ROTORS * f["rotors"])[0] for f in factors(rng))
    assert b.d_m > 0.9 * lowest


@pytest.fixture(scope="module")
def urdf() -> URDFRobot:
    return URDFRobot(path=URDF)


def test_urdf_samples_are_the_arms_of_the_same_box(
    urdf: URDFRobot, rng: np.random.Generator
) -> None:
    """with_parameters on the URDF robot gives the closed-form arm with the same factors
    (its largest principal moment is the one about the joint axes)."""
    nominal = dict(urdf.box_parameters())
    for f in factors(rng)[::7]:
        sample = urdf.with_parameters({k: nominal[k] * f[k] for k in WIDTHS})
        arm = arm_sample(f)
        for q in rng.uniform(-np.pi, np.pi, size=(5, 2)):
            np.testing.assert_allclose(sample.mass_matrix(q), arm.mass_matrix(q), atol=1e-12)
            np.testing.assert_allclose(sample.gravity(q), arm.gravity(q), atol=1e-10)


@pytest.mark.parametrize("widths", [WIDTHS, FIXED_COM], ids=["all kinds", "com held"])
def test_urdf_box_encloses_every_arm_of_it(
    urdf: URDFRobot, rng: np.random.Generator, widths: dict[str, np.ndarray]
) -> None:
    box = relative_box(dict(urdf.box_parameters()), widths)
    rotors = Interval(ROTORS * (1 - ROTOR_WIDTH), ROTORS * (1 + ROTOR_WIDTH))
    b = urdf.bounds(rotors, box)
    assert "over the parameter box" in b.method
    assert_encloses(b, urdf.gravity_parameter_range(box), rng, widths)
    # the same robot without a box: the nominal bounds, unchanged by the new path
    nominal = urdf.bounds(ROTORS)
    assert nominal.d_m >= b.d_m and nominal.d_M <= b.d_M and nominal.k_g <= b.k_g
    if not widths["com"].any():  # from the box's ends, so close to what the samples reach
        lowest = min(
            exact_extremes(arm_sample(f), ROTORS * f["rotors"])[0] for f in factors(rng, widths)
        )
        assert lowest - 1e-3 < b.d_m <= lowest


def test_urdf_robot_uncertainty_runs_check_and_montecarlo(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    text = rled.embedded_scenarios()["paper-urdf"].replace("duration = 50.0", "duration = 2.0")
    start = text.index("[uncertainty]")
    text = text[:start] + "[uncertainty]\nmotors = 0.05\nmasses = 0.05\ncom = 0.02\n"
    path = tmp_path / "urdf-box.toml"
    path.write_text(text)
    (tmp_path / "reyes_kelly_2001.urdf").write_text(URDF.read_text())
    code = main(["check", str(path)])
    out = capsys.readouterr().out
    assert "masses ±5 %" in out and "over the parameter box" in out
    assert main(["check", str(path), "--json"]) == code  # 0 exactly when every condition holds
    assert code == (0 if json.loads(capsys.readouterr().out)["all_hold"] else 1)
    folder = tmp_path / "mc"
    assert main(["montecarlo", str(path), "--samples", "3", "--out", str(folder)]) == 0
    rows = (folder / "samples.csv").read_text().splitlines()
    assert "robot.masses[2]" in rows[0] and len(rows) == 4
