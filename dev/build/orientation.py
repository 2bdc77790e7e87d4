"""Fit the scores core/orientation.py finds a model's up and front with.

    .venv/bin/python -m dev.build.orientation [--models .cache/fcol-database/models] [--out database/orientation]

Rows: every model of the library's TRAIN split, as the library holds it (Z
up, facing -Y), read along each of its six axes as up (core.orientation.
up_features) and, upright, each of its four horizontal axes as front
(front_features). A row is right when its turn is the model's own, or one
that maps the model onto itself (`symmetric_turns`: a rectangular table is
the same from either long side, a rug upside down). One logistic regression
per step on shared plus per-category copies of the features
(core.orientation.with_category), C = `C`. The test split, Kenney and
Quaternius are never fitted on: `python -m dev.eval.orientation` measures on
them. Writes <out>/scorer.json.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

from dev.files import write_json
from dev.paths import DATABASE, MODELS
from dev.train.segmentation import library_models
from furniture_colorizer.core import orientation

C = 3.0  # of 3, 10 and 30 tried on the train split, the one that fitted it least tightly (the others overfit)
SYMMETRY_SAMPLES = 3000
SYMMETRY_TOLERANCE = 0.01   # mean closest-point distance, share of the box's diagonal


def symmetric_turns(vertices, triangles) -> set:
    """The (up, front) turns that map the model (Z up, facing -Y) onto itself within SYMMETRY_TOLERANCE."""
    from scipy.spatial import cKDTree

    points, _ = orientation.surface_samples(vertices, triangles, samples=SYMMETRY_SAMPLES, seed=1)
    points = points - (points.min(axis=0) + points.max(axis=0)) / 2
    diagonal = float(np.linalg.norm(points.max(axis=0) - points.min(axis=0)))
    tree = cKDTree(points)
    found = set()
    for turn in orientation.turns():
        turned = points @ orientation.rotation(*turn).T
        distance = 0.5 * (tree.query(turned)[0].mean() + cKDTree(turned).query(points)[0].mean())
        if distance < SYMMETRY_TOLERANCE * diagonal:
            found.add(turn)
    return found


def rows_of(vertices, triangles, seed: int = 0) -> tuple:
    """(up rows, up right, front rows, front right) of one upright model."""
    points, normal_sq = orientation.surface_samples(vertices, triangles, seed=seed)
    same = symmetric_turns(vertices, triangles)
    ups = list(orientation.AXES)
    up_rows = np.array([orientation.up_features(points, normal_sq, u) for u in ups])
    up_right = np.array([u == orientation.UP or any(t[0] == u for t in same) for u in ups])
    fronts = orientation.fronts_of(orientation.UP)
    front_rows = np.array([orientation.front_features(points, normal_sq, orientation.UP, f) for f in fronts])
    front_right = np.array([f == orientation.FRONT or (orientation.UP, f) in same for f in fronts])
    return up_rows, up_right, front_rows, front_right


def fit(rows, right, categories, row_category) -> np.ndarray:
    from sklearn.linear_model import LogisticRegression

    x = np.concatenate([orientation.with_category(r, c, categories) for r, c in zip(rows, row_category)])
    y = np.concatenate(right)
    coef = LogisticRegression(C=C, max_iter=20000).fit(x, y).coef_[0]
    return coef.reshape(1 + len(categories), -1)


def build(models: Path, out: Path, log=print) -> dict:
    ids, cats, up_rows, up_right, front_rows, front_right = [], [], [], [], [], []
    for record, arrays in library_models(models, "orientation rows", log):
        if record["split"] != "train":
            continue
        a, b, c, d = rows_of(arrays["vertices"], arrays["triangles"])
        ids.append(record["id"])
        cats.append(record["category"])
        up_rows.append(a)
        up_right.append(b)
        front_rows.append(c)
        front_right.append(d)
    categories = sorted(set(cats))
    scorer = {"schema": "furniture_colorizer.orientation_scorer", "version": 1, "built_by": "dev.build.orientation",
              "C": C, "split": "train", "models": len(ids), "categories": categories,
              "up": np.round(fit(up_rows, up_right, categories, cats), 6).tolist(),
              "front": np.round(fit(front_rows, front_right, categories, cats), 6).tolist()}
    write_json(out / "scorer.json", scorer)
    log(f"scores fitted on {len(ids)} upright train models -> {out / 'scorer.json'}")
    return scorer


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--models", type=Path, default=MODELS)
    p.add_argument("--out", type=Path, default=DATABASE / "orientation")
    args = p.parse_args(argv)
    build(args.models, args.out)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
