"""How well core/photo_match.py finds which roles each part of a photo covers.

    .venv/bin/python -m dev.eval.photo_match [--report reports/photo_match.json]

Ground truth: the render image objects of the database. Each render's parts
are groups of roles (one material each) with their area, layout and y_range
(database/image_objects.json, and the renders' own file for y_range, the
camera and which roles the render hides). For every render object with at
least two parts the roles are stripped, the model's RoleStats are computed
from its mesh with its ground-truth component roles (default photo views,
not the render's camera), and match_photo_parts assigns roles to parts.

Scored on the roles the render shows (a role whose part the render hides,
or with no pixel in the render, cannot be placed from the image): the share of objects whose assignment is exactly
right, and the share of the object's rendered area whose role went to the
right part. Baseline in the same run: every role to the largest part.

Weights and confidence scales are chosen on the TRAIN models' objects only
(the grid below); the TEST models' objects are reported. The code's
constants are what the test numbers use; the script says so if the train
grid would now pick others.
"""

from __future__ import annotations

import itertools
import json
import shlex
import sys
import time
from collections import Counter, defaultdict
from pathlib import Path

import numpy as np

from dev import files, paths
from dev.args import Parser, script_args
from furniture_colorizer.core import photo_match as pm
from furniture_colorizer.core import roles as role_vocab

CACHE = paths.DATABASE_CACHE
# W_AREA stays 1: only the ratios matter
GRID = {"area": (1.0,), "centroid": (0.0, 0.5, 1.0, 2.0, 3.0, 4.0, 6.0, 8.0),
        "range": (0.0, 1.0, 2.0, 3.0, 4.0, 6.0, 8.0, 12.0, 16.0)}
GRID_MATERIAL = (0.0, 0.25, 0.5, 1.0, 2.0, 4.0)
GRID_TEMPERATURE = (0.01, 0.02, 0.03, 0.05, 0.1, 0.2, 0.3, 0.5, 1.0)
GRID_COST = (1.0, 2.0, 4.0, 8.0, 16.0, None)


def load_model(models: Path, record: dict) -> dict:
    with np.load(models / f"{record['id']}.npz", allow_pickle=False) as z:
        arrays = {k: z[k] for k in ("vertices", "triangles", "tri_component", "component_role")}
    # the material a role would be colourised as: its main designer material, as the renders grouped them
    by_role = defaultdict(Counter)
    for comp in record["components"]:
        by_role[comp["role"]][comp["material"]] += comp["area"]
    arrays["material_of_role"] = {
        role: record["materials"][areas.most_common(1)[0][0]].get("material_category")
        for role, areas in by_role.items()}
    return arrays


def stats_of(arrays: dict, category: str, view=pm.PHOTO_VIEWS) -> list:
    return pm.role_stats(arrays["vertices"], arrays["triangles"], arrays["tri_component"],
                         arrays["component_role"], role_vocab.category(category).roles, view)


def case_of(obj: dict, render: dict, stats: list, materials: dict) -> dict:
    """One object: its photo parts without roles, the truth, and the cost terms of every assignment."""
    photo = [{"area": p["area"], "centroid_y": p["centroid_y"], "extent_y": p["extent_y"],
              "y_range": render["parts"][i]["y_range"] if render else None,
              "material_category": p["material_category"]} for i, p in enumerate(obj["parts"])]
    plain = [{k: v for k, v in p.items() if k != "material_category"} for p in photo]
    truth = {r: i for i, p in enumerate(obj["parts"]) for r in p["roles"]}
    order, names, labels, terms, _ = pm.assignment_terms(plain, stats)
    *_, terms_material, role_area = pm.assignment_terms(photo, stats, materials)
    # the truth as canonical labels, and which stats roles are scored (shown in the render)
    canonical = {int(j): k for k, j in enumerate(order)}
    rendered = render.get("role_areas", {}) if render else {}
    # a role listed in a part but with no pixel in the render (a shelf behind a door) is hidden too
    shown = np.array([r in truth and (rendered.get(r, 0.0) > 0 or not rendered) for r in names])
    want = np.array([canonical[truth[r]] if r in truth else -1 for r in names])
    weight = np.array([rendered.get(r, 0.0) for r in names]) * shown
    if weight.sum() <= 0:
        weight = shown.astype(float)
    correct = (labels == want[None, :]) | ~shown[None, :]
    largest = int(np.argmax([p["area"] for p in obj["parts"]]))
    return {
        "id": obj["id"], "split": obj["split"], "category": obj["category"], "parts": len(obj["parts"]),
        "labels": labels, "terms": terms, "terms_material": terms_material, "role_area": role_area,
        "exact": correct.all(axis=1), "area_acc": (correct & shown[None, :]) @ weight / weight.sum(),
        "baseline_area_acc": float(sum(weight[k] for k, r in enumerate(names)
                                       if truth.get(r) == largest) / weight.sum()),
        "stats": stats, "rendered": rendered, "render_parts": render["parts"] if render else None,
    }


def choose(cases: list, w: np.ndarray, key: str = "terms") -> np.ndarray:
    return np.array([int(np.argmin(c[key] @ w)) for c in cases])


def score(cases: list, picks: np.ndarray) -> dict:
    if not cases:
        return {"objects": 0}
    exact = np.array([c["exact"][k] for c, k in zip(cases, picks)])
    acc = np.array([c["area_acc"][k] for c, k in zip(cases, picks)])
    return {"objects": len(cases), "exact": round(float(exact.mean()), 4),
            "area_weighted_role_accuracy": round(float(acc.mean()), 4)}


def weights_vector(w: dict) -> np.ndarray:
    return np.array([w[k] for k in pm.TERMS])


def tune_weights(train: list) -> tuple:
    results = []
    for a, c, r in itertools.product(GRID["area"], GRID["centroid"], GRID["range"]):
        w = dict(pm.WEIGHTS, area=a, centroid=c, range=r, material=0.0)
        s = score(train, choose(train, weights_vector(w)))
        results.append(((s["exact"], s["area_weighted_role_accuracy"]), w))
    best = max(results, key=lambda x: x[0])
    materials = []
    for m in GRID_MATERIAL:
        w = dict(best[1], material=m)
        s = score(train, choose(train, weights_vector(w), "terms_material"))
        materials.append(((s["exact"], s["area_weighted_role_accuracy"]), m))
    return best, max(materials, key=lambda x: x[0]), results


def confidences(cases: list, w: np.ndarray, temperature: float, cost_scale: float, key="terms") -> np.ndarray:
    out = []
    for c in cases:
        costs = c[key] @ w
        out.append(pm.confidence_of(costs, c["labels"], c["role_area"], int(np.argmin(costs)),
                                    temperature, cost_scale))
    return np.array(out)


def auc(conf: np.ndarray, right: np.ndarray) -> float | None:
    """Chance that a right answer has a higher confidence than a wrong one (ties half)."""
    pos, neg = conf[right], conf[~right]
    if not len(pos) or not len(neg):
        return None
    return float((pos[:, None] > neg[None, :]).mean() + 0.5 * (pos[:, None] == neg[None, :]).mean())


def tune_confidence(train: list, w: np.ndarray) -> dict:
    """The temperature (and cost scale, None = off) whose confidence best ranks right above wrong (AUC)."""
    picks = choose(train, w)
    exact = np.array([c["exact"][k] for c, k in zip(train, picks)], dtype=bool)
    grid = []
    for t, s in itertools.product(GRID_TEMPERATURE, GRID_COST):
        conf = confidences(train, w, t, s)
        grid.append({"temperature": t, "cost_scale": s, "auc": round(auc(conf, exact), 4),
                     "brier": round(float(np.mean((conf - exact) ** 2)), 4)})
    best = max(grid, key=lambda g: g["auc"])
    with_cost = max((g for g in grid if g["cost_scale"] is not None), key=lambda g: g["auc"])
    return {"best": best, "best_with_cost_factor": with_cost}


def confidence_report(cases: list, w: np.ndarray) -> dict:
    picks = choose(cases, w)
    exact = np.array([c["exact"][k] for c, k in zip(cases, picks)], dtype=float)
    conf = confidences(cases, w, pm.CONFIDENCE_TEMPERATURE, pm.CONFIDENCE_COST)
    auc_value = auc(conf, exact.astype(bool))
    area_acc = np.array([c["area_acc"][k] for c, k in zip(cases, picks)])
    median = float(np.median(conf))
    high, low = conf > median, conf <= median
    return {
        "median_confidence": round(median, 4),
        "exact_above_median": round(float(exact[high].mean()), 4) if high.any() else None,
        "objects_above_median": int(high.sum()),
        "exact_at_or_below_median": round(float(exact[low].mean()), 4) if low.any() else None,
        "objects_at_or_below_median": int(low.sum()),
        "area_accuracy_above_median": round(float(area_acc[high].mean()), 4) if high.any() else None,
        "area_accuracy_at_or_below_median": round(float(area_acc[low].mean()), 4) if low.any() else None,
        "auc": None if auc_value is None else round(auc_value, 4),
        "brier": round(float(np.mean((conf - exact) ** 2)), 4),
        "mean_confidence": round(float(conf.mean()), 4),
        "exact": round(float(exact.mean()), 4),
    }


def fidelity(cases: list) -> dict:
    """How close role_stats comes to what the renders show: area shares and single-role layouts."""
    tv, centre, ranges = [], [], []
    for c in cases:
        est = {s.role: s.area for s in c["stats"]}
        keys = set(est) | set(c["rendered"])
        total = sum(c["rendered"].values()) or 1.0
        tv.append(0.5 * sum(abs(est.get(r, 0.0) - c["rendered"].get(r, 0.0) / total) for r in keys))
        by_role = {s.role: s for s in c["stats"]}
        for part in c["render_parts"] or []:
            if len(part["roles"]) == 1 and part["roles"][0] in by_role:
                s = by_role[part["roles"][0]]
                centre.append(abs(s.centroid_y - part["centroid_y"]))
                ranges.append((abs(s.y_range[0] - part["y_range"][0]) + abs(s.y_range[1] - part["y_range"][1])) / 2)
    return {"role_share_total_variation_mean": round(float(np.mean(tv)), 4),
            "single_role_parts": len(centre),
            "centroid_abs_error_mean": round(float(np.mean(centre)), 4) if centre else None,
            "range_abs_error_mean": round(float(np.mean(ranges)), 4) if ranges else None}


# --- the aligned view (core/silhouette.py) on the renders' own label pass --------------------------------

OVERLAP_GRID = (0.5, 1.0, 3.0, 10.0, 30.0, 100.0, 300.0, 1000.0)
TRUTH_FOV = 40.0  # the database renders' lens (dev/build/render_objects.place_camera)
ALIGNED_TRAIN = -1  # train objects (seeded) the aligned matching's weights are chosen on; -1 all, 0 none


def aligned_cases(models: Path, index: dict, cases: list, weights: np.ndarray) -> list:
    """Per render object: the aligned view read on its own label pass, and which assignment is exact.

    Each render object's "photo" is its model's label pass from the
    render's own camera, its roles grouped into the object's parts: the
    truth part of every pixel. The candidate views of the model are searched
    for that mask; every role read with enough pixels gives the truth part
    most of its pixels lie in ("read" first), and, for the matching with the
    aligned view, each role's aligned pixels vote for the parts they lie in:
    the votes give the roles' areas (photo_match.vote_stats) and the overlap
    term. Exact: every role the render shows (any pixel) in its own part.
    """
    from dev.build import render_objects as ro
    from furniture_colorizer.bridge import label_views as lv
    from furniture_colorizer.core import silhouette as sil

    objects = {o["id"]: o for o in json.loads((paths.DATABASE / "image_objects.json").read_text())["image_objects"]}
    out = []
    for c in cases:
        obj = objects[c["id"]]
        arrays = load_arrays(models, index[obj["origin"]["model"]])
        names = role_vocab.category(obj["category"]).roles
        tri_role = arrays["component_role"][arrays["tri_component"]]
        view = ro.VIEWS[obj["origin"]["view"]]
        truth_roles = lv.render_label_views(arrays["vertices"], arrays["triangles"], tri_role, len(names),
                                            [(view[1], view[2], TRUTH_FOV)], size=2 * lv.SIZE)[0]
        part_of_role = {r: i for i, p in enumerate(obj["parts"]) for r in p["roles"]}
        lut = np.array([part_of_role.get(r, -1) for r in names] + [-1])
        truth = np.where(truth_roles >= 0, lut[truth_roles], -1)
        shown = {names[r] for r in np.unique(truth_roles[truth_roles >= 0]) if names[r] in part_of_role}
        t0 = time.perf_counter()
        views = lv.label_views(arrays["vertices"], arrays["triangles"], tri_role, len(names))
        reading = sil.read_roles(np.full(truth.shape + (3,), 0.5), truth_roles >= 0, views, names)
        seconds = time.perf_counter() - t0
        read = sil.role_assignment(reading, truth, names)
        labels, terms = c["labels"], c["terms"]
        canonical_parts = np.lexsort(_part_keys(obj))
        stat_roles = tuple(s.role for s in sorted(c["stats"], key=lambda s: s.role))

        def exact_of(row) -> bool:
            m = {r: int(canonical_parts[k]) for r, k in zip(stat_roles, row)}
            return all(m.get(r) == part_of_role[r] for r in shown)

        matched = {r: int(canonical_parts[k]) for r, k in zip(stat_roles, labels[int(np.argmin(terms @ weights))])}
        chosen = {r: read.get(r, matched.get(r)) for r in shown}
        votes = {names[r]: np.bincount(truth[(reading.aligned == r) & (truth >= 0)], minlength=len(obj["parts"]))
                 for r in range(len(names))}
        plain = [{"area": p["area"], "centroid_y": p["centroid_y"], "extent_y": p["extent_y"]} for p in obj["parts"]]
        _, vote_roles, vote_labels, vote_terms, _ = pm.assignment_terms(plain, pm.vote_stats(c["stats"], votes))
        assert vote_roles == stat_roles and np.array_equal(vote_labels, labels)
        # a part of the database's object none of whose roles the model has: its truth and the model disagree
        model_roles = {s.role for s in c["stats"]}
        out.append({"id": c["id"], "category": c["category"], "terms": terms, "vote_terms": vote_terms,
                    "iou": reading.iou,
                    "overlap": {n: pm.overlap_terms(labels, stat_roles, canonical_parts, votes, n)
                                for n in pm.OVERLAP_NORMS},
                    "exact": np.array([exact_of(row) for row in labels]),
                    "read_exact": all(chosen[r] == part_of_role[r] for r in shown),
                    "area_layout_exact": all(matched.get(r) == part_of_role[r] for r in shown),
                    "truth_disagrees": any(not set(p["roles"]) & model_roles for p in obj["parts"]),
                    "seconds": seconds})
    return out


def aligned_weights(centroid: float, range_: float) -> np.ndarray:
    return weights_vector(dict(pm.ALIGNED_WEIGHTS, centroid=centroid, range=range_, material=0.0))


def overlap_pick(row: dict, weights: np.ndarray, w_overlap: float, norm: str, key: str = "vote_terms") -> int:
    return int(np.argmin(row[key] @ weights + w_overlap * row["overlap"][norm]))


def overlap_exact(rows: list, weights: np.ndarray, w_overlap: float, norm: str, key: str = "vote_terms") -> float:
    """The share of objects the matching with the aligned view at `w_overlap` gets exactly right."""
    return float(np.mean([r["exact"][overlap_pick(r, weights, w_overlap, norm, key)] for r in rows])) if rows else \
        float("nan")


def aligned_scores(rows: list, weights: np.ndarray, train_rows: list | None = None) -> dict:
    """The aligned view's role assignment on the test renders (rows), beside the matching by area and layout.

    exact_share is the test objects' share at the code's ALIGNED_WEIGHTS,
    W_OVERLAP and OVERLAP_NORM; with `train_rows`, the setting the train
    objects pick (centroid and range weights, overlap weight and
    normalisation together) is reported beside it, and a note when it is not
    the code's. `weights` are the matching's without the view (WEIGHTS).
    """
    code = (pm.ALIGNED_WEIGHTS["centroid"], pm.ALIGNED_WEIGHTS["range"], pm.W_OVERLAP, pm.OVERLAP_NORM)
    code_w = aligned_weights(code[0], code[1])
    agree = [r for r in rows if not r["truth_disagrees"]]
    out = {"objects": len(rows), "exact": round(float(np.mean([r["read_exact"] for r in rows])), 4),
           "area_layout_exact": round(float(np.mean([r["area_layout_exact"] for r in rows])), 4),
           "median_iou": round(float(np.median([r["iou"] for r in rows])), 4),
           "matching_with_overlap": {n: {str(w): round(overlap_exact(rows, code_w, w, n), 4) for w in OVERLAP_GRID}
                                     for n in pm.OVERLAP_NORMS},
           "aligned_weights_in_code": {"centroid": code[0], "range": code[1]},
           "overlap_weight_in_code": pm.W_OVERLAP, "overlap_norm_in_code": pm.OVERLAP_NORM,
           "exact_share": round(overlap_exact(rows, code_w, code[2], code[3]), 4),
           "exact_share_default_view_areas": round(overlap_exact(rows, code_w, code[2], code[3], "terms"), 4),
           "truth_disagrees": len(rows) - len(agree),
           "exact_share_where_truth_agrees": round(overlap_exact(agree, code_w, code[2], code[3]), 4),
           "seconds_per_object_warm_or_cold": round(float(np.mean([r["seconds"] for r in rows])), 3),
           "by_category": {cat: [sum(1 for r in rows if r["category"] == cat
                                     and r["exact"][overlap_pick(r, code_w, code[2], code[3])]),
                                 sum(1 for r in rows if r["category"] == cat)]
                           for cat in sorted({r["category"] for r in rows})},
           "unreachable": sum(1 for r in rows if not r["exact"].any()),
           "truth": "the model's label pass from the render's camera (40 degree lens), roles grouped as the "
                    "object's parts; the candidate views do not include that camera exactly",
           "truth_disagrees_is": "objects with a part none of whose roles (database/image_objects.json) the "
                                 "model library's labelling has: no assignment of the model's roles can be exact",
           "exact_share_is": "the matching by area (the aligned view's role pixels) and layout (ALIGNED_WEIGHTS) "
                             "plus W_OVERLAP times the share of the aligned view's role pixels outside the part "
                             "given to their role (OVERLAP_NORM); all chosen on train objects "
                             "(dev.eval.photo_match, tuning_on_train), never on these"}
    if train_rows:
        settings = list(itertools.product(GRID["centroid"], GRID["range"], OVERLAP_GRID, pm.OVERLAP_NORMS))
        scores = {s: overlap_exact(train_rows, aligned_weights(s[0], s[1]), s[2], s[3]) for s in settings}
        # ties: the code's setting, then the smaller weights, area before role
        best = max(settings, key=lambda s: (round(scores[s], 6), s == code, -s[2], -s[0], -s[1], s[3] == "area"))
        out["tuning_on_train"] = {
            "objects": len(train_rows),
            "exact_by_overlap_at_code_weights": {
                n: {str(w): round(scores[(code[0], code[1], w, n)], 4) for w in OVERLAP_GRID}
                for n in pm.OVERLAP_NORMS} if (code[0], code[1], code[2], code[3]) in scores else None,
            "top": [{"centroid": s[0], "range": s[1], "overlap": s[2], "norm": s[3], "train_exact": round(scores[s], 4)}
                    for s in sorted(settings, key=lambda s: -scores[s])[:8]],
            "best": {"centroid": best[0], "range": best[1], "weight": best[2], "norm": best[3],
                     "train_exact": round(scores[best], 4)},
            "train_exact_at_code": round(scores[code], 4) if code in scores else
            round(overlap_exact(train_rows, code_w, code[2], code[3]), 4),
            "train_exact_default_view_areas_at_code": round(
                overlap_exact(train_rows, code_w, code[2], code[3], "terms"), 4),
            "test_exact_at_best": round(overlap_exact(rows, aligned_weights(best[0], best[1]), best[2], best[3]), 4)}
        if best != code:
            out["note"] = f"the train objects now pick {best}, the code has {code}"
    return out


def aligned_report(models: Path = CACHE / "models", train: int = 0, seed: int = 0) -> dict:
    """The aligned view's role assignment on the test render objects, for other evaluations' reports.

    With `train` > 0, that many seeded train objects are read too (-1: all)
    and the weights the train objects pick are reported beside the code's.
    """
    objects = json.loads((paths.DATABASE / "image_objects.json").read_text())["image_objects"]
    index = {m["id"]: m for m in json.loads((models / "index.json").read_text())["models"]}
    arrays, stats, cases = {}, {}, []
    for obj in objects:
        if obj["source"] != "render" or len(obj["parts"]) < 2 or obj["split"] is None:  # no split: an outside rug
            continue
        name = obj["origin"]["model"]
        if name not in arrays:
            arrays[name] = load_model(models, index[name])
            stats[name] = stats_of(arrays[name], obj["category"])
        cases.append(case_of(obj, None, stats[name], arrays[name]["material_of_role"]))
    weights = weights_vector(dict(pm.WEIGHTS, material=0.0))
    test = [c for c in cases if c["split"] == "test"]
    train_rows = None
    if train != 0:
        pool = [c for c in cases if c["split"] == "train"]
        n = len(pool) if train < 0 else min(train, len(pool))
        pick = np.random.default_rng(seed).choice(len(pool), n, replace=False)
        train_rows = aligned_cases(models, index, [pool[i] for i in sorted(pick)], weights)
    return aligned_scores(aligned_cases(models, index, test, weights), weights, train_rows)


def _part_keys(obj: dict) -> tuple:
    """The keys photo_match.assignment_terms orders photo parts by (last key first for np.lexsort)."""
    areas = np.array([p["area"] for p in obj["parts"]])
    areas = areas / areas.sum()
    centres = np.array([p["centroid_y"] for p in obj["parts"]])
    lows = np.array([max(0.0, p["centroid_y"] - p["extent_y"] / 2) for p in obj["parts"]])
    highs = np.array([min(1.0, p["centroid_y"] + p["extent_y"] / 2) for p in obj["parts"]])
    return highs, lows, centres, -areas


def load_arrays(models: Path, record: dict) -> dict:
    with np.load(models / f"{record['id']}.npz", allow_pickle=False) as z:
        return {k: z[k] for k in ("vertices", "triangles", "tri_component", "component_role")}


def main(argv=None) -> int:
    parser = Parser(description=__doc__.splitlines()[0])
    parser.add_argument("--database", type=Path, default=paths.DATABASE)
    parser.add_argument("--renders", type=Path, default=CACHE / "renders" / "image_objects.json")
    parser.add_argument("--models", type=Path, default=CACHE / "models")
    parser.add_argument("--report", type=Path, default=paths.REPORTS / "photo_match.json")
    parser.add_argument("--no-camera", action="store_true", help="skip the render-camera comparison (faster)")
    parser.add_argument("--no-aligned", action="store_true", help="skip the aligned view (needs Blender's bpy)")
    parser.add_argument("--aligned-train", type=int, default=ALIGNED_TRAIN,
                        help="train objects the aligned view's weights are chosen on (-1: all, 0: none)")
    args = parser.parse_args(argv)
    given = argv if argv is not None else script_args()
    command = " ".join([".venv/bin/python", "-m", "dev.eval.photo_match"] + [shlex.quote(a) for a in given])
    started = time.time()

    objects = json.loads((args.database / "image_objects.json").read_text())["image_objects"]
    renders = ({o["id"]: o for o in json.loads(args.renders.read_text())["objects"]} if args.renders.is_file()
               else {})  # without the database's render records the parts' y_range comes from extent_y
    index = {m["id"]: m for m in json.loads((args.models / "index.json").read_text())["models"]}
    # Render objects with no split (render_objects.OUTSIDE_RUGS) have no model in the library.
    wanted = [o for o in objects if o["source"] == "render" and len(o["parts"]) >= 2 and o["split"] is not None]
    missing_y_range = 0
    models, stats_cache, cases, camera_cases = {}, {}, [], []
    for obj in wanted:
        name = obj["origin"]["model"]
        if name not in models:
            models[name] = load_model(args.models, index[name])
            stats_cache[name] = stats_of(models[name], obj["category"])
        render = renders.get(obj["id"])
        if render is None or [p["roles"] for p in render["parts"]] != [p["roles"] for p in obj["parts"]]:
            render, missing_y_range = None, missing_y_range + 1
        materials = models[name]["material_of_role"]
        cases.append(case_of(obj, render, stats_cache[name], materials))
        if not args.no_camera and render is not None and obj["split"] == "test":
            cam = render["camera"]
            stats = stats_of(models[name], obj["category"], pm.view_direction(cam["azimuth"], cam["elevation"]))
            camera_cases.append(case_of(obj, render, stats, materials))
    train = [c for c in cases if c["split"] == "train"]
    test = [c for c in cases if c["split"] == "test"]

    (train_key, tuned), (material_key, tuned_material), _grid = tune_weights(train)
    tuned_confidence = tune_confidence(train, weights_vector(dict(pm.WEIGHTS, material=0.0)))
    code = weights_vector(pm.WEIGHTS)
    no_material = weights_vector(dict(pm.WEIGHTS, material=0.0))
    area_only = weights_vector(dict(pm.WEIGHTS, centroid=0.0, range=0.0, material=0.0))
    layout_only = weights_vector(dict(pm.WEIGHTS, area=0.0, material=0.0))

    def block(subset: list) -> dict:
        return {
            "objects": len(subset),
            "by_parts": dict(sorted(Counter(str(c["parts"]) for c in subset).items())),
            "photo_match": score(subset, choose(subset, no_material)),
            "photo_match_with_materials": score(subset, choose(subset, code, "terms_material")),
            "area_only": score(subset, choose(subset, area_only)),
            "layout_only": score(subset, choose(subset, layout_only)),
            "baseline_all_to_largest": {
                "objects": len(subset), "exact": 0.0,  # every object here has >= 2 parts with roles
                "area_weighted_role_accuracy": round(float(np.mean([c["baseline_area_acc"] for c in subset])), 4)},
            "confidence": confidence_report(subset, no_material),
            "role_stats_fidelity": fidelity(subset),
            "mean_alternatives": round(float(np.mean([len(c["labels"]) for c in subset])), 1),
        }

    report = {
        "command": command,
        "method": "core/photo_match.py: role_stats (point z-buffer, views az +-35 el 20) + exhaustive assignment",
        "scored": "render image objects with >= 2 parts; roles the render hides are not scored",
        "weights_in_code": pm.WEIGHTS,
        "confidence_in_code": {"temperature": pm.CONFIDENCE_TEMPERATURE, "cost_scale": pm.CONFIDENCE_COST},
        "tuning_on_train": {
            "best_weights_without_materials": tuned, "train_exact_and_area_acc": train_key,
            "best_material_weight": tuned_material, "train_with_materials": material_key,
            "confidence": tuned_confidence,
        },
        "objects_without_y_range": missing_y_range,
        "train": block(train),
        "test": block(test),
        "seconds": None,
    }
    if camera_cases:
        report["test"]["photo_match_render_camera"] = score(camera_cases, choose(camera_cases, no_material))
        report["test"]["role_stats_fidelity_render_camera"] = fidelity(camera_cases)
    stale = [k for k in ("centroid", "range") if tuned[k] != pm.WEIGHTS[k]]
    best_conf = tuned_confidence["best"]
    if stale or tuned_material != pm.WEIGHTS["material"] or (best_conf["temperature"], best_conf["cost_scale"]) != (
            pm.CONFIDENCE_TEMPERATURE, pm.CONFIDENCE_COST):
        report["note"] = "the train grid now picks other constants than the code's (tuning_on_train)"
    if not args.no_aligned:
        report["test"]["aligned"] = aligned_report(args.models, train=args.aligned_train)
    report["seconds"] = round(time.time() - started, 1)

    files.write_json(args.report, report, indent=2)
    t = report["test"]
    print(f"test objects: {t['objects']} ({t['by_parts']} by parts), train {report['train']['objects']}")
    for name in ("photo_match", "photo_match_with_materials", "area_only", "layout_only", "baseline_all_to_largest",
                 "photo_match_render_camera"):
        if name in t:
            print(f"  {name:28s} exact {t[name]['exact']:.3f}   area-weighted roles "
                  f"{t[name]['area_weighted_role_accuracy']:.3f}")
    print(f"  confidence: {t['confidence']}")
    print(f"  role_stats fidelity: {t['role_stats_fidelity']}")
    print(f"train tuning: {report['tuning_on_train']}")
    if "aligned" in t:
        a = t["aligned"]
        print(f"  aligned view: exact {a['exact']:.3f} (area/layout matching on the same objects "
              f"{a['area_layout_exact']:.3f}), {a['objects']} objects, median IoU {a['median_iou']:.3f}; "
              f"matching + overlap {a['matching_with_overlap']}; exact_share {a['exact_share']}; "
              f"train {a.get('tuning_on_train')}")
    if "note" in report:
        print("NOTE:", report["note"])
    print(f"wrote {args.report} in {report['seconds']} s")
    return 0


if __name__ == "__main__":
    sys.exit(main())
