"""Evaluate "colorize by image": does the colorized model look like its reference, part by part?

    .venv/bin/python -m dev.eval.colorize [--models .cache/fcol-database/models] [--limit-models N]
        [--references-per-model K] [--photos N] [--seed S] [--report reports/colorize.json]

What is measured. Every held-out model (split "test" of the labelled model
library, its Blender mesh built straight from the NPZ arrays, no texture
coordinates: the add-on makes its own) is colorized after K reference image
objects of its category, drawn with a seed from the shipped database's
training renders (source "render", split "train", two or more parts, from
different models where there are enough). For each (model, reference) case:

  1. bridge.colorization.plan_object segments the model into the reference's
     parts (the learned classifier) once; every method below paints the same
     segmentation, so only the swatch choice differs between them.
  2. A label pass: each part's polygons one flat colour (Workbench, flat
     light, no anti-aliasing, transparent film), decoded into an exact part
     mask per pixel.
  3. A beauty pass per method from the same camera: Cycles at RESOLUTION
     pixels square, SAMPLES samples, OpenImageDenoise at its fast setting
     where Blender has it, the database renders' studio (uniform grey world
     plus a key sun from the camera's upper left, Standard view transform),
     so a rendered part is lit like the reference renders whose palettes it
     is compared with. The camera is the database's "front-left" view
     (azimuth -35, elevation 18 degrees) framing the model's bounding box.
  4. Per part, core.palette.extract_palette on the beauty pixels under that
     part's mask, and equation 2 in CIELAB (palette_distance, the extension's
     default space) from the reference part's palette (the query, as in
     retrieval) to the rendered one. Parts with fewer than MIN_PART_PIXELS
     pixels in view are left out, for every method alike (the label pass is
     shared). The case's distance is the plain mean over its visible parts:
     every reference part counts once, as every part is retrieved once; the
     part-pixel-share weighted mean is reported beside it, and for the paper
     the retrieval distance of its swatches' own palettes (no render), which
     separates what the library offers from what rendering changes.
     Beside it the symmetric distance: per part the mean of equation 2 both
     ways (reference -> render and render -> reference), so that colours the
     render adds but the reference lacks count too.

Methods, side by side on the same cases, segmentation and camera:

  paper                  plan_object + write_plan as shipped: per part the
                         swatch of its material category nearest its palette
  whole_object           one swatch everywhere: the swatch nearest the
                         reference's whole-object palette, within the material
                         category of its largest part (largest with swatches)
  flat_dominant          the whole model one flat colour: the reference's heaviest
                         palette colour (what a user would try first)
  random_swatch          per part a seeded random swatch of its material category
  random_correspondence  per-part retrieval, but segmented part i wears the
                         swatch retrieved for reference part perm(i), perm a
                         seeded derangement (identity where fewer than two
                         parts have swatches; counted)

A part whose material category has no swatch in the library (glass) gets
the same flat colour under every method (write_plan's: the reference
palette's largest bin), is measured like any other part, and takes no part
in the baselines' random draws or permutation; the report counts such parts.

"From my photo": the IKEA product crops are split once, by product and by
room photo, into a development and a test set (dev/eval/photo_split.json,
each image by its sha256; dev/eval/photo_split.py says how). On each side up
to --photos crops (research photos, seeded, spread over their furniture
categories; each checked against its recorded hash) go through
core.photo_parts.segment_object; found_share is the share with a mask and
parts. Each found photo colorizes a seeded held-out model of its category
and is rendered from the view the silhouette search chose for it, with four
methods side by side:

  aligned        bridge.label_views.read_photo: the model's role-label views
                 searched for the photo mask's outline, the mask refined by
                 the aligned silhouette and its parts found again inside it,
                 each role's colours read under its part of the view (roles
                 read too little of take the part the matching by area,
                 layout and the view's overlap gives them); a role whose
                 natural material cannot come in its colour is painted;
                 swatches ranked by their written palettes
  area_layout    the roleless photo parts matched to the model's roles by
                 area and height alone (core/photo_match.py), as before
  whole_object   one swatch everywhere, as for the render references
  flat_dominant  the whole model in the photo object's heaviest colour

Two measures, side by side (the report's photo.measure says what each
rewards):

  per part       per photo part: the photo pixels of the part that the
                 aligned render covers, against the render's pixels there,
                 equation 2 photo -> render and symmetric (the mean of both
                 directions); photo.test and photo.development
  whole object   the same model and materials rendered again from the fixed
                 VIEW, the palette of all its pixels against the photo
                 object's palette under GrabCut's mask alone, photo -> render
                 and symmetric; photo.whole_object_measure.test / .development

The test side is what the report states; development is what method work
looks at (the contact sheet shows development photos only, and the test
photos' names stay out of the report). The photos and every render stay in
a temporary folder outside the repository, deleted at the end; the report
holds numbers only.
"""

from __future__ import annotations

import json
import math
import shutil
import sys
import tempfile
import time
import zlib
from collections import Counter, defaultdict
from pathlib import Path

import numpy as np
from PIL import Image

from dev import files, paths
from dev.args import Parser
from dev.build import render_objects as ro  # the database renders' scene, camera and label decoding
from dev.build.photo_objects import ikea_category  # IKEA product line -> our category
from dev.eval import photo_split
from furniture_colorizer.core import photo_parts, silhouette
from furniture_colorizer.core.errors import ColorizerError
from furniture_colorizer.core.palette import DEFAULT_SPACE, extract_palette, palette_distance

COMMAND = "make eval-colorize"
MODELS = paths.MODELS
PHOTOS = paths.PHOTOS
REPORT = paths.REPORTS / "colorize.json"
METHODS = ("paper", "whole_object", "flat_dominant", "random_swatch", "random_correspondence")

# Sized so the default run (about 100 cases and 40 photos) takes well under
# 15 minutes on two shared cores; Cycles at this size is ~0.2 s a render.
RESOLUTION = 128
SAMPLES = 16
VIEW = ("front-left", -35.0, 18.0)  # the database's first view (render_objects.VIEWS[0])
MIN_PART_PIXELS = 20  # fewer and a 5-colour palette is mostly anti-aliased edge
MIN_REFERENCE_PARTS = 2
DEFAULT_LIMIT_MODELS = 36
DEFAULT_REFERENCES = 3
DEFAULT_PHOTOS = 48
SEED = 0
BOOTSTRAP = 2000


def case_rng(seed: int, *keys: str) -> np.random.Generator:
    """A generator fixed by the seed and the case, whatever order the cases run in."""
    return np.random.default_rng([seed, *(zlib.crc32(k.encode()) for k in keys)])


# --- inputs ----------------------------------------------------------------------------------------------


def held_out_models(models: Path) -> list:
    index = json.loads((models / "index.json").read_text())
    return sorted((r for r in index["models"] if r["split"] == "test" and (models / f"{r['id']}.npz").is_file()),
                  key=lambda r: r["id"])


def training_references(database) -> dict:
    """Category -> training render image objects with two or more parts, by id."""
    out = defaultdict(list)
    for o in sorted(database.image_objects.values(), key=lambda o: o.id):
        if o.source == "render" and o.split == "train" and len(o.parts) >= MIN_REFERENCE_PARTS:
            out[o.category].append(o)
    return out


def pick_references(candidates: list, k: int, rng: np.random.Generator) -> list:
    """K references, from K different training models while there are enough of them."""
    order = [candidates[i] for i in rng.permutation(len(candidates))]
    picked, models = [], set()
    for o in order:
        if len(picked) < k and o.origin.get("model") not in models:
            picked.append(o)
            models.add(o.origin.get("model"))
    picked += [o for o in order if o not in picked][:k - len(picked)]
    return picked


def pick_models(records: list, references: dict, limit: int | None, seed: int) -> tuple:
    """(models to run, skip reasons): categories in turn, so a limit still covers every category."""
    skipped = Counter()
    by_category = defaultdict(list)
    for r in records:
        if references.get(r["category"]):
            by_category[r["category"]].append(r)
        else:
            skipped["no training reference of its category with 2+ parts"] += 1
    rng = np.random.default_rng(seed)
    queues = {c: [rs[i] for i in rng.permutation(len(rs))] for c, rs in sorted(by_category.items())}
    picked = []
    while any(queues.values()) and (limit is None or len(picked) < limit):
        for c in sorted(queues):
            if queues[c] and (limit is None or len(picked) < limit):
                picked.append(queues[c].pop(0))
    if limit is not None:
        skipped["over --limit-models"] += sum(len(q) for q in queues.values())
    return picked, dict(skipped)


def ikea_photos(photos: Path, n: int, categories: set, seed: int, side: str) -> tuple:
    """Up to n (path, category) IKEA crops of one side of the photo split, of categories with a held-out model,
    spread over categories; PhotoSplitError when an image is not the one the split recorded."""
    entries = photo_split.side_entries(photos, side)
    pool = [e for e in entries if ikea_category(e) in categories]
    picked = [(photos / "ikea" / "images" / e["image"], c) for e, c in photo_split.spread_pick(pool, n, seed)]
    return picked, {"crops": len(entries), "of_a_category_with_test_models": len(pool)}


def read_photo(path: Path) -> np.ndarray:
    # Rows top first, as core/photo_parts.py expects (its centroid_y counts up from the bottom row).
    with Image.open(path) as im:
        return np.asarray(im.convert("RGB"), dtype=np.float64) / 255.0


# --- the scene --------------------------------------------------------------------------------------------


def build_scene(bpy, arrays: dict, category: str, resolution: int, samples: int):
    """An empty scene with the model, the database's studio light and camera; returns the object."""
    ro.reset_scene(bpy)
    scene = bpy.context.scene
    ro.setup_render(bpy, scene)
    scene.render.resolution_x = scene.render.resolution_y = resolution
    ro.setup_cycles(scene)
    scene.cycles.samples = samples
    obj = ro.add_mesh(bpy, arrays, None)
    obj.fcol.category = category
    ro.add_studio(bpy)
    camera = bpy.data.objects.new("camera", bpy.data.cameras.new("camera"))
    scene.collection.objects.link(camera)
    scene.camera = camera
    drawn = arrays["vertices"][np.unique(arrays["triangles"])]  # unreferenced vertices would skew the frame
    ro.place_camera(bpy, camera, bpy.data.objects["key"], drawn, VIEW[1], VIEW[2])
    return obj


def load_model(models: Path, record: dict) -> dict:
    with np.load(models / f"{record['id']}.npz", allow_pickle=False) as data:
        return {k: data[k] for k in ("vertices", "triangles")}


def label_materials(bpy, n: int) -> list:
    if n > len(ro.LABEL_COLOURS):
        raise ValueError(f"{n} parts, but only {len(ro.LABEL_COLOURS)} label colours")
    found = []
    for k in range(n):
        mat = bpy.data.materials.get(f"role{k}") or ro.label_material(bpy, k)
        found.append(mat)
    return found


def render_labels(bpy, obj, polygon_part: np.ndarray, n_parts: int, workdir: Path) -> tuple:
    """(part index per pixel, -1 = background; undecodable pixels) of the label pass."""
    from furniture_colorizer.bridge import materials

    materials.assign_parts(obj, polygon_part, label_materials(bpy, n_parts))
    ro.setup_workbench(bpy.context.scene)
    rgba = ro.render_to(bpy, workdir / "labels.png")
    return ro.decode_labels(rgba, n_parts)


def render_beauty(bpy, workdir: Path) -> np.ndarray:
    """RGB floats of a Cycles render (straight alpha: edge pixels keep their surface's colour)."""
    bpy.context.scene.render.engine = "CYCLES"
    rgba = ro.render_to(bpy, workdir / "beauty.png")
    return rgba[..., :3].astype(np.float64) / 255.0


# --- the methods ------------------------------------------------------------------------------------------


def swatches_of(library, category: str) -> list:
    return [s for s in library.swatches if s.category == category]


def derangement(n: int, rng: np.random.Generator) -> np.ndarray:
    """A random permutation without fixed points (the identity when n < 2)."""
    if n < 2:
        return np.arange(n)
    while True:  # rejection: about e tries on average
        perm = rng.permutation(n)
        if not np.any(perm == np.arange(n)):
            return perm


def method_materials(method: str, plan, library, rng: np.random.Generator) -> tuple:
    """(material per part, note) of a baseline; parts without swatches keep write_plan's flat colour."""
    from furniture_colorizer.bridge import colorization
    from furniture_colorizer.bridge import materials

    parts = plan.plans
    mats = [colorization.part_material(p) for p in parts]  # the paper's choice, flat colours included
    served = [k for k, p in enumerate(parts) if p.match is not None]
    note = None
    if method == "whole_object" and served:
        reference = plan.image_object
        largest = max(served, key=lambda k: reference.parts[k].area)
        category = parts[largest].material_category
        swatch = library.top_matches(reference.palette.colors, category, m=1, space=DEFAULT_SPACE)[0].swatch
        mats = [materials.swatch_material(swatch) if k in served else m for k, m in enumerate(mats)]
        note = category
    elif method == "flat_dominant":
        return [dominant_flat(plan, plan.image_object.palette)] * len(parts), None
    elif method == "random_swatch":
        for k in served:
            pool = swatches_of(library, parts[k].material_category)
            mats[k] = materials.swatch_material(pool[int(rng.integers(len(pool)))])
    elif method == "random_correspondence":
        perm = derangement(len(served), rng)
        for i, k in enumerate(served):
            mats[k] = materials.swatch_material(parts[served[perm[i]]].match.swatch)
        note = "deranged" if len(served) >= 2 else "identity"
    return mats, note


def dominant_flat(plan, palette):
    """One flat material in the palette's heaviest colour, of the material category of the plan's largest part."""
    from furniture_colorizer.bridge import materials

    colour = np.asarray(palette.colors[int(np.argmax(palette.weights))], dtype=np.float64)
    largest = max(range(len(plan.plans)), key=lambda k: plan.image_object.parts[k].area)
    return materials.flat_material(plan.plans[largest].material_category, colour)


def paint(obj, plan, method: str, library, rng: np.random.Generator):
    from furniture_colorizer.bridge import colorization
    from furniture_colorizer.bridge import materials

    if method == "paper":
        colorization.write_plan(obj, plan)  # as shipped
        return None
    mats, note = method_materials(method, plan, library, rng)
    materials.assign_parts(obj, plan.polygon_part, mats)
    return note


# --- measuring --------------------------------------------------------------------------------------------


def part_palettes(rgb: np.ndarray, labels: np.ndarray, parts: list, seed: int = SEED) -> list:
    """The rendered palette of each part, from the beauty pixels under its label mask."""
    return [extract_palette(rgb[labels == k], seed=seed) for k in parts]


def part_distances(references: list, palettes: list, space: str = DEFAULT_SPACE) -> list:
    """Equation 2 from each reference part's palette (the query) to its rendered palette."""
    return [palette_distance(np.asarray(r), p.colors, space) for r, p in zip(references, palettes)]


def both_ways(a, b, space: str = DEFAULT_SPACE) -> tuple:
    """Equation 2 from palette a to b and from b to a (colour arrays)."""
    a, b = np.asarray(a), np.asarray(b)
    return palette_distance(a, b, space), palette_distance(b, a, space)


def part_symmetric(references: list, palettes: list, space: str = DEFAULT_SPACE) -> list:
    """The mean of equation 2 both ways per part: colours the render adds but the reference lacks count too."""
    return [sum(both_ways(r, p.colors, space)) / 2 for r, p in zip(references, palettes)]


def evaluate_case(bpy, obj, category: str, reference, library, *, seed: int, workdir: Path,
                  methods=METHODS, case_key: str = "") -> dict:
    """One model colorized after one reference with every method: per-part and mean distances."""
    from furniture_colorizer.bridge import colorization

    plan = colorization.plan_object(obj, category, reference, library=library, seed=seed)
    n_parts = len(plan.plans)
    labels, invalid = render_labels(bpy, obj, plan.polygon_part, n_parts, workdir)
    pixels = np.bincount(labels[labels >= 0], minlength=n_parts)
    visible = [k for k in range(n_parts) if pixels[k] >= MIN_PART_PIXELS]
    case = {
        "reference": reference.id,
        "parts": n_parts,
        "parts_segmented": int(len(np.unique(plan.component_part))),
        "parts_decoded": int(np.count_nonzero(pixels)),
        "visible_parts": len(visible),
        "flat_parts": sum(1 for k in visible if plan.plans[k].match is None),
        "undecodable_pixels": int(invalid),
        "part_pixels": [int(pixels[k]) for k in range(n_parts)],
        "methods": {},
    }
    if not visible:
        return case
    # Equation 2 of the chosen swatches' own palettes, before any rendering: what the library can offer.
    served = [plan.plans[k].match.distance for k in visible if plan.plans[k].match is not None]
    case["retrieval_distance"] = float(np.mean(served)) if served else None
    share = pixels[visible] / pixels[visible].sum()
    refs = [plan.plans[k].reference for k in visible]
    for method in methods:
        rng = case_rng(seed, method, case_key or obj.name, reference.id)
        note = paint(obj, plan, method, library, rng)
        palettes = part_palettes(render_beauty(bpy, workdir), labels, visible, seed)
        d = part_distances(refs, palettes)
        sym = part_symmetric(refs, palettes)
        case["methods"][method] = {"distance": float(np.mean(d)), "weighted": float(np.dot(share, d)),
                                   "symmetric": float(np.mean(sym)),
                                   "part_distances": [round(x, 3) for x in d]}
        if note:
            case["methods"][method]["note"] = note
    return case


# --- summaries --------------------------------------------------------------------------------------------


def bootstrap_ci(values: np.ndarray, seed: int) -> list | None:
    if len(values) < 2:
        return None
    rng = np.random.default_rng(seed)
    means = values[rng.integers(len(values), size=(BOOTSTRAP, len(values)))].mean(axis=1)
    return [round(float(x), 2) for x in np.percentile(means, [2.5, 97.5])]


def summarise(cases: list, methods=METHODS, seed: int = SEED) -> dict:
    """Per method the mean over cases, and the paper's margin over each baseline (baseline - paper)."""
    scored = [c for c in cases if all(m in c["methods"] for m in methods)]
    out = {}
    for m in methods:
        d = np.array([c["methods"][m]["distance"] for c in scored])
        w = np.array([c["methods"][m]["weighted"] for c in scored])
        sym = np.array([c["methods"][m]["symmetric"] for c in scored])
        out[m] = {"mean_palette_distance": round(float(d.mean()), 3) if len(d) else None,
                  "ci95": bootstrap_ci(d, seed),
                  "mean_symmetric_distance": round(float(sym.mean()), 3) if len(sym) else None,
                  "symmetric_ci95": bootstrap_ci(sym, seed),
                  "pixel_weighted_mean_palette_distance": round(float(w.mean()), 3) if len(w) else None,
                  "cases": len(d)}
    if "paper" not in methods or not scored:
        return out
    retrieval = [c["retrieval_distance"] for c in scored if c.get("retrieval_distance") is not None]
    if retrieval:
        out["paper"]["mean_retrieval_distance"] = round(float(np.mean(retrieval)), 3)
    paper = np.array([c["methods"]["paper"]["distance"] for c in scored])
    for m in methods:
        if m == "paper":
            continue
        base = np.array([c["methods"][m]["distance"] for c in scored])
        gap = base - paper
        out[m]["paper_margin"] = {
            "absolute": round(float(gap.mean()), 3),
            "relative": round(float(gap.mean() / base.mean()), 4) if base.mean() > 0 else None,
            "ci95": bootstrap_ci(gap, seed),
            "paper_better_share": round(float(np.mean(gap > 0)), 3),
        }
        sym_gap = (np.array([c["methods"][m]["symmetric"] for c in scored])
                   - np.array([c["methods"]["paper"]["symmetric"] for c in scored]))
        out[m]["paper_margin_symmetric"] = {"absolute": round(float(sym_gap.mean()), 3),
                                            "ci95": bootstrap_ci(sym_gap, seed),
                                            "paper_better_share": round(float(np.mean(sym_gap > 0)), 3)}
    if "random_correspondence" in methods:
        out["random_correspondence"]["identity_cases"] = sum(
            1 for c in scored if c["methods"]["random_correspondence"].get("note") == "identity")
    return out


def by_category(cases: list, methods=METHODS) -> dict:
    groups = defaultdict(list)
    for c in cases:
        if all(m in c["methods"] for m in methods):
            groups[c["category"]].append(c)
    return {cat: {"cases": len(cs), **{m: round(float(np.mean([c["methods"][m]["distance"] for c in cs])), 2)
                                       for m in methods}}
            for cat, cs in sorted(groups.items())}


# --- the runs ---------------------------------------------------------------------------------------------


def run_models(bpy, models: Path, picked: list, references: dict, k: int, library, seed: int, workdir: Path,
               failures: Counter, log=print) -> list:
    cases = []
    for n, record in enumerate(picked, 1):
        t0 = time.time()
        arrays = load_model(models, record)
        obj = build_scene(bpy, arrays, record["category"], RESOLUTION, SAMPLES)
        refs = pick_references(references[record["category"]], k, case_rng(seed, "references", record["id"]))
        for ref in refs:
            try:
                case = evaluate_case(bpy, obj, record["category"], ref, library, seed=seed, workdir=workdir,
                                     case_key=record["id"])
            except ColorizerError as exc:  # counted: one unusable case never stops the evaluation
                failures[type(exc).__name__] += 1
                log(f"  {ref.id}: {exc}")
                continue
            cases.append({"model": record["id"], "category": record["category"], **case})
        mine = [c for c in cases if c["model"] == record["id"] and c["methods"]]
        line = "  ".join(f"{m} {np.mean([c['methods'][m]['distance'] for c in mine]) if mine else math.nan:6.1f}"
                         for m in METHODS)
        log(f"[{n}/{len(picked)}] {record['id']} ({record['category']}, {len(refs)} refs, "
            f"{time.time() - t0:.1f} s): {line}")
    return cases


PHOTO_METHODS = ("aligned", "area_layout", "whole_object", "flat_dominant")
PHOTO_SIDES = ("test", "development")  # of dev/eval/photo_split.json; method work reads development only
MIN_REGION_PIXELS = 50  # photo pixels of a photo part inside the aligned render, for its palettes


def photo_materials(method: str, obj, category: str, reading, library, seed: int):
    """(polygon part, materials) of one photo method on the scene's object; see the module docstring."""
    from furniture_colorizer.bridge import colorization
    from furniture_colorizer.bridge import materials

    if method == "aligned":
        plan = colorization.plan_object(obj, category, reading.image_object, library=library, seed=seed)
        return plan.polygon_part, [colorization.part_material(p) for p in plan.plans], plan
    plan = colorization.plan_object(obj, category, reading.photo_object, library=library, seed=seed)
    if method == "area_layout":
        return plan.polygon_part, [colorization.part_material(p) for p in plan.plans], plan
    if method == "whole_object":
        mats, _ = method_materials("whole_object", plan, library, None)
        return plan.polygon_part, mats, plan
    # flat_dominant: the photo object's heaviest colour everywhere
    return np.zeros_like(plan.polygon_part), [dominant_flat(plan, reading.photo_object.palette)], plan


def plan_parts_data(plan) -> list:
    """Per part of a plan: its roles, material category, target colour and the swatch written (for review)."""
    from furniture_colorizer.core.palette import to_hex

    out = []
    for p in plan.plans:
        m = p.match
        out.append({"roles": list(p.roles), "material": p.material_category, "target": to_hex(p.flat_color),
                    "swatch": m.swatch.id if m else None,
                    "written": to_hex(m.swatch.tint) if m is not None and m.swatch.tint is not None else None,
                    "distance": round(float(m.distance), 2) if m else None})
    return out


def region_distances(photo_rgb, photo_parts_map, render_rgba, seed: int) -> dict:
    """Per photo part, equation 2 photo -> render and back, on the photo pixels the aligned render covers."""
    from furniture_colorizer.core import silhouette as sil

    solid = render_rgba[..., 3] == 255
    index = np.where(solid, np.arange(solid.size).reshape(solid.shape), -1).astype(np.int64)
    score, t = sil.aligned_iou(photo_parts_map >= 0, solid, nudge=True)
    warped = sil.warp(index, t, photo_parts_map.shape)
    rgb = render_rgba[..., :3].reshape(-1, 3).astype(np.float64) / 255.0
    forward, backward, pixels = [], [], []
    for k in range(int(photo_parts_map.max()) + 1):
        region = (photo_parts_map == k) & (warped >= 0)
        if region.sum() < MIN_REGION_PIXELS:
            continue
        p = extract_palette(photo_rgb[region], seed=seed)
        r = extract_palette(rgb[warped[region]], seed=seed)
        there, back = both_ways(p.colors, r.colors)
        forward.append(there)
        backward.append(back)
        pixels.append(int(region.sum()))
    if not forward:
        return {}
    return {"distance": float(np.mean(forward)),
            "symmetric": float(np.mean([(a + b) / 2 for a, b in zip(forward, backward)])),
            "regions": len(forward), "render_iou": round(float(score), 4),
            "per_region": [[n, round(a, 1), round(b, 1)] for n, a, b in zip(pixels, forward, backward)]}


def whole_object_distances(photo_palette, render_rgba, seed: int) -> dict:
    """Equation 2 between the photo object's whole palette and the render's (its solid pixels), both ways."""
    solid = render_rgba[..., 3] == 255
    if solid.sum() < MIN_REGION_PIXELS:
        return {}
    render = extract_palette(render_rgba[..., :3][solid].astype(np.float64) / 255.0, seed=seed)
    forward, backward = both_ways(photo_palette.colors, render.colors)
    return {"distance": forward, "symmetric": (forward + backward) / 2, "render_pixels": int(solid.sum())}


def run_photos(bpy, models: Path, records: list, photos: list, library, seed: int, workdir: Path,
               log=print, sheet: list | None = None) -> tuple:
    """(cases of the found photos, reasons the others were not found, found ones that failed to colorize)."""
    from furniture_colorizer.bridge import label_views as lv

    by_category = defaultdict(list)
    for r in records:
        by_category[r["category"]].append(r)
    found, reasons, failures = [], Counter(), Counter()
    for n, (path, category) in enumerate(photos, 1):
        t0 = time.time()
        pixels = read_photo(path)
        try:
            seg = photo_parts.segment_object(pixels, seed=seed)
        except photo_parts.PhotoObjectError as exc:
            reasons[exc.reason] += 1
            log(f"[photo {n}/{len(photos)}] {category}: not found ({exc.reason})")
            continue
        found.append((n, category, seg, path))  # seg.mask: GrabCut's, before the view refines it
        log(f"[photo {n}/{len(photos)}] {category}: {int(seg.labels.max()) + 1} parts ({time.time() - t0:.1f} s)")
    # One scene per model: the photos of a category share a few seeded held-out models.
    assigned = defaultdict(list)
    for n, category, seg, path in found:
        options = by_category[category]  # the library has no IKEA product's own model: a held-out one
        record = options[int(case_rng(seed, "photo-model", str(n)).integers(len(options)))]
        assigned[record["id"]].append((record, n, seg, path))
    cases = []
    for model_id in sorted(assigned):
        record = assigned[model_id][0][0]
        category = record["category"]
        obj = build_scene(bpy, load_model(models, record), category, RESOLUTION, SAMPLES)
        camera, key, drawn = bpy.context.scene.camera, bpy.data.objects["key"], ro_drawn(obj)
        for _, n, seg, path in assigned[model_id]:
            t0 = time.time()
            try:
                reading = lv.read_photo(obj, category, None, segmentation=seg, seed=seed, confirm=True,
                                        name=f"photo{n}", library=library)
                a, e, f = reading.reading.view_angles
                photo_palette = extract_palette(seg.image[seg.mask], seed=seed)
                case = {"photo": path.name, "model": model_id, "category": category,
                        "photo_parts": int(reading.segmentation.labels.max()) + 1,
                        **reading.data(), "methods": {}, "whole_object_measure": {}}
                case["low_confidence"] = reading.reading.iou < silhouette.MIN_IOU
                renders = {}
                for method in PHOTO_METHODS:
                    polygon_part, mats, plan = photo_materials(method, obj, category, reading, library, seed)
                    if method == "aligned":
                        case["aligned_parts"] = plan_parts_data(plan)
                    from furniture_colorizer.bridge import materials

                    materials.assign_parts(obj, polygon_part, mats)
                    bpy.context.scene.render.engine = "CYCLES"
                    lv.place_camera(camera, drawn, a, e, f)  # the per-part measure's camera: the chosen view
                    rgba = ro.render_to(bpy, workdir / "beauty.png")
                    renders[method] = rgba
                    d = region_distances(reading.segmentation.image, reading.segmentation.labels, rgba, seed)
                    if d:
                        case["methods"][method] = d
                    ro.place_camera(bpy, camera, key, drawn, VIEW[1], VIEW[2])  # the whole-object measure's: fixed
                    whole = whole_object_distances(photo_palette, ro.render_to(bpy, workdir / "fixed.png"), seed)
                    if whole:
                        case["whole_object_measure"][method] = whole
            except ColorizerError as exc:
                failures[type(exc).__name__] += 1
                log(f"  photo {n} on {model_id}: {exc}")
                continue
            case.pop("seconds", None)
            case["seconds"] = round(time.time() - t0, 2)
            cases.append(case)
            if sheet is not None:
                sheet.append({"photo": path, "seg": reading.segmentation, "reading": reading, "renders": renders,
                              "case": case, "views": reading.views})
            row = "  ".join(f"{m} {case['methods'][m]['symmetric']:6.1f}" for m in PHOTO_METHODS
                            if m in case["methods"])
            log(f"  photo {n} on {model_id}: IoU {reading.reading.iou:.2f}  {row}")
    return cases, dict(reasons), dict(failures)


def ro_drawn(obj) -> np.ndarray:
    from furniture_colorizer.bridge import segment

    vertices, triangles, _ = segment.triangles_of(obj)
    return vertices[np.unique(triangles)]


def summarise_photos(cases: list, seed: int = SEED, measure: str = "methods") -> dict:
    """Per method the mean of one measure over the photos every method was scored on, with intervals, and
    each baseline's margin over the aligned method; measure: "methods" (per part) or "whole_object_measure"."""
    scored = [c for c in cases if all(m in c.get(measure, {}) for m in PHOTO_METHODS)]
    out = {}
    for m in PHOTO_METHODS:
        d = np.array([c[measure][m]["distance"] for c in scored])
        s = np.array([c[measure][m]["symmetric"] for c in scored])
        out[m] = {"mean_palette_distance": round(float(d.mean()), 3) if len(d) else None,
                  "ci95": bootstrap_ci(d, seed),
                  "mean_symmetric_distance": round(float(s.mean()), 3) if len(s) else None,
                  "symmetric_ci95": bootstrap_ci(s, seed), "cases": len(s)}
    if scored:
        aligned = np.array([c[measure]["aligned"]["symmetric"] for c in scored])
        for m in PHOTO_METHODS[1:]:
            gap = np.array([c[measure][m]["symmetric"] for c in scored]) - aligned
            out[m]["aligned_margin_symmetric"] = {"absolute": round(float(gap.mean()), 3),
                                                  "ci95": bootstrap_ci(gap, seed),
                                                  "aligned_better_share": round(float(np.mean(gap > 0)), 3)}
    return out


def contact_sheet(entries: list, path: Path, n: int = 12) -> Path | None:
    """photo | mask read | aligned label view | aligned result | flat baseline, one row per photo."""
    from furniture_colorizer.core import silhouette

    if not entries:
        return None
    cell = 128
    # failures included: the worst and the best by the aligned method's margin over flat_dominant
    ranked = sorted(entries, key=lambda e: e["case"]["methods"].get("flat_dominant", {}).get("symmetric", 0)
                    - e["case"]["methods"].get("aligned", {}).get("symmetric", 0))
    pick = ranked[:n // 3] + ranked[len(ranked) // 2 - n // 6:len(ranked) // 2 + n // 6] + ranked[-(n - n // 3 - 2 * (n // 6)):]
    seen, rows = set(), []
    for e in pick:
        if id(e) in seen:
            continue
        seen.add(id(e))
        img = e["seg"].image
        tiles = [img, silhouette.overlay(img, e["reading"].reading) / 255.0]
        label = e["views"][e["reading"].reading.view]
        colours = np.vstack([silhouette.LABEL_COLOURS[:12] / 255.0, [[1.0, 1.0, 1.0]]])
        tiles.append(colours[np.where(label >= 0, label, 12)])
        for m in ("aligned", "flat_dominant"):
            rgba = e["renders"][m].astype(np.float64) / 255.0
            tiles.append(rgba[..., :3] * rgba[..., 3:] + (1 - rgba[..., 3:]))
        row = [np.asarray(Image.fromarray(np.round(np.clip(t, 0, 1) * 255).astype(np.uint8)).resize((cell, cell)))
               for t in tiles]
        rows.append(np.concatenate(row, axis=1))
    sheet = np.concatenate(rows[:n], axis=0)
    path.parent.mkdir(parents=True, exist_ok=True)
    Image.fromarray(sheet).save(path)
    return path


def print_table(report: dict) -> None:
    methods, photo = report["methods"], report["photo"]
    print(f"\nColorize by image: {report['counts']['cases']} cases ({report['counts']['models']} held-out models x "
          f"up to {report['counts']['references_per_model']} training references), Cycles "
          f"{RESOLUTION}x{RESOLUTION}, {SAMPLES} samples; mean equation-2 distance (CIELAB) per part, lower is better")
    print(f"{'method':24s}{'distance':>10s}{'95% CI':>18s}{'margin':>9s}{'relative':>10s}{'paper wins':>12s}"
          f"{'symmetric':>11s}{'sym margin':>12s}")
    for m in METHODS:
        row = methods[m]
        ci = row.get("ci95")
        ci = f"{ci[0]:.1f}-{ci[1]:.1f}" if ci else "-"
        margin = row.get("paper_margin", {})
        print(f"{m:24s}{row['mean_palette_distance'] or math.nan:10.1f}{ci:>18s}"
              + (f"{margin['absolute']:9.1f}{margin['relative']:10.1%}{margin['paper_better_share']:12.0%}"
                 if margin else " " * 31)
              + f"{row.get('mean_symmetric_distance') or math.nan:11.1f}"
              + (f"{row['paper_margin_symmetric']['absolute']:12.1f}" if "paper_margin_symmetric" in row else ""))
    retrieval = methods["paper"].get("mean_retrieval_distance")
    if retrieval is not None:
        print(f"(paper, the chosen swatches' own palettes before rendering: {retrieval:.1f})")
    for side in PHOTO_SIDES:
        if side not in photo:
            continue
        p = photo[side]
        print(f"\nFrom my photo, {side} photos: {p['found']}/{p['tried']} IKEA crops found, {p['cases']} colorized, "
              f"median IoU {p['median_iou']}, {p['low_confidence_cases']} under the IoU threshold")
        for label, rows in (("per part", p["methods"]), ("whole object", photo["whole_object_measure"][side])):
            for m in PHOTO_METHODS:
                row = rows.get(m)
                if row and row["mean_symmetric_distance"] is not None:
                    ci = row["symmetric_ci95"]
                    print(f"  {label:13s}{m:16s} photo->render {row['mean_palette_distance']:7.1f}   symmetric "
                          f"{row['mean_symmetric_distance']:7.1f} [{ci[0] if ci else '-'}, {ci[1] if ci else '-'}]"
                          f"   {row.get('aligned_margin_symmetric', '')}")
    pm_ = report.get("photo_match") or {}
    if pm_:
        print(f"photo_match (test renders): exact {pm_.get('exact_share')} (area/layout {pm_.get('area_layout_exact')})")
    print(f"\n{report['seconds']} s; command: {report['command']}")


def evaluate(args, log=print) -> dict:
    import bpy

    from furniture_colorizer.bridge import colorization
    from furniture_colorizer.bridge import library as bridge_library
    from furniture_colorizer.bridge import render as bridge_render

    start = time.time()
    database = colorization.get_database()
    library = bridge_library.get_library()
    references = training_references(database)
    records = held_out_models(args.models)
    if args.only:
        records = [r for r in records if r["id"] in set(args.only)]
    picked, skipped = pick_models(records, references, args.limit_models, args.seed)
    picks = {}  # side -> (photos, pool counts); every image checked against the split's hash before any work
    if args.photos > 0 and (args.photo_dir / "ikea" / "objects.json").is_file():
        picks = {side: ikea_photos(args.photo_dir, args.photos, {r["category"] for r in records}, args.seed, side)
                 for side in PHOTO_SIDES}
    workdir = Path(tempfile.mkdtemp(prefix="fcol-eval-colorize-"))  # outside the repository, removed below
    try:
        failures = Counter()
        cases = run_models(bpy, args.models, picked, references, args.references_per_model, library, args.seed,
                           workdir, failures, log)
        model_seconds = time.time() - start
        runs, sheet = {}, []
        for side, (photos, _) in picks.items():
            log(f"photos, {side} side of the split:")
            # the contact sheet is looked at in method work: development photos only
            runs[side] = run_photos(bpy, args.models, records, photos, library, args.seed, workdir, log,
                                    sheet if side == "development" else None)
        sheet_path = contact_sheet(sheet, args.sheet)
        from dev.eval import photo_match as eval_photo_match
        photo_match_report = eval_photo_match.aligned_report(args.models)
    finally:
        shutil.rmtree(workdir, ignore_errors=True)
        ro.reset_scene(bpy)
    visible = sum(c["visible_parts"] for c in cases)
    report = {
        "command": COMMAND,
        "argv": sys.argv[1:],
        "measure": ("equation 2 (core.palette.palette_distance, CIELAB) from each reference part's palette to the "
                    "palette extracted from the beauty render under that part's label mask; plain mean over the "
                    f"case's parts with >= {MIN_PART_PIXELS} pixels in view, then mean over cases; lower is better; "
                    "margins are baseline minus paper (positive: the paper's method is nearer the reference)"),
        "methods": summarise(cases, seed=args.seed),
        "photo": photo_report(picks, runs, sheet_path, args.seed),
        "counts": {
            "models": len(picked),
            "models_skipped": skipped,
            "references_per_model": args.references_per_model,
            "references": len({c["reference"] for c in cases}),
            "cases": len(cases),
            "cases_scored": sum(1 for c in cases if c["methods"]),
            "cases_failed": dict(failures),
            "categories": dict(sorted(Counter(r["category"] for r in picked).items())),
            "parts": sum(c["parts"] for c in cases),
            "parts_segmented": sum(c["parts_segmented"] for c in cases),
            "visible_parts": visible,
            "flat_colour_parts": sum(c["flat_parts"] for c in cases),
            "undecodable_label_pixels": sum(c["undecodable_pixels"] for c in cases),
        },
        "by_category": by_category(cases),
        "photo_match": photo_match_report,
        "settings": {
            "engine": "CYCLES (CPU)",
            "resolution": [RESOLUTION, RESOLUTION],
            "samples": SAMPLES,
            "denoise": "OpenImageDenoise, fast quality" if bridge_render._has_oidn() else "none (no OIDN)",
            "label_pass": "BLENDER_WORKBENCH, flat light, no anti-aliasing",
            "camera": {"view": VIEW[0], "azimuth": VIEW[1], "elevation": VIEW[2],
                       "framing": "the database renders' (dev/build/render_objects.py)"},
            "light": "the database renders' studio: grey world 0.55 + key sun 1.5, Standard view transform",
            "weights": "plain mean over visible parts (pixel-share weighted mean reported beside it)",
            "min_part_pixels": MIN_PART_PIXELS,
            "space": DEFAULT_SPACE,
            "flat_colour_parts": "parts of a material category without swatches wear write_plan's flat colour "
                                 "under every method and are measured like the others",
            "seed": args.seed,
            "database": "database/ (shipped): training render image objects with >= 2 parts as references",
        },
        "seconds": round(time.time() - start, 1),
        "seconds_models": round(model_seconds, 1),
        "cases": cases,
    }
    return report


PER_PART_MEASURE = (
    "per photo part (core/photo_parts.py, inside the mask the chosen view refined), the photo pixels under the "
    "render's silhouette aligned to the photo mask (the chosen view's camera, one for every method): equation 2 "
    "(CIELAB) photo -> render (mean_palette_distance) and the mean of both directions (mean_symmetric_distance); "
    "mean over parts, then over photos; lower is better. It rewards putting each photo part's colours on the "
    "part of the model that covers it in the aligned view: the role reading, the view search and the silhouette "
    "refinement that the aligned method is built on (its scoring camera and alignment are the aligned method's "
    "own, and its parts are the refined mask's), and it penalises one colour for a photo of differently "
    "coloured parts")
WHOLE_OBJECT_MEASURE = (
    "the whole object: the colorized model (the photographed product's model where the library has one; it has "
    "none of the IKEA products, so the held-out model the per-part measure uses) rendered from a fixed view "
    f"(the database's {VIEW[0]}, azimuth {VIEW[1]:g}, elevation {VIEW[2]:g}, its studio light), the palette of "
    "all its pixels against the palette of the photo object under GrabCut's mask alone (core/photo_parts.py, "
    "before the view refines it): equation 2 (CIELAB) photo -> render and the mean of both directions; lower is "
    "better. It rewards the object's overall colours whichever part wears them: the dominant colour over most "
    "of the model, and colours the mask takes in from around the object (floor, wall, shadow) count as the "
    "object's. It does not see which part wears which colour, the view search or the refined mask, so a flat "
    "dominant colour loses little and a right colour on the wrong part loses nothing")


def photo_side(photos: list, counts: dict, run: tuple, seed: int, named: bool) -> dict:
    """One side of the photo split: how many were found and both measures' per-photo means, with intervals."""
    cases, reasons, failures = run
    if not named:  # the test photos' names stay out of what method work reads
        cases = [{k: v for k, v in c.items() if k != "photo"} for c in cases]
    tried = len(photos)
    found = tried - sum(reasons.values())
    categories = sorted({c["category"] for c in cases})
    return {
        "found_share": round(found / tried, 3) if tried else None,
        "low_confidence_cases": sum(1 for c in cases if c["low_confidence"]),
        "median_iou": round(float(np.median([c["iou"] for c in cases])), 4) if cases else None,
        "tried": tried,
        "found": found,
        "not_found": reasons,
        "cases": len(cases),
        "cases_failed": failures,
        "models": len({c["model"] for c in cases}),
        "parts_per_photo": dict(sorted(Counter(str(c["photo_parts"]) for c in cases).items())),
        "methods": summarise_photos(cases, seed=seed),
        "by_category": {cat: {"cases": sum(1 for c in cases if c["category"] == cat), **{m: round(float(np.mean(
            [c["methods"][m]["symmetric"] for c in cases if c["category"] == cat and m in c["methods"]]
            or [np.nan])), 2) for m in PHOTO_METHODS}} for cat in categories},
        "pool": counts,
        "cases_detail": cases,
    }


def photo_report(picks: dict, runs: dict, sheet_path, seed: int) -> dict:
    """The report's photo part: the split, each side under the per-part measure, and the whole-object measure."""
    split = photo_split.load()
    sides = {side: photo_side(*picks[side], runs[side], seed, named=side == "development") for side in runs}
    return {
        "measure": {"per_part": PER_PART_MEASURE, "whole_object": WHOLE_OBJECT_MEASURE},
        "split": {"file": str(photo_split.SPLIT.relative_to(paths.ROOT)), "rule": split["rule"],
                  "crops": split["counts"], "rooms": split["rooms"],
                  "checked": "every photo used matched its sha256 in the split",
                  "reading": "development is what method work may look at; the test side is reported, and its "
                             "photos' names are left out of this report"},
        **sides,
        "whole_object_measure": {side: summarise_photos(runs[side][0], seed=seed, measure="whole_object_measure")
                                 for side in runs},
        "contact_sheet": (str(sheet_path.resolve().relative_to(paths.ROOT)) if sheet_path.resolve().is_relative_to(
            paths.ROOT) else str(sheet_path)) if sheet_path else None,
        "contact_sheet_side": "development",
        "source": "IKEA product crops (research use): numbers only, nothing of the photos is stored",
    }


def parse(argv=None):
    parser = Parser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--models", type=Path, default=MODELS, help="the labelled model library")
    parser.add_argument("--limit-models", type=int, default=DEFAULT_LIMIT_MODELS,
                        help="held-out models to run, categories in turn (0: all)")
    parser.add_argument("--references-per-model", type=int, default=DEFAULT_REFERENCES)
    parser.add_argument("--photos", type=int, default=DEFAULT_PHOTOS,
                        help="IKEA crops to try on each side of the photo split (0: none)")
    parser.add_argument("--photo-dir", type=Path, default=PHOTOS)
    parser.add_argument("--only", nargs="*", help="these test model ids only")
    parser.add_argument("--sheet", type=Path, default=paths.ROOT / "docs" / "images" / "colorize_photo_sheet.png",
                        help="the contact sheet of 12 photos")
    parser.add_argument("--seed", type=int, default=SEED)
    parser.add_argument("--report", type=Path, default=REPORT)
    args = parser.parse_args(argv)
    if args.limit_models == 0:
        args.limit_models = None
    return args


def main(argv=None) -> int:
    args = parse(argv)
    if not (args.models / "index.json").is_file():
        print(f"error: no model library at {args.models} (make models)", file=sys.stderr)
        return 2
    import furniture_colorizer as addon

    addon.register()
    try:
        report = evaluate(args, log=lambda line: print(line, flush=True))
    except photo_split.PhotoSplitError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    finally:
        addon.unregister()
    files.write_json(args.report, report)
    print_table(report)
    print(f"report: {args.report}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
