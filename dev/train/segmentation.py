"""Train the segmentation classifiers on the labelled model library's training split.

    .venv/bin/python -m dev.train.segmentation [--models .cache/fcol-database/models]
        [--out database/segmentation] [--rounds 150] [--context on|off] [--no-tune] [--pooling]

Per category, a local (per-face) and a global (per-component) JointBoost
classifier over the category's part roles. A category with fewer than
MIN_MODELS training models shares the classifier of its family (the
categories with the same role vocabulary, trained together); with no family
to lean on it is trained on what it has; the categories of POOLED share their
family's too, where cross-validation found that better than their own models
(`--pooling` measures it). lambda of the vote is tuned on the
training models by cross-validation over models, as the paper tuned it.
Test models are never seen here.
"""

from __future__ import annotations

import functools
import json
import sys
import time
from collections import defaultdict
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np

from dev import paths
from dev.args import Parser
from furniture_colorizer.core import evidence as model_evidence
from furniture_colorizer.core import roles
from furniture_colorizer.core import segmentation as seg
from furniture_colorizer.core.jointboost import JointBoost

MODELS = paths.MODELS
OUTSIDE = paths.DATABASE_CACHE / "outside"  # dev/build/outside_models.py
# The outside source trained on beside Sweet Home 3D; the other (kenney_furniture_kit) is never trained on.
EXTRA_TRAINING = ("quaternius",)  # measured beside Sweet Home 3D alone (make eval-seg: widened_training)
FEATURE_CACHE = paths.DATABASE_CACHE / "features"
MIN_MODELS = 3
TRAIN_FACES_PER_MODEL = 200
LAMBDA_GRID = (0.0, 0.1, 0.2, 0.3, 0.4, 0.6, 0.8, 1.0, 1.5, 2.0, 3.0)
FOLDS = 3
ROUNDS = 150
EVIDENCE_GRID = (0.0, 0.1, 0.25, 0.5, 1.0, 1.5, 2.0, 3.0)  # weights of the evidence classifier's vote, tuned like lambda
# Each classifier takes the evidence vote only where it gains this much out of fold on its own training models:
# one weight for all (1.0, +0.016 out of fold) lost role accuracy on every test source, with curtains, chairs
# and beds falling while sofas and wardrobes rose.
EVIDENCE_MIN_GAIN = 0.01


@dataclass
class LabelledModel:
    id: str
    category: str
    split: str
    component_role: np.ndarray
    features: seg.MeshFeatures
    component_group: np.ndarray | None = None  # the designer's material of each component
    source: str = "sh3d"
    # What the file's materials say of each component (core/evidence.component_features); None: nothing.
    evidence_rows: np.ndarray | None = None
    evidence: model_evidence.ComponentEvidence | None = None


def component_materials(arrays, features: seg.MeshFeatures) -> np.ndarray:
    """Each component's designer material: the one with most of its area."""
    tri_material = arrays["tri_material"].astype(np.int64)
    n = features.n_components
    corners = arrays["vertices"].astype(np.float64)[arrays["triangles"]]
    area = 0.5 * np.linalg.norm(np.cross(corners[:, 1] - corners[:, 0], corners[:, 2] - corners[:, 0]), axis=1)
    table = np.zeros((n, int(tri_material.max()) + 1))
    np.add.at(table, (features.tri_component, tri_material), area + 1e-12)
    return table.argmax(axis=1)


def library_models(folder: Path, what: str, log=print):
    """(record, arrays) of each model of a built library, in id order, logging progress as `what`."""
    index_path = folder / "index.json"
    if not index_path.is_file():
        raise SystemExit(f"no model library at {folder}: run `make models` (or `make database`) first")
    records = sorted(json.loads(index_path.read_text(encoding="utf-8"))["models"], key=lambda r: r["id"])
    t0 = time.perf_counter()
    for k, record in enumerate(records, 1):
        with np.load(folder / f"{record['id']}.npz", allow_pickle=False) as a:
            yield record, a
        if k % 50 == 0:
            log(f"  {what} {k}/{len(records)} ({time.perf_counter() - t0:.0f} s)")


@functools.lru_cache(maxsize=None)
def texture_fields(path: str) -> dict:
    """The MaterialEvidence fields of a texture file (its kind and mean colour), {} where it does not load."""
    from furniture_colorizer.bridge import images
    from furniture_colorizer.core.errors import PaletteError

    try:
        return model_evidence.texture_evidence(images.read_pixels(path))
    except PaletteError:
        return {}


def record_evidence(record: dict, arrays, texture_root: Path | None) -> model_evidence.ModelEvidence:
    """What a library model's file says of its materials, from the library's record of them.

    The record keeps each material as its file gave it (the MTL's or the importer's name, Kd, opacity and
    colour texture), and the model its material and group per triangle; the texture's pixels are read from
    `texture_root` (the Sweet Home 3D catalogs), as fcol_segment reads them.
    """
    materials = []
    for m in record.get("materials", []):
        texture, found = m.get("texture"), {}
        if texture and m.get("texture_found") and texture_root is not None:
            found = texture_fields(str(texture_root / texture))
        color = tuple(float(c) for c in m["kd"]) if m.get("kd") is not None else None
        materials.append(model_evidence.MaterialEvidence(m["name"], opacity=float(m.get("opacity", 1.0)),
                                                         color=color, texture=texture, **found))
    groups = tuple(record.get("groups", ()))
    tri_group = arrays["tri_group"].astype(np.int64) if "tri_group" in arrays.files and groups else None
    return model_evidence.ModelEvidence(tuple(materials), arrays["tri_material"].astype(np.int64), groups, tri_group)


def load_models(folder: Path = MODELS, cache_folder: Path = FEATURE_CACHE, log=print,
                source: str = "sh3d", texture_root: Path | None = paths.SH3D) -> list[LabelledModel]:
    cache = seg.FeatureCache(cache_folder, capacity=1)
    out = []
    for record, a in library_models(folder, "features", log):
        features = cache.get(a["vertices"], a["triangles"], a["tri_component"])
        found = record_evidence(record, a, texture_root)
        rows = per_component = None
        if found.says_something:
            per_component = model_evidence.component_evidence(found, features.tri_component, features.n_components)
            rows = model_evidence.component_features(per_component, features.component_area)
        out.append(LabelledModel(record["id"], record["category"], record["split"],
                                 a["component_role"].astype(np.int64), features,
                                 component_materials(a, features), source, rows, per_component))
    return out


def load_outside(source: str, folder: Path = OUTSIDE, log=print) -> list[LabelledModel]:
    """The models of an outside source (split "outside"); build them with `python -m dev.build.outside_models`."""
    return load_models(folder / source, log=log, source=source, texture_root=None)


def as_training(models: list[LabelledModel]) -> list[LabelledModel]:
    return [replace(m, split="train") for m in models]


def training_rows(models: list[LabelledModel], context: bool, seed: int = 0):
    """Local rows (X, y, w) and global rows (X, y, w); every model weighs the same in total."""
    rng = np.random.default_rng(seed)
    lx, ly, lw, gx, gy, gw = [], [], [], [], [], []
    for m in models:
        f = m.features
        total = f.component_area.sum()
        x = seg.local_inputs(f, context)
        rows = np.arange(len(x))
        if len(rows) > TRAIN_FACES_PER_MODEL:
            rows = np.sort(rng.choice(rows, TRAIN_FACES_PER_MODEL, replace=False))
        weights = f.sample.weights[rows]
        lx.append(x[rows])
        ly.append(m.component_role[f.sample.component[rows]])
        lw.append(weights / weights.sum())
        keep = f.component_area > 0
        gx.append(seg.global_inputs(f, context)[keep])
        gy.append(m.component_role[keep])
        gw.append(f.component_area[keep] / total)
    cat = np.concatenate
    return (cat(lx), cat(ly), cat(lw)), (cat(gx), cat(gy), cat(gw))


def evidence_training_rows(models: list[LabelledModel], context: bool):
    """(X, y, w) of the components whose material says something; every model weighs the same. None: none."""
    x, y, w = [], [], []
    for m in models:
        if m.evidence_rows is None:
            continue
        area = m.features.component_area
        keep = (m.evidence_rows[:, 0] > 0) & (area > 0)
        if not keep.any():
            continue
        x.append(seg.evidence_inputs(m.features, context, m.evidence_rows)[keep])
        y.append(m.component_role[keep])
        w.append(area[keep] / area.sum())
    return (np.concatenate(x), np.concatenate(y), np.concatenate(w)) if x else None


def train(name: str, category_roles: tuple, models: list, context: bool, rounds: int, lam: float,
          evidence: bool = False) -> seg.Classifier:
    """`evidence`: also the evidence classifier (core/segmentation.Classifier.evidence), where any model has it."""
    (lx, ly, lw), (gx, gy, gw) = training_rows(models, context)
    n = len(category_roles)
    local = JointBoost.fit(lx, ly, n, sample_weight=lw, rounds=rounds)
    glob = JointBoost.fit(gx, gy, n, sample_weight=gw, rounds=rounds)
    evidence_clf = None
    rows = evidence_training_rows(models, context) if evidence else None
    if rows is not None:
        ex, ey, ew = rows
        evidence_clf = JointBoost.fit(ex, ey, n, sample_weight=ew, rounds=rounds)
    return seg.Classifier(name, category_roles, local, glob, lam, context, evidence=evidence_clf)


# Categories that share their family's classifier (the categories with the same roles, trained together)
# although they have MIN_MODELS of their own, chosen by cross-validation on the training models only
# (`--pooling`, pooling_gains): out of fold, with the shipped lambda and the context features, each category's
# own models scored by a classifier trained on its own models against one trained on its whole family's, over
# three assignments of the models to the folds, and pooled where that gains POOLING_MIN_GAIN:
#   coffee_table 0.776 -> 0.813, wardrobe 0.935 -> 0.985, bookcase 0.752 -> 0.862; kept on their own:
#   chair 0.788 (0.792 pooled), armchair 0.861 (0.834), dining_table 0.822 (0.823), desk 0.779 (0.766),
#   cabinet 0.870 (0.869).
# One assignment alone is too noisy to choose by: the armchairs' gain was -0.08, +0.01 and +0.07 over three.
# Why it can generalise: the votes lean on the context features (where a part sits in the object's box), and
# a few models (3 wardrobes, 6 coffee tables, 8 bookcases) fix those thresholds to how these few are built.
POOLING_MIN_GAIN = 0.01
POOLING_FOLD_SEEDS = (0, 1, 2)
POOLED = ("coffee_table", "wardrobe", "bookcase")


def plan(models: list[LabelledModel], pooled=None) -> tuple[dict, dict]:
    """(classifier name -> categories it is trained on, category -> (classifier name, note)).

    `pooled`: the categories that share their family's classifier however many models they have (POOLED).
    """
    pooled = POOLED if pooled is None else pooled
    count = defaultdict(int)
    for m in models:
        count[m.category] += 1
    families = defaultdict(list)
    for c in roles.FURNITURE:
        families[roles.category(c).roles].append(c)
    groups, assignment = {}, {}
    for c in roles.FURNITURE:
        family = families[roles.category(c).roles]
        family_count = sum(count[f] for f in family)
        if c in pooled and count[c] and len([f for f in family if count[f]]) > 1:
            name = f"family-{family[0]}"
            groups[name] = family
            assignment[c] = (name, f"its {count[c]} models share the classifier of {', '.join(family)} "
                             f"({family_count} models), chosen by cross-validation")
        elif count[c] >= MIN_MODELS or (count[c] and (len(family) == 1 or family_count < MIN_MODELS)):
            groups[c] = [c]
            assignment[c] = (c, f"trained on its {count[c]} models")
        elif family_count >= MIN_MODELS:
            name = f"family-{family[0]}"
            groups[name] = family
            assignment[c] = (name, f"only {count[c]} training models: shares the classifier of "
                             f"{', '.join(family)} ({family_count} models)")
    return groups, assignment


def out_of_fold_parts(models: list[LabelledModel], category_roles: tuple, context: bool, rounds: int,
                      fold_seed: int = 0):
    """Per model, (local vote, global probability, evidence vote) from classifiers that never saw it
    (the evidence vote only with the context features, as the shipped classifiers have it).

    `fold_seed` 0: folds by id order; another: the models shuffled by it first (another assignment to folds).
    """
    order = sorted(range(len(models)), key=lambda i: models[i].id)
    if fold_seed:
        order = [order[i] for i in np.random.default_rng(fold_seed).permutation(len(order))]
    folds = [order[k::FOLDS] for k in range(FOLDS)] if len(models) >= FOLDS else [[i] for i in order]
    out = {}
    for held in folds:
        rest = [models[i] for i in order if i not in held]
        if not rest:
            continue
        clf = train("fold", category_roles, rest, context, rounds, seg.DEFAULT_LAMBDA, evidence=context)
        for i in held:
            m = models[i]
            out[m.id] = (*clf.parts(m.features), clf.evidence_vote(m.features, m.evidence_rows))
    return out


def pooling_gains(models: list[LabelledModel], rounds: int, lam: float, log=print,
                  fold_seeds: tuple = POOLING_FOLD_SEEDS) -> dict:
    """Category -> (its own, pooled) mean out-of-fold role accuracy of its training models, over the fold
    assignments of `fold_seeds`, for each category with MIN_MODELS of them whose family has other trained
    categories (the evidence for POOLED)."""
    train_models = [m for m in models if m.split == "train"]
    count = defaultdict(int)
    for m in train_models:
        count[m.category] += 1
    out = {}
    for c in roles.FURNITURE:
        category_roles = roles.category(c).roles
        family = [k for k in roles.FURNITURE if roles.category(k).roles == category_roles and count[k]]
        if count[c] < MIN_MODELS or len(family) < 2:
            continue
        own = [m for m in train_models if m.category == c]
        scores = []
        for members in (own, [m for m in train_models if m.category in family]):
            found = []
            for seed in fold_seeds:
                parts = out_of_fold_parts(members, category_roles, True, rounds, seed)
                found += [shipped_accuracy(parts[m.id], m, lam) for m in own if m.id in parts]
            scores.append(float(np.mean(found)))
        out[c] = (*scores, tuple(k for k in family if k != c))
        log(f"  {c}: own {scores[0]:.4f}, with {', '.join(out[c][2])} {scores[1]:.4f}")
    return out


def shipped_lambda(folder: Path) -> float:
    """The lambda the classifiers in `folder` were trained with (tuned by cross-validation), else the default."""
    index = folder / seg.INDEX
    return float(json.loads(index.read_text(encoding="utf-8")).get("lambda", seg.DEFAULT_LAMBDA)) \
        if index.is_file() else seg.DEFAULT_LAMBDA


def shipped_accuracy(parts: tuple, m: LabelledModel, lam: float) -> float:
    """Area role accuracy of out-of-fold (local, global, _) parts as shipped: the vote, glass forced by material."""
    local, glob, _ = parts
    scores = local + lam * glob
    if m.evidence is not None:
        category_roles = roles.category(m.category).roles
        scores = seg.force_glass(scores, seg.glass_components(m.evidence, category_roles), category_roles)
    return area_accuracy(scores, m.component_role, m.features.component_area)


def area_accuracy(scores: np.ndarray, truth: np.ndarray, area: np.ndarray) -> float:
    return float(area[scores.argmax(axis=1) == truth].sum() / area.sum())


def tune_lambda(models_by_group: dict, context: bool, rounds: int, log=print) -> tuple[float, dict, dict]:
    """(lambda, curve, out-of-fold parts): the lambda of the grid with the best mean out-of-fold area accuracy."""
    curve = defaultdict(list)
    oof = {}
    for name, (category_roles, models) in models_by_group.items():
        parts = out_of_fold_parts(models, category_roles, context, rounds)
        # A pooled classifier (armchair, learning from chairs too) is scored on its own category's models.
        scored = models if name.startswith("family-") else [m for m in models if m.category == name]
        oof.update({m.id: parts[m.id] for m in scored if m.id in parts})
        for m in scored:
            if m.id not in parts:
                continue
            local, glob, _ = parts[m.id]
            for lam in LAMBDA_GRID:
                curve[lam].append(area_accuracy(local + lam * glob, m.component_role, m.features.component_area))
        log(f"  lambda folds done: {name}")
    means = {lam: float(np.mean(v)) for lam, v in curve.items()}
    best = max(LAMBDA_GRID, key=lambda lam: (round(means[lam], 6), -abs(lam - seg.DEFAULT_LAMBDA)))
    return best, means, oof


STRUCTURE_GRID = (0.0, 0.25, 0.5, 0.75)


def tune_structure(models: list, oof: dict, lam: float) -> tuple[float, dict]:
    """The same-material prior's weight with the best mean out-of-fold area accuracy (0: off)."""
    curve = defaultdict(list)
    for m in models:
        if m.id not in oof or m.component_group is None:
            continue
        local, glob, _ = oof[m.id]
        for weight in STRUCTURE_GRID:
            scores = seg.smooth_over_groups(local + lam * glob, m.component_group, m.features.component_area, weight)
            curve[weight].append(area_accuracy(scores, m.component_role, m.features.component_area))
    return _smallest_best(STRUCTURE_GRID, curve)


def _smallest_best(grid, curve: dict) -> tuple[float, dict]:
    """(the weight of `grid` with the best mean out-of-fold accuracy, the smallest on a tie; the means); 0 and
    no means where nothing was scored."""
    if not curve:
        return 0.0, {}
    means = {w: float(np.mean(v)) for w, v in curve.items()}
    return max(grid, key=lambda w: (round(means[w], 6), -w)), means


def tune_evidence(models: list, oof: dict, lam: float, structure: float) -> tuple[float, dict]:
    """The evidence vote's weight with the best mean out-of-fold area accuracy over the models whose files say
    something (the others score the same whatever it is), glass forced as segment() forces it (0: off)."""
    curve = defaultdict(list)
    for m in models:
        if m.id not in oof or m.evidence_rows is None:
            continue
        local, glob, vote = oof[m.id]
        glass = seg.glass_components(m.evidence, roles.category(m.category).roles)
        for weight in EVIDENCE_GRID:
            scores = seg.smooth_over_groups(local + lam * glob + weight * vote, m.component_group,
                                            m.features.component_area, structure)
            scores = seg.force_glass(scores, glass, roles.category(m.category).roles)
            curve[weight].append(area_accuracy(scores, m.component_role, m.features.component_area))
    return _smallest_best(EVIDENCE_GRID, curve)


def evidence_weights(by_group: dict, oof: dict, lam: float, structure: float) -> tuple[dict, dict]:
    """(classifier name -> evidence weight, name -> curve): each classifier's own out-of-fold tuning, the
    weight kept only where it gains EVIDENCE_MIN_GAIN over none."""
    weights, curves = {}, {}
    for name, (_, members) in by_group.items():
        scored = members if name.startswith("family-") else [m for m in members if m.category == name]
        best, curve = tune_evidence(scored, oof, lam, structure)
        gain = curve[best] - curve[0.0] if curve else 0.0
        weights[name] = best if gain >= EVIDENCE_MIN_GAIN else 0.0
        curves[name] = {str(k): round(v, 4) for k, v in curve.items()}
    return weights, curves


def train_all(models: list[LabelledModel], context: bool, rounds: int, tune: bool, log=print,
              lam: float | None = None, structure: float | None = None, pooled: dict | None = None,
              only: tuple | None = None, evidence_weight: dict | None = None):
    """(classifiers by name, category assignment, meta) trained on the training split only.

    `lam`, `structure` and `evidence_weight` (classifier name -> weight) given are used as they are (no
    tuning for them). The evidence classifier is trained with the context features only (the shipped variant).
    """
    train_models = [m for m in models if m.split == "train"]
    groups, assignment = plan(train_models, pooled)
    if only:
        groups = {k: v for k, v in groups.items() if k in only}
        assignment = {c: e for c, e in assignment.items() if e[0] in groups}
    by_group = {}
    for name, cats in groups.items():
        members = [m for m in train_models if m.category in cats]
        by_group[name] = (roles.category(cats[0]).roles, members)
    curve, structure_curve, evidence_curve, pooled_curve = {}, {}, {}, {}
    if lam is None:
        lam = seg.DEFAULT_LAMBDA
        if tune:
            lam, curve, oof = tune_lambda(by_group, context, rounds, log)
            log(f"  lambda tuned on the training models: {lam}")
            if context and structure is None:
                structure, structure_curve = tune_structure(train_models, oof, lam)
                log(f"  same-material prior tuned on the training models: {structure}")
            if context and evidence_weight is None:
                _, pooled_curve = tune_evidence(train_models, oof, lam, float(structure or 0.0))
                evidence_weight, evidence_curve = evidence_weights(by_group, oof, lam, float(structure or 0.0))
                log(f"  evidence weights tuned on the training models: {evidence_weight}")
    structure = float(structure or 0.0) if context else 0.0
    evidence_weight = (evidence_weight or {}) if context else {}
    classifiers = {}
    for name, (category_roles, members) in by_group.items():
        t0 = time.perf_counter()
        weight = float(evidence_weight.get(name, 0.0))
        clf = train(name, category_roles, members, context, rounds, lam, evidence=weight > 0)
        classifiers[name] = replace(clf, structure=structure, evidence_weight=weight if clf.evidence is not None else 0.0)
        log(f"  trained {name} on {len(members)} models in {time.perf_counter() - t0:.1f} s")
    meta = {"lambda": lam, "lambda_curve": {str(k): round(v, 4) for k, v in curve.items()},
            "structure": structure, "structure_curve": {str(k): round(v, 4) for k, v in structure_curve.items()},
            "evidence_weight": {name: c.evidence_weight for name, c in classifiers.items()},
            "evidence_curve": evidence_curve,
            "evidence_curve_one_weight": {str(k): round(v, 4) for k, v in pooled_curve.items()},
            "context": context, "rounds": rounds, "train_models": len(train_models),
            "trained_by": "dev.train.segmentation"}
    return classifiers, assignment, meta


def single_threaded():
    """BLAS and OpenMP pools at one thread: sums in a fixed order, the same numbers run after run."""
    from threadpoolctl import threadpool_limits
    return threadpool_limits(1)


def main(argv=None) -> int:
    parser = Parser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--models", type=Path, default=MODELS)
    parser.add_argument("--out", type=Path, default=paths.DATABASE / "segmentation")
    parser.add_argument("--rounds", type=int, default=ROUNDS)
    parser.add_argument("--context", choices=("on", "off"), default="on")
    parser.add_argument("--no-tune", action="store_true", help=f"keep lambda = {seg.DEFAULT_LAMBDA}")
    parser.add_argument("--evidence", choices=("on", "off"), default="off",
                        help="train the evidence vote too (off: make eval-seg measured it losing role accuracy on "
                        "every test source, reports/segmentation.json with_evidence)")
    parser.add_argument("--with", dest="extra", action="append", default=None,
                        help=f"an outside source to train on too ({', '.join(EXTRA_TRAINING)}); by default none: "
                        "the widened training did not help the held-out source")
    parser.add_argument("--pooling", action="store_true",
                        help="only measure, out of fold, each category's own classifier against its family's (POOLED)")
    args = parser.parse_args(argv)
    t0 = time.perf_counter()
    models = load_models(args.models)
    if args.pooling:
        with single_threaded():
            gains = pooling_gains(models, args.rounds, lam=shipped_lambda(args.out))
        chosen = sorted(c for c, (own, pooled, _) in gains.items() if pooled - own >= POOLING_MIN_GAIN)
        print(f"pooled by cross-validation (gain >= {POOLING_MIN_GAIN}): {', '.join(chosen)}; "
              f"POOLED has {', '.join(sorted(POOLED))}")
        return 0
    for source in (args.extra or ["none"]):
        if source != "none":
            models += as_training(load_outside(source))
    with single_threaded():
        classifiers, assignment, meta = train_all(models, args.context == "on", args.rounds, not args.no_tune,
                                                  evidence_weight=None if args.evidence == "on" else {})
    path = seg.save_classifiers(args.out, classifiers, assignment, meta)
    print(f"wrote {path} ({len(classifiers)} classifiers for {len(assignment)} categories) "
          f"in {time.perf_counter() - t0:.0f} s")
    return 0


if __name__ == "__main__":
    sys.exit(main())
