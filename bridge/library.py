"""The texture library the extension uses: the bundled one, or the user's own folder."""

from pathlib import Path

from ..core.textures import TextureLibrary

BUNDLED = Path(__file__).resolve().parents[1] / "database" / "textures"

_cache = {}


def library_root(settings=None) -> Path:
    custom = getattr(settings, "library_path", "") if settings is not None else ""
    if custom:
        import bpy

        return Path(bpy.path.abspath(custom))
    return BUNDLED


def get_library(settings=None) -> TextureLibrary:
    """The library, loaded once per folder and reloaded when its index changes on disk."""
    root = library_root(settings)
    index = root / "library.json"
    stamp = index.stat().st_mtime_ns if index.is_file() else None
    cached = _cache.get(root)
    if cached and cached[0] == stamp:
        return cached[1]
    library = TextureLibrary.load(root)  # raises TextureLibraryError with a clear message
    _cache[root] = (stamp, library)
    return library
