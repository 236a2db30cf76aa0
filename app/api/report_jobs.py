"""Reports computed outside the server processes that serve participants.

The analysis needs the statistics and plotting libraries (pingouin, statsmodels, matplotlib,
seaborn: ~70 MB and seconds of work per report). Imported by a server process they would sit
in every worker for its whole life, and a report computed in a worker would hold its
interpreter while participants wait. Here a report runs in a child process of its own (one
per server process, started with ``spawn`` at the first report so it shares nothing with
the worker), which opens the database by URL, computes, and sends the finished bytes back;
only that child ever imports those libraries. ``prestart`` (at a worker's warm-up) starts it
and has it import them at once, in the background, so the first report does not wait seconds
for the imports.
"""

from __future__ import annotations

import base64
import io
import tempfile
import threading
import zipfile
from concurrent.futures import ProcessPoolExecutor
from functools import lru_cache
from multiprocessing import get_context
from pathlib import Path
from typing import Any

from sqlalchemy.orm import Session, sessionmaker

from app.analysis.inclusion import Inclusion

_lock = threading.Lock()
_pool: ProcessPoolExecutor | None = None


def _executor() -> ProcessPoolExecutor:
    global _pool
    with _lock:
        if _pool is None:
            _pool = ProcessPoolExecutor(max_workers=1, mp_context=get_context("spawn"))
        return _pool


def prestart() -> None:
    """Start the report process now and let it import the analysis (the call returns at once)."""
    _executor().submit(_import_analysis)


def run(job: str, database_url: str, study_id: int, who: Inclusion, posthoc: str) -> Any:
    """``job`` (a function of this module) for one study, in the report process."""
    if job not in JOBS:
        raise ValueError(f"no report job {job!r}")
    return _executor().submit(_in_child, job, database_url, study_id, who, posthoc).result()


# -- in the report process ------------------------------------------------------------------

@lru_cache(maxsize=4)
def _sessions(database_url: str) -> sessionmaker[Session]:
    from app.db.engine import make_engine, session_factory

    return session_factory(make_engine(database_url, pool_size=1, max_overflow=1))


def _import_analysis() -> None:
    import app.analysis.pipeline  # noqa: F401
    import app.analysis.report  # noqa: F401


def _in_child(job: str, database_url: str, study_id: int, who: Inclusion,
              posthoc: str) -> Any:
    from app.api import console_service
    from app.api.service import get_study

    with _sessions(database_url)() as session:
        study = get_study(session, study_id)
        result, scores, title = console_service.analysis(session, study, who, posthoc)
    return JOBS[job](result, scores, title, study_id)


def _analysis(result: Any, scores: Any, title: str, study_id: int) -> dict[str, Any]:
    from app.analysis.report import figures, report_html_body

    images = {k: "data:image/png;base64," + base64.b64encode(v).decode()
              for k, v in figures(result, scores).items()}
    return {"title": title, "analysis": result.to_dict(),
            "html": report_html_body(result, images, title)}


def _page(result: Any, scores: Any, title: str, study_id: int) -> str:
    from app.analysis.report import figures, report_html

    return report_html(result, figures(result, scores), title)


def _archive(result: Any, scores: Any, title: str, study_id: int) -> bytes:
    from app.analysis.report import write_report

    buffer = io.BytesIO()
    with tempfile.TemporaryDirectory() as tmp, zipfile.ZipFile(buffer, "w",
                                                               zipfile.ZIP_DEFLATED) as archive:
        for path in write_report(result, scores, tmp, title=title):
            archive.write(path, f"study{study_id}_report/{Path(path).relative_to(tmp)}")
    return buffer.getvalue()


JOBS = {"analysis": _analysis, "page": _page, "archive": _archive}
