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


def _meeting_room_shelves():
    objects = scene_builder.build_room(ROOM.parents[2] / "samples" / "scenes" / "meeting_room" / "scene.json")
    return [o for o in objects if o.get("fcol_category") == "bookcase"]


def _has_own_evidence(obj, result) -> bool:
    """Whether the result's per-component evidence is what the object's own materials say, derived afresh."""
    from dataclasses import fields

    from furniture_colorizer.core import evidence as core_evidence

    own = evidence.object_evidence(obj, segment.mesh_geometry(obj.data).tri_polygon)
    fresh = core_evidence.component_evidence(own, result.tri_component, len(result.component_area))
    for f in fields(fresh):
        x, y = getattr(result.evidence, f.name), getattr(fresh, f.name)
        if isinstance(y, np.ndarray):
            if not np.array_equal(x, y, equal_nan=y.dtype.kind == "f"):
                return False
        elif x != y:
            return False
    return True


def test_a_copy_gets_its_own_evidence_once_and_anew_when_its_materials_change(empty_scene):
    """The meeting room's shelves: one mesh, materials named per copy ("Blanc", "Blanc.001"). The second
    copy's segmentation, with its own names, is the very same object each time (what is remembered of its
    photo matches is keyed by it), and a renamed material gives one with the new name."""
    first, copy = _meeting_room_shelves()
    segment.clear_caches()
    a = segment.segment_object(first, "bookcase")[0]
    b = segment.segment_object(copy, "bookcase")[0]
    assert b is not a and b.evidence is not None
    assert segment.segment_object(copy, "bookcase")[0] is b
    assert _has_own_evidence(copy, b)
    assert np.array_equal(b.role_scores, a.role_scores)

    material = next(s.material for s in copy.material_slots if s.material.name.startswith("Blanc"))
    material.name = "Blanc.099"  # decides the same: the segmentation is shared, the names are the copy's
    renamed = segment.segment_object(copy, "bookcase")[0]
    assert renamed is not b and "Blanc.099" in renamed.evidence.names
    assert _has_own_evidence(copy, renamed)
    assert segment.segment_object(first, "bookcase")[0] is a


def test_remembered_evidence_digests_follow_the_materials(empty_scene):
    """segment._digests keeps an evidence's digests by its materials' fields: a material turned glass
    (another class) gets the digests computed afresh, and so another segmentation."""
    first, _ = _meeting_room_shelves()
    segment.clear_caches()
    before = segment.segment_object(first, "bookcase")[0]
    ev = evidence.object_evidence(first, segment.mesh_geometry(first.data).tri_polygon)
    assert segment._digests(ev) == (ev.decision_digest(), ev.digest())
    material = next(s.material for s in first.material_slots if s.material.name == "Blanc")
    material.name = "Glass"
    changed = evidence.object_evidence(first, segment.mesh_geometry(first.data).tri_polygon)
    assert changed.decision_digest() != ev.decision_digest()
    assert segment._digests(changed) == (changed.decision_digest(), changed.digest())
    after = segment.segment_object(first, "bookcase")[0]
    assert after is not before
    _same(after, _segment_afresh(first, "bookcase", None)[0])
