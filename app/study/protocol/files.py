"""Protocol files: where they are found by name, and how one is read (strict YAML)."""

from __future__ import annotations

import re
from pathlib import Path
from typing import Any

import yaml

from app.study.protocol.checks import protocol_from_dict
from app.study.protocol.schema import PROTOCOL_DIR, Protocol, ProtocolError

#: What a protocol may be called (its file is ``<name>.yaml``): no paths, no dots.
PROTOCOL_NAME = re.compile(r"[a-z0-9][a-z0-9_-]{0,99}")


def protocol_dirs(extra_dir: str | Path | None = None) -> list[Path]:
    """Where protocols are found by name: ``study_protocols/``, then ``extra_dir``."""
    return [PROTOCOL_DIR] + ([Path(extra_dir)] if extra_dir else [])


def list_protocols(extra_dir: str | Path | None = None) -> list[str]:
    """Names of the protocols in ``study_protocols/`` (and ``extra_dir``), each once."""
    names = {p.stem for d in protocol_dirs(extra_dir) for p in d.glob("*.yaml")
             if PROTOCOL_NAME.fullmatch(p.stem)}
    return sorted(names)


def protocol_path(name: str, extra_dir: str | Path | None = None) -> Path | None:
    """The file of the protocol called ``name`` (the shipped one first), or None."""
    if not PROTOCOL_NAME.fullmatch(name):
        return None
    for folder in protocol_dirs(extra_dir):
        path = folder / f"{name}.yaml"
        if path.is_file():
            return path
    return None


def load_protocol(name_or_path: str | Path) -> Protocol:
    """Load and validate a protocol: a bare name from ``study_protocols/``, or a file path.

    Raises
    ------
    ProtocolError
        If the file is missing or not YAML, or if the protocol has problems (all listed).
    """
    text = str(name_or_path)
    if isinstance(name_or_path, Path) or "/" in text or text.endswith((".yaml", ".yml")):
        path = Path(name_or_path)
    else:
        path = PROTOCOL_DIR / f"{text}.yaml"
        if not path.is_file():
            raise ProtocolError([f"unknown protocol {text!r}; shipped: {list_protocols()}"],
                                source=text)
    source = str(path)
    try:
        raw = path.read_text(encoding="utf-8")
    except OSError as exc:
        raise ProtocolError([f"cannot read the file: {exc.strerror}"], source=source) from None
    try:
        data = yaml.load(raw, Loader=StrictLoader)  # noqa: S506 - a SafeLoader subclass
    except yaml.YAMLError as exc:
        raise ProtocolError([yaml_problem(exc)], source=source) from None
    return protocol_from_dict(data, source=source, base_dir=path.parent)


class StrictLoader(yaml.SafeLoader):
    """SafeLoader that refuses a key given twice in one mapping (PyYAML keeps the last)."""

    def construct_mapping(self, node: yaml.MappingNode, deep: bool = False) -> dict[Any, Any]:
        seen: set[Any] = set()
        for key_node, _ in node.value:
            key = self.construct_object(key_node, deep=deep)
            if key in seen:
                raise yaml.constructor.ConstructorError(
                    None, None, f"duplicate key {key!r}", key_node.start_mark)
            seen.add(key)
        return super().construct_mapping(node, deep=deep)


def yaml_problem(exc: yaml.YAMLError) -> str:
    mark = getattr(exc, "problem_mark", None)
    problem = getattr(exc, "problem", None) or str(exc)
    where = f"line {mark.line + 1}, column {mark.column + 1}: " if mark is not None else ""
    return f"not valid YAML: {where}{problem}"
