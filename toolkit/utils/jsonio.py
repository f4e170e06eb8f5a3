"""Reading the project's small JSON files with one-line errors."""

from __future__ import annotations

import json
from pathlib import Path


def read_json(path: Path, error: type[Exception] = ValueError):
    """Parse `path`; a corrupt file raises `error` naming the file and the JSON problem."""
    try:
        return json.loads(Path(path).read_text())
    except json.JSONDecodeError as e:
        raise error(f"{path}: corrupt JSON ({e})") from None
