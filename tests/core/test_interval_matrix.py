"""Interval cos and sin, and the interval matrices of the computed certificate, against
members of the boxes sampled here: every enclosure holds every member, and the
definiteness test says yes only where every member is definite (and says it where the
box is well inside)."""

from __future__ import annotations

import numpy as np
import pytest

from rled.core.interval import Interval
from rled.core.interval_matrix import inverse, matmul, negative_definite, transpose


def members(box: Interval, rng: np.random.Generator, count: int) -> np.ndarray:
    """``count`` points of the box, its corners among them."""
    u = rng.uniform(size=(count, *box.lo.shape))
    u[0], u[1] = 0.0, 1.0
    return np.asarray(box.lo + u * (box.hi - box.lo))


@pytest.mark.parametrize("fn", ["cos", "sin"])
def test_trig_enclosures_hold_every_point_and_are_tight(fn: str, rng: np.random.Generator) -> None:
    lo = rng.uniform(-10, 10, 400)
    width = rng.choice([1e-9, 1e-3, 0.5, 3.0, 7.0], size=400)
    box = Interval(lo, lo + width)
    found = getattr(box, fn)()
    x = np.linspace(box.lo, box.hi, 20001)  # (points, 400)
    values = getattr(np, fn)(x)
    assert np.all(found.lo <= values.min(axis=0)) and np.all(found.hi >= values.max(axis=0))
    # tight to the sampling's resolution (the extremum between samples) and the rounding
    # (sin's shift by an enclosed π/2 widens it by a few ulps more)
    step = width / 20000
    assert np.all(values.min(axis=0) - found.lo <= step**2 + 1e-14)
    assert np.all(found.hi - values.max(axis=0) <= step**2 + 1e-14)


@pytest.mark.parametrize("fn", ["cos", "sin"])
def test_trig_enclosures_hold_the_exact_value(fn: str, rng: np.random.Generator) -> None:
    """Against mpmath at 60 digits, not numpy's cosine (issue 48: the library rounding
    TRIG_ERROR allows for was only checked against the same library): every box holds
    the exact value of both ends and of a point inside, at ordinary arguments, near the
    extrema and zeros (multiples of π/2, where the rounding's share is largest) and at
    large ones."""
    mpmath = pytest.importorskip("mpmath")
    mpmath.mp.dps = 60
    near = (np.arange(-40, 41) * np.pi / 2)[:, None] + np.array([-1e-9, 0.0, 1e-9])
    lo = np.concatenate([rng.uniform(-10, 10, 300), near.ravel(), rng.uniform(-1e4, 1e4, 100)])
    width = np.concatenate([rng.choice([0.0, 1e-12, 1e-6, 0.1], size=lo.size - 100),
                            np.zeros(100)])  # fmt: skip
    found = getattr(Interval(lo, lo + width), fn)()
    exact = getattr(mpmath, fn)
    for k in range(lo.size):
        for x in (lo[k], lo[k] + width[k], lo[k] + 0.5 * width[k]):
            if not lo[k] <= x <= lo[k] + width[k]:
                continue
            value = exact(mpmath.mpf(float(x)))
            assert mpmath.mpf(float(found.lo[k])) <= value <= mpmath.mpf(float(found.hi[k])), (
                fn, x,
            )  # fmt: skip


def test_products_and_inverses_hold_every_member(rng: np.random.Generator) -> None:
    centre = rng.normal(size=(3, 3)) + 4 * np.eye(3)
    a = Interval(centre - 0.05, centre + 0.05)
    b = Interval(centre.T - 0.02, centre.T + 0.01)
    product, inv = matmul(a, b), inverse(a)
    for x, y in zip(members(a, rng, 200), members(b, rng, 200), strict=True):
        assert np.all((product.lo <= x @ y) & (x @ y <= product.hi))
        xi = np.linalg.inv(x)
        assert np.all((inv.lo <= xi) & (xi <= inv.hi))
    assert np.all(transpose(product).lo == product.lo.T)
    # a box holding a singular matrix has no finite enclosure of the inverse
    singular = Interval(np.array([[1.0, 1.0], [1.0, 0.9]]), np.array([[1.0, 1.0], [1.0, 1.1]]))
    assert np.all(np.isinf(inverse(singular).hi))


@pytest.mark.parametrize("side", ["left", "right"])
def test_a_point_times_a_box_holds_the_exact_products(side: str, rng: np.random.Generator) -> None:
    """The midpoint-radius product of a point matrix and a box, against the exact
    products of its members in rational arithmetic (Python's Fraction), and no wider
    than the entry-by-entry product by more than rounding; entries spread over many
    binades, so that cancellation and rounding are exercised."""
    from fractions import Fraction

    k = 7
    p = rng.normal(size=(4, k)) * 10.0 ** rng.integers(-6, 7, size=(4, k))
    centre = rng.normal(size=(k, 3)) * 10.0 ** rng.integers(-6, 7, size=(k, 3))
    box = Interval(centre - np.abs(centre) * 1e-3, centre + np.abs(centre) * 2e-3)
    point = Interval(p)
    if side == "left":
        fast, slow = matmul(point, box), (point[:, :, None] * box[None, :, :]).sum(axis=-2)
    else:
        box, point = transpose(box), transpose(point)
        fast, slow = matmul(box, point), (box[:, :, None] * point[None, :, :]).sum(axis=-2)
    for x in members(box, rng, 40):
        a, b = (x, p.T) if side == "right" else (p, x)
        exact = [[sum(Fraction(a[i, t]) * Fraction(b[t, j]) for t in range(k))
                  for j in range(b.shape[1])] for i in range(a.shape[0])]  # fmt: skip
        for i, row in enumerate(exact):
            for j, value in enumerate(row):
                assert Fraction(fast.lo[i, j]) <= value <= Fraction(fast.hi[i, j])
    width, ref = fast.hi - fast.lo, slow.hi - slow.lo
    mid = 0.5 * (box.lo + box.hi)
    scale = np.abs(mid) @ np.abs(p.T) if side == "right" else np.abs(p) @ np.abs(mid)
    assert np.all(width <= ref * (1 + 1e-12) + 64 * k * np.finfo(float).eps * scale)


def test_negative_definiteness_is_proved_only_where_it_holds(rng: np.random.Generator) -> None:
    for _ in range(50):
        m = rng.integers(2, 9)
        a = rng.normal(size=(m, m))
        q = -(a @ a.T) - 0.5 * np.eye(m)
        values, vectors = np.linalg.eigh(q)
        top = values[-1]  # < 0
        # a box much smaller than the margin: proved
        inside = Interval(q - 0.01 * abs(top) / m, q + 0.01 * abs(top) / m)
        assert negative_definite(inside)[0]
        # a box that holds a matrix with a positive eigenvalue: never proved
        v = vectors[:, -1]
        bad = q + (abs(top) + 0.1) * np.outer(v, v)  # λ_max(bad) = 0.1
        hull = Interval(np.minimum(q, bad), np.maximum(q, bad))
        assert np.linalg.eigvalsh(bad)[-1] > 0
        assert not negative_definite(hull)[0]
    # batched, with a NaN entry refused
    q = -np.eye(3)
    boxes = Interval(np.stack([q, q]), np.stack([q, q]))
    boxes.lo[1, 0, 0] = np.nan
    held, bound = negative_definite(boxes)
    assert held.tolist() == [True, False] and bound[1] == np.inf
