"""Mesh features for part labelling: sampling, geometric sanity on synthetic shapes, invariance, robustness."""

from functools import lru_cache
from pathlib import Path

import numpy as np
import pytest

from furniture_colorizer.core import mesh_features as mf

MODELS = Path(__file__).resolve().parent / "fixtures" / "library"  # committed: dev/build/test_library.py
NAMES = mf.LOCAL_FEATURE_NAMES


# ----------------------------------------------------------------------------- synthetic meshes


def icosphere(subdivisions=3, radius=1.0):
    t = (1 + 5**0.5) / 2
    v = np.array(
        [[-1, t, 0], [1, t, 0], [-1, -t, 0], [1, -t, 0], [0, -1, t], [0, 1, t], [0, -1, -t], [0, 1, -t],
         [t, 0, -1], [t, 0, 1], [-t, 0, -1], [-t, 0, 1]], float)  # fmt: skip
    f = np.array(
        [[0, 11, 5], [0, 5, 1], [0, 1, 7], [0, 7, 10], [0, 10, 11], [1, 5, 9], [5, 11, 4], [11, 10, 2], [10, 7, 6],
         [7, 1, 8], [3, 9, 4], [3, 4, 2], [3, 2, 6], [3, 6, 8], [3, 8, 9], [4, 9, 5], [2, 4, 11], [6, 2, 10],
         [8, 6, 7], [9, 8, 1]])  # fmt: skip
    for _ in range(subdivisions):
        edges = np.sort(np.concatenate([f[:, [0, 1]], f[:, [1, 2]], f[:, [2, 0]]]), axis=1)
        unique, inverse = np.unique(edges, axis=0, return_inverse=True)
        ab, bc, ca = (len(v) + inverse.reshape(3, -1)).reshape(3, -1)
        v = np.vstack([v, 0.5 * (v[unique[:, 0]] + v[unique[:, 1]])])
        a, b, c = f.T
        f = np.concatenate([np.stack(x, 1) for x in ((a, ab, ca), (b, bc, ab), (c, ca, bc), (ab, bc, ca))])
    return v / np.linalg.norm(v, axis=1, keepdims=True) * radius, f


def grid_triangles(nx, ny):
    i, j = np.meshgrid(np.arange(nx - 1), np.arange(ny - 1), indexing="ij")
    a = (i * ny + j).ravel()
    return np.concatenate([np.stack([a, a + ny, a + ny + 1], 1), np.stack([a, a + ny + 1, a + 1], 1)])


def plate(n=30, size=1.0):
    x, y = np.meshgrid(np.linspace(0, size, n), np.linspace(0, size, n), indexing="ij")
    return np.stack([x.ravel(), y.ravel(), np.zeros(n * n)], 1), grid_triangles(n, n)


def box(sx, sy, sz, n=10):
    """A closed box of six gridded faces, outward normals, duplicate vertices along its edges."""
    u, v = (w.ravel() for w in np.meshgrid(np.linspace(0, 1, n), np.linspace(0, 1, n), indexing="ij"))
    grid = grid_triangles(n, n)
    verts, tris = [], []
    for axis in range(3):
        for side in (0, 1):
            p = np.zeros((n * n, 3))
            p[:, (axis + 1) % 3], p[:, (axis + 2) % 3], p[:, axis] = u, v, side
            tris.append((grid if side else grid[:, ::-1]) + n * n * len(verts))
            verts.append(p)
    return np.vstack(verts) * [sx, sy, sz], np.vstack(tris)


def cylinder(radius, length, around=24, along=40):
    theta = np.linspace(0, 2 * np.pi, around, endpoint=False)
    theta, z = np.meshgrid(theta, np.linspace(0, length, along), indexing="ij")
    v = np.stack([radius * np.cos(theta).ravel(), radius * np.sin(theta).ravel(), z.ravel()], 1)
    i, j = np.meshgrid(np.arange(around), np.arange(along - 1), indexing="ij")
    a, b = (i * along + j).ravel(), (((i + 1) % around) * along + j).ravel()
    return v, np.concatenate([np.stack([a, b, b + 1], 1), np.stack([a, b + 1, a + 1], 1)])


def assemble(parts):
    """(vertices, triangles, tri_component, n_components) of [(vertices, triangles, offset), ...]."""
    verts, tris, comps, base = [], [], [], 0
    for index, (v, f, offset) in enumerate(parts):
        verts.append(np.asarray(v, float) + offset)
        tris.append(np.asarray(f) + base)
        comps.append(np.full(len(f), index))
        base += len(v)
    return np.vstack(verts), np.vstack(tris), np.concatenate(comps), len(parts)


def chair():
    parts = [(*box(0.5, 0.5, 0.05, 8), (0, 0, 0.45))]
    parts += [(*box(0.05, 0.05, 0.45, 6), (x, y, 0)) for x in (0, 0.45) for y in (0, 0.45)]
    parts.append((*box(0.5, 0.05, 0.6, 8), (0, 0.45, 0.5)))
    return assemble(parts)


def one_part(v, f):
    return v, f, np.zeros(len(f), int), 1


def run(v, f, c, n, seed=0, budget=2000):
    sample = mf.sample_faces(v, f, c, n, budget=budget, seed=seed)
    local = mf.local_features(v, f, sample, seed=seed)
    return sample, local, mf.global_features(local, sample, n), mf.context_features(v, f, c, n)


@lru_cache(maxsize=None)
def shape(name):
    """Features of a named synthetic shape, computed once per test session."""
    meshes = {
        "sphere": lambda: one_part(*icosphere(4, 0.5)),
        "plate": lambda: one_part(*plate(40)),
        "thin_box": lambda: one_part(*box(1, 1, 0.02, 12)),
        "fat_box": lambda: one_part(*box(1, 1, 1, 12)),
        "cylinder": lambda: one_part(*cylinder(0.01, 1.0)),
        "chair": chair,
    }
    mesh = meshes[name]()
    return mesh, run(*mesh)


def column(local, name):
    return local[:, NAMES.index(name)]


def diagonal(v):
    return float(np.linalg.norm(v.max(axis=0) - v.min(axis=0)))


def face_normals(v, f):
    n = np.cross(v[f[:, 1]] - v[f[:, 0]], v[f[:, 2]] - v[f[:, 0]])
    return n / np.linalg.norm(n, axis=1, keepdims=True)


# ----------------------------------------------------------------------------- shapes, names, determinism


def test_names_are_unique_and_match_columns():
    (v, f, c, n), (sample, local, glob, context) = shape("chair")
    for names, array, rows in (
        (mf.LOCAL_FEATURE_NAMES, local, len(sample.faces)),
        (mf.GLOBAL_FEATURE_NAMES, glob, n),
        (mf.CONTEXT_FEATURE_NAMES, context, n),
    ):
        assert len(set(names)) == len(names)
        assert array.shape == (rows, len(names))
        assert array.dtype == np.float32
        assert np.isfinite(array).all()


def test_sample_arrays_are_typed_and_consistent():
    (v, f, c, n), (sample, *_) = shape("chair")
    assert sample.faces.dtype == np.int64 and sample.component.dtype == np.int64
    assert sample.weights.dtype == np.float64
    assert len(sample.faces) == len(sample.weights) == len(sample.component)
    assert np.array_equal(sample.component, c[sample.faces])
    assert len(np.unique(sample.faces)) == len(sample.faces)  # never the same face twice here


def test_deterministic_for_a_seed_and_seed_matters():
    mesh = chair()
    first, again, other = (run(*mesh, seed=seed, budget=500) for seed in (3, 3, 4))
    for a, b in zip(first[1:], again[1:]):
        assert np.array_equal(a, b)
    assert np.array_equal(first[0].faces, again[0].faces)
    assert not np.array_equal(first[0].faces, other[0].faces)


def test_threads_do_not_change_the_result(monkeypatch):
    (v, f, c, n), (sample, local, *_) = shape("chair")
    monkeypatch.setattr(mf, "THREADS", 1)
    assert np.array_equal(mf.local_features(v, f, sample), local)


# ----------------------------------------------------------------------------- sampling


def areas_of(v, f):
    return 0.5 * np.linalg.norm(np.cross(v[f[:, 1]] - v[f[:, 0]], v[f[:, 2]] - v[f[:, 0]]), axis=1)


def test_every_component_sampled_and_weights_sum_to_its_area():
    v, f, c, n = chair()
    # add degenerate triangles to the seat: repeated vertex and collinear vertices
    extra = np.array([[0, 0, 1], [0, 1, 1]])
    f = np.vstack([f, extra])
    c = np.concatenate([c, [0, 0]])
    sample = mf.sample_faces(v, f, c, n, budget=60, per_component=4)
    area = np.bincount(c, weights=areas_of(v, f), minlength=n)
    count = np.bincount(sample.component, minlength=n)
    assert (count >= 4).all()
    weight = np.bincount(sample.component, weights=sample.weights, minlength=n)
    np.testing.assert_allclose(weight, area, rtol=1e-6)
    assert (sample.weights > 0).all()
    assert not np.isin(sample.faces, [len(f) - 2, len(f) - 1]).any()


def test_zero_area_triangles_and_components_are_never_sampled():
    v, f, c, n = chair()
    # component n: only degenerate triangles; plus degenerate triangles scattered in component 0
    degenerate = np.array([[0, 0, 0], [1, 1, 2], [3, 3, 3]])
    f2 = np.vstack([f, degenerate, degenerate])
    c2 = np.concatenate([c, [n] * 3, [0] * 3])
    sample = mf.sample_faces(v, f2, c2, n + 1, budget=5000)
    assert not np.isin(sample.faces, np.arange(len(f), len(f2))).any()
    assert (sample.component != n).all()
    assert (areas_of(v, f2)[sample.faces] > 0).all()


def test_small_components_get_all_their_faces_with_their_own_area():
    v, f, c, n = assemble([(*box(1, 1, 1, 10), (0, 0, 0)), (np.eye(3), [[0, 1, 2]], (5, 0, 0))])
    sample = mf.sample_faces(v, f, c, n, budget=100, per_component=4)
    single = sample.component == 1
    assert single.sum() == 1
    np.testing.assert_allclose(sample.weights[single], areas_of(v, f)[-1], rtol=1e-12)


def test_sample_size_is_bounded_on_a_large_mesh():
    v, f = plate(320)  # ~203k triangles
    c = (np.arange(len(f)) * 50 // len(f)).astype(int)  # 50 strips
    sample = mf.sample_faces(v, f, c, 50, budget=2000, per_component=4)
    assert len(sample.faces) <= 2000 + 4 * 50
    assert len(sample.faces) >= 1900  # the budget is used
    tiny = mf.sample_faces(v, f, c, 50, budget=10, per_component=4)
    assert len(tiny.faces) == 200


def test_budget_left_by_small_components_goes_to_the_others():
    # 60 big boxes of only 12 faces cannot take their area share; a finely meshed plate takes the rest
    parts = [(*box(0.3, 0.3, 0.3, 2), (0.5 * i, 2, 0)) for i in range(60)]
    v, f, c, n = assemble(parts + [(*plate(60), (0, 0, 0))])
    sample = mf.sample_faces(v, f, c, n, budget=2000, per_component=4)
    count = np.bincount(sample.component, minlength=n)
    assert (count[:60] == 12).all()
    assert count[60] >= 2000 - 60 * 12 - n
    assert len(sample.faces) <= 2000


def test_sampling_is_proportional_to_area():
    # one component: a plate whose left quarter has 16x finer triangles than the rest
    fine_v, fine_f = plate(81, 1.0)
    fine_v[:, 0] *= 0.25
    coarse_v, coarse_f = plate(21, 1.0)
    coarse_v[:, 0] = 0.25 + 0.75 * coarse_v[:, 0]
    v, f, c, _ = assemble([(fine_v, fine_f, (0, 0, 0)), (coarse_v, coarse_f, (0, 0, 0))])
    c[:] = 0
    sample = mf.sample_faces(v, f, c, 1, budget=1000, seed=1)
    in_fine = sample.faces < len(fine_f)
    assert abs(in_fine.mean() - 0.25) < 0.05
    assert abs(sample.weights[in_fine].sum() / sample.weights.sum() - 0.25) < 0.05


# ----------------------------------------------------------------------------- geometry


def test_sphere_has_constant_positive_gaussian_curvature_and_sdf_near_its_diameter():
    (v, f, c, n), (sample, local, *_) = shape("sphere")
    expected = (diagonal(v) / 0.5) ** 2  # K * diagonal^2 of a sphere of radius 0.5
    for scale in range(3):
        gauss = column(local, f"curv_gauss_s{scale}")
        assert (gauss > 0).all()
        assert gauss.std() / gauss.mean() < 0.1
        assert abs(gauss.mean() / expected - 1) < 0.25
    k1, k2 = column(local, "curv_k1_s1"), column(local, "curv_k2_s1")
    assert (k1 >= k2).all() and (k2 > 0).all()  # convex for outward normals
    sdf = column(local, "sdf") * diagonal(v)
    assert abs(np.median(sdf) - 1.0) < 0.25


def test_flat_plate_has_no_curvature_and_is_planar():
    (v, f, c, n), (sample, local, *_) = shape("plate")
    curvature = local[:, [i for i, name in enumerate(NAMES) if name.startswith("curv_")]]
    assert np.abs(curvature).max() < 1e-3
    centroid = v[f[sample.faces]].mean(axis=1)
    inner = np.abs(centroid[:, :2] - 0.5).max(axis=1) < 0.3
    assert column(local, "pca_planarity_s2")[inner].mean() > 0.75
    assert column(local, "pca_scattering_s2").max() < 1e-4
    assert column(local, "pca_l3_s1").max() < 1e-4
    # an open sheet: no ray hits anything, the SDF falls back to the diagonal
    assert np.allclose(column(local, "sdf"), 1.0)
    assert np.allclose(column(local, "normal_z_abs"), 1.0)


def test_thin_box_has_a_much_smaller_sdf_than_a_fat_box():
    (tv, tf, *_), (ts, tl, *_) = shape("thin_box")
    (fv, ff, *_), (fs, fl, *_) = shape("fat_box")
    thin = column(tl, "sdf") * diagonal(tv)
    fat = column(fl, "sdf") * diagonal(fv)
    assert np.median(thin) < 0.2 * np.median(fat)
    # on the big faces of the thin box the SDF is its thickness
    big_faces = np.abs(face_normals(tv, tf)[ts.faces, 2]) > 0.9
    assert abs(np.median(thin[big_faces]) - 0.02) < 0.005


def test_long_thin_cylinder_is_linear():
    (v, f, c, n), (sample, local, *_) = shape("cylinder")
    _, (_, plate_local, *_) = shape("plate")
    linearity = column(local, "pca_linearity_s2")
    assert np.median(linearity) > 0.7
    assert np.median(linearity) > np.median(column(plate_local, "pca_linearity_s2")) + 0.3
    assert abs(np.median(column(local, "sdf")) * diagonal(v) - 0.02) < 0.008  # about its diameter


def test_histograms_are_distributions():
    _, (sample, local, *_) = shape("chair")
    for prefix in ("sc_", "spin_"):
        block = local[:, [i for i, name in enumerate(NAMES) if name.startswith(prefix)]]
        assert (block >= 0).all()
        np.testing.assert_allclose(block.sum(axis=1), 1.0, rtol=1e-5)


def test_agd_is_normalised_by_its_minimum_and_ranked():
    _, (sample, local, *_) = shape("chair")
    agd, rank = column(local, "agd"), column(local, "agd_rank")
    assert agd.min() >= 1.0 - 1e-6 and agd.max() > 1.2
    assert 0 <= rank.min() and rank.max() <= 1
    order = np.argsort(agd)
    assert (np.diff(rank[order]) >= -1e-6).all()


def test_chair_parts_differ_where_they_should():
    (v, f, c, n), (sample, local, glob, context) = shape("chair")
    # legs (components 1-4) are vertical and low; the seat (0) flat; the back (5) on top
    axis_z = context[:, mf.CONTEXT_FEATURE_NAMES.index("principal_axis_z")]
    assert (axis_z[1:5] > 0.95).all() and axis_z[0] < 0.1
    rank = context[:, mf.CONTEXT_FEATURE_NAMES.index("vertical_rank")]
    # four legs tie at the bottom and share their mean rank (0+1+2+3)/2 / 5
    np.testing.assert_allclose(rank, [0.8, 0.3, 0.3, 0.3, 0.3, 1.0], rtol=1e-6)
    height = context[:, mf.CONTEXT_FEATURE_NAMES.index("extent_z")]
    np.testing.assert_allclose(height[1:5], 0.45 / 1.1, rtol=1e-6)
    share = context[:, mf.CONTEXT_FEATURE_NAMES.index("log_area_fraction")]
    area = np.bincount(c, weights=areas_of(v, f))
    np.testing.assert_allclose(share, np.log(area / area.sum()), rtol=1e-5)
    for prefix in ("centroid_", "bbox_min_", "bbox_max_"):
        block = context[:, [i for i, name in enumerate(mf.CONTEXT_FEATURE_NAMES) if name.startswith(prefix)]]
        assert (block >= -1e-6).all() and (block <= 1 + 1e-6).all()
    # legs have a thin SDF; the four legs look alike, unlike the seat
    sdf_mean = glob[:, mf.GLOBAL_FEATURE_NAMES.index("sdf_mean")]
    assert np.ptp(sdf_mean[1:5]) < 0.3 * sdf_mean[1:5].mean()


# ----------------------------------------------------------------------------- global descriptors


def test_global_statistics_are_weighted_moments():
    rng = np.random.default_rng(0)
    s = 400
    local = rng.normal(size=(s, len(NAMES))).astype(np.float32)
    local[:, NAMES.index("sdf")] = rng.uniform(0, 0.2, s)
    local[:, NAMES.index("agd")] = rng.uniform(1, 2, s)
    component = np.repeat([0, 2], s // 2)  # component 1 has no samples
    weights = rng.uniform(0.1, 1.0, s)
    sample = mf.FaceSample(np.arange(s), weights, component)
    glob = mf.global_features(local, sample, 3)
    assert glob.shape == (3, len(mf.GLOBAL_FEATURE_NAMES))
    assert (glob[1] == 0).all()
    g = mf.GLOBAL_FEATURE_NAMES.index
    x, w = local[: s // 2, NAMES.index("agd")].astype(float), weights[: s // 2]
    mean = np.average(x, weights=w)
    var = np.average((x - mean) ** 2, weights=w)
    skew = np.average((x - mean) ** 3, weights=w) / var**1.5
    np.testing.assert_allclose(glob[0, [g("agd_mean"), g("agd_var"), g("agd_skew")]], [mean, var, skew], rtol=1e-4)
    kurt = np.average((x - mean) ** 4, weights=w) / var**2 - 3
    np.testing.assert_allclose(glob[0, g("agd_kurt")], kurt, rtol=1e-4, atol=1e-5)
    order = np.argsort(x)
    cumulative = np.cumsum(w[order])
    median = x[order][np.searchsorted(cumulative, 0.5 * cumulative[-1])]
    np.testing.assert_allclose(glob[0, g("agd_median")], median, rtol=1e-6)
    for short in ("gauss", "sdf", "agd"):
        hist = glob[:, [g(f"{short}_hist{i}") for i in range(8)]]
        np.testing.assert_allclose(hist[[0, 2]].sum(axis=1), 1.0, rtol=1e-5)
    # the curvature statistics are taken after sign(x) log1p|x|
    gx = local[: s // 2, NAMES.index("curv_gauss_s1")].astype(float)
    slog = np.sign(gx) * np.log1p(np.abs(gx))
    np.testing.assert_allclose(glob[0, g("gauss_mean")], np.average(slog, weights=w), rtol=1e-4, atol=1e-6)


def test_constant_component_has_zero_spread():
    local = np.ones((5, len(NAMES)), np.float32)
    sample = mf.FaceSample(np.arange(5), np.ones(5), np.zeros(5, np.int64))
    glob = mf.global_features(local, sample, 1)[0]
    for short in ("gauss", "sdf", "agd"):
        for stat in ("var", "skew", "kurt"):
            assert glob[mf.GLOBAL_FEATURE_NAMES.index(f"{short}_{stat}")] == 0


# ----------------------------------------------------------------------------- invariance


def test_features_do_not_change_under_scaling_and_translation():
    (v, f, c, n), features = shape("chair")
    moved = run(v * 10 + np.array([100.0, -50.0, 3.0]), f, c, n)
    assert np.array_equal(features[0].faces, moved[0].faces)
    np.testing.assert_allclose(moved[0].weights, features[0].weights * 100, rtol=1e-9)
    for before, after in zip(features[1:], moved[1:]):
        np.testing.assert_allclose(after, before, rtol=1e-4, atol=1e-4)


def test_unused_and_duplicate_vertices_change_nothing():
    (v, f, c, n), features = shape("chair")
    # every triangle gets its own three vertices, and a far unused vertex is added
    split_v = np.vstack([v[f].reshape(-1, 3), [[1e6, 1e6, 1e6]]])
    split_f = np.arange(3 * len(f)).reshape(-1, 3)
    split = run(split_v, split_f, c, n)
    for before, after in zip(features[1:], split[1:]):
        np.testing.assert_allclose(after, before, rtol=1e-4, atol=1e-4)


# ----------------------------------------------------------------------------- robustness


def check_outputs(v, f, c, n):
    sample, local, glob, context = run(v, f, c, n)
    assert local.shape == (len(sample.faces), len(NAMES))
    assert glob.shape == (n, len(mf.GLOBAL_FEATURE_NAMES))
    assert context.shape == (n, len(mf.CONTEXT_FEATURE_NAMES))
    for array in (local, glob, context):
        assert array.dtype == np.float32 and np.isfinite(array).all()
    return sample, local, glob, context


def test_single_triangle():
    sample, local, glob, context = check_outputs(np.eye(3), np.array([[0, 1, 2]]), np.zeros(1, int), 1)
    assert len(sample.faces) == 1
    np.testing.assert_allclose(sample.weights, [np.sqrt(3) / 2])


def test_degenerate_triangles_and_zero_area_component():
    v, f, c, n = chair()
    degenerate = np.array([[0, 0, 1], [2, 2, 2]])
    collinear_v = np.array([[9.0, 0, 0], [10.0, 0, 0], [11.0, 0, 0]])  # a component of zero area
    v2 = np.vstack([v, collinear_v])
    f2 = np.vstack([f, degenerate, [[len(v), len(v) + 1, len(v) + 2]]])
    c2 = np.concatenate([c, [0, 0], [n]])
    sample, local, glob, context = check_outputs(v2, f2, c2, n + 1)
    assert (sample.component != n).all()
    assert (glob[n] == 0).all()
    assert context[n, mf.CONTEXT_FEATURE_NAMES.index("log_area_fraction")] == np.float32(np.log(1e-9))


def test_one_component_and_open_non_manifold_mesh():
    v, f = plate(12)
    # a fin sharing one edge with three faces: non-manifold
    v = np.vstack([v, [[0.0, 0.0, 0.5]]])
    f = np.vstack([f, [[0, 1, len(v) - 1]], [[0, 1, len(v) - 1]]])
    check_outputs(v, f, np.zeros(len(f), int), 1)


def test_all_degenerate_and_empty_meshes():
    v = np.zeros((3, 3))
    sample, local, glob, context = check_outputs(v, np.array([[0, 1, 2], [0, 0, 0]]), np.zeros(2, int), 1)
    assert len(sample.faces) == 0 and (glob == 0).all()
    sample, local, glob, context = check_outputs(np.zeros((0, 3)), np.zeros((0, 3), int), np.zeros(0, int), 2)
    assert local.shape == (0, len(NAMES)) and (context[:, :12] == 0).all()


def test_a_callers_sample_with_a_degenerate_face_and_a_broken_vertex():
    v = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [np.nan, 0, 0], [0, 0, 1]], float)
    f = np.array([[0, 1, 2], [0, 0, 0], [0, 1, 3], [0, 2, 4]])
    sample = mf.FaceSample(np.arange(4), np.ones(4), np.zeros(4, np.int64))
    local = mf.local_features(v, f, sample)
    assert local.shape == (4, len(NAMES)) and np.isfinite(local).all()
    assert np.isfinite(mf.context_features(v, f, np.zeros(4, int), 1)).all()


def test_component_ids_out_of_range_are_refused():
    with pytest.raises(ValueError):
        mf.sample_faces(np.eye(3), [[0, 1, 2]], [1], 1)


# ----------------------------------------------------------------------------- a real model


def test_real_model_components_get_distinct_descriptors():
    data = np.load(MODELS / "sh3d-blendswap-ccby-armChair2.npz", allow_pickle=False)
    v, f, c = data["vertices"], data["triangles"], data["tri_component"]
    n = len(data["component_role"])
    sample, local, glob, context = check_outputs(v, f, c, n)
    sampled = np.flatnonzero(np.bincount(sample.component, minlength=n))
    descriptors = np.hstack([glob, context])[sampled]
    for i in range(len(sampled)):
        for j in range(i + 1, len(sampled)):
            assert not np.allclose(descriptors[i], descriptors[j]), (sampled[i], sampled[j])
