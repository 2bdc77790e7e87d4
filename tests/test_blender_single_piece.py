"""A real library sofa welded into one connected piece, colorized in Blender, gets its parts."""

import numpy as np
import pytest

bpy = pytest.importorskip("bpy")

from furniture_colorizer.bridge import colorization, library, mesh  # noqa: E402
from single_piece_mesh import ROOT, SOFA, joined, read  # noqa: E402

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


def _assign_in_edit_mode(obj, face, part):
    """Select one face in Edit Mode and Assign to Part, as the panel's user does."""
    import bmesh

    bpy.ops.object.mode_set(mode="EDIT")
    bpy.ops.mesh.select_all(action="DESELECT")
    edit = bmesh.from_edit_mesh(obj.data)
    edit.faces.ensure_lookup_table()
    edit.faces[face].select_set(True)
    bmesh.update_edit_mesh(obj.data)
    assert bpy.ops.fcol.assign_part(part=part) == {"FINISHED"}
    bpy.ops.object.mode_set(mode="OBJECT")


def _material_indices(obj):
    indices = np.empty(len(obj.data.polygons), dtype=np.int32)
    obj.data.polygons.foreach_get("material_index", indices)
    return indices


def test_assign_part_on_a_split_piece_moves_only_that_piece(one_piece_sofa):
    """The sofa is one connected piece: Assign to Part moves the selected face's labelled piece, not the sofa."""
    obj = one_piece_sofa
    assert bpy.ops.fcol.colorize_by_image(image_object=_sofa_render().id) == {"FINISHED"}
    before = _material_indices(obj)
    pieces = mesh.colorized_components(obj)
    assert len(np.unique(pieces)) >= 2 and mesh.polygon_components(obj).max() == 0
    face = int(np.argmax(np.bincount(pieces)[pieces] < len(pieces) // 2))  # a face of a piece under half the mesh
    piece = pieces == pieces[face]
    source = int(before[face])
    target = (source + 1) % len(obj.fcol.slots)

    _assign_in_edit_mode(obj, face, target)

    after = _material_indices(obj)
    assert (after[piece] == target).all()
    np.testing.assert_array_equal(after[~piece], before[~piece])  # the rest of the one piece stays
    assert 0 < piece.sum() < len(piece) // 2
    selected = np.zeros(len(obj.data.polygons), dtype=bool)
    obj.data.polygons.foreach_get("select", selected)
    np.testing.assert_array_equal(selected, piece)
    component = int(pieces[face])
    assert component in {c.index for c in obj.fcol.slots[target].components}
    assert component not in {c.index for c in obj.fcol.slots[source].components}
    assert bpy.ops.fcol.restore_originals() == {"FINISHED"}
    assert mesh.COLORIZED_COMPONENT_ATTRIBUTE not in obj.data.attributes


SHELVES = ROOT / "samples" / "scenes" / "models" / "shelves" / "shelves.obj"  # a glass shelf (d 0.55) welded to its frame


def test_assign_part_on_a_glass_pane_cut_from_its_frame_moves_only_the_pane(empty_scene):
    """The shelves' glass is one connected piece with the frame; segmentation cuts it off (glass_cut), and
    Assign to Part moves the pane alone."""
    from furniture_colorizer.bridge import scene_builder

    obj = scene_builder.import_obj_as_one(SHELVES, "Shelves")
    obj.fcol.category = "cabinet"  # the cabinets' renders have a glass part and three others
    bpy.context.view_layer.objects.active = obj
    obj.select_set(True)
    glass_slot = next(k for k, s in enumerate(obj.material_slots) if s.material.name.startswith("Material.001"))
    glass = _material_indices(obj) == glass_slot
    welded = mesh.polygon_components(obj)
    mixed = [c for c in np.unique(welded[glass]) if not glass[welded == c].all()]
    assert mixed  # glass and frame in one connected piece

    database = colorization.get_database()
    io = next(o for o in sorted(database.of_category("cabinet", "render"), key=lambda o: o.id)
              if any(p.material_category == "glass" for p in o.parts) and len(o.parts) >= 3)
    assert bpy.ops.fcol.colorize_by_image(image_object=io.id) == {"FINISHED"}
    before = _material_indices(obj)
    pieces = mesh.colorized_components(obj)
    face = int(np.flatnonzero(glass & np.isin(welded, mixed))[0])
    piece = pieces == pieces[face]
    whole = welded == welded[face]
    assert piece.sum() < whole.sum() and not piece[~glass].any()  # the pane is a piece of its own
    # A part neither the pane nor its frame is in, so moving the frame too would show.
    target = next(k for k in range(len(obj.fcol.slots)) if k not in set(before[whole].tolist()))

    _assign_in_edit_mode(obj, face, target)

    after = _material_indices(obj)
    assert (after[piece] == target).all()
    np.testing.assert_array_equal(after[~piece], before[~piece])  # the frame it is welded to stays
