"""Counterbalancing of a within-subjects design: condition orders and their assignment.

``condition_orders`` lists the orders of a scheme; ``assign_order`` gives a joining participant
the order used least so far, so that the study stays balanced however many people join (the
caller counts, leaving abandoned participants out when the protocol says so).
"""

from __future__ import annotations

from collections.abc import Sequence
from itertools import permutations

SCHEMES = ("latin_square", "permutation", "fixed")


def williams_square(n: int) -> list[list[int]]:
    """A balanced Latin square (Williams 1949) on conditions 0..n-1.

    The first row is 0, 1, n-1, 2, n-2, ...; row i adds i to it modulo n. For odd n the n
    reversed rows are appended. Every condition then stands in every position equally often,
    and every ordered pair of different conditions are neighbours (a just before b) equally
    often: once in the n rows of an even n, twice in the 2n rows of an odd n.
    """
    if n < 1:
        raise ValueError(f"need at least one condition, got {n}")
    if n == 1:
        return [[0]]
    first, low, high = [0], 1, n - 1
    while len(first) < n:
        if len(first) % 2:
            first.append(low)
            low += 1
        else:
            first.append(high)
            high -= 1
    rows = [[(c + i) % n for c in first] for i in range(n)]
    if n % 2:
        rows += [row[::-1] for row in rows]
    return rows


def condition_orders(conditions: Sequence[str], scheme: str = "latin_square"
                     ) -> list[tuple[str, ...]]:
    """The condition orders of a counterbalancing scheme.

    Parameters
    ----------
    conditions : sequence of str
        The condition names, in the protocol's order.
    scheme : {"latin_square", "permutation", "fixed"}
        A balanced Latin square (n orders for even n, 2n for odd n), all n! permutations (in
        lexicographic order of the protocol's positions), or the protocol's order only.

    Returns
    -------
    list of tuple of str
    """
    names = tuple(conditions)
    if not names:
        raise ValueError("need at least one condition")
    if len(set(names)) != len(names):
        raise ValueError(f"condition names must be unique, got {list(names)}")
    if scheme == "latin_square":
        return [tuple(names[i] for i in row) for row in williams_square(len(names))]
    if scheme == "permutation":
        return list(permutations(names))
    if scheme == "fixed":
        return [names]
    raise ValueError(f"unknown counterbalancing scheme {scheme!r}; expected one of {SCHEMES}")


def assign_order(orders: Sequence[Sequence[str]], counts_per_order: Sequence[int]) -> int:
    """The index of the order given to the next participant: the least used, lowest on ties.

    Parameters
    ----------
    orders : sequence
        The orders of :func:`condition_orders`.
    counts_per_order : sequence of int
        How many (counted) participants each order already has, aligned with ``orders``.
    """
    if not orders:
        raise ValueError("no condition orders to assign")
    if len(counts_per_order) != len(orders):
        raise ValueError(f"expected {len(orders)} counts (one per order), got "
                         f"{len(counts_per_order)}")
    if any(c < 0 for c in counts_per_order):
        raise ValueError(f"counts must be non-negative, got {list(counts_per_order)}")
    return min(range(len(orders)), key=lambda i: (counts_per_order[i], i))
