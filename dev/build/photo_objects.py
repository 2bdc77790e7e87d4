"""Build image objects and scene records from the real photos (the paper's image database).

    .venv/bin/python -m dev.build.photo_objects [--photos DATA/photos]
        [--out .cache/fcol-database/photos] [--quick] [--jobs N] [--review N]

Inputs (read-only): the IKEA crops (photos/ikea: one piece of furniture per
crop, crops of one room photo share `source_photo`) and the COCO indoor photos
(photos/coco_indoor: YOLO polygon labels). For every crop and every furniture
polygon, core/photo_parts.py finds the object's mask (GrabCut for a crop, the
polygon for COCO) and its parts; what comes out:

  image_objects.json  one image object per plausible mask: category, mask
                      statistics, parts with area / vertical layout / palette,
                      the whole palette, and the scene it belongs to
  scene_records.json  one record per room photo with two or more objects: the
                      co-occurrence data of the recommender's pairwise term
  review/*.png        contact sheets (photo | object, room magenta | parts) to check by eye: a fixed
                      sample, then every skipped object whose mask was found; of the
                      IKEA crops only the development side (dev/eval/photo_split.py),
                      as with --quick. The image objects cover every crop: they are
                      the extension's image database, not a measurement.
  summary.json        counts per dataset, category, number of parts and skip reason
  cache/              one JSON per photo, keyed by the photo's bytes and the code

The photos stay where they are: only their paths (relative to --photos) and
statistics derived from them are written, per their licences. A photo whose
mask cannot be found is skipped, logged and counted by reason. The output is
deterministic (fixed seeds, sorted ids, nothing from time or file order).
"""

from __future__ import annotations

import hashlib
import json
import os
import sys
import time
from collections import Counter, defaultdict
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from PIL import Image, ImageDraw

from dev.args import Parser
from dev.files import replacing, write_json
from dev.paths import DATABASE_CACHE, PHOTOS
from furniture_colorizer.core import photo_parts
from furniture_colorizer.core.photo_parts import PhotoObjectError

SCHEMA = "furniture_colorizer.photo_objects"
SCENE_SCHEMA = "furniture_colorizer.scene_records"
SCHEMA_VERSION = 1
# Bump when this file changes what it writes per photo; core/photo_parts.py's
# own bytes are part of the cache key already.
PIPELINE_VERSION = "1"
SEED = 0
QUICK_PHOTOS = 6  # per dataset with --quick

LICENCES = {
    "ikea": "IKEA dataset (Lim, Pirsiavash, Torralba, ICCV 2013) as redistributed by GenerativePredictableVoxels: "
            "research use; statistics derived here, the photo itself is not shipped",
    "coco": "COCO train2017: annotations CC-BY 4.0, image under its Flickr licence; statistics derived here, "
            "the photo itself is not shipped",
}

# --- categories ---------------------------------------------------------------------
# IKEA product line -> our furniture category (core/roles.py).
IKEA_CATEGORIES = {
    "IKEA_bookcase_BILLY": "bookcase",
    "IKEA_bookcase_EXPEDIT": "bookcase",    # cube shelving: our "Bookcase / shelf"
    "IKEA_chair_POANG": "armchair",         # bentwood armchair with a cushion
    "IKEA_chair_EKTORP": "armchair",        # upholstered armchair of the EKTORP sofa range
    "IKEA_chair_INGOLF": "chair",           # wooden dining chair
    "IKEA_chair_JULES": "chair",            # swivel desk chair
    "IKEA_chair_SKRUVSTA": "chair",         # swivel office chair
    "IKEA_chair_SNILLE": "chair",           # swivel chair
    "IKEA_chair_STEFAN": "chair",           # wooden dining chair
    "IKEA_chair_URBAN": "chair",            # plastic stacking chair
    "IKEA_desk_EXPEDIT": "desk",
    "IKEA_desk_GALANT": "desk",
    "IKEA_bed_HEMNES": "bed",
    "IKEA_bed_MALM": "bed",
    "IKEA_sofa_EKTORP": "sofa",
    "IKEA_sofa_KARLSTAD": "sofa",
    "IKEA_sofa_KLIPPAN": "sofa",
    "IKEA_sofa_SATER": "sofa",
    "IKEA_table_DOCKSTA": "dining_table",   # round pedestal dining table
    "IKEA_table_LACK": "coffee_table",      # see the model ids below for the side table
    "IKEA_table_KLUBBO": "coffee_table",    # see the model ids below for the side table
}
# Product lines that sell a coffee table and a side table under one name: the
# IKEA dataset's 3D model id tells them apart. Checked by eye on contact sheets
# of every crop per model id: LACK 169 is the large 118x78 coffee table and
# 170 the 90x55 one (both with a shelf underneath), 171 the square 55x55 side
# table on four legs; KLUBBO 165 is the small square side table, 162-164 and
# 166 are the long low coffee tables.
IKEA_MODEL_IDS = {
    ("IKEA_table_LACK", 171): "side_table",
    ("IKEA_table_KLUBBO", 165): "side_table",
}
# COCO class id -> our category. 62 (tv) is skipped: a TV is not furniture we
# colour, and the stand under it is not what the polygon outlines.
COCO_CATEGORIES = {56: "chair", 57: "sofa", 59: "bed", 60: "dining_table"}


def ikea_category(entry: dict) -> str:
    key = (entry["ikea_model"], entry.get("model_id"))
    if key in IKEA_MODEL_IDS:
        return IKEA_MODEL_IDS[key]
    return IKEA_CATEGORIES[entry["ikea_model"]]


# --- jobs: one per photo file ------------------------------------------------------------

@dataclass(frozen=True)
class Job:
    dataset: str          # "ikea" or "coco"
    stem: str
    image: Path
    label: Path | None    # COCO polygons
    meta: tuple           # IKEA: (source_photo, category, ikea_model, model_id)


def find_jobs(photos: Path) -> list[Job]:
    jobs = []
    ikea = photos / "ikea"
    for entry in json.loads((ikea / "objects.json").read_text()):
        stem = Path(entry["image"]).stem
        meta = (entry["source_photo"], ikea_category(entry), entry["ikea_model"], entry.get("model_id"))
        jobs.append(Job("ikea", stem, ikea / "images" / entry["image"], None, meta))
    coco = photos / "coco_indoor"
    for image in sorted((coco / "images").glob("*.jpg")):
        jobs.append(Job("coco", image.stem, image, coco / "labels" / f"{image.stem}.txt", ()))
    return sorted(jobs, key=lambda j: (j.dataset, j.stem))


def development_jobs(jobs: list[Job]) -> list[Job]:
    """The jobs whose photos method work may look at: of the IKEA crops, the development side only."""
    from dev.eval import photo_split  # imported here: it reads this module's categories

    split = photo_split.load()
    return [j for j in jobs if j.dataset != "ikea"
            or split["crops"].get(j.image.name, {}).get("side") == "development"]


def quick_jobs(jobs: list[Job]) -> list[Job]:
    """A handful per dataset, IKEA ones (development side) from whole room photos so scene records come out."""
    by_room = defaultdict(list)
    for j in development_jobs(jobs):
        if j.dataset == "ikea":
            by_room[j.meta[0]].append(j)
    ikea = [j for room in sorted(by_room) if len(by_room[room]) >= 2 for j in by_room[room]][:QUICK_PHOTOS]
    coco = [j for j in jobs if j.dataset == "coco"][:QUICK_PHOTOS // 2]
    return ikea + coco


def read_polygons(label: Path, width: int, height: int) -> list[tuple]:
    """(line index, class id, (N, 2) pixel points) per YOLO polygon line."""
    polygons = []
    for k, line in enumerate(label.read_text().splitlines()):
        values = line.split()
        if len(values) < 7:
            continue
        xy = np.asarray(values[1:], dtype=np.float64).reshape(-1, 2) * (width, height)
        polygons.append((k, int(values[0]), xy))
    return polygons


def load_image(path: Path) -> np.ndarray:
    with Image.open(path) as im:
        return np.asarray(im.convert("RGB"), dtype=np.float64) / 255.0


# --- per photo ---------------------------------------------------------------------------

def code_version() -> str:
    digest = hashlib.sha256(Path(photo_parts.__file__).read_bytes())
    digest.update(PIPELINE_VERSION.encode())
    return digest.hexdigest()[:16]


def cache_key(job: Job, version: str) -> str:
    digest = hashlib.sha256(job.image.read_bytes())
    if job.label:
        digest.update(job.label.read_bytes())
    digest.update(repr(job.meta).encode())
    digest.update(version.encode())
    return digest.hexdigest()


def targets(job: Job, image: np.ndarray) -> list[tuple]:
    """(object id, category, mask or None, extra fields) for each object of a photo."""
    if job.dataset == "ikea":
        source, category, model, model_id = job.meta
        return [(f"photo-ikea-{job.stem}", category, None, {"ikea_model": model, "model_id": model_id,
                                                             "source_photo": source})]
    h, w = image.shape[:2]
    out = []
    for k, cls, xy in read_polygons(job.label, w, h):
        if cls in COCO_CATEGORIES:
            mask = photo_parts.polygon_mask((h, w), xy)
            out.append((f"photo-coco-{job.stem}-{k}", COCO_CATEGORIES[cls], mask,
                        {"coco_class": cls, "source_photo": job.stem}))
    return out


def process(job: Job, photos: Path) -> dict:
    """The image objects and skips of one photo file (what the cache holds).

    Nothing in one photo stops the build: a file that cannot be read, a mask
    that cannot be found and an unexpected error are all skips with a reason.
    """
    objects, skips = [], []

    def skip(oid, category, reason, message):
        skips.append({"id": oid, "dataset": job.dataset, "category": category, "reason": reason, "message": message})

    try:
        image = load_image(job.image)
        found = targets(job, image)
    except Exception as err:  # a truncated or corrupt file, a broken label file
        skip(f"photo-{job.dataset}-{job.stem}", job.meta[1] if job.meta else None, "unreadable",
             f"{type(err).__name__}: {err}")
        return {"objects": objects, "skips": skips}
    for oid, category, mask, extra in found:
        try:
            data = photo_parts.analyse_object(image, mask=mask, seed=SEED)
        except PhotoObjectError as err:
            skip(oid, category, err.reason, str(err))
            continue
        except Exception as err:  # a bug shows in the log and the counts, and the other photos still build
            skip(oid, category, "error", f"{type(err).__name__}: {err}")
            continue
        objects.append({
            "id": oid,
            "source": "photo",
            "dataset": job.dataset,
            "category": category,
            "photo": job.image.relative_to(photos).as_posix(),
            "licence": LICENCES[job.dataset],
            **extra,
            **data,
            "scene": None,  # filled in once all photos are done
        })
    return {"objects": objects, "skips": skips}


def run_job(job: Job, photos: Path, cache: Path, version: str) -> tuple:
    """(result, was cached) for one photo, reading or filling its cache file."""
    path = cache / job.dataset / f"{job.stem}.json"
    try:
        key = cache_key(job, version)
    except OSError:  # a listed photo that is missing: skipped by process, and nothing cached
        return process(job, photos), False
    if path.exists():
        try:
            cached = json.loads(path.read_text())
            if cached.get("key") == key:
                return cached["result"], True
        except (ValueError, KeyError):
            pass  # a corrupt cache file is redone
    result = process(job, photos)
    write_json(path, {"key": key, "result": result})
    return result, False


def _worker_init():
    # One process per core: keep each process's BLAS/OpenMP/OpenCV to one thread.
    from threadpoolctl import threadpool_limits

    threadpool_limits(1)
    try:
        import cv2

        cv2.setNumThreads(1)
    except ImportError:
        pass


def _run_one(args):
    return run_job(*args)


# --- scene records -------------------------------------------------------------------------

def scene_records(objects: list[dict]) -> list[dict]:
    """One record per room photo with at least two image objects; sets each object's `scene`."""
    rooms = defaultdict(list)
    for obj in objects:
        rooms[(obj["dataset"], obj["source_photo"])].append(obj)
    records = []
    for (dataset, source), members in sorted(rooms.items()):
        if len(members) < 2:
            continue
        rid = f"scene-{dataset}-{source}"
        for obj in members:
            obj["scene"] = rid
        records.append({
            "id": rid,
            "dataset": dataset,
            "source_photo": source,
            "photos": sorted({o["photo"] for o in members}),
            "licence": LICENCES[dataset],
            "objects": [{"id": o["id"], "category": o["category"], "palette": o["palette"]} for o in members],
            "categories": sorted({o["category"] for o in members}),
        })
    return records


# --- review sheets ----------------------------------------------------------------------------

PART_COLOURS = np.array([(230, 25, 75), (60, 180, 75), (0, 130, 200), (255, 225, 25)], dtype=np.uint8)
TILE = 160


def _tile(rgb: np.ndarray) -> Image.Image:
    im = Image.fromarray(rgb)
    im.thumbnail((TILE, TILE))
    canvas = Image.new("RGB", (TILE, TILE), (255, 255, 255))
    canvas.paste(im, ((TILE - im.width) // 2, (TILE - im.height) // 2))
    return canvas


ROOM = np.array([255, 0, 255], dtype=np.uint8)  # magenta: no furniture is, so the mask's edge shows


def review_row(image: np.ndarray, mask: np.ndarray, labels, caption: str) -> Image.Image:
    """photo | the object with the room magenta | parts in flat colours, with a caption."""
    img8 = np.round(image * 255).astype(np.uint8)
    cut = np.where(mask[..., None], img8, ROOM)
    if labels is None:  # a rejected mask has no parts
        parts = np.repeat(np.where(mask, np.uint8(128), np.uint8(255))[..., None], 3, axis=2)
    else:
        parts = np.where(labels[..., None] >= 0, PART_COLOURS[np.clip(labels, 0, 3)], np.uint8(255))
    row = Image.new("RGB", (3 * TILE, TILE + 14), (255, 255, 255))
    for i, arr in enumerate((img8, cut, parts)):
        row.paste(_tile(arr.astype(np.uint8)), (i * TILE, 0))
    ImageDraw.Draw(row).text((2, TILE + 1), caption[:90], fill=(0, 0, 0))
    return row


def review_sample(jobs: list[Job], photos: Path, count: int, skipped_ids: set) -> list[tuple]:
    """(title, rows) for a fixed sample of objects and for every skipped one, segmented again.

    Sheets are looked at while the method is developed, so no crop of the sealed test set is drawn.
    """
    jobs = development_jobs(jobs)
    rng = np.random.default_rng(SEED)
    picked = set(rng.choice(len(jobs), min(count, len(jobs)), replace=False).tolist())
    ok_rows, bad_rows = [], []
    for i, job in enumerate(jobs):
        prefix = f"photo-{job.dataset}-{job.stem}"
        if i not in picked and not any(s.startswith(prefix) for s in skipped_ids):
            continue
        try:
            image = load_image(job.image)
        except Exception:  # unreadable: its skip is in the log already
            continue
        for oid, category, mask, _ in targets(job, image):
            if i not in picked and oid not in skipped_ids:
                continue
            try:
                seg = photo_parts.segment_object(image, mask=mask, seed=SEED)
                areas = np.bincount(seg.labels[seg.mask]) / seg.mask.sum()
                caption = f"{oid[6:]} {category} parts " + "/".join(f"{a:.2f}" for a in areas)
                ok_rows.append(review_row(seg.image, seg.mask, seg.labels, caption))
            except PhotoObjectError as err:
                if err.mask is not None:
                    bad_rows.append(review_row(err.image, err.mask, None, f"{oid[6:]} {category} {err.reason}"))
    return [("sample", ok_rows), ("skipped", bad_rows)]


def write_review(out: Path, sheets: list[tuple], per_sheet: int = 16) -> int:
    out.mkdir(parents=True, exist_ok=True)
    for old in out.glob("*.png"):
        old.unlink()
    written = 0
    for title, rows in sheets:
        for s in range(0, len(rows), per_sheet):
            chunk = rows[s:s + per_sheet]
            cols = 2
            sheet = Image.new("RGB", (cols * (3 * TILE + 8), ((len(chunk) + 1) // 2) * (TILE + 18)), (255,) * 3)
            for j, row in enumerate(chunk):
                sheet.paste(row, ((j % cols) * (3 * TILE + 8), (j // cols) * (TILE + 18)))
            with replacing(out / f"{title}-{s // per_sheet + 1:02d}.png") as tmp:
                sheet.save(tmp)
            written += 1
    return written


# --- checking GrabCut against the COCO polygons ---------------------------------------------

EVAL_MIN_SIDE = 40    # px; smaller boxes are rejected as too small anyway
EVAL_MIN_FILL = 0.2   # polygons covering less of their box are mostly hidden behind something
EVAL_PAD = 0.05       # the box grows by this share each way, like a crop cut around its object


def eval_grabcut(photos: Path) -> dict:
    """Precision, recall and IoU of GrabCut masks in COCO furniture boxes against their polygons.

    The COCO polygons are the only true masks among the photos; a box cut
    around each one plays the part of an IKEA crop. "whole box" is the mask
    that takes the entire crop, the baseline GrabCut has to beat on precision.
    """
    scores, whole, skipped = [], [], Counter()
    for job in find_jobs(photos):
        if job.dataset != "coco":
            continue
        image = load_image(job.image)
        h, w = image.shape[:2]
        for oid, category, truth, _ in targets(job, image):
            x0, y0, x1, y1 = photo_parts.bbox_of(truth)
            if min(x1 - x0, y1 - y0) < EVAL_MIN_SIDE or truth.sum() < EVAL_MIN_FILL * (x1 - x0) * (y1 - y0):
                continue
            px, py = int((x1 - x0) * EVAL_PAD), int((y1 - y0) * EVAL_PAD)
            box = (max(0, x0 - px), max(0, y0 - py), min(w, x1 + px), min(h, y1 + py))
            crop_truth = truth[box[1]:box[3], box[0]:box[2]]
            whole.append(crop_truth.mean())
            try:
                seg = photo_parts.segment_object(image, box=box, seed=SEED)
            except PhotoObjectError as err:
                skipped[err.reason] += 1
                scores.append((0.0, 0.0, 0.0))
                continue
            t = photo_parts.resize_area(crop_truth.astype(np.float64), seg.mask.shape) >= 0.5
            both = (t & seg.mask).sum()
            scores.append((both / seg.mask.sum(), both / max(t.sum(), 1), both / max((t | seg.mask).sum(), 1)))
    s = np.array(scores)
    return {
        "objects": len(scores),
        "grabcut": {"precision": round(float(s[:, 0].mean()), 3), "recall": round(float(s[:, 1].mean()), 3),
                    "iou": round(float(s[:, 2].mean()), 3), "rejected": dict(skipped)},
        "whole_box": {"precision": round(float(np.mean(whole)), 3), "recall": 1.0,
                      "iou": round(float(np.mean(whole)), 3)},
    }


# --- main ----------------------------------------------------------------------------------------

def build(photos: Path, out: Path, quick: bool, jobs_n: int, review: int) -> dict:
    start = time.time()
    jobs = find_jobs(photos)
    if quick:
        jobs = quick_jobs(jobs)
    version = code_version()
    cache = out / "cache"
    work = [(job, photos, cache, version) for job in jobs]
    results, cached = [], 0
    if jobs_n > 1:
        pool = ProcessPoolExecutor(jobs_n, initializer=_worker_init)
        stream = pool.map(_run_one, work, chunksize=4)
    else:
        pool, stream = None, map(_run_one, work)
    try:
        for n, (result, hit) in enumerate(stream, 1):
            results.append(result)
            cached += hit
            for skip in result["skips"]:
                print(f"skip {skip['id']} ({skip['category']}): {skip['reason']}: {skip['message']}", flush=True)
            if n % 50 == 0 or n == len(jobs):
                print(f"[{n}/{len(jobs)} photos] {cached} from cache, {time.time() - start:.0f} s", flush=True)
    finally:
        if pool:
            pool.shutdown()
    objects = sorted((o for r in results for o in r["objects"]), key=lambda o: o["id"])
    skips = sorted((s for r in results for s in r["skips"]), key=lambda s: s["id"])
    records = scene_records(objects)
    write_json(out / "image_objects.json", {
        "schema": SCHEMA, "schema_version": SCHEMA_VERSION, "code_version": version,
        "photos_root": "relative to the data folder's photos/ (FCOL_DATA, default ../shared/data); reference only",
        "objects": objects,
        "skipped": skips,
    })
    write_json(out / "scene_records.json", {
        "schema": SCENE_SCHEMA, "schema_version": SCHEMA_VERSION, "code_version": version,
        "scenes": records,
    })
    sheets = write_review(out / "review", review_sample(jobs, photos, review, {s["id"] for s in skips})) \
        if review else 0
    summary = {
        "photos": len(jobs),
        "from_cache": cached,
        "objects": len(objects),
        "attempted": len(objects) + len(skips),
        "by_dataset": dict(sorted(Counter(o["dataset"] for o in objects).items())),
        "by_category": dict(sorted(Counter(f"{o['dataset']}/{o['category']}" for o in objects).items())),
        "parts": dict(sorted(Counter(len(o["parts"]) for o in objects).items())),
        "skipped": dict(sorted(Counter(f"{s['dataset']}/{s['reason']}" for s in skips).items())),
        "scene_records": dict(sorted(Counter(r["dataset"] for r in records).items())),
        "review_sheets": sheets,
        "seconds": round(time.time() - start, 1),
    }
    return summary


def main(argv=None) -> int:
    parser = Parser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--photos", type=Path, default=PHOTOS)
    parser.add_argument("--out", type=Path, default=DATABASE_CACHE / "photos")
    parser.add_argument("--quick", action="store_true", help=f"only {QUICK_PHOTOS} IKEA and a few COCO photos")
    parser.add_argument("--jobs", type=int, default=os.cpu_count() or 1, help="worker processes")
    parser.add_argument("--review", type=int, default=48, help="photos sampled for the review sheets (0: none)")
    parser.add_argument("--eval-grabcut", action="store_true",
                        help="only score GrabCut masks in COCO boxes against the polygons")
    args = parser.parse_args(argv)
    if args.eval_grabcut:
        result = eval_grabcut(args.photos.resolve())
        write_json(args.out / "grabcut_eval.json", result)
        print(json.dumps(result, indent=1))
        return 0
    summary = build(args.photos.resolve(), args.out, args.quick, max(1, args.jobs), args.review)
    write_json(args.out / "summary.json", summary)
    print(json.dumps(summary, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
