"""What a report job computes: each kind of job, its file, and the steps it reports.

These functions run in the report process (``app.api.report_runner``), the one process per host
that imports the statistics and plotting libraries (pingouin, statsmodels, matplotlib, seaborn)
and pandas: a server process only names the kinds (``KINDS``) and queues jobs.
"""

from __future__ import annotations

import base64
import io
import json
import tempfile
import zipfile
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from sqlalchemy.orm import Session

from app.analysis.catalogue import PRIVATE_EXPORT
from app.analysis.inclusion import Inclusion
from app.db import crud
from app.study.errors import NotFoundError

#: Called with how far the job is (0..1) and what it does now.
Progress = Callable[[float, str], None]


@dataclass(frozen=True)
class Kind:
    """A kind of job: the file it makes (``{study}`` is the study's id) and its media type."""

    filename: str
    media_type: str
    description: str


KINDS: dict[str, Kind] = {
    "analysis": Kind("study{study}_analysis.json", "application/json",
                     "the analysis as data, with the HTML fragment the console shows"),
    "report.html": Kind("study{study}_report.html", "text/html; charset=utf-8",
                        "the report as one HTML page"),
    "report.zip": Kind("study{study}_report.zip", "application/zip",
                       "report.md with its figures, report.html, analysis.json and the result "
                       "tables"),
    "exports.zip": Kind("study{study}_exports.zip", "application/zip",
                        "every export and the codebook"),
}


def compute(session: Session, kind: str, study_id: int, params: dict[str, Any],
            progress: Progress) -> bytes:
    """The file of one job (``params`` as the routes store them: ``app.api.jobs.job_params``)."""
    study = crud.get_study(session, study_id)
    if study is None:
        raise NotFoundError(f"there is no study {study_id}")
    who = Inclusion(include_withdrawn=bool(params.get("include_withdrawn")),
                    include_test=bool(params.get("include_test")))
    if kind == "exports.zip":
        return _exports_zip(session, study, who, bool(params.get("include_private")), progress)
    if kind not in KINDS:
        raise ValueError(f"no report job {kind!r}")
    from app.api import console_service

    progress(0.05, "reading the study's data and computing the statistics")
    result, scores, title = console_service.analysis(session, study, who, params["posthoc"])
    progress(0.6, "drawing the figures")
    from app.analysis.report import figures, report_html, report_html_body, write_report

    if kind == "report.zip":
        return _report_zip(write_report, result, scores, title, study.id, progress)
    images = figures(result, scores)
    progress(0.9, "writing the report")
    if kind == "report.html":
        return report_html(result, images, title).encode()
    inline = {k: "data:image/png;base64," + base64.b64encode(v).decode()
              for k, v in images.items()}
    return json.dumps({"title": title, "analysis": result.to_dict(),
                       "html": report_html_body(result, inline, title)}).encode()


def import_libraries() -> None:
    """Import what a report needs now, so that the first report does not wait for it."""
    import app.analysis.pipeline  # noqa: F401
    import app.analysis.report  # noqa: F401


def _report_zip(write_report: Callable[..., list[str]], result: Any, scores: Any, title: str,
                study_id: int, progress: Progress) -> bytes:
    buffer = io.BytesIO()
    with tempfile.TemporaryDirectory() as tmp, zipfile.ZipFile(buffer, "w",
                                                               zipfile.ZIP_DEFLATED) as archive:
        paths = write_report(result, scores, tmp, title=title)
        progress(0.9, "packing the archive")
        for path in paths:
            archive.write(path, f"study{study_id}_report/{Path(path).relative_to(tmp)}")
    return buffer.getvalue()


def _exports_zip(session: Session, study: Any, who: Inclusion, include_private: bool,
                 progress: Progress) -> bytes:
    """Every research export and the codebook (and the private table if asked) in one ZIP."""
    from app.analysis.exports import to_csv
    from app.analysis.private import private_participants
    from app.api.console_service import exports

    export = exports(session, study, who)
    files = export.files()
    buffer = io.BytesIO()
    with zipfile.ZipFile(buffer, "w", zipfile.ZIP_DEFLATED) as archive:
        for i, (name, text) in enumerate(files.items()):
            progress(0.05 + 0.9 * i / len(files), name)
            archive.writestr(f"study{study.id}/{name}", text)
        if include_private:
            archive.writestr(f"study{study.id}/{PRIVATE_EXPORT}.csv",
                             to_csv(private_participants(export)))
    return buffer.getvalue()
