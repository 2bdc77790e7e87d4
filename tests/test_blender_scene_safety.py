"""Writing to a user's scene is safe: only the object acted on changes, a missing swatch image stops an
action before anything is written, and Edit Mode is left for the write and entered again after."""

import shutil
from pathlib import Path

import numpy as np
import pytest

bpy = pytest.importorskip("bpy")

from furniture_colorizer.bridge import colorization, library, materials, modes, scene_builder, uv  # noqa: E402
from furniture_colorizer.core import part_swatches  # noqa: E402
from furniture_colorizer.core import retexture as core_retexture  # noqa: E402
from furniture_colorizer.core.errors import ColorizerError  # noqa: E402
from furniture_colorizer.core.palette import parse_theme  # noqa: E402
from furniture_colorizer.core.textures import TextureLibrary  # noqa: E402

from scene_state import ROOM, ROOT, THEME  # noqa: E402
from scene_state import object_state as _state  # noqa: E402
from scene_state import only as _only  # noqa: E402
from scene_state import scene_state as _scene_state  # noqa: E402
from scene_state import sofa_image as _sofa_image  # noqa: E402

pytestmark = pytest.mark.blender

BUNDLED_TEXTURES = ROOT / "database" / "textures"


# --- scenes ---------------------------------------------------------------------------------------

@pytest.fixture
def room(empty_scene):
    objects = scene_builder.build_room(ROOM)
    for obj in bpy.context.view_layer.objects:
        obj.select_set(obj in objects)
    bpy.context.view_layer.objects.active = objects[0]
    assert bpy.ops.fcol.guess_object_categories() == {"FINISHED"}
    return {obj.name: obj for obj in objects}


@pytest.fixture
def twins(room):
    """The sample sofa and a linked duplicate of it (one mesh, two objects); the sofa's first slot is
    linked to the object with a material of its own."""
    sofa = room["Sofa"]
    twin = bpy.data.objects.new("Sofa twin", sofa.data)
    bpy.context.collection.objects.link(twin)
    twin.location = (0.0, -2.0, 0.0)
    twin.fcol.category = "sofa"
    sofa.material_slots[0].link = "OBJECT"
    sofa.material_slots[0].material = bpy.data.materials.new("Sofa's own")
    assert sofa.data.users == 2
    _only(sofa)
    return sofa, twin


def _swatch_materials():
    return sorted(m.name for m in bpy.data.materials if materials.MATERIAL_KEY in m)


def _edit(obj):
    _only(obj)
    bpy.ops.object.mode_set(mode="EDIT")
    assert obj.mode == "EDIT"


def _leave_edit():
    bpy.ops.object.mode_set(mode="OBJECT")


# --- 1. objects sharing one mesh ------------------------------------------------------------------

def test_retexturing_one_of_two_objects_sharing_a_mesh_leaves_the_other_alone(twins):
    sofa, twin = twins
    sofa_before, twin_before = _state(sofa), _state(twin)
    meshes_before = sorted(m.name for m in bpy.data.meshes)
    bpy.ops.fcol.theme_from_hex(codes=THEME)
    assert bpy.ops.fcol.retexture_by_theme() == {"FINISHED"}
    assert _state(twin) == twin_before
    assert sofa.data != twin.data  # the sofa got its own copy of the mesh
    assert all(materials.MATERIAL_KEY in s.material for s in sofa.material_slots)
    assert uv.UV_LAYER in sofa.data.uv_layers and uv.UV_LAYER not in twin.data.uv_layers

    assert bpy.ops.fcol.restore_originals() == {"FINISHED"}
    assert sofa.data == twin.data  # the shared mesh again, the copy gone
    assert _state(sofa) == sofa_before
    assert _state(twin) == twin_before
    assert sorted(m.name for m in bpy.data.meshes) == meshes_before
    assert _swatch_materials() == []
    assert materials.ORIGINAL_MESH not in sofa.fcol


def test_colorizing_both_objects_sharing_a_mesh_and_restoring_them_is_exact(twins):
    sofa, twin = twins
    sofa_before, twin_before = _state(sofa), _state(twin)
    meshes_before = sorted(m.name for m in bpy.data.meshes)
    image_object = _sofa_image()
    assert bpy.ops.fcol.colorize_by_image(image_object=image_object.id) == {"FINISHED"}
    assert _state(twin) == twin_before
    colorized = _state(sofa)
    assert colorized["indices"] != sofa_before["indices"]

    _only(twin)
    assert bpy.ops.fcol.colorize_by_image(image_object=image_object.id) == {"FINISHED"}
    assert _state(sofa) == colorized  # colorizing the twin leaves the sofa as it was
    assert len({sofa.data.name, twin.data.name, sofa_before["mesh"]}) == 3

    # Restore the first one first: the twin's record must not depend on it.
    _only(sofa)
    assert bpy.ops.fcol.restore_originals() == {"FINISHED"}
    assert _state(sofa) == sofa_before
    _only(twin)
    assert bpy.ops.fcol.restore_originals() == {"FINISHED"}
    assert _state(twin) == twin_before
    assert _state(sofa) == sofa_before
    assert sofa.data == twin.data
    assert sorted(m.name for m in bpy.data.meshes) == meshes_before
    assert _swatch_materials() == []


def test_retexturing_both_objects_sharing_a_mesh_at_once_and_restoring_them(twins):
    sofa, twin = twins
    sofa_before, twin_before = _state(sofa), _state(twin)
    meshes_before = sorted(m.name for m in bpy.data.meshes)
    _only(sofa, twin)
    bpy.ops.fcol.theme_from_hex(codes=THEME)
    assert bpy.ops.fcol.retexture_by_theme() == {"FINISHED"}
    assert len({sofa.data.name, twin.data.name, sofa_before["mesh"]}) == 3
    assert all(materials.MATERIAL_KEY in s.material for o in (sofa, twin) for s in o.material_slots)
    assert bpy.ops.fcol.restore_originals() == {"FINISHED"}
    assert (_state(sofa), _state(twin)) == (sofa_before, twin_before)
    assert sorted(m.name for m in bpy.data.meshes) == meshes_before
    assert _swatch_materials() == []


def test_restore_keeps_geometry_edited_after_the_copy(twins):
    sofa, twin = twins
    sofa_before, twin_before = _state(sofa), _state(twin)
    assert bpy.ops.fcol.colorize_by_image(image_object=_sofa_image().id) == {"FINISHED"}
    own = sofa.data
    assert own != twin.data and _state(twin) == twin_before
    own.vertices[0].co.z += 0.1  # the user edits the sofa's own mesh after colorizing
    assert bpy.ops.fcol.restore_originals() == {"FINISHED"}
    assert sofa.data == own  # the edit is kept ...
    state = _state(sofa)
    assert {k: v for k, v in state.items() if k != "mesh"} == {k: v for k, v in sofa_before.items() if k != "mesh"}
    assert _state(twin) == twin_before  # ... and the shared mesh never changed
    assert _swatch_materials() == []


def test_an_object_with_its_own_mesh_is_written_in_place(room):
    sofa = _only(room["Sofa"])
    name = sofa.data.name
    materials.prepare_for_write(sofa)
    assert sofa.data.name == name and materials.ORIGINAL_MESH not in sofa.fcol
    assert sofa.fcol.has_originals


# --- 2. a swatch image missing from the library ---------------------------------------------------

@pytest.fixture
def broken_library(tmp_path):
    """A copy of the bundled texture library; the test deletes or spoils some of its images."""
    root = tmp_path / "textures"
    shutil.copytree(BUNDLED_TEXTURES, root)
    return root


def test_check_swatches_names_the_missing_image_and_loads_nothing(empty_scene, broken_library):
    lib = TextureLibrary.load(broken_library)
    good, missing = lib.swatches[0], lib.swatches[1]
    missing.image_path.unlink()
    before = sorted(i.name for i in bpy.data.images)
    with pytest.raises(ColorizerError, match=missing.image_path.name):
        materials.check_swatches([good, None, missing])
    assert sorted(i.name for i in bpy.data.images) == before  # the good one it loaded is gone again
    with pytest.raises(ColorizerError, match=missing.image_path.name):
        materials.swatch_material(missing)
    assert _swatch_materials() == []  # no half-made material

    images = materials.check_swatches([good, good, lib.swatches[2]])
    assert len(images) == 2 and all(image.size[0] > 0 for image in images)
    assert materials.swatch_material(good).node_tree.nodes["Image Texture"].image == images[0]


def test_check_swatches_refuses_an_unreadable_image(empty_scene, broken_library):
    lib = TextureLibrary.load(broken_library)
    spoiled = lib.swatches[3]
    spoiled.image_path.write_bytes(b"not an image at all")
    with pytest.raises(ColorizerError, match=spoiled.image_path.name):
        materials.check_swatches([spoiled])
    assert not any(Path(bpy.path.abspath(i.filepath)).name == spoiled.image_path.name for i in bpy.data.images)


def test_check_swatches_through_the_scene_library_path(empty_scene, broken_library):
    empty_scene.fcol.library_path = str(broken_library)
    lib = library.get_library(empty_scene.fcol)
    assert lib.root == broken_library
    missing = lib.by_id[lib.swatches[-1].id]
    missing.image_path.unlink()
    with pytest.raises(ColorizerError, match=missing.image_path.name):
        materials.check_swatches(lib.swatches[-6:])


def _retexture_swatches(objects, lib):
    """The swatches retexture by theme will put on the objects (the same plan the action makes)."""
    from furniture_colorizer.bridge import mesh, slots

    groups, areas = {}, {}
    for obj in objects:
        for index, entry in enumerate(slots.sync_slots(obj)):
            material = obj.material_slots[index].material
            key = (material.name if material else f"{obj.name}#{index}", entry.category)
            areas[key] = areas.get(key, 0.0) + float(mesh.slot_areas(obj)[index])
            groups.setdefault(key, slots.slot_color(material))
    plan = core_retexture.plan([core_retexture.SlotGroup(k, k[1], areas[k], groups[k]) for k in areas],
                               np.array(parse_theme(THEME)), lib)
    return [c.match.swatch for c in plan if c.match is not None]


def test_retexture_with_a_missing_swatch_image_changes_nothing(room, broken_library):
    bpy.context.scene.fcol.library_path = str(broken_library)
    bpy.ops.fcol.theme_from_hex(codes=THEME)
    lib = library.get_library(bpy.context.scene.fcol)
    chosen = _retexture_swatches(list(room.values()), lib)
    assert len({s.id for s in chosen}) >= 2
    missing = chosen[-1]  # written last: everything before it would already be changed
    missing.image_path.unlink()
    before = _scene_state()
    with pytest.raises(RuntimeError, match=missing.image_path.name):
        bpy.ops.fcol.retexture_by_theme()
    assert _scene_state() == before
    assert not any(o.fcol.has_originals for o in room.values())


def test_scene_by_example_with_a_missing_swatch_image_changes_nothing(room, broken_library):
    bpy.context.scene.fcol.library_path = str(broken_library)
    lib = library.get_library(bpy.context.scene.fcol)
    database = colorization.get_database()
    for record in sorted(database.scene_records.values(), key=lambda r: r.id):
        references = [database.image_objects[i] for i in record.objects]
        candidates = sorted((o for o in room.values() if colorization.object_category(o)), key=lambda o: o.name)
        counterpart = part_swatches.counterparts([(o.name, colorization.object_category(o)) for o in candidates],
                                                 references)
        matched = [o for o in candidates if counterpart[o.name] is not None]
        if len(matched) >= 2:
            break
    else:
        pytest.fail("the database has no scene record with two counterparts in the sample room")
    last = matched[-1]
    plan = colorization.plan_object(last, colorization.object_category(last), counterpart[last.name], library=lib)
    swatch = next(p.match.swatch for p in plan.plans if p.match is not None)
    swatch.image_path.unlink()
    before = _scene_state()
    with pytest.raises(RuntimeError, match=swatch.image_path.name):
        bpy.ops.fcol.scene_by_example(record=record.id)
    assert _scene_state() == before


# --- 3. Edit Mode ---------------------------------------------------------------------------------

def test_object_mode_leaves_edit_mode_and_comes_back_on_error(empty_scene):
    bpy.ops.mesh.primitive_cube_add()
    first = bpy.context.active_object
    bpy.ops.mesh.primitive_cube_add(location=(3.0, 0.0, 0.0))
    second = bpy.context.active_object
    bpy.ops.mesh.primitive_cube_add(location=(6.0, 0.0, 0.0))
    bystander = bpy.context.active_object
    _only(first, second)
    bpy.ops.object.mode_set(mode="EDIT")  # both cubes in Edit Mode together
    bystander.select_set(False)
    with pytest.raises(ValueError):
        with modes.object_mode([first]):
            assert (first.mode, second.mode) == ("OBJECT", "OBJECT")
            first.data.attributes.new("written", "INT", "FACE")  # refused in Edit Mode, fine now
            raise ValueError("a write that fails")
    assert (first.mode, second.mode, bystander.mode) == ("EDIT", "EDIT", "OBJECT")
    assert bpy.context.view_layer.objects.active == first
    assert [o.select_get() for o in (first, second, bystander)] == [True, True, False]
    _leave_edit()
    assert "written" in first.data.attributes  # the write was not lost when Edit Mode came back

    with modes.object_mode([bystander]):  # nothing to leave: nothing changes
        assert first.mode == "OBJECT"


def test_retexture_in_edit_mode_writes_and_stays_in_edit_mode(room):
    sofa = room["Sofa"]
    before = _state(sofa)
    _edit(sofa)
    bpy.ops.fcol.theme_from_hex(codes=THEME)
    assert bpy.ops.fcol.retexture_by_theme() == {"FINISHED"}
    assert sofa.mode == "EDIT"
    _leave_edit()
    after = _state(sofa)
    assert after["indices"] == before["indices"]
    assert uv.UV_LAYER in after["uv_layers"]
    assert materials.ORIGINAL_INDEX_ATTRIBUTE in after["attributes"]
    for slot, entry in zip(sofa.material_slots, sofa.fcol.slots):
        assert materials.MATERIAL_KEY in slot.material
        assert entry.swatch_id == slot.material.get(materials.SWATCH_ID, "")


def test_restore_in_edit_mode_is_exact_and_stays_in_edit_mode(room):
    sofa = _only(room["Sofa"])
    before = _state(sofa)
    assert bpy.ops.fcol.colorize_by_image(image_object=_sofa_image().id) == {"FINISHED"}
    assert _state(sofa) != before
    _edit(sofa)
    assert bpy.ops.fcol.restore_originals() == {"FINISHED"}
    assert sofa.mode == "EDIT"
    _leave_edit()
    assert _state(sofa) == before
    assert _swatch_materials() == []


def test_restore_of_a_linked_duplicate_in_edit_mode(twins):
    sofa, twin = twins
    sofa_before, twin_before = _state(sofa), _state(twin)
    bpy.ops.fcol.theme_from_hex(codes=THEME)
    _edit(sofa)  # Edit Mode on the shared mesh
    assert bpy.ops.fcol.retexture_by_theme() == {"FINISHED"}
    assert sofa.mode == "EDIT"
    _leave_edit()
    assert _state(twin) == twin_before
    _edit(sofa)
    assert bpy.ops.fcol.restore_originals() == {"FINISHED"}
    assert sofa.mode == "EDIT"
    _leave_edit()
    assert _state(sofa) == sofa_before and _state(twin) == twin_before
    assert sofa.data == twin.data
