"""Parts for a mesh that is one piece, or one piece with a few loose bits.

Labels per component (core/segmentation.py) give a scan, a merged export or a
game asset welded into one mesh a single part. When one component holds
DOMINANT_SHARE of the area (or is the whole mesh), its faces are labelled one
by one instead (core/face_labels.py: per-face JointBoost probabilities, then
the graph cut), and it is split into one component per label it got; every
other component keeps the component vote.

The per-face probabilities come from the local features segmentation already
computed at its face sample (segmentation.MeshFeatures: a 20k-face piece gets
the same 2,000 sampled faces): the face path costs the face graph, the
propagation along the mesh and the cut, not a second feature pass.

With an image's parts the cut runs over the parts (a face's part probability
is the sum of its roles'), so the boundaries fall between what the image
tells apart; the roles of each piece are then its faces' most probable role
of that part.

The face classifiers (database/face_labels, `make face-labels`) are trained
on the library's training models with every face labelled by its
component's role, and left out when they were computed on other features.
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from . import face_labels as fl
from .jsonfile import read_versioned

# Share of the area one component must hold to be labelled face by face, measured on the 158 held-out models
# (dev/eval/single_piece.py, reports/single_piece.json "threshold"). With their real components, a largest
# component of 0.8-0.9 of the area is nearly always one role (the vote 0.97, face by face 0.76): any threshold
# below 0.9 loses there, and 0.9 loses nothing (0.854, as never). As merged exports (all but the pieces holding
# under a tenth of the area welded) 0.9 gets 0.711, 0.95 only 0.657 and never 0.633.
DOMINANT_SHARE = 0.9
# A role no face gives this probability is left out of the cut: every label costs one max-flow per cycle.
MIN_LABEL_PROBABILITY = 0.2
INDEX = "face_labels.json"
SCHEMA = "furniture_colorizer.face_classifier_set"
SCHEMA_VERSION = 1


class FaceClassifierSet:
    """The per-face classifiers of a database, one per category (several categories may share one)."""

    def __init__(self, classifiers: dict, categories: dict, meta: dict):
        self.classifiers = classifiers  # name -> FaceClassifier
        self.categories = categories    # category -> name
        self.meta = meta

    @classmethod
    def load(cls, folder, features: str, category_roles) -> "FaceClassifierSet":
        """`features`: segmentation.feature_digest(); `category_roles(category)` its roles (a KeyError if none)."""
        folder = Path(folder)
        index = read_versioned(folder / INDEX, SCHEMA, SCHEMA_VERSION, fl.FaceLabelError, "face classifier set")
        if index.get("features") != features:
            raise fl.FaceLabelError("the face classifiers were trained on other features; "
                                    "rebuild them with `make face-labels`")
        try:
            classifiers = {name: fl.FaceClassifier.load(folder / Path(entry["file"]).name)
                           for name, entry in index["classifiers"].items()}
            categories = {c: str(name) for c, name in index["categories"].items()}
            for category, name in categories.items():
                if classifiers[name].labels != tuple(category_roles(category)):
                    raise fl.FaceLabelError(f"the face classifier for {category} does not match its roles")
        except (KeyError, TypeError, AttributeError) as exc:
            raise fl.FaceLabelError(f"the face classifiers in {folder} are corrupt: {exc!r}") from None
        meta = {k: v for k, v in index.items() if k not in ("classifiers", "categories")}
        return cls(classifiers, categories, meta)

    def for_category(self, category: str):
        name = self.categories.get(category)
        return self.classifiers.get(name) if name else None

    def save(self, folder, features: str, meta: dict) -> Path:
        folder = Path(folder)
        folder.mkdir(parents=True, exist_ok=True)
        entries = {}
        for name, clf in sorted(self.classifiers.items()):
            clf.save(folder / f"{name}.npz")
            entries[name] = {"file": f"{name}.npz", "labels": list(clf.labels), "smoothness": clf.smoothness,
                             "reference_faces": clf.reference_faces,
                             "rounds": int(len(clf.boost.features))}
        index = {"schema": SCHEMA, "schema_version": SCHEMA_VERSION, "features": features,
                 "classifiers": entries, "categories": dict(sorted(self.categories.items())), **meta}
        path = folder / INDEX
        path.write_text(json.dumps(index, indent=1) + "\n", encoding="utf-8")
        return path


def dominant(component_area, share: float | None = None) -> int | None:
    """The component to label face by face: the largest, when it holds `share` (default DOMINANT_SHARE) of the
    area or is alone."""
    area = np.asarray(component_area, dtype=np.float64).reshape(-1)
    if len(area) == 0:
        return None
    return int(np.argmax(area)) if fl.dominated(area, DOMINANT_SHARE if share is None else share) else None


def cut(X, triangles, proba, smoothness: float, graph: fl.FaceGraph) -> np.ndarray:
    """(F,) label of each face after the graph cut, over the labels some face wants."""
    proba = np.asarray(proba, dtype=np.float64)
    # A label no face wants is not tried: the cut would hardly take it, and each costs a max-flow a cycle.
    wanted = (proba.max(axis=0) >= MIN_LABEL_PROBABILITY) | np.isin(np.arange(proba.shape[1]), proba.argmax(axis=1))
    keep = np.flatnonzero(wanted)
    labels, _ = fl.smooth(X, triangles, proba[:, keep], smoothness, graph)
    return keep[labels]


@dataclass(frozen=True)
class Split:
    """One component's faces by label: each label it got becomes a component."""

    component: int            # the component split (its id stays with its first label)
    tri_component: np.ndarray  # (F,) the mesh's components after the split
    new_components: np.ndarray  # ids of the pieces, `component` first
    role_scores: np.ndarray    # (pieces, roles): the pieces' faces' mean per-face role probabilities
    label: np.ndarray          # (pieces,) index into the cut's labels (roles, or the image's parts)
    confidence: np.ndarray     # (pieces,) the pieces' faces' mean probability of their label
    seconds: dict


def split_component(vertices, triangles, tri_component, component: int, sample_faces, sample_local,
                    classifier: fl.FaceClassifier, membership=None) -> Split:
    """Splits `component` by the graph cut of its faces' probabilities.

    `sample_faces` and `sample_local`: faces with local features (all LOCAL_FEATURE_NAMES columns), some of
    them in the component; the position features, if the classifier uses them, are computed here. `membership` (roles, parts) 0/1: cut over the parts rather than the roles.
    """
    import time

    t0 = time.perf_counter()
    tri_component = np.asarray(tri_component, dtype=np.int64)
    faces = np.flatnonzero(tri_component == component)
    sample_faces = np.asarray(sample_faces, dtype=np.int64)
    inside = np.isin(sample_faces, faces)
    if not inside.any():
        raise fl.FaceLabelError("no sampled face lies in the component")
    sub = np.asarray(triangles, dtype=np.int64)[faces]
    X = fl.normalised(np.asarray(vertices, dtype=np.float64), sub)
    local_index = np.searchsorted(faces, sample_faces[inside])
    graph = fl.face_graph(X, sub)
    rows = sample_local[inside]
    if classifier.uses_position:  # where the face sits in the whole object, loose pieces included
        rows = fl.with_position(vertices, triangles, sample_faces[inside], rows)
    role_proba = fl.propagate(X, sub, graph, local_index, classifier.predict_proba(rows))
    proba = role_proba if membership is None else role_proba @ np.asarray(membership, dtype=np.float64)
    t1 = time.perf_counter()
    labels = cut(X, sub, proba, classifier.smoothness_for(len(sub)), graph)
    t2 = time.perf_counter()
    present, first = np.unique(labels, return_index=True)
    present = present[np.argsort(first)]  # the label of the component's first face keeps its id
    n = int(tri_component.max()) + 1
    ids = np.concatenate([[component], n + np.arange(len(present) - 1)]).astype(np.int64)
    lookup = np.full(proba.shape[1], -1, dtype=np.int64)
    lookup[present] = ids
    out = tri_component.copy()
    out[faces] = lookup[labels]
    area = fl._areas(X, sub)
    weight = np.where(area > 0, area, 1e-300)
    scores = np.zeros((len(present), role_proba.shape[1]))
    confidence = np.zeros(len(present))
    for k, lab in enumerate(present):
        mine = labels == lab
        scores[k] = np.average(role_proba[mine], axis=0, weights=weight[mine])
        confidence[k] = float(np.average(proba[mine, lab], weights=weight[mine]))
    return Split(component, out, ids, scores, present.astype(np.int64), confidence,
                 {"unary": t1 - t0, "graph_cut": t2 - t1})
