"""Welding is relative to the mesh's size and blind to its place: a real model in millimetres, metres or
micrometres, at the origin or far from it, has the same pieces.

The tolerance is a share of the bounding-box diagonal and vertices weld by their distance (core/components.py),
so scaling a mesh scales the tolerance alike and moving it changes no distance. The models are the tests'
library (real SH3D furniture, committed), at scale 1 exactly the components the library was built with (the
ones the shipped classifiers learnt from).
"""

from pathlib import Path

import numpy as np
import pytest

from furniture_colorizer.core import components
from furniture_colorizer.core import segmentation as seg

LIBRARY = Path(__file__).resolve().parent / "fixtures" / "library"
MODELS = sorted(LIBRARY.glob("*.npz"))
SCALES = (1e-3, 1e6)
# (scale, offset in the model's sizes): the single-piece tests' huge coordinates, a model 1,000 times its size
# from the origin, a small one below it. Single precision holds a mesh's details only a few sizes out.
MOVES = ((1e6, 1.0), (1.0, 1e3), (1e-3, -5.0))


def _model(path):
    with np.load(path, allow_pickle=False) as z:
        return z["vertices"], z["triangles"].astype(np.int64), z["tri_component"], z["tri_material"]


def _same_partition(a, b) -> bool:
    pairs = len(np.unique(np.column_stack([a, b]), axis=0))
    return pairs == len(np.unique(a)) == len(np.unique(b))


def test_the_library_has_models_to_scale():
    assert len(MODELS) >= 4


@pytest.mark.parametrize("path", MODELS, ids=lambda p: p.stem)
def test_components_at_scale_one_are_the_ones_the_library_was_built_with(path):
    vertices, triangles, built, _ = _model(path)
    np.testing.assert_array_equal(components.triangle_components(vertices, triangles), built)


@pytest.mark.parametrize("path", MODELS, ids=lambda p: p.stem)
@pytest.mark.parametrize("scale", SCALES)
def test_a_scaled_model_welds_as_at_scale_one(path, scale):
    vertices, triangles, built, material = _model(path)
    welded = components.weld_vertices(vertices)
    by_material, _, _ = seg.structure_components(vertices, triangles, material)
    # In double precision (files read by the core) and in single precision (a Blender mesh's positions).
    for scaled in (vertices.astype(np.float64) * scale, (vertices * np.float32(scale)).astype(np.float32)):
        assert _same_partition(components.weld_vertices(scaled), welded)
        np.testing.assert_array_equal(components.triangle_components(scaled, triangles), built)
        np.testing.assert_array_equal(seg.structure_components(scaled, triangles, material)[0], by_material)


@pytest.mark.parametrize("path", MODELS, ids=lambda p: p.stem)
@pytest.mark.parametrize("scale, offset", MOVES)
def test_a_moved_model_welds_as_at_the_origin(path, scale, offset):
    vertices, triangles, built, material = _model(path)
    welded = components.weld_vertices(vertices)
    by_material, _, _ = seg.structure_components(vertices, triangles, material)
    size = float(np.ptp(vertices, axis=0).max())
    moved = vertices.astype(np.float64) * scale + offset * size * scale
    for far in (moved, moved.astype(np.float32)) if abs(offset) <= 10 else (moved,):
        assert _same_partition(components.weld_vertices(far), welded)
        np.testing.assert_array_equal(components.triangle_components(far, triangles), built)
        np.testing.assert_array_equal(seg.structure_components(far, triangles, material)[0], by_material)


def test_vertices_weld_by_distance_not_by_where_a_grid_cell_ends():
    # Two copies of a corner 0.4 tolerances apart, placed either side of where a grid rounding would cut.
    step = components.WELD_TOLERANCE * np.sqrt(3.0)  # the diagonal of the unit cube times the tolerance
    for x in (0.5 * step, 0.3 * step, 123.5 * step):
        vertices = np.array([[0, 0, 0], [1, 1, 1], [x - 0.2 * step, 0.5, 0.5], [x + 0.2 * step, 0.5, 0.5],
                             [x + 1.5 * step, 0.5, 0.5]])
        welded = components.weld_vertices(vertices)
        assert welded[2] == welded[3] != welded[0]
        assert welded[4] != welded[3]  # 1.3 tolerances further is another vertex
        assert len(set(welded[[0, 1]].tolist())) == 2


def test_many_copies_of_one_position_weld_in_one_go():
    vertices = np.concatenate([np.zeros((200_000, 3)), np.eye(3)])
    welded = components.weld_vertices(vertices)
    assert len(np.unique(welded[:200_000])) == 1 and len(np.unique(welded)) == 4


@pytest.mark.blender
def test_a_scaled_blender_mesh_has_the_same_components(empty_scene):
    import bpy

    from furniture_colorizer.bridge import mesh

    vertices, triangles, built, _ = _model(LIBRARY / "sh3d-blendswap-ccby-armChair2.npz")
    found = {}
    for scale in (1.0,) + SCALES:
        data = bpy.data.meshes.new(f"Armchair x{scale:g}")
        data.from_pydata((vertices.astype(np.float64) * scale).tolist(), [], triangles.tolist())
        obj = bpy.data.objects.new(data.name, data)
        bpy.context.collection.objects.link(obj)
        found[scale] = mesh.polygon_components(obj)
    np.testing.assert_array_equal(found[1.0], built)
    for scale in SCALES:
        np.testing.assert_array_equal(found[scale], built, err_msg=f"at scale {scale:g}")
