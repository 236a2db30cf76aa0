"""Clips for an object store or a CDN: each picture under the hash of its bytes.

``afs-study render --publish DIR`` copies every picture of an index into ``DIR`` as
``<sha256 of the file, 32 hex digits>.webp`` and records which clip name each file holds in
``published.json`` in the scene's folder of the clip cache. A server with ``AFS_CLIP_BASE_URL``
links each picture there (``<base>/<hash>.webp``) instead of to itself; the files of ``DIR``
can be copied to the store as they are, any number of times and from any number of renders:
a file's name changes when and only when its bytes do, so a CDN may keep each forever.
"""

from __future__ import annotations

import hashlib
import json
import os
import tempfile
from collections.abc import Mapping
from pathlib import Path
from typing import TYPE_CHECKING

from app.render.encode import EXTENSION

if TYPE_CHECKING:  # the cache reads this module's manifest (ClipCache.index)
    from app.render.clips import ClipCache, ClipIndex

#: In a scene's folder of the clip cache: clip name -> the published file's name.
MANIFEST = "published.json"


def content_name(data: bytes) -> str:
    """The published file name of a picture: the hash of its bytes."""
    return f"{hashlib.sha256(data).hexdigest()[:32]}.{EXTENSION}"


def published_names(cache: ClipCache, scene: str) -> dict[str, str]:
    """The scene's clip names and their published files (empty if none were published)."""
    try:
        data = json.loads((cache.root / scene / MANIFEST).read_text())
    except (OSError, ValueError):
        return {}
    return {str(k): str(v) for k, v in data.items()} if isinstance(data, dict) else {}


def publish(cache: ClipCache, index: ClipIndex, target: str | Path) -> dict[str, str]:
    """Copy every picture of ``index`` into ``target`` under its content name; record them.

    Returns clip name -> published file for the index's pictures. Files already in ``target``
    are kept (the same name is the same bytes)."""
    target = Path(target)
    target.mkdir(parents=True, exist_ok=True)
    names: dict[str, str] = {}
    for name in sorted(index.names):
        path = cache.file(name)
        if path is None:
            raise ValueError(f"picture {name} is not in the clip cache {cache.root}")
        data = path.read_bytes()
        names[name] = content_name(data)
        if not (target / names[name]).is_file():
            _write(target / names[name], data)
    manifest = {**published_names(cache, index.scene), **names}
    _write(cache.root / index.scene / MANIFEST,
           (json.dumps(manifest, indent=0, sort_keys=True) + "\n").encode())
    return names


def clip_url(base_url: str, published_names: Mapping[str, str], name: str) -> str | None:
    """Where a picture is in the store, or None if it was not published."""
    file = published_names.get(name)
    return f"{base_url.rstrip('/')}/{file}" if file else None


def _write(path: Path, data: bytes) -> None:
    """Whole or not at all: a server (or a copy to the store) never sees half a file."""
    handle, tmp = tempfile.mkstemp(dir=path.parent, prefix=".tmp-")
    with os.fdopen(handle, "wb") as out:
        out.write(data)
    os.replace(tmp, path)
