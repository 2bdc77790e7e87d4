"""Retexture by theme: which swatch each group of material slots gets from a theme.

Slots that shared a material keep sharing one, so a chair's four legs stay
alike. Groups are ranked by surface area and take the theme's colours in
order, the largest group the first colour, as a palette's bins are ordered.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .errors import PaletteError
from .palette import DEFAULT_SPACE, PALETTE_SIZE
from .textures import Match, TextureLibrary, choose


@dataclass(frozen=True)
class SlotGroup:
    key: object  # whatever identifies slots that shared a material
    category: str
    area: float


@dataclass(frozen=True)
class Choice:
    group: SlotGroup
    theme_index: int
    match: Match
    alternatives: list


def plan(groups: list[SlotGroup], theme: np.ndarray, library: TextureLibrary, *,
         randomize: bool = False, seed: int = 0, space: str = DEFAULT_SPACE) -> list[Choice]:
    theme = np.asarray(theme, dtype=np.float64)
    if theme.shape != (PALETTE_SIZE, 3):
        raise PaletteError(f"a theme has {PALETTE_SIZE} colours, got an array of shape {theme.shape}")
    order = sorted(range(len(groups)), key=lambda i: -groups[i].area)
    choices = [None] * len(groups)
    for rank, i in enumerate(order):
        group = groups[i]
        theme_index = rank % PALETTE_SIZE
        matches = library.nearest_to_color(theme[theme_index], group.category, space=space)
        chosen = choose(matches, randomize=randomize, seed=seed + rank)
        choices[i] = Choice(group, theme_index, chosen, matches)
    return choices
