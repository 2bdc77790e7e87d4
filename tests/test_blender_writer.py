"""The material writer on real meshes: components, per-part materials, UVs, tiling."""

from pathlib import Path

import numpy as np
import pytest

bpy = pytest.importorskip("bpy")

from furniture_colorizer.bridge import library, materials, mesh, scene_builder, uv  # noqa: E402

pytestmark = pytest.mark.blender

ROOM = Path(__file__).resolve().parents[1] / "samples" / "room" / "room.json"


@pytest.fixture
def sofa(empty_scene):
    objects = scene_builder.build_room(ROOM)
    return next(o for o in objects if o.get("fcol_category") == "sofa")


def _indices(obj):
    out = np.empty(len(obj.data.polygons), dtype=np.int32)
    obj.data.polygons.foreach_get("material_index", out)
    return out


def test_components_of_a_real_model(sofa):
    comps = mesh.polygon_components(sofa)
    assert len(comps) == len(sofa.data.polygons)
    assert comps.max() + 1 >= 3  # a Sweet Home 3D sofa is several separate pieces
    # Welding seams never splits a piece: without welding there are at least as many.
    from furniture_colorizer.core import components

    arrays = mesh.read_mesh(sofa.data)
    unwelded = components.polygon_components(arrays.vertices, arrays.loop_vertices, arrays.loop_starts,
                                             arrays.loop_totals, tolerance=1e-12)
    assert unwelded.max() >= comps.max()


def test_parts_get_their_materials_and_restore_is_exact(sofa):
    lib = library.get_library()
    before_names = [s.material.name for s in sofa.material_slots]
    before_indices = _indices(sofa)
    comps = mesh.polygon_components(sofa)
    parts = (comps % 2).astype(np.int32)  # two parts, alternating components
    mats = [materials.swatch_material(lib.swatches[0]), materials.swatch_material(lib.swatches[1])]
    materials.assign_parts(sofa, parts, mats)
    assert [s.material for s in sofa.material_slots] == mats
    np.testing.assert_array_equal(_indices(sofa), parts)
    # The same swatch twice is one datablock.
    assert materials.swatch_material(lib.swatches[0]) is mats[0]
    assert materials.restore_originals(sofa)
    assert [s.material.name for s in sofa.material_slots] == before_names
    np.testing.assert_array_equal(_indices(sofa), before_indices)
    assert materials.ORIGINAL_INDEX_ATTRIBUTE not in sofa.data.attributes
    assert uv.UV_LAYER not in sofa.data.uv_layers


def test_object_linked_slots_are_restored_with_their_link(empty_scene):
    bpy.ops.mesh.primitive_cube_add()
    cube = bpy.context.active_object
    data_mat, obj_mat = bpy.data.materials.new("Data"), bpy.data.materials.new("Object")
    cube.data.materials.append(data_mat)
    cube.material_slots[0].link = "OBJECT"
    cube.material_slots[0].material = obj_mat
    lib = library.get_library()
    materials.assign_slot(cube, 0, materials.swatch_material(lib.swatches[0]))
    materials.restore_originals(cube)
    assert cube.material_slots[0].link == "OBJECT"
    assert cube.material_slots[0].material == obj_mat
    assert cube.data.materials[0] == data_mat


def test_existing_uvs_are_kept_and_scaled_to_metres(empty_scene):
    bpy.ops.mesh.primitive_plane_add(size=2.0)  # 2 m x 2 m, its UV map spans 0..1
    plane = bpy.context.active_object
    assert uv.ensure_uv_layer(plane) == "existing"
    layer = plane.data.uv_layers[uv.UV_LAYER]
    uvs = np.array([d.uv[:] for d in layer.data])
    assert np.ptp(uvs[:, 0]) == pytest.approx(2.0, rel=1e-4)
    assert plane.data.uv_layers.active.name == "UVMap"  # the user's map stays active
    assert uv.ensure_uv_layer(plane) == "kept"


def test_missing_uvs_are_generated_with_xatlas(empty_scene):
    bpy.ops.mesh.primitive_cube_add(size=1.0)
    cube = bpy.context.active_object
    while cube.data.uv_layers:
        cube.data.uv_layers.remove(cube.data.uv_layers[0])
    assert uv.ensure_uv_layer(cube) == "xatlas"
    layer = cube.data.uv_layers[uv.UV_LAYER]
    uvs = np.array([d.uv[:] for d in layer.data])
    starts = np.array([p.loop_start for p in cube.data.polygons])
    totals = np.array([p.loop_total for p in cube.data.polygons])
    from furniture_colorizer.core import uv as core_uv

    areas = core_uv.polygon_uv_areas(uvs, starts, totals)
    assert np.all(areas > 0)
    assert areas.sum() == pytest.approx(6.0, rel=1e-3)  # one UV unit is one metre: 6 m^2 of cube


def test_swatch_material_tiles_at_the_swatch_size_with_category_physics(empty_scene):
    lib = library.get_library()
    metal = next(s for s in lib.swatches if s.category == "metal")
    mat = materials.swatch_material(metal)
    nodes = mat.node_tree.nodes
    scale = next(n for n in nodes if n.type == "VECT_MATH")
    assert scale.inputs["Scale"].default_value == pytest.approx(1.0 / metal.tile_size_m)
    assert next(n for n in nodes if n.type == "UVMAP").uv_map == uv.UV_LAYER
    bsdf = next(n for n in nodes if n.type == "BSDF_PRINCIPLED")
    assert bsdf.inputs["Metallic"].default_value == 1.0
    fabric = materials.swatch_material(next(s for s in lib.swatches if s.category == "fabric"))
    bsdf = next(n for n in fabric.node_tree.nodes if n.type == "BSDF_PRINCIPLED")
    assert bsdf.inputs["Sheen Weight"].default_value > 0


def test_a_restored_object_gets_the_same_layer_again_and_a_changed_one_a_new_one(sofa):
    """The layer is remembered by what it is made from: after Restore removes it the next write puts back the
    very same UVs, while a moved vertex or another scale makes it anew."""
    def layer_uvs(obj):
        layer = obj.data.uv_layers[uv.UV_LAYER]
        out = np.empty(len(layer.data) * 2, dtype=np.float32)
        layer.data.foreach_get("uv", out)
        return out

    uv.ensure_uv_layer(sofa)
    first = layer_uvs(sofa)
    uv.remove_uv_layer(sofa)
    uv._made.clear()
    uv.ensure_uv_layer(sofa)
    np.testing.assert_array_equal(layer_uvs(sofa), first)  # made again from scratch: the same
    remembered = len(uv._made)
    uv.remove_uv_layer(sofa)
    uv.ensure_uv_layer(sofa)
    assert len(uv._made) == remembered  # remembered, not made again
    np.testing.assert_array_equal(layer_uvs(sofa), first)

    uv.remove_uv_layer(sofa)
    sofa.scale = (2.0, 2.0, 2.0)
    bpy.context.view_layer.update()
    uv.ensure_uv_layer(sofa)
    assert len(uv._made) == remembered + 1
    doubled = layer_uvs(sofa)
    assert np.ptp(doubled) == pytest.approx(2.0 * np.ptp(first), rel=0.05)  # two metres where there was one

    uv.remove_uv_layer(sofa)
    sofa.scale = (1.0, 1.0, 1.0)
    sofa.data.vertices[0].co.x += 0.5
    bpy.context.view_layer.update()
    uv.ensure_uv_layer(sofa)
    assert len(uv._made) == remembered + 2
