"""The tests' model library: a few held-out models of the full library, copied into tests/fixtures/library.

    .venv/bin/python -m dev.build.test_library     (after `make models`)

The label-view, photo and evaluation-pipeline tests need library models (the
arrays dev/build/model_library.py writes, labelled per component); the full
library is built from Debian packages into .cache, which a clean checkout has
not. These few, each a held-out ("test" split) model of a category the tests
use, with a licence that lets them be redistributed (CC0 or CC-BY 3.0, their
creators named in ATTRIBUTION.md), are enough for those tests and are
committed. Rerun this after the library's format or labels change.
"""

from __future__ import annotations

import json
import shutil
import sys

from dev import paths
from dev.args import Parser

FIXTURE = paths.TEST_LIBRARY
# The categories the tests read a model of; per category the first held-out model by id.
CATEGORIES = ("armchair", "chair", "lamp", "sofa")
LICENCES = ("CC0-1.0", "CC-BY-3.0")


def chosen(index: dict) -> list:
    records = []
    for category in CATEGORIES:
        candidates = sorted((r for r in index["models"] if r["category"] == category and r["split"] == "test"
                             and r["licence"] in LICENCES), key=lambda r: r["id"])
        if not candidates:
            raise SystemExit(f"error: the library has no held-out {category} with a licence in {LICENCES}")
        records.append(candidates[0])
    return records


def attribution(records: list) -> str:
    lines = ["# Models of the tests' library", "",
             "Sweet Home 3D furniture (Debian package sweethome3d-furniture), as the model library build",
             "labels them; each keeps its licence.", "",
             "| model | name | creator | licence |", "|---|---|---|---|"]
    lines += [f"| {r['id']} | {r['catalog_name']} | {r['creator']} | {r['licence']} |" for r in records]
    return "\n".join(lines) + "\n"


def main(argv=None) -> int:
    parser = Parser(description=__doc__.partition("\n")[0])
    parser.add_argument("--models", default=paths.MODELS, help="the full library (make models)")
    args = parser.parse_args(argv)
    models = paths.Path(args.models)
    if not (models / "index.json").is_file():
        print(f"error: no model library at {models} (make models)", file=sys.stderr)
        return 2
    index = json.loads((models / "index.json").read_text())
    records = chosen(index)
    if FIXTURE.exists():
        shutil.rmtree(FIXTURE)
    FIXTURE.mkdir(parents=True)
    for record in records:
        shutil.copy2(models / f"{record['id']}.npz", FIXTURE / f"{record['id']}.npz")
    whole_library = ("models", "skipped", "summary", "mapping", "unmapped")
    subset = {key: value for key, value in index.items() if key not in whole_library}
    subset["models"] = records
    (FIXTURE / "index.json").write_text(json.dumps(subset, indent=1, sort_keys=True) + "\n")
    (FIXTURE / "ATTRIBUTION.md").write_text(attribution(records))
    for record in records:
        print(f"{record['id']}: {record['category']}, {record['n_triangles']} triangles, {record['licence']}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
