"""URDF robots through Pinocchio: the same arm as the closed form, sound bounds, errors."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

import rled
from rled.cli import main
from rled.model.robots.urdf import URDFRobot

DATA = Path(__file__).parent.parent / "data"
URDF = Path(rled.__file__).parent / "scenarios" / "reyes_kelly_2001.urdf"
ARM = rled.PlanarTwoLink.reyes_kelly_2001()
REFLECTED = np.array([225 * 12.43e-4] * 2)


@pytest.fixture(scope="module")
def robot() -> URDFRobot:
    return URDFRobot(path=URDF)


def urdf_scenario(tmp_path: Path, duration: float = 50.0) -> Path:
    """The paper's scenario with the arm read from the URDF (copied beside it)."""
    text = rled.embedded_scenarios()["paper"]
    start, end = text.index("[robot]"), text.index("[motors]")
    text = text[:start] + '[robot]\nmodel = "urdf"\npath = "arm.urdf"\n\n' + text[end:]
    (tmp_path / "arm.urdf").write_text(URDF.read_text())
    path = tmp_path / "urdf.toml"
    path.write_text(text.replace("duration = 50.0", f"duration = {duration}"))
    return path


def test_same_dynamics_as_the_closed_form(robot: URDFRobot, rng: np.random.Generator) -> None:
    assert robot.n == 2
    for _ in range(50):
        q, dq = rng.uniform(-np.pi, np.pi, 2), rng.normal(size=2)
        np.testing.assert_allclose(robot.mass_matrix(q), ARM.mass_matrix(q), atol=1e-12)
        np.testing.assert_allclose(robot.gravity(q), ARM.gravity(q), atol=1e-12)
        np.testing.assert_allclose(
            robot.coriolis_matrix(q, dq) @ dq, ARM.coriolis_matrix(q, dq) @ dq, atol=1e-12
        )
        np.testing.assert_allclose(
            robot.gravity_regressor(q) @ robot.gravity_parameters, robot.gravity(q), atol=1e-10
        )


def test_automatic_phi_is_exactly_33(robot: URDFRobot, rng: np.random.Generator) -> None:
    """From the URDF alone: the same columns, the same π = (a, b), so the same Φ and θ*."""
    drives = rled.Drives.baldor_mt4060()
    auto, closed = rled.Plant(robot=robot, drives=drives), rled.Plant(robot=ARM, drives=drives)
    assert auto.columns == closed.columns == ((0, 0), (0, 1), (1, 1))
    np.testing.assert_allclose(auto.theta_star, closed.theta_star, rtol=1e-10)
    for q in rng.uniform(-np.pi, np.pi, size=(20, 2)):
        np.testing.assert_allclose(auto.regressor(q), closed.regressor(q), atol=1e-12)


def test_bounds_agree_with_the_closed_form_and_are_sound(robot: URDFRobot) -> None:
    b, exact = robot.bounds(REFLECTED), ARM.bounds(REFLECTED)
    assert b.k_g == pytest.approx(exact.k_g, rel=1e-9)
    assert b.k_c == pytest.approx(exact.k_c, rel=1e-9)
    frob, exact_frob = (
        robot.bounds(REFLECTED, norm="frobenius"),
        ARM.bounds(REFLECTED, norm="frobenius"),
    )
    assert frob.k_g == pytest.approx(exact_frob.k_g, rel=1e-9)
    assert frob.k_c == pytest.approx(exact_frob.k_c, rel=1e-9)
    assert "frobenius form" in frob.method and (frob.d_m, frob.d_M) == (b.d_m, b.d_M)
    # sound, and after branch and bound within 0.1 % of the exact closed form (the grid
    # alone, margin 1.4e-3 kg m², was 0.4 % off)
    assert exact.d_m * (1 - 1e-3) < b.d_m <= exact.d_m
    assert exact.d_M <= b.d_M < exact.d_M * (1 + 1e-3)
    assert "Lipschitz" in b.method and "branch and bound" in b.method


def test_refined_minimum_is_a_sound_and_tight_lower_bound() -> None:
    """f(q) = cos q1 + ½ cos 2q2 + 0 · q3 has min −1.5; |∂f/∂q| ≤ (1, 1, 0)."""
    from rled.model.robots.trig_bounds import refined_minimum as _refined_minimum

    def f(q: np.ndarray) -> np.ndarray:
        return np.cos(q[:, 0]) + 0.5 * np.cos(2 * q[:, 1])

    points = 9  # a coarse grid that misses the minimum at (π, π/2)
    h = 2 * np.pi / points
    centers = h * np.indices((points,) * 3).reshape(3, -1).T.astype(float)
    lip = np.array([1.0, 1.0, 0.0])
    coarse = float(f(centers).min()) - 0.5 * h * float(lip.sum())
    bound = _refined_minimum(f(centers), centers, 0.5 * h, lip, f)
    assert coarse < -2.0 and bound <= -1.5
    # best first, one axis per split: the budget (4e5 evaluations) brings the first-order
    # bound near the smooth minimum to within 1e-3 (the grid alone: 1.9)
    assert bound > -1.5 - 1e-3


def test_the_real_form_is_the_complex_sum(rng: np.random.Generator) -> None:
    """Σ a cos f·q − b sin f·q over one of each ±f pair equals Re Σ c e^{i f·q} over all,
    pairs and unpaired frequencies alike (the coefficients are not conjugate-symmetric)."""
    from rled.model.robots.trig_bounds import _real_form

    freqs = np.array([[0, 0], [1, 0], [-1, 0], [2, -1], [-2, 1], [0, 1], [1, 2]])
    coef = rng.normal(size=(7, 3)) + 1j * rng.normal(size=(7, 3))
    kept, a, b = _real_form(freqs, coef)
    assert kept.shape == (5, 2)  # 0, one of ±(1, 0), one of ±(2, −1), (0, 1), (1, 2)
    q = rng.uniform(-np.pi, np.pi, size=(40, 2))
    complex_sum = (np.exp(1j * (q @ freqs.T)) @ coef).real
    np.testing.assert_allclose(np.cos(q @ kept.T) @ a - np.sin(q @ kept.T) @ b, complex_sum,
                               rtol=0, atol=1e-13)  # fmt: skip


def test_same_trajectory_as_the_closed_form(
    tmp_path: Path, paper: rled.Scenario, paper_run: rled.Trajectory
) -> None:
    sc = rled.load_scenario(urdf_scenario(tmp_path))
    assert isinstance(sc.plant.robot, URDFRobot)
    traj = sc.simulate()
    assert np.abs(traj.q - paper_run.q).max() < 1e-6
    rep_args = ["check", str(tmp_path / "urdf.toml")]
    assert main(rep_args) == 1  # like the closed form: (28b) fails under the 10 % box


@pytest.mark.parametrize(
    ("change", "message"),
    [
        (
            lambda t: t.replace('name="joint2" type="revolute"', 'name="joint2" type="prismatic"'),
            "joint 'joint2' .* is JointModelP",
        ),
        (
            lambda t: t.replace('<mass value="3.880"/>', '<mass value="0.0"/>').replace(
                'ixx="0.001" ixy="0" ixz="0" iyy="0.093" iyz="0" izz="0.001"',
                'ixx="0" ixy="0" ixz="0" iyy="0" iyz="0" izz="0"',
            ),
            "D\\(q\\) of .* is singular",
        ),
        (lambda t: t.replace("</robot>", ""), "cannot read URDF"),
    ],
)
def test_bad_urdf(tmp_path: Path, change: object, message: str) -> None:
    path = tmp_path / "bad.urdf"
    path.write_text(change(URDF.read_text()))  # type: ignore[operator]
    with pytest.raises(rled.ParameterError, match=message):
        URDFRobot(path=path)


@pytest.mark.parametrize(
    ("old", "new", "message"),
    [
        ('<mass value="23.902"/>', '<mass value="nan"/>',
         r"link 'link1': <mass value> must be a finite number ≥ 0; got 'nan'"),
        ('<mass value="23.902"/>', '<mass value="inf"/>', r"link 'link1': <mass value>.*'inf'"),
        ('<mass value="3.880"/>', '<mass value="heavy"/>', r"link 'link2': <mass value>.*'heavy'"),
        ('<mass value="3.880"/>', '<mass value="-3.88"/>', r"link 'link2': <mass value>.*≥ 0"),
        ('<mass value="3.880"/>', '<mass value="3_880"/>', r"link 'link2': <mass value>"),
        ('iyy="1.266"', 'iyy="nan"', r"link 'link1': <inertia iyy> must be a finite number"),
        ('xyz="0 0 -0.091"', 'xyz="0 -0.091"', r"link 'link1': <origin xyz> must be 3 finite"),
        ('<axis xyz="0 1 0"/>', '<axis xyz="0 nan 0"/>', r"joint 'joint1': <axis xyz>"),
    ],
)  # fmt: skip
def test_a_urdf_number_that_is_not_one_is_refused_by_name(
    tmp_path: Path, old: str, new: str, message: str
) -> None:
    """urdfdom drops an attribute it cannot read and goes on with a default (a zero
    mass): the link and attribute are named instead (the fuzzing issue's first defect)."""
    text = URDF.read_text()
    assert old in text
    path = tmp_path / "bad.urdf"
    path.write_text(text.replace(old, new, 1))
    with pytest.raises(rled.ParameterError, match=message):
        URDFRobot(path=path)


def test_scenario_errors_name_the_key(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    path = urdf_scenario(tmp_path)
    (tmp_path / "arm.urdf").unlink()
    assert main(["run", str(path)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "robot.path: URDF file" in err[0] and "does not exist" in err[0]
    text = path.read_text().replace('path = "arm.urdf"', 'path = "arm.urdf"\nmasses = [1.0, 1.0]')
    with pytest.raises(rled.ScenarioError, match=r"robot\.masses does not apply to robot\.model"):
        rled.parse_scenario(text, base_dir=tmp_path)


def test_urdf_dynamics_tags_become_link_friction(tmp_path: Path) -> None:
    path = urdf_scenario(tmp_path, duration=1.0)
    urdf = (
        (tmp_path / "arm.urdf")
        .read_text()
        .replace(
            '<limit lower="-100" upper="100" effort="1000" velocity="100"/>\n  </joint>\n  '
            '<joint name="joint2"',
            '<limit lower="-100" upper="100" effort="1000" velocity="100"/>\n'
            '    <dynamics damping="0.5" friction="1.5"/>\n  </joint>\n  <joint name="joint2"',
            1,
        )
    )
    assert "dynamics" in urdf
    (tmp_path / "arm.urdf").write_text(urdf)
    sc = rled.load_scenario(path)
    assert sc.plant.friction is not None and sc.plant.friction.side == "link"
    np.testing.assert_allclose(sc.plant.friction.viscous, [0.5, 0.0])
    np.testing.assert_allclose(sc.plant.friction.coulomb, [1.5, 0.0])
    text = path.read_text().replace(
        "gear_ratio = [15.0, 15.0]", "gear_ratio = [15.0, 15.0]\nviscous_friction = [0.1, 0.1]"
    )
    explicit = rled.parse_scenario(text, base_dir=tmp_path)
    assert explicit.plant.friction is not None  # the scenario's own keys win
    np.testing.assert_allclose(explicit.plant.friction.viscous, [0.1, 0.1])
    assert URDFRobot(path=URDF).friction() is None  # the test arm itself has none


def test_locked_joint_gives_the_reduced_arm(rng: np.random.Generator) -> None:
    one = URDFRobot(path=URDF, joints=("joint1",), locked=(("joint2", 0.3),))
    assert one.n == 1
    for q1 in rng.uniform(-np.pi, np.pi, 10):
        q = np.array([q1, 0.3])
        np.testing.assert_allclose(
            one.mass_matrix(np.array([q1])), ARM.mass_matrix(q)[:1, :1], atol=1e-12
        )
        np.testing.assert_allclose(one.gravity(np.array([q1])), ARM.gravity(q)[:1], atol=1e-12)


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"joints": ("joint9",)}, r"robot\.joints: .* has no joint 'joint9'; its joints: joint1"),
        (
            {"joints": ("joint1",), "locked": (("joint7", 0.1),)},
            r"robot\.locked: .* has no joint 'joint7'",
        ),  # it was named robot.joints
        ({"joints": ("joint1",), "locked": (("joint1", 0.1),)}, r"'joint1' is in robot\.joints"),
        ({"locked": (("joint2", 0.1),)}, r"robot\.locked needs robot\.joints"),
    ],
)
def test_bad_joint_selection(kwargs: dict[str, object], message: str) -> None:
    with pytest.raises(rled.ParameterError, match=message):
        URDFRobot(path=URDF, **kwargs)  # type: ignore[arg-type]


def test_joint_keys_in_scenarios(tmp_path: Path) -> None:
    path = urdf_scenario(tmp_path, duration=1.0)
    text = path.read_text().replace('path = "arm.urdf"', 'path = "arm.urdf"\njoints = "joint1"')
    with pytest.raises(rled.ScenarioError, match=r"robot\.joints must be a list of URDF joint"):
        rled.parse_scenario(text, base_dir=tmp_path)
    planar = rled.embedded_scenarios()["paper"].replace(
        'model = "planar2"', 'model = "planar2"\njoints = ["a"]'
    )
    with pytest.raises(rled.ScenarioError, match=r"robot\.joints applies to robot\.model = 'urdf'"):
        rled.parse_scenario(planar)
