"""bridge/materials.image_stats converts a byte image's pixels by value: the same statistics as pixel by pixel."""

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


def test_image_stats_equal_the_per_pixel_conversion(empty_scene):
    swatches = sorted(library.get_library().swatches, key=lambda s: s.id)
    for swatch in swatches[::max(1, len(swatches) // 60)]:
        image = bpy.data.images.load(str(swatch.image_path), check_existing=True)
        got = materials.image_stats(image)
        expected = _pixel_by_pixel(image)
        assert np.array_equal(got.mean, expected.mean), swatch.id
        assert got.luminance_mean == expected.luminance_mean and got.luminance_std == expected.luminance_std


def test_values_that_are_no_byte_code_are_converted_directly():
    rgb = np.array([[0.5, 0.25, 1.0], [0.5 + 1e-4, 0.0, 0.3]], dtype=np.float32)
    assert np.array_equal(materials._byte_srgb_to_linear(rgb), recolour.srgb_to_linear(rgb.astype(np.float64)))
    codes = (np.arange(256, dtype=np.float32) / 255).reshape(-1, 1).repeat(3, axis=1)
    assert np.array_equal(materials._byte_srgb_to_linear(codes), recolour.srgb_to_linear(codes.astype(np.float64)))
