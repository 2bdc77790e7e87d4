"""Colorize by image, from a photo, scene by example; another swatch for a part; components to another part.

Each action plans every object first (segmentation, swatch retrieval, the
photo's parts), checks that every swatch it will use loads, and only then
writes, so a failure leaves the scene as it was.
"""

from __future__ import annotations

import os
import time
from pathlib import Path

import numpy as np

from ..bridge import colorization, library
from ..core import materials, part_swatches
from ..core.blas import one_thread_while
from ..core.errors import ColorizerError
from . import result, scope, writing
from .options import Options
from .result import Notice, Result


def _plan_options(options: Options) -> dict:
    return {"randomize": options.randomize, "seed": options.seed, "space": options.color_space}


def plan_notices(plans) -> list:
    """What the plans could not do as asked: the segmentation fallback, flat colours."""
    notices = []
    fallback = [p for p in plans if p.fallback]
    if fallback:
        names = tuple(p.object_name for p in fallback)
        unusable = sorted({p.unusable for p in fallback if p.unusable})
        why = (f"segmentation classifiers unusable ({unusable[0]})" if unusable else
               "no segmentation classifier for " + ", ".join(sorted({scope.label(p.category) for p in fallback})))
        notices.append(Notice(result.FALLBACK, f"{why}: every component of {', '.join(names)} took its "
                                               "category's first role", names))
    flat = sorted({p.material_category for plan in plans for p in plan.plans
                   if p.match is None and p.material_category not in materials.FLAT_BY_NATURE})
    if flat:
        notices.append(Notice(result.FLAT_COLOR, "no swatches of " + ", ".join(flat) + " in the library, "
                                                 "used flat colours"))
    return notices


def write_plans(pairs) -> dict:
    """Check every swatch, then write each (object, plan); returns the reports by object name."""
    writing.check_swatches(writing.swatches_of([plan for _, plan in pairs]))
    objects = [obj for obj, _ in pairs]
    with writing.writing(objects):
        reports = {obj.name: colorization.write_plan(obj, plan) for obj, plan in pairs}
    return reports


def _finish(action, message, pairs, notices, timings, **data) -> Result:
    start = time.perf_counter()
    reports = write_plans(pairs)
    timings["write"] = time.perf_counter() - start
    notices = notices + writing.mapping_notices([obj for obj, _ in pairs])
    return Result(action, message, list(reports), notices, timings, reports, data)


@one_thread_while
def by_image(objects, image_object_id: str, options: Options) -> Result:
    """Colorize the objects like the database image object `image_object_id`."""
    start = time.perf_counter()
    database = colorization.get_database(options)
    if not image_object_id:
        raise ColorizerError("No image object chosen: pick one in the gallery or type its id")
    image_object = database.image_objects.get(image_object_id)
    if image_object is None:
        raise ColorizerError(f"The database has no image object {image_object_id!r}")
    meshes, skipped = scope.usable_meshes(objects)
    targets, refused = [], []
    for obj in meshes:
        if obj.fcol.ignore:
            refused.append(Notice(result.SKIPPED, f"{obj.name} is set to be ignored", (obj.name,)))
            continue
        try:
            colorization.check_colorizable(obj, colorization.object_category(obj), image_object)
        except ColorizerError as exc:
            refused.append(Notice(result.SKIPPED, str(exc), (obj.name,)))
            continue
        targets.append(obj)
    if not targets:
        raise ColorizerError("Nothing to colorize: " + "; ".join(n.text for n in refused + skipped))
    lib = library.get_library(options)
    pairs = [(obj, colorization.plan_object(obj, colorization.object_category(obj), image_object, library=lib,
                                            **_plan_options(options))) for obj in targets]
    timings = {"plan": time.perf_counter() - start}
    message = (f"Colorized {', '.join(o.name for o in targets)} by {image_object.id} "
               f"({len(image_object.parts)} part(s))")
    return _finish("colorize_by_image", message, pairs, plan_notices([p for _, p in pairs]) + refused + skipped,
                   timings, image_object=image_object.id)


def _and_list(words) -> str:
    words = list(words)
    return words[0] if len(words) == 1 else ", ".join(words[:-1]) + " and " + words[-1]


def fit_is_good(aligned: dict) -> bool:
    """Whether a photo reading's outline fit can be trusted: IoU at the threshold and the object inside the photo."""
    from ..core import silhouette

    return aligned["iou"] >= silhouette.MIN_IOU and not aligned["touches_edges"]


@one_thread_while
def from_photo(objects, photo, options: Options, *, box=None, confirm: bool = False, mask_path=None) -> Result:
    """Colorize the selected furniture after a photo of a piece of furniture.

    The photo's object is found (inside `box`, (x0, y0, x1, y1) pixels, if
    given), the model's role-label views are searched for the one whose
    silhouette fits it best, and each role takes the colours under its part
    of that view (bridge/label_views.read_photo). A best fit under
    core/silhouette.MIN_IOU is refused unless `confirm`. `mask_path`: where
    to save the mask and the pixels read, so the user can see what was read.
    """
    # Only this action reads photos and renders label views (scipy.ndimage and more): imported here, so
    # that a Recommend or a Colorize by image does not wait for them.
    from ..bridge import images, label_views
    from ..core import photo_parts, silhouette

    start = time.perf_counter()
    path = Path(photo) if photo else None
    if path is None or not str(path).strip():
        raise ColorizerError("No photo chosen: pick an image file")
    meshes, skipped = scope.usable_meshes(objects)
    targets, refused = scope.furniture(meshes)
    if not targets:
        raise ColorizerError("Nothing to colorize: select furniture with a category (Object panel)"
                             + ("; " + "; ".join(n.text for n in refused) if refused else ""))
    try:
        pixels = images.read_pixels(path, min_side=photo_parts.MIN_SIDE)  # refused by the file's own size
        if box is not None:
            photo_parts.check_box(box, pixels.shape)
        found = photo_parts.segment_object(pixels, box=box, seed=options.seed)
    except ColorizerError as exc:
        raise ColorizerError(f"{path.name}: {exc}") from None
    lib = library.get_library(options)
    pairs, aligned, notices, unfit, masks = [], {}, [], [], []
    for obj in targets:
        category = colorization.object_category(obj)
        try:
            reading = label_views.read_photo(obj, category, pixels, box=box, seed=options.seed, confirm=confirm,
                                             name=path.name, segmentation=found, library=lib)
        except silhouette.AlignmentError as exc:
            # With several objects selected, the photo shows one of them: the others are left as they are.
            unfit.append(Notice(result.SKIPPED, f"{obj.name}: {exc}", (obj.name,)))
            continue
        except ColorizerError as exc:
            raise ColorizerError(f"{path.name}, {obj.name}: {exc}") from None
        pairs.append((obj, colorization.plan_object(obj, category, reading.image_object, library=lib,
                                                    **_plan_options(options))))
        aligned[obj.name] = reading.data()
        if reading.reading.iou < silhouette.MIN_IOU:
            notices.append(Notice(result.LOW_CONFIDENCE, f"{obj.name}'s outline fits the photo's object poorly "
                                                         f"(IoU {reading.reading.iou:.2f}, under "
                                                         f"{silhouette.MIN_IOU:.2f}), used as confirmed",
                                  (obj.name,)))
        edges = aligned[obj.name]["touches_edges"]
        if edges:
            notices.append(Notice(result.TOUCHES_EDGE, (
                f"the object found in {path.name} runs along the photo's {_and_list(edges)} edge"
                f"{'s' if len(edges) > 1 else ''}: the photo may show a room or several pieces of furniture, or "
                f"the object cut off, so {obj.name}'s outline fit (IoU {reading.reading.iou:.2f}) says little; "
                "give a box around the object"), (obj.name,)))
        if mask_path is not None:
            target = Path(mask_path)
            if len(targets) > 1:
                target = target.with_name(f"{target.stem}-{obj.name}{target.suffix or '.png'}")
            masks.append((reading, target))
            aligned[obj.name]["mask"] = str(target)
    if not pairs:
        raise ColorizerError(f"{path.name}: " + "; ".join(n.text for n in unfit))
    pieces = photo_parts.separate_pieces(found.mask)
    if box is None and pieces > 1:
        notices.append(Notice(result.SEVERAL_PIECES, (
            f"the object found in {path.name} is in {pieces} separate pieces: if the photo shows several pieces "
            "of furniture, give a box around the one to follow")))
    timings = {"plan": time.perf_counter() - start}
    plans = [p for _, p in pairs]
    for data in aligned.values():
        data["fit_good"] = fit_is_good(data)
    fits = ", ".join(f"{name} IoU {data['iou']:.2f}" + ("" if data["fit_good"] else ", not a sure fit")
                     for name, data in aligned.items())
    message = f"Colorized after {path.name} (the best view's outline fit: {fits})"
    # The masks go in hidden files first, named as theirs once the scene is written: a refusal (a swatch
    # image that does not load) or a failed write leaves no mask behind.
    partials = _write_partials(masks)
    try:
        done = _finish("colorize_from_photo", message, pairs,
                       plan_notices(plans) + notices + unfit + refused + skipped, timings, photo=str(path),
                       aligned=aligned, box=list(box) if box else None, confirmed=confirm, pieces=pieces)
    except BaseException:
        _remove(partials)
        raise
    for partial, (_, target) in zip(partials, masks):
        partial.replace(target)
    for obj, _ in pairs:  # what the panel shows as the photo's confidence: how well the outline fits
        obj.fcol.photo_match_confidence = min(max(aligned[obj.name]["iou"], 0.0), 1.0)
    return done


def _write_partials(masks) -> list:
    """Each (reading, path) mask written whole to a hidden file beside its path; the hidden files, then the
    folders made for them. A failed write is a ColorizerError naming the path, and leaves none of them."""
    partials, folders = [], []
    for reading, target in masks:
        folders.extend(f for f in reversed(target.parents) if not f.exists() and f not in folders)
        partials.append(target.with_name(f".{target.stem}.partial{os.getpid()}{target.suffix}"))
        try:
            reading.write_mask(partials[-1])
        except OSError as exc:
            _remove(partials + folders)
            raise ColorizerError(f"could not write the mask {target}: {exc.strerror or exc}") from None
    return partials + folders


def _remove(paths) -> None:
    """The files, then the folders (deepest first) where nothing else was put in them since."""
    for leftover in paths:
        if not leftover.is_dir():
            leftover.unlink(missing_ok=True)
    for folder in sorted((p for p in paths if p.is_dir()), key=lambda p: len(p.parts), reverse=True):
        try:
            folder.rmdir()
        except OSError:
            pass  # something else is in it now


@one_thread_while
def scene_by_example(objects, record_id: str, options: Options) -> Result:
    """Every furniture object among `objects` follows its counterpart in the scene record `record_id`."""
    start = time.perf_counter()
    database = colorization.get_database(options)
    if not record_id:
        raise ColorizerError("No scene record chosen: pick one in the Scene by Example panel")
    record = database.scene_records.get(record_id)
    if record is None:
        raise ColorizerError(f"The database has no scene record {record_id!r}")
    meshes = [o for o in objects if o is not None and o.type == "MESH" and len(o.data.polygons)
              and o.library is None and o.data.library is None]
    # Walls and floors take part too: a record without them names them as kept.
    candidates = sorted((o for o in meshes if not o.fcol.ignore and colorization.object_category(o)),
                        key=lambda o: o.name)
    if not candidates:
        raise ColorizerError("No object of the scene has a furniture category: guess or set them first")
    references = [database.image_objects[i] for i in record.objects]
    counterpart = part_swatches.counterparts([(o.name, colorization.object_category(o)) for o in candidates],
                                             references)
    lib = library.get_library(options)
    pairs, unmatched, failed = [], [], []
    for obj in candidates:
        reference = counterpart[obj.name]
        if reference is None:
            unmatched.append(obj)
            continue
        try:
            pairs.append((obj, colorization.plan_object(obj, colorization.object_category(obj), reference,
                                                        library=lib, **_plan_options(options))))
        except ColorizerError as exc:
            failed.append(Notice(result.SKIPPED, f"could not colorize {obj.name}: {exc}", (obj.name,)))
    if not pairs:
        present = sorted({r.category for r in references})
        raise ColorizerError(
            f"No object of this scene has a counterpart in {record.id} (it has "
            f"{', '.join(scope.label(c) for c in present)})"
            + (": " + "; ".join(n.text for n in failed) if failed else ""))
    timings = {"plan": time.perf_counter() - start}
    notices = plan_notices([p for _, p in pairs])
    if unmatched:
        kept = [f"{o.name} ({scope.label(colorization.object_category(o))})" for o in unmatched]
        notices.append(Notice(result.NO_COUNTERPART, "no counterpart (materials kept): " + ", ".join(kept),
                              tuple(o.name for o in unmatched)))
    notices += failed
    followed = {obj.name: plan.image_object.id for obj, plan in pairs}
    message = f"Colorized {len(pairs)} object(s) by {record.id}"
    return _finish("scene_by_example", message, pairs, notices, timings, record=record.id, followed=followed,
                   without_counterpart=[o.name for o in unmatched])


@one_thread_while
def pick_swatch(obj, part: int, choice: int, options: Options, *, step: int = 1) -> Result:
    """Put alternative `choice` (-1: `step` on from the current one) on part `part` of a colorized object."""
    colorization.check_colorized(obj)
    slots = obj.fcol.slots
    if choice < 0 and 0 <= part < len(slots) and len(slots[part].alternatives):
        choice = (slots[part].chosen + step) % len(slots[part].alternatives)
    choice = max(choice, 0)
    swatch = colorization.check_pick(obj, part, choice, library.get_library(options))
    writing.check_swatches([swatch])
    with writing.writing([obj]):
        colorization.write_pick(obj, part, choice, swatch)
    slot = obj.fcol.slots[part]
    message = (f"Part {part + 1} ({slot.roles}) of {obj.name}: {swatch.id} (alternative {slot.chosen + 1} of "
               f"{len(slot.alternatives)}, distance {slot.distance:.1f})")
    return Result("pick_swatch", message, [obj.name], [], {}, {obj.name: colorization.colorization_report(obj)},
                  {"part": part, "choice": choice, "swatch": swatch.id})


@one_thread_while
def assign_part(obj, part: int, selected: np.ndarray) -> Result:
    """Give the components of the `selected` polygons to `part` (the materials follow)."""
    colorization.check_move(obj, selected, part)
    moved, components = colorization.move_components(obj, selected, part)
    slot = obj.fcol.slots[part]
    message = (f"Moved {len(components)} component(s), {int(moved.sum())} face(s), to part {part + 1} "
               f"({slot.roles})")
    return Result("assign_part", message, [obj.name], [], {}, {},
                  {"part": part, "components": [int(c) for c in components], "faces": int(moved.sum())})
