"""The texture library the extension uses: the bundled one, or the user's own folder."""

from pathlib import Path

from ..core.textures import TextureLibrary
from .cache import load_cached

BUNDLED = Path(__file__).resolve().parents[1] / "database" / "textures"


def library_root(settings=None) -> Path:
    custom = getattr(settings, "library_path", "") if settings is not None else ""
    if custom:
        import bpy

        return Path(bpy.path.abspath(custom))
    return BUNDLED


def get_library(settings=None) -> TextureLibrary:
    """The library, loaded once per folder and reloaded when its index changes on disk."""
    return load_cached(library_root(settings) / "library.json", TextureLibrary.load)
