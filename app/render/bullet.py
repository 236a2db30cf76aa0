"""PyBullet, imported when first used rather than when a module is imported.

PyBullet comes with the ``render`` extra (it has no wheel for every Python this package
supports). The delivery scene's modules take ``p`` and ``pybullet_data`` from here, so their
classes (the names, durations and groupings a server needs to serve pre-rendered clips) import
without it; drawing a frame without it raises an ImportError that says how to install it.
"""

from __future__ import annotations

import importlib
from types import ModuleType
from typing import Any


class _Lazy:
    """A module imported on the first attribute read."""

    def __init__(self, name: str) -> None:
        self._name = name
        self._module: ModuleType | None = None

    def __getattr__(self, attribute: str) -> Any:
        if self._module is None:
            try:
                self._module = importlib.import_module(self._name)
            except ModuleNotFoundError as exc:
                raise ImportError(f"drawing the delivery scene needs {self._name}, which is "
                                  "not installed: pip install 'afs-study[render]'") from exc
        return getattr(self._module, attribute)


p: Any = _Lazy("pybullet")
pybullet_data: Any = _Lazy("pybullet_data")
