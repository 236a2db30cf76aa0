"""Without PyBullet (the ``render`` extra), grids still draw and delivery says what is missing."""

from __future__ import annotations

import sys

import pytest

from app.afs.domains import load_domain
from app.render import renderer_class
from app.render.topdown import GridRenderer


@pytest.fixture
def no_pybullet(monkeypatch: pytest.MonkeyPatch) -> None:
    """Imports of pybullet fail as on an install without the extra (restored afterwards)."""
    for name in list(sys.modules):
        if name.startswith("pybullet") or name in (
                "app.render.delivery", "app.render.arm", "app.render.camera", "app.render.layers",
                "app.render.looks", "app.render.props", "app.render.motion"):
            monkeypatch.delitem(sys.modules, name)
    monkeypatch.setitem(sys.modules, "pybullet", None)
    monkeypatch.setitem(sys.modules, "pybullet_data", None)


def test_a_grid_domain_draws_without_pybullet(no_pybullet: None) -> None:
    assert renderer_class(load_domain("push")) is GridRenderer


def test_the_delivery_domain_names_the_missing_extra(no_pybullet: None) -> None:
    with pytest.raises(ImportError, match=r"afs-study\[render\]"):
        renderer_class(load_domain("delivery"))
