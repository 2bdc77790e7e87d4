"""bridge/segment.py remembers meshes' triangles and segmentations: the same results as reading afresh."""

from pathlib import Path

import numpy as np
import pytest

bpy = pytest.importorskip("bpy")

from furniture_colorizer.bridge import colorization, evidence, scene_builder, segment  # noqa: E402
from furniture_colorizer.core import segmentation as core_segmentation  # noqa: E402

pytestmark = pytest.mark.blender

ROOM = Path(__file__).resolve().parents[1] / "samples" / "room" / "room.json"


@pytest.fixture
def room(empty_scene):
    segment.clear_caches()
    objects = scene_builder.build_room(ROOM)
    yield {obj.name: obj for obj in objects if obj.type == "MESH"}
    segment.clear_caches()


def _read_afresh(obj):
    """What triangles_of read before it remembered anything: the RNA reads of the loop triangles."""
    mesh = obj.data
    mesh.calc_loop_triangles()
    n = len(mesh.loop_triangles)
    triangles = np.empty(n * 3, dtype=np.int32)
    mesh.loop_triangles.foreach_get("vertices", triangles)
    polygon = np.empty(n, dtype=np.int32)
    mesh.loop_triangles.foreach_get("polygon_index", polygon)
    vertices = np.empty(len(mesh.vertices) * 3, dtype=np.float32)
    mesh.vertices.foreach_get("co", vertices)
    scale = np.array(obj.matrix_world.to_scale(), dtype=np.float64)
    return vertices.reshape(-1, 3) * scale, triangles.reshape(-1, 3), polygon


def _segment_afresh(obj, category, parts):
    vertices, triangles, polygon = _read_afresh(obj)
    seg = core_segmentation.segment(vertices, triangles, category, segment.get_classifiers(), parts=parts,
                                    cache=segment.feature_cache(), face_classifiers=segment.get_face_classifiers(),
                                    evidence=evidence.object_evidence(obj, polygon))
    polygon_component = np.zeros(len(obj.data.polygons), dtype=np.int64)
    polygon_component[polygon] = seg.tri_component
    return seg, polygon_component


def _same(a, b):
    assert a.roles == b.roles and a.parts == b.parts and a.note == b.note
    for name in ("tri_component", "component_area", "role_scores", "component_role", "component_part", "confidence",
                 "glass"):
        x, y = getattr(a, name), getattr(b, name)
        assert (x is None and y is None) or np.array_equal(x, y), name


def _parts(category):
    io = sorted(colorization.get_database().of_category(category, "render"), key=lambda o: o.id)[0]
    return [p.roles for p in io.parts]


def test_remembered_reads_and_segmentations_equal_fresh_ones(room):
    for obj in room.values():
        fresh = _read_afresh(obj)
        for _ in range(2):  # read, then found again
            got = segment.triangles_of(obj)
            for x, y in zip(got, fresh):
                assert np.array_equal(x, y)
    sofa = room["Sofa"]
    parts = _parts("sofa")
    first = segment.segment_object(sofa, "sofa", parts=parts)
    again = segment.segment_object(sofa, "sofa", parts=parts)
    assert again[0] is first[0]  # remembered
    expected = _segment_afresh(sofa, "sofa", parts)
    _same(first[0], expected[0])
    assert np.array_equal(first[1], expected[1])
    # Shared results cannot be changed by a caller.
    with pytest.raises(ValueError):
        first[1][0] = 1
    # Without the image's parts: another segmentation.
    plain = segment.segment_object(sofa, "sofa")
    assert plain[0] is not first[0] and plain[0].parts is None
    _same(plain[0], _segment_afresh(sofa, "sofa", None)[0])


def test_an_edited_mesh_is_read_and_segmented_again(room):
    sofa = room["Sofa"]
    parts = _parts("sofa")
    before = segment.segment_object(sofa, "sofa", parts=parts)
    vertices_before = segment.triangles_of(sofa)[0]
    sofa.data.vertices[0].co.z += 0.05  # moved: the positions differ
    moved = segment.triangles_of(sofa)[0]
    assert not np.array_equal(moved, vertices_before)
    assert np.array_equal(moved, _read_afresh(sofa)[0])
    after = segment.segment_object(sofa, "sofa", parts=parts)
    assert after[0] is not before[0]
    _same(after[0], _segment_afresh(sofa, "sofa", parts)[0])

    # Scaled: the features see the scaled vertices, so it is another segmentation.
    sofa.scale = (2.0, 2.0, 2.0)
    bpy.context.view_layer.update()
    scaled = segment.segment_object(sofa, "sofa", parts=parts)
    assert scaled[0] is not after[0]
    _same(scaled[0], _segment_afresh(sofa, "sofa", parts)[0])

    # A face triangulated otherwise (a quad cut into two triangles): new triangles.
    import bmesh

    bm = bmesh.new()
    bm.from_mesh(sofa.data)
    quads = [f for f in bm.faces if len(f.verts) == 4]
    assert quads
    bmesh.ops.triangulate(bm, faces=quads[:1], quad_method="ALTERNATE")
    bm.to_mesh(sofa.data)
    bm.free()
    for x, y in zip(segment.triangles_of(sofa), _read_afresh(sofa)):
        assert np.array_equal(x, y)


def test_meshes_of_one_geometry_share_a_segmentation(room):
    sofa = room["Sofa"]
    twin = sofa.copy()
    twin.data = sofa.data.copy()
    bpy.context.scene.collection.objects.link(twin)
    parts = _parts("sofa")
    a = segment.segment_object(sofa, "sofa", parts=parts)
    b = segment.segment_object(twin, "sofa", parts=parts)
    assert b[0] is a[0]
    assert np.array_equal(b[1], _segment_afresh(twin, "sofa", parts)[1])


def test_copies_whose_materials_differ_only_by_name_are_segmented_once(empty_scene, monkeypatch):
    """The meeting room's chairs: one mesh, materials named per copy. One segmentation serves them all,
    each with its own materials' names in what the evidence says."""
    objects = scene_builder.build_room(ROOM.parents[2] / "samples" / "scenes" / "meeting_room" / "scene.json")
    chairs = [o for o in objects if o.get("fcol_category") == "chair"][:3]
    digests = {evidence.object_evidence(c, segment.mesh_geometry(c.data).tri_polygon).digest() for c in chairs}
    assert len(digests) == 3  # the copies' materials do differ, by name
    segment.clear_caches()
    made = []
    real = segment._kept_or_segmented
    monkeypatch.setattr(segment, "_kept_or_segmented", lambda *a: made.append(a) or real(*a))
    results = [segment.segment_object(c, "chair")[0] for c in chairs]
    assert len(made) == 1
    for chair, result in zip(chairs, results):
        assert np.array_equal(result.role_scores, results[0].role_scores)
        if result.evidence is not None:
            names = {s.material.name for s in chair.material_slots if s.material}
            assert set(result.evidence.names) <= names, (chair.name, result.evidence.names)
