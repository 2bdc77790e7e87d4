"""Part labels per face, for meshes that are one connected piece (a scan, a merged export).

After Kalogerakis, Hertzmann and Singh, "Learning 3D mesh segmentation and
labeling" (SIGGRAPH 2010): a conditional random field over the faces,

    E(c) = sum_i a_i U_i(c_i)  +  lambda * sum_(i,j) l_ij G(theta_ij) [c_i != c_j]

  * unary U_i(c) = -log P(c | x_i), the per-face JointBoost probabilities of the
    face's local features x_i (core/mesh_features.py), weighted by the face's
    area a_i relative to the mean face area;
  * pairwise, over the mesh edges: l_ij the edge's length relative to the mean
    edge length, G(theta) = -log(max(theta / pi, ANGLE_FLOOR)) with theta the
    dihedral angle (0 where the surface is flat): a boundary is cheap along a
    crease and dear across a smooth surface. The angle is measured from the
    faces' directions away from the edge, not their normals, so flipped
    faces fake no creases;
  * minimised by alpha-expansion (Boykov, Veksler and Zabih 2001): one binary
    min cut per label, repeated until no label lowers the energy. The cut is
    scipy's maximum_flow, on integer capacities (the energies scaled to sum to
    about 2^30 and rounded); an expansion is kept only if the exact (float)
    energy falls, so the energy never rises whatever the rounding.

Features. Local features cost O(S * CLOUD_SIZE) for S queried faces (0.5-0.8 ms a
face on 2 cores), so at most FEATURE_BUDGET faces are queried, drawn in
proportion to area; every other face takes the probabilities of the nearest
queried face along the mesh (Dijkstra over the face graph, straight-line
nearest for pieces without a queried face). The graph cut then places the
boundaries at the creases face by face.

Orientation. ORIENTATION_FEATURES (the normal's z and the height) assume an
upright, Z-up mesh; a classifier trained on meshes of arbitrary orientation
leaves them out (FaceClassifier.columns names the columns it uses).
POSITION_FEATURES go further, for upright furniture facing -Y as the product
gets it: where the face sits across (0 on the middle plane, 1 at a side) and
front to back (0 front, 1 back) in the object's box, what tells an arm from a
seat and a back from a front rail, which no local shape feature sees.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np
from scipy.sparse import csr_matrix
from scipy.sparse.csgraph import breadth_first_order, dijkstra, maximum_flow
from scipy.spatial import cKDTree

from . import components, mesh_features
from .errors import ColorizerError
from .jointboost import JointBoost

FEATURE_BUDGET = 4000
ORIENTATION_FEATURES = ("normal_z_abs", "normal_z", "height")
POSITION_FEATURES = ("side", "depth")
FACE_FEATURE_NAMES = mesh_features.LOCAL_FEATURE_NAMES + POSITION_FEATURES
DEFAULT_SMOOTHNESS = 4.0  # lambda: the PSB sweep is flat from 4 to 16 on chairs and tables (reports/psb.json)
ANGLE_FLOOR = 1e-3       # theta / pi below this counts as flat: the largest pairwise cost, -log(1e-3) ~ 6.9
PROBABILITY_FLOOR = 1e-4  # the largest unary cost, -log(1e-4) ~ 9.2
MAX_CYCLES = 10
MAX_FACES = 2_000_000
DOMINANT_SHARE = 0.8  # one component with this share of the area: label faces, not components
_CAPACITY_TOTAL = float(2**30)  # the sum of all capacities of a cut stays below int32's range

_SCHEMA = "furniture_colorizer.face_classifier"
_VERSION = 1


class FaceLabelError(ColorizerError):
    """A mesh whose faces cannot be labelled, or a face classifier that cannot be used."""


# ----------------------------------------------------------------------------- input


def check_mesh(vertices, triangles) -> tuple[np.ndarray, np.ndarray]:
    """(V, 3) float64 vertices and (F, 3) int64 triangles, or a FaceLabelError saying what is wrong."""
    vertices = np.asarray(vertices)
    triangles = np.asarray(triangles)
    if vertices.dtype.kind not in "iuf" or vertices.ndim != 2 or vertices.shape[1] != 3 or len(vertices) == 0:
        raise FaceLabelError("the mesh has no vertices (expected a (V, 3) array of coordinates)")
    if triangles.ndim != 2 or triangles.shape[1] != 3 or len(triangles) == 0:
        raise FaceLabelError("the mesh has no triangles (expected a (F, 3) array of vertex indices)")
    if triangles.dtype.kind not in "iu":
        raise FaceLabelError("triangle corners must be integer vertex indices")
    if len(triangles) > MAX_FACES:
        raise FaceLabelError(f"the mesh has {len(triangles)} faces; at most {MAX_FACES} can be labelled face by face")
    vertices = vertices.astype(np.float64)
    triangles = triangles.astype(np.int64)
    if triangles.min() < 0 or triangles.max() >= len(vertices):
        raise FaceLabelError("the mesh has triangles that refer to missing vertices")
    if not np.isfinite(vertices).all():
        raise FaceLabelError("the mesh has vertices at infinite or undefined positions")
    return vertices, triangles


def normalised(vertices, triangles) -> np.ndarray:
    """Vertices centred on the used vertices' bounding box, in units of its diagonal (or a FaceLabelError)."""
    used = vertices[np.unique(triangles)]
    lo, hi = used.min(axis=0), used.max(axis=0)
    diagonal = float(np.linalg.norm(hi - lo))
    if not np.isfinite(diagonal) or diagonal <= 0:
        raise FaceLabelError("every vertex of the mesh is at one point")
    X = (vertices - 0.5 * (lo + hi)) / diagonal
    if not _areas(X, triangles).any():
        raise FaceLabelError("every face of the mesh has zero area")
    return X


def _areas(X, triangles):
    return mesh_features._triangle_areas(X, triangles)


# ----------------------------------------------------------------------------- the face graph


@dataclass(frozen=True)
class FaceGraph:
    """Pairs of faces sharing an edge, with the edge's length and dihedral angle."""

    n_faces: int
    pairs: np.ndarray   # (E, 2) int64
    length: np.ndarray  # (E,) float64, in the units of the vertices given
    angle: np.ndarray   # (E,) float64 in [0, pi]: 0 flat, pi folded back onto itself


def face_graph(vertices, triangles) -> FaceGraph:
    """Faces that share an edge, after welding duplicate vertices.

    An edge shared by k > 2 faces (non-manifold) links them in a chain (k - 1 pairs). The dihedral
    angle comes from the two faces' directions away from the edge, not from their normals, so it
    does not depend on the winding (flipped faces fake no creases): theta = pi - the angle between
    the perpendiculars from the edge to the two opposite corners (0 where the faces continue each
    other flat, pi where one folds back onto the other). Two copies of one face, and zero-area
    faces, count as flat with their neighbours.
    """
    vertices = np.asarray(vertices, dtype=np.float64)
    triangles = np.asarray(triangles, dtype=np.int64)
    n_faces = len(triangles)
    welded = components.weld_vertices(vertices)
    position = np.zeros((int(welded.max()) + 1, 3))
    position[welded] = vertices  # the welded representatives' positions
    corners = welded[triangles]
    a = corners.reshape(-1)
    b = corners[:, [1, 2, 0]].reshape(-1)
    c = corners[:, [2, 0, 1]].reshape(-1)  # the corner opposite each edge
    face = np.repeat(np.arange(n_faces), 3)
    ends = np.flatnonzero(a != b)  # an edge between a vertex and itself joins nothing
    a, b, c, face = a[ends], b[ends], c[ends], face[ends]
    lo, hi = np.minimum(a, b), np.maximum(a, b)
    key = lo * (int(welded.max()) + 1) + hi
    order = np.argsort(key, kind="stable")
    key, face, lo, hi, c = key[order], face[order], lo[order], hi[order], c[order]
    same = np.flatnonzero((key[1:] == key[:-1]) & (face[1:] != face[:-1]))
    i, j = face[same], face[same + 1]
    p, q = position[lo[same]], position[hi[same]]
    edge = q - p
    length = np.linalg.norm(edge, axis=1)
    unit = edge / np.maximum(length, 1e-300)[:, None]

    def away(opposite):
        d = position[opposite] - p
        d -= np.einsum("ij,ij->i", d, unit)[:, None] * unit
        norm = np.linalg.norm(d, axis=1)
        return d / np.maximum(norm, 1e-300)[:, None], norm > 1e-12 * np.maximum(length, 1e-300)

    di, ok_i = away(c[same])
    dj, ok_j = away(c[same + 1])
    between = np.arccos(np.clip(np.einsum("ij,ij->i", di, dj), -1.0, 1.0))
    flat = ~(ok_i & ok_j) | (c[same] == c[same + 1])
    angle = np.where(flat, 0.0, np.pi - between)
    return FaceGraph(n_faces, np.column_stack([i, j]).astype(np.int64), length, angle)


def smoothness_weights(graph: FaceGraph) -> np.ndarray:
    """(E,) l_ij G(theta_ij): the cost of a label boundary across each edge, before lambda."""
    if len(graph.length) == 0:
        return np.zeros(0)
    mean = float(graph.length.mean())
    relative = graph.length / mean if mean > 0 else np.ones(len(graph.length))
    return relative * -np.log(np.maximum(graph.angle / np.pi, ANGLE_FLOOR))


def unary_costs(proba, areas) -> np.ndarray:
    """(F, K) a_i (-log P(c | x_i)), areas relative to the mean face area."""
    proba = np.asarray(proba, dtype=np.float64)
    areas = np.asarray(areas, dtype=np.float64)
    mean = float(areas.mean()) if len(areas) else 0.0
    weight = areas / mean if mean > 0 else np.ones(len(areas))
    return weight[:, None] * -np.log(np.maximum(proba, PROBABILITY_FLOOR))


# ----------------------------------------------------------------------------- alpha-expansion


def energy(unary, pairs, weights, labels) -> float:
    """sum_i unary[i, labels_i] + sum_(i,j) weights_ij [labels_i != labels_j]."""
    labels = np.asarray(labels)
    data = float(unary[np.arange(len(labels)), labels].sum())
    if len(pairs) == 0:
        return data
    return data + float(weights[labels[pairs[:, 0]] != labels[pairs[:, 1]]].sum())


def _sink_side(n, source_cap, sink_cap, pairs, pair_cap) -> np.ndarray:
    """Minimum s-t cut of nodes 0..n-1: True for the nodes on the sink's side.

    Capacities are non-negative floats, scaled and rounded to integers here.
    """
    total = float(source_cap.sum() + sink_cap.sum() + pair_cap.sum())
    if total <= 0:
        return np.zeros(n, dtype=bool)
    scale = _CAPACITY_TOTAL / total
    s, t = n, n + 1
    nodes = np.arange(n)
    rows = np.concatenate([np.full(n, s), nodes, pairs[:, 0]])
    cols = np.concatenate([nodes, np.full(n, t), pairs[:, 1]])
    caps = np.rint(np.concatenate([source_cap, sink_cap, pair_cap]) * scale).astype(np.int64)
    keep = caps > 0
    capacity = csr_matrix((caps[keep].astype(np.int32), (rows[keep], cols[keep])), shape=(n + 2, n + 2))
    capacity.sum_duplicates()
    flow = maximum_flow(capacity, s, t).flow
    residual = (capacity - flow).tocsr()
    residual.data = (residual.data > 0).astype(np.int8)
    residual.eliminate_zeros()
    reachable = breadth_first_order(residual, s, directed=True, return_predecessors=False)
    sink = np.ones(n + 2, dtype=bool)
    sink[reachable] = False
    return sink[:n]


def _expansion(unary, pairs, weights, labels, alpha) -> np.ndarray:
    """The labels after the best alpha-expansion move from `labels` (Kolmogorov and Zabih's construction).

    x_i = 1 (sink side) takes alpha. An edge's energies E(x_i, x_j): A = w[l_i != l_j], B = E(0, 1) =
    w[l_i != alpha], C = E(1, 0) = w[alpha != l_j], D = 0, written as
    A + (C - A) x_i + (D - C) x_j + (B + C - A - D)(1 - x_i) x_j, the last a capacity i -> j.
    """
    n = len(labels)
    rows = np.arange(n)
    linear = unary[rows, alpha] - unary[rows, labels]
    if len(pairs):
        li, lj = labels[pairs[:, 0]], labels[pairs[:, 1]]
        w = weights
        A = np.where(li != lj, w, 0.0)
        B = np.where(li != alpha, w, 0.0)
        C = np.where(lj != alpha, w, 0.0)
        linear = linear + np.bincount(pairs[:, 0], weights=C - A, minlength=n) - np.bincount(pairs[:, 1], weights=C, minlength=n)
        pair_cap = np.maximum(B + C - A, 0.0)  # >= 0: Potts is a metric
    else:
        pair_cap = np.zeros(0)
    take = _sink_side(n, np.maximum(linear, 0.0), np.maximum(-linear, 0.0), pairs, pair_cap)
    return np.where(take, alpha, labels)


def alpha_expansion(unary, pairs, weights, labels=None, max_cycles=MAX_CYCLES):
    """Labels minimising `energy` by alpha-expansion, and the energy after every accepted move.

    Starts from `labels` (default: each face's cheapest label); a cycle tries every label once; stops
    after a cycle without improvement or `max_cycles`. energies[0] is the starting energy and the
    sequence never rises.
    """
    unary = np.asarray(unary, dtype=np.float64)
    n, k = unary.shape
    pairs = np.asarray(pairs, dtype=np.int64).reshape(-1, 2)
    weights = np.asarray(weights, dtype=np.float64).reshape(-1)
    if len(weights) != len(pairs):
        raise ValueError("one weight per pair of faces is needed")
    if (weights < 0).any() or not np.isfinite(weights).all() or not np.isfinite(unary).all():
        raise ValueError("unary costs must be finite and pair weights finite and non-negative")
    labels = unary.argmin(axis=1) if labels is None else np.asarray(labels, dtype=np.int64).copy()
    current = energy(unary, pairs, weights, labels)
    energies = [current]
    # A label needs no new try until some move succeeds: its expansion from the same labels fails
    # again, and right after its own success it cannot improve either (every alpha-expansion of the
    # new labels is one of the old labels too). Stop once every label is settled so.
    settled = set()
    for _ in range(int(max_cycles)):
        for alpha in range(k):
            if alpha in settled:
                continue
            proposal = _expansion(unary, pairs, weights, labels, alpha)
            value = energy(unary, pairs, weights, proposal)
            if value < current - 1e-9 * max(1.0, abs(current)):
                labels, current, settled = proposal, value, set()
                energies.append(current)
            settled.add(alpha)
        if len(settled) == k:
            break
    return labels, energies


# ----------------------------------------------------------------------------- features and propagation


def query_faces(X, triangles, budget=FEATURE_BUDGET, seed=0) -> mesh_features.FaceSample:
    """Every face when there are at most `budget`, else `budget` faces drawn in proportion to area."""
    n = len(triangles)
    if n <= budget:
        return mesh_features.FaceSample(np.arange(n, dtype=np.int64), _areas(X, triangles), np.zeros(n, np.int64))
    return mesh_features.sample_faces(X, triangles, np.zeros(n, np.int64), 1, budget=budget, per_component=budget, seed=seed)


def propagate(X, triangles, graph: FaceGraph, faces, values) -> np.ndarray:
    """Per-face rows of `values` (given at `faces`): each face takes the nearest given face's row.

    Nearest along the mesh (Dijkstra over the face graph, edges as long as the distance between the
    two faces' centroids); a face in a piece without a given face takes the nearest by straight line.
    """
    faces = np.asarray(faces, dtype=np.int64)
    values = np.asarray(values)
    n = len(triangles)
    if len(faces) == n and np.array_equal(faces, np.arange(n)):
        return values
    if len(faces) == 0:
        raise FaceLabelError("no face of the mesh has area to compute features on")
    centroids = X[triangles].mean(axis=1)
    i, j = graph.pairs[:, 0], graph.pairs[:, 1]
    step = np.maximum(np.linalg.norm(centroids[i] - centroids[j], axis=1), 1e-12)  # zeros would read as no edge
    adjacency = csr_matrix((step, (i, j)), shape=(n, n))
    _, _, source = dijkstra(adjacency, directed=False, indices=faces, min_only=True, return_predecessors=True)
    nearest = np.asarray(source, dtype=np.int64)
    lost = nearest < 0
    if lost.any():
        _, k = cKDTree(centroids[faces]).query(centroids[lost])
        nearest[lost] = faces[k]
    row = np.empty(n, dtype=np.int64)
    row[faces] = np.arange(len(faces))
    return values[row[nearest]]


# ----------------------------------------------------------------------------- the classifier


@dataclass(frozen=True)
class FaceClassifier:
    """A per-face JointBoost over named local feature columns, with its labels and smoothness lambda."""

    labels: tuple
    boost: JointBoost
    columns: tuple = mesh_features.LOCAL_FEATURE_NAMES  # of FACE_FEATURE_NAMES
    smoothness: float = DEFAULT_SMOOTHNESS
    # > 0: `smoothness` holds for a piece of this many faces, another's is scaled by sqrt(faces / this).
    # Relative to the mean face and edge, the data term grows with the face count and the boundary term
    # with its square root, so one lambda over-smooths coarse meshes and under-smooths fine ones.
    reference_faces: float = 0.0
    _index: np.ndarray = field(init=False, repr=False, compare=False)

    def __post_init__(self):
        unknown = [c for c in self.columns if c not in FACE_FEATURE_NAMES]
        if unknown:
            raise FaceLabelError(f"the face classifier uses features this version does not compute: {unknown[:3]}")
        if self.boost.n_features != len(self.columns) or self.boost.n_classes != len(self.labels):
            raise FaceLabelError("the face classifier's arrays do not match its columns and labels")
        if not np.isfinite(self.smoothness) or self.smoothness < 0:
            raise FaceLabelError("the face classifier's smoothness must be a non-negative number")
        if not np.isfinite(self.reference_faces) or self.reference_faces < 0:
            raise FaceLabelError("the face classifier's reference face count must be a non-negative number")
        index = np.array([FACE_FEATURE_NAMES.index(c) for c in self.columns], dtype=np.intp)
        object.__setattr__(self, "_index", index)

    @property
    def uses_position(self) -> bool:
        return any(c in POSITION_FEATURES for c in self.columns)

    @classmethod
    def fit(cls, local, y, labels, sample_weight=None, columns=mesh_features.LOCAL_FEATURE_NAMES,
            smoothness=DEFAULT_SMOOTHNESS, rounds=150, bins=32, reference_faces=0.0) -> "FaceClassifier":
        """Trains on rows of local features (all LOCAL_FEATURE_NAMES columns, then the POSITION_FEATURES when
        `columns` use them: `with_position`) and label indices y."""
        index = [FACE_FEATURE_NAMES.index(c) for c in columns]
        boost = JointBoost.fit(np.asarray(local)[:, index], y, len(labels), sample_weight=sample_weight,
                               rounds=rounds, bins=bins)
        return cls(tuple(labels), boost, tuple(columns), float(smoothness), float(reference_faces))

    def smoothness_for(self, n_faces: int) -> float:
        """lambda for a piece of n_faces faces."""
        if self.reference_faces <= 0:
            return self.smoothness
        return self.smoothness * float(np.sqrt(max(int(n_faces), 1) / self.reference_faces))

    def predict_proba(self, local) -> np.ndarray:
        """(S, K) label probabilities of rows as `fit` takes them."""
        return self.boost.predict_proba(np.asarray(local)[:, self._index])

    def to_arrays(self) -> dict:
        return {**self.boost.to_arrays("boost_"), "labels": np.array(self.labels, dtype=str),
                "columns": np.array(self.columns, dtype=str), "smoothness": np.array(self.smoothness),
                "reference_faces": np.array(self.reference_faces),
                "schema": np.array(_SCHEMA), "schema_version": np.array(_VERSION)}

    @classmethod
    def from_arrays(cls, arrays) -> "FaceClassifier":
        try:
            if str(arrays["schema"]) != _SCHEMA or int(arrays["schema_version"]) != _VERSION:
                raise FaceLabelError("not a face classifier of this version")
            labels = tuple(str(s) for s in np.asarray(arrays["labels"]).reshape(-1))
            columns = tuple(str(s) for s in np.asarray(arrays["columns"]).reshape(-1))
            reference = float(arrays["reference_faces"]) if "reference_faces" in arrays else 0.0
            return cls(labels, JointBoost.from_arrays(arrays, "boost_"), columns, float(arrays["smoothness"]),
                       reference)
        except (KeyError, TypeError, ValueError) as exc:
            raise FaceLabelError(f"the face classifier is corrupt: {exc}") from None

    def save(self, path) -> None:
        np.savez_compressed(path, **self.to_arrays())

    @classmethod
    def load(cls, path) -> "FaceClassifier":
        try:
            with np.load(path, allow_pickle=False) as arrays:
                return cls.from_arrays({k: arrays[k] for k in arrays.files})
        except (OSError, ValueError) as exc:
            raise FaceLabelError(f"cannot read the face classifier {path}: {exc}") from None


# ----------------------------------------------------------------------------- labelling


@dataclass(frozen=True)
class FaceLabelling:
    names: tuple             # the classifier's labels
    labels: np.ndarray       # (F,) index into names, after the graph cut
    unary_labels: np.ndarray  # (F,) the most probable label of each face alone
    proba: np.ndarray        # (F, K) per-face probabilities (propagated from the queried faces)
    energies: list           # the CRF energy from the unary labels, after each accepted expansion
    seconds: dict            # features, unary, graph_cut

    def face_names(self) -> list[str]:
        return [self.names[i] for i in self.labels]


def position_features(vertices, triangles, faces) -> np.ndarray:
    """(S, len(POSITION_FEATURES)) of faces: |x| from the middle plane over the half width, y from front to back.

    In the box of the whole mesh's used vertices; 0.5 on an axis the mesh has no extent along.
    """
    vertices = np.asarray(vertices, dtype=np.float64)
    triangles = np.asarray(triangles, dtype=np.int64)
    used = vertices[np.unique(triangles)]
    lo, hi = used.min(axis=0), used.max(axis=0)
    centroids = vertices[triangles[np.asarray(faces, dtype=np.int64)]].mean(axis=1)
    extent = hi - lo
    half = 0.5 * extent[0]
    side = np.abs(centroids[:, 0] - 0.5 * (lo[0] + hi[0])) / half if half > 0 else np.full(len(centroids), 0.5)
    depth = (centroids[:, 1] - lo[1]) / extent[1] if extent[1] > 0 else np.full(len(centroids), 0.5)
    return np.clip(np.column_stack([side, depth]), 0.0, 1.0)


def with_position(vertices, triangles, faces, local) -> np.ndarray:
    """Rows of FACE_FEATURE_NAMES: the local features, then the position features of the same faces."""
    return np.hstack([np.asarray(local, dtype=np.float64), position_features(vertices, triangles, faces)])


def face_features(vertices, triangles, budget=FEATURE_BUDGET, seed=0):
    """(queried faces, their local features, normalised vertices, triangles) of a checked mesh."""
    vertices, triangles = check_mesh(vertices, triangles)
    X = normalised(vertices, triangles)
    sample = query_faces(X, triangles, budget, seed)
    return sample.faces, mesh_features.local_features(X, triangles, sample, seed=seed), X, triangles


def smooth(X, triangles, proba, smoothness, graph: FaceGraph | None = None):
    """(labels, energies) of the CRF over per-face probabilities: alpha-expansion from the unary labels."""
    graph = face_graph(X, triangles) if graph is None else graph
    unary = unary_costs(proba, _areas(X, triangles))
    start = np.asarray(proba).argmax(axis=1)
    if smoothness <= 0 or len(graph.pairs) == 0:
        return start, [energy(unary, graph.pairs[:0], np.zeros(0), start)]
    return alpha_expansion(unary, graph.pairs, smoothness * smoothness_weights(graph), start)


def dominated(component_area, share=DOMINANT_SHARE) -> bool:
    """Whether one component holds `share` of the area (or the mesh is one piece): label it face by face."""
    component_area = np.asarray(component_area, dtype=np.float64).reshape(-1)
    total = float(component_area.sum())
    return len(component_area) == 1 or (total > 0 and float(component_area.max()) >= share * total)


def training_rows(vertices, triangles, face_label, budget=FEATURE_BUDGET, seed=0):
    """(local features, labels, weights) of one labelled mesh's queried faces, for FaceClassifier.fit.

    `face_label` (F,) gives each triangle's label index (negative: not labelled, left out). The
    weights are the areas the queried faces stand for, summing to 1 per mesh, so every training mesh
    counts the same whatever its face count.
    """
    vertices, triangles = check_mesh(vertices, triangles)
    face_label = np.asarray(face_label).reshape(-1)
    if face_label.shape != (len(triangles),) or face_label.dtype.kind not in "iu":
        raise FaceLabelError("one integer label per triangle is needed")
    X = normalised(vertices, triangles)
    sample = query_faces(X, triangles, budget, seed)
    local = mesh_features.local_features(X, triangles, sample, seed=seed)
    keep = face_label[sample.faces] >= 0
    weights = sample.weights[keep]
    if weights.sum() <= 0:
        raise FaceLabelError("no labelled face of the mesh has area")
    return local[keep], face_label[sample.faces][keep].astype(np.int64), weights / weights.sum()


def label_faces(vertices, triangles, classifier: FaceClassifier, *, smoothness=None, budget=FEATURE_BUDGET,
                seed=0) -> FaceLabelling:
    """A label of `classifier.labels` for every triangle of one mesh (one piece, or a few).

    `smoothness` overrides the classifier's lambda (0: the unary labels only). Bad meshes raise
    FaceLabelError with a message for the user.
    """
    t0 = time.perf_counter()
    faces, local, X, triangles = face_features(vertices, triangles, budget, seed)
    t1 = time.perf_counter()
    graph = face_graph(X, triangles)
    rows = with_position(X, triangles, faces, local) if classifier.uses_position else local
    proba = propagate(X, triangles, graph, faces, classifier.predict_proba(rows))
    t2 = time.perf_counter()
    lam = classifier.smoothness_for(len(triangles)) if smoothness is None else float(smoothness)
    labels, energies = smooth(X, triangles, proba, lam, graph)
    t3 = time.perf_counter()
    seconds = {"features": t1 - t0, "unary": t2 - t1, "graph_cut": t3 - t2}
    return FaceLabelling(classifier.labels, labels, proba.argmax(axis=1), proba, energies, seconds)
