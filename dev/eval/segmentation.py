"""Evaluate the image-guided segmentation on held-out models, per source.

    .venv/bin/python -m dev.eval.segmentation [--report reports/segmentation.json]
        [--figure reports/segmentation.svg] [--rounds 150] [--write-classifiers DIR]
        [--check-reproducible] [--limit N]

Trains on the Sweet Home 3D training models only (dev/train/segmentation.py),
once without and once with the context features, then once more with the
context features on them and the outside source quaternius (the "widened"
training), and scores, component by component and weighted by area
(dev/eval/seg_metrics.py):

  sh3d                  the held-out Sweet Home 3D catalogs (in-source)
  kenney_furniture_kit  never trained on (held_out: the cross-source test)
  quaternius            scored by the classifiers that never saw it

for the variants local, global, local+global (the paper),
local+global+context, and local+global+context+structure (the same-material
prior), beside two trivial baselines: one label for everything, and every
component its own label. The variant with_names (measured, not shipped) adds the
designer's part names (dev/eval/name_vote.py); sources.<name>.names says how circular
that measure is.

Two ground truths:
  image    the parts an image of the model shows: for Sweet Home 3D its own
           render with the most parts (database/), for the outside sources the
           groups of roles that share a designer material, as a render would
           show them. Models with one part are left out (any labelling is
           right); components whose role the parts do not show are not scored.
  roles    the part role of every component, the finest labelling
           (role_accuracy).

Reproducible: seeds are fixed, BLAS runs single-threaded, models are taken in
id order; --check-reproducible runs everything a second time and records
`reproducible` (the numbers of the two runs identical).
"""

from __future__ import annotations

import json
import sys
import time
from collections import defaultdict
from pathlib import Path

import numpy as np

from dev import files, paths
from dev.args import Parser
from dev.eval import name_vote, seg_metrics
from dev.svg_chart import grouped_bar_chart
from dev.train import segmentation as training
from furniture_colorizer.core import segmentation as seg
from furniture_colorizer.core.database import Database

BASELINES = ("one_label", "own_label")
STRUCTURE_VARIANT = "local+global+context+structure"
EVIDENCE_VARIANT = "with_evidence"  # STRUCTURE_VARIANT, the evidence vote and the glass rule
GLASS_VARIANT = "glass_rule_only"  # STRUCTURE_VARIANT and the glass rule: what classifiers without an evidence vote do
SHIPPED_VARIANT = GLASS_VARIANT  # make segmentation trains no evidence vote (dev/train/segmentation.py --evidence)
NAMES_VARIANT = "with_names"  # GLASS_VARIANT and the designer's part names (dev/eval/name_vote.py): measured, not shipped
VARIANTS = tuple(seg.VARIANTS) + (STRUCTURE_VARIANT, EVIDENCE_VARIANT, GLASS_VARIANT, NAMES_VARIANT)
HELD_OUT = "kenney_furniture_kit"
OUTSIDE_SOURCES = ("quaternius", "kenney_furniture_kit")  # never trained on by the shipped classifiers
SOURCE_KEYS = {"local": "local", "global": "global", "local+global": "local+global",
               "local+global+context": "local+global+context", STRUCTURE_VARIANT: STRUCTURE_VARIANT,
               EVIDENCE_VARIANT: "with_evidence", GLASS_VARIANT: GLASS_VARIANT, NAMES_VARIANT: NAMES_VARIANT,
               "one_label": "one_label",
               "own_label": "components"}
# Keys of the report another module writes (dev/eval/orientation...): carried over from the report on disk.
OWN_KEYS = ("differences",)


def richest_render_parts(database: Database) -> dict:
    """Model id -> the parts (tuples of roles) of its render image object with the most parts."""
    best = {}
    for o in sorted(database.image_objects.values(), key=lambda o: o.id):
        model = o.origin.get("model") if o.source == "render" else None
        if model and len(o.parts) > len(best.get(model, ())):
            best[model] = tuple(tuple(p.roles) for p in o.parts)
    return best


def material_parts(model) -> tuple:
    """The parts a render shows: roles joined where one designer material covers both (union-find)."""
    category_roles = seg.roles.category(model.category).roles
    present = sorted({int(r) for r in model.component_role})
    parent = {r: r for r in present}

    def find(r):
        while parent[r] != r:
            r = parent[r]
        return r

    by_material = defaultdict(set)
    for r, g in zip(model.component_role, model.component_group):
        by_material[int(g)].add(int(r))
    for members in by_material.values():
        members = sorted(members)
        for r in members[1:]:
            parent[find(r)] = find(members[0])
    groups = defaultdict(list)
    for r in present:
        groups[find(r)].append(category_roles[r])
    return tuple(tuple(g) for _, g in sorted(groups.items()))


def image_truth(model, parts):
    """(truth part per component, area scored), or None where the parts are fewer than two."""
    if len(parts) < 2:
        return None
    category_roles = seg.roles.category(model.category).roles
    part_of_role = {category_roles.index(r): j for j, p in enumerate(parts) for r in p}
    truth = np.array([part_of_role.get(int(r), -1) for r in model.component_role])
    area = np.where(truth >= 0, model.features.component_area, 0.0)
    return (truth, area) if area.sum() > 0 else None


def variant_scores(classifiers: dict, model, parts=None) -> dict:
    """Variant -> (C, roles) scores for one model (`parts`: the image's, for the glass rule of segment())."""
    plain, context = classifiers["plain"], classifiers["context"]
    local, glob = plain.parts(model.features)
    shipped = context.role_scores(model.features, component_group=model.component_group)
    with_evidence = glass_only = with_names = shipped
    if model.evidence is not None:  # as segment() scores it: the evidence vote, transparent material glass
        category_roles = seg.roles.category(model.category).roles
        glass = seg.glass_components(model.evidence, category_roles, parts)
        with_evidence = seg.force_glass(
            context.role_scores(model.features, component_group=model.component_group,
                                evidence_rows=model.evidence_rows), glass, category_roles)
        glass_only = seg.force_glass(shipped, glass, category_roles)
        # The part names first, then the glass rule: a transparent pane is glass whatever its group says.
        with_names = seg.force_glass(name_vote.vote(shipped, name_vote.named_roles(model)), glass, category_roles)
    return {
        "local": local,
        "global": glob,
        "local+global": seg.combine(local, glob, "local+global", plain.lam),
        "local+global+context": context.role_scores(model.features, structure=0.0),
        STRUCTURE_VARIANT: shipped,
        EVIDENCE_VARIANT: with_evidence,
        GLASS_VARIANT: glass_only,
        NAMES_VARIANT: with_names,
    }


def pick(classifiers_by_key: dict, category: str) -> dict | None:
    chosen = {}
    for key, (classifiers, assignment) in classifiers_by_key.items():
        entry = assignment.get(category)
        if entry is None:
            return None
        chosen[key] = classifiers[entry[0]]
    return chosen


def evaluate(models, classifier_sets: dict, parts_of) -> dict:
    """rows[truth][category][variant] -> list of per-model errors; `parts_of(model)` gives the image's parts.

    Also rows["confusion"][true role][predicted role] -> area (the shipped variant, by role)
    and rows["glass"] -> [area of transparent-material components in categories with glass, of it labelled glass]
    (the glass rule is in both evidence variants)
    """
    rows = {"image": defaultdict(lambda: defaultdict(list)), "roles": defaultdict(lambda: defaultdict(list)),
            "confusion": defaultdict(lambda: defaultdict(float)), "glass": [0.0, 0.0], "names": [0.0, 0.0, 0.0]}
    for m in models:
        chosen = pick(classifier_sets, m.category)
        if chosen is None:
            continue  # no classifier: reported by the training plan, nothing to score
        scores = variant_scores(chosen, m)
        category_roles = seg.roles.category(m.category).roles
        n = m.features.n_components
        area = m.features.component_area
        predictions = {v: s.argmax(axis=1) for v, s in scores.items()}
        predictions.update(one_label=np.zeros(n, int), own_label=np.arange(n))
        for variant, predicted in predictions.items():
            rows["roles"][m.category][variant].append(
                seg_metrics.segmentation_errors(m.component_role, predicted, area))
        fired, agreeing = name_vote.agreement(name_vote.named_roles(m), m.component_role, area)
        rows["names"] = [rows["names"][0] + fired / area.sum(), rows["names"][1] + agreeing / area.sum(),
                         rows["names"][2] + 1]
        for truth_role, predicted, a in zip(m.component_role, predictions[SHIPPED_VARIANT], area):
            rows["confusion"][category_roles[truth_role]][category_roles[predicted]] += float(a)
        if m.evidence is not None and "glass" in category_roles:
            marked = m.evidence.transparent
            rows["glass"][0] += float(area[marked].sum())
            rows["glass"][1] += float(area[marked & (predictions[SHIPPED_VARIANT] ==
                                                     category_roles.index("glass"))].sum())
        parts = parts_of(m)
        truth = image_truth(m, parts)
        if truth is None:
            continue
        part_truth, part_area = truth
        scores = variant_scores(chosen, m, parts)
        predictions = {v: seg.part_scores(s, category_roles, parts).argmax(axis=1) for v, s in scores.items()}
        predictions.update(one_label=np.zeros(n, int), own_label=np.arange(n) + len(parts))
        for variant, predicted in predictions.items():
            rows["image"][m.category][variant].append(seg_metrics.segmentation_errors(part_truth, predicted, part_area))
    return rows


def summarise(rows: dict) -> dict:
    per_category, everything = {}, defaultdict(list)
    for category, by_variant in sorted(rows.items()):
        per_category[category] = {v: _rounded(seg_metrics.mean_errors(r)) for v, r in by_variant.items()}
        per_category[category]["test_models"] = len(next(iter(by_variant.values())))
        for v, r in by_variant.items():
            everything[v].extend(r)
    overall = {v: _rounded(seg_metrics.mean_errors(r)) for v, r in everything.items()}
    return {"overall": overall, "per_category": per_category,
            "test_models": len(everything.get("local", []))}


def source_block(rows: dict, held_out: bool) -> dict:
    """sources.<name>: per variant the image-protocol metrics plus role_accuracy (and the role-level metrics)."""
    image, by_role = summarise(rows["image"]), summarise(rows["roles"])
    block = {"held_out": held_out, "test_models": by_role["test_models"], "image_models": image["test_models"]}
    for variant, key in SOURCE_KEYS.items():
        entry = dict(image["overall"].get(variant, {}))
        if variant in by_role["overall"]:
            entry["role_accuracy"] = by_role["overall"][variant]["accuracy"]
            entry["roles"] = by_role["overall"][variant]
        block[key] = entry
    block["per_category_role_accuracy"] = {c: v["local+global+context"]["accuracy"]
                                           for c, v in by_role["per_category"].items()}
    block["structure"] = {"on": block[STRUCTURE_VARIANT], "off": block["local+global+context"]}
    block["without_evidence"] = block[STRUCTURE_VARIANT]
    block["models_with_evidence"] = rows.get("models_with_evidence")
    marked, found = rows["glass"]
    block["glass"] = {"transparent_area": round(marked, 4), "found_share": round(found / marked, 4) if marked else None}
    fired, agreeing, n_models = rows["names"]
    # How circular with_names is: the mean share of a model's area its part names vote on, and of it the share
    # labelled with the named role already (labels made from the same names agree by construction).
    block["names"] = {"fired_area_share": round(fired / n_models, 4) if n_models else None,
                      "agreement": round(agreeing / fired, 4) if fired else None}
    return block


def by_category(rows: dict) -> dict:
    """Per category: models, accuracy and role accuracy with and without the evidence, and the one-label baseline."""
    image, by_role = summarise(rows["image"])["per_category"], summarise(rows["roles"])["per_category"]
    out = {}
    for category, role_block in by_role.items():
        image_block = image.get(category, {})
        entry = {"models": role_block["test_models"], "image_models": image_block.get("test_models", 0)}
        for key, variant in (("with_evidence", EVIDENCE_VARIANT), ("without_evidence", STRUCTURE_VARIANT),
                             (GLASS_VARIANT, GLASS_VARIANT), (NAMES_VARIANT, NAMES_VARIANT), ("one_label", "one_label")):
            entry[key] = {"accuracy": image_block.get(variant, {}).get("accuracy"),
                          "role_accuracy": role_block[variant]["accuracy"]}
        out[category] = entry
    return out


def confusion(rows: dict) -> dict:
    """True role -> predicted role -> share of the true role's area (the shipped variant)."""
    out = {}
    for truth, predicted in sorted(rows["confusion"].items()):
        total = sum(predicted.values())
        if total > 0:
            out[truth] = {p: round(a / total, 4) for p, a in sorted(predicted.items(), key=lambda kv: -kv[1])
                          if a / total >= 0.0005}
    return out


TABLE_WORD = "table"  # the categories the tables target is about: every *table* category


def tables(rows: dict) -> dict:
    """The table categories pooled (mean over models, as the sources): role accuracy of each variant, and the
    shipped one's margin over the one-label baseline."""
    found = {v: [r for c, by in rows["roles"].items() if TABLE_WORD in c for r in by.get(v, [])]
             for v in (EVIDENCE_VARIANT, STRUCTURE_VARIANT, GLASS_VARIANT, NAMES_VARIANT, "one_label")}
    if not found["one_label"]:
        return {"models": 0}
    acc = {v: round(seg_metrics.mean_errors(r)["accuracy"], 4) for v, r in found.items()}
    return {"models": len(found["one_label"]), "with_evidence": acc[EVIDENCE_VARIANT],
            "without_evidence": acc[STRUCTURE_VARIANT], GLASS_VARIANT: acc[GLASS_VARIANT],
            NAMES_VARIANT: acc[NAMES_VARIANT], "one_label": acc["one_label"],
            "margin": round(acc[SHIPPED_VARIANT] - acc["one_label"], 4)}


TARGETS = {"held_out_role_accuracy": 0.90, "tables_over_one_label": 0.20, "in_source_accuracy": 0.95,
           "glass_found": 0.90}


def targets(sources: dict) -> dict:
    """The issue's targets for the shipped variant, each with its figure from this run and whether it is met."""
    out = {}
    for name, block in sources.items():
        value = block[SHIPPED_VARIANT].get("role_accuracy" if block["held_out"] else "accuracy")
        if value is not None and block["held_out"]:
            out[f"{name}.role_accuracy"] = _target(value, TARGETS["held_out_role_accuracy"])
        elif value is not None:
            out[f"{name}.accuracy"] = _target(value, TARGETS["in_source_accuracy"])
        t = block["tables"]
        if t.get("models"):
            out[f"{name}.tables_over_one_label"] = _target(t["margin"], TARGETS["tables_over_one_label"])
        if block["glass"]["found_share"] is not None:
            out[f"{name}.glass_found"] = _target(block["glass"]["found_share"], TARGETS["glass_found"])
    return out


def _target(value, goal) -> dict:
    return {"value": value, "target": goal, "met": bool(value >= goal)}


def _rounded(d: dict) -> dict:
    return {k: round(v, 4) for k, v in d.items()}


def run(args, log=print) -> dict:
    """One whole evaluation: the report (without timings)."""
    models = training.load_models(args.models, log=log)
    outside = {s: training.load_outside(s, log=log) for s in OUTSIDE_SOURCES}
    if args.limit:
        models = models[::max(1, len(models) // args.limit)]
        outside = {s: m[::max(1, len(m) // args.limit)] for s, m in outside.items()}
    sets, meta = {}, {}
    for key, context in (("plain", False), ("context", True)):
        log(f"training {'with' if context else 'without'} context features")
        classifiers, assignment, meta[key] = training.train_all(models, context, args.rounds, not args.no_tune, log)
        sets[key] = (classifiers, assignment)
    log("training with context features on Sweet Home 3D and " + ", ".join(training.EXTRA_TRAINING))
    widened_models = models + [m for s in training.EXTRA_TRAINING for m in training.as_training(outside[s])]
    widened = training.train_all(widened_models, True, args.rounds, False, log,
                                 lam=meta["context"]["lambda"], structure=meta["context"]["structure"],
                                 evidence_weight=meta["context"]["evidence_weight"])
    widened_sets = {"plain": sets["plain"], "context": widened[:2]}
    ship = widened if args.ship == "widened" else (*sets["context"], meta["context"])
    if args.write_classifiers:
        seg.save_classifiers(args.write_classifiers, ship[0], ship[1], ship[2])

    test = [m for m in models if m.split == "test"]
    render_parts = richest_render_parts(Database.load(args.database))
    rows = evaluate(test, sets, lambda m: render_parts.get(m.id, ()))
    image, by_role = summarise(rows["image"]), summarise(rows["roles"])
    source_rows = {"sh3d": (rows, test)}
    for s in OUTSIDE_SOURCES:
        source_rows[s] = (evaluate(outside[s], sets, material_parts), outside[s])
    sources, categories = {}, {}
    for s, (found, group) in source_rows.items():
        found["models_with_evidence"] = sum(m.evidence is not None for m in group)
        sources[s] = source_block(found, s in OUTSIDE_SOURCES)  # the outside sources are never trained on
        sources[s]["trained_on"] = s == "sh3d"
        sources[s]["tables"] = tables(found)
        sources[s]["confusion"] = confusion(found)
        categories[s] = by_category(found)
    # Widened training: the held-out source scored by classifiers that also saw quaternius.
    widening = {}
    for name, group in (("sh3d", test), (HELD_OUT, outside[HELD_OUT])):
        parts_of = (lambda m: render_parts.get(m.id, ())) if name == "sh3d" else material_parts
        with_extra = source_block(evaluate(group, widened_sets, parts_of), name == HELD_OUT)
        widening[name] = {
            "sh3d_only": _brief(sources[name]), "sh3d+" + "+".join(training.EXTRA_TRAINING): _brief(with_extra)}
    # Armchairs: their own training models only (as shipped: not in training.POOLED), against pooled with the chairs.
    pooled = training.train_all(models, True, args.rounds, False, lambda *_: None, lam=meta["context"]["lambda"],
                                structure=meta["context"]["structure"], pooled=("armchair",), only=("family-chair",),
                                evidence_weight=meta["context"]["evidence_weight"])
    armchair = {}
    for name, group in (("sh3d", test), (HELD_OUT, outside[HELD_OUT])):
        chairs = [m for m in group if m.category == "armchair"]
        parts_of = (lambda m: render_parts.get(m.id, ())) if name == "sh3d" else material_parts
        armchair[name] = {"models": len(chairs)}
        for label, chosen in (("own_models_only", sets), ("pooled_with_chairs", {"plain": sets["plain"], "context": pooled[:2]})):
            r = evaluate(chairs, chosen, parts_of)
            block = {}
            for truth, key in (("image", "accuracy"), ("roles", "role_accuracy")):
                found = r[truth].get("armchair", {}).get(STRUCTURE_VARIANT)
                block[key] = round(seg_metrics.mean_errors(found)["accuracy"], 4) if found else None
            armchair[name][label] = block
    skipped = sorted({m.category for m in test} - set(by_role["per_category"]))
    return {
        **image,
        "ground_truth": "parts of each test model's own render with the most parts (models with 2+ parts)",
        "roles": by_role,
        "sources": sources,
        "by_category": categories,
        "confusion": {s: b["confusion"] for s, b in sources.items()},
        "targets": targets(sources),
        "evidence_weight": meta["context"]["evidence_weight"],
        "evidence_curve": meta["context"]["evidence_curve"],
        "evidence_curve_one_weight": meta["context"]["evidence_curve_one_weight"],
        "widened_training": widening,
        "armchair": armchair,
        "shipped_training": args.ship,
        "shipped_variant": SHIPPED_VARIANT,
        "categories_without_classifier": skipped,
        "assignment": {c: note for c, (_, note) in sorted(sets["plain"][1].items())},
        "lambda": {k: meta[k]["lambda"] for k in meta},
        "lambda_curve": {k: meta[k]["lambda_curve"] for k in meta},
        "structure_weight": meta["context"]["structure"],
        "structure_curve": meta["context"]["structure_curve"],
        "rounds": args.rounds,
        "train_models": meta["plain"]["train_models"],
        "outside_models": {s: len(m) for s, m in outside.items()},
    }


PSB_REPORT = paths.REPORTS / "psb.json"  # written by dev/eval/psb.py (per-face labelling of single pieces)


def psb_block(path: Path = PSB_REPORT, log=print) -> dict | None:
    """psb.{chair,table}.accuracy copied from the PSB report, or None (and a log line) where it has none.

    `<category>.accuracy` is read where the report has it; otherwise the
    per-face accuracy by area of its graph cut (categories.<Category>.accuracy_by_area.graph_cut),
    the number that report scores the method by. `source` names which was read.
    """
    try:
        report = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, ValueError) as exc:
        log(f"psb: no accuracies copied, {path} could not be read ({exc})")
        return None
    block = {}
    for category in ("chair", "table"):
        direct = report.get(category, {}).get("accuracy") if isinstance(report.get(category), dict) else None
        if isinstance(direct, (int, float)):
            block[category] = {"accuracy": round(float(direct), 4), "source": f"{path.name}: {category}.accuracy"}
            continue
        by_area = report.get("categories", {}).get(category.capitalize(), {}).get("accuracy_by_area", {})
        if isinstance(by_area.get("graph_cut"), (int, float)):
            block[category] = {"accuracy": round(float(by_area["graph_cut"]), 4),
                               "source": f"{path.name}: categories.{category.capitalize()}.accuracy_by_area.graph_cut"}
        else:
            log(f"psb: {path} has no accuracy for {category}; psb.{category} left out")
    return block or None


def foreign_keys(path: Path, report: dict) -> dict:
    """The top-level keys of the report on disk that this module does not write (another module's measure)."""
    try:
        old = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return {}
    return {k: v for k, v in old.items() if k not in report and k not in OWN_KEYS} if isinstance(old, dict) else {}


def _brief(block: dict) -> dict:
    shipped = block[STRUCTURE_VARIANT]
    return {k: shipped.get(k) for k in ("accuracy", "role_accuracy", "one_minus_precision", "one_minus_rand_index")}


def main(argv=None) -> int:
    parser = Parser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--models", type=Path, default=training.MODELS)
    parser.add_argument("--database", type=Path, default=paths.DATABASE)
    parser.add_argument("--report", type=Path, default=paths.REPORTS / "segmentation.json")
    parser.add_argument("--figure", type=Path, default=paths.REPORTS / "segmentation.svg")
    parser.add_argument("--rounds", type=int, default=training.ROUNDS)
    parser.add_argument("--write-classifiers", type=Path, default=None,
                        help="also save the shipped classifiers (what make segmentation ships) here")
    parser.add_argument("--ship", choices=("widened", "sh3d"), default="sh3d",
                        help="which training --write-classifiers saves")
    parser.add_argument("--no-tune", action="store_true")
    parser.add_argument("--limit", type=int, default=0, help="a small run: about N models per source")
    parser.add_argument("--check-reproducible", action="store_true",
                        help="run everything twice and record whether the numbers are identical")
    args = parser.parse_args(argv)
    t0 = time.perf_counter()
    with training.single_threaded():
        report = run(args)
        t_first = time.perf_counter() - t0
        if args.check_reproducible:
            print("second run, for the reproducibility check")
            second = run(args, log=lambda *_: None)
            report["reproducible"] = second == report
            if not report["reproducible"]:
                report["differences"] = _differences(report, second)
        else:
            report["reproducible"] = None
    report["seconds"] = {"one_run": round(t_first, 1), "total": round(time.perf_counter() - t0, 1)}
    report["command"] = "make eval-seg"
    psb = psb_block()
    if psb:
        report["psb"] = psb
    files.write_json(args.report, {**foreign_keys(args.report, report), **report})
    variants = [v for v in VARIANTS if v not in (GLASS_VARIANT, NAMES_VARIANT)] + list(BASELINES)  # at most 8 colours
    metric_names = {"one_minus_precision": "1-precision", "one_minus_rand_index": "1-RI", "gce": "GCE", "lce": "LCE"}
    grouped_bar_chart(args.figure, f"Segmentation of {report['test_models']} held-out models (image-guided, lower is better)",
                      list(metric_names.values()),
                      {v: [report["overall"][v][k] for k in metric_names] for v in variants
                       if v in report["overall"]}, width=880)
    for name, block in report["sources"].items():
        print(f"{name}{' (held out)' if block['held_out'] else ''}: {block['test_models']} models, "
              f"{block['image_models']} with 2+ parts")
        for v, key in SOURCE_KEYS.items():
            r = block[key]
            if "accuracy" in r:
                print(f"  {key:32s} acc {r['accuracy']:.3f}  roles {r.get('role_accuracy', 0):.3f}  "
                      f"1-P {r['one_minus_precision']:.3f}  1-RI {r['one_minus_rand_index']:.3f}  "
                      f"GCE {r['gce']:.3f}  LCE {r['lce']:.3f}")
    print(f"widened training: {report['widened_training']}")
    print(f"reproducible: {report['reproducible']}; wrote {args.report} and {args.figure} in "
          f"{time.perf_counter() - t0:.0f} s")
    return 0


def _differences(a, b, prefix="") -> list:
    if isinstance(a, dict) and isinstance(b, dict):
        out = []
        for k in sorted(set(a) | set(b)):
            out += _differences(a.get(k), b.get(k), f"{prefix}{k}.")
        return out[:20]
    return [] if a == b else [f"{prefix.rstrip('.')}: {a} vs {b}"]


if __name__ == "__main__":
    sys.exit(main())
