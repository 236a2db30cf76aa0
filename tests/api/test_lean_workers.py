"""A server process, as uvicorn starts one, imports no library that only reports, exports,
migrations or rendering need (those load where they are used: the report process, ``afs-study
migrate``, ``afs-study render``), and an idle one stays small."""

from __future__ import annotations

import json
import os
import subprocess
import sys

import httpx
import psutil
import pytest

from tests.conftest import BACKENDS
from tests.server import ROOT, ServerProcess

#: Only the report process imports these (app.api.report_jobs) ...
HEAVY = ("matplotlib", "pingouin", "statsmodels", "seaborn", "pandas")
#: ... and these only migrations (alembic, with mako and pygments), drawing (PIL, pybullet) and
#: the command line's progress bars (tqdm).
ELSEWHERE = ("alembic", "mako", "pygments", "PIL", "pybullet", "tqdm")
#: Resident memory of an idle worker after warm-up, here on SQLite with a vase_pilot study:
#: measured 190 MB on Linux, Python 3.11 (243 MB before pandas, Alembic with Mako and Pygments,
#: PIL and numpy's f2py were kept out). On PostgreSQL with the demo study a worker holds more
#: (psycopg, the dialect): 205-213 MB with docstrings, 187-189 MB as ``serve`` starts several
#: workers, without them (benchmarks/worker_memory.py).
IDLE_RSS_MB = 200

_SETUP = """
import sys
from app.api.runtime import Runtime
from app.api.service import create_study
from app.db.engine import make_engine, run_migrations, session_factory
run_migrations(sys.argv[1])
with session_factory(make_engine(sys.argv[1]))() as session:
    create_study(session, Runtime(), "vase_pilot")
"""

_WORKER = """
import json, sys
from app.api.asgi import app_from_settings
app = app_from_settings()  # what each uvicorn worker calls
rss = [int(l.split()[1]) for l in open("/proc/self/status") if l.startswith("VmRSS:")]
print(json.dumps({"modules": sorted({m.split(".")[0] for m in sys.modules}),
                  "rss_kb": rss[0] if rss else None}))
app.state.reports.stop()
"""


@pytest.fixture(scope="module")
def worker(tmp_path_factory) -> dict:
    folder = tmp_path_factory.mktemp("lean")
    url = f"sqlite:///{folder / 'lean.db'}"
    subprocess.run([sys.executable, "-c", _SETUP, url], cwd=ROOT, check=True)
    env = {**os.environ, "AFS_DATABASE_URL": url, "AFS_ADMIN_TOKEN": "x" * 40,
           "AFS_DATA_DIR": str(folder)}
    out = subprocess.run([sys.executable, "-c", _WORKER], cwd=ROOT, check=True, env=env,
                         capture_output=True, text=True).stdout
    return json.loads(out.strip().splitlines()[-1])


def test_a_warmed_worker_has_no_plotting_statistics_or_table_library(worker):
    loaded = set(worker["modules"])
    assert "sklearn" in loaded  # the engine is there
    assert not loaded & set(HEAVY), loaded & set(HEAVY)


def test_a_warmed_worker_has_no_migration_or_drawing_library(worker):
    loaded = set(worker["modules"])
    assert not loaded & set(ELSEWHERE), loaded & set(ELSEWHERE)


def test_an_idle_worker_stays_small(worker):
    assert worker["rss_kb"] / 1024 < IDLE_RSS_MB, worker["rss_kb"] / 1024


@pytest.mark.skipif("postgresql" not in BACKENDS, reason="several workers need PostgreSQL")
def test_several_workers_run_without_docstrings_and_serve_the_documented_schema(
        request, tmp_path):
    """``serve`` starts several workers with ``PYTHONOPTIMIZE=2`` (the libraries' docstrings
    are about a tenth of a worker) and hands them the schema it built with the routes'
    docstrings, so the API's documentation is the same as one process's."""
    from app.api.main import create_app

    url = request.getfixturevalue("_migrated_postgresql")
    server = ServerProcess(url, tmp_path, "x" * 40, ["--workers", "2"])
    server.start()
    try:
        served = httpx.get(f"{server.url}/openapi.json", timeout=60).raise_for_status().json()
        workers = [psutil.Process(pid) for pid in server.worker_pids()]
        assert len(workers) == 2
        assert all(w.environ().get("PYTHONOPTIMIZE") == "2" for w in workers)
        assert all(w.memory_info().rss / 2**20 < IDLE_RSS_MB for w in workers), [
            w.memory_info().rss / 2**20 for w in workers]
    finally:
        server.stop()
    app = create_app(url, "x" * 40, server.url)
    assert served == app.openapi()
    described = [op for path in served["paths"].values() for op in path.values()
                 if op.get("description")]
    assert len(described) > 10  # the routes' docstrings, which the workers do not have
    app.state.engine.dispose()
