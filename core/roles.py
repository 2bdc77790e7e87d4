"""Furniture categories and the part roles of each.

One small vocabulary of roles per category means a model's components are
labelled once, and an image object's parts are groups of roles: one
classifier per category then serves every image segmentation (a bed image
with parts {frame, mattress} | {bedclothes, pillow} and another with
{frame} | {mattress, bedclothes} | {pillow} use the same labelled models).
"""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class Category:
    name: str
    label: str
    roles: tuple  # part roles, the first is the default for an unlabelled component
    surface: bool = False  # a room surface (wall, floor) rather than furniture


_SEATING = ("frame", "seat", "back", "cushion", "legs", "arms")
_TABLE = ("top", "base", "legs", "drawer", "glass")
_CASE = ("body", "door", "drawer", "shelf", "handle", "legs", "glass", "top")

CATEGORIES = (
    Category("chair", "Chair", _SEATING),
    Category("armchair", "Armchair", _SEATING),
    Category("sofa", "Sofa", ("frame", "seat", "back", "cushion", "pillow", "legs", "arms")),
    Category("dining_table", "Dining table", _TABLE),
    Category("side_table", "Side table", _TABLE),
    Category("coffee_table", "Coffee table", _TABLE),
    Category("desk", "Desk", _TABLE),
    Category("bed", "Bed", ("frame", "headboard", "mattress", "bedclothes", "pillow", "legs")),
    Category("nightstand", "Nightstand", _CASE),
    Category("cabinet", "Cabinet / dresser", _CASE),
    Category("wardrobe", "Wardrobe", _CASE),
    Category("bookcase", "Bookcase / shelf", _CASE),
    Category("tv_stand", "TV stand", _CASE),
    Category("lamp", "Lamp", ("base", "stem", "shade", "bulb")),
    Category("curtain", "Curtain", ("curtain", "rod")),
    Category("rug", "Rug / carpet", ("rug", "border")),
    Category("wall", "Wall", ("wall",), surface=True),
    Category("floor", "Floor", ("floor",), surface=True),
)

BY_NAME = {c.name: c for c in CATEGORIES}
NAMES = tuple(c.name for c in CATEGORIES)
FURNITURE = tuple(c.name for c in CATEGORIES if not c.surface)


def category(name: str) -> Category:
    try:
        return BY_NAME[name]
    except KeyError:
        raise KeyError(f"unknown furniture category {name!r}; known: {', '.join(NAMES)}") from None


def role_index(category_name: str, role: str) -> int:
    roles = category(category_name).roles
    if role not in roles:
        raise KeyError(f"{role!r} is not a role of {category_name}; roles: {', '.join(roles)}")
    return roles.index(role)
