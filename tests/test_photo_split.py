"""The sealed photo test set (dev/eval/photo_split.py, recorded in dev/eval/photo_split.json).

No product and no room photo on both sides; the record's hashes are the photos' own; no test photo's id is
named where the method is developed (dev/, tests/, samples/); the evaluation, the review sheets and the quick
build draw each side from its own photos. No Blender needed; the checks of the photos themselves skip where
the shared photos are not on the machine.
"""

import subprocess
import sys

import pytest

from dev.eval import photo_split as ps
from dev.paths import PHOTOS, ROOT

SPLIT = ps.load()
DEVELOPMENT_PATHS = ("dev", "tests", "samples")  # where a photo id would mean method work looked at it

needs_photos = pytest.mark.skipif(not (PHOTOS / "ikea" / "objects.json").is_file(),
                                  reason="the shared IKEA photos are not on this machine")


def _sides(key: str) -> dict:
    return {side: {c[key] for c in SPLIT["crops"].values() if c["side"] == side} for side in ps.SIDES}


def test_no_product_and_no_room_photo_is_on_both_sides():
    for key in ("product", "source_photo"):
        sides = _sides(key)
        assert sides["test"] and sides["development"] and not sides["test"] & sides["development"], key
    for crop in SPLIT["crops"].values():
        assert crop["side"] in (*ps.SIDES, ps.EXCLUDED)
        if crop["side"] != ps.EXCLUDED:
            assert SPLIT["products"][crop["product"]] == crop["side"]
    assert SPLIT["counts"]["test"] >= 100 and SPLIT["counts"]["development"] >= 100


def test_no_test_photo_id_is_named_in_development_code_tests_or_samples():
    test_ids = ps.test_ids(SPLIT)
    hits = []
    for folder in DEVELOPMENT_PATHS:
        for path in sorted((ROOT / folder).rglob("*")):
            if not path.is_file() or path == ps.SPLIT or "__pycache__" in path.parts:
                continue
            try:
                text = path.read_text(encoding="utf-8")
            except UnicodeDecodeError:  # images, arrays: no ids written by hand
                continue
            named = ps.ids_named(text) & test_ids
            if named:
                hits.append(f"{path.relative_to(ROOT)}: {sorted(named)[:3]}")
    assert not hits, "test-set photos named where the method is developed: " + "; ".join(hits)


def test_the_id_scan_finds_a_test_photo_however_the_code_names_it():
    image, crop = next((i, c) for i, c in sorted(SPLIT["crops"].items()) if c["side"] == "test")
    stem, room = image.removesuffix(".jpg"), crop["source_photo"]
    test_ids = ps.test_ids(SPLIT)
    for text in (f'IKEA / "{image}"', f'"photo-ikea-{stem}"', f'RECORD = "scene-ikea-{room}"',
                 f'{{"source_photo": "{room}"}}', f"- {stem}\n"):
        assert ps.ids_named(text) & test_ids, text
    assert not ps.ids_named(f"v 0.{room} 1.5 -2.0") & test_ids  # a decimal in a mesh file is no photo


@needs_photos
def test_the_record_is_what_the_photos_and_the_rule_give_with_every_hash():
    assert ps.differences(SPLIT, ps.build()) == []


@needs_photos
def test_the_photos_studied_before_the_split_are_not_test_photos():
    studied = ps.spread_pick(ps.entries(), ps.STUDIED_PHOTOS, 0)
    assert len(studied) == ps.STUDIED_PHOTOS
    assert {SPLIT["crops"][e["image"]]["side"] for e, _ in studied} <= {"development", ps.EXCLUDED}


@needs_photos
def test_a_changed_photo_is_refused_by_its_hash(tmp_path):
    image = next(i for i, c in sorted(SPLIT["crops"].items()) if c["side"] == "test")
    ikea = tmp_path / "ikea"
    (ikea / "images").mkdir(parents=True)
    (ikea / "objects.json").symlink_to(PHOTOS / "ikea" / "objects.json")
    for e in ps.entries():
        (ikea / "images" / e["image"]).symlink_to(PHOTOS / "ikea" / "images" / e["image"])
    (ikea / "images" / image).unlink()
    (ikea / "images" / image).write_bytes((PHOTOS / "ikea" / "images" / image).read_bytes() + b"\0")
    assert ps.differences(SPLIT, ps.build(tmp_path)) == [
        f"{image}: sha256 {SPLIT['crops'][image]['sha256']} recorded, {ps.sha256(ikea / 'images' / image)} now"]
    with pytest.raises(ps.PhotoSplitError, match=image):
        ps.side_entries(tmp_path, "test")
    assert len(ps.side_entries(tmp_path, "development")) == SPLIT["counts"]["development"]
    run = subprocess.run([sys.executable, "-m", "dev.eval.photo_split", "--photos", str(tmp_path)],
                         capture_output=True, text=True, cwd=ROOT)
    assert run.returncode == 2 and run.stderr.startswith("error: ") and image in run.stderr
    assert "Traceback" not in run.stderr


@needs_photos
def test_the_evaluation_draws_each_side_from_its_own_photos():
    from dev.build.photo_objects import IKEA_CATEGORIES, IKEA_MODEL_IDS
    from dev.eval import colorize

    categories = set(IKEA_CATEGORIES.values()) | set(IKEA_MODEL_IDS.values())
    drawn = {}
    for side in ps.SIDES:
        picked, pool = colorize.ikea_photos(PHOTOS, 48, categories, 0, side)
        assert len(picked) == 48 and pool["crops"] == SPLIT["counts"][side]
        assert {SPLIT["crops"][path.name]["side"] for path, _ in picked} == {side}
        drawn[side] = {SPLIT["crops"][path.name]["product"] for path, _ in picked}
    assert not drawn["test"] & drawn["development"]


@needs_photos
def test_review_sheets_and_the_quick_build_see_development_crops_only():
    from dev.build import photo_objects

    jobs = photo_objects.find_jobs(PHOTOS)
    for kept in (photo_objects.development_jobs(jobs), photo_objects.quick_jobs(jobs)):
        ikea = [j for j in kept if j.dataset == "ikea"]
        assert ikea and {SPLIT["crops"][j.image.name]["side"] for j in ikea} == {"development"}
        assert any(j.dataset == "coco" for j in kept)
    assert sum(j.dataset == "ikea" for j in photo_objects.development_jobs(jobs)) == SPLIT["counts"]["development"]
