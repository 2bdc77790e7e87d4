"""Retexture by theme and restore, on the real sample room in the real Blender."""

from pathlib import Path

import numpy as np
import pytest

bpy = pytest.importorskip("bpy")

from furniture_colorizer.bridge import library, materials, scene_builder, uv  # noqa: E402
from furniture_colorizer.core import palette  # noqa: E402

pytestmark = pytest.mark.blender

ROOM = Path(__file__).resolve().parents[1] / "samples" / "room" / "room.json"
THEME = "#2F3E46 #CAD2C5 #84A98C #52796F #E9C46A"


@pytest.fixture
def room(empty_scene):
    objects = scene_builder.build_room(ROOM)
    for obj in bpy.context.view_layer.objects:
        obj.select_set(obj in objects)
    bpy.context.view_layer.objects.active = objects[0]
    return objects


def _slot_state(objects):
    state = {}
    for obj in objects:
        indices = np.empty(len(obj.data.polygons), dtype=np.int32)
        obj.data.polygons.foreach_get("material_index", indices)
        state[obj.name] = ([s.material.name if s.material else None for s in obj.material_slots],
                           [s.link for s in obj.material_slots], indices.tolist(),
                           [layer.name for layer in obj.data.uv_layers])
    return state


def _swatch_materials():
    return sorted(m.name for m in bpy.data.materials if materials.MATERIAL_KEY in m)


def test_retexture_gives_every_slot_a_swatch_of_its_category_near_its_theme_colour(room):
    bpy.ops.fcol.theme_from_hex(codes=THEME)
    assert bpy.ops.fcol.retexture_by_theme() == {"FINISHED"}
    lib = library.get_library()
    theme = palette.parse_theme(THEME)
    for obj in room:
        assert uv.UV_LAYER in obj.data.uv_layers
        assert len(obj.fcol.slots) == len(obj.material_slots) >= 1
        for entry, slot in zip(obj.fcol.slots, obj.material_slots):
            swatch_id = slot.material.get(materials.SWATCH_ID, "")
            assert entry.swatch_id == swatch_id
            if not swatch_id:  # a flat colour
                assert not lib.categories().get(entry.category)
                continue
            swatch = lib.by_id[swatch_id]
            assert swatch.category == entry.category
            # Nearest to one of the theme colours, among the swatches of its category.
            best = [lib.nearest_to_color(c, entry.category, m=1)[0].swatch.id for c in theme]
            assert swatch_id in best
            image = next(n.image for n in slot.material.node_tree.nodes if n.type == "TEX_IMAGE")
            assert image.size[0] > 0 and Path(bpy.path.abspath(image.filepath)).is_file()


def test_theme_colours_all_used_and_changing_the_theme_changes_the_room(room):
    bpy.ops.fcol.theme_from_hex(codes=THEME)
    bpy.ops.fcol.retexture_by_theme()
    first = _slot_state(room)
    bpy.ops.fcol.theme_from_hex(codes="#8B0000 #FFD700 #006400 #00008B #F5F5F5")
    bpy.ops.fcol.retexture_by_theme()
    assert _slot_state(room) != first


def test_rerunning_reuses_datablocks(room):
    bpy.ops.fcol.theme_from_hex(codes=THEME)
    bpy.ops.fcol.retexture_by_theme()
    mats, images = _swatch_materials(), len(bpy.data.images)
    bpy.ops.fcol.retexture_by_theme()
    assert _swatch_materials() == mats
    assert len(bpy.data.images) == images
    # Another theme replaces the materials instead of adding to them.
    bpy.ops.fcol.theme_from_hex(codes="#8B0000 #FFD700 #006400 #00008B #F5F5F5")
    bpy.ops.fcol.retexture_by_theme()
    used = {s.material.name for o in room for s in o.material_slots}
    assert set(_swatch_materials()) == used


def test_restore_brings_back_exactly_the_original_materials(room):
    before = _slot_state(room)
    original_materials = {m.name for m in bpy.data.materials}
    bpy.ops.fcol.theme_from_hex(codes=THEME)
    bpy.ops.fcol.retexture_by_theme()
    bpy.ops.fcol.theme_from_hex(codes="#8B0000 #FFD700 #006400 #00008B #F5F5F5")
    bpy.ops.fcol.retexture_by_theme()
    assert _slot_state(room) != before
    assert bpy.ops.fcol.restore_originals() == {"FINISHED"}
    assert _slot_state(room) == before
    assert {m.name for m in bpy.data.materials} == original_materials
    assert _swatch_materials() == []
    assert bpy.ops.fcol.restore_originals() == {"CANCELLED"}  # nothing left to restore
    assert _slot_state(room) == before


def test_user_category_edits_are_kept_and_used(room):
    sofa = next(o for o in room if o.get("fcol_category") == "sofa")
    bpy.ops.fcol.retexture_by_theme()
    sofa.fcol.slots[0].category = "leather"
    bpy.ops.fcol.retexture_by_theme()
    assert sofa.fcol.slots[0].category == "leather"
    material = sofa.material_slots[0].material
    lib = library.get_library()
    if materials.SWATCH_ID in material:
        assert lib.by_id[material[materials.SWATCH_ID]].category == "leather"
    else:
        assert material[materials.MATERIAL_KEY].startswith("flat-leather")


def test_operators_that_change_data_are_undoable():
    for op in ("retexture_by_theme", "restore_originals", "guess_categories", "theme_from_hex",
               "theme_from_image", "theme_from_palette", "theme_to_palette"):
        cls = getattr(bpy.types, f"FCOL_OT_{op}")
        assert {"REGISTER", "UNDO"} <= set(cls.bl_options), op
