"""Saving and restoring numpy Generators as JSON.

PCG64's state holds 128-bit integers; they are written as decimal strings so that every JSON
store (PostgreSQL jsonb, JavaScript clients, SQLite text) keeps them exactly.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np


def generator_state(rng: np.random.Generator) -> dict[str, Any]:
    """The generator's full state as JSON-compatible data."""
    return _stringify(rng.bit_generator.state)


def generator_from_state(state: Mapping[str, Any]) -> np.random.Generator:
    """A new generator continuing exactly where the saved one stopped."""
    if state.get("bit_generator") != "PCG64":
        raise ValueError(f"unsupported bit generator {state.get('bit_generator')!r}")
    bit_generator = np.random.PCG64()
    bit_generator.state = _unstringify(state)
    return np.random.Generator(bit_generator)


def _stringify(value: Any) -> Any:
    if isinstance(value, Mapping):
        return {k: _stringify(v) for k, v in value.items()}
    if isinstance(value, int) and not isinstance(value, bool):
        return str(value)
    return value


def _unstringify(value: Any) -> Any:
    if isinstance(value, Mapping):
        return {k: _unstringify(v) for k, v in value.items()}
    if isinstance(value, str) and value.lstrip("-").isdigit():
        return int(value)
    return value
