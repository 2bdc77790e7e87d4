"""The sample room builds in an empty scene at a believable size, and renders."""

import json
from pathlib import Path

import numpy as np
import pytest

bpy = pytest.importorskip("bpy")

ROOT = Path(__file__).resolve().parents[1]

from furniture_colorizer.bridge import render, scene_builder  # noqa: E402

pytestmark = pytest.mark.blender

ROOM_JSON = ROOT / "samples" / "room" / "room.json"
DESCRIPTION = json.loads(ROOM_JSON.read_text(encoding="utf-8"))
WIDTH, DEPTH, HEIGHT = (DESCRIPTION["room"][k] for k in ("width", "depth", "height"))
TOLERANCE = 0.01  # metres


def world_bounds(obj):
    co = np.empty(len(obj.data.vertices) * 3)
    obj.data.vertices.foreach_get("co", co)
    co = np.c_[co.reshape(-1, 3), np.ones(len(obj.data.vertices))]
    world = co @ np.array(obj.matrix_world).T
    return world[:, :3].min(axis=0), world[:, :3].max(axis=0)


@pytest.fixture
def room():
    bpy.ops.wm.read_factory_settings(use_empty=True)
    objects = scene_builder.build_room(ROOM_JSON)
    return {obj.name: obj for obj in objects}


def furniture(room):
    return [obj for obj in room.values() if obj["fcol_category"] not in ("floor", "wall")]


def test_builds_every_object_and_nothing_else(room):
    names = [item["name"] for item in DESCRIPTION["objects"]]
    assert sorted(obj.name for obj in furniture(room)) == sorted(names)
    assert sorted(obj["fcol_category"] for obj in room.values()) == sorted(
        [item["category"] for item in DESCRIPTION["objects"]] + ["floor", "wall", "wall", "wall"])
    # Only the returned objects plus one camera and the lights: no importer leftovers.
    others = [o for o in bpy.context.scene.objects if o.name not in room]
    assert sorted(o.type for o in others) == ["CAMERA", "LIGHT", "LIGHT"]
    assert bpy.context.scene.camera is not None
    assert all(mesh.users > 0 for mesh in bpy.data.meshes)


def test_furniture_keeps_materials_and_uvs(room):
    for obj in furniture(room):
        assert obj.type == "MESH"
        assert len(obj.material_slots) >= 1 and all(slot.material for slot in obj.material_slots), obj.name
        assert len(obj.data.uv_layers) >= 1, obj.name
    assert len(room["Sofa"].material_slots) == 3
    assert len(room["Bookcase"].material_slots) == 4
    # The surfaces have their own materials, to be retextured like the furniture.
    assert room["Floor"].material_slots[0].material.name == "Floor"
    assert {o.material_slots[0].material.name for o in room.values() if o["fcol_category"] == "wall"} == {"Wall"}


def test_furniture_has_real_size_and_stands_in_the_room(room):
    for obj in furniture(room):
        low, high = world_bounds(obj)
        assert low[0] >= -TOLERANCE and high[0] <= WIDTH + TOLERANCE, obj.name
        assert low[1] >= -TOLERANCE and high[1] <= DEPTH + TOLERANCE, obj.name
        assert high[2] <= HEIGHT, obj.name
        # Standing where the description puts its bottom: the floor, or a table top.
        assert low[2] == pytest.approx(obj.location.z, abs=TOLERANCE), obj.name

    sofa_width, _, sofa_height = room["Sofa"].dimensions
    assert 1.5 <= sofa_width <= 2.5 and 0.6 <= sofa_height <= 1.1
    assert 0.3 <= room["Coffee table"].dimensions.z <= 0.6
    assert 1.0 <= room["Bookcase"].dimensions.z <= 2.4
    assert 0.5 <= room["Armchair"].dimensions.x <= 1.2
    for obj in furniture(room):
        if obj.location.z < TOLERANCE:
            assert world_bounds(obj)[0][2] == pytest.approx(0.0, abs=TOLERANCE), obj.name
    # The lamp stands on the side table, not in the air or inside it.
    assert world_bounds(room["Lamp"])[0][2] == pytest.approx(world_bounds(room["Side table"])[1][2], abs=0.02)


def test_tiny_render_shows_a_lit_scene(room, tmp_path):
    out = render.render_still(tmp_path / "sub" / "room.png", resolution=(64, 48), samples=4)
    assert out.is_file() and out.stat().st_size > 0
    from PIL import Image

    pixels = np.asarray(Image.open(out).convert("RGB"), dtype=float)
    assert pixels.shape == (48, 64, 3)
    assert pixels.std() > 5  # not one flat colour
    assert 30 < pixels.mean() < 240  # neither black nor blown out


def test_missing_or_invalid_description_is_a_clear_error(tmp_path):
    bpy.ops.wm.read_factory_settings(use_empty=True)
    with pytest.raises(FileNotFoundError):
        scene_builder.build_room(tmp_path / "nowhere.json")

    broken = tmp_path / "broken.json"
    broken.write_text("{not json", encoding="utf-8")
    with pytest.raises(ValueError):
        scene_builder.build_room(broken)

    bad_category = dict(DESCRIPTION, objects=[dict(DESCRIPTION["objects"][0], category="spaceship")])
    wrong = tmp_path / "wrong.json"
    wrong.write_text(json.dumps(bad_category), encoding="utf-8")
    with pytest.raises(ValueError, match="category"):
        scene_builder.build_room(wrong)

    missing_model = dict(DESCRIPTION, objects=[dict(DESCRIPTION["objects"][0], model="gone.obj")])
    wrong.write_text(json.dumps(missing_model), encoding="utf-8")
    with pytest.raises(FileNotFoundError):
        scene_builder.build_room(wrong)
    # Nothing was added on the way to the error.
    assert len(bpy.context.scene.objects) == 0


WARDROBE = ROOT / "samples" / "scenes" / "models" / "wardrobeWithSlidingDoors" / "wardrobeWithSlidingDoors.obj"


def test_a_face_given_twice_is_imported_once():
    """The wardrobe's sliding doors are given twice, front and back on the same corners, and render in
    black shards in Cycles; the builder keeps one face of each pair, with its material and UVs."""
    bpy.ops.wm.read_factory_settings(use_empty=True)
    scene_builder.import_obj_pieces(WARDROBE)
    pieces = [o for o in bpy.data.objects if o.type == "MESH"]
    faces = sum(len(o.data.polygons) for o in pieces)
    repeated = []
    for o in pieces:
        repeated += [o.data.materials[o.data.polygons[int(f)].material_index].name
                     for f in scene_builder.coincident_faces(o.data)]
    assert sorted(repeated) == ["Door_Reflect_Left"] * 4 + ["Door_Reflect_Right"] * 4  # two doors, four panels

    bpy.ops.wm.read_factory_settings(use_empty=True)
    obj = scene_builder.import_obj_as_one(WARDROBE, "Wardrobe")
    assert len(scene_builder.coincident_faces(obj.data)) == 0
    assert len(obj.data.polygons) == faces - 8
    names = [obj.data.materials[p.material_index].name for p in obj.data.polygons]
    assert sum(n.startswith("Door_Reflect") for n in names) == 8  # one face of each pair left
    assert obj.data.uv_layers, "the UVs are kept"


def test_coincident_faces_finds_either_winding_and_leaves_distinct_faces():
    bpy.ops.wm.read_factory_settings(use_empty=True)
    mesh = bpy.data.meshes.new("panel")
    verts = [(0, 0, 0), (1, 0, 0), (1, 1, 0), (0, 1, 0), (0, 0, 0.001), (1, 0, 0.001), (1, 1, 0.001), (0, 1, 0.001)]
    # A quad, its back (reversed winding), the same quad again, and a parallel quad 1 mm away.
    mesh.from_pydata(verts, [], [(0, 1, 2, 3), (3, 2, 1, 0), (1, 2, 3, 0), (4, 5, 6, 7)])
    assert scene_builder.coincident_faces(mesh).tolist() == [1, 2]
    assert scene_builder.remove_coincident_faces(mesh) == 2
    assert len(mesh.polygons) == 2 and len(mesh.vertices) == 8
