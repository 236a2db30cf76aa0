"""The participant pages' languages: a gettext catalogue per language, read with Babel.

Every word a participant reads that is not the protocol's own text is an English message id in
the source (marked ``_()`` / ``N_()`` in Python, ``_()`` in the templates) with its translation
in ``app/locale/<language>/LC_MESSAGES/messages.po``. The ``.po`` files are the only copy: they
are compiled in memory when first used, so a wheel carries nothing else. ``python -m
app.study.catalogues`` re-extracts the messages (``babel.cfg``) and updates every catalogue.

Adding a language: one catalogue file (``app/locale/<lang>/LC_MESSAGES/messages.po``) and its
code in :data:`LANGUAGES`.
"""

from __future__ import annotations

import re
from collections.abc import Callable
from functools import lru_cache
from io import BytesIO
from pathlib import Path

from babel.messages.mofile import write_mo
from babel.messages.pofile import read_po
from babel.numbers import format_decimal, format_percent
from babel.support import Translations

#: The shipped catalogues, by primary language subtag (English is the source language).
LANGUAGES = ("en", "de")
DEFAULT_LANGUAGE = "en"
LOCALE_DIR = Path(__file__).resolve().parent.parent / "locale"
DOMAIN = "messages"
#: A BCP 47 language tag as a protocol gives it: a language subtag, then optional subtags.
_TAG = re.compile(r"^[A-Za-z]{2,3}(-[A-Za-z0-9]{1,8})*$")

Gettext = Callable[[str], str]


def N_(message: str) -> str:  # noqa: N802 - the gettext convention for "extract, do not translate"
    """Mark ``message`` for extraction where it is defined; it is translated where it is used."""
    return message


def check_language(tag: str) -> str:
    """``tag`` if it is a BCP 47 tag whose language has a shipped catalogue; ValueError if not."""
    if not isinstance(tag, str) or not _TAG.match(tag):
        raise ValueError(f"{tag!r} is not a BCP 47 language tag (like 'en', 'de' or 'de-AT')")
    if catalogue_of(tag) not in LANGUAGES:
        raise ValueError(f"unsupported language {tag!r}; the shipped languages are "
                         f"{list(LANGUAGES)}")
    return tag


def catalogue_of(tag: str) -> str:
    """The catalogue a language tag reads: its primary subtag, lower case ('de-AT' -> 'de')."""
    return tag.split("-", 1)[0].lower()


def catalogue_path(language: str) -> Path:
    return LOCALE_DIR / language / "LC_MESSAGES" / f"{DOMAIN}.po"


@lru_cache(maxsize=len(LANGUAGES))
def translations(language: str) -> Translations:
    """The compiled catalogue of ``language`` (a tag; its primary subtag picks the file)."""
    code = catalogue_of(language)
    if code not in LANGUAGES:
        raise ValueError(f"unsupported language {language!r}")
    with catalogue_path(code).open("rb") as f:
        catalog = read_po(f, locale=code, domain=DOMAIN)
    buffer = BytesIO()
    write_mo(buffer, catalog)
    buffer.seek(0)
    return Translations(buffer, domain=DOMAIN)


def gettext_for(language: str | None) -> Gettext:
    """The ``gettext`` of ``language`` (English, the message ids themselves, for None)."""
    return translations(language or DEFAULT_LANGUAGE).gettext


def number(value: float, language: str) -> str:
    """``value`` as the language writes numbers (``0.5`` -> ``0,5`` in German)."""
    return format_decimal(value, locale=catalogue_of(language))


def percent(fraction: float, language: str) -> str:
    """``fraction`` as a percentage in the language's way (``0.4`` -> ``40 %`` in German)."""
    return format_percent(fraction, locale=catalogue_of(language))
