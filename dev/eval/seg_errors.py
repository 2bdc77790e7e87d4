"""Per-model role errors of the shipped classifiers on a labelled source: what fails, model by model.

    .venv/bin/python -m dev.eval.seg_errors [--source kenney_furniture_kit|quaternius|sh3d]
        [--classifiers database/segmentation] [--category bed] [--worst 20] [--components]

Scores each model as make eval-seg scores the shipped variant (the context classifier, the
same-material prior, the glass rule), by area, and lists the models worst first with their
largest confusions; --components also prints every wrong component with its designer's group
and material names, to look at beside the contact sheets. Only sh3d's test split is scored.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

import numpy as np

from dev import paths
from dev.args import Parser
from dev.train import segmentation as training
from furniture_colorizer.core import roles
from furniture_colorizer.core import segmentation as seg


def predicted_roles(classifier: seg.Classifier, model: training.LabelledModel) -> np.ndarray:
    """The shipped variant's role index per component (dev/eval/segmentation.py: glass_rule_only)."""
    scores = classifier.role_scores(model.features, component_group=model.component_group)
    if model.evidence is not None:
        category_roles = roles.category(model.category).roles
        scores = seg.force_glass(scores, seg.glass_components(model.evidence, category_roles), category_roles)
    return scores.argmax(axis=1)


def model_errors(classifiers: seg.ClassifierSet, models: list) -> list:
    """One row per scored model: id, category, role accuracy by area, and its wrong components."""
    rows = []
    for m in models:
        classifier = classifiers.for_category(m.category)
        if classifier is None:
            continue
        predicted = predicted_roles(classifier, m)
        area = m.features.component_area
        names = roles.category(m.category).roles
        wrong = [(int(i), names[m.component_role[i]], names[predicted[i]], float(area[i] / area.sum()))
                 for i in np.flatnonzero(predicted != m.component_role)]
        accuracy = float(area[predicted == m.component_role].sum() / area.sum())
        rows.append({"id": m.id, "category": m.category, "role_accuracy": round(accuracy, 4),
                     "wrong": sorted(wrong, key=lambda w: -w[3])})
    return sorted(rows, key=lambda r: r["role_accuracy"])


def component_names(folder: Path) -> dict:
    """Model id -> per component 'group / material' from the library's index, for the listing."""
    index = json.loads((folder / "index.json").read_text(encoding="utf-8"))
    out = {}
    for record in index["models"]:
        groups, materials = record.get("groups", []), record.get("materials", [])
        out[record["id"]] = [
            f"{groups[c['group']] if 0 <= c.get('group', -1) < len(groups) else '-'} / "
            f"{materials[c['material']]['name'] if 0 <= c.get('material', -1) < len(materials) else '-'}"
            f" [{c.get('source', '')}]" for c in record["components"]]
    return out


def main(argv=None) -> int:
    parser = Parser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--source", default="kenney_furniture_kit",
                        choices=("sh3d", "kenney_furniture_kit", "quaternius"))
    parser.add_argument("--classifiers", type=Path, default=paths.DATABASE / "segmentation")
    parser.add_argument("--outside", type=Path, default=training.OUTSIDE)
    parser.add_argument("--category", default=None)
    parser.add_argument("--worst", type=int, default=20)
    parser.add_argument("--components", action="store_true")
    args = parser.parse_args(argv)
    classifiers = seg.ClassifierSet.load(args.classifiers)
    if args.source == "sh3d":
        folder = training.MODELS
        models = [m for m in training.load_models(folder, log=lambda *_: None) if m.split == "test"]
    else:
        folder = args.outside / args.source
        models = training.load_outside(args.source, args.outside, log=lambda *_: None)
    if args.category:
        models = [m for m in models if m.category == args.category]
    rows = model_errors(classifiers, models)
    names = component_names(folder) if args.components else {}
    mean = np.mean([r["role_accuracy"] for r in rows]) if rows else float("nan")
    print(f"{args.source}: {len(rows)} models, mean role accuracy {mean:.4f} (shipped classifiers in {args.classifiers})")
    for r in rows[:args.worst]:
        top = ", ".join(f"{t}->{p} {share:.2f}" for _, t, p, share in r["wrong"][:4])
        print(f"  {r['role_accuracy']:.3f}  {r['category']:13s} {r['id']}: {top}")
        for i, t, p, share in r["wrong"] if args.components else ():
            print(f"        #{i:<3d} {t:>10s} -> {p:<10s} {share:.3f}  {names[r['id']][i]}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
