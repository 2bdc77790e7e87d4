"""The application layer: one implementation per action, called by the operators and the headless commands.

Each test drives the real Blender on the real sample room; the operators and
app/ must give the same scene, and the scope defects stay fixed.
"""

import threading
from pathlib import Path

import numpy as np
import pytest

bpy = pytest.importorskip("bpy")

from furniture_colorizer import app  # noqa: E402
from furniture_colorizer.app import colorize, recommend, result  # noqa: E402
from furniture_colorizer.bridge import colorization, scene_builder  # noqa: E402
from furniture_colorizer.core.errors import ColorizerError  # noqa: E402

pytestmark = pytest.mark.blender

ROOT = Path(__file__).resolve().parents[1]
ROOM = ROOT / "samples" / "room" / "room.json"
LIVING = ROOT / "samples" / "scenes" / "living_room" / "scene.json"
PHOTO = ROOT.parent / "shared" / "data" / "photos" / "ikea" / "images" / "00000003_001.jpg"
SOFA_PICTURE = ROOT / "docs" / "images" / "colorize_sofa.png"  # a render of the colorized sample sofa
THEME = "#264653 #2A9D8F #E9C46A #F4A261 #E76F51"


def _select(objects, active=None):
    for obj in bpy.context.view_layer.objects:
        obj.select_set(obj in objects)
    bpy.context.view_layer.objects.active = active or (objects[0] if objects else None)


@pytest.fixture
def room(empty_scene):
    objects = scene_builder.build_room(ROOM)
    _select(objects)
    assert bpy.ops.fcol.guess_object_categories() == {"FINISHED"}
    return {obj.name: obj for obj in objects}


def _look(objects):
    """What the user sees of each object: its slots' materials and every polygon's slot."""
    state = {}
    for obj in objects:
        indices = np.empty(len(obj.data.polygons), dtype=np.int32)
        obj.data.polygons.foreach_get("material_index", indices)
        state[obj.name] = ([s.material.name if s.material else None for s in obj.material_slots], indices.tolist())
    return state


def _sofa_image():
    db = colorization.get_database()
    return sorted((o for o in db.of_category("sofa", "render") if len(o.parts) >= 2), key=lambda o: o.id)[0]


def test_the_operator_and_the_app_give_the_same_scene(room):
    sofa = room["Sofa"]
    ident = _sofa_image().id
    _select([sofa])
    assert bpy.ops.fcol.colorize_by_image(image_object=ident) == {"FINISHED"}
    by_operator = _look([sofa])
    assert bpy.ops.fcol.restore_originals() == {"FINISHED"}
    done = colorize.by_image([sofa], ident, app.Options())
    assert _look([sofa]) == by_operator
    assert done.changed == ["Sofa"] and done.reports["Sofa"]["image_object"] == ident
    assert done.timings["plan"] > 0 and done.timings["write"] > 0
    assert done.as_json()["action"] == "colorize_by_image"


def test_notices_are_data_not_message_text(room):
    """A bookcase image with a glass part, and a sofa it refuses: a SKIPPED notice, whatever its wording. The
    glass is written as a flat transmissive colour, as glass is (core/materials.FLAT_BY_NATURE): no FLAT_COLOR."""
    db = colorization.get_database()
    io = next(o for o in sorted(db.of_category("bookcase", "render"), key=lambda o: o.id)
              if any(p.material_category == "glass" for p in o.parts))
    done = colorize.by_image([room["Bookcase"], room["Sofa"]], io.id, app.Options())  # the sofa is refused
    kinds = {n.kind for n in done.notices}
    assert result.FLAT_COLOR not in kinds
    glass = [s for s in room["Bookcase"].fcol.slots if s.category == "glass"]
    assert glass and not glass[0].swatch_id  # the bookcase's own glass panes, written flat
    assert result.SKIPPED in kinds and done.changed == ["Bookcase"]
    assert all(n.is_warning for n in done.notices if n.kind == result.SKIPPED)


def test_the_fcol_category_property_is_a_category_everywhere(empty_scene):
    """Scene generators tag objects with obj["fcol_category"]: the panel's actions honour it as the tools did."""
    objects = scene_builder.build_room(ROOM)
    sofa = next(o for o in objects if o.name == "Sofa")
    sofa.fcol.category = "NONE"
    sofa["fcol_category"] = "sofa"
    assert colorization.object_category(sofa) == "sofa"
    _select([sofa])
    assert bpy.ops.fcol.colorize_by_image(image_object=_sofa_image().id) == {"FINISHED"}
    assert sofa.fcol.colorized_by == _sofa_image().id


def test_recommend_with_only_non_meshes_selected_changes_nothing(room):
    camera = bpy.data.objects.new("Camera", bpy.data.cameras.new("Camera"))
    bpy.context.scene.collection.objects.link(camera)
    before = _look(room.values())
    _select([camera])
    with pytest.raises(RuntimeError, match="No mesh among the selected objects"):
        bpy.ops.fcol.recommend_scheme()
    assert _look(room.values()) == before and len(bpy.context.scene.fcol.scheme_samples) == 0


def test_a_successful_recommend_in_a_room_with_walls_is_no_warning(room, capfd):
    assert bpy.ops.fcol.theme_from_hex(codes=THEME) == {"FINISHED"}
    _select([])
    capfd.readouterr()
    assert bpy.ops.fcol.recommend_scheme() == {"FINISHED"}
    printed = capfd.readouterr().out
    assert "Info: Recommended a scheme" in printed and "Warning:" not in printed
    done = recommend.recommend([], bpy.context.scene.fcol.theme(), app.Options(), scene=bpy.context.scene)
    kinds = {n.kind: n for n in done.notices}
    assert result.NOT_A_NODE in kinds and not kinds[result.NOT_A_NODE].is_warning
    assert "Wall" in kinds[result.NOT_A_NODE].text


@pytest.mark.skipif(not PHOTO.is_file(), reason="the research photos are not beside the repository")
def test_colorize_from_photo_with_everything_selected_leaves_walls_and_floor(room):
    surfaces = [o for o in room.values() if o.fcol.category in ("wall", "floor")]
    assert surfaces
    before = _look(surfaces)
    _select(list(room.values()))
    assert bpy.ops.fcol.colorize_from_photo(filepath=str(PHOTO)) == {"FINISHED"}
    assert _look(surfaces) == before
    assert all(not o.fcol.colorized_by for o in surfaces)


def test_stopping_recommend_keeps_the_best_sample_so_far(empty_scene):
    objects = scene_builder.build_room(LIVING)
    _select(objects)
    assert bpy.ops.fcol.guess_object_categories() == {"FINISHED"}
    scene = bpy.context.scene
    job = recommend.start([], [(0.2, 0.3, 0.3)] * 5, app.Options(scheme_max_sweeps=100000, scheme_max_seconds=60),
                          scene=scene)
    seen = threading.Event()

    def progress(fraction):
        seen.set()
        return True

    worker = threading.Thread(target=job.sample, args=(progress,))
    worker.start()
    assert seen.wait(30)
    job.stop()  # what Esc does in the modal operator
    worker.join(30)
    assert not worker.is_alive()
    done = recommend.finish(job)
    assert done.data["cancelled"] and result.CANCELLED in {n.kind for n in done.notices}
    assert len(scene.fcol.scheme_samples) >= 1 and done.changed
    assert done.data["sweeps"] < 100000


def test_options_reject_what_the_panel_cannot_hold():
    for bad in ({"seed": -1}, {"seed": "abc"}, {"scheme_count": 0}, {"color_space": "hsv"},
                {"scheme_gamma": -1.0}):
        with pytest.raises(ColorizerError):
            app.Options(**bad)


def test_a_database_path_that_is_no_database_is_refused(room, tmp_path):
    settings = bpy.context.scene.fcol
    before = _look(room.values())
    for bad in (str(tmp_path), str(tmp_path / "nowhere"), "/"):
        settings.database_path = bad
        try:
            with pytest.raises(RuntimeError, match="database"):
                bpy.ops.fcol.colorize_by_image(image_object=_sofa_image().id)
        finally:
            settings.database_path = ""
    assert _look(room.values()) == before


@pytest.mark.skipif(not PHOTO.is_file(), reason="the research photos are not beside the repository")
def test_colorize_from_photo_reads_the_best_fitting_view_and_saves_the_mask(room, tmp_path):
    armchair = room["Armchair"]
    _select([armchair])
    mask = tmp_path / "read.png"
    done = colorize.from_photo([armchair], PHOTO, app.Options(), mask_path=mask)
    data = done.data["aligned"]["Armchair"]
    assert 0.0 <= data["iou"] <= 1.0 and data["view"]["azimuth"] is not None
    assert sum(data["role_pixels"].values()) > 0 and Path(data["mask"]).is_file()
    assert mask.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert armchair.fcol.photo_match_confidence == pytest.approx(min(data["iou"], 1.0))


@pytest.mark.skipif(not PHOTO.is_file(), reason="the research photos are not beside the repository")
def test_a_refused_colorize_from_photo_writes_no_mask(room, tmp_path):
    """The photo fits, but no swatch image of the library loads: refused at the swatch check, after the photo
    was read; the mask asked for is not written, nor anything beside it."""
    import shutil

    library = tmp_path / "textures"
    shutil.copytree(ROOT / "database" / "textures", library)
    for image in (library / "images").iterdir():
        data = image.read_bytes()
        image.write_bytes(data[: len(data) * 2 // 3])
    masks = tmp_path / "masks"
    masks.mkdir()
    armchair = room["Armchair"]
    _select([armchair])
    before = _look([armchair])
    with pytest.raises(ColorizerError, match="swatch image .* cannot be read"):
        colorize.from_photo([armchair], PHOTO, app.Options(library_path=str(library)), mask_path=masks / "read.png")
    assert list(masks.iterdir()) == [] and _look([armchair]) == before
    # asked for in folders that are not there yet: they are not left behind either
    with pytest.raises(ColorizerError, match="swatch image .* cannot be read"):
        colorize.from_photo([armchair], PHOTO, app.Options(library_path=str(library)),
                            mask_path=masks / "new" / "deeper" / "read.png")
    assert list(masks.iterdir()) == [] and _look([armchair]) == before


def test_a_photo_of_something_else_is_refused_unless_confirmed(room):
    """A sofa's picture for the lamp: no view of the lamp fits its outline, so nothing changes unless confirmed."""
    lamp = room["Lamp"]
    before = _look([lamp])
    with pytest.raises(ColorizerError, match="confirm"):
        colorize.from_photo([lamp], SOFA_PICTURE, app.Options())
    assert _look([lamp]) == before and not lamp.fcol.colorized_by
    done = colorize.from_photo([lamp], SOFA_PICTURE, app.Options(), confirm=True)
    assert done.changed == ["Lamp"] and done.data["aligned"]["Lamp"]["iou"] < 0.6
    assert result.LOW_CONFIDENCE in {n.kind for n in done.notices}


def test_with_several_objects_selected_a_photo_colorizes_those_it_fits(room):
    lamp, sofa = room["Lamp"], room["Sofa"]
    before = _look([lamp])
    done = colorize.from_photo([lamp, sofa], SOFA_PICTURE, app.Options())
    assert done.changed == ["Sofa"] and _look([lamp]) == before
    assert any(n.kind == result.SKIPPED and n.objects == ("Lamp",) for n in done.notices)
