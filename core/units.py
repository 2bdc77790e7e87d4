"""Which length unit and up axis a furniture model file was written in, guessed from its size.

Model files rarely say their unit: Sweet Home 3D writes centimetres, most
OBJ and glTF furniture is in metres, some CAD exports are in millimetres or
inches; OBJ is Y-up by convention but Blender and 3ds Max exports are often
Z-up. Read in the wrong unit a sofa arrives at a hundredth of its size and
its swatches tile a hundred times too small. The object's category knows
its plausible size (core/object_category.SIZES), so every (unit, up axis)
reading of the file's extents is tried and the one whose size fits the
category best is kept. When several fit equally (a sofa is plausible lying
on its back too), the file format's convention decides, and the guess says
it was ambiguous.

Pure Python: the caller passes the extents along the file's own x, y, z.
"""

from __future__ import annotations

from dataclasses import dataclass

from . import object_category

# Metres per file unit.
UNITS = {"m": 1.0, "cm": 0.01, "mm": 0.001, "inch": 0.0254}
UPS = ("y", "z")
# The convention first: what is assumed when the size cannot tell readings apart.
DEFAULT_UNIT = "cm"   # Sweet Home 3D, the models the extension is built around
DEFAULT_UP = "y"      # the OBJ and glTF convention
UNIT_ORDER = ("cm", "m", "mm", "inch")


@dataclass(frozen=True)
class Reading:
    unit: str
    up: str
    dimensions: tuple       # (x, y, z) in metres, Z-up, as the object will stand
    misfit: float           # object_category.misfit: 0 inside the category's usual sizes

    @property
    def plausible(self) -> bool:
        return self.misfit == 0.0


@dataclass(frozen=True)
class UnitGuess:
    unit: str
    up: str
    source: str             # "given" (both told), "size" (the size decided), "convention" (nothing could)
    ambiguous: bool         # other readings fit as well: the convention picked among them
    dimensions: tuple       # (x, y, z) metres, Z-up
    reason: str             # one line for the user

    @property
    def scale(self) -> float:
        return UNITS[self.unit]

    def as_json(self) -> dict:
        return {"unit": self.unit, "up": self.up, "source": self.source, "ambiguous": self.ambiguous,
                "dimensions_m": [round(v, 4) for v in self.dimensions], "reason": self.reason}


def z_up_dimensions(extents, unit: str, up: str) -> tuple:
    """The (x, y, z) size in metres, Z-up, of a model whose file extents are `extents`."""
    x, y, z = (float(v) * UNITS[unit] for v in extents)
    return (x, z, y) if up == "y" else (x, y, z)


def readings(extents, category: str, units=None, ups=None) -> list:
    """Every (unit, up) reading, the best fitting first; ties in the conventional order."""
    units = [units] if isinstance(units, str) else list(units or UNIT_ORDER)
    ups = [ups] if isinstance(ups, str) else list(ups or UPS)
    found = []
    for unit in units:
        for up in ups:
            dims = z_up_dimensions(extents, unit, up)
            found.append(Reading(unit, up, dims, object_category.misfit(category, dims)))
    order = {(u, a): i for i, (u, a) in enumerate((u, a) for a in UPS for u in UNIT_ORDER)}
    return sorted(found, key=lambda r: (r.misfit, order[(r.unit, r.up)]))


def guess(extents, category: str, *, unit: str | None = None, up: str | None = None) -> UnitGuess:
    """The unit and up axis of a model of `category` whose file extents are `extents`.

    `unit` or `up` given (not None) are taken as told and only the other is
    guessed.
    """
    if unit is not None and unit not in UNITS:
        raise ValueError(f"unknown unit {unit!r} (expected {', '.join(UNITS)})")
    if up is not None and up not in UPS:
        raise ValueError(f"unknown up axis {up!r} (expected {' or '.join(UPS)})")
    extents = [float(v) for v in extents]
    if len(extents) != 3 or not all(v >= 0 and v == v and v != float("inf") for v in extents) or max(extents) <= 0:
        raise ValueError(f"a model's extents must be three finite sizes, not all 0: {extents}")
    ranked = readings(extents, category, unit, up)
    best = ranked[0]
    ties = [r for r in ranked if r.misfit == best.misfit]
    size = object_category.describe_size(best.dimensions)
    what = f"{best.unit}, {best.up.upper()}-up"
    if unit is not None and up is not None:
        return UnitGuess(unit, up, "given", False, best.dimensions, f"{what} as given: {size}")
    if category not in object_category.SIZES:
        fallback = next(r for r in ranked if r.unit == (unit or DEFAULT_UNIT) and r.up == (up or DEFAULT_UP))
        return UnitGuess(fallback.unit, fallback.up, "convention", True, fallback.dimensions,
                         f"{fallback.unit}, {fallback.up.upper()}-up by convention (no usual size for "
                         f"{category}): {object_category.describe_size(fallback.dimensions)}")
    ambiguous = len(ties) > 1
    if not best.plausible:
        return UnitGuess(best.unit, best.up, "size", False, best.dimensions,
                         f"{what}, the nearest to a {category}'s usual size, though no reading fits: {size}")
    others = "; also plausible: " + ", ".join(f"{r.unit} {r.up.upper()}-up" for r in ties[1:]) if ambiguous else ""
    return UnitGuess(best.unit, best.up, "convention" if ambiguous else "size", ambiguous, best.dimensions,
                     f"{what}: {size}, a plausible {category}{others}")


def up_misfits(extents, category: str, unit: str | None = None) -> dict:
    """{axis: the category's size misfit of the best unit with that file axis up} for the six axes (+x .. -z).

    What the size says of the up axis, for core/orientation.find; its sign
    says nothing (a sofa is as tall upside down). All 0 for a category with
    no usual size.
    """
    extents = [float(v) for v in extents]
    out = {}
    for k, letter in enumerate("xyz"):
        across = [extents[i] for i in range(3) if i != k]
        best = min(object_category.misfit(category, [v * UNITS[u] for v in (*across, extents[k])])
                   for u in ([unit] if unit else UNIT_ORDER))
        out["+" + letter] = out["-" + letter] = best
    return out
