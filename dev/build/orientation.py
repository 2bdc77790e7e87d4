"""Fit the scores core/orientation.py finds a model's up and front with.

    .venv/bin/python -m dev.build.orientation [--models .cache/fcol-database/models] [--out database/orientation]

Rows: every model of the library's TRAIN split, scaled to a unit box, as
the library holds it (Z up, facing -Y), read along each of its six axes as
up (core.orientation.up_features) and, upright, each of its four horizontal
axes as front (front_features). A row is right when its turn is the model's
own, or one that maps the model onto itself (`symmetric_turns`: a
rectangular table is the same from either long side, a rug upside down).
One logistic regression per step on shared plus per-category copies of the
features (core.orientation.with_category).

Its C (of CS), then the margins by which another reading must beat the
file's convention (core.orientation.Margins, of MARGINS), are chosen by
5-fold cross-validation on the TRAIN models alone: every model of a held-out
fold read in each of the 24 turns, the margins that find the most turned
files plus keep the most upright ones as they are. The curve goes in
scorer.json beside the weights. Last the close-call margin
(core.orientation.Scorer.close_call), the same way: the one of CLOSE_CALLS
that flags the most wrong up axes of the held-out folds' turned files less
the share of right ones it flags too (Youden's J). The test split, Kenney
and Quaternius are never fitted or chosen on: `python -m dev.eval.orientation` measures on
them. Writes <out>/scorer.json.

The models' surface samples and symmetries are cached under
.cache/orientation/ (`model_samples`, keyed by the mesh's bytes): the same
numbers, computed once.
"""

from __future__ import annotations

import argparse
import functools
import hashlib
import itertools
from pathlib import Path

import numpy as np

from dev.files import replacing, write_json
from dev.paths import CACHE, DATABASE, MODELS
from dev.train.segmentation import library_models
from furniture_colorizer.core import orientation

CS = (1.0, 3.0, 10.0)   # inverse regularisation strengths tried
MARGINS = {"up": (0.0, 0.5, 1.0, 2.0, 3.0), "flip": (1.0, 2.0, 3.0, 4.0, 6.0), "front": (0.0, 0.5, 1.0, 2.0, 3.0)}
FOLDS = 5
CLOSE_CALLS = tuple(float(t) for t in np.round(np.arange(0.0, 4.01, 0.25), 2))
SYMMETRY_SAMPLES = 3000
SYMMETRY_TOLERANCE = 0.01   # mean closest-point distance, share of the box's diagonal
SAMPLE_CACHE = CACHE / "orientation"
CACHE_VERSION = b"orientation-samples-1"


def unit_box(vertices) -> np.ndarray:
    """The vertices centred, the longest side 1: a model as a normalised export holds it."""
    v = np.asarray(vertices, dtype=np.float64)
    lo, hi = v.min(axis=0), v.max(axis=0)
    return (v - (lo + hi) / 2) / float((hi - lo).max())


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


def model_samples(vertices, triangles) -> tuple:
    """(points, squared normals, right turns) of an upright model scaled to a unit box, cached.

    `right`: one flag per orientation.turns(), the model's own turn and its symmetries.
    """
    v = unit_box(vertices)
    t = np.ascontiguousarray(triangles, dtype=np.int64)
    key = hashlib.blake2b(CACHE_VERSION + v.tobytes() + t.tobytes(), digest_size=16).hexdigest()
    path = SAMPLE_CACHE / f"{key}.npz"
    if path.is_file():
        with np.load(path, allow_pickle=False) as a:
            return a["points"], a["normal_sq"], a["right"]
    points, normal_sq = orientation.surface_samples(v, t)
    same = symmetric_turns(v, t) | {(orientation.UP, orientation.FRONT)}
    right = np.array([turn in same for turn in orientation.turns()])
    with replacing(path) as tmp:
        np.savez(tmp, points=points, normal_sq=normal_sq, right=right)
    return points, normal_sq, right


def rows_of(points, normal_sq) -> tuple:
    """(up rows, one per axis of AXES; front rows, one per turn of turns()) of one model's samples."""
    up_rows = np.array([orientation.up_features(points, normal_sq, u) for u in orientation.AXES])
    front_rows = np.array([orientation.front_features(points, normal_sq, u, f) for u, f in orientation.turns()])
    return up_rows, front_rows


def fit(rows, right, categories, row_category, c: float) -> np.ndarray:
    """Logistic regression of right on rows laid out as shared + per-category copies; (1 + categories, n)."""
    from sklearn.linear_model import LogisticRegression

    x = np.concatenate([orientation.with_category(r, k, categories) for r, k in zip(rows, row_category)])
    coef = LogisticRegression(C=c, max_iter=20000).fit(x, np.concatenate(right)).coef_[0]
    return coef.reshape(1 + len(categories), -1)


@functools.lru_cache(maxsize=1)
def residuals() -> np.ndarray:
    """[f, t]: the index in orientation.turns() of turn t applied to a file turned by turn f, from upright."""
    all_turns = orientation.turns()
    index = {orientation.rotation(*t).astype(np.int8).tobytes(): k for k, t in enumerate(all_turns)}
    return np.array([[index[(orientation.rotation(*t) @ orientation.rotation(*f).T).astype(np.int8).tobytes()]
                      for t in all_turns] for f in all_turns])


def outcomes(up_scores, front_scores, right, margins: orientation.Margins) -> tuple:
    """(up found, up and front found) per turn of a file, whether the upright file is kept, and the margin
    of each up axis found (what a close call is judged by).

    `up_scores` (one per axis) and `front_scores` (one per turn) are the upright model's; a file turned
    by f reads candidate t as the upright model read in turn residuals()[f, t], so its scores are these,
    re-indexed (the features are the same numbers).
    """
    all_turns, table, axes = orientation.turns(), residuals(), list(orientation.AXES)
    up_ok, both, kept, up_margin = [], [], False, []
    for f, (up, front) in enumerate(all_turns):
        seen_up = {t[0]: up_scores[axes.index(all_turns[table[f, k]][0])] for k, t in enumerate(all_turns)}
        found_up, margin, _ = orientation.decide_up(seen_up, orientation.UP, margins)
        up_margin.append(margin)
        fronts = {t[1]: front_scores[table[f, k]] for k, t in enumerate(all_turns) if t[0] == found_up}
        found = (found_up, orientation.decide_front(fronts, orientation.conventional_front(
            (orientation.UP, orientation.FRONT), found_up), margins)[0])
        residual = table[f, all_turns.index(found)]
        up_ok.append(found_up == up or bool(right[residual]))
        both.append(bool(right[residual]))
        if (up, front) == (orientation.UP, orientation.FRONT):
            kept = found == (orientation.UP, orientation.FRONT)
    return up_ok, both, kept, up_margin


def choose_close_call(up_scores, front_scores, right, margins: orientation.Margins) -> dict:
    """The one of CLOSE_CALLS that flags the most wrong up axes less the share of right ones, with its shares."""
    found = [outcomes(u, f, r, margins) for u, f, r in zip(up_scores, front_scores, right)]
    ok = np.concatenate([o[0] for o in found]).astype(bool)
    margin = np.concatenate([o[3] for o in found])

    def shares(t):
        return float((margin[~ok] < t).mean()) if (~ok).any() else 0.0, float((margin[ok] < t).mean())

    t = max(CLOSE_CALLS, key=lambda t: (shares(t)[0] - shares(t)[1], -t))
    wrong, right_flagged = shares(t)
    return {"margin": t, "wrong_up_flagged": round(wrong, 4), "right_up_flagged": round(right_flagged, 4),
            "flagged": round(float((margin < t).mean()), 4),
            "up_right_when_not_flagged": round(float(ok[margin >= t].mean()), 4) if (margin >= t).any() else None,
            "chosen_by": "most wrong up axes flagged less right ones flagged",
            "over": "every turn of every train model, out of fold"}


def trade_off(up_scores, front_scores, right, margins: orientation.Margins) -> dict:
    """up and front accuracy over every turn of every model, and the share of upright files kept."""
    up_ok, both, kept, _ = zip(*(outcomes(u, f, r, margins) for u, f, r in zip(up_scores, front_scores, right)))
    return {"up_accuracy": round(float(np.mean(up_ok)), 4), "front_accuracy": round(float(np.mean(both)), 4),
            "upright_kept": round(float(np.mean(kept)), 4)}


def fitted_scores(train, apply, up_rows, front_rows, up_right, front_right, cats, categories, c) -> tuple:
    """(up scores, front scores) of the models `apply` by weights fitted on the models `train`."""
    zs = [k for k, t in enumerate(orientation.turns()) if t[0] == orientation.UP]
    up_w = fit([up_rows[i] for i in train], [up_right[i] for i in train], categories, [cats[i] for i in train], c)
    front_w = fit([front_rows[i][zs] for i in train], [front_right[i] for i in train], categories,
                  [cats[i] for i in train], c)
    weights = lambda table, i: table[0] + (table[1 + categories.index(cats[i])] if cats[i] in categories else 0)
    return ([up_rows[i] @ weights(up_w, i) for i in apply], [front_rows[i] @ weights(front_w, i) for i in apply])


def cross_validate(up_rows, front_rows, up_right, front_right, right, cats, categories, log=print) -> tuple:
    """(C, margins, the trade-off curve, the close call) chosen on out-of-fold scores of the train models.

    C first, by how often the best up and the best front of the upright model are right; then the margins
    that find the most turned files plus keep the most upright ones (ties: the most up axes found).
    """
    fold = np.random.default_rng(0).permutation(len(up_rows)) % FOLDS
    zs = [k for k, t in enumerate(orientation.turns()) if t[0] == orientation.UP]
    best = None
    for c in CS:
        ups, fronts = [None] * len(up_rows), [None] * len(up_rows)
        for k in range(FOLDS):
            held = [i for i in range(len(up_rows)) if fold[i] == k]
            u, f = fitted_scores([i for i in range(len(up_rows)) if fold[i] != k], held, up_rows, front_rows,
                                 up_right, front_right, cats, categories, c)
            for i, a, b in zip(held, u, f):
                ups[i], fronts[i] = a, b
        score = float(np.mean([up_right[i][np.argmax(ups[i])] for i in range(len(ups))])
                      + np.mean([front_right[i][np.argmax(fronts[i][zs])] for i in range(len(ups))]))
        log(f"  C {c}: best up right + best front right {score:.3f} on the held-out folds")
        if best is None or score > best[0]:
            best = (score, c, ups, fronts)
    _, c, ups, fronts = best
    curve = []
    for up, flip, front in itertools.product(MARGINS["up"], MARGINS["flip"], MARGINS["front"]):
        curve.append({"up": up, "flip": flip, "front": front,
                      **trade_off(ups, fronts, right, orientation.Margins(up, flip, front))})
    chosen = max(curve, key=lambda r: (r["front_accuracy"] + r["upright_kept"], r["up_accuracy"]))
    log(f"  margins {chosen}")
    close = choose_close_call(ups, fronts, right, orientation.Margins(chosen["up"], chosen["flip"], chosen["front"]))
    log(f"  close call {close}")
    return c, chosen, curve, close


def build(models: Path, out: Path, log=print) -> dict:
    ids, cats, up_rows, front_rows, up_right, front_right, right = [], [], [], [], [], [], []
    zs = [k for k, t in enumerate(orientation.turns()) if t[0] == orientation.UP]
    for record, arrays in library_models(models, "orientation rows", log):
        if record["split"] != "train":
            continue
        points, normal_sq, ok = model_samples(arrays["vertices"], arrays["triangles"])
        ids.append(record["id"])
        cats.append(record["category"])
        a, b = rows_of(points, normal_sq)
        up_rows.append(a)
        front_rows.append(b)
        right.append(ok)
        up_right.append(np.array([any(ok[k] for k, t in enumerate(orientation.turns()) if t[0] == u)
                                  for u in orientation.AXES]))
        front_right.append(ok[zs])
    categories = sorted(set(cats))
    c, chosen, curve, close = cross_validate(up_rows, front_rows, up_right, front_right, right, cats, categories, log)
    zs_rows = [r[zs] for r in front_rows]
    scorer = {"schema": "furniture_colorizer.orientation_scorer", "version": 2, "built_by": "dev.build.orientation",
              "C": c, "split": "train", "models": len(ids), "categories": categories,
              "margins": {k: chosen[k] for k in ("up", "flip", "front")},
              "close_call": close,
              "cross_validated": {"folds": FOLDS, "over": "every turn of every train model, out of fold",
                                  "chosen": chosen, "curve": curve},
              "up": np.round(fit(up_rows, up_right, categories, cats, c), 6).tolist(),
              "front": np.round(fit(zs_rows, front_right, categories, cats, c), 6).tolist()}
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
