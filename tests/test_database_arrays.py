"""The image objects load from image_objects.npz exactly as from image_objects.json, and only when they may."""

import io
import json
import shutil
from pathlib import Path

import numpy as np
import pytest

from furniture_colorizer.core import database_arrays
from furniture_colorizer.core.database import Database, DatabaseError
from furniture_colorizer.core.palette import srgb_to_lab

DATABASE = Path(__file__).resolve().parents[1] / "database"
FILES = ("manifest.json", "image_objects.json", "scene_records.json", "models.json", database_arrays.FILE)


@pytest.fixture
def copy(tmp_path):
    for name in FILES:
        shutil.copyfile(DATABASE / name, tmp_path / name)
    shutil.copytree(DATABASE / "thumbs", tmp_path / "thumbs")
    return tmp_path


def _from_json(folder: Path) -> Database:
    manifest = json.loads((folder / "manifest.json").read_text())
    manifest.pop("arrays")
    (folder / "manifest.json").write_text(json.dumps(manifest))
    return Database.load(folder)


def _same_palette(a, b):
    assert a.colors.dtype == b.colors.dtype and a.colors.tobytes() == b.colors.tobytes()
    assert a.weights.dtype == b.weights.dtype and a.weights.tobytes() == b.weights.tobytes()
    assert a.lab.tobytes() == b.lab.tobytes()


def test_the_arrays_give_the_json_records_bit_for_bit(copy):
    arrays = Database.load(copy)
    first = next(iter(arrays.image_objects.values()))
    assert "lab" in first.palette.__dict__  # came from the arrays: stored, not converted on load
    parsed = _from_json(copy)
    assert "lab" not in next(iter(parsed.image_objects.values())).palette.__dict__
    assert list(arrays.image_objects) == list(parsed.image_objects)
    for ident, a in arrays.image_objects.items():
        b = parsed.image_objects[ident]
        assert (a.source, a.category, a.split, a.thumbnail, a.licence, a.origin) == \
               (b.source, b.category, b.split, b.thumbnail, b.licence, b.origin)
        _same_palette(a.palette, b.palette)
        assert len(a.parts) == len(b.parts)
        for p, q in zip(a.parts, b.parts):
            assert (p.roles, p.material_category, p.area, p.centroid_y, p.extent_y) == \
                   (q.roles, q.material_category, q.area, q.centroid_y, q.extent_y)
            _same_palette(p.palette, q.palette)


def test_the_stored_cielab_is_the_conversion_of_each_palette():
    with np.load(DATABASE / database_arrays.FILE, allow_pickle=False) as npz:
        rgb, lab = npz["palette_rgb8"] / 255.0, npz["palette_lab"]
    assert all(srgb_to_lab(rgb[k]).tobytes() == lab[k].tobytes() for k in range(len(rgb)))


def test_the_shipped_arrays_are_generated_from_the_shipped_json():
    """`python -m dev.build.database --arrays-only` (and `make database`) made them from this very JSON."""
    manifest = json.loads((DATABASE / "manifest.json").read_text())
    entry = manifest["arrays"]["image_objects"]
    assert entry["source_sha256"] == database_arrays.sha256_of((DATABASE / "image_objects.json").read_bytes())
    assert entry["sha256"] == database_arrays.sha256_of((DATABASE / entry["file"]).read_bytes())
    records = json.loads((DATABASE / "image_objects.json").read_text())["image_objects"]
    built = database_arrays.arrays_of(records)
    with np.load(DATABASE / entry["file"], allow_pickle=False) as npz:
        assert sorted(npz.files) == sorted(built)
        for key, value in built.items():
            assert npz[key].dtype == value.dtype and np.array_equal(npz[key], value), key


def test_an_edited_json_is_read_instead_of_stale_arrays(copy):
    path = copy / "image_objects.json"
    data = json.loads(path.read_text())
    data["image_objects"][0]["licence"] = "edited after the build"
    path.write_text(json.dumps(data))
    first = Database.load(copy).image_objects[data["image_objects"][0]["id"]]
    assert first.licence == "edited after the build"
    data["image_objects"][0]["category"] = "spaceship"
    path.write_text(json.dumps(data))
    with pytest.raises(DatabaseError, match="unknown category"):
        Database.load(copy)


def test_damaged_arrays_are_refused(copy):
    path = copy / database_arrays.FILE
    data = bytearray(path.read_bytes())
    data[len(data) // 2] ^= 0xFF
    path.write_bytes(bytes(data))
    with pytest.raises(DatabaseError, match="damaged"):
        Database.load(copy)


def _replace_arrays(folder: Path, change):
    """Arrays changed by `change(columns)`, written with a manifest that vouches for them."""
    with np.load(folder / database_arrays.FILE, allow_pickle=False) as npz:
        columns = {k: npz[k] for k in npz.files}
    change(columns)
    buffer = io.BytesIO()
    np.savez(buffer, **columns)
    (folder / database_arrays.FILE).write_bytes(buffer.getvalue())
    manifest = json.loads((folder / "manifest.json").read_text())
    manifest["arrays"]["image_objects"] = database_arrays.file_entry(
        (folder / "image_objects.json").read_bytes(), buffer.getvalue())
    (folder / "manifest.json").write_text(json.dumps(manifest))


def _set(key, index, value):
    def change(columns):
        columns[key] = columns[key].copy()
        columns[key][index] = value
    return change


@pytest.mark.parametrize("change,message", [
    (lambda c: c.update(category_values=np.array(["spaceship"] + list(c["category_values"][1:]))),
     "unknown category"),
    (_set("part_area", 0, 7.0), "not within 0..1"),
    (_set("palette_lab", (0, 0, 0), np.nan), "not finite"),
    (_set("thumbnail", 0, "../../../etc/passwd"), "inside the database"),
    (_set("category_codes", 0, 999), "do not index"),
    (lambda c: c.pop("palette_weights"), "lacks the columns"),
    (lambda c: c.update(id=np.array([c["id"][0]] * len(c["id"]))), "appears twice"),
])
def test_hostile_arrays_with_a_matching_hash_are_refused(copy, change, message):
    _replace_arrays(copy, change)
    with pytest.raises(DatabaseError, match=message):
        Database.load(copy)


def test_truncated_arrays_with_a_matching_hash_are_refused(copy):
    data = (copy / database_arrays.FILE).read_bytes()[:100_000]
    (copy / database_arrays.FILE).write_bytes(data)
    manifest = json.loads((copy / "manifest.json").read_text())
    manifest["arrays"]["image_objects"] = database_arrays.file_entry((copy / "image_objects.json").read_bytes(), data)
    (copy / "manifest.json").write_text(json.dumps(manifest))
    with pytest.raises(DatabaseError, match="corrupt or truncated"):
        Database.load(copy)


def test_a_pickle_inside_the_arrays_is_refused_not_run(copy, tmp_path):
    marker = tmp_path / "executed"

    class Payload:
        def __reduce__(self):
            import os
            return os.system, (f"touch {marker}",)

    _replace_arrays(copy, lambda c: c.update(origin=np.array([Payload()] * len(c["origin"]), dtype=object)))
    with pytest.raises(DatabaseError, match="corrupt"):
        Database.load(copy)
    assert not marker.exists()
