"""What several pytest-xdist workers share: a folder built once per test run, and the worker's
name.

An expensive fixture (pre-rendered clips, a simulated run, a simulated study's database) is
built by whichever worker asks first, under a file lock (``fcntl``), into the run's shared
temporary folder; the other workers wait for the lock and then read the same files. Without
xdist the same code builds the folder once for the one process.
"""

from __future__ import annotations

import fcntl
import os
import shutil
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from pathlib import Path

import pytest

#: ``gw0``, ``gw1``, ... under pytest-xdist; None in a plain run.
WORKER: str | None = os.environ.get("PYTEST_XDIST_WORKER")


@contextmanager
def file_lock(path: Path) -> Iterator[None]:
    """Hold an exclusive lock on ``path`` (created if missing) for the ``with`` block."""
    with path.open("a") as handle:
        fcntl.flock(handle, fcntl.LOCK_EX)
        try:
            yield
        finally:
            fcntl.flock(handle, fcntl.LOCK_UN)


def run_folder(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """The temporary folder of this test run that every worker sees."""
    base = tmp_path_factory.getbasetemp()
    root = (base.parent if WORKER else base) / "shared"
    root.mkdir(exist_ok=True)
    return root


def shared_folder(tmp_path_factory: pytest.TempPathFactory, name: str,
                  build: Callable[[Path], None]) -> Path:
    """``<run folder>/<name>``, filled by ``build(folder)`` once per run whichever worker asks
    first. A build that fails leaves no folder behind, so the next asker builds again."""
    root = run_folder(tmp_path_factory)
    folder, complete = root / name, root / f"{name}.complete"  # beside it: the folder is as built
    with file_lock(root / f"{name}.lock"):
        if not complete.exists():
            shutil.rmtree(folder, ignore_errors=True)
            folder.mkdir()
            try:
                build(folder)
            except BaseException:
                shutil.rmtree(folder, ignore_errors=True)
                raise
            complete.touch()
    return folder


def vase_pilot_clips(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """Every picture of ``vase_pilot`` (top-down clips), pre-rendered once per run; read only."""
    from app.render import prerender_domain
    from app.study.protocol import load_protocol

    return shared_folder(tmp_path_factory, "clips-vase_pilot", lambda folder: prerender_domain(
        load_protocol("vase_pilot").domain.load(), folder, progress=False))
