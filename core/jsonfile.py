"""Reading the JSON index files of the database and the texture library, safely."""

from __future__ import annotations

import json
from pathlib import Path

from .errors import ColorizerError

MAX_FILE_BYTES = 64 * 1024 * 1024  # far above any real index; refuses memory bombs


def read_versioned(path: Path, schema: str, version: int, error: type[ColorizerError], what: str) -> dict:
    """The parsed object of an index file, after checking its schema name and version.

    Every failure raises `error` with a message a user can act on; only JSON is
    parsed, so nothing in the file can execute.
    """
    if not path.is_file():
        raise error(f"no {what} at {path.parent} ({path.name} is missing)")
    if path.stat().st_size > MAX_FILE_BYTES:
        raise error(f"{path.name} is larger than any {what} file should be")
    try:
        data = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise error(f"{path.name} of the {what} is corrupt or truncated: {exc}") from None
    if not isinstance(data, dict) or data.get("schema") != schema:
        raise error(f"{path} is not a {what} index")
    if data.get("schema_version") != version:
        raise error(f"the {what} has schema version {data.get('schema_version')}, this extension reads version {version}")
    return data
