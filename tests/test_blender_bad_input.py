"""Bad input gets a clear message in Blender's report and changes nothing."""

import json

import numpy as np
import pytest

bpy = pytest.importorskip("bpy")

pytestmark = pytest.mark.blender

from scene_state import PHOTOS, scene_state as _scene_state  # noqa: E402

PHOTO = PHOTOS / "000000000110.jpg"


@pytest.fixture
def cube(empty_scene):
    bpy.ops.mesh.primitive_cube_add()
    obj = bpy.context.active_object
    mat = bpy.data.materials.new("Mine")
    obj.data.materials.append(mat)
    return obj


def test_empty_selection(cube):
    cube.select_set(False)
    before = _scene_state()
    with pytest.raises(RuntimeError, match="Nothing is selected"):
        bpy.ops.fcol.retexture_by_theme()
    assert _scene_state() == before


def test_non_mesh_objects_only(empty_scene):
    bpy.ops.object.camera_add()
    bpy.ops.object.light_add(type="POINT")
    for o in bpy.context.view_layer.objects:
        o.select_set(True)
    before = _scene_state()
    with pytest.raises(RuntimeError, match="not a mesh"):
        bpy.ops.fcol.retexture_by_theme()
    assert _scene_state() == before


def test_mesh_without_faces(empty_scene):
    mesh = bpy.data.meshes.new("Points")
    mesh.from_pydata([(0, 0, 0), (1, 0, 0)], [(0, 1)], [])
    obj = bpy.data.objects.new("Points", mesh)
    bpy.context.collection.objects.link(obj)
    obj.select_set(True)
    before = _scene_state()
    with pytest.raises(RuntimeError, match="mesh without faces"):
        bpy.ops.fcol.retexture_by_theme()
    assert _scene_state() == before


def test_mixed_selection_skips_what_it_cannot_colorize(cube):
    bpy.ops.object.camera_add()
    for o in bpy.context.view_layer.objects:
        o.select_set(True)
    assert bpy.ops.fcol.retexture_by_theme() == {"FINISHED"}
    assert cube.material_slots[0].material.name.startswith("FCOL ")


@pytest.mark.parametrize("codes", ["#12345 #000000 #000000 #000000 #000000", "red green blue", "", "#FFFFFF"])
def test_invalid_hex_codes(cube, codes):
    before = _scene_state()
    bpy.context.scene.fcol.hex_codes = codes
    with pytest.raises(RuntimeError, match="hex|theme needs"):
        bpy.ops.fcol.theme_from_hex()
    assert _scene_state() == before


def test_a_file_that_is_not_an_image(cube, tmp_path):
    bogus = tmp_path / "notes.png"
    bogus.write_text("this is not an image")
    before = _scene_state()
    with pytest.raises(RuntimeError, match="not an image"):
        bpy.ops.fcol.theme_from_image(filepath=str(bogus))
    with pytest.raises(RuntimeError, match="no such image"):
        bpy.ops.fcol.theme_from_image(filepath=str(tmp_path / "missing.jpg"))
    assert _scene_state() == before


def _save_variant(tmp_path, mode):
    from PIL import Image

    image = Image.open(PHOTO).convert(mode)
    if mode == "RGBA":
        alpha = np.zeros((image.height, image.width), dtype=np.uint8)
        alpha[:, : image.width // 2] = 255  # only the left half is visible
        image.putalpha(Image.fromarray(alpha))
    path = tmp_path / f"photo_{mode}.png"
    image.save(path)
    return path


def test_grayscale_image_gives_a_gray_theme(cube, tmp_path):
    assert bpy.ops.fcol.theme_from_image(filepath=str(_save_variant(tmp_path, "L"))) == {"FINISHED"}
    theme = np.array(bpy.context.scene.fcol.theme())
    assert np.ptp(theme, axis=1).max() < 0.02  # every colour is a gray
    assert np.ptp(theme[:, 0]) > 0.05  # and they are different grays
    assert not [i for i in bpy.data.images if "photo" in i.name]  # the file left nothing behind


def test_rgba_image_uses_only_visible_pixels(cube, tmp_path):
    from furniture_colorizer.core import palette
    from PIL import Image

    assert bpy.ops.fcol.theme_from_image(filepath=str(_save_variant(tmp_path, "RGBA"))) == {"FINISHED"}
    theme = np.array(bpy.context.scene.fcol.theme())
    left = np.asarray(Image.open(PHOTO).convert("RGB"), dtype=float) / 255
    left = left[:, : left.shape[1] // 2]
    expected = palette.extract_palette(left, seed=0).colors
    # Within 8-bit rounding of the palette of the visible half alone.
    assert palette.palette_distance(theme, expected, "lab") / 5 < 3.0


def test_missing_or_corrupt_texture_library(cube, tmp_path):
    settings = bpy.context.scene.fcol
    before = _scene_state()
    settings.library_path = str(tmp_path / "nowhere")
    with pytest.raises(RuntimeError, match="no texture library"):
        bpy.ops.fcol.retexture_by_theme()
    corrupt = tmp_path / "corrupt"
    corrupt.mkdir()
    (corrupt / "library.json").write_text("{ not json")
    settings.library_path = str(corrupt)
    with pytest.raises(RuntimeError, match="corrupt"):
        bpy.ops.fcol.retexture_by_theme()
    (corrupt / "library.json").write_text(json.dumps({"schema": "furniture_colorizer.textures",
                                                      "schema_version": 1, "swatches": [{"id": "x"}]}))
    with pytest.raises(RuntimeError, match="corrupt"):
        bpy.ops.fcol.retexture_by_theme()
    settings.library_path = ""
    assert _scene_state() == before


def test_palette_datablock_round_trip_and_short_palette(cube):
    settings = bpy.context.scene.fcol
    bpy.ops.fcol.theme_from_hex(codes="#112233 #445566 #778899 #AABBCC #DDEEFF")
    saved = settings.theme()
    assert bpy.ops.fcol.theme_to_palette() == {"FINISHED"}
    assert bpy.ops.fcol.theme_to_palette() == {"FINISHED"}  # saving again reuses the datablock
    assert len([p for p in bpy.data.palettes if p.name.startswith("FCOL Theme")]) == 1
    bpy.ops.fcol.theme_from_hex(codes="#000000 #000000 #000000 #000000 #000000")
    assert bpy.ops.fcol.theme_from_palette() == {"FINISHED"}
    np.testing.assert_allclose(settings.theme(), saved, atol=1e-6)
    short = bpy.data.palettes.new("Short")
    short.colors.new().color = (1, 0, 0)
    settings.palette_source = short
    before = _scene_state()
    with pytest.raises(RuntimeError, match="needs 5"):
        bpy.ops.fcol.theme_from_palette()
    assert _scene_state() == before
