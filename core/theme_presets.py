"""The preset themes bundled with the extension (database/themes/presets.json), read without Blender."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from .errors import ColorizerError, PaletteError
from .palette import parse_hex

PRESETS = Path(__file__).resolve().parents[1] / "database" / "themes" / "presets.json"
_presets: dict = {}


def preset_themes(path: Path = PRESETS) -> list:
    """[{"id", "name", "colors": [hex x5]}] of database/themes/presets.json ([] when it is missing)."""
    try:
        stamp = path.stat().st_mtime_ns
    except OSError:
        return []
    cached = _presets.get(str(path))
    if cached is None or cached[0] != stamp:
        try:
            data = json.loads(path.read_text(encoding="utf-8"))
            themes = [t for t in data["themes"] if isinstance(t.get("id"), str) and len(t.get("colors", ())) == 5]
        except (OSError, ValueError, KeyError, TypeError, AttributeError):
            themes = []
        _presets[str(path)] = (stamp, themes)
    return _presets[str(path)][1]


def preset_theme(ident: str, path: Path = PRESETS) -> dict:
    for theme in preset_themes(path):
        if theme["id"] == ident:
            try:
                colors = [parse_hex(h) for h in theme["colors"]]
            except (PaletteError, ValueError, TypeError):
                raise ColorizerError(f"The preset theme {ident!r} is not five valid colours") from None
            return {**theme, "rgb": np.stack(colors)}
    if not preset_themes(path):
        raise ColorizerError(f"No preset themes: {path} is missing or unreadable (python -m dev.build.theme_presets)")
    raise ColorizerError(f"There is no preset theme {ident!r}")
