"""What a warm Recommend keeps in memory gives what computing afresh gives, and follows a changed input.

The meeting room's two shelves are copies of one model with materials named
per copy: their photo states resolve to the very same objects (what the theme
adapter keeps of them is then shared), and an edited mesh is matched again.
"""

import hashlib
from pathlib import Path

import numpy as np
import pytest

bpy = pytest.importorskip("bpy")

from furniture_colorizer.bridge import colorization, recommend, scene_builder, segment  # noqa: E402
from furniture_colorizer.core import photo_match  # noqa: E402

pytestmark = pytest.mark.blender

ROOT = Path(__file__).resolve().parents[1]
MEETING_ROOM = ROOT / "samples" / "scenes" / "meeting_room" / "scene.json"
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
