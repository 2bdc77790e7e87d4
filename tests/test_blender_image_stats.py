"""bridge/materials.image_stats keeps what it computed in a file: read back, the same statistics exactly."""

import os
import shutil

import numpy as np
import pytest

bpy = pytest.importorskip("bpy")

from furniture_colorizer.bridge import library, materials  # noqa: E402
from furniture_colorizer.core import recolour  # noqa: E402

pytestmark = pytest.mark.blender


def _pixel_by_pixel(image):
    pixels = np.empty(len(image.pixels), dtype=np.float32)
    image.pixels.foreach_get(pixels)
    rgb = pixels.reshape(-1, image.channels)[:, :3].astype(np.float64)
    return recolour.TextureStats.of_linear_pixels(rgb if image.is_float else recolour.srgb_to_linear(rgb))


def _same(a, b):
    assert np.array_equal(a.mean, b.mean) and a.mean.dtype == b.mean.dtype
    assert a.luminance_mean == b.luminance_mean and a.luminance_std == b.luminance_std


@pytest.fixture
def stats_file(tmp_path, monkeypatch):
    path = tmp_path / materials.STATS_FILE
    monkeypatch.setattr(materials, "_stats_path", lambda: path)
    monkeypatch.setattr(materials, "_stats_disk", None)
    monkeypatch.setattr(materials, "_stats_memo", {})
    return path


def _forget(monkeypatch):
    """A new session: nothing in memory, the file read again."""
    monkeypatch.setattr(materials, "_stats_disk", None)
    monkeypatch.setattr(materials, "_stats_memo", {})


def test_statistics_read_back_from_the_file_equal_the_computed_ones(empty_scene, stats_file, monkeypatch):
    swatches = sorted(library.get_library().swatches, key=lambda s: s.id)[::97]
    images = [bpy.data.images.load(str(s.image_path), check_existing=True) for s in swatches]
    computed = [materials.image_stats(image) for image in images]
    for image, stats in zip(images, computed):
        _same(stats, _pixel_by_pixel(image))
    assert len(stats_file.read_text().splitlines()) == len(images)
    _forget(monkeypatch)
    monkeypatch.setattr(recolour.TextureStats, "of_linear_pixels", None)  # not computed again: read back
    for image, stats in zip(images, computed):
        _same(materials.image_stats(image), stats)


def test_a_changed_file_is_computed_again_and_a_damaged_line_ignored(empty_scene, stats_file, monkeypatch, tmp_path):
    swatch = sorted(library.get_library().swatches, key=lambda s: s.id)[0]
    copy = tmp_path / ("copy" + swatch.image_path.suffix)
    shutil.copyfile(swatch.image_path, copy)
    image = bpy.data.images.load(str(copy))
    first = materials.image_stats(image)
    # Another picture under the same name: its modification time (and size) tell it apart.
    other = sorted(library.get_library().swatches, key=lambda s: s.id)[-1]
    shutil.copyfile(other.image_path, copy)
    os.utime(copy, ns=(os.stat(copy).st_atime_ns, os.stat(copy).st_mtime_ns + 10**9))
    bpy.data.images.remove(image)
    _forget(monkeypatch)
    with open(stats_file, "a") as out:
        out.write("not json\n")
    image = bpy.data.images.load(str(copy))
    second = materials.image_stats(image)
    _same(second, _pixel_by_pixel(image))
    assert not np.array_equal(first.mean, second.mean)


def test_the_file_is_compacted_to_the_files_still_as_they_were(empty_scene, stats_file, monkeypatch, tmp_path):
    swatches = sorted(library.get_library().swatches, key=lambda s: s.id)[:3]
    images = [bpy.data.images.load(str(s.image_path), check_existing=True) for s in swatches]
    computed = [materials.image_stats(image) for image in images]
    live = stats_file.read_text().splitlines()
    gone = tmp_path / "gone.png"
    stale = [materials._stats_line(f"{gone}|{k}|10|(4, 4)|4|False|sRGB|5.0.1", computed[0]) for k in range(20)]
    stats_file.write_text("\n".join(stale[:10] + live + stale[10:]) + "\n")
    monkeypatch.setattr(materials, "STATS_CAPACITY", 16)
    _forget(monkeypatch)
    monkeypatch.setattr(recolour.TextureStats, "of_linear_pixels", None)  # the live ones are read back
    for image, stats in zip(images, computed):
        _same(materials.image_stats(image), stats)
    assert stats_file.read_text().splitlines() == live


def test_one_file_reached_by_two_paths_is_one_entry(empty_scene, stats_file, tmp_path):
    swatch = sorted(library.get_library().swatches, key=lambda s: s.id)[0]
    folder = tmp_path / "swatches"
    folder.mkdir()
    shutil.copyfile(swatch.image_path, folder / swatch.image_path.name)
    (tmp_path / "other").mkdir()
    roundabout = tmp_path / "other" / ".." / "swatches" / swatch.image_path.name
    for path in (folder / swatch.image_path.name, roundabout):
        materials.image_stats(bpy.data.images.load(str(path), check_existing=False))
    assert len(stats_file.read_text().splitlines()) == 1
