"""Build the image-model database from the real sources, and the shipped default one.

    .venv/bin/python -m dev.build.database [--quick] [--out database] [--cache .cache/fcol-database]
    .venv/bin/python -m dev.build.database --arrays-only     (image_objects.npz again from the shipped JSON)

Stages (each caches per item, so a rerun only redoes what changed and an
interrupted build resumes where it stopped):

1. dev.build.model_library   labelled Sweet Home 3D models (components, roles)
   dev.build.outside_models  labelled Kenney and Quaternius models (the rugs of step 2 come from there)
2. dev.build.render_objects  image objects from renders of those models, and of a few outside rugs
3. dev.build.photo_objects   image objects and scene records from real photos
4. assembly (here)           the shipped database: JSON indexes, the image objects
                             as arrays (core/database_arrays.py), thumbnails,
                             attribution, manifest; reports/database.json

The full build (geometry, renders, label masks) stays in the cache; the
shipped database keeps what the extension needs: image objects with parts and
palettes, scene records, the labelled-model index and thumbnails. Photos are
research data: only what is derived from them (palettes, part statistics) is
kept, and their gallery thumbnails are palette strips, not the photos.
`--quick` builds a tiny database from three models and a few photos.
"""

import json
import shutil
import subprocess
import sys
import time
from collections import Counter
from pathlib import Path

from dev import paths
from dev.args import Parser
from dev.files import replacing, write_json, write_text
from furniture_colorizer.core import database as db
from furniture_colorizer.core import database_arrays
from furniture_colorizer.core.palette import Palette
from furniture_colorizer.core.textures import TextureLibrary

ROOT = paths.ROOT
FETCH_SH3D = Path(__file__).with_name("fetch_sweethome3d.sh")
SIZE_BUDGET_MB = 60.0


def run_stage(module: str, *args: str):
    """One stage in its own process (`python -m dev.build.<module>`), from the repository root."""
    command = [sys.executable, "-m", f"dev.build.{module}", *args]
    print(f"== {' '.join(command[1:])}", flush=True)
    start = time.perf_counter()
    subprocess.run(command, check=True, cwd=ROOT)
    print(f"== {module} done in {time.perf_counter() - start:.0f} s", flush=True)


def load_json(path: Path) -> dict:
    return json.loads(path.read_text(encoding="utf-8"))


def palette_strip(palette: dict, path: Path, size=96):
    """A gallery thumbnail made of a palette: bands as wide as their weights."""
    from PIL import Image

    colors = Palette.from_json(palette)
    image = Image.new("RGB", (size, size), "white")
    x = 0.0
    for color, weight in zip(colors.colors, colors.weights / max(colors.weights.sum(), 1e-9)):
        width = weight * size
        band = Image.new("RGB", (max(1, round(x + width) - round(x)), size), tuple(int(c * 255) for c in color))
        image.paste(band, (round(x), 0))
        x += width
    with replacing(path) as tmp:
        image.save(tmp, quality=90)


def _part(part: dict, roles=None) -> dict:
    return {
        "roles": list(roles if roles is not None else part.get("roles", [])),
        "material_category": part.get("material_category"),
        "palette": part["palette"],
        "area": part["area"],
        "centroid_y": part["centroid_y"],
        "extent_y": part["extent_y"],
    }


def render_records(cache: Path, out: Path) -> list:
    index = cache / "renders" / "image_objects.json"
    if not index.is_file():
        return []
    records = []
    data = load_json(index)
    for r in data.get("image_objects", data.get("objects", [])):
        thumb = None
        if r.get("thumbnail"):
            src = (cache / "renders" / r["thumbnail"])
            if src.is_file():
                thumb = f"thumbs/{r['id']}.jpg"
                shutil.copyfile(src, out / thumb)
        records.append({  # an outside model's views (render_objects.OUTSIDE_RUGS) have no split
            "id": r["id"], "source": "render", "category": r["category"],
            "split": r.get("split") if r.get("split") in ("train", "test") else None,
            "palette": r["palette"], "thumbnail": thumb, "licence": r.get("licence", ""),
            "origin": {"model": r.get("model"), "view": r.get("view"), "creator": r.get("creator")},
            "parts": [_part(p) for p in r["parts"]],
        })
    return records


def photo_records(cache: Path, out: Path) -> tuple[list, list]:
    index = cache / "photos" / "image_objects.json"
    if not index.is_file():
        return [], []
    records = []
    data = load_json(index)
    for r in data.get("image_objects", data.get("objects", [])):
        thumb = f"thumbs/{r['id']}.jpg"
        palette_strip(r["palette"], out / thumb)
        records.append({
            "id": r["id"], "source": "photo", "category": r["category"], "split": None,
            "palette": r["palette"], "thumbnail": thumb, "licence": r.get("licence", ""),
            "origin": {"dataset": r.get("dataset"), "photo": r.get("photo"), "scene": r.get("scene")},
            "parts": [_part(p, roles=()) for p in r["parts"]],
        })
    scenes_path = cache / "photos" / "scene_records.json"
    scenes = []
    if scenes_path.is_file():
        known = {r["id"] for r in records}
        data = load_json(scenes_path)
        for s in data.get("scene_records", data.get("scenes", [])):
            ids = [o["id"] if isinstance(o, dict) else o for o in s["objects"]]
            objects = [o for o in ids if o in known]
            if len(objects) >= 2:
                scenes.append({"id": s["id"], "source": s.get("dataset", "photo"), "objects": objects})
    return records, scenes


def model_records(cache: Path) -> tuple[list, dict]:
    index = load_json(cache / "models" / "index.json")
    models = []
    for m in index["models"]:
        shares = {}
        for comp in m["components"]:
            shares[comp["role"]] = shares.get(comp["role"], 0.0) + comp.get("area", 0.0)
        total = sum(shares.values()) or 1.0
        models.append({
            "id": m["id"], "category": m["category"], "catalog": m["catalog"], "creator": m.get("creator", ""),
            "licence": m["licence"], "split": m["split"], "n_components": m["n_components"],
            "roles": {r: round(a / total, 4) for r, a in sorted(shares.items())},
            "label_sources": dict(Counter(c.get("source", "?") for c in m["components"])),
        })
    return models, index


def attribution(models: list, renders: list) -> str:
    """The credits: every labelled model, and the outside models that image objects were rendered from."""
    known = {m["id"] for m in models}
    outside = {r["origin"]["model"]: r for r in renders if r["origin"]["model"] not in known}
    lines = ["# Attribution", "",
             "The labelled models are Sweet Home 3D furniture (Debian package sweethome3d-furniture and the",
             "application's default catalog). Image objects from renders derive from these models, and from",
             "the few models from outside Sweet Home 3D listed below them; CC-BY models are credited here, as",
             "their licence asks.", "",
             "| model | creator | licence |", "|---|---|---|"]
    for m in sorted(models, key=lambda m: m["id"]):
        lines.append(f"| {m['id']} | {m['creator'] or 'unknown'} | {m['licence']} |")
    if outside:
        lines += ["", "Rendered from models outside Sweet Home 3D (Kenney's Furniture Kit, <https://kenney.nl>):", "",
                  "| model | creator | licence |", "|---|---|---|"]
        for name, r in sorted(outside.items()):
            lines.append(f"| {name} | {r['origin']['creator'] or 'unknown'} | {r['licence']} |")
    lines += ["", "Licences: CC0 1.0 <https://creativecommons.org/publicdomain/zero/1.0/>; CC-BY 3.0",
              "<https://creativecommons.org/licenses/by/3.0/>; GPL-2.0-or-later (Sweet Home 3D application).", "",
              "Image objects from photos are statistics (palettes, part areas and positions) derived from the",
              "IKEA dataset (Lim, Pirsiavash and Torralba, ICCV 2013; research use) and from COCO (annotations",
              "CC-BY 4.0, images under their Flickr licences). The photos themselves are not included.", "",
              "Texture swatches: see textures/ATTRIBUTION.md.", ""]
    return "\n".join(lines)


def folder_mb(path: Path) -> float:
    return sum(f.stat().st_size for f in path.rglob("*") if f.is_file()) / 1e6


def assemble(cache: Path, out: Path, textures: Path) -> dict:
    thumbs = out / "thumbs"
    if thumbs.exists():
        shutil.rmtree(thumbs)
    thumbs.mkdir(parents=True)
    models, index = model_records(cache)
    renders = render_records(cache, out)
    photos, scenes = photo_records(cache, out)
    write_json(out / "image_objects.json", {"schema": "furniture_colorizer.image_objects",
                                                  "image_objects": renders + photos})
    write_json(out / "scene_records.json", {"schema": "furniture_colorizer.scene_records",
                                                  "scene_records": scenes})
    write_json(out / "models.json", {"schema": "furniture_colorizer.models", "split": index.get("split"),
                                           "models": models})
    write_text(out / "ATTRIBUTION.md", attribution(models, renders))
    if textures.resolve() != (out / "textures").resolve():
        if (out / "textures").exists():
            shutil.rmtree(out / "textures")
        shutil.copytree(textures, out / "textures")
    counts = {"models": len(models), "image_objects": len(renders) + len(photos), "scene_records": len(scenes)}
    write_json(out / "manifest.json", {
        "schema": db.SCHEMA, "schema_version": db.SCHEMA_VERSION, "built_by": "dev.build.database",
        "files": {"image_objects": "image_objects.json", "scene_records": "scene_records.json",
                  "models": "models.json", "textures": "textures/library.json"},
        "counts": counts})
    write_arrays(out)
    return report(out, index)


def write_arrays(out: Path) -> None:
    """image_objects.npz from the folder's image_objects.json, and its hashes in the manifest."""
    manifest = load_json(out / "manifest.json")
    entry = database_arrays.write(out, manifest["files"]["image_objects"])
    manifest["arrays"] = {"image_objects": entry}
    write_json(out / "manifest.json", manifest)


def report(out: Path, index: dict) -> dict:
    database = db.Database.load(out)  # the shipped database must load as the extension loads it
    library = TextureLibrary.load(out / "textures")
    models = list(database.models.values())
    objects = list(database.image_objects.values())
    label_sources = Counter()
    for m in load_json(out / "models.json")["models"]:
        label_sources.update(m["label_sources"])
    total_labels = sum(label_sources.values()) or 1
    per_category = {}
    for m in models:
        row = per_category.setdefault(m.category, {"train": 0, "test": 0, "components": 0})
        row[m.split] += 1
        row["components"] += m.n_components
    by_source_category = {s: dict(Counter(o.category for o in objects if o.source == s)) for s in db.SOURCES}
    return {
        "models": {"train": sum(m.split == "train" for m in models), "test": sum(m.split == "test" for m in models),
                   "categories": len(per_category), "per_category": per_category,
                   "components": sum(m.n_components for m in models),
                   "label_sources": {k: round(v / total_labels, 4) for k, v in label_sources.most_common()},
                   "skipped": index.get("summary", {}).get("skipped", {})},
        "image_objects": {"render": sum(o.source == "render" for o in objects),
                          "photo": sum(o.source == "photo" for o in objects),
                          "per_category": by_source_category},
        "scene_records": len(database.scene_records),
        "swatches": len(library.swatches),
        "swatches_per_category": library.categories(),
        "size_mb": round(folder_mb(out), 2),
        "size_budget_mb": SIZE_BUDGET_MB,
    }


def print_table(rep: dict):
    print(f"{'category':14s} {'train':>5s} {'test':>5s} {'comps':>6s} {'renders':>8s} {'photos':>7s}")
    cats = sorted(set(rep["models"]["per_category"]) | set(rep["image_objects"]["per_category"]["photo"]))
    for c in cats:
        row = rep["models"]["per_category"].get(c, {"train": 0, "test": 0, "components": 0})
        print(f"{c:14s} {row['train']:5d} {row['test']:5d} {row['components']:6d} "
              f"{rep['image_objects']['per_category']['render'].get(c, 0):8d} "
              f"{rep['image_objects']['per_category']['photo'].get(c, 0):7d}")
    m, io = rep["models"], rep["image_objects"]
    print(f"models {m['train']} train / {m['test']} test over {m['categories']} categories, "
          f"{m['components']} components; labels from {m['label_sources']}")
    print(f"image objects: {io['render']} from renders, {io['photo']} from photos; "
          f"scene records: {rep['scene_records']}; swatches: {rep['swatches']} {rep['swatches_per_category']}")
    print(f"shipped database: {rep['size_mb']} MB (budget {rep['size_budget_mb']} MB)")


def main(argv=None):
    parser = Parser(description="Build the image-model database")
    parser.add_argument("--quick", action="store_true", help="a tiny database from three models, for tests")
    parser.add_argument("--out", default=None, help="the shipped database folder (default: database/)")
    parser.add_argument("--cache", default=None, help="the full build (default: .cache/fcol-database)")
    parser.add_argument("--sh3d", default=str(paths.SH3D))
    parser.add_argument("--report", default=None, help="default: reports/database.json (not in --quick)")
    parser.add_argument("--skip-stages", action="store_true", help="only assemble from the cache")
    parser.add_argument("--arrays-only", action="store_true",
                        help="only write image_objects.npz (and its manifest entry) from the folder's JSON")
    args = parser.parse_args(argv)
    suffix = "-quick" if args.quick else ""
    cache = Path(args.cache or paths.CACHE / f"fcol-database{suffix}")
    out = Path(args.out or (cache / "shipped" if args.quick else paths.DATABASE))
    quick = ["--quick"] if args.quick else []
    if args.arrays_only:
        write_arrays(out)
        print(f"wrote {out / database_arrays.FILE} ({(out / database_arrays.FILE).stat().st_size / 1e6:.2f} MB) "
              f"from {out / 'image_objects.json'}; {len(db.Database.load(out).image_objects)} image objects load")
        report_path = Path(args.report) if args.report else (None if args.quick else paths.REPORTS / "database.json")
        if report_path and report_path.is_file():  # the shipped size, with the arrays
            rep = load_json(report_path)
            rep["size_mb"] = round(folder_mb(out), 2)
            write_json(report_path, rep)
            print(f"shipped database: {rep['size_mb']} MB (budget {SIZE_BUDGET_MB} MB); updated {report_path}")
        return
    start = time.perf_counter()
    if not args.skip_stages:
        subprocess.run([str(FETCH_SH3D), args.sh3d], check=True)
        run_stage("model_library", "--sh3d", args.sh3d, "--out", str(cache / "models"), *quick)
        outside = [] if args.quick else ["--outside", str(cache / "outside")]  # a quick build has no rugs
        if outside:
            run_stage("outside_models", "--out", str(cache / "outside"))
        run_stage("render_objects", "--models", str(cache / "models"), "--sh3d", args.sh3d,
                  "--out", str(cache / "renders"), *quick, *outside)
        run_stage("photo_objects", "--photos", str(paths.PHOTOS), "--out", str(cache / "photos"), *quick)
    out.mkdir(parents=True, exist_ok=True)
    rep = assemble(cache, out, paths.DATABASE / "textures")
    rep["build_seconds"] = round(time.perf_counter() - start, 1)
    print_table(rep)
    report_path = Path(args.report) if args.report else (None if args.quick else paths.REPORTS / "database.json")
    if report_path:
        write_json(report_path, rep)
        print(f"wrote {report_path}")
    if rep["size_mb"] > SIZE_BUDGET_MB:
        raise SystemExit(f"the shipped database is {rep['size_mb']} MB, over its {SIZE_BUDGET_MB} MB budget")


if __name__ == "__main__":
    main()
