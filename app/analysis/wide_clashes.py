"""Two columns of the wide export with one name, found before a study is made.

A typed item's wide column joins where it is asked, its questionnaire's id and its own id
with ``_`` (``app.analysis.wide_names``), so different items can meet in one name: an item
``liked_1`` beside a multi ``liked`` (whose first option is ``liked_1``), questionnaire ``a_b``
item ``c`` and questionnaire ``a`` item ``b_c``, or an item and a column the export always has
(questionnaire ``is`` item ``test`` after consent is ``is_test``). A CSV with two columns of one
name loses one of them in every statistics package, so such a protocol is refused at the item's
field path.

The names are the export's own (:func:`app.analysis.wide_names.wide_column_sources`), so the check
and the export cannot disagree. It needs the analysis layer, so the protocol check of
``app.study`` cannot run it; ``app.api.protocol_service`` runs it on every protocol a study can be
made from (a protocol text checked or stored, a protocol file).
"""

from __future__ import annotations

from app.analysis.wide_names import WideColumn, wide_column_sources
from app.study.protocol import Protocol


def _describe(column: WideColumn) -> str:
    if column.item is None:
        return f"the export's own column ({column.description})"
    questionnaire, item, where = column.item
    return f"questionnaire {questionnaire!r} item {item!r} ({where})"


def wide_column_problems(protocol: Protocol) -> list[str]:
    """Each pair of a protocol's own item and another item or column that would give two wide
    columns of one name, as ``<item's field path>.id: <message>`` (the first such column of the
    pair; a pair meets once per condition or format, and one message is enough)."""
    paths = {(q.id, item.id): f"custom_questionnaires.{i}.items.{j}.id"
             for i, q in enumerate(protocol.custom_questionnaires)
             for j, item in enumerate(q.items)}
    first: dict[str, WideColumn] = {}
    problems: dict[tuple[object, ...], str] = {}
    for column in wide_column_sources(protocol):
        other = first.setdefault(column.name, column)
        if other is column:
            continue
        # At the protocol's own item: this column's, or else the earlier one's (a shipped
        # questionnaire's items and the export's own columns are unique among themselves).
        path = next((paths[c.item[:2]] for c in (column, other)
                     if c.item is not None and c.item[:2] in paths), None)
        if path is None:
            continue
        items = tuple(c.item[:2] if c.item is not None else None for c in (other, column))
        problems.setdefault((path, *items), (
            f"{path}: {_describe(column)} and {_describe(other)} would both be the wide "
            f"export's column {column.name!r}; change one of the ids so that every column has "
            "a name of its own"))
    return list(problems.values())
