"""The texture library: loading it safely and retrieving swatches by palette.

On disk (built by `make textures`, python -m dev.build.textures) a library is a folder with
`library.json` (schema below), `images/` and `ATTRIBUTION.md`:

    {"schema": "furniture_colorizer.textures", "schema_version": 1,
     "swatches": [{"id": "acg-wood-014", "category": "wood",
                   "palette": {"colors": ["#A1B2C3", ...5], "weights": [...5]},
                   "tile_size_m": 1.0, "image": "images/acg-wood-014.jpg",
                   "source": "...", "licence": "CC0-1.0", "attribution": "..."}]}

Only JSON is parsed; nothing in a library can execute code.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np

from . import materials, recolour
from .errors import PaletteError, TextureLibraryError
from .jsonfile import read_versioned
from .palette import DEFAULT_SPACE, PALETTE_SIZE, Palette, distances_in_space, to_space

SCHEMA = "furniture_colorizer.textures"
SCHEMA_VERSION = 1
TOP_M = 10


@dataclass(frozen=True)
class Swatch:
    id: str
    category: str
    palette: Palette
    tile_size_m: float
    image_path: Path
    source: str
    licence: str
    attribution: str
    # The colour the swatch is written in (sRGB), None: as it is. Library
    # swatches have none; a plan's swatches carry theirs to the writer.
    tint: np.ndarray | None = field(default=None, compare=False)

    def tinted(self, tint) -> "Swatch":
        return replace(self, tint=None if tint is None else np.asarray(tint, dtype=np.float64))

    @property
    def written_colors(self) -> np.ndarray:
        """The palette's colours as the material shows them (core/recolour.py)."""
        return recolour.recolour_palette(self.palette, self.tint, self.category)


@dataclass(frozen=True)
class Match:
    swatch: Swatch
    distance: float              # of the swatch as written (its tint applied) to the query
    raw_distance: float | None = None  # of the library swatch as it is; None: the same


class TextureLibrary:
    def __init__(self, swatches: list[Swatch], root: Path):
        if not swatches:
            raise TextureLibraryError(f"the texture library in {root} has no swatches")
        self.root = root
        self.swatches = swatches
        self.by_id = {s.id: s for s in swatches}
        self._colors = np.stack([s.palette.colors for s in swatches])
        self._weights = np.stack([s.palette.weights for s in swatches])
        cats = np.array([s.category for s in swatches])
        self._index = {c: np.flatnonzero(cats == c) for c in materials.NAMES}
        self._gamuts = {}
        self._in_space = {}

    @staticmethod
    def load(root: str | Path) -> "TextureLibrary":
        root = Path(root)
        index = root / "library.json"
        data = read_versioned(index, SCHEMA, SCHEMA_VERSION, TextureLibraryError, "texture library")
        swatches = []
        try:
            for entry in data["swatches"]:
                if entry["category"] not in materials.BY_NAME:
                    raise TextureLibraryError(f"swatch {entry['id']} has unknown category {entry['category']!r}")
                swatches.append(
                    Swatch(
                        id=str(entry["id"]),
                        category=entry["category"],
                        palette=Palette.from_json(entry["palette"]),
                        tile_size_m=float(entry["tile_size_m"]),
                        image_path=root / entry["image"],
                        source=str(entry["source"]),
                        licence=str(entry["licence"]),
                        attribution=str(entry.get("attribution", "")),
                    )
                )
        except (KeyError, TypeError, ValueError, PaletteError) as exc:
            raise TextureLibraryError(f"{index.name} of the texture library is corrupt: {exc!r}") from None
        return TextureLibrary(swatches, root)

    def categories(self) -> dict[str, int]:
        return {c: len(ix) for c, ix in self._index.items() if len(ix)}

    def top_matches(self, query: np.ndarray, category: str, m: int = TOP_M,
                    space: str = DEFAULT_SPACE) -> list[Match]:
        """The `m` swatches of `category` nearest to the query palette by D (equation 2)."""
        idx = self._index.get(category)
        if idx is None:
            raise TextureLibraryError(f"unknown material category {category!r}")
        if len(idx) == 0:
            raise TextureLibraryError(f"the texture library has no {category} swatches")
        query = np.asarray(query, dtype=np.float64).reshape(-1, 3)
        dist = distances_in_space(to_space(query, space), self._colors_in(category, space))
        order = np.argsort(dist, kind="stable")[:m]
        return [Match(self.swatches[idx[i]], float(dist[i])) for i in order]

    def nearest_to_color(self, color: np.ndarray, category: str, m: int = TOP_M,
                         space: str = DEFAULT_SPACE) -> list[Match]:
        """Swatches of `category` whose palette, weighted by bin size, lies nearest one colour.

        Equation 2 with a single query colour would favour swatches that merely
        contain the colour somewhere; weighting by the bins asks that most of
        the swatch has it.
        """
        idx = self._index.get(category)
        if idx is None or len(idx) == 0:
            raise TextureLibraryError(f"the texture library has no {category} swatches")
        q = to_space(np.asarray(color, dtype=np.float64).reshape(1, 3), space)
        c = self._colors_in(category, space)
        dist = (np.linalg.norm(c - q[None], axis=-1) * self._weights[idx]).sum(axis=1)
        dist = dist / np.maximum(self._weights[idx].sum(axis=1), 1e-9) * PALETTE_SIZE
        order = np.argsort(dist, kind="stable")[:m]
        return [Match(self.swatches[idx[i]], float(dist[i])) for i in order]

    def _colors_in(self, category: str, space: str) -> np.ndarray:
        """The palettes of a category's swatches in a colour space (palette.to_space), converted once: every
        part planned ranks its category's swatches."""
        key = (category, space)
        if key not in self._in_space:
            converted = to_space(self._colors[self._index[category]], space)
            converted.setflags(write=False)
            self._in_space[key] = converted
        return self._in_space[key]

    def gamut(self, category: str) -> "recolour.Gamut | None":
        """The natural gamut of a category's swatches; None when the library has none of it."""
        if category not in self._gamuts:
            idx = self._index.get(category)
            self._gamuts[category] = (recolour.natural_gamut([self.swatches[i] for i in idx])
                                      if idx is not None and len(idx) else None)
        return self._gamuts[category]

    def as_written(self, swatch: Swatch, target) -> Swatch:
        """The swatch with the tint it takes for a target colour (recolour.tint_for)."""
        return swatch.tinted(recolour.tint_for(swatch.category, swatch.palette, target, self.gamut(swatch.category)))


def in_natural_gamut(category: str, srgb, library: TextureLibrary) -> bool:
    """Whether a written colour lies in the colours its category comes in.

    Any colour for a recolourable category; inside the convex hull of the
    category's swatch colours (core/recolour.Gamut) for a natural one; any
    colour for a category the library has no swatches of (nothing to bound it).
    """
    if materials.category(category).recolourable:
        return True
    gamut = library.gamut(category)
    return True if gamut is None else gamut.contains(srgb)


def choose(matches: list[Match], *, randomize: bool = False, seed: int = 0) -> Match:
    """The best match, or with `randomize` a seeded pick among the top M for variety."""
    if not matches:
        raise TextureLibraryError("no swatch matches")
    if not randomize:
        return matches[0]
    return matches[int(np.random.default_rng(seed).integers(len(matches)))]
