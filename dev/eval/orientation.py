"""How often the up and front of a turned, unit-scaled model are found from its shape.

    .venv/bin/python -m dev.eval.orientation [--turns 6] [--report reports/segmentation.json]

Every model of the library (Sweet Home 3D; its train split is what
dev.build.orientation fitted on, so it is reported apart), of Kenney and of
Quaternius, all held upright and facing -Y, is scaled to a unit box (its
longest side 1, so the category's usual size says nothing) and turned:
`--turns` of the 24 turns per model, one per up axis with the fronts taken
in turn (a different front for each model, so every (up, front) pair
occurs). core.orientation.find (find_in_samples), with what Blender's import implies as the
convention (+z, -y), must give the turn back. A turn that maps the model
onto itself (dev.build.orientation.symmetric_turns: a table from its other
long side) counts as found, as the parts and colours it leads to are the
same; `strict` counts only the exact turn. `upright_kept`: the share of the
models, unit-scaled but not turned, that are left as they are. The same
figures per category (`by_category`) and per family of categories with the
same part roles (`by_family`: the cases share theirs). `in_own_unit`: the
same files in the library's unit, the category's usual size weighed too
(core/units.up_misfits, as read_pose reads a real file). `close_call`: how
many readings the product calls a close call (core.orientation: the up axis
found by less than the scorer's close-call margin), among the wrong up axes
and among the right ones, and how often up is right where it does not.

Each model is sampled once (dev.build.orientation.model_samples, cached
under .cache/orientation/ by the mesh's bytes); a turned file's samples are
those samples turned (a turn only permutes and negates coordinates, which
tests/test_orientation.py checks against find on the turned file), so a run
takes about a minute, and the same numbers from an empty cache.

`trade_off`: the same turns read at other convention margins
(core.orientation.Margins: up/flip/front), the scorer's own (chosen on the
train split by dev.build.orientation) first: how often turned files are
found against how often upright ones are left as they are.

Writes the key `orientation` of the report by read-modify-write, every other
key as it was: up_accuracy and front_accuracy over the held-out library
models (the test split), the margins, per_source, trade_off, models, command.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

import numpy as np

from dev.build.orientation import model_samples, residuals
from dev.files import write_json
from dev.paths import MODELS, OUTSIDE_MODELS, REPORTS
from dev.train.segmentation import library_models
from furniture_colorizer.core import object_category, orientation, roles, units

SOURCES = (("sh3d_test", MODELS, "test"), ("sh3d_train", MODELS, "train"),
           ("kenney_furniture_kit", OUTSIDE_MODELS / "kenney_furniture_kit", None),
           ("quaternius", OUTSIDE_MODELS / "quaternius", None))
# (up, flip, front) margins of the trade-off curve, beside the scorer's own; (1, 3, 1) were the hand-set ones
CURVE = ((0.0, 1.0, 0.0), (0.5, 2.0, 0.5), (1.0, 3.0, 1.0), (2.0, 4.0, 2.0), (3.0, 6.0, 3.0))


def turned_samples(points, normal_sq, up: str, front: str) -> tuple:
    """The surface samples of an upright model as a file whose up is `up` and front `front` holds it
    (the samples of that file: the turn only permutes and negates coordinates)."""
    r = orientation.rotation(up, front)
    return points @ r, normal_sq @ np.abs(r)


def evaluate_model(vertices, triangles, category: str, k: int, n_turns: int, margins: list) -> tuple:
    """[(up found, front found, exact) per turn] and whether the upright file is left as it is, per margins,
    then once more at the first margins with the file in its own unit (the category's usual size read too,
    as core.orientation.read_pose does); [(a close call, up found) per file, the upright one first] at the
    first margins."""
    points, normal_sq, right = model_samples(vertices, triangles)
    extents = np.ptp(np.asarray(vertices, dtype=np.float64), axis=0)
    sized = category in object_category.SIZES
    scorer = orientation.bundled()
    all_turns, table = orientation.turns(), residuals()
    files = [(orientation.UP, orientation.FRONT)]
    files += [(up, orientation.fronts_of(up)[(k + j) % 4]) for j, up in enumerate(list(orientation.AXES)[:n_turns])]
    rows, kept, close = [[] for _ in range(len(margins) + 1)], [False] * (len(margins) + 1), []
    for n, (up, front) in enumerate(files):
        file_samples = turned_samples(points, normal_sq, up, front)
        up_scores = orientation.up_scores(*file_samples, category, scorer)
        misfit = units.up_misfits(np.abs(orientation.rotation(up, front)).T @ extents, category) if sized else None
        front_scores = {}
        for m, (margin, size_misfit) in enumerate([(each, None) for each in margins] + [(margins[0], misfit)]):
            found_up, up_margin, _ = orientation.decide_up(up_scores, orientation.UP, margin, size_misfit=size_misfit)
            if found_up not in front_scores:
                front_scores[found_up] = orientation.front_scores(*file_samples, found_up, category, scorer)
            found = (found_up, orientation.decide_front(front_scores[found_up], orientation.conventional_front(
                (orientation.UP, orientation.FRONT), found_up), margin)[0])
            # the turn from the true frame to the one found; a symmetry of the model is as good as none
            match = bool(right[table[all_turns.index((up, front)), all_turns.index(found)]])
            exact = found == (up, front)
            if m == 0:
                close.append((up_margin < scorer.close_call, exact or found[0] == up or match))
            if n == 0:
                kept[m] = found == (orientation.UP, orientation.FRONT)
                continue
            rows[m].append((exact or found[0] == up or match, exact or match, exact))
    return rows, kept, close


def summary(rows, kept, split) -> dict:
    r = np.array(rows)
    return {"models": len(kept), "turned": len(rows), "up_accuracy": round(float(r[:, 0].mean()), 4),
            "front_accuracy": round(float((r[:, 0] & r[:, 1]).mean()), 4),
            "strict": round(float(r[:, 2].mean()), 4), "upright_kept": round(float(np.mean(kept)), 4),
            "fitted_on": split == "train"}


def family(category: str) -> str:
    """The categories with the same part roles as `category` (core/roles.py), joined: one family, one name."""
    vocabulary = roles.category(category).roles
    return "/".join(c for c in roles.FURNITURE if roles.category(c).roles == vocabulary)


def by_group(by_category: dict, group, split) -> dict:
    """summary() per group of categories, from {category: (rows, kept)}."""
    grouped = {}
    for c in sorted(by_category):
        rows, kept = grouped.setdefault(group(c), ([], []))
        rows.extend(by_category[c][0])
        kept.extend(by_category[c][1])
    return {g: {k: v for k, v in summary(*grouped[g], split).items() if k != "fitted_on"} for g in sorted(grouped)}


def close_call_summary(close, per_model: int) -> dict:
    """Shares of close calls over every file (the upright one and the turned), by whether up was found."""
    c = np.array(close, dtype=bool)
    flagged, ok = c[:, 0], c[:, 1]
    upright = np.arange(len(c)) % per_model == 0
    share = lambda a: round(float(a.mean()), 4) if len(a) else None
    return {"files": len(c), "flagged": share(flagged), "wrong_up_flagged": share(flagged[~ok]),
            "right_up_flagged": share(flagged[ok]), "upright_files_flagged": share(flagged[upright]),
            "up_right_when_not_flagged": share(ok[~flagged])}


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--turns", type=int, default=6, help="turns per model, one per up axis (1-6)")
    p.add_argument("--report", type=Path, default=REPORTS / "segmentation.json")
    args = p.parse_args(argv)
    t0 = time.perf_counter()
    scorer = orientation.bundled()
    margins = [scorer.margins] + [orientation.Margins(*m) for m in CURVE if orientation.Margins(*m) != scorer.margins]
    per_source, curve = {}, {f"{m.up}/{m.flip}/{m.front}": {} for m in margins}
    for name, folder, split in SOURCES:
        readings = len(margins) + 1  # each margin setting, then the scorer's in the file's own unit
        rows, kept, close, by_category = [[] for _ in range(readings)], [[] for _ in range(readings)], [], {}
        for k, (record, arrays) in enumerate(library_models(folder, name, log=lambda s: print(s, file=sys.stderr))):
            if split is not None and record["split"] != split:
                continue
            found, left, calls = evaluate_model(arrays["vertices"], arrays["triangles"], record["category"], k,
                                                args.turns, margins)
            close.extend(calls)
            category = by_category.setdefault(record["category"], ([], []))
            category[0].extend(found[0])
            category[1].append(left[0])
            for m in range(readings):
                rows[m].extend(found[m])
                kept[m].append(left[m])
        per_source[name] = {**summary(rows[0], kept[0], split),
                            "close_call": close_call_summary(close, args.turns + 1),
                            "in_own_unit": {k: v for k, v in summary(rows[-1], kept[-1], split).items()
                                            if k != "fitted_on"},
                            "by_category": by_group(by_category, lambda c: c, split),
                            "by_family": by_group(by_category, family, split)}
        for m, margin in enumerate(margins):
            s = summary(rows[m], kept[m], split)
            curve[f"{margin.up}/{margin.flip}/{margin.front}"][name] = {key: s[key] for key in ("up_accuracy", "front_accuracy", "upright_kept")}
        print(f"{name:22s} {per_source[name]}")
    test = per_source["sh3d_test"]
    result = {"up_accuracy": test["up_accuracy"], "front_accuracy": test["front_accuracy"],
              "over": "the library's test split, unit-scaled and turned (Kenney, Quaternius and the fitted "
                      "train split in per_source)",
              "targets": {"up_accuracy": 0.98, "front_accuracy": 0.90},
              "margins": {"up": scorer.margins.up, "flip": scorer.margins.flip, "front": scorer.margins.front,
                          "chosen_on": "5-fold cross-validation on the train split (dev.build.orientation)"},
              "close_call": {"margin": scorer.close_call, **per_source["sh3d_test"]["close_call"],
                             "chosen_on": "out of fold on the train split (dev.build.orientation)"},
              "per_source": per_source,
              "trade_off": {"by": "margins up/flip/front (logit); the first is the scorer's", "curve": curve},
              "models": sum(s["models"] for s in per_source.values()),
              "turns_per_model": args.turns, "command": "python -m dev.eval.orientation",
              "seconds": round(time.perf_counter() - t0, 1)}
    report = json.loads(args.report.read_text(encoding="utf-8")) if args.report.is_file() else {}
    report["orientation"] = result
    write_json(args.report, report)
    print(f"up {test['up_accuracy']:.3f}, front {test['front_accuracy']:.3f} on the held-out library "
          f"-> {args.report} (orientation)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
