"""The pictures of docs/conventions.md: a few labelled models per family, roles beside the designer's colours.

    .venv/bin/python -m dev.build.convention_sheets [--models .cache/fcol-database/models]
        [--outside .cache/fcol-database/outside] [--out docs/images]

Writes docs/images/conventions_<sheet>.png, one per entry of SHEETS, from the
labelled libraries (dev/build/model_library.py and dev/build/outside_models.py,
with their reviewed overrides): the same Workbench renders as the review
contact sheets (`--contact-sheets`), smaller and in a 256-colour palette so the
pictures stay small. Needs the bpy module.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

from dev import paths
from dev.args import Parser
from dev.build import model_library as lib
from dev.files import replacing
from furniture_colorizer.core import roles

OUTSIDE_SOURCES = ("kenney_furniture_kit", "quaternius")
# Sheet -> (title, model ids): each model shows a case the conventions settle.
SHEETS = {
    "tables": ("tables: top, base, legs, drawer, glass", (
        "sh3d-blendswap-cc0-oakTable", "sh3d-default-table", "sh3d-blendswap-cc0-table",
        "sh3d-scopia-saloon_table", "sh3d-scopia-living_room_table", "sh3d-blendswap-cc0-tableWithTablecloth")),
    "desks": ("desks: a hutch and drawer pedestals", (
        "sh3d-default-desk", "sh3d-blendswap-cc0-desk", "sh3d-katorlegaz-custom-desk",
        "sh3d-scopia-kids_wooden_desk", "sh3d-blendswap-cc0-lbDesk", "quaternius-March_2019-Desk")),
    "seating": ("seating: cushions on a frame", (
        "sh3d-blendswap-cc0-chairWithCushion", "sh3d-scopia-bar_chair", "sh3d-katorlegaz-office-chair",
        "sh3d-blendswap-ccby-armChair2", "sh3d-scopia-simple_sofa", "sh3d-blendswap-cc0-couch",
        "quaternius-March_2019-Sofa2")),
    "others": ("beds, cases, lamps, curtains, rugs", (
        "sh3d-blendswap-cc0-bed1", "sh3d-default-glassDoorCabinet", "sh3d-blendswap-ccby-wardrobe",
        "sh3d-scopia-table_lamp", "sh3d-default-curtains", "kenney-rugRectangle",
        "kenney-bedDouble", "quaternius-Oct_2017-Bed", "kenney-kitchenCabinetDrawer")),
}
CELL = 120
COLUMNS = 3
COLOURS = 256


def library_records(models: Path, outside: Path) -> dict:
    """Model id -> (its library folder, its index record), over the Sweet Home 3D and the outside libraries."""
    folders = [models] + [outside / s for s in OUTSIDE_SOURCES if (outside / s / "index.json").is_file()]
    found = {}
    for folder in folders:
        for record in json.loads((folder / "index.json").read_text(encoding="utf-8"))["models"]:
            found[record["id"]] = (folder, record)
    return found


def vocabulary_of(records: list) -> tuple:
    """The roles of the models' categories, each once, in the categories' order."""
    seen = []
    for _, record in records:
        seen += [r for r in roles.category(record["category"]).roles if r not in seen]
    return tuple(seen)


def main(argv=None) -> int:
    parser = Parser(description=__doc__.splitlines()[0])
    parser.add_argument("--models", type=Path, default=paths.MODELS)
    parser.add_argument("--outside", type=Path, default=paths.OUTSIDE_MODELS)
    parser.add_argument("--out", type=Path, default=paths.ROOT / "docs" / "images")
    args = parser.parse_args(argv)
    import bpy

    found = library_records(args.models, args.outside)
    missing = [i for _, ids in SHEETS.values() for i in ids if i not in found]
    if missing:
        print(f"error: not in the libraries under {args.models} and {args.outside}: {', '.join(missing)}",
              file=sys.stderr)
        return 2
    renderer = lib._Renderer(bpy, CELL)
    args.out.mkdir(parents=True, exist_ok=True)
    for name, (title, ids) in SHEETS.items():
        models = [found[i] for i in ids]
        sheet = lib.contact_sheet(renderer, models, vocabulary_of(models), title, CELL, COLUMNS)
        path = args.out / f"conventions_{name}.png"
        with replacing(path) as tmp:
            sheet.quantize(colors=COLOURS).save(tmp, format="PNG", optimize=True)
        print(f"wrote {path} ({path.stat().st_size / 1e3:.0f} kB)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
