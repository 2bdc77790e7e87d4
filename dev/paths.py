"""Where development code finds the repository, its caches and the shared data.

The data folder (photos, palettes, ambientCG contact sheets) is the one
setting: the `FCOL_DATA` environment variable, else `../shared/data` beside
the repository.
"""

import os
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
DATA = Path(os.environ["FCOL_DATA"]) if os.environ.get("FCOL_DATA") else ROOT.parent / "shared" / "data"
PHOTOS = DATA / "photos"
PALETTES = DATA / "palettes"

CACHE = ROOT / ".cache"
DATABASE_CACHE = CACHE / "fcol-database"  # the full database build: models, renders, photos, features
MODELS = DATABASE_CACHE / "models"
OUTSIDE_MODELS = DATABASE_CACHE / "outside"  # Kenney and Quaternius, labelled (dev/build/outside_models.py)
SH3D = CACHE / "sh3d"
TEST_LIBRARY = ROOT / "tests" / "fixtures" / "library"  # a few of MODELS, committed (dev/build/test_library.py)
DATABASE = ROOT / "database"
REPORTS = ROOT / "reports"
SCENES = ROOT / "samples" / "scenes"
APARTMENT = "apartment"  # SCENES/apartment: a home of six rooms, for scale (dev/bench_scale.py)


def sample_rooms() -> list:
    """The sample rooms' scene.json files (SCENES/<type>/scene.json), the apartment left out."""
    return [p for p in sorted(SCENES.glob("*/scene.json")) if p.parent.name != APARTMENT]
