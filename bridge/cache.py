"""Loading a database folder once, and again only when its index file changes on disk."""

from pathlib import Path

_loaded = {}


def load_cached(index: Path, load):
    """`load(index.parent)`, reused while `index` keeps the same modification time."""
    stamp = index.stat().st_mtime_ns if index.is_file() else None
    cached = _loaded.get(index)
    if cached and cached[0] == stamp:
        return cached[1]
    value = load(index.parent)  # raises the loader's own error with a clear message
    _loaded[index] = (stamp, value)
    return value
