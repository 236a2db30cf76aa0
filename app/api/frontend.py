"""Where the pages' templates and static files are, and how the app serves them."""

from __future__ import annotations

from fastapi import FastAPI
from fastapi.staticfiles import StaticFiles
from fastapi.templating import Jinja2Templates

from app.resources import resource_dir

FRONTEND_DIR = resource_dir("frontend")
templates = Jinja2Templates(directory=FRONTEND_DIR / "templates")
# ``_`` marks a participant page's words (babel.cfg extracts them); a participant page passes its
# study's gettext as ``_`` (and ``lang``), every other page reads English.
templates.env.globals["_"] = str


def mount_static(application: FastAPI) -> None:
    """Serve ``frontend/static`` at /static."""
    application.mount("/static", StaticFiles(directory=FRONTEND_DIR / "static"), name="static")
