"""The image-model database the extension uses: the bundled default one."""

from pathlib import Path

from ..core.database import Database

BUNDLED = Path(__file__).resolve().parents[1] / "database"

_cache = {}


def get_database(root: Path = BUNDLED) -> Database:
    """The database, loaded and validated once per folder, reloaded when its manifest changes."""
    manifest = root / "manifest.json"
    stamp = manifest.stat().st_mtime_ns if manifest.is_file() else None
    cached = _cache.get(root)
    if cached and cached[0] == stamp:
        return cached[1]
    database = Database.load(root)  # raises DatabaseError with a clear message
    _cache[root] = (stamp, database)
    return database
