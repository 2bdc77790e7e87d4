"""The IKEA photos split once into development and test, recorded by hash in dev/eval/photo_split.json.

    .venv/bin/python -m dev.eval.photo_split [--photos DATA/photos] [--write]

Without --write it rebuilds the split from photos/ikea/objects.json and the
image files and checks it against the recorded one: the same sides and the
same sha256 of every image (exit 2 with an `error:` line where they differ).
With --write it records the rebuild (done once, when the split was made).

How the split is made (no product and no room photo on both sides):

  1. Products (`ikea_model`) go whole to one side. Those with a crop named
     in dev/, tests/ or samples/ when the split was made (PINNED: their
     photos were looked at while the method was developed), and those whose
     every room photo was studied (step 2), go to development. The others, category by category (the product line's
     category), in an order drawn with SEED, alternate test, development,
     test, ..., starting with test.
  2. A crop of a test product is in the test set unless its room photo
     (`source_photo`) holds a crop studied before the split: one of the
     STUDIED_PHOTOS crops that `make eval-colorize` drew at seed 0 from all
     the crops, or a crop named in dev/, tests/ or samples/. Those are
     excluded from both sides.
  3. A crop of a development product is in the development set unless its
     room photo holds a test crop; those are excluded too.

Development is what method work may look at; the test set's numbers are
reported, never tuned on (tests/test_photo_split.py checks that no test
photo's id appears in dev/, tests/ or samples/).
"""

from __future__ import annotations

import hashlib
import json
import re
import sys
import zlib
from collections import Counter, defaultdict
from pathlib import Path

import numpy as np

from dev import files, paths
from dev.args import Parser
from dev.build.photo_objects import IKEA_CATEGORIES, ikea_category

SPLIT = Path(__file__).with_name("photo_split.json")
SCHEMA = "furniture_colorizer.photo_split"
SEED = 0
SIDES = ("development", "test")
EXCLUDED = "excluded"
# Products with a crop named in dev/, tests/ or samples/ when the split was made
# (00000003_001 and room 00000294: POANG and LACK; 00000409_001: MALM).
PINNED = ("IKEA_bed_MALM", "IKEA_chair_POANG", "IKEA_table_LACK")
# Crops named there, and the rooms of the crops studied before the split.
NAMED_PHOTOS = ("00000003_001", "00000294", "00000409_001")
STUDIED_PHOTOS = 48  # make eval-colorize's default draw, at seed 0, from all the crops
# A crop id (8 digits, underscore, 3 digits) or a room photo id (8 digits) as a whole
# token; a decimal point before it is a number in a mesh file, not a photo.
ID_PATTERN = re.compile(r"(?<![0-9.])(\d{8})(?:_(\d{3}))?(?![0-9])")


class PhotoSplitError(Exception):
    """A photo is not the one the split recorded."""


def entries(photos: Path = paths.PHOTOS) -> list:
    return sorted(json.loads((photos / "ikea" / "objects.json").read_text()), key=lambda e: e["image"])


def crop_id(entry: dict) -> str:
    return Path(entry["image"]).stem


def spread_pick(items: list, n: int, seed: int) -> list:
    """Up to n (entry, category) of items, categories in turn, each category's entries in a seeded order."""
    by_category = defaultdict(list)
    for e in sorted(items, key=lambda e: e["image"]):
        by_category[ikea_category(e)].append(e)
    rng = np.random.default_rng(seed)
    queues = {c: [es[i] for i in rng.permutation(len(es))] for c, es in sorted(by_category.items())}
    picked = []
    while len(picked) < n and any(queues.values()):
        for c in sorted(queues):
            if queues[c] and len(picked) < n:
                picked.append((queues[c].pop(0), c))
    return picked


def product_sides(products: set, pinned: set, seed: int = SEED) -> dict:
    """Product -> side: pinned ones to development, the others alternating per category in a seeded order."""
    sides = {p: "development" for p in products & pinned}
    by_category = defaultdict(list)
    for p in sorted(products - pinned):
        by_category[IKEA_CATEGORIES[p]].append(p)
    for category, members in sorted(by_category.items()):
        rng = np.random.default_rng([seed, zlib.crc32(category.encode())])
        for k, i in enumerate(rng.permutation(len(members))):
            sides[members[i]] = SIDES[(k + 1) % 2]  # test first
    return sides


def studied_rooms(items: list) -> set:
    """Room photos of the crops looked at before the split."""
    named = set(NAMED_PHOTOS)
    studied = {crop_id(e) for e, _ in spread_pick(items, STUDIED_PHOTOS, 0)}
    return {e["source_photo"] for e in items
            if crop_id(e) in studied or crop_id(e) in named or e["source_photo"] in named}


def sha256(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


def build(photos: Path = paths.PHOTOS, seed: int = SEED) -> dict:
    items = entries(photos)
    studied = studied_rooms(items)
    seen = {e["ikea_model"] for e in items} - {e["ikea_model"] for e in items if e["source_photo"] not in studied}
    products = product_sides({e["ikea_model"] for e in items}, set(PINNED) | seen, seed)
    side = {}
    for e in items:
        test_product = products[e["ikea_model"]] == "test"
        side[e["image"]] = ("test" if test_product and e["source_photo"] not in studied
                            else EXCLUDED if test_product else "development")
    test_rooms = {e["source_photo"] for e in items if side[e["image"]] == "test"}
    for e in items:
        if side[e["image"]] == "development" and e["source_photo"] in test_rooms:
            side[e["image"]] = EXCLUDED
    crops = {e["image"]: {"side": side[e["image"]], "sha256": sha256(photos / "ikea" / "images" / e["image"]),
                          "source_photo": e["source_photo"], "product": e["ikea_model"]} for e in items}
    counts = Counter(c["side"] for c in crops.values())
    return {
        "schema": SCHEMA,
        "made_by": ".venv/bin/python -m dev.eval.photo_split --write (checked by: .venv/bin/python -m "
                   "dev.eval.photo_split)",
        "rule": " ".join(__doc__[__doc__.index("How the split"):__doc__.index("Development is what")].split()),
        "seed": seed,
        "objects_json_sha256": sha256(photos / "ikea" / "objects.json"),
        "products": dict(sorted(products.items())),
        "counts": {s: counts.get(s, 0) for s in (*SIDES, EXCLUDED)},
        "rooms": {s: len({c["source_photo"] for c in crops.values() if c["side"] == s}) for s in SIDES},
        "crops": crops,
    }


def dumps(split: dict) -> str:
    """The split as JSON, one crop a line, so a change to one crop is one line of diff."""
    head = {k: v for k, v in split.items() if k != "crops"}
    text = json.dumps(head, indent=1, ensure_ascii=False)[:-2]
    rows = ",\n".join(f"  {json.dumps(k)}: {json.dumps(v)}" for k, v in split["crops"].items())
    return f'{text},\n "crops": {{\n{rows}\n }}\n}}\n'


def load(path: Path = SPLIT) -> dict:
    return json.loads(path.read_text())


def side_of(split: dict, image: str) -> str:
    return split["crops"][image]["side"]


def differences(recorded: dict, rebuilt: dict) -> list:
    """What differs between two splits, one line each (empty when they agree)."""
    lines = [f"{k} differs" for k in ("products", "seed", "objects_json_sha256") if recorded.get(k) != rebuilt.get(k)]
    a, b = recorded.get("crops", {}), rebuilt["crops"]
    lines += [f"{image}: not recorded" for image in sorted(set(b) - set(a))]
    lines += [f"{image}: recorded but not in objects.json" for image in sorted(set(a) - set(b))]
    for image in sorted(set(a) & set(b)):
        for key in ("side", "sha256"):
            if a[image].get(key) != b[image][key]:
                lines.append(f"{image}: {key} {a[image].get(key)} recorded, {b[image][key]} now")
    return lines


def side_entries(photos: Path, side: str, split: dict | None = None) -> list:
    """objects.json entries of one side, each image checked against its recorded hash."""
    split = load() if split is None else split
    out = []
    for e in entries(photos):
        record = split["crops"].get(e["image"])
        if record is None or record["side"] != side:
            continue
        if sha256(photos / "ikea" / "images" / e["image"]) != record["sha256"]:
            raise PhotoSplitError(f"{e['image']} is not the image the photo split recorded (dev/eval/photo_split.json)")
        out.append(e)
    return out


def test_ids(split: dict) -> set:
    """The ids a test photo goes by: its crop id and its room photo's id."""
    return {i for image, c in split["crops"].items() if c["side"] == "test"
            for i in (Path(image).stem, c["source_photo"])}


def ids_named(text: str) -> set:
    """Crop and room photo ids written in a text (a crop id names its room too)."""
    found = set()
    for m in ID_PATTERN.finditer(text):
        found.add(m.group(1))
        if m.group(2):
            found.add(m.group(0))
    return found


def main(argv=None) -> int:
    parser = Parser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--photos", type=Path, default=paths.PHOTOS)
    parser.add_argument("--write", action="store_true", help="record the rebuilt split (once, when it is made)")
    args = parser.parse_args(argv)
    if not (args.photos / "ikea" / "objects.json").is_file():
        print(f"error: no IKEA photos at {args.photos / 'ikea'}", file=sys.stderr)
        return 2
    rebuilt = build(args.photos)
    if args.write:
        files.write_text(SPLIT, dumps(rebuilt))
        print(f"wrote {SPLIT}: {rebuilt['counts']}")
        return 0
    if not SPLIT.is_file():
        print(f"error: no recorded split at {SPLIT} (make it once with --write)", file=sys.stderr)
        return 2
    diff = differences(load(), rebuilt)
    if diff:
        print(f"error: the photos differ from the recorded split: {diff[0]} ({len(diff)} differences)",
              file=sys.stderr)
        return 2
    print(f"{SPLIT.name} holds: {rebuilt['counts']}, rooms {rebuilt['rooms']}; every image's sha256 matches")
    return 0


if __name__ == "__main__":
    sys.exit(main())
