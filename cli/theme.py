"""A theme as users give it: five hex codes (core/palette.parse_theme reads them) or a preset id."""

from __future__ import annotations

from ..core.errors import ColorizerError
from ..core.palette import parse_theme


def theme_colors(value) -> tuple[list, str]:
    """(five sRGB triples in 0-1, how the theme was given) of hex codes, a JSON list of them, or a preset id."""
    if isinstance(value, (list, tuple)):
        if not all(isinstance(v, str) for v in value):
            raise ColorizerError(f"a theme list holds hex codes, got {value!r}")
        value = " ".join(value)
    if not isinstance(value, str) or not value.strip():
        raise ColorizerError("a recommendation needs a theme: five hex codes or a preset id such as ncp-001")
    text = value.strip()
    if "#" in text or len(text.replace(",", " ").replace(";", " ").split()) > 1:
        return [tuple(float(c) for c in rgb) for rgb in parse_theme(text)], text
    from ..core import theme_presets

    try:
        preset = theme_presets.preset_theme(text)
    except ColorizerError as exc:
        try:  # six hex digits without '#' is a colour, not a preset id
            return [tuple(float(c) for c in rgb) for rgb in parse_theme(text)], text
        except ColorizerError:
            raise exc from None
    return [tuple(float(c) for c in rgb) for rgb in preset["rgb"]], f"{text} ({' '.join(preset['colors'])})"
