"""The sampled-data regulator: Tustin discretisation, zero-order hold, no allocation."""

from __future__ import annotations

import itertools
import tracemalloc

import numpy as np
import pytest

import rled
from rled.control.sampled import SampledProposition1


def test_follows_the_continuous_loop_at_1ms(paper: rled.Scenario) -> None:
    cont = rled.simulate(
        paper.plant, paper.controller, paper.initial_state, duration=10.0, solver=paper.solver
    )
    samp = rled.simulate(
        paper.plant,
        SampledProposition1(paper.controller, 1e-3),
        paper.initial_state,
        duration=10.0,
        solver=paper.solver,
    )
    np.testing.assert_allclose(samp.t, cont.t, atol=1e-12)
    assert np.abs(samp.q - cont.q).max() < 1e-3


def test_error_shrinks_with_the_sample_time(paper: rled.Scenario) -> None:
    cont = rled.simulate(
        paper.plant, paper.controller, paper.initial_state, duration=2.0, solver=paper.solver
    )
    errs = [
        np.abs(
            rled.simulate(
                paper.plant,
                SampledProposition1(paper.controller, T),
                paper.initial_state,
                duration=2.0,
                solver=paper.solver,
            ).q
            - cont.q
        ).max()
        for T in (1e-3, 5e-4, 2.5e-4)
    ]
    assert errs[0] > errs[1] > errs[2]
    assert errs[1] / errs[2] > 1.5  # first order in T (ZOH delay T/2)


def test_tustin_filter_matches_its_formula(paper: rled.Scenario) -> None:
    """ϑ_k of a position ramp against the recursion, and its steady state (b/a)·slope."""
    c = paper.controller
    T = 1e-3
    reg = SampledProposition1(c, T)
    slope = np.array([0.3, -0.2])
    alpha = (2 - c.A * T) / (2 + c.A * T)
    beta = 2 * c.B / (2 + c.A * T)
    theta = np.zeros(2)
    for k in range(2000):
        q = c.q_desired + slope * k * T
        reg.step(q, slope)
        if k > 0:
            theta = alpha * theta + beta * slope * T
        np.testing.assert_allclose(reg._state[1], theta, rtol=1e-12, atol=1e-15)
    np.testing.assert_allclose(theta, c.B / c.A * slope, rtol=1e-6)


def test_integral_starts_at_zero_and_reset_repeats(paper: rled.Scenario) -> None:
    reg = SampledProposition1(paper.controller, 1e-3)
    q0 = np.zeros(2)
    u0 = reg.step(q0, np.zeros(2)).copy()
    np.testing.assert_allclose(u0, -paper.controller.KP * (q0 - paper.controller.q_desired))
    assert np.all(reg.theta_hat == 0)
    for k in range(10):
        reg.step(np.full(2, 0.01 * k), np.zeros(2))
    reg.reset()
    np.testing.assert_array_equal(reg.step(q0, np.zeros(2)), u0)


@pytest.mark.parametrize("velocity", ["measured", "difference", "filter"])
def test_step_allocates_nothing(paper: rled.Scenario, velocity: str) -> None:
    reg = SampledProposition1(paper.controller, 1e-3, velocity=velocity)
    qs = [np.array([0.1, 0.2]) + 1e-5 * k for k in range(5000)]
    dq = np.array([0.0, 0.1])
    first = reg.step(qs[0], dq)

    def growth(count: int) -> tuple[int, int]:
        tracemalloc.start()
        tracemalloc.reset_peak()
        base, _ = tracemalloc.get_traced_memory()
        for k in range(count):  # no slicing: a list copy would count
            out = reg.step(qs[k], dq)
        cur, peak = tracemalloc.get_traced_memory()
        tracemalloc.stop()
        assert out is first  # the same buffer every time
        return cur - base, peak - base

    small, large = growth(500), growth(5000)
    assert large[0] - small[0] < 512  # nothing kept per step
    assert large[1] < 2048  # no array (≥ 112 bytes each) made per step: 5000 would show


def test_diverges_cleanly_when_too_slow(paper: rled.Scenario) -> None:
    with pytest.raises(rled.SimulationError, match=r"diverged .* shorter controller\.sample_time"):
        rled.simulate(
            paper.plant,
            SampledProposition1(paper.controller, 5e-3),
            paper.initial_state,
            duration=5.0,
            solver=paper.solver,
        )


def test_scenario_runs_sampled(paper: rled.Scenario) -> None:
    text = (
        rled.embedded_scenarios()["paper"]
        .replace(
            "epsilon = 0.27 ", 'epsilon = 0.27\nsample_time = 0.0005\nvelocity = "difference"\n#'
        )
        .replace("duration = 50.0", "duration = 0.5")
    )
    sc = rled.parse_scenario(text)
    assert sc.sample_time == 0.0005 and sc.velocity == "difference"
    traj = sc.simulate()
    assert traj.stats.solver == "sampled" and traj.t[-1] == pytest.approx(0.5)


def test_filter_velocity_is_read_off_vartheta(paper: rled.Scenario) -> None:
    c = paper.controller
    reg = SampledProposition1(c, 1e-3, velocity="filter")
    reg.step(np.zeros(2), np.zeros(2))
    reg.step(np.array([1e-3, 2e-3]), np.full(2, 99.0))  # the measured q̇ must be ignored
    np.testing.assert_allclose(reg._work[1], c.A / c.B * reg._state[1], rtol=1e-15)


@pytest.mark.parametrize(
    ("extra", "message"),
    [
        ("sample_time = 0.0", r"controller\.sample_time must be a positive number; got 0\.0"),
        ("sample_time = -1e-3", r"controller\.sample_time must be a positive number"),
        (
            "sample_time = 0.003",
            r"output_interval must be a whole multiple of "
            r"controller\.sample_time",
        ),
        ('sample_time = 0.001\nvelocity = "guess"', r"controller\.velocity must be one of"),
        ('velocity = "filter"', r"controller\.velocity needs controller\.sample_time"),
    ],
)
def test_bad_sampling_values(extra: str, message: str) -> None:
    text = rled.embedded_scenarios()["paper"].replace(
        "epsilon = 0.27 ", f"epsilon = 0.27\n{extra}\n#"
    )
    with pytest.raises(rled.ScenarioError, match=message):
        rled.parse_scenario(text)


def test_progress_reports_every_interval_once_done(paper: rled.Scenario) -> None:
    seen: list[tuple[int, int]] = []
    rled.simulate(
        paper.plant,
        SampledProposition1(paper.controller, 1e-3),
        paper.initial_state,
        duration=0.5,
        solver=paper.solver,
        progress=lambda done, total: seen.append((done, total)),
    )
    assert seen[0] == (0, 500) and seen[-1] == (500, 500)
    assert all(b[0] > a[0] for a, b in itertools.pairwise(seen))
    assert len(seen) <= 202


def test_check_says_sampling_is_not_covered(
    tmp_path: object, capsys: pytest.CaptureFixture[str], sampled_paper_text: str
) -> None:
    from rled.cli import main

    path = tmp_path / "sampled.toml"  # type: ignore[operator]
    path.write_text(sampled_paper_text)
    main(["check", str(path)])
    assert "the sampled loop (controller.sample_time) is not covered" in capsys.readouterr().err
