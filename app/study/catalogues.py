"""Keeping the catalogues current: extract the messages (``babel.cfg``) and update each one.

Run from a checkout (``python -m app.study.catalogues``). English, the source language, gets every
message id as its own translation, so that every catalogue is complete in the same way; a new
message in another catalogue is left untranslated (and the catalogue test fails until it is).
"""

from __future__ import annotations

import copy
from pathlib import Path

from babel.messages.catalog import Catalog
from babel.messages.extract import extract_from_dir
from babel.messages.frontend import parse_mapping_cfg
from babel.messages.pofile import read_po, write_po

from app.study.i18n import DOMAIN, LANGUAGES, catalogue_path

ROOT = Path(__file__).resolve().parents[2]


def extract() -> Catalog:
    """Every message of the sources ``babel.cfg`` names, as a template catalogue."""
    with (ROOT / "babel.cfg").open() as f:
        method_map, options_map = parse_mapping_cfg(f)
    template = Catalog(domain=DOMAIN, project="afs-study")
    for filename, lineno, message, comments, context in extract_from_dir(
            ROOT, method_map, options_map, comment_tags=("Translators:",), strip_comment_tags=True):
        template.add(message, None, [(filename, lineno)], auto_comments=comments, context=context)
    return template


def read_catalogue(language: str) -> Catalog:
    with catalogue_path(language).open("rb") as f:
        return read_po(f, locale=language, domain=DOMAIN)


def update_catalogues() -> None:
    """Bring every shipped catalogue up to date with the sources (obsolete messages dropped)."""
    extracted = extract()
    for language in LANGUAGES:
        # A copy each: Babel adds a new message's own object to a catalogue, and English then
        # fills in its text, which would leave a new message "translated" in the next one.
        template = copy.deepcopy(extracted)
        path = catalogue_path(language)
        if path.exists():
            catalog = read_catalogue(language)
            catalog.update(template, no_fuzzy_matching=True)
            catalog.obsolete.clear()
        else:
            path.parent.mkdir(parents=True, exist_ok=True)
            catalog = Catalog(locale=language, domain=DOMAIN, project="afs-study")
            catalog.update(template, no_fuzzy_matching=True)
        catalog.header_comment = (f"# The afs-study participant pages: the {language} catalogue.\n"
                                  "# Updated by `python -m app.study.catalogues`; see babel.cfg.")
        catalog.fuzzy = False  # the header: a fuzzy header is left out when compiled
        catalog.version = "1"
        catalog.msgid_bugs_address = ""
        catalog.last_translator = "afs-study"
        catalog.language_team = "afs-study"
        if language == "en":
            for message in catalog:
                if message.id:
                    message.string = message.id
        with path.open("wb") as f:
            write_po(f, catalog, width=100, omit_header=False, sort_output=True,
                     include_lineno=False)


if __name__ == "__main__":  # re-extract the messages and update every catalogue
    update_catalogues()
