"""core/photo_parts.py and dev/build/photo_objects.py on the real photos in the data folder (dev.paths.PHOTOS).

The photos are read where they are; nothing is copied into the repository.
Tests that need them or OpenCV are skipped when either is missing.
"""

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from dev.paths import PHOTOS, ROOT
from furniture_colorizer.core import photo_parts as pp
from furniture_colorizer.core.palette import Palette, srgb_to_lab

COCO = PHOTOS / "coco_indoor"
IKEA = PHOTOS / "ikea" / "images"

needs_photos = pytest.mark.skipif(not PHOTOS.is_dir(), reason="the shared photos are not on this machine")
try:
    import cv2  # noqa: F401

    HAVE_CV2 = True
except ImportError:
    HAVE_CV2 = False
needs_cv2 = pytest.mark.skipif(not HAVE_CV2, reason="OpenCV (opencv-python-headless) is not installed")


def _load(path: Path) -> np.ndarray:
    from PIL import Image

    with Image.open(path) as im:
        return np.asarray(im.convert("RGB"), dtype=np.float64) / 255.0


def _coco_polygon(stem: str, line: int) -> tuple:
    """(image, class id, (N, 2) pixel points) of one YOLO label line."""
    image = _load(COCO / "images" / f"{stem}.jpg")
    h, w = image.shape[:2]
    values = (COCO / "labels" / f"{stem}.txt").read_text().splitlines()[line].split()
    points = np.asarray(values[1:], dtype=np.float64).reshape(-1, 2) * (w, h)
    return image, int(values[0]), points


def _shoelace(points: np.ndarray) -> float:
    x, y = points[:, 0], points[:, 1]
    return 0.5 * abs(np.dot(x, np.roll(y, -1)) - np.dot(y, np.roll(x, -1)))


# --- polygons ---------------------------------------------------------------------------

def test_polygon_mask_takes_the_pixels_whose_centres_are_inside():
    # a 4 x 3 rectangle from (1, 1) to (5, 4): columns 1-4, rows 1-3
    mask = pp.polygon_mask((6, 7), [(1, 1), (5, 1), (5, 4), (1, 4)])
    expected = np.zeros((6, 7), dtype=bool)
    expected[1:4, 1:5] = True
    np.testing.assert_array_equal(mask, expected)
    # a triangle below the diagonal x = y: row r spans x in [0, r + 0.5), so it holds the r pixels
    # whose centres are left of the diagonal (centres on it fall out by the half-open rule)
    for order in (1, -1):  # either winding
        tri = pp.polygon_mask((10, 10), [(0, 0), (10, 10), (0, 10)][::order])
        assert [int(n) for n in tri.sum(axis=1)] == list(range(10))
        assert tri[9, :9].all() and not tri[9, 9]


@needs_photos
def test_coco_polygon_mask_matches_the_polygon_area_and_an_independent_rasteriser():
    from PIL import Image, ImageDraw

    image, cls, points = _coco_polygon("000000000133", 0)  # the bed
    assert cls == 59
    h, w = image.shape[:2]
    mask = pp.polygon_mask((h, w), points)
    assert abs(mask.sum() - _shoelace(points)) / _shoelace(points) < 0.005
    drawn = Image.new("L", (w, h), 0)
    ImageDraw.Draw(drawn).polygon([tuple(p) for p in points], fill=1)
    other = np.asarray(drawn).astype(bool)
    assert (mask & other).sum() / (mask | other).sum() > 0.99
    # the bed is in the lower right of the photo, not the upper left
    x0, y0, x1, y1 = pp.bbox_of(mask)
    assert x1 > 0.9 * w and y1 > 0.8 * h


@needs_photos
def test_polygon_object_keeps_its_mask_and_reports_it_in_photo_coordinates():
    image, _, points = _coco_polygon("000000000514", 0)  # a bed filling much of the photo
    h, w = image.shape[:2]
    mask = pp.polygon_mask((h, w), points)
    data = pp.analyse_object(image, mask=mask, seed=0)
    assert data["method"] == "mask"
    assert data["mask"]["area_fraction"] == pytest.approx(mask.mean(), rel=0.03)
    x0, y0, x1, y1 = pp.bbox_of(mask)
    np.testing.assert_allclose(data["mask"]["bbox"], [x0 / w, y0 / h, x1 / w, y1 / h], atol=0.01)
    assert 1 <= len(data["parts"]) <= pp.MAX_PARTS
    assert sum(p["area"] for p in data["parts"]) == pytest.approx(1.0, abs=1e-3)


# --- GrabCut --------------------------------------------------------------------------------

@needs_photos
@needs_cv2
def test_grabcut_on_an_ikea_crop_finds_the_bed_and_leaves_the_room():
    image = _load(IKEA / "00000409_001.jpg")  # a MALM bed with white bedding in a darker room
    seg = pp.segment_object(image, seed=0)
    assert seg.method.startswith("grabcut")
    assert 0.25 < seg.mask.mean() < 0.7  # the bed fills much of the crop, not all of it
    lightness = srgb_to_lab(seg.image)[..., 0]
    assert lightness[seg.mask].mean() > lightness[~seg.mask].mean() + 20
    x0, y0, x1, y1 = pp.bbox_of(seg.mask)
    h, w = seg.mask.shape
    assert abs((x0 + x1) / 2 - w / 2) < 0.15 * w and abs((y0 + y1) / 2 - h / 2) < 0.15 * h


@needs_photos
@needs_cv2
@pytest.mark.parametrize("stem, line", [("000000000283", 2), ("000000000446", 9)])  # a chair, a sofa
def test_grabcut_in_a_box_agrees_with_the_coco_polygon(stem, line):
    # The polygons are the only true masks among the photos; a box cut 5% wider
    # than each plays an IKEA crop. Over all 34 such boxes GrabCut scores
    # precision 0.62 / recall 0.65 (photo_objects.py --eval-grabcut); on these
    # two it does well, and a change that breaks it shows here.
    image, _, points = _coco_polygon(stem, line)
    h, w = image.shape[:2]
    truth = pp.polygon_mask((h, w), points)
    x0, y0, x1, y1 = pp.bbox_of(truth)
    px, py = (x1 - x0) // 20, (y1 - y0) // 20
    box = (max(0, x0 - px), max(0, y0 - py), min(w, x1 + px), min(h, y1 + py))
    seg = pp.segment_object(image, box=box, seed=0)
    crop_truth = truth[box[1]:box[3], box[0]:box[2]].astype(np.float64)
    crop_truth = pp.resize_area(crop_truth, seg.mask.shape) >= 0.5
    precision = (seg.mask & crop_truth).sum() / seg.mask.sum()
    recall = (seg.mask & crop_truth).sum() / crop_truth.sum()
    assert precision > crop_truth.mean() + 0.1  # better than taking the whole box
    assert precision > 0.75 and recall > 0.75


@needs_photos
@needs_cv2
def test_grabcut_seeding_beats_the_whole_box_over_all_coco_boxes():
    # The seeding (core certain, strip room only where its colour is not the
    # core's) against the alternatives it replaced: the strip all room had
    # recall 0.45, a plain rectangle 0.10. Takes about half a minute.
    from dev.build import photo_objects

    result = photo_objects.eval_grabcut(PHOTOS)
    assert result["objects"] >= 30
    assert result["grabcut"]["precision"] > result["whole_box"]["precision"] + 0.08
    assert result["grabcut"]["recall"] > 0.6


@needs_cv2
def test_grabcut_is_deterministic():
    rng = np.random.default_rng(2)
    image = rng.normal(0.45, 0.08, (90, 80, 3)).clip(0, 1)
    image[15:80, 15:65] = [0.7, 0.2, 0.15] + rng.normal(0, 0.03, (65, 50, 3))
    a = pp.analyse_object(image.clip(0, 1), seed=3)
    b = pp.analyse_object(image.clip(0, 1), seed=3)
    assert a == b
    assert 0.3 < a["mask"]["area_of_box"] < 0.6  # the red block is 0.45 of the crop


# --- rejection ---------------------------------------------------------------------------

@needs_cv2
def test_a_uniform_image_is_rejected_with_a_clear_reason():
    blank = np.full((120, 90, 3), 0.8)
    with pytest.raises(pp.PhotoObjectError) as err:
        pp.segment_object(blank)
    assert err.value.reason == "uniform"
    assert "one colour" in str(err.value)
    # sensor noise on a blank wall is still blank
    noisy = blank + np.random.default_rng(0).normal(0, 0.003, blank.shape)
    with pytest.raises(pp.PhotoObjectError) as err:
        pp.segment_object(noisy)
    assert err.value.reason == "uniform"


def test_an_empty_or_tiny_mask_is_rejected():
    image = np.random.default_rng(0).random((100, 100, 3))
    with pytest.raises(pp.PhotoObjectError) as err:
        pp.segment_object(image, mask=np.zeros((100, 100), dtype=bool))
    assert err.value.reason == "too_small"
    tiny = np.zeros((100, 100), dtype=bool)
    tiny[10:20, 10:20] = True
    with pytest.raises(pp.PhotoObjectError) as err:
        pp.segment_object(image, mask=tiny)
    assert err.value.reason == "too_small" and "pixels" in str(err.value)


def test_a_mask_in_pieces_is_rejected_as_fragmented():
    image = np.random.default_rng(0).random((100, 100, 3))
    pieces = np.zeros((100, 100), dtype=bool)
    for i in range(4):  # four equal squares, none the object
        pieces[5 + 25 * i:25 + 25 * i, 5 + 25 * i:25 + 25 * i] = True
    with pytest.raises(pp.PhotoObjectError) as err:
        pp.segment_object(image, mask=pieces)
    assert err.value.reason == "fragmented"


def test_a_missing_opencv_is_a_clear_error_only_where_grabcut_is_needed():
    code = (
        "import sys; sys.modules['cv2'] = None\n"  # what an environment without OpenCV looks like
        "import dev\n"  # loads the repository as furniture_colorizer
        "import numpy as np\n"
        "from furniture_colorizer.core import photo_parts as pp\n"
        "image = np.random.default_rng(0).random((60, 60, 3))\n"
        "mask = np.zeros((60, 60), bool); mask[10:50, 10:50] = True\n"
        "pp.analyse_object(image, mask=mask)\n"
        "try:\n"
        "    pp.segment_object(image)\n"
        "except pp.PhotoObjectError as e:\n"
        "    print(e.reason, e)\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True, cwd=ROOT).stdout
    assert out.startswith("no_opencv") and "opencv-python-headless" in out


# --- parts -----------------------------------------------------------------------------------

def _object_on_noise(top_color, bottom_color, top_rows, rng):
    """A 60-px-wide object, rows 20-110, over a noisy gray room: `top_rows` rows of one colour above another."""
    image = rng.normal(0.5, 0.05, (120, 100, 3))
    mask = np.zeros((120, 100), dtype=bool)
    mask[20:110, 20:80] = True
    image[20:20 + top_rows, 20:80] = top_color
    image[20 + top_rows:110, 20:80] = bottom_color
    image[mask] += rng.normal(0, 0.02, (mask.sum(), 3))
    return image.clip(0, 1), mask


def test_a_two_colour_object_has_two_parts_with_their_areas_and_vertical_order():
    rng = np.random.default_rng(0)
    image, mask = _object_on_noise((0.8, 0.15, 0.1), (0.15, 0.25, 0.7), 27, rng)  # red cushion over blue
    data = pp.analyse_object(image, mask=mask, seed=0)
    parts = data["parts"]
    assert len(parts) == 2
    big, small = parts  # largest first
    assert big["area"] == pytest.approx(63 / 90, abs=0.02)
    assert small["area"] == pytest.approx(27 / 90, abs=0.02)
    assert small["centroid_y"] > 0.8 > 0.4 > big["centroid_y"]  # red on top, blue below
    assert small["y_range"] == pytest.approx([0.7, 1.0], abs=0.03)
    assert big["extent_y"] == pytest.approx(0.7, abs=0.03)
    assert srgb_to_lab(Palette.from_json(small["palette"]).colors[0])[1] > 40  # the top part is red
    assert srgb_to_lab(Palette.from_json(big["palette"]).colors[0])[2] < -30  # the bottom one blue
    whole = data["palette"]
    assert len(whole["colors"]) == 5 and 0 < sum(whole["weights"]) <= 1.0 + 1e-6


def test_shading_does_not_split_one_material_into_parts():
    rng = np.random.default_rng(0)
    image, mask = _object_on_noise((0.2, 0.3, 0.8), (0.2, 0.3, 0.8), 45, rng)
    light = np.linspace(1.0, 0.55, 120)[:, None, None]  # lit from above, darker towards the floor
    image = np.where(mask[..., None], image * light, image).clip(0, 1)
    data = pp.analyse_object(image, mask=mask, seed=0)
    assert len(data["parts"]) == 1 and data["parts"][0]["area"] == pytest.approx(1.0)


def test_black_and_white_are_two_parts_although_they_share_a_chromaticity():
    rng = np.random.default_rng(1)
    image, mask = _object_on_noise((0.92, 0.92, 0.9), (0.06, 0.06, 0.06), 45, rng)
    assert len(pp.analyse_object(image, mask=mask, seed=0)["parts"]) == 2


# --- the build tool --------------------------------------------------------------------------

def _summary(stdout: str) -> dict:
    """The JSON summary the build prints last, after its log lines."""
    return json.loads(stdout[stdout.index("\n{\n") + 1:])


@needs_photos
@needs_cv2
def test_quick_build_writes_objects_scenes_and_resumes_from_its_cache(tmp_path):
    cmd = [sys.executable, "-m", "dev.build.photo_objects",
           "--quick", "--out", str(tmp_path), "--jobs", "1", "--review", "2"]
    first = subprocess.run(cmd, capture_output=True, text=True, check=True, cwd=ROOT)
    summary = _summary(first.stdout)
    objects = json.loads((tmp_path / "image_objects.json").read_text())
    scenes = json.loads((tmp_path / "scene_records.json").read_text())
    assert objects["schema"] == "furniture_colorizer.photo_objects" and objects["schema_version"] == 1
    assert summary["objects"] == len(objects["objects"]) > 0
    ids = [o["id"] for o in objects["objects"]]
    assert ids == sorted(ids) and len(set(ids)) == len(ids)
    for obj in objects["objects"]:
        assert obj["source"] == "photo" and obj["dataset"] in ("ikea", "coco")
        assert (PHOTOS / obj["photo"]).is_file() and not Path(obj["photo"]).is_absolute()
        assert obj["licence"] and obj["parts"] and len(obj["palette"]["colors"]) == 5
    by_id = {o["id"]: o for o in objects["objects"]}
    assert scenes["scenes"], "the quick build takes whole room photos, so it has scenes"
    for scene in scenes["scenes"]:
        assert len(scene["objects"]) >= 2
        for member in scene["objects"]:
            assert by_id[member["id"]]["scene"] == scene["id"]
            assert member["palette"] == by_id[member["id"]]["palette"]
    assert list((tmp_path / "review").glob("*.png"))
    # a rerun redoes nothing and writes the same objects
    second = subprocess.run(cmd[:-2] + ["--review", "0"], capture_output=True, text=True, check=True, cwd=ROOT)
    again = _summary(second.stdout)
    assert again["from_cache"] == again["photos"] == summary["photos"]
    assert json.loads((tmp_path / "image_objects.json").read_text()) == objects


@needs_photos
@needs_cv2
def test_an_unreadable_photo_is_skipped_and_counted_not_a_crashed_build(tmp_path):
    photos = tmp_path / "photos"
    (photos / "ikea" / "images").mkdir(parents=True)
    (photos / "ikea" / "images" / "00000409_001.jpg").symlink_to(IKEA / "00000409_001.jpg")
    (photos / "ikea" / "images" / "00000409_002.jpg").write_bytes(b"not a JPEG")
    (photos / "ikea" / "objects.json").write_text(json.dumps([
        {"image": "00000409_001.jpg", "source_photo": "00000409", "model_id": 14, "ikea_model": "IKEA_bed_MALM"},
        {"image": "00000409_002.jpg", "source_photo": "00000409", "model_id": 171, "ikea_model": "IKEA_table_LACK"},
        {"image": "00000409_003.jpg", "source_photo": "00000409", "model_id": 171, "ikea_model": "IKEA_table_LACK"},
    ]))
    out = tmp_path / "out"
    run = subprocess.run([sys.executable, "-m", "dev.build.photo_objects", "--photos",
                          str(photos), "--out", str(out), "--jobs", "1", "--review", "0"],
                         capture_output=True, text=True, check=True, cwd=ROOT)
    summary = _summary(run.stdout)
    assert summary["objects"] == 1 and summary["skipped"] == {"ikea/unreadable": 2}
    assert "skip photo-ikea-00000409_002 (side_table): unreadable" in run.stdout
    objects = json.loads((out / "image_objects.json").read_text())["objects"]
    assert [o["category"] for o in objects] == ["bed"] and objects[0]["scene"] is None  # alone in its room
    assert json.loads((out / "scene_records.json").read_text())["scenes"] == []


def test_a_refined_mask_finds_the_parts_again_inside_it_in_the_same_crop():
    rng = np.random.default_rng(0)
    image, mask = _object_on_noise((0.8, 0.15, 0.1), (0.15, 0.25, 0.7), 27, rng)
    # the first mask also took in a green rug beside the object: three parts
    image[20:110, 80:95] = (0.1, 0.6, 0.2)
    wide = mask.copy()
    wide[20:110, 80:95] = True
    first = pp.segment_object(image, mask=wide, box=(0, 0, 100, 120), seed=0)
    assert first.labels.max() + 1 == 3
    refined_mask = np.zeros_like(first.mask)
    x0, y0 = first.source_box[:2]
    refined_mask[20 - y0:110 - y0, 20 - x0:80 - x0] = True
    refined = pp.with_mask(first, refined_mask, seed=0)
    assert refined.image is first.image and refined.source_box == first.source_box
    assert refined.labels.max() + 1 == 2 and (refined.labels[~refined_mask] == -1).all()
    assert refined.method.endswith("refined")
    with pytest.raises(pp.PhotoObjectError):
        pp.with_mask(first, refined_mask[1:], seed=0)


def test_a_box_outside_the_photo_or_of_no_size_is_refused_with_a_clear_message():
    pp.check_box((10, 20, 110, 220), (300, 200))  # 100 x 200 inside a 200 x 300 photo
    with pytest.raises(pp.PhotoObjectError, match=r"from \(150, 20\) to \(250, 220\) reaches outside the 200x300"):
        pp.check_box((150, 20, 250, 220), (300, 200, 3))
    with pytest.raises(pp.PhotoObjectError, match="has no size"):
        pp.check_box((10, 20, 10, 220), (300, 200))


def test_a_mask_along_the_photos_edge_touches_it_and_a_drawn_box_is_no_edge():
    mask = np.zeros((60, 80), bool)
    mask[20:40, 30:50] = True  # well inside
    assert pp.edges_touched(mask, (0, 0, 80, 60), (60, 80)) == ()
    mask[25:35, 0:30] = True   # a floor strip reaching the left side: 10 of 60 rows
    assert pp.edges_touched(mask, (0, 0, 80, 60), (60, 80)) == ("left",)
    # the same mask in a crop whose left side is inside the photo: the object only fills the box there
    assert pp.edges_touched(mask, (40, 0, 120, 60), (60, 200)) == ()
    mask[25:28, 50:80] = True  # 3 of 60 rows reach the right side: under EDGE_SHARE, a stray row of pixels
    assert pp.edges_touched(mask, (0, 0, 80, 60), (60, 80)) == ("left",)


def test_separate_pieces_count_only_pieces_of_a_real_share():
    mask = np.zeros((60, 80), bool)
    mask[10:50, 5:35] = True
    assert pp.separate_pieces(mask) == 1
    mask[10:50, 45:70] = True
    mask[55:57, 75:77] = True  # a speck
    assert pp.separate_pieces(mask) == 2
    assert pp.separate_pieces(np.zeros((5, 5), bool)) == 0
