"""The searches' compiled certificate: numpy's interval enclosure to the bit, on the path
asked for."""

from __future__ import annotations

from fractions import Fraction

import numba
import numpy as np
import pytest

import rled
from rled.analysis.certify import compiled
from rled.analysis.certify.remark2 import piece
from rled.analysis.gain_space import GainSpace, gaps
from rled.analysis.tune import TuneSettings, tune
from rled.core import interval as iv
from rled.model.uncertainty import MotorBox, Uncertainty


def _population(sc: rled.Scenario, size: int, seed: int) -> tuple[GainSpace, np.ndarray]:
    """Candidates well inside and well outside the search box (NaN and infinite
    enclosures included), the scenario's gains with ε cut (certified), and some with
    L/R·A straddling 1, so (I − LR⁻¹A)⁻¹ is unbounded."""
    n = sc.plant.n
    q_err0 = sc.initial_state[n : 2 * n] - sc.controller.q_desired
    space = GainSpace(sc.controller, q_err0, 3.0, 160.0)
    rng = np.random.default_rng(seed)
    x = rng.uniform(space.lo - 4.0, space.hi + 4.0, size=(size, space.lo.size))
    x[: size // 4] = rng.uniform(space.lo, space.hi, size=(size // 4, space.lo.size))
    x[:20] = space.start + 0.01 * rng.normal(size=(20, space.lo.size))
    x[:20, -1] -= np.linspace(0.0, 4.0, 20)
    x_lr = sc.plant.drives.inductance / sc.plant.drives.resistance
    a = 3 * n + sc.controller.m
    x[-8:, a : a + n] = np.log(1.0 / x_lr)  # A = R/L: λ(LR⁻¹A) = 1 inside the box
    return space, x


@pytest.mark.parametrize("name", ["paper", "three"])
@pytest.mark.parametrize("exact", [False, True], ids=["box", "nominal"])
def test_the_compiled_gaps_are_numpys_to_the_bit(
    request: pytest.FixtureRequest, name: str, exact: bool
) -> None:
    sc: rled.Scenario = request.getfixturevalue(name)
    box_of = sc.uncertainty if name == "paper" else Uncertainty(motors=0.1)
    unc = Uncertainty() if exact else box_of
    box, bounds = MotorBox.around(sc.plant.drives, unc), unc.robot_bounds(sc.plant)
    space, x = _population(sc, 400, seed=len(name))
    radius = 1.0 if name == "paper" else 0.01  # the three-joint arm's d_M/d_m allow less
    fast = gaps(space, sc.controller, box, bounds, radius, x)
    slow = gaps(space, sc.controller, box, bounds, radius, x, compiled=False)
    np.testing.assert_array_equal(fast, slow)
    total = slow.sum(axis=0)
    # the population reaches every branch: certified, missed by a fraction, unbounded
    assert (total == 0).any() and ((slow > 0) & (slow < 10)).any() and (slow == 10).any()


def test_the_bit_pattern_nextafter_is_numpys() -> None:
    """The kernel's own outward rounding against numpy.nextafter on the special values
    (signed zeros, subnormals, the largest finite, infinities, NaN) and random ones."""
    down = numba.njit(lambda v: iv.down(v))
    up = numba.njit(lambda v: iv.up(v))
    tiny, big = np.finfo(float).tiny, np.finfo(float).max
    special = [0.0, -0.0, 5e-324, -5e-324, tiny, -tiny, 1.0, -1.0, big, -big, np.inf, -np.inf]
    rng = np.random.default_rng(7)
    values = np.concatenate([special, rng.normal(size=200) * 10.0 ** rng.integers(-300, 300, 200)])
    for v in values:
        with np.errstate(over="ignore"):  # the step from the largest finite to ±inf
            refs = np.nextafter(v, -np.inf), np.nextafter(v, np.inf)
        for ours, ref in zip((down(v), up(v)), refs, strict=True):
            assert np.float64(ours).view(np.int64) == np.float64(ref).view(np.int64), v
    assert np.isnan(down(np.nan)) and np.isnan(up(np.nan))


def test_the_certificate_path_asked_for_is_the_path_that_ran(
    paper: rled.Scenario, monkeypatch: pytest.MonkeyPatch
) -> None:
    def refuse(*_: object) -> None:
        raise AssertionError("the compiled kernel ran")

    monkeypatch.setattr(compiled, "population_gaps", refuse)
    settings = {"umax": 160.0, "generations": 2, "population": 2, "simulate_best": 1}

    def search(certificate: str) -> rled.Proposition1:
        return tune(
            paper.plant, paper.controller, paper.initial_state, duration=5.0,
            uncertainty=Uncertainty(),
            settings=TuneSettings(**settings, refine_steps=1, certificate=certificate),  # type: ignore[arg-type]
        ).controller  # fmt: skip

    search("numpy")
    with pytest.raises(AssertionError, match="the compiled kernel ran"):
        search("compiled")
    with pytest.raises(rled.ParameterError, match=r"certificate.*'fast'"):
        TuneSettings(umax=160.0, certificate="fast")


def test_a_point_piece_encloses_remark_2_in_exact_arithmetic() -> None:
    """On a piece of zero width only rounding separates the ends, so each of Remark 2's
    quantities, computed in exact rational arithmetic from the module's (32), must lie
    between them: every operation, sums of exact numbers included, rounds outwards."""
    rng = np.random.default_rng(11)
    for _ in range(300):
        x, kb, eps, psi = (float(v) for v in rng.uniform([1e-3, 1, 0.05, 0], [6e-3, 20, 2, 300]))
        KP, KD, KV, A, B = (
            float(v) for v in rng.uniform([50, 50, 10, 20, 5], [900, 900, 300, 150, 60])
        )
        ends = piece(x, x, kb, eps, psi, KP, KD, KV, A, B)
        X, Kb, E, P = Fraction(x), Fraction(kb), Fraction(eps), Fraction(psi)
        f4 = Fraction(B) / (1 - X * Fraction(A))
        f3 = Fraction(KD) + E * Kb + E * X * P
        f1 = Fraction(KP) - E * Kb - E * X * P + f3 * f4 + P
        f2 = 1 / (1 - E * X + E * X * f4)
        kv = (Fraction(KV) - X * f1) * f2
        kp_low = Fraction(KP) - E * Kb - E * kv - E * X * P
        kd_low = (Fraction(KD) + E * Kb + E * kv + E * X * P) / (1 - X * Fraction(A))
        for k, exact in enumerate((f1, f2, f3, f4, kv, kp_low, kd_low)):
            assert Fraction(float(ends[2 * k])) <= exact <= Fraction(float(ends[2 * k + 1])), (
                k,
                x,
                kb,
                eps,
                psi,
            )
