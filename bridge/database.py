"""The image-model database the extension uses: the bundled default one."""

from pathlib import Path

from ..core.database import Database
from .cache import load_cached

BUNDLED = Path(__file__).resolve().parents[1] / "database"


def get_database(root: Path = BUNDLED) -> Database:
    """The database, loaded and validated once per folder, reloaded when its manifest changes."""
    return load_cached(root / "manifest.json", Database.load)
