"""Colorize from my photo, through the operator, on the sample room's armchair and a real product photo."""

from pathlib import Path

import numpy as np
import pytest

bpy = pytest.importorskip("bpy")

from furniture_colorizer.bridge import scene_builder  # noqa: E402

pytestmark = pytest.mark.blender

ROOT = Path(__file__).resolve().parents[1]
ROOM = ROOT / "samples" / "room" / "room.json"
PHOTO = ROOT.parent / "shared" / "data" / "photos" / "ikea" / "images" / "00000003_001.jpg"


@pytest.fixture
def armchair(empty_scene):
    objects = scene_builder.build_room(ROOM)
    for obj in objects:
        obj.fcol.category = obj.get("fcol_category", "NONE")
    chair = next(o for o in objects if o.fcol.category == "armchair")
    for obj in bpy.context.scene.objects:
        obj.select_set(obj == chair)
    bpy.context.view_layer.objects.active = chair
    return chair


def _state(obj):
    indices = np.empty(len(obj.data.polygons), dtype=np.int32)
    obj.data.polygons.foreach_get("material_index", indices)
    return [s.material.name if s.material else None for s in obj.material_slots], indices.tolist()


@pytest.mark.skipif(not PHOTO.is_file(), reason="the research photos are not beside the repository")
def test_a_product_photo_colorizes_the_armchair_and_says_how_sure_the_match_is(armchair):
    assert bpy.ops.fcol.colorize_from_photo(filepath=str(PHOTO)) == {"FINISHED"}
    state = armchair.fcol
    assert state.colorized_by == f"photo:{PHOTO.name}"
    assert 0.0 <= state.photo_match_confidence <= 1.0
    # One slot per photo part that some face takes (the armchair's classifier gives the sling to the frame).
    assert len(armchair.material_slots) == len(state.slots) >= 1
    materials = {s.material.name for s in armchair.material_slots if s.material}
    assert all(name.startswith("FCOL") for name in materials)
    assert bpy.ops.fcol.restore_originals() == {"FINISHED"}
    assert armchair.fcol.colorized_by == ""


# How far (CIELAB) a part's written colour may lie from the median colour of the photo pixels under it.
PHOTO_COLOUR_DELTA_E = 10.0


@pytest.mark.skipif(not PHOTO.is_file(), reason="the research photos are not beside the repository")
def test_each_part_takes_the_colour_the_photo_shows_under_it(armchair):
    """The dark frame and the rust arms of the photographed chair, each on its own part: a swap of the two
    parts' colours lies far outside the distance allowed."""
    from dev.eval.theme import written_slots
    from furniture_colorizer.bridge import images, label_views, library, segment
    from furniture_colorizer.core.palette import srgb_to_lab

    assert bpy.ops.fcol.colorize_from_photo(filepath=str(PHOTO)) == {"FINISHED"}
    # The same reading the operator made (seeded), for the photo pixels each role covers in the aligned view.
    photo = label_views.read_photo(armchair, "armchair", images.read_pixels(PHOTO), confirm=True)
    roles = list(segment.segment_object(armchair, "armchair")[0].roles)
    written = written_slots(armchair, library.get_library())
    photo_lab, written_lab = [], []
    for s, slot in enumerate(armchair.fcol.slots):
        under = np.zeros(photo.segmentation.image.shape[:2], bool)
        for role in slot.roles.split("+"):
            under |= photo.reading.role_masks[roles.index(role)]
        assert under.sum() >= 100, f"{slot.roles}: too few photo pixels to say what colour it is"
        photo_lab.append(srgb_to_lab(np.median(photo.segmentation.image[under], axis=0)))
        written_lab.append(srgb_to_lab(written[s][4]))
    distance = np.linalg.norm(np.array(written_lab)[:, None] - np.array(photo_lab)[None], axis=-1)
    assert len(distance) >= 2
    assert np.all(np.diag(distance) <= PHOTO_COLOUR_DELTA_E), distance  # each part: the photo's colour
    off_diagonal = distance[~np.eye(len(distance), dtype=bool)]
    assert np.all(off_diagonal > 2 * PHOTO_COLOUR_DELTA_E), distance  # and not another part's


def test_a_photo_with_nothing_in_it_changes_nothing(armchair, tmp_path):
    from PIL import Image

    blank = tmp_path / "blank.png"
    Image.fromarray(np.full((80, 120, 3), 128, np.uint8)).save(blank)
    before = _state(armchair)
    with pytest.raises(RuntimeError, match="no object to find"):
        bpy.ops.fcol.colorize_from_photo(filepath=str(blank))
    assert _state(armchair) == before
    with pytest.raises(RuntimeError, match="no such image file"):
        bpy.ops.fcol.colorize_from_photo(filepath=str(tmp_path / "missing.jpg"))
    assert _state(armchair) == before


def test_photos_are_read_top_row_first(tmp_path):
    from PIL import Image

    from furniture_colorizer.bridge import images

    top_red = np.zeros((40, 30, 3), np.uint8)
    top_red[:10] = (255, 0, 0)
    path = tmp_path / "top_red.png"
    Image.fromarray(top_red).save(path)
    pixels = images.read_pixels(path)
    assert pixels[0, 0, 0] > 0.9 and pixels[-1, 0, 0] < 0.1


def test_a_one_component_object_and_a_reference_with_more_parts_than_components(empty_scene):
    import json

    from furniture_colorizer.bridge import colorization, library

    bpy.ops.mesh.primitive_cube_add()
    cube = bpy.context.active_object
    cube.fcol.category = "sofa"
    db = colorization.get_database()
    image = max((o for o in db.image_objects.values() if o.category == "sofa" and o.source == "render"),
                key=lambda o: len(o.parts))
    assert len(image.parts) >= 3
    report = colorization.colorize_object(cube, "sofa", image, library=library.get_library())
    json.dumps(report)  # JSON-able
    indices = np.empty(len(cube.data.polygons), dtype=np.int32)
    cube.data.polygons.foreach_get("material_index", indices)
    assert len(set(indices.tolist())) == 1  # one component: one part, whichever wins
    # The parts no face falls in get no slot and no material.
    assert len(cube.material_slots) == len(cube.fcol.slots) == 1 and len(report["parts"]) == 1


def test_a_photos_parts_take_the_best_written_swatch_of_a_wider_pool(empty_scene):
    from dataclasses import replace

    from furniture_colorizer.bridge import colorization, library
    from furniture_colorizer.core import part_swatches

    lib = library.get_library()
    db = colorization.get_database()
    render = max((o for o in db.image_objects.values() if o.category == "sofa" and o.source == "render"),
                 key=lambda o: len(o.parts))
    photo = replace(render, id="photo:test.jpg", source="photo")  # the user's photo, with roles read
    wide = colorization.photo_plans(photo, lib)
    narrow = part_swatches.plan_parts(photo, lib)
    assert len(wide) == len(narrow) == len(render.parts)
    compared = [(w, n) for w, n in zip(wide, narrow) if n.matches]
    assert len(compared) >= 2, "the sofa's parts have swatch candidates to compare"
    for w, n in compared:
        distances = [m.distance for m in w.matches]
        assert distances == sorted(distances) and len(w.matches) == len(n.matches)
        assert w.match.distance <= n.match.distance + 1e-9  # the pool holds the narrow one's candidates


def test_the_operators_box_is_x_y_width_height_as_the_commands_and_its_older_corners_still_read(armchair):
    """Box is X, Y, width, height, as --box; the older corner form (left, top, right, bottom), as a script
    or a remembered value gives it, means the same box. The box named in the refusal is the photo's pixels."""
    picture = ROOT / "docs" / "images" / "colorize_sofa.png"  # 240x200
    outside = r"the box from \(200, 0\) to \(300, 50\) reaches outside the 240x200 photo"
    before = _state(armchair)
    with pytest.raises(RuntimeError, match=outside):
        bpy.ops.fcol.colorize_from_photo(filepath=str(picture), object_box=(200, 0, 100, 50))
    with pytest.raises(RuntimeError, match=outside):
        bpy.ops.fcol.colorize_from_photo(filepath=str(picture), box=(200, 0, 300, 50))
    assert _state(armchair) == before
    props = bpy.ops.fcol.colorize_from_photo.get_rna_type().properties
    assert "X (left), Y (top), width, height" in props["object_box"].description and props["box"].is_hidden
