"""What the model file's own materials add: glass found where the file marks it, and what reading them costs.

    .venv/bin/python -m dev.eval.evidence [--report reports/evidence.json]
    .venv/bin/python -m dev.eval.evidence --time MODEL.obj --category C   (one cold run, in a fresh process)

Glass: every real model whose category has the role glass and whose file
marks some material transparent (OBJ d/Tr, a Principled alpha below
core.evidence.TRANSPARENT_BELOW, or transmission): the Sweet Home 3D library
(its OBJ and MTL, read as fcol_segment reads them) and Kenney's glTF models
(through Blender's importer, as fcol_segment reads them). Per source, the
share of the transparent faces' area labelled glass, with the evidence and
without it (the same classifiers, the file's materials ignored).

Time: the model of the library nearest BENCH_FACES triangles, read and
segmented cold by `--time` in a new process (no feature cache, the texture
pixels read through Blender's image loader): each phase's seconds.
"""

from __future__ import annotations

import json
import subprocess
import sys
import time
from argparse import Namespace
from pathlib import Path

import numpy as np

from dev import paths
from dev.args import Parser
from furniture_colorizer.core import evidence as model_evidence
from furniture_colorizer.core import roles
from furniture_colorizer.core import segmentation as seg

BENCH_FACES = 20_000
RUNS = 5  # cold runs per mode; the medians are reported
KENNEY = paths.DATA / "models" / "kenney_furniture_kit"
OUTSIDE_KENNEY = paths.DATABASE_CACHE / "outside" / "kenney_furniture_kit" / "index.json"


def glass_categories() -> set:
    return {c.name for c in roles.CATEGORIES if "glass" in c.roles}


def triangle_areas(vertices, triangles) -> np.ndarray:
    corners = vertices[triangles]
    return 0.5 * np.linalg.norm(np.cross(corners[:, 1] - corners[:, 0], corners[:, 2] - corners[:, 0]), axis=1)


def glass_row(model_id: str, category: str, vertices, triangles, evidence, classifiers) -> dict | None:
    """Area of the transparent faces, and the share of it labelled glass with and without the evidence."""
    transparent = np.array([m.transparent for m in evidence.materials])[evidence.tri_material]
    if not transparent.any():
        return None
    area = triangle_areas(np.asarray(vertices, dtype=np.float64), triangles)
    marked = float(area[transparent].sum())
    row = {"id": model_id, "category": category, "transparent_area": round(marked, 6)}
    for name, given in (("with_evidence", evidence), ("without_evidence", None)):
        result = seg.segment(vertices, triangles, category, classifiers, evidence=given)
        glass = np.asarray(result.roles)[result.component_role[result.tri_component]] == "glass"
        row[name] = round(float(area[transparent & glass].sum() / marked), 4)
    return row


def sh3d_rows(classifiers) -> list:
    from furniture_colorizer.cli import segment as cli_segment

    library = json.loads((paths.MODELS / "index.json").read_text(encoding="utf-8"))
    rows = []
    for m in library["models"]:
        if m["category"] not in glass_categories():
            continue
        path = paths.SH3D / m["source"]
        args = Namespace(model=path, category=m["category"], unit=None, up=None, front=None)
        try:
            vertices, triangles, _, _, _, evidence, _ = cli_segment.read_obj(args)
        except Exception as exc:  # a model fcol_segment refuses is counted, not fatal
            print(f"sh3d {m['id']}: refused ({exc})", file=sys.stderr)
            continue
        row = glass_row(m["id"], m["category"], vertices, triangles, evidence, classifiers)
        if row:
            rows.append({**row, "split": m["split"]})
    return rows


def kenney_rows(classifiers) -> list:
    from furniture_colorizer.cli import segment as cli_segment

    outside = json.loads(OUTSIDE_KENNEY.read_text(encoding="utf-8"))
    rows = []
    for m in outside["models"]:
        if m["category"] not in glass_categories():
            continue
        args = Namespace(model=paths.DATA / "models" / m["source"], category=m["category"], unit=None, up=None, front=None)
        vertices, triangles, _, _, _, evidence, _ = cli_segment.read_with_blender(args)
        row = glass_row(m["id"], m["category"], vertices, triangles, evidence, classifiers)
        if row:
            rows.append({**row, "split": m["split"]})
    return rows


def summary(rows: list) -> dict:
    total = sum(r["transparent_area"] for r in rows)
    out = {"models": len(rows)}
    for name in ("with_evidence", "without_evidence"):
        found = sum(r[name] * r["transparent_area"] for r in rows)
        out[f"glass_area_share_{name}"] = round(found / total, 4) if total else None
        out[f"models_all_glass_{name}"] = sum(r[name] >= 0.999 for r in rows)
    return out


def nearest_model(faces: int) -> dict:
    library = json.loads((paths.MODELS / "index.json").read_text(encoding="utf-8"))
    return min(library["models"], key=lambda m: abs(m["n_triangles"] - faces))


def time_cold(model: Path, category: str, with_evidence: bool = True) -> dict:
    """One cold read and segmentation in this process, as fcol_segment does them: each phase's seconds.

    Run it in a new process. Blender's image loader (the bpy import) is timed on its own: inside
    Blender (`blender -b -c fcol_segment`) it is already loaded. Without the evidence, the OBJ is read
    and segmented as before the evidence was read (bpy imported all the same, so the phases compare).
    """
    start = time.perf_counter()
    from furniture_colorizer.cli import segment as cli_segment
    from furniture_colorizer.core import obj, single_piece, units  # noqa: F401  (imports are not reading)

    classifiers = seg.ClassifierSet.load(paths.DATABASE / "segmentation")
    faces = single_piece.FaceClassifierSet.load(paths.DATABASE / "face_labels", seg.feature_digest(),
                                                lambda c: roles.category(c).roles)
    loaded = time.perf_counter()
    cli_segment.pixel_reader()  # imports bpy, in both modes: its import also speeds numpy's first text parsing
    bpy_loaded = time.perf_counter()
    args = Namespace(model=model, category=category, unit=None, up=None, front=None)
    vertices, triangles, _, _, _, evidence, _ = cli_segment.read_obj(args)
    if not with_evidence:
        evidence = None
    read = time.perf_counter()
    result = seg.segment(vertices, triangles, category, classifiers, face_classifiers=faces, evidence=evidence,
                         cache=seg.FeatureCache(capacity=1))
    done = time.perf_counter()
    out = {"model": str(model), "triangles": int(len(triangles)), "with_evidence": with_evidence,
           "import_and_classifiers_s": round(loaded - start, 3), "bpy_import_s": round(bpy_loaded - loaded, 3),
           "read_s": round(read - bpy_loaded, 3), "segment_s": round(done - read, 3),
           "read_and_segment_s": round(done - bpy_loaded, 3), "evidence_used": result.evidence is not None}
    if with_evidence:
        out["textures_read"] = sum(m.texture_kind is not None for m in evidence.materials)
    return out


def main(argv=None) -> int:
    parser = Parser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--report", type=Path, default=paths.REPORTS / "evidence.json")
    parser.add_argument("--time", type=Path, help="time one cold run of this OBJ (prints JSON)")
    parser.add_argument("--category")
    parser.add_argument("--no-evidence", action="store_true", help="with --time: the file's materials ignored")
    args = parser.parse_args(argv)
    if args.time:
        print(json.dumps(time_cold(args.time, args.category, not args.no_evidence)))
        return 0
    classifiers = seg.ClassifierSet.load(paths.DATABASE / "segmentation")
    import bpy  # noqa: F401  (the texture pixels and the glTF import)

    report = {"transparent_below": model_evidence.TRANSPARENT_BELOW, "sources": {}}
    for source, rows in (("sh3d", sh3d_rows(classifiers)), ("kenney_furniture_kit", kenney_rows(classifiers))):
        report["sources"][source] = {**summary(rows), "rows": rows}
        test = [r for r in rows if r["split"] != "train"]
        if test and len(test) != len(rows):
            report["sources"][source]["held_out"] = summary(test)
        print(source, json.dumps(summary(rows)))
    bench = nearest_model(BENCH_FACES)
    command = [sys.executable, "-m", "dev.eval.evidence", "--time",
               str((paths.SH3D / bench["source"]).relative_to(paths.ROOT)), "--category", bench["category"]]
    report["cold_20k"] = {"command": " ".join(command[1:])}
    for name, extra in (("with_evidence", []), ("without_evidence", ["--no-evidence"])):
        runs = [json.loads(subprocess.run(command + extra, capture_output=True, text=True, check=True,
                                          cwd=paths.ROOT).stdout.strip().splitlines()[-1]) for _ in range(RUNS)]
        report["cold_20k"][name] = {"runs": runs, **{f"median_{k}": float(np.median([r[k] for r in runs]))
                                                      for k in ("read_s", "segment_s", "read_and_segment_s",
                                                                "bpy_import_s")}}
    print("cold", json.dumps(report["cold_20k"]))
    args.report.parent.mkdir(parents=True, exist_ok=True)
    args.report.write_text(json.dumps(report, indent=1) + "\n", encoding="utf-8")
    print(f"wrote {args.report}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
