import numpy as np

from furniture_colorizer.core import components, materials, uv


def _quad_grid(offset):
    """Two quads sharing an edge, their shared vertices duplicated as a seam would."""
    v = np.array([[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0], [1, 0, 0], [2, 0, 0], [2, 1, 0], [1, 1, 0]], float)
    return v + offset


def test_components_weld_duplicate_vertices_but_keep_pieces_apart():
    verts = np.vstack([_quad_grid(0), _quad_grid([0, 0, 5])])
    loops = np.concatenate([np.arange(8), np.arange(8) + 8])
    starts = np.arange(0, 16, 4)
    totals = np.full(4, 4)
    labels = components.polygon_components(verts, loops, starts, totals)
    assert labels.tolist() == [0, 0, 1, 1]


def test_components_of_triangles_and_quads_mixed():
    verts = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [3, 0, 0], [4, 0, 0], [4, 1, 0], [3, 1, 0]], float)
    loops = np.array([0, 1, 2, 3, 4, 5, 6])
    labels = components.polygon_components(verts, loops, [0, 3], [3, 4])
    assert labels.tolist() == [0, 1]


def test_uv_areas_scale_and_usability():
    starts, totals = np.array([0]), np.array([4])
    uvs = np.array([[0, 0], [2, 0], [2, 2], [0, 2]], float)
    assert uv.polygon_uv_areas(uvs, starts, totals)[0] == 4.0
    assert uv.metres_per_uv_unit(uvs, starts, totals, np.array([16.0])) == 2.0
    assert uv.is_usable(uvs, starts, totals, np.array([1.0]))
    assert not uv.is_usable(np.zeros((4, 2)), starts, totals, np.array([1.0]))
    assert not uv.is_usable(np.full((4, 2), np.nan), starts, totals, np.array([1.0]))


def test_xatlas_uvs_cover_every_loop_without_degenerate_faces():
    # A unit cube as six quads.
    v = np.array([[x, y, z] for x in (0, 1) for y in (0, 1) for z in (0, 1)], float)
    quads = [[0, 1, 3, 2], [4, 6, 7, 5], [0, 4, 5, 1], [2, 3, 7, 6], [0, 2, 6, 4], [1, 5, 7, 3]]
    loops = np.array(quads).reshape(-1)
    starts, totals = np.arange(0, 24, 4), np.full(6, 4)
    uvs = uv.generate_uvs(v, loops, starts, totals)
    assert uvs.shape == (24, 2)
    assert uv.is_usable(uvs, starts, totals, np.ones(6))
    assert uvs.min() >= 0 and uvs.max() <= 1


def test_material_guess_prefers_names_then_shading():
    assert materials.guess_category("cojin_rojo") == "fabric"
    assert materials.guess_category("Patas", "Legno scuro") == "wood"
    assert materials.guess_category("Material.001", metallic=1.0) == "metal"
    assert materials.guess_category("Material.001", alpha=0.2) == "glass"
    assert materials.guess_category("Material.001") == materials.DEFAULT_CATEGORY
    assert materials.guess_category("Papier peint fleuri") == "wallpaper"


def test_each_piece_is_scaled_to_metres_on_its_own():
    # Two unit squares of 1 m^2 each: one unwrapped to 0..1, the other to 0..100 (centimetres).
    uvs = np.array([[0, 0], [1, 0], [1, 1], [0, 1], [0, 0], [100, 0], [100, 100], [0, 100]], float)
    starts, totals = np.array([0, 4]), np.array([4, 4])
    scaled = uv.scale_to_metres(uvs, starts, totals, np.array([1.0, 1.0]), np.array([0, 1]))
    np.testing.assert_allclose(uv.polygon_uv_areas(scaled, starts, totals), [1.0, 1.0])
