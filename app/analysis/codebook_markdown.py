"""``codebook.md``: the codebook of ``app.analysis.codebook`` for people, with the questionnaire
items' wording and scales and which participants the export holds."""

from __future__ import annotations

from collections.abc import Mapping, Sequence

from app.analysis.analysis_columns import ANALYSIS_NOTE, ANALYSIS_TABLES
from app.analysis.codebook import column_codes, item_scale, questionnaire_items, table_columns
from app.analysis.inclusion import Inclusion
from app.study.protocol import Protocol


def codebook_markdown(protocol: Protocol, title: str = "Codebook",
                      inclusion: Inclusion | None = None,
                      left_out: Mapping[str, Sequence[int]] | None = None) -> str:
    """The codebook for people: tables and columns, codes, and the questionnaire items.

    Parameters
    ----------
    protocol : Protocol
        The study's protocol (its conditions, formats and questionnaires).
    title : str
        The first heading.
    inclusion : Inclusion, optional
        Which participants the export includes (default: withdrawn and test ones left out).
    left_out : mapping, optional
        The participants the export left out, by reason (``withdrawn``, ``test``).
    """
    codes = column_codes(protocol)
    inclusion = inclusion or Inclusion()
    lines = [f"# {title}", "", f"Protocol `{protocol.id}`: {protocol.title}.", "",
             "Every file is UTF-8 CSV with a header row; empty cells are missing values. "
             "Participants are identified by their numeric `participant` id only.", "",
             "## Participants in this export", "", _who(inclusion, left_out or {}), ""]
    current = None
    for table, (column, kind, description) in table_columns(protocol):
        if table != current:
            current = table
            lines += ["", f"## {table}.csv", "", "| column | type | description |",
                      "|---|---|---|"]
        lines.append(f"| `{column}` | {kind} | {_md(description)} |")
    lines += ["", "## Codes", ""]
    for column, values in codes.items():
        if column == "item":
            continue
        lines += [f"### `{column}`", "", "| code | meaning |", "|---|---|"]
        lines += [f"| `{code}` | {_md(meaning)} |" for code, meaning in values.items()]
        lines.append("")
    lines += ["## Analysis tables", "", ANALYSIS_NOTE]
    for table, cols in ANALYSIS_TABLES.items():
        lines += ["", f"### {table}.csv", "", "| column | type | description |", "|---|---|---|"]
        lines += [f"| `{column}` | {kind} | {_md(description)} |"
                  for column, kind, description in cols]
    lines += ["", "## Questionnaire items", ""]
    items = questionnaire_items(protocol)
    if protocol.language == "en":
        lines += ["| instrument | item | text | scale | measure |", "|---|---|---|---|---|"]
        lines += [f"| `{item['instrument']}` | `{item['item']}` | {_md(item['text'])} | "
                  f"{_md(item_scale(item))} | `{item['measure']}` |" for item in items]
        return "\n".join(lines) + "\n"
    lines += [f"Participants read the items in `{protocol.language}` (the protocol's "
              "language); each is given in that language and in English.", "",
              "| instrument | translation |", "|---|---|"]
    lines += [f"| `{i}` | {_md(note)} |" for i, note in
              dict.fromkeys((it["instrument"], it["translation"]) for it in items)]
    lines += ["", f"| instrument | item | text ({protocol.language}) | scale "
              f"({protocol.language}) | text (en) | scale (en) | measure |",
              "|---|---|---|---|---|---|---|"]
    lines += [f"| `{item['instrument']}` | `{item['item']}` | {_md(item['text'])} | "
              f"{_md(item_scale(item))} | {_md(item['text_en'])} | "
              f"{_md(item_scale(item, english=True))} | `{item['measure']}` |" for item in items]
    return "\n".join(lines) + "\n"


def _who(inclusion: Inclusion, left_out: Mapping[str, Sequence[int]]) -> str:
    text = (f"This export: {inclusion.describe()} "
            "By default withdrawn participants (`status` withdrawn, whatever they had answered) "
            "and test participants (`is_test` true: the experimenter's preview) are left out of "
            "every table and of the analysis; the options `include_withdrawn` and "
            "`include_test` (`afs-study export --include-withdrawn --include-test`, the same "
            "for `afs-study analyze`) include them. Every table has the `status` and `is_test` "
            "columns, so they can be filtered again later.")
    for reason in ("withdrawn", "test"):
        ids = list(left_out.get(reason, ()))
        if ids:
            text += f" Left out as {reason}: {len(ids)} (participant {', '.join(map(str, ids))})."
    return text


def _md(text: str) -> str:
    return " ".join(str(text).split()).replace("|", "\\|")
