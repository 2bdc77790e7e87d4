"""fcol_list: what the other commands can be given: preset themes, image objects, scene records, categories.

    blender -b -c fcol_list [WHAT...] [--category C] [--source render|photo] [--database DIR] [--json]
    python cli/run.py fcol_list [WHAT...] ...

WHAT: themes (the preset ids --theme takes), image-objects (--image-object),
scene-records (--scene-record, --record), categories (--category, with each
one's part roles); all four when none is given. --category and --source
narrow the image objects (and the scene records to those holding one of
them). Text lists one item a line under a heading per kind; --json prints one
JSON object with a list per kind. Reads the bundled database (or --database)
and database/themes/presets.json; needs no Blender.
Exit status: 0 listed, 2 a bad argument or an unusable database (one "error:" line).
"""

from __future__ import annotations

import argparse
from pathlib import Path

from . import args as cli_args
from .output import run_command

BUNDLED = Path(__file__).resolve().parents[1] / "database"
KINDS = ("themes", "image_objects", "scene_records", "categories")


def kind(value: str) -> str:
    name = value.replace("-", "_")
    if name not in KINDS:
        names = ", ".join(k.replace("_", "-") for k in KINDS)
        raise argparse.ArgumentTypeError(f"unknown list {value!r} (one of {names})")
    return name


def parser():
    from ..core import roles
    from ..core.database import SOURCES

    p = cli_args.Parser(prog="fcol_list", description=__doc__.split("\n\n")[0])
    p.add_argument("what", nargs="*", type=kind, metavar="WHAT",
                   help="themes, image-objects, scene-records or categories (default: all four)")
    p.add_argument("--category", choices=roles.NAMES, help="only image objects of this category")
    p.add_argument("--source", choices=SOURCES, help="only image objects from renders or from photos")
    p.add_argument("--database", type=Path, default=BUNDLED, help="a database folder (default: the bundled one)")
    p.add_argument("--json", action="store_true")
    return p


def parse(argv):
    args = parser().parse_args(argv)
    args.what = [k for k in KINDS if k in args.what] or list(KINDS)
    return args


def image_object_entry(obj) -> dict:
    return {"id": obj.id, "category": obj.category, "source": obj.source, "split": obj.split,
            "parts": [{"roles": list(p.roles), "material": p.material_category} for p in obj.parts],
            "palette": obj.palette.to_json()["colors"],
            "licence": obj.licence}


def themes() -> list:
    from ..core.theme_presets import preset_themes

    return [{"id": t["id"], "name": t.get("name", ""), "colors": list(t["colors"])} for t in preset_themes()]


def categories(database) -> list:
    from ..core import roles

    counts = {}
    for obj in database.image_objects.values():
        counts[obj.category] = counts.get(obj.category, 0) + 1
    return [{"id": c.name, "label": c.label, "roles": list(c.roles), "surface": c.surface,
             "image_objects": counts.get(c.name, 0)} for c in roles.CATEGORIES]


def run(args) -> dict:
    from ..core.database import Database

    out = {"database": str(args.database)}
    if "themes" in args.what:
        out["themes"] = themes()
    if set(args.what) - {"themes"}:
        database = Database.load(args.database)
        chosen = [o for o in database.image_objects.values() if (args.category in (None, o.category))
                  and (args.source in (None, o.source))]
        if "image_objects" in args.what:
            out["image_objects"] = [image_object_entry(o) for o in chosen]
        if "scene_records" in args.what:
            ids = {o.id for o in chosen}
            out["scene_records"] = [
                {"id": r.id, "source": r.source, "objects": list(r.objects),
                 "categories": sorted({database.image_objects[i].category for i in r.objects})}
                for r in database.scene_records.values() if ids.intersection(r.objects)]
        if "categories" in args.what:
            out["categories"] = categories(database)
    return out


def parts_text(parts: list) -> str:
    if not any(p["roles"] for p in parts):  # a photo's parts are found by colour: they have no roles
        return f"{len(parts)} part(s) by colour"
    return "parts: " + " | ".join("+".join(p["roles"]) for p in parts)


def print_text(out: dict) -> None:
    lines = []
    if "themes" in out:
        lines.append(f"themes ({len(out['themes'])}), for --theme:")
        lines += [f"  {t['id']}  {' '.join(t['colors'])}  {t['name']}" for t in out["themes"]]
    if "image_objects" in out:
        lines.append(f"image objects ({len(out['image_objects'])}), for --image-object:")
        lines += [f"  {o['id']}  {o['category']} {o['source']}  {parts_text(o['parts'])}" for o in out["image_objects"]]
    if "scene_records" in out:
        lines.append(f"scene records ({len(out['scene_records'])}), for --scene-record:")
        lines += [f"  {r['id']}  {r['source']}  {len(r['objects'])} objects: {', '.join(r['categories'])}"
                  for r in out["scene_records"]]
    if "categories" in out:
        lines.append(f"categories ({len(out['categories'])}), for --category:")
        lines += [f"  {c['id']:13s} {'room surface' if c['surface'] else 'furniture'}, "
                  f"{c['image_objects']} image objects, roles: {', '.join(c['roles'])}" for c in out["categories"]]
    print("\n".join(lines))


def main(argv) -> int:
    """The command: argv is what follows `fcol_list` on the command line."""
    return run_command(parse, run, print_text, argv, quiet_blender=False)
