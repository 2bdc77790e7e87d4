"""Per-face labelling (core/face_labels.py) on the labelled Princeton Segmentation Benchmark.

    .venv/bin/python -m dev.eval.psb [--categories Chair Table] [--folds 5] [--rounds 100]
        [--train-faces 1500] [--budget 4000] [--report reports/psb.json] [--quick]

The chairs and tables of Kalogerakis et al. 2010 (models/psb_labeled in the
data folder: 20 meshes each, every one a single connected piece). Per
category, 5-fold cross-validation: a per-face JointBoost is trained on the
meshes of four folds and labels every face of the fifth, exactly as
`face_labels.label_faces` does in the product (features at up to --budget
faces drawn by area, propagated along the mesh, then the graph cut).

Scores are per-face accuracy by area (the share of a mesh's surface whose
label is right, Kalogerakis' recognition rate), averaged over the meshes
(the graph cut's is also `chair.accuracy` and `table.accuracy` in the report),
for: the one-label baseline (every face the label covering most area on the
training meshes), the unary labels alone, and the graph cut. The smoothness
lambda of each outer fold is chosen on its training meshes only (an inner
classifier trained on three of the four training folds, scored on the
fourth), from LAMBDAS by the one-standard-error rule (`choose_lambda`; the
lambda that scored best there is reported too, as `graph_cut_max_rule`). The PSB meshes come in arbitrary orientations, so the
classifier leaves out the orientation features (face_labels.ORIENTATION_FEATURES).

Also measured: the cost of local features at every face against the budget
(and the accuracy the unary gets from all faces' own features), and the
graph cut on the mesh nearest 20k faces (the `bench` line it prints).

Research data: nothing here is shipped, and no classifier is written.
Features are cached in .cache/psb (per mesh, keyed by the feature code).
"""

from __future__ import annotations

import os
import sys
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from dev import files, paths
from dev.args import Parser
from dev.train import face_labels as face_training
from furniture_colorizer.core import face_labels as fl
from furniture_colorizer.core import mesh_features as mf
from furniture_colorizer.core import off
from furniture_colorizer.core.segmentation import feature_digest

PSB = paths.DATA / "models" / "psb_labeled"
CACHE = paths.CACHE / "psb"
CATEGORIES = ("Chair", "Table")
LAMBDAS = (0.0, 1.0, 2.0, 4.0, 8.0, 16.0, 32.0, 64.0)
COLUMNS = tuple(c for c in mf.LOCAL_FEATURE_NAMES if c not in fl.ORIENTATION_FEATURES)
BENCH_FACES = 20_000


# ----------------------------------------------------------------------------- data


class PsbError(Exception):
    pass


def read_labels(path: Path, n_faces: int) -> tuple[tuple, np.ndarray]:
    """(label names, (n_faces,) label index per face) of a PSB `<id>_labels.txt`.

    Pairs of lines: a label's name, then its 1-based face indices. Every face must be labelled
    exactly once.
    """
    lines = [line.strip() for line in Path(path).read_text(encoding="utf-8").splitlines()]
    lines = [line for line in lines if line]
    if len(lines) % 2:
        raise PsbError(f"{path}: a label without its face list")
    names, face_label = [], np.full(n_faces, -1, dtype=np.int64)
    for name, indices in zip(lines[0::2], lines[1::2]):
        faces = np.array(indices.split(), dtype=np.int64) - 1
        if len(faces) and (faces.min() < 0 or faces.max() >= n_faces):
            raise PsbError(f"{path}: label {name!r} names a face outside 1..{n_faces}")
        if name not in names:
            names.append(name)
        if (face_label[faces] >= 0).any():
            raise PsbError(f"{path}: a face has two labels")
        face_label[faces] = names.index(name)
    if (face_label < 0).any():
        raise PsbError(f"{path}: {int((face_label < 0).sum())} faces have no label")
    return tuple(names), face_label


@dataclass(frozen=True)
class PsbMesh:
    category: str
    name: str
    vertices: np.ndarray
    triangles: np.ndarray
    labels: np.ndarray  # (F,) index into the category's vocabulary
    areas: np.ndarray   # (F,) in the normalised frame


def load_category(category: str) -> tuple[tuple, list[PsbMesh]]:
    """The category's label vocabulary (by first appearance over the sorted meshes) and its meshes."""
    folder = PSB / category
    meshes_off = sorted(folder.glob("*.off"), key=lambda p: (len(p.stem), p.stem))
    if not meshes_off:
        raise PsbError(f"no OFF meshes in {folder}")
    vocabulary, meshes = [], []
    for path in meshes_off:
        mesh = off.read_off(path)
        if len(mesh.triangles) != mesh.n_faces:
            raise PsbError(f"{path}: not a triangle mesh, its labels would not follow the faces")
        names, face_label = read_labels(path.with_name(f"{path.stem}_labels.txt"), mesh.n_faces)
        for n in names:
            if n not in vocabulary:
                vocabulary.append(n)
        remap = np.array([vocabulary.index(n) for n in names])
        V, T = fl.check_mesh(mesh.vertices, mesh.triangles)
        X = fl.normalised(V, T)
        meshes.append(PsbMesh(category, path.stem, X, T, remap[face_label], fl._areas(X, T)))
    return tuple(vocabulary), meshes


def _cached(path: Path, compute):
    if path.is_file():
        with np.load(path, allow_pickle=False) as a:
            return {k: a[k] for k in a.files}
    arrays = compute()
    path.parent.mkdir(parents=True, exist_ok=True)
    with files.replacing(path) as tmp:
        np.savez(tmp, **arrays)
    return arrays


def full_features(mesh: PsbMesh) -> dict:
    """Local features of every face (training rows), and the seconds they took."""
    def compute():
        n = len(mesh.triangles)
        sample = mf.FaceSample(np.arange(n), mesh.areas, np.zeros(n, np.int64))
        t = time.perf_counter()
        local = mf.local_features(mesh.vertices, mesh.triangles, sample, seed=0)
        return {"local": local, "seconds": np.array(time.perf_counter() - t)}
    return _cached(CACHE / "full" / f"{mesh.category}_{mesh.name}_{feature_digest()}.npz", compute)


def query_features(mesh: PsbMesh, budget: int) -> dict:
    """What label_faces computes for this mesh: the queried faces and their local features."""
    def compute():
        t = time.perf_counter()
        faces, local, _, _ = fl.face_features(mesh.vertices, mesh.triangles, budget=budget, seed=0)
        return {"faces": faces, "local": local, "seconds": np.array(time.perf_counter() - t)}
    return _cached(CACHE / "query" / f"{mesh.category}_{mesh.name}_{feature_digest()}_{budget}.npz", compute)


# ----------------------------------------------------------------------------- training and scoring


def training_rows(meshes: list[PsbMesh], n_faces: int):
    """Features, labels and weights of up to n_faces faces per mesh, drawn by area; each mesh weighs 1."""
    X, y, w = [], [], []
    for m in meshes:
        n = len(m.triangles)
        sample = mf.sample_faces(m.vertices, m.triangles, np.zeros(n, np.int64), 1, budget=n_faces,
                                 per_component=n_faces, seed=1)
        X.append(full_features(m)["local"][sample.faces])
        y.append(m.labels[sample.faces])
        w.append(sample.weights / sample.weights.sum())
    return np.concatenate(X), np.concatenate(y), np.concatenate(w)


def train(meshes, vocabulary, args) -> fl.FaceClassifier:
    X, y, w = training_rows(meshes, args.train_faces)
    return fl.FaceClassifier.fit(X, y, vocabulary, sample_weight=w, columns=COLUMNS, rounds=args.rounds)


def accuracy(mesh: PsbMesh, labels) -> float:
    return float(mesh.areas[labels == mesh.labels].sum() / mesh.areas.sum())


def probabilities(mesh: PsbMesh, classifier, budget, graph) -> np.ndarray:
    q = query_features(mesh, budget)
    return fl.propagate(mesh.vertices, mesh.triangles, graph, q["faces"], classifier.predict_proba(q["local"]))


def choose_lambda(scores) -> tuple[float, float]:
    """(lambda, the best-scoring lambda) from (meshes, LAMBDAS) inner validation accuracies, by the
    one-standard-error rule the product's face classifiers are tuned with: a few validation meshes make
    the best alone noisy, and a lambda too large can wipe out a whole part."""
    return face_training.choose_lambda(np.asarray(scores, dtype=np.float64), LAMBDAS)


def sweep(meshes, classifier, budget, graphs, lambdas) -> np.ndarray:
    """(len(meshes), len(lambdas)) accuracy of the graph cut at each smoothness."""
    out = np.zeros((len(meshes), len(lambdas)))
    for i, m in enumerate(meshes):
        proba = probabilities(m, classifier, budget, graphs[m.name])
        for j, lam in enumerate(lambdas):
            labels, _ = fl.smooth(m.vertices, m.triangles, proba, lam, graphs[m.name])
            out[i, j] = accuracy(m, labels)
    return out


def evaluate_category(category: str, args, log) -> dict:
    vocabulary, meshes = load_category(category)
    if args.quick:
        meshes = meshes[: 2 * args.folds]
    graphs = {m.name: fl.face_graph(m.vertices, m.triangles) for m in meshes}
    fold_of = np.arange(len(meshes)) % args.folds
    per_mesh = {}
    chosen = []
    for f in range(args.folds):
        test = [m for m, g in zip(meshes, fold_of) if g == f]
        rest = [g for g in range(args.folds) if g != f]
        train_meshes = [m for m, g in zip(meshes, fold_of) if g != f]
        # lambda from the training meshes only: inner classifier on three folds, scored on the fourth
        inner_val = rest[-1]
        inner_train = [m for m, g in zip(meshes, fold_of) if g in rest and g != inner_val]
        inner_test = [m for m, g in zip(meshes, fold_of) if g == inner_val]
        t = time.perf_counter()
        inner = train(inner_train, vocabulary, args)
        inner_scores = sweep(inner_test, inner, args.budget, graphs, LAMBDAS)
        scores = inner_scores.mean(axis=0)
        lam, lam_max = choose_lambda(inner_scores)
        chosen.append(lam)
        classifier = train(train_meshes, vocabulary, args)
        train_area = np.zeros(len(vocabulary))
        for m in train_meshes:
            train_area += np.bincount(m.labels, weights=m.areas / m.areas.sum(), minlength=len(vocabulary))
        one_label = int(np.argmax(train_area))
        for m in test:
            proba = probabilities(m, classifier, args.budget, graphs[m.name])
            t0, c0 = time.perf_counter(), time.process_time()
            labels, energies = fl.smooth(m.vertices, m.triangles, proba, lam, graphs[m.name])
            cut_seconds, cut_cpu = time.perf_counter() - t0, time.process_time() - c0
            full = full_features(m)
            unary_full = classifier.predict_proba(full["local"]).argmax(axis=1)
            per_mesh[m.name] = {
                "faces": int(len(m.triangles)),
                "fold": f,
                "lambda": lam,
                "one_label": accuracy(m, np.full(len(m.triangles), one_label)),
                "unary": accuracy(m, proba.argmax(axis=1)),
                "graph_cut": accuracy(m, labels),
                "lambda_max_rule": lam_max,
                "unary_all_faces": accuracy(m, unary_full),
                "graph_cut_over_lambdas": dict(zip(map(str, LAMBDAS), sweep([m], classifier, args.budget, graphs, LAMBDAS)[0].round(4).tolist())),
                "energy_unary_labels": energies[0],
                "energy_graph_cut": energies[-1],
                "expansions": len(energies) - 1,
                "seconds_features_budget": float(query_features(m, args.budget)["seconds"]),
                "seconds_graph_cut": cut_seconds,
                "cpu_seconds_graph_cut": cut_cpu,
            }
            r = per_mesh[m.name]
            r["graph_cut_max_rule"] = r["graph_cut_over_lambdas"][str(lam_max)]
            log(f"{category} {m.name} fold {f} lambda {lam:g}: one label {r['one_label']:.3f} unary {r['unary']:.3f} "
                f"graph cut {r['graph_cut']:.3f} ({r['faces']} faces, cut {cut_seconds:.2f} s)")
        log(f"{category} fold {f}: lambda {lam:g}, best {lam_max:g} (inner scores {np.round(scores, 3).tolist()}), {time.perf_counter() - t:.0f} s")
    rows = list(per_mesh.values())

    def mean(key):
        return float(np.mean([r[key] for r in rows]))

    return {
        "meshes": len(rows),
        "labels": list(vocabulary),
        "lambdas_chosen": chosen,
        "accuracy_by_area": {k: mean(k) for k in ("one_label", "unary", "graph_cut", "graph_cut_max_rule", "unary_all_faces")},
        "lambdas_max_rule": [per_mesh[m.name]["lambda_max_rule"] for m in meshes[: args.folds]],
        "worst_mesh_graph_cut": min(r["graph_cut"] for r in rows),
        "graph_cut_over_lambdas": {str(l): float(np.mean([r["graph_cut_over_lambdas"][str(l)] for r in rows])) for l in LAMBDAS},
        "seconds_mean": {k: mean(k) for k in ("seconds_features_budget", "seconds_graph_cut", "cpu_seconds_graph_cut")},
        "cpu_seconds_graph_cut_max": max(r["cpu_seconds_graph_cut"] for r in rows),
        "per_mesh": per_mesh,
    }


def bench(meshes: list[PsbMesh], repeats=3) -> dict:
    """The graph cut alone on the mesh nearest BENCH_FACES faces, with probabilities from a noisy truth."""
    m = min(meshes, key=lambda m: abs(len(m.triangles) - BENCH_FACES))
    k = int(m.labels.max()) + 1
    rng = np.random.default_rng(0)
    proba = np.full((len(m.triangles), k), 0.2 / max(k - 1, 1))
    proba[np.arange(len(m.triangles)), m.labels] = 0.8
    noisy = rng.random(len(m.triangles)) < 0.3
    proba[noisy] = rng.dirichlet(np.ones(k), int(noisy.sum()))
    t = time.perf_counter()
    graph = fl.face_graph(m.vertices, m.triangles)
    graph_seconds = time.perf_counter() - t
    times, cpu = [], []
    for _ in range(repeats):
        t, c = time.perf_counter(), time.process_time()
        labels, energies = fl.smooth(m.vertices, m.triangles, proba, 1.0, graph)
        times.append(time.perf_counter() - t)
        cpu.append(time.process_time() - c)
    # the features: at the budget's faces (what label_faces does) and at every face
    feature_seconds = {}
    for name, n in (("budget", fl.FEATURE_BUDGET), ("all_faces", len(m.triangles))):
        sample = fl.query_faces(m.vertices, m.triangles, n, seed=0)
        t = time.perf_counter()
        mf.local_features(m.vertices, m.triangles, sample, seed=0)
        feature_seconds[name] = time.perf_counter() - t
    return {"mesh": f"{m.category}/{m.name}", "faces": int(len(m.triangles)), "edges": int(len(graph.pairs)),
            "seconds_features": feature_seconds,
            "labels": k, "seconds_face_graph": graph_seconds, "seconds_graph_cut_median": float(np.median(times)),
            "cpu_seconds_graph_cut_median": float(np.median(cpu)), "load_average": os.getloadavg()[0],
            "expansions": len(energies) - 1, "accuracy_noisy_unary": accuracy(m, proba.argmax(axis=1)),
            "accuracy_graph_cut": accuracy(m, labels)}


def main(argv=None) -> int:
    parser = Parser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--categories", nargs="+", default=list(CATEGORIES), choices=CATEGORIES)
    parser.add_argument("--folds", type=int, default=5)
    parser.add_argument("--rounds", type=int, default=100)
    parser.add_argument("--train-faces", type=int, default=1500)
    parser.add_argument("--budget", type=int, default=fl.FEATURE_BUDGET)
    parser.add_argument("--report", type=Path, default=paths.REPORTS / "psb.json")
    parser.add_argument("--quick", action="store_true", help="two meshes per fold, for a smoke test")
    args = parser.parse_args(argv)
    if args.folds < 3:
        parser.error("--folds must be at least 3 (one to test, one to choose lambda, one to train)")
    if not PSB.is_dir():
        print(f"error: no labelled PSB meshes in {PSB} (set FCOL_DATA)", file=sys.stderr)
        return 2

    def log(line):
        print(line, flush=True)

    t = time.perf_counter()
    report = {"data": "models/psb_labeled", "folds": args.folds, "rounds": args.rounds,
              "train_faces_per_mesh": args.train_faces, "feature_budget": args.budget,
              "lambdas": list(LAMBDAS), "columns_left_out": list(fl.ORIENTATION_FEATURES), "categories": {}}
    for category in args.categories:
        report["categories"][category] = evaluate_category(category, args, log)
        acc = report["categories"][category]["accuracy_by_area"]
        log(f"{category}: one label {acc['one_label']:.3f}, unary {acc['unary']:.3f}, graph cut {acc['graph_cut']:.3f} "
            f"(lambda that scored best: {acc['graph_cut_max_rule']:.3f}) "
            f"(unary from every face's features {acc['unary_all_faces']:.3f})")
    for category, block in report["categories"].items():
        # the figures reports/segmentation.json quotes as psb.{chair,table}.accuracy: the graph cut, by area
        acc = block["accuracy_by_area"]
        report[category.lower()] = {"accuracy": acc["graph_cut"], "unary": acc["unary"], "one_label": acc["one_label"],
                                    "meshes": block["meshes"], "folds": args.folds}
    report["bench"] = bench(load_category(args.categories[0])[1])
    b = report["bench"]
    log(f"bench: graph cut on {b['mesh']} ({b['faces']} faces, {b['edges']} edges, {b['labels']} labels): "
        f"{b['seconds_graph_cut_median']:.3f} s median of 3 ({b['cpu_seconds_graph_cut_median']:.3f} s of CPU, load "
        f"{b['load_average']:.1f}), {b['expansions']} expansions; features at "
        f"{fl.FEATURE_BUDGET} faces {b['seconds_features']['budget']:.1f} s, at all faces {b['seconds_features']['all_faces']:.1f} s")
    report["seconds"] = time.perf_counter() - t
    if not args.quick:
        files.write_json(args.report, report)
        log(f"wrote {args.report}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
