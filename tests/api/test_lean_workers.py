"""A server process never imports the statistics and plotting libraries: only the report
process does (``app.api.report_jobs``)."""

from __future__ import annotations

import json
import subprocess
import sys

from tests.server import ROOT

HEAVY = ("matplotlib", "pingouin", "statsmodels", "seaborn")

_WORKER = """
import json, sys
from app.api.asgi import warm_up
from app.api.main import create_app
from app.db.engine import run_migrations
url = sys.argv[1]
run_migrations(url)
app = create_app(url, "x" * 40)
warm_up(app)
print(json.dumps(sorted({m.split(".")[0] for m in sys.modules})))
"""


def test_a_warmed_worker_has_no_plotting_or_statistics_library(tmp_path):
    url = f"sqlite:///{tmp_path / 'lean.db'}"
    out = subprocess.run([sys.executable, "-c", _WORKER, url], cwd=ROOT, check=True,
                         capture_output=True, text=True).stdout
    loaded = set(json.loads(out.strip().splitlines()[-1]))
    assert "sklearn" in loaded  # the engine is there
    assert not loaded & set(HEAVY), loaded & set(HEAVY)
