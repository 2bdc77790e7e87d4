"""Colorize one Blender object by a database image object: segment, plan, write, record.

    report = colorize_object(obj, "sofa", image_object, library=lib)

does what "Colorize by image" does for one object (section 4 of the paper):
the image-guided segmentation gives every connected component one of the
image object's parts, every part gets the swatch of its material category
(the class the model's own materials say, where they say one for nearly
all of the part: core/evidence.py) nearest the part's palette (the other M-1 kept
as alternatives), and the
object gets one material slot per part. The operators (and the headless
tools) use the two halves separately, so that every object of an action is
checked and planned before any of them is changed:

    plan = plan_object(obj, category, image_object, library=lib)   # raises ColorizerError, changes nothing
    report = write_plan(obj, plan)                                   # only writes

Photo image objects have parts without roles (core/photo_parts.py finds them
by colour): the model is segmented into its roles first and the roles are
given to the photo parts by their visible area and height
(core/photo_match.py).

What was done is recorded on the object (props.FCOL_PG_object): slot i is
part i, with its roles, reference palette, chosen swatch, the M alternatives
and its components; "Restore original materials" clears the slots and so the
record.
"""

from __future__ import annotations

from collections import OrderedDict
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np

from ..core import evidence as model_evidence
from ..core import part_swatches
from ..core import photo_match, roles
from ..core import segmentation as core_segmentation
from ..core.database import DatabaseError
from ..core.errors import ColorizerError
from ..core.palette import DEFAULT_SPACE, parse_hex, to_hex
from . import database, kept, materials, mesh, modes, segment

NO_CATEGORY = "NONE"


# --- where things come from ---------------------------------------------------------

def database_root(settings=None) -> Path:
    custom = getattr(settings, "database_path", "") if settings is not None else ""
    if custom and custom.strip():
        from . import library

        return library.checked_folder(custom, "manifest.json", DatabaseError, "database")
    return database.BUNDLED


def get_database(settings=None):
    """The scene's database (settings.database_path, else the bundled one); DatabaseError when unusable."""
    return database.get_database(database_root(settings))


def object_category(obj) -> str | None:
    """The object's category as set in the Object panel, else its "fcol_category" custom property, or None.

    The custom property is how scene generators and other add-ons tag objects.
    """
    for value in (obj.fcol.category, obj.get("fcol_category")):
        if isinstance(value, str) and value in roles.BY_NAME:
            return value
    return None


# --- checks ---------------------------------------------------------------------------

def check_colorizable(obj, category, image_object) -> None:
    """Raise ColorizerError saying why `obj` cannot be colorized as a `category` by `image_object`."""
    if obj is None:
        raise ColorizerError("No object to colorize: select a mesh object")
    if obj.type != "MESH":
        raise ColorizerError(f"{obj.name} is not a mesh")
    if obj.library is not None or obj.data.library is not None:
        raise ColorizerError(f"{obj.name} is linked from a library: make it local first")
    if obj.mode == "EDIT":
        raise ColorizerError(f"{obj.name} is in Edit Mode: go back to Object Mode first")
    if len(obj.data.polygons) == 0:
        raise ColorizerError(f"{obj.name} has no faces to colorize")
    problem = mesh.vertex_problem(obj.data)
    if problem:
        raise ColorizerError(f"{obj.name} has {problem}")
    if not category or category == NO_CATEGORY:
        raise ColorizerError(f"{obj.name} has no furniture category: set one in the Object panel or guess it")
    if category not in roles.BY_NAME:
        raise ColorizerError(f"{obj.name} has an unknown category {category!r}")
    if image_object is None:
        raise ColorizerError("No image object chosen: pick one in the gallery or type its id")
    if image_object.category != category:
        raise ColorizerError(
            f"Image object {image_object.id} is a {roles.BY_NAME[image_object.category].label.lower()}, but "
            f"{obj.name} is a {roles.BY_NAME[category].label.lower()}: pick a "
            f"{roles.BY_NAME[category].label.lower()} image")
    if not image_object.parts:
        raise ColorizerError(f"Image object {image_object.id} has no parts")
    if _has_roles(image_object):
        vocabulary = roles.BY_NAME[category].roles
        for k, part in enumerate(image_object.parts):
            if not any(r in vocabulary for r in part.roles):
                raise ColorizerError(f"Part {k + 1} of image object {image_object.id} names no role of a "
                                     f"{roles.BY_NAME[category].label.lower()} ({', '.join(part.roles)})")


def _has_roles(image_object) -> bool:
    """Render parts name their roles; photo parts have none and are matched to the model's roles."""
    return all(part.roles for part in image_object.parts)


# --- planning ---------------------------------------------------------------------------

@dataclass(frozen=True)
class ObjectPlan:
    object_name: str
    category: str
    image_object: object            # with the photo parts' matched roles filled in
    polygon_component: np.ndarray   # (P,) component of each polygon
    component_part: np.ndarray      # (C,) part of each component
    component_area: np.ndarray      # (C,)
    plans: list                     # core.part_swatches.PartPlan per part
    note: str                       # how the components were labelled
    fallback: bool                  # no classifier for the category: every component took its first role
    unusable: str | None            # why the classifier set could not be used (then fallback is True)
    confidence: float               # area-weighted mean of the components' confidence
    match_confidence: float | None  # photo objects: how sure the roles -> photo parts match is

    @property
    def polygon_part(self) -> np.ndarray:
        return self.component_part[self.polygon_component]


def plan_object(obj, category, image_object, *, library, randomize: bool = False, seed: int = 0,
                space: str = DEFAULT_SPACE, classifiers=None, written=None, designer_classes: bool = True) -> ObjectPlan:
    """Segment and plan one object; raises ColorizerError and changes nothing in the scene.

    `written`: the image object as it is to be written, when that is not `image_object` itself: the
    same image object resolved on this mesh (resolve_parts) and adapted toward a theme, so the same
    parts with other palettes. The segmentation and the photo match are `image_object`'s.
    `designer_classes`: a part's material class from the model's own materials where they say one
    (_with_designer_classes); Recommend plans without, since its theme adaptation (core/theme_adapt.py)
    decided by the image object's classes what of each part may follow the theme.
    """
    check_colorizable(obj, category, image_object)
    unusable = None
    if classifiers is None:
        try:
            classifiers = segment.get_classifiers()
        except core_segmentation.SegmentationError as exc:
            # Missing, corrupt or stale classifiers: the same fallback as a category without one.
            classifiers, unusable = core_segmentation.ClassifierSet({}, {}, {}), str(exc)
    fallback = unusable is not None or classifiers.for_category(category) is None
    match_confidence = None
    if _has_roles(image_object):
        seg, polygon_component = segment.segment_object(
            obj, category, parts=[p.roles for p in image_object.parts], classifiers=classifiers)
        component_part = np.asarray(seg.component_part, dtype=np.int64)
        resolved = image_object
    else:
        seg, polygon_component = segment.segment_object(obj, category, classifiers=classifiers)
        resolved, role_part, match_confidence = _photo_match(obj, seg, image_object)
        # A role hidden from role_stats (components without area) goes with the photo's largest part.
        largest = int(np.argmax([p.area for p in image_object.parts]))
        component_part = np.array([role_part.get(seg.roles[r], largest) for r in seg.component_role], dtype=np.int64)
    if written is not None:
        resolved = _with_palettes_of(resolved, written)
    if designer_classes:
        resolved = _with_designer_classes(resolved, seg, component_part)
    if resolved.id.startswith(USER_PHOTO):
        plans = photo_plans(resolved, library, randomize=randomize, seed=seed, space=space)
    else:
        plans = _part_plans(resolved, library, randomize=randomize, seed=seed, space=space)
    note = seg.note
    if unusable:
        note = f"segmentation classifiers unusable ({unusable}): every component is {seg.roles[0]}"
    area = np.asarray(seg.component_area, dtype=np.float64)
    confidence = float(np.average(seg.confidence, weights=area)) if area.sum() > 0 else float(np.mean(seg.confidence))
    plan = ObjectPlan(obj.name, category, resolved, np.asarray(polygon_component, dtype=np.int64), component_part,
                      area, plans, note, fallback, unusable, confidence, match_confidence)
    return _without_empty_parts(plan)


def _with_designer_classes(image_object, seg, component_part):
    """The image object with each part's material class the model's own materials say, where they say one
    for nearly all of the part (core/evidence.part_classes): a real oak frame is wood, never painted."""
    if seg.evidence is None:
        return image_object
    classes = model_evidence.part_classes(seg.evidence, component_part, seg.component_area, len(image_object.parts))
    if not any(classes):
        return image_object
    return replace(image_object, parts=tuple(replace(p, material_category=c) if c else p
                                             for p, c in zip(image_object.parts, classes)))


def _with_palettes_of(resolved, written):
    """`resolved` with the palettes of `written`, which must be the same image object with the same parts."""
    if (written.id != resolved.id or len(written.parts) != len(resolved.parts)
            or any(a.roles != b.roles for a, b in zip(written.parts, resolved.parts))):
        raise ColorizerError(f"The adapted image object {written.id} does not have the parts of {resolved.id}: "
                             "recommend again")
    return replace(resolved, palette=written.palette,
                   parts=tuple(replace(p, palette=w.palette) for p, w in zip(resolved.parts, written.parts)))


def resolve_parts(obj, category, image_objects, *, classifiers=None) -> list:
    """The image objects as they colour this mesh: a photo image object's parts (no roles) with the roles
    the photo match gives them on the mesh, so their materials, and so what of them a theme may recolour,
    are known (core/theme_adapt.layout); a render image object as it is. Changes nothing in the scene."""
    image_objects = list(image_objects)
    ids = tuple(id(o) for o in image_objects)
    photos = _photos_among(image_objects, ids)
    if not photos:
        return image_objects
    check_colorizable(obj, category, photos[0])  # the object's checks; each photo's own are below, once
    if classifiers is None:
        try:
            classifiers = segment.get_classifiers()
        except core_segmentation.SegmentationError:
            classifiers = core_segmentation.ClassifierSet({}, {}, {})  # as plan_object falls back
    seg, _ = segment.segment_object(obj, category, classifiers=classifiers)
    # A recommendation resolves a node's states several times (the MRF, the ranking, the write): the same
    # segmentation and the same image objects give the same list, kept with them so their ids are theirs.
    key = (id(seg), category, ids)
    found = _resolved_memo.get(key)
    if found is not None and found[0] is seg and all(a is b for a, b in zip(found[1], image_objects)):
        return list(found[2])
    for o in photos[1:]:
        check_colorizable(obj, category, o)
    vertices, triangles, _ = segment.triangles_of(obj)
    stats = _role_stats(vertices, triangles, seg)  # once for all the photos
    _recall_photo_matches(seg, stats, photos)
    resolved = [o if _has_roles(o) else _photo_match(obj, seg, o, stats)[0] for o in image_objects]
    _resolved_memo[key] = (seg, tuple(image_objects), tuple(resolved))
    while len(_resolved_memo) > RESOLVED_CAPACITY:
        _resolved_memo.popitem(last=False)
    return resolved


RESOLVED_CAPACITY = 64
_resolved_memo: OrderedDict = OrderedDict()
_photos_memo: OrderedDict = OrderedDict()


def _photos_among(image_objects, ids) -> list:
    """The photo image objects (parts without roles) among these, remembered per list of objects (`ids`,
    the objects kept in the entry so the ids are theirs): a recommendation asks for a category's some 300
    states once per node and step."""
    found = _photos_memo.get(ids)
    if found is None or not all(a is b for a, b in zip(found[0], image_objects)):
        found = _photos_memo[ids] = (tuple(image_objects), [o for o in image_objects if not _has_roles(o)])
        while len(_photos_memo) > RESOLVED_CAPACITY:
            _photos_memo.popitem(last=False)
    return found[1]


def _photo_match_inputs(image_object) -> list:
    """What match_photo_parts reads of an image object's parts."""
    return [{"area": p.area, "centroid_y": p.centroid_y, "extent_y": p.extent_y,
             "material_category": p.material_category} for p in image_object.parts]


def _with_roles(image_object, part_roles):
    """The photo image object with these roles on its parts: one object per image object and roles, so the
    copies of a model in a room (their own segmentations, one match) resolve to the very same objects, and
    what is remembered of them (theme_adapt's layouts and batches, their adapted palettes) is shared."""
    part_roles = tuple(tuple(r) for r in part_roles)
    key = (id(image_object), part_roles)
    found = _with_roles_memo.get(key)
    if found is not None and found[0] is image_object:  # kept in the entry: its id is not another's
        _with_roles_memo.move_to_end(key)
        return found[1]
    resolved = replace(image_object, parts=tuple(replace(p, roles=part_roles[k])
                                                 for k, p in enumerate(image_object.parts)))
    _with_roles_memo[key] = (image_object, resolved)
    while len(_with_roles_memo) > PHOTO_MATCH_CAPACITY:
        _with_roles_memo.popitem(last=False)
    return resolved


def _remember_photo_match(seg, image_object, part_roles, confidence: float) -> tuple:
    role_part = {role: k for k, roles_k in enumerate(part_roles) for role in roles_k}
    resolved = _with_roles(image_object, part_roles)
    result = (resolved, role_part, float(confidence))
    _photo_match_memo[(id(seg), image_object.id)] = (seg, image_object, result)
    while len(_photo_match_memo) > PHOTO_MATCH_CAPACITY:
        _photo_match_memo.popitem(last=False)
    return result


def _recall_photo_matches(seg, stats, photos) -> None:
    """The photo matches of these photos on this mesh into the memo: from disk when an earlier session
    matched them (bridge/kept.py), else computed and kept there."""
    def remembered(o):
        found = _photo_match_memo.get((id(seg), o.id))
        return found is not None and found[0] is seg and found[1] is o

    if all(remembered(o) for o in photos):
        return
    key = kept.photo_matches_key(stats, photos, _photo_match_inputs)
    found = kept.store(kept.PHOTO_MATCHES).get(key)
    matches = kept.photo_matches_of(found, photos) if found is not None else None
    if matches is not None:
        for o, (part_roles, confidence) in zip(photos, matches):
            _remember_photo_match(seg, o, part_roles, confidence)
        return
    results = [_photo_match(None, seg, o, stats) for o in photos]
    kept.store(kept.PHOTO_MATCHES).put(key, kept.photo_matches_arrays(
        [(tuple(p.roles for p in resolved.parts), confidence) for resolved, _, confidence in results]))


PHOTO_MATCH_CAPACITY = 4096
_photo_match_memo: OrderedDict = OrderedDict()
_with_roles_memo: OrderedDict = OrderedDict()


def _photo_match(obj, seg, image_object, stats=None) -> tuple:
    """(image object with its photo parts' matched roles, role -> part, match confidence) on this segmentation
    (stats: its _role_stats, when the caller has them).

    Remembered per segmentation (the shared, unchanging result of segment.segment_object, kept in the entry
    so its id cannot be another's) and image object: a recommendation resolves every photo state of a node.
    """
    key = (id(seg), image_object.id)
    found = _photo_match_memo.get(key)
    if found is not None and found[0] is seg and found[1] is image_object:
        _photo_match_memo.move_to_end(key)
        return found[2]
    if stats is None:
        vertices, triangles, _ = segment.triangles_of(obj)
        stats = _role_stats(vertices, triangles, seg)
    match = photo_match.match_photo_parts(_photo_match_inputs(image_object), stats)
    return _remember_photo_match(seg, image_object, match.parts, match.confidence)


PART_PLANS_CAPACITY = 256
_part_plans_memo: OrderedDict = OrderedDict()


def _part_plans(image_object, library, *, randomize: bool, seed: int, space: str) -> list:
    """part_swatches.plan_parts, remembered by what it reads: the library, the options and every part's roles,
    material category and palette colours. The chairs of a room take one image object, adapted alike: they
    share its plans instead of ranking some 20 recoloured swatches per part each. The plans are frozen."""
    key = (id(library), bool(randomize), int(seed), space,
           tuple((tuple(p.roles), p.material_category, np.asarray(p.palette.colors, dtype=np.float64).tobytes())
                 for p in image_object.parts))
    found = _part_plans_memo.get(key)
    if found is not None and found[0] is library:  # the library is kept in the entry: its id is not another's
        _part_plans_memo.move_to_end(key)
        return list(found[1])
    plans = part_swatches.plan_parts(image_object, library, randomize=randomize, seed=seed, space=space)
    _part_plans_memo[key] = (library, tuple(plans))
    while len(_part_plans_memo) > PART_PLANS_CAPACITY:
        _part_plans_memo.popitem(last=False)
    return list(plans)


# plan_parts ranks a part's M nearest library swatches by the palettes they are written with. For the
# user's own photo the pool is wider: its colours come from a real surface under real light, often far
# from every swatch's own colour (a white lacquer, a black metal), so the M nearest library colours are
# an arbitrary few of the textures that could take it; what tells them apart is how much light and
# dark detail they keep around the colour (a white plastic seat is smooth, most fabrics are not). The
# written palettes of this many nearest library swatches are compared, the best M kept.
PHOTO_CANDIDATES = 48
USER_PHOTO = "photo:"  # the id prefix of image objects from the user's photo (core/photo_parts.py)


def photo_plans(image_object, library, *, randomize: bool = False, seed: int = 0,
                space: str = DEFAULT_SPACE) -> list:
    """part_swatches.plan_parts for the user's photo's parts, from PHOTO_CANDIDATES candidates (see above)."""
    from ..core.textures import TOP_M, choose

    plans = part_swatches.plan_parts(image_object, library, seed=seed, space=space, m=PHOTO_CANDIDATES)
    out = []
    for k, p in enumerate(plans):
        ranked = tuple(sorted(p.matches, key=lambda m: m.distance))[:TOP_M]
        chosen = 0
        if ranked and randomize:  # as plan_parts picks among its alternatives
            pick = choose(list(ranked), randomize=True, seed=seed * 1009 + k)
            chosen = next(i for i, m in enumerate(ranked) if m is pick)
        out.append(replace(p, matches=ranked, chosen=chosen))
    return out


def _without_empty_parts(plan: ObjectPlan) -> ObjectPlan:
    """Drop the parts no polygon falls in: they would get a slot and a material nobody sees."""
    used = np.unique(plan.polygon_part)
    if len(used) == len(plan.plans):
        return plan
    new_index = np.full(len(plan.plans), -1, dtype=np.int64)
    new_index[used] = np.arange(len(used))
    component_part = new_index[plan.component_part]
    # Components without polygons keep a valid part index (they show nowhere).
    component_part[component_part < 0] = 0
    return replace(plan, component_part=component_part, plans=[plan.plans[k] for k in used])


_role_stats_memo: dict = {}


def _role_stats(vertices, triangles, seg) -> list:
    """photo_match.role_stats, remembered per mesh and labelling: its visibility sampling costs ~70 ms.
    Kept on disk too (bridge/kept.py): a later session's first Recommend reads it."""
    mesh_key = core_segmentation.mesh_key(vertices, triangles)
    key = (mesh_key, seg.component_role.tobytes())
    if key not in _role_stats_memo:
        if len(_role_stats_memo) >= 64:
            _role_stats_memo.pop(next(iter(_role_stats_memo)))
        disk_key = kept.role_stats_key(mesh_key, seg)
        found = kept.store(kept.ROLE_STATS).get(disk_key)
        stats = kept.role_stats_of(found) if found is not None else None
        if stats is None:
            stats = photo_match.role_stats(vertices, triangles, seg.tri_component, seg.component_role, seg.roles)
            kept.store(kept.ROLE_STATS).put(disk_key, kept.role_stats_arrays(stats))
        _role_stats_memo[key] = stats
    return _role_stats_memo[key]


# --- writing ------------------------------------------------------------------------------

def part_material(plan):
    """The material of one part plan: its chosen swatch, or a flat colour when the library has none."""
    if plan.match is not None:
        return materials.swatch_material(plan.match.swatch)
    return materials.flat_material(plan.material_category, plan.flat_color)


def write_plan(obj, plan: ObjectPlan) -> dict:
    """One material slot per part, polygon -> its component's part, and the record. Returns the report."""
    part_materials = [part_material(p) for p in plan.plans]
    how = materials.assign_parts(obj, plan.polygon_part, part_materials)
    _record(obj, plan)
    return {**colorization_report(obj, plan), "uv_mapping": how}


def colorize_object(obj, category, image_object, *, library, randomize: bool = False, seed: int = 0,
                    space: str = DEFAULT_SPACE, classifiers=None) -> dict:
    """Colorize one object by one image object; returns a JSON-able report (see colorization_report)."""
    plan = plan_object(obj, category, image_object, library=library, randomize=randomize, seed=seed, space=space,
                       classifiers=classifiers)
    report = write_plan(obj, plan)
    materials.purge_unused_swatch_materials()
    return report


def _record(obj, plan: ObjectPlan) -> None:
    state = obj.fcol
    state.slots.clear()
    for part in plan.plans:
        slot = state.slots.add()
        slot.category = part.material_category
        slot.is_part = True
        slot.roles = "+".join(part.roles)
        slot.part_index = part.index
        slot.reference = " ".join(to_hex(c) for c in part.reference)
        slot.chosen = part.chosen
        slot.swatch_id = part.match.swatch.id if part.match else ""
        slot.distance = part.match.distance if part.match else 0.0
        for alternative in part.matches:
            item = slot.alternatives.add()
            item.swatch_id = alternative.swatch.id
            item.distance = alternative.distance
    with modes.object_mode([obj]):  # an attribute written in Edit Mode is lost when it ends
        mesh.write_colorized_components(obj.data, plan.polygon_component)
    record_components(obj, plan.polygon_component)
    state.colorized_by = plan.image_object.id
    state.colorize_note = plan.note
    state.colorize_fallback = plan.fallback
    state.colorize_confidence = min(max(plan.confidence, 0.0), 1.0)
    state.photo_match_confidence = -1.0 if plan.match_confidence is None else plan.match_confidence
    state.colorized_polygons = len(obj.data.polygons)


def record_components(obj, polygon_component) -> np.ndarray:
    """Each part's slot lists its components, read off the polygons' material indices. Returns component -> part."""
    indices = mesh.material_indices(obj.data)
    polygon_component = np.asarray(polygon_component, dtype=np.int64)
    n = int(polygon_component.max()) + 1 if len(polygon_component) else 0
    component_part = np.full(n, -1, dtype=np.int64)
    component_part[polygon_component] = indices  # a component's polygons share one part
    slots = obj.fcol.slots
    for slot in slots:
        slot.components.clear()
    for component, part in enumerate(component_part):
        if 0 <= part < len(slots):
            slots[int(part)].components.add().index = component
    return component_part


def colorization_report(obj, plan: ObjectPlan | None = None) -> dict:
    """What the object's colorization is now, JSON-able: per part its reference, swatch and alternatives."""
    state = obj.fcol
    if not state.colorization_active():
        raise ColorizerError(f"{obj.name} is not colorized by an image")
    parts = []
    for index, slot in enumerate(state.slots):
        material = obj.material_slots[index].material if index < len(obj.material_slots) else None
        parts.append({
            "index": slot.part_index,
            "roles": slot.roles.split("+") if slot.roles else [],
            "material_category": slot.category,
            "reference_palette": slot.reference.split(),
            "swatch": slot.swatch_id or None,
            "flat_color": None if slot.swatch_id else slot.reference.split()[0],
            "distance": float(slot.distance) if slot.swatch_id else None,
            "chosen": int(slot.chosen),
            "alternatives": [{"swatch": a.swatch_id, "distance": float(a.distance)} for a in slot.alternatives],
            "components": len(slot.components),
            "material": material.name if material else None,
        })
    report = {
        "object": obj.name,
        "category": state.category,
        "image_object": state.colorized_by,
        "note": state.colorize_note,
        "fallback": bool(state.colorize_fallback),
        "confidence": float(state.colorize_confidence),
        "components": sum(p["components"] for p in parts),
        "parts": parts,
    }
    if plan is not None:
        report["image_source"] = plan.image_object.source
        report["photo_match_confidence"] = plan.match_confidence
        area = plan.component_area
        total = float(area.sum()) or 1.0
        for slot_index, part in enumerate(parts):
            part["area_share"] = float(area[plan.component_part == slot_index].sum() / total)
    return report


# --- following the record: alternatives and hand corrections ----------------------------

def check_colorized(obj) -> None:
    if obj is None or obj.type != "MESH":
        raise ColorizerError("Select the colorized mesh object (make it active)")
    if not obj.fcol.colorization_active():
        raise ColorizerError(f"{obj.name} is not colorized by an image: colorize it first")


def check_pick(obj, part: int, choice: int, library):
    """The swatch alternative `choice` of part `part`, after checking both exist; raises ColorizerError."""
    check_colorized(obj)
    slots = obj.fcol.slots
    if not 0 <= part < len(slots):
        raise ColorizerError(f"{obj.name} has parts 1-{len(slots)}, not {part + 1}")
    slot = slots[part]
    if not slot.alternatives:
        raise ColorizerError(f"Part {part + 1} of {obj.name} ({slot.roles}) has a flat colour: the library has no "
                             f"{slot.category} swatches to choose from")
    if not 0 <= choice < len(slot.alternatives):
        raise ColorizerError(f"Part {part + 1} has {len(slot.alternatives)} alternatives, not {choice + 1}")
    swatch_id = slot.alternatives[choice].swatch_id
    swatch = library.by_id.get(swatch_id)
    if swatch is None:
        raise ColorizerError(f"Swatch {swatch_id} is no longer in the texture library: colorize again")
    # Written as the plan wrote it: recoloured to the part's colour (a natural swatch: its bounded shift).
    reference = np.array([parse_hex(c) for c in slot.reference.split()])
    return part_swatches.written_swatch(library, swatch, reference)


def write_pick(obj, part: int, choice: int, swatch) -> None:
    """Put alternative `choice` on part `part` only: its one slot's material."""
    material = materials.swatch_material(swatch)
    materials.assign_slot(obj, part, material)
    slot = obj.fcol.slots[part]
    slot.chosen = choice
    slot.swatch_id = swatch.id
    slot.distance = slot.alternatives[choice].distance


def check_move(obj, selected: np.ndarray, part: int) -> None:
    check_colorized(obj)
    slots = obj.fcol.slots
    if not 0 <= part < len(slots):
        raise ColorizerError(f"{obj.name} has parts 1-{len(slots)}, not {part + 1}")
    if len(obj.data.polygons) != obj.fcol.colorized_polygons:
        raise ColorizerError(f"{obj.name}'s mesh changed since it was colorized: colorize it again first")
    if not np.asarray(selected, dtype=bool).any():
        raise ColorizerError("No faces selected: select faces of the components to move")


def move_components(obj, selected: np.ndarray, part: int) -> tuple[np.ndarray, np.ndarray]:
    """Give the selected faces' whole components (the pieces the colorization labelled) to `part`. Returns
    (moved polygons mask, their components)."""
    polygon_component = mesh.colorized_components(obj)
    chosen = np.unique(polygon_component[np.asarray(selected, dtype=bool)])
    moved = np.isin(polygon_component, chosen)
    mesh_data = obj.data
    indices = np.empty(len(mesh_data.polygons), dtype=np.int32)
    mesh_data.polygons.foreach_get("material_index", indices)
    indices[moved] = part
    mesh_data.polygons.foreach_set("material_index", indices)
    mesh_data.update()
    record_components(obj, polygon_component)
    return moved, chosen
