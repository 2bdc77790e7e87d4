"""The user changes the scene between two actions: swatch images and materials deleted, renamed or changed,
objects joined, separated, duplicated, modifiers applied, geometry edited, the file saved and reopened,
undo and redo, objects of a recommendation deleted or renamed before a sample is applied.

After each edit the next action either works and leaves a consistent scene (every face on a slot, every
swatch material showing its image through a map the mesh has), or is refused and changes nothing.
"""

import shutil
from pathlib import Path

import numpy as np
import pytest

bpy = pytest.importorskip("bpy")

from furniture_colorizer.bridge import materials, uv  # noqa: E402
from scene_state import ROOT, build_room, colorize_sofa, consistent, object_hashes, only, scene_state  # noqa: E402

pytestmark = pytest.mark.blender


@pytest.fixture
def room(empty_scene, tmp_path):
    """The sample room on a copy of the texture library (a test may change its files), the sofa colorized."""
    library = tmp_path / "textures"
    shutil.copytree(ROOT / "database" / "textures", library)
    bpy.context.scene.fcol.library_path = str(library)
    room = build_room()
    room["before"] = object_hashes(room["Sofa"])
    assert colorize_sofa() == {"FINISHED"}
    return room


def _swatch_nodes(obj):
    """The image node of each swatch material the object wears."""
    return [next(n for n in s.material.node_tree.nodes if n.type == "TEX_IMAGE") for s in obj.material_slots
            if s.material is not None and materials.SWATCH_ID in s.material]


def _first_swatch(obj):
    return next(s.material for s in obj.material_slots if s.material is not None and materials.SWATCH_ID in s.material)


def _file_of(image) -> Path:
    return Path(bpy.path.abspath(image.filepath))


# --- swatch images and materials -------------------------------------------------------------------

def _delete_image(sofa):
    bpy.data.images.remove(_swatch_nodes(sofa)[0].image)


def _unlink_image_node(sofa):
    tree = _first_swatch(sofa).node_tree
    tree.nodes.remove(next(n for n in tree.nodes if n.type == "TEX_IMAGE"))


def _point_image_elsewhere(sofa):
    nodes = _swatch_nodes(sofa)
    other = next(p for p in _file_of(nodes[0].image).parent.iterdir() if p != _file_of(nodes[0].image))
    nodes[0].image.filepath = str(other)


def _change_the_file(sofa):
    """The library's file of the sofa's first swatch replaced by another picture (an updated library)."""
    from PIL import Image

    path = _file_of(_swatch_nodes(sofa)[0].image)
    with Image.open(path) as picture:
        inverted = Image.eval(picture.convert("RGB"), lambda v: 255 - v)
    inverted.save(path, format=picture.format or "PNG")


def _delete_material(sofa):
    bpy.data.materials.remove(_first_swatch(sofa))


REBUILT = {"image deleted": _delete_image, "image node removed": _unlink_image_node,
           "image pointed at another file": _point_image_elsewhere, "swatch file changed on disk": _change_the_file,
           "material deleted": _delete_material}


@pytest.mark.parametrize("edit", list(REBUILT))
def test_a_spoiled_swatch_material_is_rebuilt_not_reused(room, edit):
    sofa = room["Sofa"]
    first = _first_swatch(sofa)
    key, path = first[materials.MATERIAL_KEY], _file_of(_swatch_nodes(sofa)[0].image)
    REBUILT[edit](sofa)
    assert colorize_sofa() == {"FINISHED"}
    assert consistent(sofa) == []
    rebuilt = next(s.material for s in sofa.material_slots if s.material.get(materials.MATERIAL_KEY) == key)
    node = next(n for n in rebuilt.node_tree.nodes if n.type == "TEX_IMAGE")
    assert _file_of(node.image) == path and node.image.size[0] > 0
    assert rebuilt[materials.IMAGE_STAMP] == materials._file_stamp(path)
    if edit == "swatch file changed on disk":  # the pixels shown are the new file's
        from PIL import Image

        pixels = np.empty(len(node.image.pixels), dtype=np.float32)
        node.image.pixels.foreach_get(pixels)
        with Image.open(path) as picture:
            expected = np.asarray(picture.convert("RGB"), dtype=np.float32).mean() / 255
        assert abs(pixels.reshape(-1, node.image.channels)[:, :3].mean() - expected) < 0.02
    assert len([m for m in bpy.data.materials if m.get(materials.MATERIAL_KEY) == key]) == 1
    assert bpy.ops.fcol.restore_originals() == {"FINISHED"}
    assert object_hashes(sofa) == room["before"]


def _pixels(image) -> np.ndarray:
    pixels = np.empty(len(image.pixels), dtype=np.float32)
    image.pixels.foreach_get(pixels)
    return pixels


def test_a_swatch_file_damaged_on_disk_is_refused_and_the_image_shown_is_not_reloaded(room):
    """The library's file of a swatch the sofa wears is cut short: the next colorize is refused at its check,
    and the image the sofa shows keeps the pixels it had (it is not reloaded from the damaged file)."""
    sofa = room["Sofa"]
    image = _swatch_nodes(sofa)[0].image
    path, shown, stamp = _file_of(image), _pixels(image), image[materials.IMAGE_STAMP]
    data = path.read_bytes()
    path.write_bytes(data[: len(data) // 2])
    before = scene_state()
    with pytest.raises(RuntimeError, match=f"swatch image {path.name} .*cannot be read"):
        colorize_sofa()
    assert scene_state() == before
    assert image[materials.IMAGE_STAMP] == stamp and np.array_equal(_pixels(image), shown)


@pytest.mark.parametrize("edit", ["image deleted", "material deleted"])
def test_a_spoiled_box_mapped_swatch_material_is_rebuilt(empty_scene, edit):
    sofa = build_room()["Sofa"]
    while len(sofa.data.uv_layers) < uv.MAX_UV_LAYERS:
        sofa.data.uv_layers.new(name=f"Bake {len(sofa.data.uv_layers)}")
    assert colorize_sofa() == {"FINISHED"} and materials.wears_box_mapped(sofa)
    REBUILT[edit](sofa)
    assert colorize_sofa() == {"FINISHED"}
    assert materials.wears_box_mapped(sofa) and consistent(sofa) == []


def _rename_image(sofa):
    _swatch_nodes(sofa)[0].image.name = "my favourite fabric"


def _rename_material(sofa):
    _first_swatch(sofa).name = "Sofa fabric"


@pytest.mark.parametrize("edit", [_rename_image, _rename_material], ids=["image renamed", "material renamed"])
def test_a_renamed_swatch_material_or_image_is_reused(room, edit):
    sofa = room["Sofa"]
    worn = [s.material for s in sofa.material_slots]
    edit(sofa)
    count = len(bpy.data.materials)
    assert colorize_sofa() == {"FINISHED"}
    assert [s.material for s in sofa.material_slots] == worn and len(bpy.data.materials) == count
    assert consistent(sofa) == []


def test_restore_after_the_user_deleted_an_original_material(room):
    sofa = room["Sofa"]
    original = next(m for m in sofa.fcol.originals if m.data_material is not None).data_material
    bpy.data.materials.remove(original)
    assert bpy.ops.fcol.restore_originals() == {"FINISHED"}
    assert consistent(sofa) == [] and uv.UV_LAYER not in sofa.data.uv_layers
    assert not sofa.fcol.has_originals


def test_restore_after_the_user_removed_slots(room):
    sofa = room["Sofa"]
    while len(sofa.material_slots) > 1:
        sofa.active_material_index = len(sofa.material_slots) - 1
        assert bpy.ops.object.material_slot_remove() == {"FINISHED"}
    assert bpy.ops.fcol.restore_originals() == {"FINISHED"}
    assert object_hashes(sofa) == room["before"]


# --- objects joined, separated, duplicated, edited ------------------------------------------------------

def test_joined_objects_colorize_and_restore_consistently(room):
    sofa, armchair = room["Sofa"], room["Armchair"]
    only(armchair)
    assert bpy.ops.fcol.colorize_by_image(image_object=_armchair_image()) == {"FINISHED"}
    only(sofa, armchair)
    bpy.context.view_layer.objects.active = sofa
    assert bpy.ops.object.join() == {"FINISHED"}
    only(sofa)
    assert colorize_sofa() == {"FINISHED"}
    assert consistent(sofa) == []
    assert bpy.ops.fcol.restore_originals() == {"FINISHED"}
    assert consistent(sofa) == []
    bpy.ops.outliner.orphans_purge(do_recursive=True)  # the joined armchair's mesh, orphaned by the join
    assert not [m for m in bpy.data.materials if materials.MATERIAL_KEY in m]


def test_joined_objects_restore_without_colorizing_again(room):
    sofa, armchair = room["Sofa"], room["Armchair"]
    only(sofa, armchair)
    assert bpy.ops.object.join() == {"FINISHED"}
    only(sofa)
    assert bpy.ops.fcol.restore_originals() == {"FINISHED"}
    assert consistent(sofa) == []


def _face_materials(obj) -> list:
    """The material each face wears, by name."""
    indices = np.empty(len(obj.data.polygons), dtype=np.int32)
    obj.data.polygons.foreach_get("material_index", indices)
    names = [s.material.name if s.material else None for s in obj.material_slots]
    return [names[i] for i in indices]


@pytest.mark.parametrize("armchair_colorized", [False, True])
def test_faces_joined_into_a_colorized_object_get_their_own_materials_back(empty_scene, armchair_colorized):
    room = build_room()
    sofa, armchair = room["Sofa"], room["Armchair"]
    before = _face_materials(sofa) + _face_materials(armchair)
    if armchair_colorized:
        only(armchair)
        assert bpy.ops.fcol.colorize_by_image(image_object=_armchair_image()) == {"FINISHED"}
    only(sofa)
    assert colorize_sofa() == {"FINISHED"}
    only(sofa, armchair)
    assert bpy.ops.object.join() == {"FINISHED"}
    only(sofa)
    assert bpy.ops.fcol.restore_originals() == {"FINISHED"}
    assert _face_materials(sofa) == before
    assert consistent(sofa) == []
    assert not [s for s in sofa.material_slots if s.material is not None and materials.MATERIAL_KEY in s.material]


def test_a_record_written_before_joins_were_told_apart_still_restores(room):
    """Files saved by the earlier release hold each face's original slot as it is, in another attribute."""
    sofa = room["Sofa"]
    mesh = sofa.data
    values = np.empty(len(mesh.polygons), dtype=np.int64)
    mesh.attributes[materials.ORIGINAL_INDEX_ATTRIBUTE].data.foreach_get("value", values)
    for name in (materials.ORIGINAL_INDEX_ATTRIBUTE, materials.ORIGINAL_MATERIAL_ATTRIBUTE):
        mesh.attributes.remove(mesh.attributes[name])
    del sofa.fcol[materials.RECORD_TOKEN]
    legacy = mesh.attributes.new(materials.LEGACY_INDEX_ATTRIBUTE, "INT", "FACE")
    legacy.data.foreach_set("value", (values % materials.RECORD_STRIDE - 1).astype(np.int32))
    only(sofa)
    assert bpy.ops.fcol.restore_originals() == {"FINISHED"}
    assert object_hashes(sofa) == room["before"]


def _armchair_image():
    from furniture_colorizer.bridge import colorization

    return next(o.id for o in sorted(colorization.get_database().of_category("armchair", "render"),
                                     key=lambda o: o.id) if len(o.parts) >= 2)


def test_parts_separated_after_colorizing_restore_each(room):
    sofa = room["Sofa"]
    only(sofa)
    bpy.ops.object.mode_set(mode="EDIT")
    bpy.ops.mesh.select_all(action="SELECT")
    bpy.ops.mesh.separate(type="LOOSE")
    bpy.ops.object.mode_set(mode="OBJECT")
    pieces = [o for o in bpy.context.scene.objects if o.name.startswith("Sofa")]
    assert len(pieces) > 1
    only(*pieces)
    assert bpy.ops.fcol.restore_originals() == {"FINISHED"}
    assert all(consistent(p) == [] and not p.fcol.has_originals for p in pieces)
    bpy.ops.outliner.orphans_purge(do_recursive=True)
    assert not [m for m in bpy.data.materials if materials.MATERIAL_KEY in m]


@pytest.mark.parametrize("linked", [False, True], ids=["duplicate", "linked duplicate"])
def test_a_duplicate_made_after_colorizing_restores_on_its_own(room, linked):
    sofa = room["Sofa"]
    only(sofa)
    assert bpy.ops.object.duplicate(linked=linked) == {"FINISHED"}
    copy = bpy.context.view_layer.objects.active
    assert copy is not sofa and copy.fcol.has_originals
    assert bpy.ops.fcol.restore_originals() == {"FINISHED"}
    assert consistent(copy) == [] and consistent(sofa) == []
    if linked:  # one mesh: restoring the copy restored the sofa too
        assert not sofa.fcol.has_originals and object_hashes(sofa) == room["before"]
        return
    only(sofa)
    assert bpy.ops.fcol.restore_originals() == {"FINISHED"}
    assert object_hashes(sofa) == room["before"]


def test_an_applied_modifier_then_pick_colorize_and_restore(room):
    sofa = room["Sofa"]
    sofa.modifiers.new("Subdivision", "SUBSURF").levels = 1
    assert bpy.ops.object.modifier_apply(modifier="Subdivision") == {"FINISHED"}
    assert bpy.ops.fcol.pick_part_swatch(part=0, choice=1) == {"FINISHED"}
    assert consistent(sofa) == []
    selected = np.zeros(len(sofa.data.polygons), dtype=bool)
    selected[0] = True
    sofa.data.polygons.foreach_set("select", selected)
    bpy.ops.object.mode_set(mode="EDIT")
    bpy.ops.object.mode_set(mode="OBJECT")  # what a trip through Edit Mode writes (face flags) is not the action's
    before = scene_state()
    bpy.ops.object.mode_set(mode="EDIT")
    with pytest.raises(RuntimeError, match="changed since it was colorized"):
        bpy.ops.fcol.assign_part(part=0)
    bpy.ops.object.mode_set(mode="OBJECT")
    assert scene_state() == before
    assert colorize_sofa() == {"FINISHED"} and consistent(sofa) == []
    assert bpy.ops.fcol.restore_originals() == {"FINISHED"}
    assert consistent(sofa) == [] and uv.UV_LAYER not in sofa.data.uv_layers


def test_faces_deleted_after_colorizing_then_restore(room):
    sofa = room["Sofa"]
    import bmesh

    bm = bmesh.new()
    bm.from_mesh(sofa.data)
    bmesh.ops.delete(bm, geom=list(bm.faces)[:200], context="FACES")
    bm.to_mesh(sofa.data)
    bm.free()
    assert bpy.ops.fcol.restore_originals() == {"FINISHED"}
    state = object_hashes(sofa)
    assert consistent(sofa) == []
    assert state["slots"] == room["before"]["slots"] and state["uv_layers"] == room["before"]["uv_layers"]


# --- the file saved and reopened; undo and redo --------------------------------------------------------

def test_a_reopened_file_picks_colorizes_and_restores_exactly(room, tmp_path):
    path = tmp_path / "room.blend"
    bpy.ops.wm.save_as_mainfile(filepath=str(path))
    bpy.ops.wm.open_mainfile(filepath=str(path))
    sofa = only(bpy.data.objects["Sofa"])
    count = len(bpy.data.materials)
    assert colorize_sofa() == {"FINISHED"}
    assert len(bpy.data.materials) == count  # the saved swatch materials are reused, not rebuilt
    assert bpy.ops.fcol.pick_part_swatch(part=0, choice=2) == {"FINISHED"}
    assert consistent(sofa) == []
    assert bpy.ops.fcol.restore_originals() == {"FINISHED"}
    assert object_hashes(sofa) == room["before"]


def test_undo_and_redo_of_colorize(empty_scene):
    build_room()
    bpy.ops.ed.undo_push(message="room built")  # background Blender starts its undo stack on request
    before = scene_state()
    assert colorize_sofa() == {"FINISHED"}
    bpy.ops.ed.undo_push(message="colorized")
    colorized = scene_state()
    assert bpy.ops.ed.undo() == {"FINISHED"}
    assert scene_state() == before
    assert bpy.ops.ed.redo() == {"FINISHED"}
    assert scene_state() == colorized
    sofa = bpy.data.objects["Sofa"]
    assert consistent(sofa) == []
    only(sofa)
    assert bpy.ops.fcol.restore_originals() == {"FINISHED"} and consistent(sofa) == []


# --- a recommendation's objects changed before a sample is applied ---------------------------------------

def _delete(obj):
    bpy.data.objects.remove(obj)


def _rename(obj):
    obj.name = "Old sofa"


@pytest.mark.parametrize("edit", [_delete, _rename], ids=["object deleted", "object renamed"])
def test_applying_a_sample_after_its_object_went_is_refused(empty_scene, edit):
    room = build_room()
    only(*room.values())
    assert bpy.ops.fcol.recommend_scheme(max_sweeps=20) == {"FINISHED"}
    edit(room["Sofa"])
    before = scene_state()
    with pytest.raises(RuntimeError, match="no longer a mesh of the scene: recommend again"):
        bpy.ops.fcol.apply_scheme_sample(index=0)
    assert scene_state() == before
