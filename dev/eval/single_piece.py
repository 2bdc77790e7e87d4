"""What per-face labelling adds on single-piece meshes: reports/single_piece.json.

    .venv/bin/python -m dev.eval.single_piece [--report reports/single_piece.json] [--limit N]

Held-out models made single-piece: the Sweet Home 3D test models, and the two
outside sources (Kenney, Quaternius; the face classifiers never saw them),
each read as ONE connected piece (its component structure ignored) and
segmented by the product's path (segmentation.segment with the shipped
database/face_labels: the mesh is one piece, so its faces are labelled one by
one). Scored per face by area against the roles of the model's components,
per model and averaged over the models, beside:

  component_path   what segment gave such a mesh before: one role for the piece
  one_label        the category's role covering most area on the training models
  best_one_label   the best single role for the model (what any one-part answer gets at best)
  unary            the face classifier's most probable role of every face, no graph cut
  face_path        the graph cut (the product)

The threshold (single_piece.DOMINANT_SHARE): on the same held-out models with
their real components, the largest component labelled face by face (the
others by the component vote) against the component vote alone, by the
largest component's share of the area; and merged exports simulated from them
(every component but the smallest ones, which together hold under 10% of the
area, merged into one piece). Also timed: the face path on the model nearest
20k faces, and segment with and without the face classifiers on the normal
multi-component models. Last, the library's real single-piece models (13
Sweet Home 3D models skipped by the library for it) through the command-line
path (units and up axis guessed), with the parts they get.
"""

from __future__ import annotations

import contextlib
import json
import os
import sys
import time
from collections import defaultdict
from pathlib import Path

import numpy as np

from dev import files, paths
from dev.args import Parser
from dev.train import face_labels as training
from furniture_colorizer.core import obj as objreader
from furniture_colorizer.core import roles, single_piece, units
from furniture_colorizer.core import segmentation as seg

SOURCES = {"sh3d": paths.MODELS, "kenney_furniture_kit": paths.DATABASE_CACHE / "outside" / "kenney_furniture_kit",
           "quaternius": paths.DATABASE_CACHE / "outside" / "quaternius"}
THRESHOLDS = (0.5, 0.6, 0.7, 0.8, 0.85, 0.9, 0.95, 1.0)
LOOSE_SHARE = 0.1  # merged exports: the components left loose hold less than this share of the area
BENCH_FACES = 20_000


def area_accuracy(areas, labels, truth) -> float:
    return float(areas[np.asarray(labels) == truth].sum() / areas.sum())


def face_roles(result: seg.Segmentation) -> np.ndarray:
    return result.component_role[result.tri_component]


def training_prior(pieces) -> dict:
    """Category -> the role covering most area on its training models (each model weighing 1)."""
    share = defaultdict(lambda: None)
    for p in pieces:
        if p.split != "train":
            continue
        a = p.areas
        s = np.bincount(p.truth, weights=a / a.sum(), minlength=len(roles.category(p.category).roles))
        share[p.category] = s if share[p.category] is None else share[p.category] + s
    return {c: int(np.argmax(s)) for c, s in share.items()}


def one_piece_row(p, classifiers, faces, prior, cache) -> dict:
    one = np.zeros(len(p.triangles), np.int64)
    areas = p.areas
    k = len(roles.category(p.category).roles)
    before = seg.segment(p.vertices, p.triangles, p.category, classifiers, tri_component=one, cache=cache)
    t = time.perf_counter()
    after = seg.segment(p.vertices, p.triangles, p.category, classifiers, tri_component=one, cache=cache,
                        face_classifiers=faces)
    seconds = time.perf_counter() - t
    clf = faces.for_category(p.category)
    _, _, proba = training.probabilities(p, clf)
    family = p.category if p.category in prior else None
    return {
        "category": p.category, "faces": int(len(p.triangles)), "roles": int(len(np.unique(p.truth))),
        "component_path": area_accuracy(areas, face_roles(before), p.truth),
        "one_label": area_accuracy(areas, np.full(len(areas), prior[family]), p.truth) if family else None,
        "best_one_label": float(np.bincount(p.truth, weights=areas, minlength=k).max() / areas.sum()),
        "unary": area_accuracy(areas, proba.argmax(axis=1), p.truth),
        "face_path": area_accuracy(areas, face_roles(after), p.truth),
        "parts": int(len(np.unique(after.component_role))),
        "seconds_segment_cached_features": seconds,
    }


def hybrid_row(p, classifiers, faces, cache, tri_component) -> dict:
    """Component vote alone against the largest component labelled face by face, on a given structure."""
    areas = p.areas
    votes = seg.segment(p.vertices, p.triangles, p.category, classifiers, tri_component=tri_component, cache=cache)
    share = float(votes.component_area.max() / votes.component_area.sum())
    with every_share():
        with_faces = seg.segment(p.vertices, p.triangles, p.category, classifiers, tri_component=tri_component,
                                 cache=cache, face_classifiers=faces)
    return {"share": share, "components": area_accuracy(areas, face_roles(votes), p.truth),
            "largest_by_faces": area_accuracy(areas, face_roles(with_faces), p.truth)}


@contextlib.contextmanager
def every_share():
    """The largest component always counts as dominant (for the threshold sweep)."""
    kept = single_piece.DOMINANT_SHARE
    single_piece.DOMINANT_SHARE = 0.0
    try:
        yield
    finally:
        single_piece.DOMINANT_SHARE = kept


def merged_structure(p) -> np.ndarray:
    """The model as a merged export: the smallest components holding < LOOSE_SHARE of the area stay loose."""
    area = np.bincount(p.tri_component, weights=p.areas, minlength=int(p.tri_component.max()) + 1)
    order = np.argsort(area)  # smallest first
    loose = order[np.cumsum(area[order]) < LOOSE_SHARE * area.sum()]
    merged = np.ones(len(area), bool)
    merged[loose] = False
    out = np.zeros(len(area), np.int64)
    out[~merged] = 1 + np.arange(int((~merged).sum()))
    return out[p.tri_component]


def sweep(rows) -> dict:
    """Mean accuracy over the models when the face path is used at a largest share >= t, for each t."""
    out = {}
    for t in THRESHOLDS:
        acc = [r["largest_by_faces"] if r["share"] >= t else r["components"] for r in rows]
        used = sum(r["share"] >= t for r in rows)
        out[str(t)] = {"accuracy": float(np.mean(acc)), "models_labelled_by_faces": int(used)}
    out["never"] = {"accuracy": float(np.mean([r["components"] for r in rows])), "models_labelled_by_faces": 0}
    return out


def by_share(rows) -> list:
    """The models in bins of their largest component's share: component vote vs largest by faces."""
    edges = (0.0, 0.5, 0.7, 0.8, 0.9, 0.95, 1.01)
    out = []
    for lo, hi in zip(edges[:-1], edges[1:]):
        sel = [r for r in rows if lo <= r["share"] < hi]
        if sel:
            out.append({"share": [lo, min(hi, 1.0)], "models": len(sel),
                        "components": float(np.mean([r["components"] for r in sel])),
                        "largest_by_faces": float(np.mean([r["largest_by_faces"] for r in sel]))})
    return out


def mean_block(rows: list) -> dict:
    keys = ("component_path", "one_label", "best_one_label", "unary", "face_path")
    block = {"models": len(rows)}
    for k in keys:
        vals = [r[k] for r in rows if r[k] is not None]
        block[k] = float(np.mean(vals)) if vals else None
    block["models_with_several_roles"] = int(sum(r["roles"] > 1 for r in rows))
    several = [r for r in rows if r["roles"] > 1]
    block["several_roles"] = {k: float(np.mean([r[k] for r in several if r[k] is not None])) for k in keys
                              if several}
    return block


def real_single_pieces(index: dict, classifiers, faces) -> list:
    """The library's skipped single-component models, segmented as fcol_segment does."""
    out = []
    for s in index.get("skipped", []):
        if s.get("reason") != "single component":
            continue
        name = s["id"].split("-", 2)[-1]
        if s["id"].startswith("sh3d-blendswap-"):
            name = s["id"].split("-", 3)[-1]
        found = sorted((paths.SH3D / "catalogs").glob(f"*/*/{name}/{name}.obj"))
        if not found:
            out.append({"id": s["id"], "category": s["category"], "error": "model file not found"})
            continue
        mesh = objreader.read_obj(found[0])
        guess = units.guess(mesh.vertices.max(axis=0) - mesh.vertices.min(axis=0), s["category"])
        v = np.asarray(mesh.vertices, dtype=np.float64) * guess.scale
        if guess.up == "y":
            v = np.column_stack([v[:, 0], -v[:, 2], v[:, 1]])
        t = time.perf_counter()
        result = seg.segment(v, mesh.triangles, s["category"], classifiers, face_classifiers=faces)
        seconds = time.perf_counter() - t
        area = result.component_area
        shares = {}
        for c, r in enumerate(result.component_role):
            shares[result.roles[r]] = shares.get(result.roles[r], 0.0) + float(area[c] / area.sum())
        out.append({"id": s["id"], "category": s["category"], "faces": int(len(mesh.triangles)),
                    "parts": len(shares), "role_area_shares": {k: round(v, 3) for k, v in sorted(shares.items())},
                    "note": result.note, "seconds_cold": seconds})
    return out


def bench(pieces, classifiers, faces, cache) -> dict:
    """The face path on the one-piece model nearest BENCH_FACES faces; segment with/without faces on normal models."""
    p = min(pieces, key=lambda p: abs(len(p.triangles) - BENCH_FACES))
    one = np.zeros(len(p.triangles), np.int64)
    features = cache.get(p.vertices, p.triangles, one, checked=True)
    clf = faces.for_category(p.category)
    cuts = []
    for _ in range(3):
        split = single_piece.split_component(p.vertices, p.triangles, one, 0, features.sample.faces,
                                             features.local, clf)
        cuts.append(split.seconds)
    normal = [q for q in pieces if single_piece.dominant(
        np.bincount(q.tri_component, weights=q.areas)) is None][:40]
    timings = {"without": [], "with": []}
    for q in normal:
        seg.segment(q.vertices, q.triangles, q.category, classifiers, tri_component=q.tri_component, cache=cache)
        for key, fc in (("without", None), ("with", faces)):
            t = time.perf_counter()
            seg.segment(q.vertices, q.triangles, q.category, classifiers, tri_component=q.tri_component,
                        cache=cache, face_classifiers=fc)
            timings[key].append(time.perf_counter() - t)
    return {"model": p.id, "faces": int(len(p.triangles)), "category": p.category,
            "seconds_propagation_median": float(np.median([c["unary"] for c in cuts])),
            "seconds_graph_cut_median": float(np.median([c["graph_cut"] for c in cuts])),
            "multi_component_models": len(normal),
            "seconds_segment_cached_mean_without_face_classifiers": float(np.mean(timings["without"])),
            "seconds_segment_cached_mean_with_face_classifiers": float(np.mean(timings["with"]))}


def main(argv=None) -> int:
    parser = Parser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--report", type=Path, default=paths.REPORTS / "single_piece.json")
    parser.add_argument("--faces", type=Path, default=paths.DATABASE / "face_labels")
    parser.add_argument("--limit", type=int, help="models per source, for a smoke test (no report written)")
    args = parser.parse_args(argv)
    t0 = time.perf_counter()
    classifiers = seg.ClassifierSet.load(paths.DATABASE / "segmentation")
    faces = single_piece.FaceClassifierSet.load(args.faces, seg.feature_digest(), lambda c: roles.category(c).roles)
    cache = seg.FeatureCache(paths.CACHE / "face_labels" / "features", capacity=4)
    report = {"face_classifiers": {k: faces.meta.get(k) for k in ("smoothness", "reference_faces", "train_models", "rounds")},
              "dominant_share": single_piece.DOMINANT_SHARE, "sources": {}}
    all_hybrid, all_merged, held_out = [], [], []
    prior = None
    with training.seg_training.single_threaded():
        for source, folder in SOURCES.items():
            pieces = training.load_pieces(folder, log=lambda *_: None)
            if prior is None:
                prior = training_prior(pieces)
            test = [p for p in pieces if p.split != "train" and p.category in faces.categories]
            if args.limit:
                test = test[: args.limit]
            rows, hybrid, merged = {}, [], []
            for p in test:
                rows[p.id] = one_piece_row(p, classifiers, faces, prior, cache)
                hybrid.append(hybrid_row(p, classifiers, faces, cache, p.tri_component))
                if int(p.tri_component.max()) > 0:
                    merged.append(hybrid_row(p, classifiers, faces, cache, merged_structure(p)))
                r = rows[p.id]
                print(f"{source} {p.id}: one piece {r['component_path']:.3f} -> unary {r['unary']:.3f}, "
                      f"face path {r['face_path']:.3f} (best one label {r['best_one_label']:.3f}); "
                      f"largest share {hybrid[-1]['share']:.2f}: components {hybrid[-1]['components']:.3f}, "
                      f"largest by faces {hybrid[-1]['largest_by_faces']:.3f}", flush=True)
            held_out += test
            all_hybrid += hybrid
            all_merged += merged
            report["sources"][source] = {**mean_block(list(rows.values())), "per_model": rows}
            b = report["sources"][source]
            print(f"{source}: {b['models']} models as one piece: component path {b['component_path']:.3f}, one label "
                  f"{b['one_label']:.3f}, best one label {b['best_one_label']:.3f}, unary {b['unary']:.3f}, "
                  f"face path {b['face_path']:.3f}", flush=True)
        report["threshold"] = {
            "real_components": {"sweep": sweep(all_hybrid), "by_share": by_share(all_hybrid)},
            "merged_exports": {"loose_share": LOOSE_SHARE, "sweep": sweep(all_merged), "by_share": by_share(all_merged)},
        }
        report["bench"] = bench(held_out, classifiers, faces, cache)
        index = json.loads((paths.MODELS / "index.json").read_text(encoding="utf-8"))
        report["real_single_piece_models"] = real_single_pieces(index, classifiers, faces)
    report["load_average"] = os.getloadavg()[0]
    report["seconds"] = time.perf_counter() - t0
    print(json.dumps({k: report[k] for k in ("threshold", "bench")}, indent=1))
    for r in report["real_single_piece_models"]:
        print(f"real single piece {r['id']} ({r['category']}): {r.get('role_area_shares', r.get('error'))}")
    if not args.limit:
        files.write_json(args.report, report)
        print(f"wrote {args.report}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
