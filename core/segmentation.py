"""Image-guided segmentation: a part role for every component of a furniture mesh.

The paper's vote (equation 1): a component P takes the label l maximising

    P(P, l) = sum_i area(m_i) J_l(m_i) / Z  +  lambda * J_g(P)

where J_l is the per-face (local) classifier, J_g the per-component (global)
one and Z the component's area. Faces are sampled (core/mesh_features.py), so
the sum runs over the samples, each weighted by the area it stands for.

One classifier per category labels components with the category's part roles
(core/roles.py). An image object's parts are groups of roles, so the same
classifier serves every image segmentation: a part's score is the sum of its
roles' probabilities, and a bed segments into bed | bedclothes for one image
and bed | bedclothes | pillows for another.
"""

from __future__ import annotations

import functools
import hashlib
import json
from collections import OrderedDict
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from scipy.sparse import coo_matrix, csr_matrix
from scipy.sparse.csgraph import connected_components

from . import components, mesh_features, roles, single_piece
from . import evidence as model_evidence
from .array_store import ArrayStore
from .blas import one_thread_while
from .errors import ColorizerError
from .face_labels import FaceLabelError
from .jointboost import JointBoost
from .jsonfile import read_versioned

DEFAULT_LAMBDA = 0.4
VARIANTS = ("local", "global", "local+global", "local+global+context")
FEATURE_VERSION = 1
SAMPLE_BUDGET = 2000
SCHEMA = "furniture_colorizer.segmentation"
SCHEMA_VERSION = 1
INDEX = "classifiers.json"


class SegmentationError(ColorizerError):
    """A mesh that cannot be segmented, or classifiers that cannot be used."""


@functools.lru_cache(maxsize=1)
def feature_digest() -> str:
    """The feature columns and the code computing them: classifiers and caches of other features are refused."""
    names = mesh_features.LOCAL_FEATURE_NAMES + mesh_features.GLOBAL_FEATURE_NAMES + mesh_features.CONTEXT_FEATURE_NAMES
    digest = hashlib.blake2b("|".join(names).encode(), digest_size=8)
    digest.update(Path(mesh_features.__file__).read_bytes().replace(b"\r\n", b"\n"))
    return digest.hexdigest() + f"-v{FEATURE_VERSION}"


# ---------------------------------------------------------------- features

@dataclass(frozen=True)
class MeshFeatures:
    key: str
    tri_component: np.ndarray   # (F,)
    component_area: np.ndarray  # (C,)
    sample: mesh_features.FaceSample
    local: np.ndarray           # (S, D_local)
    global_: np.ndarray         # (C, D_global)
    context: np.ndarray         # (C, D_context)

    @property
    def n_components(self) -> int:
        return len(self.component_area)

    def to_arrays(self) -> dict:
        return {"tri_component": self.tri_component, "component_area": self.component_area,
                "sample_faces": self.sample.faces, "sample_weights": self.sample.weights,
                "sample_component": self.sample.component, "local": self.local,
                "global": self.global_, "context": self.context}

    @classmethod
    def from_arrays(cls, key: str, a) -> "MeshFeatures":
        sample = mesh_features.FaceSample(a["sample_faces"], a["sample_weights"], a["sample_component"])
        return cls(key, a["tri_component"], a["component_area"], sample, a["local"], a["global"], a["context"])


def clean_mesh(vertices, triangles) -> tuple[np.ndarray, np.ndarray]:
    """Vertices and triangles as arrays, or a SegmentationError saying what is wrong."""
    vertices = np.asarray(vertices, dtype=np.float64)
    triangles = np.asarray(triangles)
    if vertices.ndim != 2 or vertices.shape[1] != 3 or len(vertices) == 0:
        raise SegmentationError("the mesh has no vertices")
    if triangles.ndim != 2 or triangles.shape[1] != 3 or len(triangles) == 0:
        raise SegmentationError("the mesh has no faces")
    if not np.issubdtype(triangles.dtype, np.integer):
        raise SegmentationError("face indices must be integers")
    triangles = triangles.astype(np.int64)
    if triangles.min() < 0 or triangles.max() >= len(vertices):
        raise SegmentationError("the mesh has faces that refer to missing vertices")
    if not np.isfinite(vertices).all():
        raise SegmentationError("the mesh has vertices at infinite or undefined positions")
    corners = vertices[triangles]
    if not np.cross(corners[:, 1] - corners[:, 0], corners[:, 2] - corners[:, 0]).any():
        raise SegmentationError("every face of the mesh has zero area")
    return vertices, triangles


def structure_components(vertices, triangles, tri_material=None, tri_group=None) -> tuple:
    """(component of each face, material of each component, group of each component) from the designer's structure.

    A component is a connected piece (after welding, as core/components.py)
    that crosses no material boundary and no object/group boundary: a seat
    cushion modelled in one mesh with its frame but given its own material
    slot is a component of its own. `tri_material` and `tri_group` are per
    face ids (OBJ usemtl and g/o, glTF primitives and nodes, Blender material
    slots and objects); None means one. Each component's material and group
    is its faces' (all faces of a component share them).
    """
    vertices, triangles = clean_mesh(vertices, triangles)
    n = len(triangles)
    material = np.zeros(n, np.int64) if tri_material is None else np.asarray(tri_material, np.int64).reshape(-1)
    group = np.zeros(n, np.int64) if tri_group is None else np.asarray(tri_group, np.int64).reshape(-1)
    if material.shape != (n,) or group.shape != (n,):
        raise SegmentationError("the material and group lists must have one entry per face")
    if material.min() < 0 or group.min() < 0:
        raise SegmentationError("material and group ids must not be negative")
    welded = components.weld_vertices(vertices)[triangles]            # (F, 3)
    _, label = np.unique(np.column_stack([material, group]), axis=0, return_inverse=True)
    label = label.reshape(-1)
    # A corner's node is its welded vertex within its face's (material, group): labels never connect.
    _, node = np.unique(np.column_stack([welded.reshape(-1), np.repeat(label, 3)]), axis=0, return_inverse=True)
    node = node.reshape(n, 3)
    m = int(node.max()) + 1
    edges = np.concatenate([node[:, [0, 1]], node[:, [1, 2]]])
    graph = coo_matrix((np.ones(len(edges), np.int8), (edges[:, 0], edges[:, 1])), shape=(m, m))
    _, node_component = connected_components(graph, directed=False)
    raw = node_component[node[:, 0]]
    _, first = np.unique(raw, return_index=True)
    renumber = np.empty(int(raw.max()) + 1, np.int64)
    renumber[raw[np.sort(first)]] = np.arange(len(first))   # numbered in order of first appearance
    tri_component = renumber[raw]
    c = len(first)
    comp_material = np.zeros(c, np.int64)
    comp_group = np.zeros(c, np.int64)
    comp_material[tri_component] = material
    comp_group[tri_component] = group
    return tri_component, comp_material, comp_group


def glass_cut(vertices, triangles, evidence) -> np.ndarray | None:
    """Components cut where glass meets another material (a pane welded to its frame), else None (as today).

    Only glass is cut from the rest: every other component stays the connected piece it is without evidence.
    """
    is_glass = np.array([m.material_class == "glass" for m in evidence.materials], dtype=np.int64)
    tri_glass = is_glass[np.asarray(evidence.tri_material, dtype=np.int64)]
    if tri_glass.all() or not tri_glass.any():
        return None
    tri_component, _, _ = structure_components(vertices, triangles, tri_glass)
    return tri_component


def component_areas(vertices, triangles, tri_component, n_components: int) -> np.ndarray:
    corners = vertices[triangles]
    area = 0.5 * np.linalg.norm(np.cross(corners[:, 1] - corners[:, 0], corners[:, 2] - corners[:, 0]), axis=1)
    return np.bincount(tri_component, weights=area, minlength=n_components)


def mesh_key(vertices, triangles, seed: int = 0, tri_component=None) -> str:
    """Identifies a mesh's geometry, its components when given, and the sampling seed, for the feature cache."""
    digest = hashlib.blake2b(digest_size=16)
    digest.update(f"{feature_digest()}|{seed}|{len(vertices)}|{len(triangles)}".encode())
    digest.update(np.ascontiguousarray(vertices, dtype=np.float32).tobytes())
    digest.update(np.ascontiguousarray(triangles, dtype=np.int32).tobytes())
    if tri_component is not None:
        digest.update(b"components")
        digest.update(np.ascontiguousarray(tri_component, dtype=np.int32).tobytes())
    return digest.hexdigest()


def extract_features(vertices, triangles, tri_component=None, seed: int = 0,
                     budget: int = SAMPLE_BUDGET) -> MeshFeatures:
    vertices, triangles = clean_mesh(vertices, triangles)
    given = tri_component is not None
    if tri_component is None:
        tri_component = components.triangle_components(vertices, triangles)
    tri_component = np.asarray(tri_component, dtype=np.int64)
    if tri_component.shape != (len(triangles),):
        raise SegmentationError("the component list does not match the faces")
    n = int(tri_component.max()) + 1
    sample = mesh_features.sample_faces(vertices, triangles, tri_component, n, budget=budget, seed=seed)
    local = mesh_features.local_features(vertices, triangles, sample, seed=seed)
    return MeshFeatures(
        key=mesh_key(vertices, triangles, seed, tri_component if given else None),
        tri_component=tri_component,
        component_area=component_areas(vertices, triangles, tri_component, n),
        sample=sample,
        local=local,
        global_=mesh_features.global_features(local, sample, n),
        context=mesh_features.context_features(vertices, triangles, tri_component, n),
    )


class FeatureCache:
    """Features by mesh key: in memory (a few recent meshes) and optionally in a folder of NPZ files."""

    def __init__(self, folder: str | Path | None = None, capacity: int = 32):
        self.folder = Path(folder) if folder else None
        self.capacity = capacity
        self._store = ArrayStore(self.folder)
        self._memory: OrderedDict[str, MeshFeatures] = OrderedDict()

    def get(self, vertices, triangles, tri_component=None, seed: int = 0, *, checked: bool = False) -> MeshFeatures:
        """`checked`: the arrays come from clean_mesh already."""
        if not checked:
            vertices, triangles = clean_mesh(vertices, triangles)
        key = mesh_key(vertices, triangles, seed, tri_component)
        features = self._memory.get(key) or self._read(key)
        if features is None:
            features = extract_features(vertices, triangles, tri_component, seed)
            self._store.put(features.key, features.to_arrays())
        self._memory[key] = features
        self._memory.move_to_end(key)
        while len(self._memory) > self.capacity:
            self._memory.popitem(last=False)
        return features

    def _read(self, key: str) -> MeshFeatures | None:
        arrays = self._store.get(key)
        try:
            return None if arrays is None else MeshFeatures.from_arrays(key, arrays)
        except KeyError:
            return None  # an entry of another format is recomputed, never trusted


# ---------------------------------------------------------------- classifiers

def local_inputs(features: MeshFeatures, context: bool) -> np.ndarray:
    if not context:
        return features.local
    return np.hstack([features.local, features.context[features.sample.component]])


def global_inputs(features: MeshFeatures, context: bool) -> np.ndarray:
    """The paper's descriptors, and beyond them the component's mean local features (and its context)."""
    columns = [features.global_, component_mean(features, features.local)]
    return np.hstack(columns + [features.context] if context else columns)


def component_mean(features: MeshFeatures, per_sample: np.ndarray) -> np.ndarray:
    """Area-weighted mean of per-sample rows within each component (Z = the component's sampled area)."""
    n, w, component = features.n_components, features.sample.weights, features.sample.component
    z = np.bincount(component, weights=w, minlength=n)
    share = np.divide(w, z[component], out=np.zeros(len(w)), where=z[component] > 0)
    weights = csr_matrix((share, (component, np.arange(len(w)))), shape=(n, len(w)))
    return np.asarray(weights @ per_sample, dtype=np.float64)


@dataclass(frozen=True)
class Classifier:
    """The local and global JointBoost classifiers of one category (or of a family of categories)."""

    name: str
    roles: tuple
    local: JointBoost
    global_: JointBoost
    lam: float = DEFAULT_LAMBDA
    context: bool = False
    structure: float = 0.0  # weight of the same-material prior (smooth_over_groups), 0 = off
    # The file's evidence (core/evidence.py): a per-component classifier over the global inputs and the
    # evidence columns, and the weight of its vote (0 or None = off).
    evidence: JointBoost | None = None
    evidence_weight: float = 0.0

    def parts(self, features: MeshFeatures) -> tuple[np.ndarray, np.ndarray]:
        """(local vote, global probability), each (C, roles): the two terms of equation 1."""
        local = component_mean(features, self.local.predict_proba(local_inputs(features, self.context)))
        glob = self.global_.predict_proba(global_inputs(features, self.context))
        return local, glob

    def evidence_vote(self, features: MeshFeatures, evidence_rows) -> np.ndarray:
        """(C, roles): the evidence classifier's probabilities, 0 for components whose material says nothing."""
        vote = np.zeros((features.n_components, len(self.roles)))
        if self.evidence is None or evidence_rows is None:
            return vote
        rows = np.asarray(evidence_rows, dtype=np.float64)
        if rows.shape != (features.n_components, len(model_evidence.FEATURE_NAMES)):
            raise SegmentationError("the evidence must have one row of features per component")
        says = rows[:, 0] > 0
        if says.any():
            vote[says] = self.evidence.predict_proba(evidence_inputs(features, self.context, rows)[says])
        return vote

    def role_scores(self, features: MeshFeatures, variant: str = "local+global", lam: float | None = None,
                    component_group=None, structure: float | None = None, evidence_rows=None,
                    evidence_weight: float | None = None) -> np.ndarray:
        """The vote; with `component_group` (the designer's material of each component) smoothed over its groups.

        With `evidence_rows` (core/evidence.component_features) the evidence classifier's vote is added,
        weighted, to the components whose material says something; the others score as without it.
        """
        local, glob = self.parts(features)
        scores = combine(local, glob, variant, self.lam if lam is None else lam)
        mu = self.evidence_weight if evidence_weight is None else evidence_weight
        if evidence_rows is not None and mu > 0:
            scores = scores + mu * self.evidence_vote(features, evidence_rows)
        weight = self.structure if structure is None else structure
        return smooth_over_groups(scores, component_group, features.component_area, weight)

    def to_arrays(self) -> dict:
        arrays = {**self.local.to_arrays("local_"), **self.global_.to_arrays("global_")}
        return {**arrays, **self.evidence.to_arrays("evidence_")} if self.evidence is not None else arrays


def evidence_inputs(features: MeshFeatures, context: bool, evidence_rows) -> np.ndarray:
    """The evidence classifier's rows: the component's global inputs and what its material says."""
    return np.hstack([global_inputs(features, context), np.asarray(evidence_rows, dtype=np.float64)])


def glass_components(per_component: model_evidence.ComponentEvidence, category_roles: tuple, parts=None) -> np.ndarray:
    """(C,) bool: the components that are `glass` by their material, none where the image has no glass part
    to give them (the vote decides those)."""
    glass = model_evidence.glass_components(per_component, category_roles)
    if parts is not None and not any("glass" in p for p in parts):
        glass[:] = False
    return glass


def force_glass(scores: np.ndarray, glass, category_roles: tuple) -> np.ndarray:
    """Scores with the `glass` components (transparent or glass material) all `glass`."""
    glass = np.asarray(glass, dtype=bool)
    if not glass.any():
        return scores
    scores = scores.copy()
    scores[glass] = 0.0
    scores[glass, category_roles.index("glass")] = 1.0
    return scores


def combine(local: np.ndarray, glob: np.ndarray, variant: str, lam: float) -> np.ndarray:
    if variant == "local":
        return local
    if variant == "global":
        return glob
    return local + lam * glob


def smooth_over_groups(scores: np.ndarray, component_group, area, weight: float) -> np.ndarray:
    """The designer's structure as a prior: components of one material usually share a role.

    Each component's scores move `weight` of the way to the area-weighted mean
    of its group's (0: unchanged, 1: every member of a group votes alike).
    """
    if component_group is None or weight <= 0:
        return scores
    group = np.asarray(component_group).reshape(-1)
    if group.shape != (len(scores),):
        raise SegmentationError("the material/group list must have one entry per component")
    _, g = np.unique(group, return_inverse=True)
    g = g.reshape(-1)
    w = np.asarray(area, dtype=np.float64) + 1e-12
    sums = np.zeros((int(g.max()) + 1, scores.shape[1]))
    np.add.at(sums, g, scores * w[:, None])
    mean = sums / np.bincount(g, weights=w)[:, None]
    return (1.0 - weight) * scores + weight * mean[g]


def part_scores(role_scores: np.ndarray, category_roles: tuple, parts) -> np.ndarray:
    """(C, parts): each image part scores the sum of its roles' scores."""
    return role_scores @ part_membership(category_roles, parts)


def part_membership(category_roles: tuple, parts) -> np.ndarray:
    """(roles, parts) 0/1: which roles each image part groups."""
    membership = np.zeros((len(category_roles), len(parts)))
    for j, part_roles in enumerate(parts):
        for role in part_roles:
            if role in category_roles:
                membership[category_roles.index(role), j] = 1.0
    if not membership.any(axis=0).all():
        missing = [j for j in range(len(parts)) if not membership[:, j].any()]
        raise SegmentationError(f"image part(s) {missing} name no role of this category")
    return membership


def save_classifiers(folder: str | Path, trained: dict, categories: dict, meta: dict) -> Path:
    """Writes `trained` {name: Classifier} as NPZ files and the index mapping each category to one.

    `categories` maps a category to (classifier name, note); the note says how it was trained.
    """
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    entries = {}
    for name, clf in trained.items():
        np.savez_compressed(folder / f"{name}.npz", **clf.to_arrays())
        entries[name] = {"file": f"{name}.npz", "roles": list(clf.roles), "lambda": clf.lam, "context": clf.context,
                         "structure": clf.structure}
        if clf.evidence is not None:
            entries[name].update(evidence_weight=clf.evidence_weight,
                                 evidence_features=list(model_evidence.FEATURE_NAMES))
    index = {"schema": SCHEMA, "schema_version": SCHEMA_VERSION, "features": feature_digest(),
             "classifiers": entries,
             "categories": {c: {"classifier": n, "note": note} for c, (n, note) in sorted(categories.items())},
             **meta}
    path = folder / INDEX
    path.write_text(json.dumps(index, indent=1) + "\n", encoding="utf-8")
    return path


class ClassifierSet:
    """The trained classifiers of a database, one per category (several categories may share one)."""

    def __init__(self, classifiers: dict, categories: dict, meta: dict):
        self.classifiers = classifiers
        self.categories = categories  # category -> (classifier name, note)
        self.meta = meta

    @classmethod
    def load(cls, folder: str | Path) -> "ClassifierSet":
        folder = Path(folder)
        index = read_versioned(folder / INDEX, SCHEMA, SCHEMA_VERSION, SegmentationError, "segmentation classifier set")
        if index.get("features") != feature_digest():
            raise SegmentationError("the segmentation classifiers were trained on other features; "
                                    "rebuild them with `make segmentation`")
        classifiers = {}
        try:
            for name, entry in index["classifiers"].items():
                path = folder / Path(entry["file"]).name
                with np.load(path, allow_pickle=False) as arrays:
                    a = {k: arrays[k] for k in arrays.files}
                evidence = None
                if "evidence_features" in entry:
                    if tuple(entry["evidence_features"]) != model_evidence.FEATURE_NAMES:
                        raise SegmentationError("the segmentation classifiers were trained on other evidence "
                                                "features; rebuild them with `make segmentation`")
                    evidence = JointBoost.from_arrays(a, "evidence_")
                classifiers[name] = Classifier(name, tuple(entry["roles"]), JointBoost.from_arrays(a, "local_"),
                                               JointBoost.from_arrays(a, "global_"), float(entry["lambda"]),
                                               bool(entry["context"]), float(entry.get("structure", 0.0)),
                                               evidence, float(entry.get("evidence_weight", 0.0)))
            categories = {c: (e["classifier"], e.get("note", "")) for c, e in index["categories"].items()}
        except (OSError, KeyError, TypeError, ValueError) as exc:
            raise SegmentationError(f"the segmentation classifiers in {folder} are corrupt: {exc}") from None
        for category, (name, _) in categories.items():
            if name not in classifiers or classifiers[name].roles != roles.category(category).roles:
                raise SegmentationError(f"the classifier for {category} does not match its roles")
        meta = {k: v for k, v in index.items() if k not in ("classifiers", "categories")}
        return cls(classifiers, categories, meta)

    def for_category(self, category: str) -> Classifier | None:
        entry = self.categories.get(category)
        return self.classifiers[entry[0]] if entry else None


# ---------------------------------------------------------------- segmenting

@dataclass(frozen=True)
class Segmentation:
    roles: tuple
    tri_component: np.ndarray    # (F,) component of each face
    component_area: np.ndarray   # (C,)
    role_scores: np.ndarray      # (C, roles) the vote of equation 1
    component_role: np.ndarray   # (C,) index into roles
    parts: tuple | None          # the image's parts (tuples of roles), when guided by an image
    component_part: np.ndarray | None  # (C,) index into parts
    confidence: np.ndarray       # (C,) winning score's share of the component's total
    note: str                    # how the labels were obtained (classifier or fallback)
    # What the file's materials say of each component (core/evidence.py); None: the file says nothing.
    evidence: model_evidence.ComponentEvidence | None = None
    glass: np.ndarray | None = None  # (C,) bool: components that are glass because their material is transparent

    def component_labels(self) -> list[str]:
        if self.parts is None:
            return [self.roles[r] for r in self.component_role]
        return ["+".join(self.parts[p]) for p in self.component_part]

    def face_labels(self) -> list[str]:
        labels = self.component_labels()
        return [labels[c] for c in self.tri_component]


def z_up(vertices, up: str = "z") -> np.ndarray:
    """Vertices of a Y-up file (OBJ, glTF) turned Z-up, front (+Z of the file) towards -Y; Z-up ones as they are."""
    vertices = np.asarray(vertices, dtype=np.float64)
    if up == "z":
        return vertices
    if up != "y":
        raise SegmentationError(f"the up axis must be 'y' or 'z', not {up!r}")
    return np.column_stack([vertices[:, 0], -vertices[:, 2], vertices[:, 1]])


@one_thread_while  # the same scores whoever calls (core/blas.py)
def segment(vertices, triangles, category: str, classifiers: ClassifierSet | None, *, parts=None,
            tri_component=None, component_group=None, up: str = "z", cache: FeatureCache | None = None,
            seed: int = 0, face_classifiers: single_piece.FaceClassifierSet | None = None,
            evidence: model_evidence.ModelEvidence | None = None) -> Segmentation:
    """Segments a mesh into its category's roles, and into an image object's `parts` when given.

    Any unit: the features are relative to the object's size. `up` is the
    file's up axis ("y" or "z"). The designer's structure, where the file has
    it: `tri_component` and `component_group` from `structure_components`
    (components that cross no material or object boundary, and each one's
    material), so same-material components lean to one role.

    A category without a trained classifier is not an error: every component
    takes the category's first (bulk) role, and the note says so.

    With `face_classifiers`, a mesh that is one piece, or whose largest
    component holds single_piece.DOMINANT_SHARE of the area, has that
    component's faces labelled one by one and split into one component per
    label (core/single_piece.py); the note says so. Those pieces' role_scores
    are their faces' mean per-face probabilities, and their role (or part)
    is the graph cut's.

    `evidence`: what the file's materials say (core/evidence.py). Each
    component has the material of most of its faces; one whose material is
    transparent or named glass is the role `glass` in every category that
    has it (a glass pane welded to its frame is cut from it first: glass_cut).
    The others add the evidence classifier's vote (Classifier.evidence_vote:
    what the material's name, transparency, metal and texture say) where
    their material says something. Where the file says nothing (one default
    material), the result is the same as without it.
    """
    try:
        category_roles = roles.category(category).roles
    except KeyError as exc:
        raise SegmentationError(str(exc.args[0])) from None
    classifier = classifiers.for_category(category) if classifiers else None
    vertices, triangles = clean_mesh(z_up(vertices, up) if len(np.shape(vertices)) == 2 else vertices, triangles)
    if evidence is not None and not evidence.says_something:
        evidence = None
    if evidence is not None and np.shape(evidence.tri_material) != (len(triangles),):
        raise SegmentationError("the material list must have one entry per face")
    if evidence is not None and tri_component is None and "glass" in category_roles:
        tri_component = glass_cut(vertices, triangles, evidence)
    if classifier is None:
        if tri_component is None:
            tri_component = components.triangle_components(vertices, triangles)
        tri_component = np.asarray(tri_component, dtype=np.int64)
        n = int(tri_component.max()) + 1
        scores = np.zeros((n, len(category_roles)))
        scores[:, 0] = 1.0
        note = f"no segmentation classifier for {category}: every component is {category_roles[0]}"
        component_area = component_areas(vertices, triangles, tri_component, n)
    else:
        features = (cache or FeatureCache(capacity=1)).get(vertices, triangles, tri_component, seed, checked=True)
        tri_component, component_area = features.tri_component, features.component_area
        if component_group is not None and len(component_group) != features.n_components:
            raise SegmentationError("the material/group list must have one entry per component")
        rows = None
        if evidence is not None:
            found = model_evidence.component_evidence(evidence, tri_component, features.n_components)
            rows = model_evidence.component_features(found, features.component_area)
        scores = classifier.role_scores(features, component_group=component_group, evidence_rows=rows)
        note = f"classifier {classifier.name}" + ("" if classifier.name == category else f" (for {category})")
    if parts is not None:
        parts = tuple(tuple(p) for p in parts)
        if not parts:
            raise SegmentationError("the image object has no parts")
    split = None
    face_classifier = face_classifiers.for_category(category) if face_classifiers and classifier else None
    big = single_piece.dominant(component_area) if face_classifier is not None else None
    if big is not None:
        membership = None if parts is None else part_membership(category_roles, parts)
        try:
            split = single_piece.split_component(vertices, triangles, tri_component, big, features.sample.faces,
                                                 features.local, face_classifier, membership)
        except FaceLabelError as exc:
            note += f"; its largest component could not be labelled face by face ({exc})"
    if split is not None:
        share = component_area[big] / component_area.sum()
        tri_component = split.tri_component
        component_area = component_areas(vertices, triangles, tri_component, int(tri_component.max()) + 1)
        grown = np.zeros((len(component_area), scores.shape[1]))
        grown[: len(scores)] = scores
        grown[split.new_components] = split.role_scores
        scores = grown
        note += (f"; component {big} ({share:.0%} of the area) labelled face by face into "
                 f"{len(split.new_components)} part{'s' if len(split.new_components) != 1 else ''}")
    per_component = glass = None
    if evidence is not None:
        per_component = model_evidence.component_evidence(evidence, tri_component, len(component_area))
        glass = glass_components(per_component, category_roles, parts)
        scores = force_glass(scores, glass, category_roles)
    component_role = scores.argmax(axis=1)
    chosen, component_part = scores, None
    if parts is not None:
        chosen = part_scores(scores, category_roles, parts)
        component_part = chosen.argmax(axis=1)
    total = chosen.sum(axis=1)
    confidence = np.divide(chosen.max(axis=1), total, out=np.zeros(len(total)), where=total > 0)
    if split is not None:
        # The cut's label wins over the pieces' mean probabilities: smoothing may have outvoted them.
        new = np.asarray(split.new_components)
        keep = ~glass[new] if glass is not None else np.ones(len(new), dtype=bool)  # transparent stays glass
        new = new[keep]
        confidence[new] = split.confidence[keep]
        if parts is None:
            component_role[new] = split.label[keep]
        else:
            component_part[new] = split.label[keep]
            mask = membership[:, split.label[keep]].T > 0  # (pieces, roles): the roles of each piece's part
            component_role[new] = np.where(mask, split.role_scores[keep], -np.inf).argmax(axis=1)
    if glass is not None and glass.any():
        n_glass = int(glass.sum())
        note += f"; {n_glass} component{'s' if n_glass != 1 else ''} of transparent or glass material: glass"
    return Segmentation(category_roles, tri_component, component_area, scores, component_role, parts,
                        component_part, confidence, note, per_component, glass)
