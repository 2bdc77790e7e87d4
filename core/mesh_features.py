"""Geometric features of a furniture mesh for learned part labelling (JointBoost).

After Kalogerakis et al. 2010, "Learning 3D mesh segmentation and labeling", as
used by "Data-driven furniture colorization": per-face local features, per-
component global descriptors (distributions of the local ones), and per-
component context features (where the part sits in the object).

Why point clouds. Furniture meshes are soups: many disconnected pieces, non-
manifold edges, duplicate vertices, zero-area triangles, open surfaces. Nothing
here uses mesh connectivity. The surface is represented by a cloud of
CLOUD_SIZE points drawn on the triangles in proportion to area (jittered-
stratified along the triangle order, which is usually spatially coherent, so
coverage is more even than i.i.d. draws), each carrying its triangle's unit
normal, and a cKDTree over it. Neighbourhoods, ray hits and geodesics are all
computed against that cloud.

Budget. Features are evaluated at a bounded sample of faces (`sample_faces`):
min(per_component, its face count) faces for every component with area, the
rest of the budget spread in proportion to area (what a small component cannot
take goes round again to the others). The query point of a sampled face is its
centroid, with its face normal. Cost is therefore O(F) for areas and sampling
plus O(S * CLOUD_SIZE) for the features, S <= budget + per_component * C,
independent of F: a 1M-face mesh costs about what a 20k one does (but a mesh
of 1800 components has S ~ 9000). Faces are drawn by priority sampling
(Duffield, Lund & Thorup 2007): priority area/u, the top n per component are
kept, and each kept face stands for max(area, tau) of surface (tau the
(n+1)-th priority), an unbiased estimate, rescaled so the weights of a
component sum to its area. Large faces are taken for certain with their own
area, small ones with probability proportional to area, none twice, zero-area
(below 1e-12 of the mesh area) faces never.

Area weighting. The paper weights every feature by face area, normalised by
the total mesh area. Here `local_features` returns unweighted per-sample
values; the area each sample stands for is `FaceSample.weights`, which the
caller uses in training and in the vote, and which `global_features` uses for
its weighted statistics.

Scale and position. Coordinates are centred on the bounding box of the used
vertices and divided by its diagonal, so every length (curvature radii, SDF,
geodesic distance, histogram radii) is in units of the bounding-box diagonal
and the features do not change under scaling or translation of the mesh.

Local features, per sampled face (LOCAL_FEATURE_NAMES, 108 columns):
  * curvature at three scales (24): a weighted least-squares quadric
    z = ax^2 + bxy + cy^2 + dx + ey + f in the tangent frame of the face normal,
    fitted to the k nearest cloud points (k = 16 of the full cloud, 24 of every
    2nd point, 32 of every 4th: about 0.8%, 2.3% and 6.3% of the surface; a
    coarser cloud for a coarser scale keeps the kd-tree queries cheap).
    Neighbours whose normal opposes the face normal (the far side of a thin
    panel) are down-weighted 1000x. Principal curvatures k1 >= k2 come from the
    shape operator (first and second fundamental forms of the fit), with the
    Gaussian, the mean and the absolute values of all four; sign: positive
    where the surface bends away from its normal (convex for outward normals).
    Times the diagonal, clipped to +-1e4.
  * PCA of the same neighbourhoods (18): eigenvalues normalised to sum 1, and
    linearity (l1-l2)/l1, planarity (l2-l3)/l1, scattering l3/l1. A k-nearest
    neighbourhood is never quite round, so a plane reads about 0.65-0.85.
  * shape diameter function (5), see below: in diagonal units, relative to the
    area-weighted median over the samples, and log((sdf/max) a + 1)/log(a + 1)
    for a = 1, 4, 8 (Shapira's normalisation).
  * average geodesic distance (3): Dijkstra on the symmetric 8-nearest-
    neighbour graph of the cloud from 24 random sources, AGD of a point = mean
    distance to the sources; a source in another piece of the graph counts as
    the longest finite path plus the straight-line distance. A face takes the
    value of its nearest cloud point: relative to the minimum AGD (Hilaga),
    its percentile rank among the cloud points, and in diagonal units.
  * shape context (Belongie et al. 2002; 30): all cloud points by log2 distance
    (5 bins, edges at 1/16, 1/8, 1/4, 1/2 of the diagonal) x angle to the face
    normal (6 bins of equal solid angle, i.e. uniform in the cosine).
  * spin image (Johnson & Hebert 1999; 25): cloud points within SPIN_RADIUS by
    alpha (distance from the normal line, 5 bins) x beta (signed height along
    the normal, 5 bins over [-R, R]).
  * |n_z|, n_z of the face normal and the centroid height in the bounding box.
Histograms are normalised to sum 1 (all zero when nothing falls in them).

SDF approximation. Exact ray casting against all triangles is quadratic, so
rays are cast against the cloud: 13 fixed directions in the face's frame, the
inward normal, 6 at 30 and 6 at 60 degrees (a 120-degree cone). A cloud point
counts only below the tangent plane: steeper than 10 degrees, or deeper than
twice the paraboloid of the face's own largest curvature (at least that of a
sphere of diameter 1), which keeps the face's own, possibly curved, surface
out. Each point is assigned to its nearest ray and is a hit when within
max(rho, t tan 5deg) of it, capped at t tan 25deg, with t its distance along
the ray and rho the mean cloud spacing (a point stands for a disc of surface
of about that radius; the cap stops points just beside a sharp edge from
hitting at t ~ 0). Besides, a point within rho of the normal line on a sheet
parallel to the face (|cos| of the normals >= 0.7, either winding) is a hit of
the axis ray at its depth: that is how a panel thinner than the cloud spacing
still measures its thickness. Per ray the nearest hit counts; the SDF is the
mean of the ray lengths within one standard deviation of their median (as
Shapira), capped by the axis ray's length, which below the cloud spacing is
the only one resolved. A face whose rays all miss (open surfaces) gets the
diagonal, 1.0. Normals never reject hits by their sign, as furniture meshes
often have inconsistent winding. On a sphere this gives about 0.85 of the
diameter, on a slab its thickness away from the edges.

Cost. The SDF, shape context and spin images come from one set of query-to-
cloud coordinates per chunk of about PAIR_CHUNK pairs (~100 float32 operations
a pair, buffers of ~8 MB per worker reused chunk after chunk), split over
THREADS threads, since numpy releases the GIL in its loops. On a 2-core
machine a 20k-face mesh takes ~0.3 s for all four functions.

Global descriptors (GLOBAL_FEATURE_NAMES, 39), per component over its samples,
weighted by the sample weights: mean, (lower) median, variance, skewness,
excess kurtosis and an 8-bin histogram over FIXED edges (comparable across
meshes), for the middle-scale Gaussian curvature (all statistics after
sign(x) log1p|x|, which tames its heavy tails), the SDF (diagonal units) and
the AGD (relative to its minimum). A component without samples is zeros.

Context features (CONTEXT_FEATURE_NAMES, 16), per component, O(F): area-
weighted centroid, bounding-box min and max, all relative to the object's
bounding box (0..1 per axis);
extent relative to the object's extent per axis (the z one is the part's
share of the object's height); log area fraction (floored at 1e-9);
vertical aspect (z extent over the part's largest extent); |z| of the
principal axis of the exact area-weighted second moments of its triangles;
vertical rank of its centroid among the components (0 bottom, 1 top, ties
share their mean rank, 0.5 for a single component). A component without area
is described by its triangles counted equally; one without triangles is zeros.
"""

from __future__ import annotations

import os
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass

import numpy as np
from scipy.sparse import csr_matrix
from scipy.sparse.csgraph import dijkstra
from scipy.spatial import cKDTree

CLOUD_SIZE = 2048
# (stride into the cloud, neighbours): coarser scales use a coarser cloud.
CURVATURE_SCALES = ((1, 16), (2, 24), (4, 32))
OPPOSED_NORMAL_WEIGHT = 1e-3
CURVATURE_CLIP = 1e4

SDF_MIN_ELEVATION = np.radians(10.0)
SDF_TOLERANCE = np.radians(5.0)
SDF_TOLERANCE_CAP = np.radians(25.0)
SDF_EPSILON = 1e-4  # diagonal units: closer points are the query's own surface
SDF_LOG_ALPHAS = (1.0, 4.0, 8.0)
SDF_PARALLEL = np.cos(np.radians(45.0))  # |cos| between normals of a face and the far side of its panel
SDF_MIN_BEND = 1.0  # diagonal units: every surface is taken as at least as curved as a sphere of radius 1/2

AGD_NEIGHBOURS = 8
AGD_SOURCES = 24

SC_DISTANCE_BINS = 5
SC_ANGLE_BINS = 6
SPIN_RADIUS = 0.2  # diagonal units
SPIN_BINS = 5

PAIR_CHUNK = 1 << 17  # query-to-cloud pairs per chunk (~8 MB of buffers per worker)
THREADS = min(2, os.cpu_count() or 1)  # workers for the pairwise loop

DEGENERATE_AREA = 1e-12  # relative to the mesh area
AREA_FRACTION_FLOOR = 1e-9


@dataclass(frozen=True)
class FaceSample:
    faces: np.ndarray  # (S,) int64 indices of the sampled triangles
    weights: np.ndarray  # (S,) float64: the surface area each sample stands for; per component they sum to its area
    component: np.ndarray  # (S,) int64 component of each sample


# ----------------------------------------------------------------------------- names

_CURVATURE_NAMES = ("k1", "k2", "gauss", "mean", "abs_k1", "abs_k2", "abs_gauss", "abs_mean")
_PCA_NAMES = ("l1", "l2", "l3", "linearity", "planarity", "scattering")


def _local_names() -> tuple[str, ...]:
    scales = range(len(CURVATURE_SCALES))
    names = [f"curv_{n}_s{s}" for s in scales for n in _CURVATURE_NAMES]
    names += [f"pca_{n}_s{s}" for s in scales for n in _PCA_NAMES]
    names += ["sdf", "sdf_rel_median"] + [f"sdf_log{a:g}" for a in SDF_LOG_ALPHAS]
    names += ["agd", "agd_rank", "agd_diag"]
    names += [f"sc_d{d}_a{a}" for d in range(SC_DISTANCE_BINS) for a in range(SC_ANGLE_BINS)]
    names += [f"spin_a{a}_b{b}" for a in range(SPIN_BINS) for b in range(SPIN_BINS)]
    names += ["normal_z_abs", "normal_z", "height"]
    return tuple(names)


LOCAL_FEATURE_NAMES: tuple[str, ...] = _local_names()


def _signed_log(x):
    return np.sign(x) * np.log1p(np.abs(x))


def _identity(x):
    return x


# (short name, local column, transform, fixed interior histogram edges: 7 edges, 8 bins). The edges
# are fixed so histograms compare across meshes; they sit near the octiles over the model library.
_GLOBAL_SOURCES = (
    ("gauss", "curv_gauss_s1", _signed_log, (-5.0, -3.5, -1.5, 0.0, 1.5, 3.5, 5.0)),
    ("sdf", "sdf", _identity, (0.004, 0.015, 0.03, 0.045, 0.06, 0.08, 0.12)),
    ("agd", "agd", _identity, (1.05, 1.1, 1.2, 1.3, 1.4, 1.5, 1.7)),
)
_STATISTICS = ("mean", "median", "var", "skew", "kurt")
_HISTOGRAM_BINS = 8

_DESCRIPTOR_NAMES = _STATISTICS + tuple(f"hist{i}" for i in range(_HISTOGRAM_BINS))
GLOBAL_FEATURE_NAMES: tuple[str, ...] = tuple(
    f"{short}_{stat}" for short, *_ in _GLOBAL_SOURCES for stat in _DESCRIPTOR_NAMES
)

CONTEXT_FEATURE_NAMES: tuple[str, ...] = (
    tuple(f"centroid_{a}" for a in "xyz")
    + tuple(f"bbox_min_{a}" for a in "xyz")
    + tuple(f"bbox_max_{a}" for a in "xyz")
    + tuple(f"extent_{a}" for a in "xyz")
    + ("log_area_fraction", "vertical_aspect", "principal_axis_z", "vertical_rank")
)


# ----------------------------------------------------------------------------- geometry helpers


def _as_mesh(vertices, triangles):
    vertices = np.asarray(vertices, dtype=np.float64).reshape(-1, 3)
    if not np.isfinite(vertices).all():
        vertices = np.nan_to_num(vertices, nan=0.0, posinf=0.0, neginf=0.0)  # a broken vertex sits at the origin
    triangles = np.asarray(triangles, dtype=np.int64).reshape(-1, 3)
    return vertices, triangles


def _triangle_areas(vertices, triangles):
    return _corner_areas(*(vertices[triangles[:, i]] for i in range(3)))


def _corner_areas(a, b, c):
    cross = np.cross(b - a, c - a)
    areas = 0.5 * np.sqrt(np.einsum("ij,ij->i", cross, cross))
    return np.nan_to_num(areas, nan=0.0, posinf=0.0)


def _non_degenerate(areas):
    total = float(areas.sum())
    return areas > DEGENERATE_AREA * total if total > 0 else np.zeros(len(areas), dtype=bool)


def _normalised_frame(vertices, triangles):
    """Vertices centred on the used vertices' bounding box, in units of its diagonal."""
    if len(triangles):
        mask = np.zeros(len(vertices), dtype=bool)
        mask[triangles.ravel()] = True
        used = vertices[mask]
    else:
        used = vertices
    if len(used) == 0:
        return vertices.copy(), np.zeros(3), np.zeros(3), 1.0
    lo, hi = used.min(axis=0), used.max(axis=0)
    diagonal = float(np.linalg.norm(hi - lo))
    if not np.isfinite(diagonal) or diagonal <= 0:
        diagonal = 1.0
    centre = 0.5 * (lo + hi)
    return (vertices - centre) / diagonal, (lo - centre) / diagonal, (hi - centre) / diagonal, diagonal


def _tangent_frames(normals):
    """(n, 3, 3) rows t1, t2, n: an orthonormal frame around each unit normal."""
    helper = np.zeros_like(normals)
    use_x = np.abs(normals[:, 0]) < 0.9
    helper[use_x, 0] = 1.0
    helper[~use_x, 1] = 1.0
    t1 = np.cross(normals, helper)
    t1 /= np.linalg.norm(t1, axis=1, keepdims=True)
    t2 = np.cross(normals, t1)
    return np.stack([t1, t2, normals], axis=1)


def _unit_normals(vertices, triangles):
    a, b, c = (vertices[triangles[:, i]] for i in range(3))
    cross = np.cross(b - a, c - a)
    length = np.linalg.norm(cross, axis=1, keepdims=True)
    # sampled faces have area; a degenerate one handed in by a caller gets +z rather than NaN
    normals = np.where(length > 0, cross / np.maximum(length, 1e-300), [0.0, 0.0, 1.0])
    return normals, (a + b + c) / 3.0


# ----------------------------------------------------------------------------- sampling


def _sample_counts(valid_area, valid_count, budget, per_component):
    """Samples per component: a guaranteed few, then the rest of the budget in proportion to area.

    A component cannot take more samples than it has faces; what it cannot take goes round again to
    the others, in proportion to their areas (a few passes, one per level of capping).
    """
    capacity = np.where((valid_area > 0) & (valid_count > 0), valid_count, 0)
    counts = np.minimum(per_component, capacity)
    for _ in range(8):
        remaining = int(budget) - int(counts.sum())
        open_area = np.where(counts < capacity, valid_area, 0.0)
        if remaining <= 0 or open_area.sum() <= 0:
            break
        # the slack keeps a share that is an exact integer from flipping with rounding (scaled meshes)
        share = np.floor(remaining * open_area / open_area.sum() + 1e-7).astype(np.int64)
        if share.sum() == 0:
            break
        counts = np.minimum(counts + share, capacity)
    return counts


def sample_faces(vertices, triangles, tri_component, n_components, budget=2000, per_component=4, seed=0) -> FaceSample:
    """A bounded, area-proportional sample of faces, with the area each one stands for."""
    vertices, triangles = _as_mesh(vertices, triangles)
    component = np.asarray(tri_component, dtype=np.int64).reshape(-1)
    n_components = int(n_components)
    if len(component) != len(triangles):
        raise ValueError("tri_component must have one entry per triangle")
    if len(component) and (component.min() < 0 or component.max() >= n_components):
        raise ValueError("tri_component values must lie in 0..n_components-1")
    empty = FaceSample(np.zeros(0, np.int64), np.zeros(0, np.float64), np.zeros(0, np.int64))
    if len(triangles) == 0:
        return empty

    areas = _triangle_areas(vertices, triangles)
    valid = _non_degenerate(areas)
    candidates = np.flatnonzero(valid)
    cand_comp = component[candidates]
    cand_area = areas[candidates]
    valid_area = np.bincount(cand_comp, weights=cand_area, minlength=n_components)
    valid_count = np.bincount(cand_comp, minlength=n_components)
    counts = _sample_counts(valid_area, valid_count, budget, per_component)
    if counts.sum() == 0:
        return empty

    rng = np.random.default_rng(seed)
    priority = cand_area / (1.0 - rng.random(len(candidates)))  # 1-u lies in (0, 1]
    # by component, then by falling priority (np.lexsort is ~5x slower; 16-bit ids sort by radix)
    by_priority = np.argsort(-priority)
    small = cand_comp.astype(np.int16 if n_components < 2**15 else np.int64)
    order = by_priority[np.argsort(small[by_priority], kind="stable")]
    sorted_comp = cand_comp[order]
    first = np.cumsum(valid_count) - valid_count
    rank = np.arange(len(order)) - first[sorted_comp]
    keep = rank < counts[sorted_comp]

    # tau: the priority of the first face left out of each component (0 when all are kept)
    tau = np.zeros(n_components)
    left_out = rank == counts[sorted_comp]
    tau[sorted_comp[left_out]] = priority[order[left_out]]

    chosen = order[keep]
    chosen_comp = sorted_comp[keep]
    weights = np.maximum(cand_area[chosen], tau[chosen_comp])
    # rescale so a component's weights add up to its whole area (slivers included)
    comp_area = np.bincount(component, weights=areas, minlength=n_components)
    weight_sum = np.bincount(chosen_comp, weights=weights, minlength=n_components)
    weights = weights * (comp_area[chosen_comp] / weight_sum[chosen_comp])

    faces = candidates[chosen]
    by_face = np.argsort(faces, kind="stable")
    return FaceSample(faces[by_face].astype(np.int64), weights[by_face].astype(np.float64), chosen_comp[by_face])


# ----------------------------------------------------------------------------- the point cloud


@dataclass(frozen=True)
class _Cloud:
    points: np.ndarray  # (P, 3) float64, diagonal units
    normals: np.ndarray  # (P, 3)
    trees: tuple  # one cKDTree per curvature scale (on points[::stride])
    spacing: float  # mean distance between neighbouring points, about sqrt(area / P)


def _surface_cloud(X, triangles, rng) -> _Cloud | None:
    areas = _triangle_areas(X, triangles)
    valid = np.flatnonzero(_non_degenerate(areas))
    if len(valid) == 0:
        return None
    cumulative = np.cumsum(areas[valid])
    total = cumulative[-1]
    # jittered strata along the cumulative area: even coverage, still area-proportional
    positions = (np.arange(CLOUD_SIZE) + rng.random(CLOUD_SIZE)) * (total / CLOUD_SIZE)
    picked = valid[np.minimum(np.searchsorted(cumulative, positions, side="right"), len(valid) - 1)]
    tri = triangles[picked]
    a, b, c = X[tri[:, 0]], X[tri[:, 1]], X[tri[:, 2]]
    r1, r2 = rng.random((2, CLOUD_SIZE))
    s = np.sqrt(r1)[:, None]
    points = (1 - s) * a + s * (1 - r2[:, None]) * b + s * r2[:, None] * c
    normals, _ = _unit_normals(X, tri)
    trees = tuple(cKDTree(points[::stride]) for stride, _ in CURVATURE_SCALES)
    return _Cloud(points, normals, trees, float(np.sqrt(total / CLOUD_SIZE)))


# ----------------------------------------------------------------------------- curvature and PCA


def _principal_curvatures(local, weights):
    """(q, 2) k1 >= k2 of the weighted least-squares quadric z = f(x, y) at the origin."""
    x, y, z = local[..., 0], local[..., 1], local[..., 2]
    basis = np.stack([x * x, x * y, y * y, x, y, np.ones_like(x)], axis=-1)
    weighted = (basis * weights[..., None]).transpose(0, 2, 1)
    normal = np.matmul(weighted, basis)
    rhs = np.matmul(weighted, z[..., None])
    # a tiny ridge keeps degenerate neighbourhoods (collinear points) solvable
    ridge = 1e-9 * np.trace(normal, axis1=1, axis2=2) + 1e-12
    normal += ridge[:, None, None] * np.eye(6)
    a, b, c, d, e = np.linalg.solve(normal, rhs)[..., 0].T[:5]

    g = 1.0 + d * d + e * e
    root = np.sqrt(g)
    big_l, big_m, big_n = 2 * a / root, b / root, 2 * c / root
    first_e, first_f, first_g = 1 + d * d, d * e, 1 + e * e
    gauss = (big_l * big_n - big_m * big_m) / g
    mean = -(first_e * big_n - 2 * first_f * big_m + first_g * big_l) / (2 * g)  # convex positive
    spread = np.sqrt(np.maximum(mean * mean - gauss, 0.0))
    return np.stack([mean + spread, mean - spread], axis=1)


def _pca_shape(local):
    """Normalised covariance eigenvalues (descending) and linearity, planarity, scattering; (q, 6)."""
    centred = local - local.mean(axis=1, keepdims=True)
    cov = np.matmul(centred.transpose(0, 2, 1), centred) / local.shape[1]
    ev = np.maximum(np.linalg.eigvalsh(cov)[:, ::-1], 0.0)
    ev = ev / np.maximum(ev.sum(axis=1, keepdims=True), 1e-300)
    l1 = np.maximum(ev[:, 0], 1e-300)
    ratios = np.stack([(ev[:, 0] - ev[:, 1]) / l1, (ev[:, 1] - ev[:, 2]) / l1, ev[:, 2] / l1], axis=1)
    return np.concatenate([ev, ratios], axis=1)


def _neighbourhood_features(cloud: _Cloud, centroids, frames):
    """Curvature (8 per scale) and PCA (6 per scale) blocks, plus the nearest cloud point of each query."""
    curvature, shape, nearest = [], [], None
    normals = frames[:, 2]
    for (stride, k), tree in zip(CURVATURE_SCALES, cloud.trees):
        k = min(k, tree.n)
        dist, idx = tree.query(centroids, k=k, workers=THREADS)
        dist, idx = dist.reshape(len(centroids), k), idx.reshape(len(centroids), k)
        if nearest is None:
            nearest = idx[:, 0] * stride
        rel = cloud.points[::stride][idx] - centroids[:, None, :]
        local = np.matmul(rel, frames.transpose(0, 2, 1))  # (q, k, 3) in (t1, t2, n)
        agree = np.einsum("qkd,qd->qk", cloud.normals[::stride][idx], normals) > -0.5
        weights = np.where(agree, 1.0, OPPOSED_NORMAL_WEIGHT)
        radius = np.maximum(dist[:, -1], 1e-12)
        principal = _principal_curvatures(local / radius[:, None, None], weights) / radius[:, None]
        k1, k2 = np.clip(principal, -CURVATURE_CLIP, CURVATURE_CLIP).T
        mean = 0.5 * (k1 + k2)
        block = np.stack([k1, k2, k1 * k2, mean], axis=1)
        curvature.append(np.concatenate([block, np.abs(block)], axis=1))
        shape.append(_pca_shape(local))
    return np.concatenate(curvature, axis=1), np.concatenate(shape, axis=1), nearest


# ----------------------------------------------------------------------------- pairwise: SDF, shape context, spin
#
# The hot loop of the module: ~100 elementwise operations per (query, cloud point) pair. It runs on
# float32 buffers allocated once per worker and written with out=, because fresh arrays of this size
# cost a page fault per 4 kB (which made it ~30% slower), and uses arithmetic blends instead of
# np.where, which is ~10x slower than a multiply on random masks.

_F = np.float32
_N_RAYS = 13  # the inward normal, 6 rays at 30 degrees, 6 at 60 degrees (offset by 30 degrees in azimuth)
_SC_BINS = SC_DISTANCE_BINS * SC_ANGLE_BINS
_SPIN_CELLS = SPIN_BINS * SPIN_BINS
_COS15, _COS45 = np.cos(np.radians(15.0)), np.cos(np.radians(45.0))
_COS30, _COS60 = np.cos(np.radians(30.0)), np.cos(np.radians(60.0))
_SIN30, _SIN60 = np.sin(np.radians(30.0)), np.sin(np.radians(60.0))


class _PairBuffers:
    """Scratch arrays for one chunk of q queries against P cloud points, reused chunk after chunk."""

    def __init__(self, q, p):
        self.uvh = np.empty((3 * q, p), np.float32)
        self.parallel = np.empty((q, p), np.float32)
        self.alpha2, self.rho, self.d2, self.dist, self.a, self.b, self.c, self.t = (
            np.empty((q, p), np.float32) for _ in range(8)
        )
        self.m1, self.m2, self.m3 = (np.empty((q, p), bool) for _ in range(3))
        self.key = np.empty((q, p), np.intp)

    def view(self, q):
        """The buffers cut to the first q rows (the last chunk is shorter)."""
        out = object.__new__(_PairBuffers)
        out.__dict__ = {name: array[: 3 * q] if name == "uvh" else array[:q] for name, array in self.__dict__.items()}
        return out


def _homogeneous_frames(centroids, frames):
    """(3q, 4) rows [t1 | -t1.c] for all queries, then [t2 | -t2.c], then [n | -n.c]."""
    offsets = -np.einsum("qed,qd->qe", frames, centroids)
    rows = np.concatenate([frames, offsets[:, :, None]], axis=2)  # (q, 3, 4)
    return rows.transpose(1, 0, 2).reshape(-1, 4).astype(np.float32)


def _row_counts(buf, n_bins):
    """Counts per row of the bin codes in buf.a (row offsets not yet added); codes >= n_bins are dropped."""
    q = len(buf.a)
    buf.a += np.arange(q, dtype=np.float32)[:, None] * _F(n_bins + 1)
    np.copyto(buf.key, buf.a, casting="unsafe")
    return np.bincount(buf.key.ravel(), minlength=q * (n_bins + 1)).reshape(q, n_bins + 1)[:, :n_bins]


def _shape_context_counts(buf, h):
    """Cloud points by log2 distance x angle to the face normal (bins uniform in its cosine)."""
    a, b = buf.a, buf.b
    np.maximum(buf.d2, _F(1e-12), out=a)
    np.log2(a, out=a)
    a *= _F(0.5)  # log2 of the distance
    np.floor(a, out=a)
    a += _F(SC_DISTANCE_BINS)
    np.clip(a, _F(0), _F(SC_DISTANCE_BINS - 1), out=a)
    np.maximum(buf.dist, _F(1e-12), out=b)
    np.divide(h, b, out=b)  # cosine to the outward normal
    np.subtract(_F(1), b, out=b)
    b *= _F(SC_ANGLE_BINS / 2)
    np.floor(b, out=b)
    np.clip(b, _F(0), _F(SC_ANGLE_BINS - 1), out=b)
    a *= _F(SC_ANGLE_BINS)
    a += b
    return _row_counts(buf, _SC_BINS)


def _spin_counts(buf, h):
    """Cloud points within SPIN_RADIUS by distance from the normal line x signed height along it."""
    a, b, inside, m = buf.a, buf.b, buf.m1, buf.m2
    np.less(buf.alpha2, _F(SPIN_RADIUS**2), out=inside)
    np.abs(h, out=b)
    np.less(b, _F(SPIN_RADIUS), out=m)
    inside &= m
    np.multiply(buf.rho, _F(SPIN_BINS / SPIN_RADIUS), out=a)
    np.floor(a, out=a)
    np.minimum(a, _F(SPIN_BINS - 1), out=a)
    np.add(h, _F(SPIN_RADIUS), out=b)
    b *= _F(SPIN_BINS / (2 * SPIN_RADIUS))
    np.floor(b, out=b)
    np.clip(b, _F(0), _F(SPIN_BINS - 1), out=b)
    a *= _F(SPIN_BINS)
    a += b
    # outside the support: the dropped code _SPIN_CELLS
    a -= _F(_SPIN_CELLS)
    a *= inside
    a += _F(_SPIN_CELLS)
    return _row_counts(buf, _SPIN_CELLS)


def _ray_lengths(buf, u, v, h, spacing, bend):
    """(q, 13) distance along each SDF ray to its nearest hit cloud point, inf where it hits none.

    Each point is tested against the one ray nearest to it: the ring by its polar angle, the sector by
    its azimuth. With w = -h the inward depth, the distance along a ray of the ring at polar angle p
    is t = w cos p + rho sin p cos(azimuth residual).
    """
    a, b, c, t = buf.a, buf.b, buf.c, buf.t
    on_axis, outer, m = buf.m1, buf.m2, buf.m3
    q = len(a)
    np.multiply(buf.dist, _F(-_COS15), out=a)
    np.less_equal(h, a, out=on_axis)
    np.multiply(buf.dist, _F(-_COS45), out=a)
    np.greater(h, a, out=outer)  # the 60-degree ring
    # azimuth in sixths of a turn, the outer ring's rays half a sixth further round
    np.arctan2(v, u, out=b)
    b *= _F(3 / np.pi)
    np.multiply(outer, _F(0.5), out=a)
    b -= a
    np.rint(b, out=c)  # sector
    b -= c
    b *= _F(np.pi / 3)
    np.cos(b, out=b)  # cosine of the azimuth residual
    np.multiply(outer, _F(_SIN60 - _SIN30), out=a)
    a += _F(_SIN30)
    a *= buf.rho
    a *= b
    np.multiply(outer, _F(_COS60 - _COS30), out=t)
    t += _F(_COS30)
    t *= h
    np.subtract(a, t, out=t)  # along the nearest ring ray
    np.negative(h, out=a)
    a -= t
    a *= on_axis
    t += a  # the axis ray: t = w
    # ray index: 0 the axis, 1..6 the inner ring, 7..12 the outer one
    np.less(c, _F(0), out=m)
    np.multiply(m, _F(6), out=b)
    c += b
    np.multiply(outer, _F(6), out=b)
    c += b
    c += _F(1)
    np.logical_not(on_axis, out=on_axis)
    c *= on_axis
    # deeper than twice the paraboloid of the face's own largest curvature: not the face's own surface
    np.multiply(buf.alpha2, bend, out=a)
    np.negative(a, out=a)
    np.less(h, a, out=m)
    np.less(h, _F(-SDF_EPSILON), out=outer)
    m &= outer
    # a point within one spacing of the normal line, on a sheet parallel to the face (either winding),
    # is a hit of the axis ray at its depth: it resolves panels thinner than the cloud spacing
    np.less_equal(buf.alpha2, _F(spacing**2), out=on_axis)
    on_axis &= m
    np.greater_equal(buf.parallel, _F(SDF_PARALLEL), out=outer)
    on_axis &= outer
    # ring hits may also be steeper than 10 degrees below the tangent plane (chords of curved parts)
    np.multiply(buf.dist, _F(-np.sin(SDF_MIN_ELEVATION)), out=a)
    np.minimum(a, _F(-SDF_EPSILON), out=a)
    np.less(h, a, out=outer)
    m |= outer
    np.negative(h, out=a)
    a -= t
    a *= on_axis
    t += a
    np.logical_not(on_axis, out=outer)
    c *= outer
    # otherwise within max(spacing, t tan 5deg) of its ray, capped at t tan 25deg
    np.multiply(t, t, out=b)
    np.multiply(b, _F(np.tan(SDF_TOLERANCE) ** 2), out=a)
    np.maximum(a, _F(spacing**2), out=a)
    np.multiply(b, _F(np.tan(SDF_TOLERANCE_CAP) ** 2), out=buf.alpha2)
    np.minimum(a, buf.alpha2, out=a)
    np.subtract(buf.d2, b, out=b)
    np.less_equal(b, a, out=outer)
    outer |= on_axis
    m &= outer
    dump = _F(q * _N_RAYS)
    c += np.arange(q, dtype=np.float32)[:, None] * _F(_N_RAYS)
    c -= dump
    c *= m
    c += dump
    np.copyto(buf.key, c, casting="unsafe")
    nearest = np.full(q * _N_RAYS + 1, np.inf, dtype=np.float32)
    np.minimum.at(nearest, buf.key.ravel(), t.ravel())
    return nearest[:-1].reshape(q, _N_RAYS)


def _pair_chunk(points4, normals3, centroids, frames, bend, spacing, buf):
    """Shape context counts, spin counts and SDF ray lengths of one chunk of queries."""
    q = len(centroids)
    buf = buf.view(q)
    np.matmul(_homogeneous_frames(centroids, frames), points4, out=buf.uvh)
    np.matmul(frames[:, 2].astype(np.float32), normals3, out=buf.parallel)
    np.abs(buf.parallel, out=buf.parallel)
    u, v, h = buf.uvh[:q], buf.uvh[q : 2 * q], buf.uvh[2 * q :]
    np.multiply(u, u, out=buf.alpha2)
    np.multiply(v, v, out=buf.a)
    buf.alpha2 += buf.a
    np.sqrt(buf.alpha2, out=buf.rho)
    np.multiply(h, h, out=buf.d2)
    buf.d2 += buf.alpha2
    np.sqrt(buf.d2, out=buf.dist)
    context = _shape_context_counts(buf, h)
    spin = _spin_counts(buf, h)
    rays = _ray_lengths(buf, u, v, h, spacing, bend)  # last: it overwrites alpha2
    return context, spin, rays


def _pair_range(points4, normals3, centroids, frames, bend, spacing, context, spin, rays):
    """Fill rows of the result arrays for these queries, chunk by chunk, with one set of buffers."""
    chunk = max(1, PAIR_CHUNK // points4.shape[1])
    buf = _PairBuffers(min(chunk, len(centroids)), points4.shape[1])
    for start in range(0, len(centroids), chunk):
        part = slice(start, start + chunk)
        context[part], spin[part], rays[part] = _pair_chunk(
            points4, normals3, centroids[part], frames[part], bend[part], spacing, buf
        )


def _normalise_rows(counts):
    counts = counts.astype(np.float64)
    return counts / np.maximum(counts.sum(axis=1, keepdims=True), 1)


def _robust_ray_mean(lengths, fallback):
    """Mean of the ray lengths within one std of their median (Shapira); fallback where no ray hit."""
    lengths = lengths.astype(np.float64)
    hit = np.isfinite(lengths)
    n = hit.sum(axis=1)
    rows = np.arange(len(lengths))
    ordered = np.sort(lengths, axis=1)
    lo, hi = np.maximum((n - 1) // 2, 0), np.maximum(n // 2, 0)
    median = 0.5 * (ordered[rows, np.minimum(lo, _N_RAYS - 1)] + ordered[rows, np.minimum(hi, _N_RAYS - 1)])
    safe = np.where(hit, lengths, 0.0)
    count = np.maximum(n, 1)
    mean = safe.sum(axis=1) / count
    std = np.sqrt((np.where(hit, safe - mean[:, None], 0.0) ** 2).sum(axis=1) / count)
    median = np.where(n > 0, median, 0.0)
    keep = hit & (np.abs(safe - median[:, None]) <= std[:, None] + 1e-12)
    kept = np.where(keep, safe, 0.0).sum(axis=1) / np.maximum(keep.sum(axis=1), 1)
    return np.where(n > 0, kept, fallback)


def _shape_diameter(lengths):
    """SDF from the (q, 13) ray lengths: the robust mean, capped by the axis ray.

    Below the cloud spacing the oblique rays only find points about a spacing away, while the axis
    ray (any point within a spacing of the normal line) still measures a thin panel's thickness.
    """
    return np.minimum(_robust_ray_mean(lengths, fallback=1.0), lengths[:, 0])


def _pair_features(cloud: _Cloud, centroids, frames, bend):
    """SDF (q,), shape context (q, 30) and spin images (q, 25), from one set of query-to-cloud vectors per chunk."""
    points4 = np.concatenate([cloud.points, np.ones((len(cloud.points), 1))], axis=1).T.astype(np.float32)
    normals3 = np.ascontiguousarray(cloud.normals.T, dtype=np.float32)
    n = len(centroids)
    context = np.zeros((n, _SC_BINS), np.int64)
    spin = np.zeros((n, _SPIN_CELLS), np.int64)
    rays = np.zeros((n, _N_RAYS), np.float32)
    workers = max(1, min(THREADS, n // 256))  # threads only pay off on enough queries
    bounds = np.linspace(0, n, workers + 1).astype(int)
    jobs = [slice(lo, hi) for lo, hi in zip(bounds[:-1], bounds[1:])]

    def run(rows):
        queries = (centroids[rows], frames[rows], bend[rows])
        _pair_range(points4, normals3, *queries, cloud.spacing, context[rows], spin[rows], rays[rows])

    if workers == 1:
        run(jobs[0])
    else:
        # numpy releases the GIL inside its loops; each worker owns its rows and its buffers
        with ThreadPoolExecutor(workers) as pool:
            list(pool.map(run, jobs))
    return _shape_diameter(rays), _normalise_rows(context), _normalise_rows(spin)


# ----------------------------------------------------------------------------- average geodesic distance


def _average_geodesic(cloud: _Cloud, rng):
    """AGD of every cloud point: mean graph distance to a few random sources over a kNN graph."""
    points = cloud.points
    n = len(points)
    k = min(AGD_NEIGHBOURS + 1, n)
    dist, idx = cloud.trees[0].query(points, k=k)
    dist, idx = dist.reshape(n, k)[:, 1:], idx.reshape(n, k)[:, 1:]
    # explicit zeros would read as missing edges
    graph = csr_matrix((np.maximum(dist.ravel(), 1e-12), (np.repeat(np.arange(n), k - 1), idx.ravel())), shape=(n, n))
    sources = rng.choice(n, size=min(AGD_SOURCES, n), replace=False)
    geodesic = dijkstra(graph, directed=False, indices=sources)
    finite = np.isfinite(geodesic)
    if not finite.all():
        # another piece of the cloud: one jump the length of the straight line, beyond the longest path
        longest = geodesic[finite].max() if finite.any() else 0.0
        straight = np.linalg.norm(points[None, :, :] - points[sources][:, None, :], axis=2)
        geodesic = np.where(finite, geodesic, longest + straight)
    return geodesic.mean(axis=0)


# ----------------------------------------------------------------------------- local features


def _sdf_columns(sdf, weights):
    median = _weighted_quantile(sdf, weights, 0.5)
    largest = max(float(sdf.max()), 1e-12)
    logs = [np.log(sdf / largest * alpha + 1) / np.log(alpha + 1) for alpha in SDF_LOG_ALPHAS]
    return np.stack([sdf, sdf / max(median, 1e-12)] + logs, axis=1)


def _agd_columns(agd_cloud, nearest):
    ordered = np.sort(agd_cloud)
    agd = agd_cloud[nearest]
    rank = np.searchsorted(ordered, agd, side="left") / max(len(ordered) - 1, 1)
    return np.stack([agd / max(ordered[0], 1e-12), rank, agd], axis=1)


def local_features(vertices, triangles, sample: FaceSample, seed=0) -> np.ndarray:
    """(S, len(LOCAL_FEATURE_NAMES)) float32 unweighted features of the sampled faces."""
    vertices, triangles = _as_mesh(vertices, triangles)
    faces = np.asarray(sample.faces, dtype=np.int64)
    out = np.zeros((len(faces), len(LOCAL_FEATURE_NAMES)), dtype=np.float32)
    if len(faces) == 0:
        return out
    X, lo, hi, _ = _normalised_frame(vertices, triangles)
    rng = np.random.default_rng(seed)
    cloud = _surface_cloud(X, triangles, rng)
    if cloud is None:
        return out

    normals, centroids = _unit_normals(X, triangles[faces])
    frames = _tangent_frames(normals)
    curvature, shape, nearest = _neighbourhood_features(cloud, centroids, frames)
    # the largest principal curvature at the finest scale tells the face's own surface from a far side
    bend = np.clip(curvature[:, 0], SDF_MIN_BEND, CURVATURE_CLIP).astype(np.float32)[:, None]
    sdf, context, spin = _pair_features(cloud, centroids, frames, bend)
    agd = _average_geodesic(cloud, rng)
    height = (centroids[:, 2] - lo[2]) / (hi[2] - lo[2]) if hi[2] > lo[2] else np.full(len(faces), 0.5)
    columns = [
        curvature,
        shape,
        _sdf_columns(sdf, np.asarray(sample.weights, dtype=np.float64)),
        _agd_columns(agd, nearest),
        context,
        spin,
        np.stack([np.abs(normals[:, 2]), normals[:, 2], height], axis=1),
    ]
    out[:] = np.concatenate(columns, axis=1)
    return np.nan_to_num(out, nan=0.0, posinf=0.0, neginf=0.0)


# ----------------------------------------------------------------------------- global descriptors


def _weighted_quantile(x, weights, q):
    order = np.argsort(x, kind="stable")
    cumulative = np.cumsum(weights[order])
    if len(x) == 0 or cumulative[-1] <= 0:
        return float(np.median(x)) if len(x) else 0.0
    return float(x[order[min(np.searchsorted(cumulative, (q - 1e-9) * cumulative[-1]), len(x) - 1)]])


def _weighted_medians(x, weights, component, n_components):
    order = np.lexsort((x, component))
    cumulative = np.cumsum(weights[order])
    count = np.bincount(component, minlength=n_components)
    total = np.bincount(component, weights=weights, minlength=n_components)
    first = np.cumsum(count) - count
    before = np.cumsum(total) - total
    present = np.flatnonzero(count)
    # the lower median; the slack keeps an exact half from flipping with rounding
    pos = np.searchsorted(cumulative, before[present] + (0.5 - 1e-9) * total[present], side="left")
    pos = np.clip(pos, first[present], first[present] + count[present] - 1)
    medians = np.zeros(n_components)
    medians[present] = x[order[pos]]
    return medians


def _weighted_descriptor(x, weights, component, n_components, edges):
    """(C, 5 + 8): weighted mean, median, variance, skewness, excess kurtosis, histogram."""
    total = np.bincount(component, weights=weights, minlength=n_components)
    inverse = np.divide(1.0, total, out=np.zeros_like(total), where=total > 0)
    mean = np.bincount(component, weights=weights * x, minlength=n_components) * inverse
    dev = x - mean[component]
    m2, m3, m4 = (np.bincount(component, weights=weights * dev**p, minlength=n_components) * inverse for p in (2, 3, 4))
    std = np.sqrt(m2)
    flat = std <= 1e-9 * (1 + np.abs(mean))
    m2 = np.where(flat, 0.0, m2)
    skew = np.where(flat, 0.0, m3 / np.where(flat, 1.0, std**3))
    kurt = np.where(flat, 0.0, m4 / np.where(flat, 1.0, m2 * m2) - 3.0)
    median = _weighted_medians(x, weights, component, n_components)
    bins = np.digitize(x, edges)
    hist = np.bincount(component * _HISTOGRAM_BINS + bins, weights=weights, minlength=n_components * _HISTOGRAM_BINS)
    hist = hist.reshape(n_components, _HISTOGRAM_BINS) * inverse[:, None]
    return np.column_stack([mean, median, m2, skew, kurt, hist])


def global_features(local: np.ndarray, sample: FaceSample, n_components: int) -> np.ndarray:
    """(C, len(GLOBAL_FEATURE_NAMES)) float32 per-component distributions of curvature, SDF and AGD."""
    n_components = int(n_components)
    local = np.asarray(local, dtype=np.float64)
    component = np.asarray(sample.component, dtype=np.int64)
    weights = np.asarray(sample.weights, dtype=np.float64)
    if len(component) == 0:
        return np.zeros((n_components, len(GLOBAL_FEATURE_NAMES)), dtype=np.float32)
    blocks = []
    for _, column, transform, edges in _GLOBAL_SOURCES:
        x = transform(local[:, LOCAL_FEATURE_NAMES.index(column)])
        blocks.append(_weighted_descriptor(x, weights, component, n_components, np.asarray(edges)))
    out = np.concatenate(blocks, axis=1).astype(np.float32)
    return np.nan_to_num(out, nan=0.0, posinf=0.0, neginf=0.0)


# ----------------------------------------------------------------------------- context features


def _component_extremes(corners, component, n_components):
    """Per-component min and max corner coordinates, (C, 3) each, and which components have triangles."""
    lo = np.full((n_components, 3), np.inf)
    hi = np.full((n_components, 3), -np.inf)
    a, b, c = corners
    for axis in range(3):
        values = a[:, axis], b[:, axis], c[:, axis]
        np.minimum.at(lo[:, axis], component, np.minimum(np.minimum(*values[:2]), values[2]))
        np.maximum.at(hi[:, axis], component, np.maximum(np.maximum(*values[:2]), values[2]))
    present = np.bincount(component, minlength=n_components) > 0
    lo[~present] = hi[~present] = 0.0
    return lo, hi, present


def _principal_axis_z(corners, weights, component, n_components):
    """|z| of the major axis of each component's exact area-weighted second moments, and its centroid."""
    total = np.bincount(component, weights=weights, minlength=n_components)
    inverse = np.divide(1.0, total, out=np.zeros_like(total), where=total > 0)
    a, b, c = corners
    s = a + b + c
    mean = np.stack([np.bincount(component, weights=weights * s[:, i], minlength=n_components) for i in range(3)], 1)
    mean *= inverse[:, None] / 3.0
    cov = np.zeros((n_components, 3, 3))
    for i in range(3):
        for j in range(i, 3):
            # E[x_i x_j] of the uniform distribution on a triangle: (sum v v^T + s s^T) / 12
            moment = (a[:, i] * a[:, j] + b[:, i] * b[:, j] + c[:, i] * c[:, j] + s[:, i] * s[:, j]) / 12.0
            value = np.bincount(component, weights=weights * moment, minlength=n_components) * inverse
            cov[:, i, j] = cov[:, j, i] = value - mean[:, i] * mean[:, j]
    ev, vectors = np.linalg.eigh(cov)
    axis_z = np.abs(vectors[:, 2, -1])
    return np.where(ev[:, -1] > 1e-15, axis_z, 0.0), mean


def _vertical_rank(z):
    if len(z) <= 1:
        return np.full(len(z), 0.5)
    ordered = np.sort(z)
    # ties share the mean of their ranks
    rank = 0.5 * (np.searchsorted(ordered, z, side="left") + np.searchsorted(ordered, z, side="right") - 1)
    return rank / (len(z) - 1)


def context_features(vertices, triangles, tri_component, n_components) -> np.ndarray:
    """(C, len(CONTEXT_FEATURE_NAMES)) float32: where each component sits in the object."""
    vertices, triangles = _as_mesh(vertices, triangles)
    component = np.asarray(tri_component, dtype=np.int64).reshape(-1)
    n_components = int(n_components)
    out = np.zeros((n_components, len(CONTEXT_FEATURE_NAMES)), dtype=np.float32)
    if len(triangles) == 0 or n_components == 0:
        return out
    X, lo, hi, _ = _normalised_frame(vertices, triangles)
    corners = tuple(X[triangles[:, i]] for i in range(3))
    areas = _corner_areas(*corners)
    comp_area = np.bincount(component, weights=areas, minlength=n_components)
    # components without area are described by their triangles counted equally
    weights = np.where(comp_area[component] > 0, areas, 1.0)

    axis_z, centroid = _principal_axis_z(corners, weights, component, n_components)
    c_lo, c_hi, present = _component_extremes(corners, component, n_components)
    extent = hi - lo
    flat = extent <= 1e-12
    scale = np.where(flat, 1.0, extent)

    def relative(p):
        return np.where(flat, 0.5, (p - lo) / scale)

    c_extent = c_hi - c_lo
    rel_extent = np.where(flat, 1.0, c_extent / scale)
    total_area = comp_area.sum()
    fraction = comp_area / total_area if total_area > 0 else np.full(n_components, 1.0 / n_components)
    log_fraction = np.log(np.maximum(fraction, AREA_FRACTION_FLOOR))
    largest = c_extent.max(axis=1)
    aspect = np.divide(c_extent[:, 2], largest, out=np.zeros(n_components), where=largest > 1e-12)

    rank = np.zeros(n_components)
    # rounded so parts at one height (four legs) tie whatever the rounding of their coordinates
    rank[present] = _vertical_rank(np.round(relative(centroid)[present, 2], 6))
    features = np.column_stack(
        [relative(centroid), relative(c_lo), relative(c_hi), rel_extent, log_fraction, aspect, axis_z, rank]
    )
    features[~present] = 0.0
    features[~present, CONTEXT_FEATURE_NAMES.index("log_area_fraction")] = np.log(AREA_FRACTION_FLOOR)
    out[:] = np.nan_to_num(features, nan=0.0, posinf=0.0, neginf=0.0)
    return out
