"""Colorize by image: each image part's swatch, and which scene object follows which reference.

Given an image object (its parts: roles, material category, palette), every
part gets the swatch of its material category whose palette lies nearest the
part's (equation 2), the other M-1 kept as alternatives. Every swatch is
planned as it will be written (core/recolour.py): a recolourable one in the
part's colour, a natural one moved a little toward it inside its category's
colours, and its distance is that of the written palette; the alternatives
are ranked by that distance, so the list reads in the order it is shown. Pure numpy: the
Blender layer segments the mesh and writes the materials.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from . import materials, recolour
from .errors import ColorizerError, TextureLibraryError
from .palette import DEFAULT_SPACE, palette_distance, palette_distances
from .textures import TOP_M, Match, Swatch, TextureLibrary, choose

# A part without a material category (a photo's parts) takes its first role's usual material.
ROLE_MATERIAL = {
    "frame": "wood", "legs": "wood", "top": "wood", "body": "wood", "door": "wood", "drawer": "wood",
    "shelf": "wood", "headboard": "wood", "base": "metal", "stem": "metal", "handle": "metal", "rod": "metal",
    "seat": "fabric", "back": "fabric", "cushion": "fabric", "arms": "fabric", "pillow": "fabric",
    "mattress": "fabric", "bedclothes": "fabric", "shade": "fabric", "curtain": "fabric", "bulb": "glass",
    "glass": "glass", "rug": "carpet", "border": "carpet", "wall": "paint", "floor": "wood",
}


@dataclass(frozen=True)
class PartPlan:
    index: int                  # the part's index in its image object
    roles: tuple
    material_category: str
    reference: np.ndarray       # (5, 3) the part's palette, sRGB 0-1
    matches: tuple              # the M library swatches nearest by equation 2 (Match), as written and
                                # ranked by their written palettes' distance; empty: no swatch of that category
    chosen: int                 # index into matches (0 unless randomised or picked by the user)
    target: np.ndarray | None = None  # the colour the part is written in (recolour.target_colour)

    @property
    def match(self) -> Match | None:
        return self.matches[self.chosen] if self.matches else None

    @property
    def tint(self) -> np.ndarray | None:
        """The colour the chosen swatch is recoloured to; None: written as it is."""
        return self.match.swatch.tint if self.match else None

    @property
    def flat_color(self) -> np.ndarray:
        """The colour of a part no swatch can serve: its target colour."""
        return recolour.target_colour(self.reference) if self.target is None else self.target


def part_material(part) -> str:
    if part.material_category in materials.BY_NAME:
        return part.material_category
    for role in part.roles:
        if role in ROLE_MATERIAL:
            return ROLE_MATERIAL[role]
    return materials.DEFAULT_CATEGORY


def plan_parts(image_object, library: TextureLibrary, *, randomize: bool = False, seed: int = 0,
               space: str = DEFAULT_SPACE, m: int = TOP_M) -> list[PartPlan]:
    """A swatch for every part of the image object."""
    if not image_object.parts:
        raise ColorizerError(f"image object {image_object.id} has no parts")
    plans = []
    for k, part in enumerate(image_object.parts):
        category = part_material(part)
        reference = np.asarray(part.palette.colors, dtype=np.float64)
        target = recolour.target_colour(reference)
        try:
            raw = library.top_matches(reference, category, m=m, space=space)
        except TextureLibraryError:
            raw = []
        # Ranked by the palette as written (what the part will show, and what the panel lists beside
        # each alternative), not by the library swatch's own: a recolourable swatch takes the part's
        # colour anyway, so the order is how well its light and dark detail fits the part.
        matches = written_matches(library, raw, reference, target, space)
        chosen = 0
        if matches and randomize:
            chosen = matches.index(choose(list(matches), randomize=True, seed=seed * 1009 + k))
        plans.append(PartPlan(k, tuple(part.roles), category, reference, matches, chosen, target))
    return plans


def written_match(library: TextureLibrary, match: Match, reference, target, space: str = DEFAULT_SPACE) -> Match:
    """A library match as written for a part: its swatch tinted, its distance that of the written palette."""
    swatch = library.as_written(match.swatch, target)
    distance = palette_distance(reference, swatch.written_colors, space) if swatch.tint is not None else match.distance
    return Match(swatch, float(distance), match.distance)


def written_matches(library: TextureLibrary, raw, reference, target, space: str = DEFAULT_SPACE) -> tuple:
    """written_match of every match of one part, in one pass of array operations, nearest as written first.

    The written palettes of all alternatives are computed together (the
    shader's formula of core/recolour.recolour_linear, on every palette at
    once) and measured with one palette_distances call: planning a room
    recolours some 400 alternatives, one at a time this was most of the plan.
    Ties keep the library's order.
    """
    raw = list(raw)
    if not raw:
        return ()
    tinted = [library.as_written(m.swatch, target) for m in raw]
    colors = np.stack([np.asarray(m.swatch.palette.colors, dtype=np.float64) for m in raw])      # (M, 5, 3)
    weights = np.stack([np.asarray(m.swatch.palette.weights, dtype=np.float64) for m in raw])    # (M, 5)
    has_tint = np.array([t.tint is not None for t in tinted])
    distances = np.array([m.distance for m in raw], dtype=np.float64)
    if has_tint.any():
        rows = np.flatnonzero(has_tint)
        tints = np.stack([tinted[r].tint for r in rows])
        categories = [tinted[r].category for r in rows]
        written = recolour.recolour_palettes(colors[rows], weights[rows], tints, categories)
        distances[rows] = palette_distances(np.asarray(reference, dtype=np.float64), written, space)
    order = np.argsort(distances, kind="stable")
    return tuple(Match(tinted[i], float(distances[i]), raw[i].distance) for i in order)


def written_swatch(library: TextureLibrary, swatch, reference) -> Swatch:
    """A library swatch as written for a part whose reference palette is `reference` (picking an alternative)."""
    return library.as_written(swatch, recolour.target_colour(reference))


def counterparts(scene_objects: list[tuple[str, str]], record_objects: list) -> dict:
    """Scene object name -> the reference image object it follows (None: no counterpart).

    `scene_objects` are (name, category) pairs; `record_objects` the image
    objects of a scene record. Objects of one category take that category's
    references in turn, so two chairs of a room with two chairs follow both.
    """
    by_category: dict[str, list] = {}
    for o in record_objects:
        by_category.setdefault(o.category, []).append(o)
    used: dict[str, int] = {}
    out = {}
    for name, category in scene_objects:
        options = by_category.get(category)
        if not options:
            out[name] = None
            continue
        k = used.get(category, 0)
        out[name] = options[k % len(options)]
        used[category] = k + 1
    return out

