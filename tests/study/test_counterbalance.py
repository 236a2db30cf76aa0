"""Tests of counterbalancing: balanced Latin squares, permutations, and order assignment."""

from __future__ import annotations

from collections import Counter
from itertools import pairwise

import pytest

from app.study.counterbalance import assign_order, condition_orders

NAMES = ["ri", "afs_random_states", "afs_fixed_dam", "afs", "e"]


@pytest.mark.parametrize("n", [2, 3, 4, 5, 6])
def test_latin_square_is_balanced(n: int) -> None:
    names = NAMES[:n] if n <= len(NAMES) else [f"c{i}" for i in range(n)]
    orders = condition_orders(names, "latin_square")
    assert len(orders) == (n if n % 2 == 0 else 2 * n)
    assert len(set(orders)) == len(orders)
    for order in orders:
        assert sorted(order) == sorted(names)
    # every condition in every position equally often
    for position in range(n):
        counts = Counter(order[position] for order in orders)
        assert set(counts) == set(names) and len(set(counts.values())) == 1
    # every ordered pair of neighbours equally often: once (even n), twice (odd n)
    neighbours = Counter(pair for order in orders for pair in pairwise(order))
    assert len(neighbours) == n * (n - 1)
    assert set(neighbours.values()) == {1 if n % 2 == 0 else 2}


def test_latin_square_of_four_starts_with_the_protocol_order() -> None:
    assert condition_orders("abcd", "latin_square")[0] == ("a", "b", "d", "c")


def test_permutation_and_fixed() -> None:
    assert len(condition_orders(NAMES[:4], "permutation")) == 24
    assert condition_orders(NAMES[:3], "fixed") == [tuple(NAMES[:3])]
    assert condition_orders(["only"], "latin_square") == [("only",)]


def test_bad_conditions_or_scheme_are_refused() -> None:
    with pytest.raises(ValueError, match="unique"):
        condition_orders(["a", "a"], "latin_square")
    with pytest.raises(ValueError, match="at least one"):
        condition_orders([], "fixed")
    with pytest.raises(ValueError, match="unknown counterbalancing scheme"):
        condition_orders(["a"], "random")


def test_assign_order_picks_the_least_used_lowest_first() -> None:
    orders = condition_orders("abc", "latin_square")
    assert assign_order(orders, [0] * 6) == 0
    assert assign_order(orders, [1, 1, 0, 1, 0, 1]) == 2
    assert assign_order(orders, [2, 1, 1, 3, 1, 2]) == 1


def test_assigning_in_turn_keeps_the_study_balanced() -> None:
    orders = condition_orders("abcd", "latin_square")
    counts = [0] * len(orders)
    for _ in range(10):
        counts[assign_order(orders, counts)] += 1
    assert max(counts) - min(counts) <= 1


def test_assign_order_refuses_mismatched_counts() -> None:
    with pytest.raises(ValueError, match="one per order"):
        assign_order([("a",)], [0, 0])
    with pytest.raises(ValueError, match="no condition orders"):
        assign_order([], [])
