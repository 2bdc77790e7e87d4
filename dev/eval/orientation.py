"""How often the up and front of a turned, unit-scaled model are found from its shape.

    .venv/bin/python -m dev.eval.orientation [--turns 6] [--report reports/segmentation.json]

Every model of the library (Sweet Home 3D; its train split is what
dev.build.orientation fitted on, so it is reported apart), of Kenney and of
Quaternius, all held upright and facing -Y, is scaled to a unit box (its
longest side 1, so the category's usual size says nothing) and turned:
`--turns` of the 24 turns per model, one per up axis with the fronts taken
in turn (a different front for each model, so every (up, front) pair
occurs). core.orientation.find, with what Blender's import implies as the
convention (+z, -y), must give the turn back. A turn that maps the model
onto itself (dev.build.orientation.symmetric_turns: a table from its other
long side) counts as found, as the parts and colours it leads to are the
same; `strict` counts only the exact turn. `upright_kept`: the share of the
models, unit-scaled but not turned, that are left as they are.

Writes the key `orientation` of the report by read-modify-write, every other
key as it was: up_accuracy and front_accuracy over the held-out library
models (the test split), per_source, models, command.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

import numpy as np

from dev.build.orientation import symmetric_turns
from dev.files import write_json
from dev.paths import MODELS, OUTSIDE_MODELS, REPORTS
from dev.train.segmentation import library_models
from furniture_colorizer.core import orientation

SOURCES = (("sh3d_test", MODELS, "test"), ("sh3d_train", MODELS, "train"),
           ("kenney_furniture_kit", OUTSIDE_MODELS / "kenney_furniture_kit", None),
           ("quaternius", OUTSIDE_MODELS / "quaternius", None))


def unit_box(vertices) -> np.ndarray:
    v = np.asarray(vertices, dtype=np.float64)
    lo, hi = v.min(axis=0), v.max(axis=0)
    return (v - (lo + hi) / 2) / float((hi - lo).max())


def turned(vertices, up: str, front: str) -> np.ndarray:
    """An upright model as a file whose up is `up` and front `front` holds it."""
    return vertices @ orientation.rotation(up, front)


def evaluate_model(vertices, triangles, category: str, k: int, n_turns: int) -> tuple:
    """((up found, front found, exact) per turn, whether the upright model itself is left as it is)."""
    same = symmetric_turns(vertices, triangles) | {(orientation.UP, orientation.FRONT)}
    upright = unit_box(vertices)
    kept = orientation.find(upright, triangles, category).is_identity
    out = []
    for j, up in enumerate(list(orientation.AXES)[:n_turns]):
        front = orientation.fronts_of(up)[(k + j) % 4]
        found = orientation.find(turned(upright, up, front), triangles, category)
        # the turn from the true frame to the one found; a symmetry of the model is as good as none
        residual = found.matrix @ orientation.rotation(up, front).T
        match = [t for t in same if np.allclose(orientation.rotation(*t), residual)]
        exact = found.up == up and found.front == front
        up_ok = exact or found.up == up or any(t for t in match)
        out.append((bool(up_ok), bool(exact or match), bool(exact)))
    return out, kept


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--turns", type=int, default=6, help="turns per model, one per up axis (1-6)")
    p.add_argument("--report", type=Path, default=REPORTS / "segmentation.json")
    args = p.parse_args(argv)
    t0 = time.perf_counter()
    per_source = {}
    for name, folder, split in SOURCES:
        rows, kept = [], []
        for k, (record, arrays) in enumerate(library_models(folder, name, log=lambda s: print(s, file=sys.stderr))):
            if split is not None and record["split"] != split:
                continue
            found, left = evaluate_model(arrays["vertices"], arrays["triangles"], record["category"], k, args.turns)
            rows.extend(found)
            kept.append(left)
        r = np.array(rows)
        per_source[name] = {"models": len(rows) // args.turns, "turned": len(rows),
                            "up_accuracy": round(float(r[:, 0].mean()), 4),
                            "front_accuracy": round(float((r[:, 0] & r[:, 1]).mean()), 4),
                            "strict": round(float(r[:, 2].mean()), 4),
                            "upright_kept": round(float(np.mean(kept)), 4),
                            "fitted_on": split == "train"}
        print(f"{name:22s} {per_source[name]}")
    test = per_source["sh3d_test"]
    result = {"up_accuracy": test["up_accuracy"], "front_accuracy": test["front_accuracy"],
              "over": "the library's test split, unit-scaled and turned (Kenney, Quaternius and the fitted "
                      "train split in per_source)",
              "targets": {"up_accuracy": 0.98, "front_accuracy": 0.90},
              "per_source": per_source, "models": sum(s["models"] for s in per_source.values()),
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
