"""Encoder quantization and seeded noise."""

from __future__ import annotations

import numpy as np
import pytest

import rled
from rled.model.sensors import Sensors

N = np.array([15.0, 15.0])


@pytest.mark.parametrize(
    ("side", "resolution"), [("motor", 2 * np.pi / (4000 * 15)), ("link", 2 * np.pi / 4000)]
)
def test_quantized_positions_are_multiples_of_the_resolution(
    side: str, resolution: float, rng: np.random.Generator
) -> None:
    s = Sensors(N, counts_per_revolution=4000, encoder_side=side, noise=1e-3, seed=4)
    np.testing.assert_allclose(s.resolution, resolution, rtol=1e-15)
    for q in rng.uniform(-3, 3, size=(200, 2)):
        q_m, _ = s.measure(q, np.zeros(2))
        counts = q_m / resolution
        np.testing.assert_allclose(counts, np.round(counts), atol=1e-9)
        assert np.all(np.abs(q_m - q) < 5e-3 + resolution)


def test_noise_is_seeded_and_reset_repeats() -> None:
    s = Sensors(N, noise=1e-3, velocity_noise=1e-2, seed=7)
    first = [s.measure(np.zeros(2), np.zeros(2)) for _ in range(5)]
    s.reset()
    again = [s.measure(np.zeros(2), np.zeros(2)) for _ in range(5)]
    for (a, b), (c, d) in zip(first, again, strict=True):
        np.testing.assert_array_equal(a, c)
        np.testing.assert_array_equal(b, d)
    other = Sensors(N, noise=1e-3, seed=8).measure(np.zeros(2), np.zeros(2))[0]
    assert not np.array_equal(other, first[0][0])
    samples = np.array([s.measure(np.zeros(2), np.zeros(2))[0] for _ in range(4000)])
    assert samples.std() == pytest.approx(1e-3, rel=0.05)


def test_ideal_sensors_pass_through() -> None:
    s = Sensors(N)
    q, dq = np.array([0.123456789, -1.0]), np.array([0.5, 0.25])
    q_m, dq_m = s.measure(q, dq)
    np.testing.assert_array_equal(q_m, q)
    np.testing.assert_array_equal(dq_m, dq)


def test_quantization_perturbs_the_sampled_loop_little(sampled_paper_text: str) -> None:
    text = sampled_paper_text.replace("duration = 50.0", "duration = 2.0")
    ideal = rled.parse_scenario(text).simulate()
    coarse = rled.parse_scenario(
        text + '\n[sensors]\ncounts_per_revolution = 4000\nencoder_side = "motor"\n'
    )
    quantized = coarse.simulate()
    resolution = 2 * np.pi / (4000 * 15)
    deviation = np.abs(quantized.q - ideal.q).max()
    assert resolution / 10 < deviation < 100 * resolution


@pytest.mark.parametrize(
    ("body", "message"),
    [
        ("counts_per_revolution = 0", r"sensors\.counts_per_revolution must be an integer fr"),
        ("counts_per_revolution = 100.5", r"sensors\.counts_per_revolution must be an integer"),
        ("counts_per_revolution = 1000000000000000", r"from 1 to 2\*\*32 .*; got 1000000000000000"),
        ('encoder_side = "shaft"', r"sensors\.encoder_side must be one of 'motor', 'link'"),
        ("noise = -1e-3", r"sensors\.noise must be a non-negative number"),
        ("seed = -1", r"sensors\.seed must be a non-negative integer"),
        ("count = 4", r"sensors\.count is not a known key"),
    ],
)
def test_bad_sensor_values(body: str, message: str, sampled_paper_text: str) -> None:
    with pytest.raises(rled.ScenarioError, match=message):
        rled.parse_scenario(sampled_paper_text + f"\n[sensors]\n{body}\n")


def test_sensors_need_a_sampled_loop() -> None:
    with pytest.raises(rled.ScenarioError, match=r"\[sensors\] needs controller\.sample_time"):
        rled.parse_scenario(rled.embedded_scenarios()["paper"] + "\n[sensors]\nnoise = 0.001\n")
