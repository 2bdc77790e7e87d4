import numpy as np
import pytest

from furniture_colorizer.core import palette
from furniture_colorizer.core.errors import PaletteError


def _blocks(colors, shares, size=100):
    """An image made of horizontal bands of the given colours and shares."""
    rows = []
    for color, share in zip(colors, shares):
        rows.append(np.tile(np.asarray(color, dtype=np.float64), (int(round(share * size)), size, 1)))
    return np.concatenate(rows, axis=0)


def test_palette_finds_the_five_largest_bins_in_order():
    colors = [(0.9, 0.1, 0.1), (0.1, 0.8, 0.1), (0.1, 0.1, 0.9), (0.9, 0.9, 0.2), (0.5, 0.5, 0.5), (0, 0, 0)]
    shares = [0.35, 0.25, 0.15, 0.12, 0.08, 0.05]
    result = palette.extract_palette(_blocks(colors, shares), seed=3)
    np.testing.assert_allclose(result.colors, colors[:5], atol=0.02)
    assert np.all(np.diff(result.weights) <= 1e-9)
    np.testing.assert_allclose(result.weights, shares[:5], atol=0.03)


def test_palette_is_deterministic_under_a_seed():
    rng = np.random.default_rng(1)
    image = rng.random((256, 256, 3))
    a = palette.extract_palette(image, seed=7)
    b = palette.extract_palette(image, seed=7)
    np.testing.assert_array_equal(a.colors, b.colors)
    np.testing.assert_array_equal(a.weights, b.weights)


def test_flat_region_repeats_its_colour():
    result = palette.extract_palette(np.full((20, 20, 3), 0.25))
    np.testing.assert_allclose(result.colors, np.full((5, 3), 0.25), atol=1e-6)
    assert result.weights[0] == pytest.approx(1.0)


def test_grayscale_and_rgba_inputs():
    gray = np.linspace(0, 1, 64 * 64).reshape(64, 64)
    assert palette.extract_palette(gray).colors.shape == (5, 3)
    rgba = np.zeros((10, 10, 4))
    rgba[:5, :, :3] = (1.0, 0.0, 0.0)
    rgba[:5, :, 3] = 1.0  # only the red half is visible
    result = palette.extract_palette(rgba)
    np.testing.assert_allclose(result.colors[0], (1, 0, 0), atol=1e-6)
    assert result.weights[0] == pytest.approx(1.0)
    with pytest.raises(PaletteError, match="no visible pixels"):
        palette.extract_palette(np.zeros((4, 4, 4)))


def test_uint8_images_read_as_8_bit():
    image = np.full((8, 8, 3), 255, dtype=np.uint8)
    np.testing.assert_allclose(palette.extract_palette(image).colors[0], (1, 1, 1))


def test_distance_is_paper_equation_2():
    a = np.array([[0, 0, 0], [1, 1, 1], [1, 0, 0], [0, 1, 0], [0, 0, 1]], dtype=float)
    assert palette.palette_distance(a, a, "rgb") == 0.0
    b = a.copy()
    b[2] = (0.8, 0, 0)  # moves one entry by 0.2 = 51 in 0-255 units
    # Only entry 2 of `a` is now farther from its nearest entry of `b`.
    assert palette.palette_distance(a, b, "rgb") == pytest.approx(51.0)
    # Not symmetric in general: D sums over the first palette's entries.
    c = np.repeat(a[:1], 5, axis=0)
    assert palette.palette_distance(c, a, "rgb") == 0.0
    assert palette.palette_distance(a, c, "rgb") > 0.0


def test_lab_of_known_colours():
    np.testing.assert_allclose(palette.srgb_to_lab([1, 1, 1]), [100, 0, 0], atol=0.05)
    np.testing.assert_allclose(palette.srgb_to_lab([0, 0, 0]), [0, 0, 0], atol=0.05)
    np.testing.assert_allclose(palette.srgb_to_lab([1, 0, 0]), [53.24, 80.09, 67.20], atol=0.1)


def test_distances_vectorised_matches_pairwise():
    rng = np.random.default_rng(0)
    q = rng.random((5, 3))
    cands = rng.random((7, 5, 3))
    many = palette.palette_distances(q, cands, "lab")
    one = [palette.palette_distance(q, c, "lab") for c in cands]
    np.testing.assert_allclose(many, one)


@pytest.mark.parametrize("code,expected", [("#FF0000", (1, 0, 0)), ("00ff00", (0, 1, 0)), ("#00f", (0, 0, 1))])
def test_hex_codes(code, expected):
    np.testing.assert_allclose(palette.parse_hex(code), expected)
    assert palette.to_hex(palette.parse_hex(code)) == palette.to_hex(expected)


@pytest.mark.parametrize("bad", ["", "#12345", "#GGGGGG", "red", "#1234567", None])
def test_invalid_hex_codes_are_rejected(bad):
    with pytest.raises(PaletteError):
        palette.parse_hex(bad)


def test_theme_needs_five_codes():
    theme = palette.parse_theme("#111111, #222222;#333333 #444444 #555555")
    assert theme.shape == (5, 3)
    with pytest.raises(PaletteError, match="needs 5"):
        palette.parse_theme("#111111 #222222")


def test_palette_json_round_trip():
    p = palette.extract_palette(np.random.default_rng(2).random((32, 32, 3)))
    q = palette.Palette.from_json(p.to_json())
    np.testing.assert_allclose(q.colors, p.colors, atol=1 / 255)
