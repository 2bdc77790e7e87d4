"""Reading image files and user folders: bit depths, alpha, grayscale, size limits, custom library paths.

Every image here is a real file the test writes (8-bit ones with Pillow,
16-bit PNGs with the small writer below), read by the real Blender.
"""

import json
import os
import struct
import subprocess
import sys
import zlib
from pathlib import Path

import numpy as np
import pytest

bpy = pytest.importorskip("bpy")

from furniture_colorizer.bridge import images, library  # noqa: E402
from furniture_colorizer.core import palette, photo_parts  # noqa: E402
from furniture_colorizer.core.errors import ColorizerError, PaletteError, TextureLibraryError  # noqa: E402

pytestmark = pytest.mark.blender

ROOT = Path(__file__).resolve().parents[1]
ONE_LEVEL = 1 / 255


def write_png16(path: Path, array) -> Path:
    """A 16-bit PNG of a uint16 array (H, W) gray, (H, W, 2) gray+alpha, (H, W, 3) RGB or (H, W, 4) RGBA."""
    arr = np.asarray(array, dtype=">u2")
    if arr.ndim == 2:
        arr = arr[..., None]
    height, width, channels = arr.shape
    color_type = {1: 0, 2: 4, 3: 2, 4: 6}[channels]
    raw = b"".join(b"\x00" + arr[row].tobytes() for row in range(height))  # filter type 0 on every row

    def chunk(tag: bytes, data: bytes) -> bytes:
        return struct.pack(">I", len(data)) + tag + data + struct.pack(">I", zlib.crc32(tag + data))

    header = struct.pack(">IIBBBBB", width, height, 16, color_type, 0, 0, 0)
    path.write_bytes(b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", header) + chunk(b"IDAT", zlib.compress(raw))
                     + chunk(b"IEND", b""))
    return path


def photo_like(height=60, width=90) -> np.ndarray:
    """An 8-bit RGB image with mid tones: a beige wall, a wooden floor, a teal chair with a dark seat."""
    y, x = np.mgrid[0:height, 0:width]
    img = np.empty((height, width, 3), np.float64)
    img[:] = (214, 200, 176)
    img[y > 0.7 * height] = (150, 104, 66)
    chair = (abs(x - width / 2) < width * 0.2) & (y > 0.2 * height) & (y < 0.8 * height)
    img[chair] = (42, 120, 128)
    img[chair & (y > 0.55 * height)] = (60, 52, 70)
    img += 10 * np.sin(x / 3.0)[..., None]  # a little texture, so no colour is exactly flat
    return np.clip(np.round(img), 0, 255).astype(np.uint8)


def save8(path: Path, array, mode=None) -> Path:
    from PIL import Image

    Image.fromarray(np.asarray(array, np.uint8), mode).save(path)
    return path


def _is_float_in_blender(path: Path) -> bool:
    image = bpy.data.images.load(str(path), check_existing=False)
    try:
        image.size[:]
        return image.is_float
    finally:
        bpy.data.images.remove(image)


def _scene_state():
    return (
        sorted(m.name for m in bpy.data.materials),
        sorted(i.name for i in bpy.data.images),
        {o.name: [s.material.name if s.material else None for s in o.material_slots] for o in bpy.data.objects},
        tuple(tuple(c) for c in bpy.context.scene.fcol.theme()),
    )


# --- bit depths, alpha, grayscale ------------------------------------------------------


@pytest.mark.parametrize("channels", [1, 2, 3, 4], ids=["gray", "gray_alpha", "rgb", "rgba"])
def test_a_16_bit_png_reads_as_its_8_bit_version(tmp_path, channels):
    rgb = photo_like()
    alpha = np.where(np.arange(rgb.shape[1]) < rgb.shape[1] // 2, 255, 37).astype(np.uint8)
    alpha = np.broadcast_to(alpha, rgb.shape[:2])
    gray = rgb[..., 1]
    eight = {1: gray, 2: np.dstack([gray, alpha]), 3: rgb, 4: np.dstack([rgb, alpha])}[channels]
    mode = {1: "L", 2: "LA", 3: "RGB", 4: "RGBA"}[channels]
    path8 = save8(tmp_path / f"{mode}8.png", eight, mode)
    path16 = write_png16(tmp_path / f"{mode}16.png", eight.astype(np.uint16) * 257)
    assert _is_float_in_blender(path16) and not _is_float_in_blender(path8)  # Blender's two kinds of buffer

    p8, p16 = images.read_pixels(path8), images.read_pixels(path16)
    assert p8.shape == p16.shape == rgb.shape[:2] + (4,)
    # straight alpha and the stored values, also where the pixel is nearly transparent
    assert np.abs(p16 - p8).max() < ONE_LEVEL
    stored = np.dstack([np.repeat(eight[..., None], 3, 2) if channels == 1 else
                        np.repeat(eight[..., :1], 3, 2) if channels == 2 else eight[..., :3],
                        alpha if channels in (2, 4) else np.full(rgb.shape[:2], 255)]) / 255
    assert np.abs(p8 - stored).max() < 1e-5
    # the same palette (only the visible pixels count where there is alpha)
    pal8, pal16 = palette.extract_palette(p8).colors, palette.extract_palette(p16).colors
    assert palette.palette_distance(pal8, pal16, "lab") / 5 < 0.5
    if channels in (1, 2):
        assert np.ptp(pal16, axis=1).max() < 0.01  # grayscale gives grays


def test_a_16_bit_photo_gives_the_palette_and_parts_of_its_8_bit_version(tmp_path):
    rgb = photo_like()
    p8 = images.read_pixels(save8(tmp_path / "photo.png", rgb))
    p16 = images.read_pixels(write_png16(tmp_path / "photo16.png", rgb.astype(np.uint16) * 257))
    mask = np.zeros(rgb.shape[:2], bool)
    mask[12:48, 27:63] = True
    a8 = photo_parts.analyse_object(p8, mask=mask)
    a16 = photo_parts.analyse_object(p16, mask=mask)
    assert a16["palette"] == a8["palette"]
    assert [p["palette"] for p in a16["parts"]] == [p["palette"] for p in a8["parts"]]


def test_theme_from_a_16_bit_png_is_the_theme_of_its_8_bit_version(empty_scene, tmp_path):
    rgb = photo_like()
    path8 = save8(tmp_path / "theme8.png", rgb)
    path16 = write_png16(tmp_path / "theme16.png", rgb.astype(np.uint16) * 257)
    settings = empty_scene.fcol
    assert bpy.ops.fcol.theme_from_image(filepath=str(path8)) == {"FINISHED"}
    theme8 = np.array(settings.theme())
    assert bpy.ops.fcol.theme_from_image(filepath=str(path16)) == {"FINISHED"}
    theme16 = np.array(settings.theme())
    assert palette.palette_distance(theme8, theme16, "lab") / 5 < 0.5
    # read as linear, the 16-bit theme was far darker than the image
    assert abs(palette.srgb_to_lab(theme16)[:, 0].mean() - palette.srgb_to_lab(theme8)[:, 0].mean()) < 1.0
    assert not [i for i in bpy.data.images if "theme" in i.name]  # nothing left behind


def test_a_jpeg_reads_as_pillow_decodes_it(tmp_path):
    from PIL import Image

    path = tmp_path / "photo.jpg"
    Image.fromarray(photo_like()).save(path, quality=95)
    expected = np.asarray(Image.open(path).convert("RGB"), dtype=np.float64) / 255
    pixels = images.read_pixels(path)
    assert np.abs(pixels[..., :3] - expected).max() < 2 * ONE_LEVEL
    assert np.all(pixels[..., 3] == 1.0)


def write_tiff_tags_unsorted(path: Path, rgb) -> Path:
    """A whole, uncompressed 8-bit RGB TIFF of an (H, W, 3) uint8 array whose directory lists its tags out of
    order: libtiff reads every pixel, warning "Invalid TIFF directory; tags are not sorted in ascending order"."""
    height, width, _ = rgb.shape
    pixels = np.ascontiguousarray(rgb, dtype=np.uint8).tobytes()
    count = 10
    bits_at = 8 + 2 + 12 * count + 4
    data_at = bits_at + 6
    tags = [(257, 3, height), (256, 3, width), (258, 3, bits_at), (259, 3, 1), (262, 3, 2), (273, 4, data_at),
            (277, 3, 3), (278, 3, height), (279, 4, len(pixels)), (284, 3, 1)]  # (tag, type, value): 257 first
    out = b"II*\x00" + struct.pack("<IH", 8, count)
    for tag, kind, value in tags:
        tag_count = 3 if tag == 258 else 1  # BitsPerSample: three values, stored after the directory
        out += struct.pack("<HHI", tag, kind, tag_count)
        out += struct.pack("<I", value) if kind == 4 or tag == 258 else struct.pack("<HH", value, 0)
    path.write_bytes(out + struct.pack("<I", 0) + struct.pack("<HHH", 8, 8, 8) + pixels)
    return path


def test_a_whole_tiff_its_decoder_only_warns_about_is_read(tmp_path, capfd):
    rgb = photo_like()
    path = write_tiff_tags_unsorted(tmp_path / "unsorted.tif", rgb)
    pixels = images.read_pixels(path)
    assert "Invalid TIFF directory; tags are not sorted" in capfd.readouterr().err  # what libtiff warned
    assert np.array_equal(np.round(pixels[..., :3] * 255).astype(np.uint8), rgb)


def test_a_tiff_cut_short_is_refused_by_what_its_decoder_reports(tmp_path):
    from PIL import Image

    whole = tmp_path / "whole.tif"
    Image.fromarray(photo_like()).save(whole, compression="raw")
    cut = tmp_path / "cut.tif"
    cut.write_bytes(whole.read_bytes()[: whole.stat().st_size * 2 // 3])
    with pytest.raises(PaletteError, match="cut.tif is damaged, the decoder says: TIFFReadEncodedStrip: Read error"):
        images.read_pixels(cut)


@pytest.mark.parametrize("line, report", [
    ("Corrupt JPEG data: premature end of data segment", "Corrupt JPEG data: premature end of data segment"),
    ("00:00.321  image.webp       | ERROR Failed to decode image", "ERROR Failed to decode image"),
    ("WebP: Failed to decode image", "WebP: Failed to decode image"),
    ("libpng error: IDAT: Read error: hit end of file in png reader",
     "libpng error: IDAT: Read error: hit end of file in png reader"),
    ("LZWDecode: Not enough data at scanline 4 (short 50 bytes).",
     "LZWDecode: Not enough data at scanline 4 (short 50 bytes)."),
    # warnings about a whole file, and lines of anyone else
    ("TIFFReadDirectoryCheckOrder: Warning, Invalid TIFF directory; tags are not sorted in ascending order.", None),
    ("libpng warning: iCCP: known incorrect sRGB profile", None),
    ("Corrupt JPEG data: bad ICC marker", None),
    ("00:00.016  color_management | ERROR could not find the display 'sRGB'", None),
    ("Error: the add-on failed to save its preferences", None),
])
def test_a_decoders_report_of_damage_is_known_by_its_form_and_level(line, report):
    assert images.damage_report(line) == report


def test_an_exr_holds_linear_light_and_reads_as_srgb(empty_scene, tmp_path):
    height, width = 8, 12
    linear = np.linspace(0.0, 1.0, height * width * 3, dtype=np.float32).reshape(height, width, 3)
    # Written by OpenCV, which stores the values as given: Blender's own EXR save encodes them differently
    # across versions, which would test the fixture instead of the reader.
    os.environ.setdefault("OPENCV_IO_ENABLE_OPENEXR", "1")
    cv2 = pytest.importorskip("cv2")
    assert cv2.imwrite(str(tmp_path / "linear.exr"), linear[..., ::-1].copy())
    pixels = images.read_pixels(tmp_path / "linear.exr")
    srgb = np.where(linear <= 0.0031308, linear * 12.92, 1.055 * linear ** (1 / 2.4) - 0.055)
    assert np.abs(pixels[..., :3] - srgb).max() < ONE_LEVEL
    assert pixels[0, 0, 0] < 0.01 and pixels[-1, -1, 2] > 0.99  # top row first


# --- size ------------------------------------------------------------------------------


def test_a_large_image_is_downscaled_on_load_keeping_its_aspect_and_colours(tmp_path):
    side = 2 * images.MAX_SIDE
    big = np.zeros((side // 2, side, 3), np.uint8)
    big[:, : side // 2] = (200, 30, 30)
    big[:, side // 2:] = (30, 30, 200)
    big[::2, ::2] = (255, 255, 255)  # a fine pattern that averaging 2x2 pixels turns into its mean
    pixels = images.read_pixels(save8(tmp_path / "wide.png", big))
    assert pixels.shape == (images.MAX_SIDE // 2, images.MAX_SIDE, 4)
    left, right = pixels[:, : images.MAX_SIDE // 2 - 2, :3], pixels[:, images.MAX_SIDE // 2 + 2:, :3]
    mean = np.array([200, 30, 30]) * 0.75 / 255 + 0.25
    assert np.abs(left - mean).max() < 0.01  # averaged, not the nearest pixel (white or red)
    assert np.abs(right - mean[::-1]).max() < 0.01
    small = images.read_pixels(tmp_path / "wide.png", max_side=100)
    assert small.shape == (50, 100, 4)


MEASURE = """
import resource, sys, time
import dev  # run from the repository root: loads it as the furniture_colorizer package
import bpy
from furniture_colorizer.bridge import images
from furniture_colorizer.core import palette
blender = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
t = time.perf_counter()
pixels = images.read_pixels(sys.argv[1])
palette.extract_palette(pixels)
print(pixels.shape[0], pixels.shape[1], time.perf_counter() - t,
      resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024 - blender)
"""


def test_an_8000_pixel_photo_is_read_in_bounded_memory(tmp_path):
    from PIL import Image

    y, x = np.mgrid[0:500, 0:500]
    tile = np.dstack([x % 256, y % 256, (x + y) % 256]).astype(np.uint8)
    Image.fromarray(tile).resize((8000, 8000), Image.NEAREST).save(tmp_path / "huge.jpg", quality=85)
    out = subprocess.run([sys.executable, "-c", MEASURE, str(tmp_path / "huge.jpg")],
                         capture_output=True, text=True, timeout=300, cwd=ROOT)
    assert out.returncode == 0, out.stderr[-2000:]
    height, width, seconds, added_mb = out.stdout.split()[-4:]
    assert (int(height), int(width)) == (images.MAX_SIDE, images.MAX_SIDE)
    # read as it was: 5.4 GB and many seconds; now the decoded 256 MB and a small copy, beyond what Blender
    # itself holds (which differs between its versions)
    assert float(added_mb) < 1000, added_mb


def _tiny(tmp_path, width=1, height=1):
    return save8(tmp_path / f"tiny{width}x{height}.png", np.full((height, width, 3), 180, np.uint8))


def test_a_one_pixel_image_is_too_small_to_read(tmp_path):
    with pytest.raises(PaletteError, match=r"1x1 pixels: too small to read a palette or a piece of furniture"):
        images.read_pixels(_tiny(tmp_path))
    assert images.read_pixels(_tiny(tmp_path, 5, 1)).shape == (1, 5, 4)  # a strip of five colours is a theme
    with pytest.raises(photo_parts.PhotoObjectError, match="too small to find a piece of furniture") as err:
        photo_parts.image_object_from_photo(np.full((1, 1, 3), 0.5), "armchair")
    assert err.value.reason == "too_small"
    with pytest.raises(photo_parts.PhotoObjectError, match="10x10 pixels: too small"):
        photo_parts.image_object_from_photo(images.read_pixels(_tiny(tmp_path, 10, 10)), "armchair")


def test_every_image_operator_says_a_one_pixel_image_is_too_small(empty_scene, tmp_path):
    bpy.ops.mesh.primitive_cube_add()
    bpy.context.active_object.fcol.category = "armchair"
    before = _scene_state()
    for operator in (bpy.ops.fcol.theme_from_image, bpy.ops.fcol.colorize_from_photo):
        with pytest.raises(RuntimeError, match="too small to read a palette or a piece of furniture"):
            operator(filepath=str(_tiny(tmp_path)))
    assert _scene_state() == before


# --- custom folders ----------------------------------------------------------------------


def _bad_paths(tmp_path):
    a_file = tmp_path / "notes.txt"
    a_file.write_text("not a folder")
    empty = tmp_path / "empty"
    empty.mkdir()
    return {
        "a file": (str(a_file), "it is a file, not a folder"),
        "no index": (str(empty), "the folder has no library.json"),
        "missing": (str(tmp_path / "nowhere"), "the path does not exist"),
        "root": (str(Path(tmp_path.anchor)), "root of the filesystem"),
        "unsaved relative": ("//textures", "relative to the blend file, which is not saved"),
    }


def test_a_custom_library_path_that_is_no_library_is_refused_naming_it(empty_scene, tmp_path):
    settings = empty_scene.fcol
    for case, (path, why) in _bad_paths(tmp_path).items():
        settings.library_path = path
        with pytest.raises(TextureLibraryError) as err:
            library.get_library(settings)
        message = str(err.value)
        assert why in message, case
        assert str(Path(path).resolve()) in message or path in message, case
        assert "expected a texture library folder holding library.json" in message, case


def test_a_bad_library_path_changes_nothing_when_retexturing(empty_scene, tmp_path):
    bpy.ops.mesh.primitive_cube_add()
    bpy.context.active_object.data.materials.append(bpy.data.materials.new("Mine"))
    settings = empty_scene.fcol
    before = _scene_state()
    for case, (path, why) in _bad_paths(tmp_path).items():
        settings.library_path = path
        with pytest.raises(RuntimeError, match=why):
            bpy.ops.fcol.retexture_by_theme()
        assert _scene_state() == before, case


def test_good_library_paths_are_accepted(empty_scene, tmp_path):
    settings = empty_scene.fcol
    settings.library_path = str(library.BUNDLED) + "/"
    assert library.library_root(settings) == library.BUNDLED
    assert library.get_library(settings).swatches
    settings.library_path = "   "  # blank is the bundled library
    assert library.library_root(settings) == library.BUNDLED
    # relative to the blend file once it is saved
    own = tmp_path / "mine"
    own.mkdir()
    (own / "library.json").write_text(json.dumps({"schema": "x"}))
    bpy.ops.wm.save_as_mainfile(filepath=str(tmp_path / "room.blend"))
    settings = bpy.context.scene.fcol
    settings.library_path = "//mine"
    assert library.library_root(settings) == own.resolve()
    with pytest.raises(TextureLibraryError, match="not a texture library index"):  # the loader's own check
        library.get_library(settings)


def test_the_folder_check_serves_other_folders_with_their_own_error(tmp_path):
    class DatabaseProblem(ColorizerError):
        pass

    with pytest.raises(DatabaseProblem, match=r"no database at .*the folder has no manifest\.json"):
        library.checked_folder(str(tmp_path), "manifest.json", DatabaseProblem, "database")
    (tmp_path / "manifest.json").write_text("{}")
    assert library.checked_folder(str(tmp_path), "manifest.json", DatabaseProblem, "database") == tmp_path.resolve()
