"""What a warm Recommend keeps in memory gives what computing afresh gives, and follows a changed input.

The meeting room's two shelves are copies of one model with materials named
per copy: their photo states resolve to the very same objects (what the theme
adapter keeps of them is then shared), and an edited mesh is matched again.
A Recommend checks each swatch file once, and the next one sees a file
changed since.
"""

import hashlib
import shutil
from pathlib import Path

import numpy as np
import pytest

bpy = pytest.importorskip("bpy")

from furniture_colorizer import app  # noqa: E402
from furniture_colorizer.app import recommend as app_recommend  # noqa: E402
from furniture_colorizer.bridge import colorization, materials, recommend, scene_builder, segment  # noqa: E402
from furniture_colorizer.core import photo_match  # noqa: E402

pytestmark = pytest.mark.blender

ROOT = Path(__file__).resolve().parents[1]
MEETING_ROOM = ROOT / "samples" / "scenes" / "meeting_room" / "scene.json"
BEDROOM = ROOT / "samples" / "scenes" / "bedroom" / "scene.json"
PHOTOS = 24  # of the bookcase's photo image objects, enough to hold several matches


@pytest.fixture
def room(empty_scene):
    segment.clear_caches()
    objects = scene_builder.build_room(MEETING_ROOM)
    for obj in objects:
        obj.fcol.category = obj.get("fcol_category", "NONE")
    yield {o.name: o for o in objects if o.type == "MESH"}
    segment.clear_caches()


def _photos(category):
    db = colorization.get_database()
    return [o for o in sorted(db.of_category(category), key=lambda o: o.id) if not o.parts[0].roles][:PHOTOS]


def _matched_afresh(obj, category, photo):
    """The roles of each part of the photo as match_photo_parts gives them on the object's mesh now."""
    seg, _ = segment.segment_object(obj, category)
    vertices, triangles, _ = segment.triangles_of(obj)
    stats = photo_match.role_stats(vertices, triangles, seg.tri_component, seg.component_role, seg.roles)
    match = photo_match.match_photo_parts(colorization._photo_match_inputs(photo), stats)
    return tuple(tuple(r) for r in match.parts)


def test_copies_resolve_a_photo_to_the_same_objects_and_an_edited_mesh_again(room):
    first, copy = room["Shelves 1"], room["Shelves 2"]
    photos = _photos("bookcase")
    a = colorization.resolve_parts(first, "bookcase", photos)
    b = colorization.resolve_parts(copy, "bookcase", photos)
    assert segment.segment_object(first, "bookcase")[0] is not segment.segment_object(copy, "bookcase")[0]
    for photo, x, y in zip(photos, a, b):
        assert x is y  # one object per photo and roles
        assert x is not photo and tuple(p.roles for p in x.parts) == _matched_afresh(copy, "bookcase", photo)

    # The copy's mesh squashed to a third of its height: its roles and their heights change, so it is
    # segmented and matched again; what it resolves to is what matching the edited mesh gives.
    co = np.empty(len(copy.data.vertices) * 3, dtype=np.float32)
    copy.data.vertices.foreach_get("co", co)
    co = co.reshape(-1, 3)
    co[:, 2] *= 0.3
    copy.data.vertices.foreach_set("co", co.ravel())
    copy.data.update()
    edited = colorization.resolve_parts(copy, "bookcase", photos)
    assert segment.segment_object(copy, "bookcase")[0] is not segment.segment_object(first, "bookcase")[0]
    changed = 0
    for photo, old, new in zip(photos, b, edited):
        roles = tuple(p.roles for p in new.parts)
        assert roles == _matched_afresh(copy, "bookcase", photo)
        changed += roles != tuple(p.roles for p in old.parts)
    assert changed  # the edit did change some matches: they were not found in memory
    assert all(x is y for x, y in zip(a, colorization.resolve_parts(first, "bookcase", photos)))


def _shape_afresh(mesh):
    """mesh_shape as it read the positions before it kept them: through the vertices, as float64."""
    co = np.empty(len(mesh.vertices) * 3, dtype=np.float64)
    mesh.vertices.foreach_get("co", co)
    digest = hashlib.blake2b((np.round(co, 4) + 0.0).tobytes(), digest_size=16).hexdigest()
    return len(mesh.vertices), len(mesh.polygons), digest


def test_a_mesh_shape_is_the_one_read_afresh_and_follows_an_edit(room):
    chairs = [o for o in room.values() if o.get("fcol_category") == "chair"]
    shapes = {recommend.mesh_shape(o.data) for o in chairs}
    assert shapes == {_shape_afresh(o.data) for o in chairs} and len(shapes) == 1  # copies of one chair
    moved = chairs[1]
    moved.data.vertices[0].co.x += 0.01  # one centimetre: another shape
    moved.data.update()
    assert recommend.mesh_shape(moved.data) == _shape_afresh(moved.data) != next(iter(shapes))
    assert recommend.mesh_shape(chairs[0].data) == next(iter(shapes))
    groups = recommend.matching_groups([recommend.Node(o.name, "chair") for o in chairs], {o.name: o for o in chairs})
    assert sorted(len(g) for g in groups) == [len(chairs) - 1]  # the edited chair matches the others no more


@pytest.fixture
def bedroom(empty_scene, tmp_path):
    """The sample bedroom on a copy of the texture library (the test changes one of its files)."""
    library = tmp_path / "textures"
    shutil.copytree(ROOT / "database" / "textures", library)
    settings = bpy.context.scene.fcol
    settings.library_path = str(library)
    settings.theme_strength = 1.0
    objects = scene_builder.build_room(BEDROOM)
    for obj in objects:
        obj.fcol.category = obj.get("fcol_category", "NONE")
    return {"objects": objects, "options": app.Options.from_settings(settings), "library": library}


def _worn_swatch_materials(objects):
    return {s.material for o in objects if o.type == "MESH" for s in o.material_slots
            if s.material is not None and materials.SWATCH_ID in s.material}


def _image_of(material):
    return next(n.image for n in material.node_tree.nodes if n.type == "TEX_IMAGE")


def _file_of(material) -> Path:
    return Path(bpy.path.abspath(_image_of(material).filepath))


def test_a_recommend_checks_each_swatch_file_once_and_the_next_sees_it_changed(bedroom, monkeypatch):
    from PIL import Image

    theme = [(0.1, 0.2, 0.3), (0.25, 0.5, 0.7), (0.5, 0.65, 0.8), (0.86, 0.9, 0.93), (0.16, 0.6, 0.56)]
    scene, options = bpy.context.scene, bedroom["options"]
    app_recommend.recommend([], theme, options, scene=scene)
    worn = _worn_swatch_materials(bedroom["objects"])
    files = {_file_of(m) for m in worn}
    assert files and all(f.is_relative_to(bedroom["library"]) for f in files)

    stamped = []
    real_stamp = materials._file_stamp
    monkeypatch.setattr(materials, "_file_stamp", lambda path: stamped.append(Path(path)) or real_stamp(path))
    app_recommend.recommend([], theme, options, scene=scene)  # the same theme: the same materials, found again
    assert _worn_swatch_materials(bedroom["objects"]) == worn
    assert len(stamped) == len(set(stamped)) and set(stamped) == files  # once each, all of them
    assert materials._checked is None  # only while an action checks and writes

    # The library updated since: the materials showing the changed file are made anew, from the new pixels.
    material = max(worn, key=lambda m: m.name)
    path = _file_of(material)
    showing = {m: m[materials.MATERIAL_KEY] for m in worn if _file_of(m) == path}
    kept = {m for m in worn if m not in showing}
    with Image.open(path) as picture:
        inverted = Image.eval(picture.convert("RGB"), lambda v: 255 - v)
        inverted.save(path, format=picture.format or "PNG")
    app_recommend.recommend([], theme, options, scene=scene)
    now = _worn_swatch_materials(bedroom["objects"])
    expected = np.asarray(inverted, dtype=np.float32).mean() / 255
    for key in showing.values():
        rebuilt = next(m for m in now if m.get(materials.MATERIAL_KEY) == key)
        assert rebuilt not in showing and rebuilt[materials.IMAGE_STAMP] == real_stamp(path)
        image = _image_of(rebuilt)
        pixels = np.empty(len(image.pixels), dtype=np.float32)
        image.pixels.foreach_get(pixels)
        assert abs(pixels.reshape(-1, image.channels)[:, :3].mean() - expected) < 0.02
    assert {m for m in now if _file_of(m) != path} == kept  # the unchanged files' materials, reused


def test_the_purge_removes_the_unused_swatch_materials_and_only_their_unused_images(empty_scene):
    """purge_unused_swatch_materials removes them all at once: the same ones as one by one."""
    from furniture_colorizer.bridge import library

    one_per_file = list({str(s.image_path): s for s in library.get_library().swatches}.values())
    shared, alone, worn_one = one_per_file[:3]
    plain = materials.swatch_material(shared)
    tinted = materials.swatch_material(shared, tint=(0.5, 0.4, 0.3))  # one image, two materials
    lonely = materials.swatch_material(alone)
    worn = materials.swatch_material(worn_one)
    mesh = bpy.data.meshes.new("wearer")
    mesh.materials.append(worn)
    kept_image = _image_of(lonely)
    kept_image.use_fake_user = True  # the user keeps it
    user_material = bpy.data.materials.new("the user's own, unused")
    names = {m.name for m in (plain, tinted, lonely)}
    images = {_image_of(plain).name}
    materials.purge_unused_swatch_materials()
    assert not names & {m.name for m in bpy.data.materials}
    assert worn.name in bpy.data.materials and user_material.name in bpy.data.materials
    assert not images & {i.name for i in bpy.data.images}  # its two materials gone, nobody uses it
    assert kept_image.name in bpy.data.images and _image_of(worn).name in bpy.data.images
