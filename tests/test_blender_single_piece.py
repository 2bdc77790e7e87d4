"""A real library sofa welded into one connected piece, colorized in Blender, gets its parts."""

import numpy as np
import pytest

bpy = pytest.importorskip("bpy")

from furniture_colorizer.bridge import colorization, library, mesh  # noqa: E402
from single_piece_mesh import SOFA, joined, read  # noqa: E402

pytestmark = pytest.mark.blender


@pytest.fixture
def one_piece_sofa(empty_scene):
    vertices, triangles = read(SOFA)
    welded = joined(vertices, triangles) / 100.0  # the file's centimetres as metres
    data = bpy.data.meshes.new("OnePieceSofa")
    data.from_pydata(welded.tolist(), [], triangles.tolist())
    data.validate()
    obj = bpy.data.objects.new("OnePieceSofa", data)
    bpy.context.collection.objects.link(obj)
    obj.fcol.category = "sofa"
    bpy.context.view_layer.update()
    obj.select_set(True)
    bpy.context.view_layer.objects.active = obj
    return obj


def _sofa_render():
    """A render whose parts tell the frame from the cushions (seat or back)."""
    database = colorization.get_database()
    for o in sorted(database.of_category("sofa", "render"), key=lambda o: o.id):
        frame = next((k for k, p in enumerate(o.parts) if "frame" in p.roles), None)
        cushions = {k for k, p in enumerate(o.parts) if {"seat", "back"} & set(p.roles)}
        if frame is not None and cushions - {frame}:
            return o
    pytest.fail("the database has no sofa render that tells the frame from the cushions")


def test_one_piece_sofa_is_colorized_in_several_parts(one_piece_sofa):
    obj = one_piece_sofa
    assert mesh.polygon_components(obj).max() == 0  # Blender sees one connected piece
    io = _sofa_render()
    assert bpy.ops.fcol.colorize_by_image(image_object=io.id) == {"FINISHED"}
    indices = np.empty(len(obj.data.polygons), dtype=np.int32)
    obj.data.polygons.foreach_get("material_index", indices)
    assert len(obj.material_slots) >= 2 and len(np.unique(indices)) >= 2
    assert "labelled face by face" in obj.fcol.colorize_note
    report = colorization.colorize_object(obj, "sofa", io, library=library.get_library())
    assert sum(1 for p in report["parts"] if p["components"]) >= 2
    assert bpy.ops.fcol.restore_originals() == {"FINISHED"}
    assert len(obj.material_slots) == 0
