"""Colorize by image, per-part alternatives, hand corrections and scene by example, on the real sample room."""

import json
from pathlib import Path

import numpy as np
import pytest

bpy = pytest.importorskip("bpy")
import bmesh  # noqa: E402  (ships with bpy)

from furniture_colorizer.bridge import (  # noqa: E402
    colorization, library, materials, mesh, previews, scene_builder, segment)
from furniture_colorizer.core import evidence as core_evidence  # noqa: E402
from furniture_colorizer.core import materials as materials_core  # noqa: E402
from furniture_colorizer.core import palette, part_swatches, recolour  # noqa: E402
from furniture_colorizer.core import materials as core_materials  # noqa: E402
from furniture_colorizer.core import roles  # noqa: E402
from furniture_colorizer.core import segmentation as core_segmentation  # noqa: E402
from furniture_colorizer.core.errors import ColorizerError  # noqa: E402

pytestmark = pytest.mark.blender

ROOM = Path(__file__).resolve().parents[1] / "samples" / "room" / "room.json"
ROOM_CATEGORIES = {"sofa", "armchair", "rug", "coffee_table", "side_table", "lamp", "bookcase", "floor", "wall"}


@pytest.fixture
def room(empty_scene):
    objects = scene_builder.build_room(ROOM)
    for obj in bpy.context.view_layer.objects:
        obj.select_set(obj in objects)
    bpy.context.view_layer.objects.active = objects[0]
    assert bpy.ops.fcol.guess_object_categories() == {"FINISHED"}
    return {obj.name: obj for obj in objects}


def _only(obj):
    for other in bpy.context.view_layer.objects:
        other.select_set(other is obj)
    bpy.context.view_layer.objects.active = obj
    return obj


@pytest.fixture
def sofa(room):
    return _only(room["Sofa"])


def _db():
    return colorization.get_database()


def _lib():
    return library.get_library()


def _sofa_image(exclude=()):
    """A render sofa image object with two or more parts, all of categories the library has swatches of."""
    have = _lib().categories()
    for io in sorted(_db().of_category("sofa", "render"), key=lambda o: o.id):
        if len(io.parts) >= 2 and io.id not in exclude and all(
                part_swatches.part_material(p) in have for p in io.parts):
            return io
    pytest.fail("the database has no render sofa with two or more parts")


def _scene_record():
    """A scene record sharing two or more categories with the sample room (not all of them: the rest stay)."""
    database = _db()
    for record in sorted(database.scene_records.values(), key=lambda r: r.id):
        if len({database.image_objects[i].category for i in record.objects} & ROOM_CATEGORIES) >= 2:
            return record
    pytest.fail("the database has no scene record sharing two categories with the sample room")


def _slot_state(objects):
    state = {}
    for obj in objects:
        indices = np.empty(len(obj.data.polygons), dtype=np.int32)
        obj.data.polygons.foreach_get("material_index", indices)
        state[obj.name] = ([s.material.name if s.material else None for s in obj.material_slots],
                           [s.link for s in obj.material_slots], indices.tolist(),
                           [layer.name for layer in obj.data.uv_layers],
                           sorted(a.name for a in obj.data.attributes))
    return state


def _scene_state():
    return (sorted(m.name for m in bpy.data.materials), sorted(i.name for i in bpy.data.images),
            _slot_state([o for o in bpy.data.objects if o.type == "MESH"]))


def _material_indices(obj):
    indices = np.empty(len(obj.data.polygons), dtype=np.int32)
    obj.data.polygons.foreach_get("material_index", indices)
    return indices


def _polygon_materials(obj):
    names = [s.material.name if s.material else None for s in obj.material_slots]
    return [names[i] for i in _material_indices(obj)]


def _expected_segmentation(obj, category, image_object):
    """The component -> part map the paper's segmentation gives, computed here independently of the writer,
    and each part's material class where the model's own materials say one (core/evidence.part_classes)."""
    try:
        classifiers = segment.get_classifiers()
    except core_segmentation.SegmentationError:
        classifiers = core_segmentation.ClassifierSet({}, {}, {})  # the documented fallback
    seg, polygon_component = segment.segment_object(obj, category, parts=[p.roles for p in image_object.parts],
                                                    classifiers=classifiers)
    classes = [None] * len(image_object.parts)
    if seg.evidence is not None:
        classes = core_evidence.part_classes(seg.evidence, seg.component_part, seg.component_area, len(classes))
    return seg.component_part, polygon_component, classes


def test_colorize_by_image_gives_each_part_its_nearest_swatch(sofa):
    io = _sofa_image()
    before = _slot_state([sofa])
    assert bpy.ops.fcol.colorize_by_image(image_object=io.id) == {"FINISHED"}
    lib = _lib()
    state = sofa.fcol
    assert state.colorized_by == io.id and state.colorization_active()
    component_part, polygon_component, classes = _expected_segmentation(sofa, "sofa", io)
    assert "fabric" in classes  # the sofa's own "Fabric" material
    # One slot per part that some face falls in, in the image object's order.
    used = np.unique(component_part[polygon_component])
    assert [s.part_index for s in state.slots] == used.tolist()
    assert len(sofa.material_slots) == len(state.slots) <= len(io.parts)
    slot_of_part = {int(p): k for k, p in enumerate(used)}
    component_part = np.array([slot_of_part.get(int(p), 0) for p in component_part])

    # Every polygon wears the material of its component's part, as the segmentation labels them.
    np.testing.assert_array_equal(mesh.polygon_components(sofa), polygon_component)
    np.testing.assert_array_equal(_material_indices(sofa), component_part[polygon_component])
    # Components of one part share one material, and the record lists them.
    for index, slot in enumerate(state.slots):
        recorded = sorted(c.index for c in slot.components)
        assert recorded == np.flatnonzero(component_part == index).tolist()
    assert sum(len(s.components) for s in state.slots) == len(component_part)

    for index, slot in enumerate(state.slots):
        part = io.parts[slot.part_index]
        category = classes[slot.part_index] or part_swatches.part_material(part)
        material = sofa.material_slots[index].material
        assert slot.roles == "+".join(part.roles) and slot.category == category
        assert material[materials.SWATCH_ID] == slot.swatch_id
        swatch = lib.by_id[slot.swatch_id]
        assert swatch.category == category
        # Randomize off: the library's M nearest by equation 2, ranked by the distance of their palettes
        # as written (recoloured for the part), the nearest so written chosen.
        space = bpy.context.scene.fcol.color_space
        nearest = lib.top_matches(part.palette.colors, category, space=space)
        written = part_swatches.written_matches(lib, nearest, part.palette.colors,
                                                recolour.target_colour(part.palette.colors), space)
        assert slot.swatch_id == written[0].swatch.id and slot.chosen == 0
        assert [a.swatch_id for a in slot.alternatives] == [m.swatch.id for m in written]
        assert {a.swatch_id for a in slot.alternatives} == {m.swatch.id for m in nearest}
        distances = [a.distance for a in slot.alternatives]
        assert distances == pytest.approx([m.distance for m in written], rel=1e-5) and distances == sorted(distances)
        assert slot.distance == pytest.approx(written[0].distance, rel=1e-5)
        if materials_core.category(category).recolourable:
            assert material[materials.TINT] == palette.to_hex(recolour.target_colour(part.palette.colors))
            assert all(w.distance <= w.raw_distance + 1e-6 for w in written)
        image = next(n.image for n in material.node_tree.nodes if n.type == "TEX_IMAGE")
        assert Path(bpy.path.abspath(image.filepath)).is_file()

    # A second run adds no datablocks.
    counts = (len(bpy.data.materials), len(bpy.data.images))
    first = _slot_state([sofa])
    assert bpy.ops.fcol.colorize_by_image(image_object=io.id) == {"FINISHED"}
    assert (len(bpy.data.materials), len(bpy.data.images)) == counts
    assert _slot_state([sofa]) == first
    # Another image replaces the materials instead of piling them up.
    assert bpy.ops.fcol.colorize_by_image(image_object=_sofa_image(exclude={io.id}).id) == {"FINISHED"}
    used = {s.material.name for o in bpy.data.objects if o.type == "MESH" for s in o.material_slots if s.material}
    assert {m.name for m in bpy.data.materials if materials.MATERIAL_KEY in m} <= used

    # Restore gives back exactly the original slots, materials, indices, UV layers and attributes.
    assert bpy.ops.fcol.restore_originals() == {"FINISHED"}
    assert _slot_state([sofa]) == before
    assert not [m for m in bpy.data.materials if materials.MATERIAL_KEY in m]
    assert state.colorized_by == "" and not state.colorization_active() and len(state.slots) == 0


def test_report_is_json_and_says_what_was_done(sofa):
    io = _sofa_image()
    report = colorization.colorize_object(sofa, "sofa", io, library=_lib())
    json.dumps(report)
    assert report["image_object"] == io.id and report["image_source"] == "render"
    assert report["components"] == len(np.unique(mesh.polygon_components(sofa)))
    assert 0.0 <= report["confidence"] <= 1.0 and report["note"]
    assert [p["roles"] for p in report["parts"]] == [list(io.parts[p["index"]].roles) for p in report["parts"]]
    assert sum(p["area_share"] for p in report["parts"]) == pytest.approx(1.0)
    for part, slot in zip(report["parts"], sofa.fcol.slots):
        assert part["swatch"] == slot.swatch_id == part["alternatives"][0]["swatch"]
        assert len(part["alternatives"]) == 10 and len(part["reference_palette"]) == 5
    assert colorization.colorization_report(sofa)["parts"][0]["swatch"] == report["parts"][0]["swatch"]


def test_randomize_is_seeded(sofa):
    io = _sofa_image()
    settings = bpy.context.scene.fcol
    settings.randomize = True

    def swatches(seed):
        settings.seed = seed
        assert bpy.ops.fcol.colorize_by_image(image_object=io.id) == {"FINISHED"}
        return [s.swatch_id for s in sofa.fcol.slots]

    first = swatches(3)
    assert swatches(3) == first
    assert any(swatches(seed) != first for seed in (4, 5, 6, 7))
    for slot in sofa.fcol.slots:  # a random pick is still one of the part's top M
        assert slot.swatch_id == slot.alternatives[slot.chosen].swatch_id


def test_pick_part_swatch_changes_only_that_part(sofa):
    assert bpy.ops.fcol.colorize_by_image(image_object=_sofa_image().id) == {"FINISHED"}
    indices = _material_indices(sofa)
    part = int(np.bincount(indices).argmax())  # a part that has polygons
    others = indices != part
    before = _polygon_materials(sofa)
    slots_before = [s.material for s in sofa.material_slots]
    tint_before = sofa.material_slots[part].material.get(materials.TINT)
    assert bpy.ops.fcol.pick_part_swatch(part=part, choice=3) == {"FINISHED"}
    slot = sofa.fcol.slots[part]
    if core_materials.category(slot.category).recolourable:
        # Another swatch of a recolourable part keeps the part's colour, with that swatch's texture.
        assert tint_before and sofa.material_slots[part].material.get(materials.TINT) == tint_before
    after = _polygon_materials(sofa)
    assert slot.chosen == 3 and slot.swatch_id == slot.alternatives[3].swatch_id
    assert sofa.material_slots[part].material[materials.SWATCH_ID] == slot.swatch_id
    assert all(after[i] != before[i] for i in np.flatnonzero(~others))
    assert [after[i] for i in np.flatnonzero(others)] == [before[i] for i in np.flatnonzero(others)]
    assert [s.material for k, s in enumerate(sofa.material_slots) if k != part] == \
        [m for k, m in enumerate(slots_before) if k != part]
    np.testing.assert_array_equal(_material_indices(sofa), indices)
    # Stepping goes on from the current choice and wraps round.
    assert bpy.ops.fcol.pick_part_swatch(part=part, step=-4) == {"FINISHED"}
    assert slot.chosen == len(slot.alternatives) - 1
    with pytest.raises(RuntimeError, match="alternatives, not 11"):
        bpy.ops.fcol.pick_part_swatch(part=part, choice=10)


def test_assign_part_moves_whole_components_in_edit_mode(sofa):
    assert bpy.ops.fcol.colorize_by_image(image_object=_sofa_image().id) == {"FINISHED"}
    components = mesh.polygon_components(sofa)
    indices = _material_indices(sofa)
    sizes = np.bincount(components)
    component = int(np.flatnonzero(sizes > 1)[0])  # a component of several faces
    source = int(indices[components == component][0])
    target = (source + 1) % len(sofa.fcol.slots)
    face = int(np.flatnonzero(components == component)[0])

    bpy.ops.object.mode_set(mode="EDIT")
    bpy.ops.mesh.select_all(action="DESELECT")
    edit = bmesh.from_edit_mesh(sofa.data)
    edit.faces.ensure_lookup_table()
    edit.faces[face].select_set(True)
    bmesh.update_edit_mesh(sofa.data)
    assert bpy.ops.fcol.assign_part(part=target) == {"FINISHED"}
    assert sofa.mode == "EDIT"
    bpy.ops.object.mode_set(mode="OBJECT")

    after = _material_indices(sofa)
    moved = components == component
    assert (after[moved] == target).all()
    np.testing.assert_array_equal(after[~moved], indices[~moved])
    selected = np.zeros(len(sofa.data.polygons), dtype=bool)
    sofa.data.polygons.foreach_get("select", selected)
    np.testing.assert_array_equal(selected, moved)  # the selection grew to the whole component
    assert component in {c.index for c in sofa.fcol.slots[target].components}
    assert component not in {c.index for c in sofa.fcol.slots[source].components}

    bpy.ops.object.mode_set(mode="EDIT")
    bpy.ops.mesh.select_all(action="DESELECT")
    with pytest.raises(RuntimeError, match="No faces selected"):
        bpy.ops.fcol.assign_part(part=source)
    assert sofa.mode == "EDIT"
    bpy.ops.object.mode_set(mode="OBJECT")
    np.testing.assert_array_equal(_material_indices(sofa), after)


def test_scene_by_example_follows_counterparts_and_names_the_rest(room, capfd):
    database = _db()
    record = _scene_record()
    references = [database.image_objects[i] for i in record.objects]
    present = {r.category for r in references}
    followers = {name for name, obj in room.items() if obj.fcol.category in present}
    assert len(followers) >= 2
    others = [obj for name, obj in room.items() if name not in followers]
    before = _slot_state(others)
    capfd.readouterr()
    assert bpy.ops.fcol.scene_by_example(record=record.id) == {"FINISHED"}
    expected = part_swatches.counterparts(
        sorted((o.name, o.fcol.category) for o in room.values()), references)
    lib = _lib()
    for name in followers:
        obj, reference = room[name], expected[name]
        assert obj.fcol.colorized_by == reference.id and reference.category == obj.fcol.category
        assert 1 <= len(obj.material_slots) == len(obj.fcol.slots) <= len(reference.parts)
        for slot in obj.fcol.slots:
            if slot.swatch_id:  # the nearest swatch to the counterpart's part, as written
                assert lib.by_id[slot.swatch_id].category == slot.category
                part = reference.parts[slot.part_index]
                space = bpy.context.scene.fcol.color_space
                written = part_swatches.written_matches(
                    lib, lib.top_matches(part.palette.colors, slot.category, space=space), part.palette.colors,
                    recolour.target_colour(part.palette.colors), space)
                assert slot.swatch_id == written[0].swatch.id
    assert _slot_state(others) == before
    printed = capfd.readouterr()
    summary = bpy.context.scene.fcol.scene_summary
    for obj in others:
        assert obj.name in summary and obj.name in printed.out + printed.err
        assert obj.fcol.colorized_by == ""
    assert record.id in summary


def test_scene_by_example_without_any_counterpart_changes_nothing(room):
    database = _db()
    elsewhere = [r.id for r in database.scene_records.values()
                 if not {database.image_objects[i].category for i in r.objects} & ROOM_CATEGORIES]
    assert elsewhere, "the database has no scene record without any of the room's categories"
    chairs_only = sorted(elsewhere)[0]
    before = _scene_state()
    with pytest.raises(RuntimeError, match="No object of this scene has a counterpart"):
        bpy.ops.fcol.scene_by_example(record=chairs_only)
    assert _scene_state() == before


def test_photo_image_object_parts_get_the_models_roles(sofa):
    photo = next(o for o in sorted(_db().of_category("sofa", "photo"), key=lambda o: o.id) if len(o.parts) >= 2)
    report = colorization.colorize_object(sofa, "sofa", photo, library=_lib())
    assert report["image_source"] == "photo" and 0.0 <= report["photo_match_confidence"] <= 1.0
    seen = [role for part in report["parts"] for role in part["roles"]]
    assert len(seen) == len(set(seen)) >= 1  # each role present on the model goes to exactly one photo part
    assert sum(p["components"] for p in report["parts"]) == report["components"]
    np.testing.assert_array_equal(np.unique(_material_indices(sofa)),
                                  [k for k, p in enumerate(report["parts"]) if p["components"]])


def test_a_part_without_swatches_gets_a_flat_colour(room):
    bookcase = _only(room["Bookcase"])
    io = next(o for o in sorted(_db().of_category("bookcase", "render"), key=lambda o: o.id)
              if any(p.material_category == "glass" for p in o.parts))
    assert "glass" not in _lib().categories()
    assert bpy.ops.fcol.colorize_by_image(image_object=io.id) == {"FINISHED"}
    glass_part = next(k for k, p in enumerate(io.parts) if p.material_category == "glass")
    glass = next(k for k, s in enumerate(bookcase.fcol.slots) if s.part_index == glass_part)
    slot, material = bookcase.fcol.slots[glass], bookcase.material_slots[glass].material
    assert slot.swatch_id == "" and len(slot.alternatives) == 0
    assert material[materials.MATERIAL_KEY].startswith("flat-glass-")
    with pytest.raises(RuntimeError, match="flat colour"):
        bpy.ops.fcol.pick_part_swatch(part=glass, choice=0)


def test_no_classifier_falls_back_with_the_documented_note(sofa):
    io = _sofa_image()
    report = colorization.colorize_object(sofa, "sofa", io, library=_lib(),
                                      classifiers=core_segmentation.ClassifierSet({}, {}, {}))
    assert report["fallback"] and report["note"].startswith("no segmentation classifier for sofa")
    # Every component is the category's first role (a sofa's frame), so all go to the part holding it.
    holder = next((k for k, p in enumerate(io.parts) if "frame" in p.roles), 0)
    # Only the part holding every component has faces, so it is the one slot.
    assert set(_material_indices(sofa).tolist()) == {0} and len(sofa.material_slots) == 1
    assert sofa.fcol.slots[0].part_index == holder
    assert len(sofa.fcol.slots[0].components) == report["components"]
    assert sofa.fcol.colorize_fallback


# --- bad input: a clear message, and the scene is left as it was -------------------------

def _chair_image():
    return sorted(_db().of_category("chair", "render"), key=lambda o: o.id)[0]


def test_an_image_object_of_another_category(sofa):
    before = _scene_state()
    with pytest.raises(RuntimeError, match="is a chair, but Sofa is a sofa"):
        bpy.ops.fcol.colorize_by_image(image_object=_chair_image().id)
    assert _scene_state() == before
    with pytest.raises(ColorizerError, match="is a chair"):
        colorization.check_colorizable(sofa, "sofa", _chair_image())


def test_an_object_without_a_category(empty_scene):
    bpy.ops.mesh.primitive_cube_add()
    cube = bpy.context.active_object
    cube.data.materials.append(bpy.data.materials.new("Mine"))
    before = _scene_state()
    with pytest.raises(RuntimeError, match="Cube has no furniture category"):
        bpy.ops.fcol.colorize_by_image(image_object=_sofa_image().id)
    # Without a category the gallery has nothing to show, so nothing is chosen either.
    with pytest.raises(RuntimeError, match="No image object chosen"):
        bpy.ops.fcol.colorize_by_image()
    assert _scene_state() == before


def test_an_empty_mesh(empty_scene):
    obj = bpy.data.objects.new("Empty sofa", bpy.data.meshes.new("Empty sofa"))
    bpy.context.collection.objects.link(obj)
    obj.select_set(True)
    obj.fcol.category = "sofa"
    before = _scene_state()
    with pytest.raises(RuntimeError, match="mesh without faces"):
        bpy.ops.fcol.colorize_by_image(image_object=_sofa_image().id)
    with pytest.raises(ColorizerError, match="has no faces"):
        colorization.check_colorizable(obj, "sofa", _sofa_image())
    assert _scene_state() == before


def test_a_missing_database(sofa, tmp_path):
    settings = bpy.context.scene.fcol
    settings.database_path = str(tmp_path / "nowhere")
    before = _scene_state()
    try:
        with pytest.raises(RuntimeError, match="no database at"):
            bpy.ops.fcol.colorize_by_image(image_object=_sofa_image().id)
        with pytest.raises(RuntimeError, match="no database at"):
            bpy.ops.fcol.scene_by_example(record=_scene_record().id)
        assert previews.gallery_items(settings, bpy.context)[0][0] == "NONE"
    finally:
        settings.database_path = ""
    assert _scene_state() == before


def test_unknown_ids_and_no_choice(sofa):
    before = _scene_state()
    with pytest.raises(RuntimeError, match="no image object 'nope'"):
        bpy.ops.fcol.colorize_by_image(image_object="nope")
    with pytest.raises(RuntimeError, match="no scene record 'nope'"):
        bpy.ops.fcol.scene_by_example(record="nope")
    sofa.fcol.ignore = True
    with pytest.raises(RuntimeError, match="Sofa is set to be ignored"):
        bpy.ops.fcol.colorize_by_image(image_object=_sofa_image().id)
    with pytest.raises(RuntimeError, match="not colorized by an image"):
        bpy.ops.fcol.pick_part_swatch(part=0, choice=1)
    assert _scene_state() == before


# --- the gallery and the categories ---------------------------------------------------------

def test_gallery_shows_the_active_objects_category_and_sets_the_id(sofa, room):
    settings = bpy.context.scene.fcol
    items = previews.gallery_items(settings, bpy.context)
    ids = [item[0] for item in items]
    assert ids == sorted(o.id for o in _db().of_category("sofa"))
    assert previews.gallery_items(settings, bpy.context) is items  # the list Blender points into stays alive
    loaded = previews.loaded_thumbnails()
    assert loaded >= len(ids)
    previews.gallery_items(settings, bpy.context)
    assert previews.loaded_thumbnails() == loaded  # each thumbnail is loaded once
    settings.image_gallery = ids[5]
    assert settings.image_object_id == ids[5] and settings.image_gallery == ids[5]
    assert bpy.ops.fcol.colorize_by_image() == {"FINISHED"}
    assert sofa.fcol.colorized_by == ids[5]
    settings.gallery_source = "render"
    assert all(i.startswith("render-") for i, *_ in previews.gallery_items(settings, bpy.context))
    _only(room["Floor"])  # no floor image objects: one placeholder item
    assert [i[0] for i in previews.gallery_items(settings, bpy.context)] == ["NONE"]
    found = previews.search_image_objects(settings, bpy.context, ids[0][-12:])
    assert found and all(ids[0][-12:] in ident for ident, _ in found)
    records = previews.record_items(settings, bpy.context)
    record = _scene_record()
    settings.scene_record = record.id
    assert settings.scene_record_id == record.id and settings.scene_record == record.id
    label = next(item[1] for item in records if item[0] == record.id)
    for ident in record.objects:
        assert roles.BY_NAME[_db().image_objects[ident].category].label.lower() in label
    # Records sharing the most categories with the scene come first.
    shared = [len({_db().image_objects[i].category for i in _db().scene_records[item[0]].objects}
                  & {o.fcol.category for o in room.values()}) for item in records]
    assert shared == sorted(shared, reverse=True)


def test_guess_categories_from_tags_then_names(room):
    for obj in room.values():
        assert obj.fcol.category == obj["fcol_category"]
    for obj in room.values():
        del obj["fcol_category"]
        obj.fcol.category = "NONE"
    assert bpy.ops.fcol.guess_object_categories(overwrite=True) == {"FINISHED"}
    expected = {"Sofa": "sofa", "Armchair": "armchair", "Rug": "rug", "Coffee table": "coffee_table",
                "Side table": "side_table", "Lamp": "lamp", "Bookcase": "bookcase", "Floor": "floor",
                "Wall Back": "wall", "Wall Left": "wall", "Wall Right": "wall"}
    assert {name: obj.fcol.category for name, obj in room.items()} == expected


def test_guess_keeps_a_category_set_by_hand_unless_asked(room):
    sofa = room["Sofa"]
    sofa.fcol.category = "armchair"  # the user's choice
    assert sofa.fcol.category_by_user
    assert bpy.ops.fcol.guess_object_categories() == {"FINISHED"}
    assert sofa.fcol.category == "armchair"
    assert bpy.ops.fcol.guess_object_categories(overwrite=True) == {"FINISHED"}
    assert sofa.fcol.category == "sofa" and not sofa.fcol.category_by_user


def test_new_operators_are_undoable_and_colorize_needs_object_mode(sofa):
    for op in ("colorize_by_image", "scene_by_example", "pick_part_swatch", "assign_part",
               "guess_object_categories"):
        assert {"REGISTER", "UNDO"} <= set(getattr(bpy.types, f"FCOL_OT_{op}").bl_options), op
    assert not bpy.ops.fcol.assign_part.poll()
    bpy.ops.object.mode_set(mode="EDIT")
    assert not bpy.ops.fcol.colorize_by_image.poll() and not bpy.ops.fcol.scene_by_example.poll()
    bpy.ops.object.mode_set(mode="OBJECT")
