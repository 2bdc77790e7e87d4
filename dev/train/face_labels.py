"""Train the per-face classifiers for single-piece meshes (core/single_piece.py) on the library's training models.

    .venv/bin/python -m dev.train.face_labels [--models .cache/fcol-database/models]
        [--out database/face_labels] [--rounds 100] [--faces 600] [--no-tune]

Every training model is read as one piece (its component structure ignored),
its faces sampled and described as segmentation does for a single-piece mesh
(segmentation.extract_features, 2,000 faces), and every face labelled with
its component's role. Per category (or family of categories, as
dev/train/segmentation.py plans them) a per-face JointBoost over all local
features: the product's meshes are Z up, so the orientation columns stay.
The smoothness lambda of the graph cut is chosen by 3-fold cross-validation
over the training models (the one-standard-error rule, `choose_lambda`, which dev/eval/psb.py uses too,
pooled over every category), one lambda for every piece against one scaled
by the square root of the piece's face count (FaceClassifier.reference_faces),
whichever scores better there. Test models and the outside sources are never
seen here.
"""

from __future__ import annotations

import sys
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from dev import paths
from dev.args import Parser
from dev.train import segmentation as seg_training
from furniture_colorizer.core import face_labels as fl
from furniture_colorizer.core import mesh_features as mf
from furniture_colorizer.core import roles, single_piece
from furniture_colorizer.core import segmentation as seg

FEATURE_CACHE = paths.CACHE / "face_labels" / "features"
ROUNDS = 100
FACES_PER_MODEL = 600
LAMBDAS = (0.0, 1.0, 2.0, 4.0, 8.0, 16.0, 32.0, 64.0)
# lambda as it holds at this many faces, scaled by sqrt(faces / REFERENCE_FACES) on other pieces
# (FaceClassifier.reference_faces); cross-validated beside a lambda for every piece alike.
REFERENCE_FACES = 10_000
SCALED_LAMBDAS = (2.0, 4.0, 8.0, 16.0, 32.0, 64.0, 128.0, 256.0)
FOLDS = 3


@dataclass
class Piece:
    """A labelled model read as one connected piece."""

    id: str
    category: str
    split: str
    vertices: np.ndarray       # float64, as the library stores them (metres, Z up)
    triangles: np.ndarray      # int64
    truth: np.ndarray          # (F,) role index of each face (its component's)
    tri_component: np.ndarray  # (F,) the model's real components
    component_role: np.ndarray
    features: seg.MeshFeatures  # of the mesh as one piece

    @property
    def areas(self) -> np.ndarray:
        return mf._triangle_areas(self.vertices, self.triangles)


def load_pieces(folder: Path, log=print, cache_folder: Path = FEATURE_CACHE) -> list[Piece]:
    cache = seg.FeatureCache(cache_folder, capacity=1)
    out = []
    for record, a in seg_training.library_models(folder, "one-piece features", log):
        vertices, triangles = seg.clean_mesh(a["vertices"], a["triangles"])
        tri_component = a["tri_component"].astype(np.int64)
        component_role = a["component_role"].astype(np.int64)
        features = cache.get(vertices, triangles, np.zeros(len(triangles), np.int64), checked=True)
        out.append(Piece(record["id"], record["category"], record.get("split", "outside"), vertices, triangles,
                         component_role[tri_component], tri_component, component_role, features))
    return out


def inputs(piece: Piece, position: bool) -> np.ndarray:
    """The classifier's input rows at the piece's sampled faces."""
    f = piece.features
    return fl.with_position(piece.vertices, piece.triangles, f.sample.faces, f.local) if position else f.local


def training_rows(pieces: list[Piece], faces: int, position: bool = True, seed: int = 0):
    """(rows, y, w): up to `faces` sampled faces per model, each model weighing 1 in total."""
    rng = np.random.default_rng(seed)
    X, y, w = [], [], []
    for p in pieces:
        f = p.features
        x = inputs(p, position)
        rows = np.arange(len(f.sample.faces))
        if len(rows) > faces:
            rows = np.sort(rng.choice(rows, faces, replace=False))
        weights = f.sample.weights[rows]
        X.append(x[rows])
        y.append(p.truth[f.sample.faces[rows]])
        w.append(weights / weights.sum())
    return np.concatenate(X), np.concatenate(y), np.concatenate(w)


def fit(category_roles: tuple, pieces: list[Piece], rounds: int, faces: int, smoothness: float,
        position: bool = True, reference_faces: float = 0.0) -> fl.FaceClassifier:
    X, y, w = training_rows(pieces, faces, position)
    columns = fl.FACE_FEATURE_NAMES if position else mf.LOCAL_FEATURE_NAMES
    return fl.FaceClassifier.fit(X, y, category_roles, sample_weight=w, columns=columns, smoothness=smoothness,
                                 rounds=rounds, reference_faces=reference_faces)


def probabilities(piece: Piece, classifier: fl.FaceClassifier):
    """(normalised vertices, face graph, per-face probabilities) as single_piece computes them."""
    X = fl.normalised(piece.vertices, piece.triangles)
    graph = fl.face_graph(X, piece.triangles)
    f = piece.features
    x = inputs(piece, classifier.uses_position)
    return X, graph, fl.propagate(X, piece.triangles, graph, f.sample.faces, classifier.predict_proba(x))


def accuracy(piece: Piece, labels) -> float:
    areas = piece.areas
    return float(areas[np.asarray(labels) == piece.truth].sum() / areas.sum())


def choose_lambda(scores: np.ndarray, lambdas=LAMBDAS) -> tuple[float, float]:
    """(lambda, best lambda) from (models, lambdas) accuracies: the smallest within one standard error of the best."""
    mean = scores.mean(axis=0)
    best = int(np.argmax(mean))
    n = scores.shape[0]
    diff = scores[:, [best]] - scores
    se = diff.std(axis=0, ddof=1) / np.sqrt(n) if n > 1 else np.zeros(len(mean))
    within = np.flatnonzero(mean >= mean[best] - se)
    return float(lambdas[int(within.min())]), float(lambdas[best])


def out_of_fold(category_roles, pieces: list[Piece], rounds: int, faces: int) -> tuple[np.ndarray, np.ndarray]:
    """(models, LAMBDAS) and (models, SCALED_LAMBDAS) accuracy of each model's graph cut by a classifier that never
    saw it: one lambda for every piece, and lambda scaled by the piece's face count."""
    order = sorted(range(len(pieces)), key=lambda i: pieces[i].id)
    folds = [order[k::FOLDS] for k in range(FOLDS)]
    scores = np.full((len(pieces), len(LAMBDAS)), np.nan)
    scaled = np.full((len(pieces), len(SCALED_LAMBDAS)), np.nan)
    for held in folds:
        rest = [pieces[i] for i in order if i not in held]
        if not rest or not held:
            continue
        clf = fit(category_roles, rest, rounds, faces, 0.0)
        for i in held:
            X, graph, proba = probabilities(pieces[i], clf)
            factor = np.sqrt(len(pieces[i].triangles) / REFERENCE_FACES)
            for grid, out, f in ((LAMBDAS, scores, 1.0), (SCALED_LAMBDAS, scaled, factor)):
                for j, lam in enumerate(grid):
                    labels = single_piece.cut(X, pieces[i].triangles, proba, lam * f, graph)
                    out[i, j] = accuracy(pieces[i], labels)
    return scores, scaled


def train_all(pieces: list[Piece], rounds: int, faces: int, tune: bool, log=print):
    """(FaceClassifierSet, meta) from the training split only."""
    train = [p for p in pieces if p.split == "train"]
    groups, assignment = seg_training.plan(train, pooled={})  # seg_training.POOLED was chosen for the component vote
    by_group = {name: (roles.category(cats[0]).roles, [p for p in train if p.category in cats])
                for name, cats in groups.items()}
    lam, curve, best, reference, scaled_curve = fl.DEFAULT_SMOOTHNESS, {}, None, 0.0, {}
    if tune:
        rows, scaled_rows = [], []
        for name, (category_roles, members) in by_group.items():
            if len(members) >= FOLDS:
                s, z = out_of_fold(category_roles, members, rounds, faces)
                keep = ~(np.isnan(s).any(axis=1) | np.isnan(z).any(axis=1))
                rows.append(s[keep])
                scaled_rows.append(z[keep])
                log(f"  lambda folds: {name} ({len(members)} models) {np.round(rows[-1].mean(axis=0), 3).tolist()}, "
                    f"scaled {np.round(scaled_rows[-1].mean(axis=0), 3).tolist()}")
        scores, scaled = np.concatenate(rows), np.concatenate(scaled_rows)
        lam, best = choose_lambda(scores)
        lam_scaled, best_scaled = choose_lambda(scaled, SCALED_LAMBDAS)
        curve = {str(l): round(float(v), 4) for l, v in zip(LAMBDAS, scores.mean(axis=0))}
        scaled_curve = {str(l): round(float(v), 4) for l, v in zip(SCALED_LAMBDAS, scaled.mean(axis=0))}
        at = dict(zip(LAMBDAS, scores.mean(axis=0)))[lam]
        at_scaled = dict(zip(SCALED_LAMBDAS, scaled.mean(axis=0)))[lam_scaled]
        log(f"  one lambda: {lam} (best {best}) {curve}; scaled by face count: {lam_scaled} (best {best_scaled}) "
            f"{scaled_curve}")
        if at_scaled > at:
            lam, best, reference = lam_scaled, best_scaled, float(REFERENCE_FACES)
        log(f"  lambda {lam}" + (f" at {REFERENCE_FACES} faces, scaled by sqrt(faces / {REFERENCE_FACES})"
                                 if reference else " for every piece"))
    classifiers = {}
    for name, (category_roles, members) in by_group.items():
        t0 = time.perf_counter()
        classifiers[name] = fit(category_roles, members, rounds, faces, lam, reference_faces=reference)
        log(f"  trained {name} on {len(members)} models in {time.perf_counter() - t0:.1f} s")
    categories = {c: name for c, (name, _) in assignment.items()}
    meta = {"smoothness": lam, "smoothness_best": best, "reference_faces": reference,
            "out_of_fold_accuracy_by_smoothness": curve,
            "out_of_fold_accuracy_by_smoothness_scaled": scaled_curve,
            "rounds": rounds, "faces_per_model": faces, "train_models": len(train),
            "notes": {c: note for c, (_, note) in sorted(assignment.items())},
            "trained_by": "dev.train.face_labels"}
    return single_piece.FaceClassifierSet(classifiers, categories, meta), meta


def main(argv=None) -> int:
    parser = Parser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--models", type=Path, default=paths.MODELS)
    parser.add_argument("--out", type=Path, default=paths.DATABASE / "face_labels")
    parser.add_argument("--rounds", type=int, default=ROUNDS)
    parser.add_argument("--faces", type=int, default=FACES_PER_MODEL, help="training faces per model")
    parser.add_argument("--no-tune", action="store_true", help=f"keep lambda = {fl.DEFAULT_SMOOTHNESS}")
    args = parser.parse_args(argv)
    t0 = time.perf_counter()
    pieces = load_pieces(args.models)
    with seg_training.single_threaded():
        face_set, meta = train_all(pieces, args.rounds, args.faces, not args.no_tune)
    path = face_set.save(args.out, seg.feature_digest(), meta)
    size = sum(p.stat().st_size for p in args.out.iterdir())
    print(f"wrote {path} ({len(face_set.classifiers)} classifiers for {len(face_set.categories)} categories, "
          f"{size / 1e6:.2f} MB) in {time.perf_counter() - t0:.0f} s")
    return 0


if __name__ == "__main__":
    sys.exit(main())
