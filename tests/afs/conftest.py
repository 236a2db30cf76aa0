"""Small domains shared by the engine's tests."""

from __future__ import annotations

import pytest

from app.afs.domains import load_domain
from app.afs.domains.base import TabularMDP
from app.afs.domains.grid import build_grid_domain

# A 4 x 3 vase room: the straight path along the top row crosses a vase on a hard floor.
TINY_VASE = """\
######
#A$ G#
# V  #
#    #
######
"""


@pytest.fixture(scope="session")
def tiny_vase() -> TabularMDP:
    return build_grid_domain("vase", TINY_VASE, instance="tiny")


@pytest.fixture(scope="session")
def delivery() -> TabularMDP:
    return load_domain("delivery")


@pytest.fixture(scope="session")
def push() -> TabularMDP:
    return load_domain("push")
