"""The Wilson score interval against published values (Newcombe 1998, Stat. Med. 17:857, table I,
method 3, no continuity correction)."""

from __future__ import annotations

import pytest

from lattebot.campaign.stats import wilson


@pytest.mark.parametrize("k, n, lo, hi", [
    (81, 263, 0.2553, 0.3662),
    (15, 148, 0.0624, 0.1605),
    (0, 20, 0.0, 0.1611),
    (1, 29, 0.0061, 0.1718),
])
def test_newcombe_examples(k: int, n: int, lo: float, hi: float) -> None:
    got = wilson(k, n)
    assert got == pytest.approx((lo, hi), abs=5e-5)


def test_symmetry_and_limits() -> None:
    lo, hi = wilson(3, 10)
    lo2, hi2 = wilson(7, 10)
    assert (lo, hi) == pytest.approx((1 - hi2, 1 - lo2))
    assert wilson(0, 0) == (0.0, 1.0)
    assert wilson(10, 10)[1] == 1.0
    # the bar the issue sets: 291 of 300 served has a lower bound under 97 %
    assert wilson(291, 300)[0] < 0.97 < wilson(300, 300)[0]
    with pytest.raises(ValueError):
        wilson(11, 10)
